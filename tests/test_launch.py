"""The matrix through submitit: submitit-local end to end (finish, table, a killed job resumed by the
next invocation with the metrics of an uninterrupted run, a preempted job requeued, --status with a
failing cell's error), the Slurm submission checked against a fake sbatch, and refusals."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("submitit")

from ckanio.study.launch import LaunchConfig, check_launch  # noqa: E402
from ckanio.utils.errors import UsageError  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FAST = ["--epochs", "1", "--windows-per-epoch", "64", "--batch-size", "32", "--val-windows", "32", "--lr", "1e-3"]


def workbench(*args, env=None, timeout=600):
    return subprocess.run([sys.executable, "-m", "workbench", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, env=env, timeout=timeout)


def data_args(*datasets):
    return [a for d in datasets for a in ("--data", f"ronin:{d}")]


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory):
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    return write_dataset(tmp_path_factory.mktemp("l") / "walks", n_sequences=5, seed=7, cfg=SynthConfig(duration_s=15.0))


@pytest.mark.slow  # submitit-local jobs end to end (30-100 s each on a slow day); CI runs -m slow
def test_submitit_local_runs_every_cell_and_the_table(tmp_path, tiny_dataset, small_dataset):
    out = tmp_path / "m"
    r = workbench("reproduce", out, *data_args(tiny_dataset, small_dataset), "--methods", "ckanio-noeksa,ronin-lstm",
                  "--no-gravity-column", "--launcher", "submitit-local", "--cpus-per-cell", "1", *FAST)
    assert r.returncode == 0, r.stdout + r.stderr
    metrics = sorted(out.glob("*/*/metrics.json"))
    assert len(metrics) == 4 and (out / "table" / "table1.md").is_file()
    jobs = json.loads((out / "_jobs" / "jobs.json").read_text())
    assert len(jobs) == 4 and {j["launcher"] for j in jobs.values()} == {"submitit-local"}
    s = workbench("reproduce", out, "--status")
    assert s.returncode == 0 and s.stdout.count("finished") == 5 and "4 finished" in s.stdout, s.stdout
    again = workbench("reproduce", out, *data_args(tiny_dataset, small_dataset), "--methods",
                      "ckanio-noeksa,ronin-lstm", "--no-gravity-column", "--launcher", "submitit-local",
                      "--cpus-per-cell", "1", *FAST)
    assert again.returncode == 0 and "0 to submit" in again.stderr, again.stderr
    assert json.loads((out / "_jobs" / "jobs.json").read_text()) == jobs  # nothing resubmitted


def _pids(pattern: str, folder: Path) -> list[int]:
    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                cmd = (p / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if pattern in cmd and str(folder) in cmd:
                out.append(int(p.name))
    return out


LONG = ["--epochs", "8", "--windows-per-epoch", "384", "--batch-size", "32", "--val-windows", "32", "--lr", "1e-3"]


def _one_cell(out, dataset, *extra):
    return ["reproduce", out, *data_args(dataset), "--methods", "ckanio-noeksa", "--no-gravity-column",
            "--launcher", "submitit-local", "--cpus-per-cell", "1", *LONG, *extra]


def _wait_for_epoch(cell: Path, proc, timeout=300):
    t0 = time.monotonic()
    while not (cell / "checkpoint_last.pt").is_file():
        assert proc.poll() is None and time.monotonic() - t0 < timeout, "the job ended before its first epoch"
        time.sleep(0.05)


@pytest.mark.slow  # submitit-local jobs end to end (30-100 s each on a slow day); CI runs -m slow
def test_a_killed_job_is_resumed_by_the_next_invocation_with_the_same_metrics(tmp_path, small_dataset):
    ref = workbench(*_one_cell(tmp_path / "ref", small_dataset))
    assert ref.returncode == 0, ref.stderr
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "workbench", *map(str, _one_cell(out, small_dataset))],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    cell = out / "walks" / "ckanio-noeksa"
    _wait_for_epoch(cell, proc)
    running = workbench("reproduce", out, "--status")  # from another terminal, while the job trains
    assert "running" in running.stdout and "/8 done" in running.stdout, running.stdout
    tasks = _pids("submitit.core._submit", out)
    assert tasks, "no submitit task process found"
    for pid in tasks:  # the node dies under the job
        os.kill(pid, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 1 and "failed" in stdout and not (cell / "metrics.json").exists(), stdout + stderr
    status = workbench("reproduce", out, "--status")
    assert status.returncode == 0 and "failed" in status.stdout, status.stdout
    resumed = workbench(*_one_cell(out, small_dataset))
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    log = (out / "_logs" / "walks__ckanio-noeksa.log").read_text()
    assert "resuming after epoch" in log
    a = json.loads((tmp_path / "ref" / "walks" / "ckanio-noeksa" / "metrics.json").read_text())["mean"]
    b = json.loads((cell / "metrics.json").read_text())["mean"]
    assert b["ate_m"] == pytest.approx(a["ate_m"], rel=1e-4) and b["rte_m"] == pytest.approx(a["rte_m"], rel=1e-4)


@pytest.mark.slow  # submitit-local jobs end to end (30-100 s each on a slow day); CI runs -m slow
def test_a_preempted_job_is_requeued_and_finishes(tmp_path, small_dataset):
    out = tmp_path / "pre"
    proc = subprocess.Popen([sys.executable, "-m", "workbench", *map(str, _one_cell(out, small_dataset))],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    cell = out / "walks" / "ckanio-noeksa"
    _wait_for_epoch(cell, proc)
    tasks = _pids("submitit.core._submit", out)
    assert tasks
    for pid in tasks:  # what Slurm (and submitit's local controller) sends before preemption or the time limit
        os.kill(pid, signal.SIGUSR2)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0 and (cell / "metrics.json").is_file(), stdout + stderr
    assert "resuming after epoch" in (out / "_logs" / "walks__ckanio-noeksa.log").read_text()


@pytest.mark.slow  # submitit-local jobs end to end (30-100 s each on a slow day); CI runs -m slow
def test_status_reports_a_failing_cells_error(tmp_path, small_dataset):
    out = tmp_path / "bad"
    cell = out / "walks" / "ckanio-noeksa"
    args = ["reproduce", out, *data_args(small_dataset), "--methods", "ckanio-noeksa", "--no-gravity-column",
            "--launcher", "submitit-local", "--cpus-per-cell", "1", *FAST]
    assert workbench(*args).returncode == 0  # a finished cell, then damaged into a started one
    (cell / "metrics.json").unlink()
    good = (cell / "config.json").read_text()
    (cell / "config.json").write_text("{ not json")  # its settings file damaged: refused before any job starts
    r = workbench(*args)
    assert r.returncode == 2 and "config.json: corrupt JSON" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    (cell / "config.json").write_text(good)
    (cell / "checkpoint_last.pt").write_bytes(b"not a checkpoint")  # the job itself fails when it resumes
    r = workbench(*args)
    assert r.returncode == 1 and "walks/ckanio-noeksa" in r.stdout, r.stdout + r.stderr
    s = workbench("reproduce", out, "--status")
    line = next(ln for ln in s.stdout.splitlines() if ln.startswith("walks / ckanio-noeksa"))
    assert "failed" in line and "checkpoint_last.pt" in line, s.stdout


FAKE_SBATCH = """#!/bin/sh
cat "$1" >> "{record}"
echo "---" >> "{record}"
echo "Submitted batch job 4242"
"""


def test_slurm_submission_is_a_job_array_with_the_asked_parameters(tmp_path, tiny_dataset, small_dataset):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    record = tmp_path / "sbatch_calls.txt"
    (bin_dir / "sbatch").write_text(FAKE_SBATCH.format(record=record))
    # sacct as submitit asks it (JobID|State|NodeList); no answer file: sacct fails, as on a cluster that is down
    (bin_dir / "sacct").write_text("#!/bin/sh\ncat \"" + str(tmp_path / "sacct_says") + "\" 2>/dev/null || exit 1\n")
    (bin_dir / "srun").write_text("#!/bin/sh\nexit 1\n")  # submitit looks for it; never run here
    for f in bin_dir.iterdir():
        f.chmod(0o755)
    say = lambda state: (tmp_path / "sacct_says").write_text(  # noqa: E731
        "JobID|State|NodeList\n" + "".join(f"4242_{i}|{state}|n{i}\n" for i in range(4)))
    say("PENDING")
    env = {**os.environ, "PATH": f"{bin_dir}:{os.environ['PATH']}"}
    out = tmp_path / "cluster"
    args = ["reproduce", out, *data_args(tiny_dataset, small_dataset), "--methods", "ckanio,ronin-resnet",
            "--no-gravity-column", "--launcher", "slurm", "--slurm-partition", "gpu", "--gpus-per-cell", "1",
            "--cpus-per-cell", "8", "--time-per-cell", "120", "--array-parallelism", "2",
            "--slurm-arg", "account=abc", "--slurm-arg", "qos=high", *FAST]
    r = workbench(*args, env=env)
    assert r.returncode == 0 and "4 cell(s) submitted" in r.stdout, r.stdout + r.stderr
    script = record.read_text()
    for line in ("#SBATCH --partition=gpu", "#SBATCH --gpus-per-node=1", "#SBATCH --cpus-per-task=8",
                 "#SBATCH --time=120", "#SBATCH --array=0-3%2", "#SBATCH --account=abc", "#SBATCH --qos=high",
                 "#SBATCH --signal=USR2@120"):
        assert line in script, (line, script)
    assert script.count("---") == 1  # one sbatch call: one job array for the 4 cells
    jobs = json.loads((out / "_jobs" / "jobs.json").read_text())
    assert sorted(j["job_id"] for j in jobs.values()) == ["4242_0", "4242_1", "4242_2", "4242_3"]
    s = workbench("reproduce", out, "--status", env=env)
    assert s.stdout.count("queued") == 5 and "4 queued" in s.stdout, s.stdout
    # queued jobs are never submitted twice
    again = workbench(*args, env=env)
    assert again.returncode == 0 and record.read_text().count("---") == 1, again.stdout + again.stderr
    # when Slurm does not answer (sacct fails), they are of unknown state: in flight, never submitted twice
    (tmp_path / "sacct_says").unlink()
    s = workbench("reproduce", out, "--status", env=env)
    assert s.stdout.count("unknown") == 5 and "4 unknown" in s.stdout and "Slurm did not answer" in s.stdout, s.stdout
    again = workbench(*args, env=env)
    assert again.returncode == 0 and record.read_text().count("---") == 1, again.stdout + again.stderr
    # once Slurm says they ended (and no result came back), they count as failed and are resubmitted
    say("FAILED")
    s = workbench("reproduce", out, "--status", env=env)
    assert s.stdout.count("failed") == 5 and "4 failed" in s.stdout, s.stdout
    third = workbench(*args, env=env)
    assert third.returncode == 0 and record.read_text().count("---") == 2, third.stdout + third.stderr


def test_a_launcher_that_cannot_start_is_refused_before_anything_is_written(tmp_path, tiny_dataset, monkeypatch):
    out = tmp_path / "never"
    env = {**os.environ, "PATH": "/usr/bin:/bin"}  # no sbatch here
    r = workbench("reproduce", out, *data_args(tiny_dataset), "--launcher", "slurm", *FAST, env=env)
    assert r.returncode == 2 and "sbatch and srun are not on PATH" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()
    monkeypatch.setitem(sys.modules, "submitit", None)  # submitit not installed
    with pytest.raises(UsageError, match="needs submitit, which is not installed"):
        check_launch(LaunchConfig(launcher="submitit-local"))
    with pytest.raises(UsageError, match="is not KEY=VALUE"):
        check_launch(LaunchConfig(slurm_arg=("account",)))
    r = workbench("reproduce", tmp_path / "nothing", "--status")
    assert r.returncode == 2 and "is not a matrix folder" in r.stderr


class _Planted:
    """A pickle that, when loaded, writes a file: what a copied matrix folder could hold."""

    def __init__(self, target: str) -> None:
        self.target = target

    def __reduce__(self):
        return (Path(self.target).write_text, ("code ran",))


def test_status_reads_the_jobs_json_reports_and_never_a_pickle(tmp_path):
    import pickle

    from ckanio.study.launch import _report, cell_status
    from ckanio.study.matrix import Column, MatrixConfig
    out = tmp_path / "copied"
    cfg = MatrixConfig(columns=[Column("walks", "ronin:x")], methods=["ckanio", "ronin-resnet"])
    (out / "_jobs" / "submitit").mkdir(parents=True)
    (out / "_jobs" / "jobs.json").write_text(json.dumps({
        "walks/ckanio": {"job_id": "11", "launcher": "submitit-local", "submitted": "x"},
        "walks/ronin-resnet": {"job_id": "12", "launcher": "submitit-local", "submitted": "x"}}))
    pwned = tmp_path / "pwned"
    for job in ("11", "12"):  # submitit's own result files, planted
        (out / "_jobs" / "submitit" / f"{job}_0_result.pkl").write_bytes(pickle.dumps(("success", _Planted(str(pwned)))))
    _report(out, "11", "error", "ValueError: the cell's own last line")
    rows = {r["method"]: r for r in cell_status(cfg, out)}
    assert not pwned.exists()                                   # no pickle from the folder was loaded
    assert rows["ckanio"]["state"] == "failed" and rows["ckanio"]["detail"] == "ValueError: the cell's own last line"
    assert rows["ronin-resnet"]["state"] != "finished"          # a pickle saying "success" is not believed


def test_a_job_reports_its_end_through_json(tmp_path, monkeypatch):
    from ckanio.study import launch
    from ckanio.study.launch import CellJob, _result
    monkeypatch.setattr(launch, "_current_job_id", lambda: "7")
    import ckanio.study.matrix as matrix
    monkeypatch.setattr(matrix, "run_cell", lambda *a, **k: {"ok": 1})
    assert CellJob()({}, "c", "m", str(tmp_path), 1) == {"ok": 1} and _result(tmp_path, "7") == ("success", "")

    def boom(*a, **k):
        raise RuntimeError("first line\nthe last line")
    monkeypatch.setattr(matrix, "run_cell", boom)
    with pytest.raises(RuntimeError):
        CellJob()({}, "c", "m", str(tmp_path), 1)
    assert _result(tmp_path, "7") == ("error", "the last line")
