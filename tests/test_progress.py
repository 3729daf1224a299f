"""Progress: plain lines in logs (CI stays readable), a rich bar on a terminal, silence for quick or quiet work."""

import sys

from ckanio.utils.progress import Progress


def test_plain_lines_when_not_a_terminal(capsys):
    bar = Progress("epoch 1/3", 10, "win", quick_s=0, every_s=0)
    for i in range(11):
        bar.update(i, "loss 0.5")
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 11 and lines[-1].startswith("epoch 1/3 10/10 100.0%") and lines[-1].endswith("loss 0.5")
    assert not any("\r" in line or "\x1b" in line for line in lines)


def test_quick_and_quiet_work_prints_nothing(capsys):
    Progress("read", 5).update(5)
    q = Progress("read", 5, quiet=True, quick_s=0)
    q.update(5)
    assert capsys.readouterr().err == ""


def test_a_rich_bar_on_a_terminal(capsys, monkeypatch):
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    bar = Progress("generate synthetic", 4, "seq", quick_s=0)
    assert bar.tty
    for i in range(5):
        bar.update(i, "x")
    assert bar._bar is None  # stopped at the end: the terminal is ours again
    assert "generate synthetic" in capsys.readouterr().err
