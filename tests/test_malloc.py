"""workbench/malloc.py: the workbench process keeps freed memory; a call of main() from Python does not touch the
allocator, and CKANIO_MALLOC=system keeps glibc's defaults."""

from __future__ import annotations

import subprocess
import sys

import pytest

import workbench.malloc as malloc
from workbench.cli import main


def test_the_setting_applies_on_glibc_and_is_refused_by_the_variable(monkeypatch):
    if not sys.platform.startswith("linux"):
        pytest.skip("glibc's mallopt")
    monkeypatch.setenv(malloc.ENV, "system")
    assert malloc.keep_freed_memory() is False
    monkeypatch.delenv(malloc.ENV)
    # in a child, so that pytest's own allocator stays as it is
    code = "import workbench.malloc as m; print(m.keep_freed_memory())"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.strip() == "True"


def test_main_called_from_python_leaves_the_allocator_alone(monkeypatch, capsys):
    def refuse():
        raise AssertionError("main([...]) changed the allocator")
    monkeypatch.setattr(malloc, "keep_freed_memory", refuse)
    assert main(["infer", "/nonexistent/run"]) == 2       # a quick command that returns (its one-line error)
    assert "error:" in capsys.readouterr().err


def test_the_process_applies_it():
    """``python -m workbench.cli`` runs main() as the process: the allocator setting is made first."""
    code = ("import sys, workbench.malloc as m; calls = []; m.keep_freed_memory = lambda: calls.append(1) or True; "
            "from workbench.cli import main; sys.argv = ['workbench', 'infer', '/nonexistent/run']; rc = main(); "
            "print('calls', len(calls), 'rc', rc)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert "calls 1 rc 2" in out.stdout, out.stderr[-500:]
