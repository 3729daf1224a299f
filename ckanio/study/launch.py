"""Where the matrix's cells run: in local worker processes (``local``, ckanio/study/matrix.py), or as
jobs of submitit (facebookincubator/submitit): ``submitit-local`` (its LocalExecutor: one local
process per cell, the same jobs a cluster would run, waited for) or ``slurm`` (a Slurm job array,
submitted with sbatch; the command returns once the jobs are queued).

    LaunchConfig -> check_launch (before anything is written) -> launch(cfg, out, launch)
    DIR/_jobs/jobs.json        {cell key: {"job_id", "launcher", "submitted"}} of every submission
    DIR/_jobs/submitit/        submitit's pickles and logs (<job_id>_0_log.err, <job_id>_0_result.pkl): never read back
    DIR/_jobs/results/<job_id>.json   what a job reports, written atomically by the job itself:
                               {"state": "success" | "error", "detail": the error's last line}
    DIR/<column>/<method>/     each cell's run folder: the job's only output

A job is one cell (``CellJob``, a submitit ``Checkpointable``): a preempted or timed-out job is
requeued by submitit and continues from the cell's ``checkpoint_last.pt`` (written every epoch),
because a cell with config.json resumes. A rerun of the command skips finished cells, never
submits a cell whose job is still queued or running, and resubmits missing and failed ones.
``cell_status`` reads the job records, the jobs' JSON reports and the run folders (nothing is
submitted) for ``workbench reproduce DIR --status``. No pickle is ever loaded from the folder: a matrix folder
copied from someone else cannot run code here (submitit's own result pickles stay unread).

submitit is an optional dependency (``pip install 'ckanio[slurm]'``).
"""

from __future__ import annotations

import csv
import logging
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

from ckanio.storage.atomic import atomic_write_json
from ckanio.storage.run_folder import CONFIG, HISTORY, METRICS_JSON, read_json
from ckanio.utils.errors import UsageError
from ckanio.utils.progress import log

try:  # the command line (tyro) takes --slurm-arg once per item
    from tyro.conf import UseAppendAction as _Append
except ImportError:  # ckanio used as a library without tyro
    _Append = None

LAUNCHERS = ("local", "submitit-local", "slurm")
JOBS_DIR = "_jobs"


@dataclass
class LaunchConfig:
    launcher: Literal["local", "submitit-local", "slurm"] = "local"
    """Where cells run: "local" worker processes (--jobs); "submitit-local", one submitit job per cell on this machine,
    waited for; "slurm", one Slurm job per cell in a job array, and the command returns once they are queued."""
    slurm_partition: str | None = None
    """With --launcher slurm: the partition (sbatch --partition)."""
    gpus_per_cell: int = 0
    """GPUs each cell's job asks for (sbatch --gpus-per-node)."""
    cpus_per_cell: int = 2
    """CPU cores each cell's job asks for (sbatch --cpus-per-task); also its torch threads."""
    time_per_cell: int = 240
    """Minutes each cell's job may run before it is stopped and requeued (sbatch --time)."""
    array_parallelism: int = 16
    """Cells running at once (Slurm: the job array's %N; submitit-local: processes)."""
    slurm_arg: Annotated[tuple[str, ...], _Append] = field(default_factory=tuple)
    """Extra sbatch parameter KEY=VALUE (repeatable), e.g. --slurm-arg account=abc --slurm-arg qos=high."""

    def extra(self) -> dict[str, str]:
        out = {}
        for item in self.slurm_arg:
            key, sep, value = item.partition("=")
            if not sep or not key.strip():
                raise UsageError(f"--slurm-arg {item!r} is not KEY=VALUE")
            out[key.strip().lstrip("-")] = value
        return out


def check_launch(lc: LaunchConfig) -> None:
    """One-line errors for a launcher that cannot start; nothing is written."""
    if lc.launcher not in LAUNCHERS:
        raise UsageError(f"--launcher must be one of {', '.join(LAUNCHERS)}, got {lc.launcher!r}")
    for name in ("cpus_per_cell", "time_per_cell", "array_parallelism"):
        if not isinstance(getattr(lc, name), int) or getattr(lc, name) < 1:
            raise UsageError(f"--{name.replace('_', '-')} must be a positive integer, got {getattr(lc, name)!r}")
    if lc.gpus_per_cell < 0:
        raise UsageError(f"--gpus-per-cell must not be negative, got {lc.gpus_per_cell}")
    lc.extra()
    if lc.launcher == "local":
        return
    try:
        import submitit  # noqa: F401
    except ImportError:
        raise UsageError(f"--launcher {lc.launcher} needs submitit, which is not installed "
                         "(pip install 'ckanio[slurm]' or pip install submitit)") from None
    if lc.launcher == "slurm":
        missing = [tool for tool in ("sbatch", "srun") if shutil.which(tool) is None]
        if missing:
            raise UsageError(f"--launcher slurm: {' and '.join(missing)} {'is' if len(missing) == 1 else 'are'} not on "
                             "PATH (run on a Slurm login node, or use --launcher submitit-local)")


try:  # a Checkpointable is requeued by submitit on preemption or timeout
    from submitit.helpers import Checkpointable as _Base
except ImportError:  # submitit absent: CellJob is never submitted (check_launch refuses first)
    _Base = object


class CellJob(_Base):
    """One matrix cell as a submitit job: train + evaluate into its run folder (ckanio.study.matrix.run_cell),
    resuming from checkpoint_last.pt when the folder holds a started run."""

    def __call__(self, cfg_dict: dict, column: str, method: str, out: str, threads: int) -> dict:
        from ckanio.study.matrix import run_cell
        job_id = _current_job_id()
        try:
            summary = run_cell(cfg_dict, column, method, out, threads=threads)
        except BaseException as e:
            if job_id:
                lines = [x for x in f"{type(e).__name__}: {e}".strip().splitlines() if x.strip()]
                _report(out, job_id, "error", lines[-1] if lines else type(e).__name__)
            raise
        if job_id:
            _report(out, job_id, "success", "")
        return summary

    def checkpoint(self, *args, **kwargs):
        # the state is on disk (checkpoint_last.pt every epoch): requeue the same call, which resumes
        from submitit.helpers import DelayedSubmission
        return DelayedSubmission(type(self)(), *args, **kwargs)


def cell_key(column: str, method: str) -> str:
    return f"{column}/{method}"


def _records(out: Path) -> dict:
    path = Path(out) / JOBS_DIR / "jobs.json"
    return read_json(path) if path.is_file() else {}


def _job_paths(out: Path, job_id: str):
    from submitit.core.utils import JobPaths
    return JobPaths(Path(out) / JOBS_DIR / "submitit", job_id, task_id=0)


def _current_job_id() -> str:
    """The submitit job id inside a job ("" outside one)."""
    try:
        from submitit import JobEnvironment
        return str(JobEnvironment().job_id)
    except Exception:
        return ""


def _report_path(out: Path | str, job_id: str) -> Path:
    return Path(out) / JOBS_DIR / "results" / f"{job_id}.json"


def _report(out: Path | str, job_id: str, state: str, detail: str) -> None:
    """The job's own report, atomically (a job killed while writing leaves none: "ended without a result")."""
    path = _report_path(out, job_id)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(path, {"state": state, "detail": detail})


def _result(out: Path, job_id: str) -> tuple[str, str] | None:
    """("success", "") or ("error", the error's last line) once the job wrote its JSON report; None before.
    Reads JSON only: no pickle from the folder is ever loaded."""
    path = _report_path(out, job_id)
    if not path.is_file():
        return None
    try:
        rep = read_json(path)
        state, detail = str(rep["state"]), str(rep.get("detail", ""))
    except Exception as e:  # a damaged report
        return "error", f"unreadable report {path.name} ({str(e).splitlines()[0] if str(e) else type(e).__name__})"
    return ("success", "") if state == "success" else ("error", detail or "failed")


SLURM_ALIVE = ("PENDING", "RUNNING", "REQUEUED", "REQUEUE_HOLD", "REQUEUE_FED", "CONFIGURING", "COMPLETING",
               "SUSPENDED", "RESIZING", "READY", "PREEMPTED")
"""Slurm job states of a job that may still run (PREEMPTED: submitit requeues it)."""


def slurm_states(out: Path, records: dict) -> dict[str, str]:
    """job id -> Slurm state of every Slurm job in ``records``, from submitit's own job state (its watcher asks
    sacct once for all of them); "UNKNOWN" where Slurm did not say."""
    ids = sorted({r["job_id"] for r in records.values() if r.get("launcher") == "slurm"})
    if not ids:
        return {}
    import submitit

    folder = Path(out) / JOBS_DIR / "submitit"
    quiet_submitit = logging.getLogger("submitit")
    level = quiet_submitit.level
    quiet_submitit.setLevel(logging.ERROR)  # its "bypassing sacct error" warning: we say "Slurm did not answer"
    try:
        jobs = [submitit.SlurmJob(folder=folder, job_id=i) for i in ids]
        jobs[0].watcher.update()  # one sacct call for every registered job (a failed call leaves them unknown)
        return {j.job_id: str(j.watcher.get_state(j.job_id, mode="cache") or "UNKNOWN") for j in jobs}
    except Exception:  # submitit could not ask Slurm at all
        return dict.fromkeys(ids, "UNKNOWN")
    finally:
        quiet_submitit.setLevel(level)


def job_state(out: Path, record: dict, states: dict[str, str] | None = None) -> str:
    """"alive" (queued or running), "dead" (ended without a result) or "unknown" (Slurm did not say).

    submitit-local: the job id is its controller's pid, alive while the command that started it runs. Slurm:
    submitit's own job state (``slurm_states``, from sacct); UNKNOWN (sacct failed, or does not know the job
    yet) is "unknown", never "dead": a job that may be running is not submitted twice."""
    if record["launcher"] == "submitit-local":
        try:
            os.kill(int(record["job_id"]), 0)
        except (OSError, ValueError):
            return "dead"
        cmdline = Path(f"/proc/{record['job_id']}/cmdline")
        return "alive" if not cmdline.exists() or b"submitit" in cmdline.read_bytes() else "dead"
    states = states if states is not None else slurm_states(out, {"_": record})
    state = states.get(record["job_id"], "UNKNOWN").strip().upper()
    state = state.split()[0] if state else "UNKNOWN"  # "CANCELLED by 1000" -> CANCELLED
    if state == "UNKNOWN":
        return "unknown"
    return "alive" if state in SLURM_ALIVE else "dead"


def _epoch(path: Path) -> str:
    cfg_file, hist = path / CONFIG, path / HISTORY
    if not hist.is_file():
        return "no epoch finished yet"
    with open(hist) as f:
        rows = list(csv.DictReader(f))
    epochs = read_json(cfg_file)["train"]["epochs"] if cfg_file.is_file() else "?"
    return f"epoch {len(rows)}/{epochs} done"


def _last_log_line(out: Path, job_id: str) -> str:
    from ckanio.study.pool import last_line
    return last_line(_job_paths(out, job_id).stderr)


def cell_status(cfg, out: Path) -> list[dict]:
    """Every cell's state from the job records and run folders: finished, running, queued, failed, partial
    (started, no job alive: the next invocation resumes it) or not started. Submits nothing."""
    from ckanio.study.matrix import cell_dir, cell_state, cells
    out, records, rows = Path(out), _records(out), []
    states = slurm_states(out, records)
    for column, method in cells(cfg):
        path, rec = cell_dir(out, column, method), records.get(cell_key(column.name, method))
        state, detail = cell_state(path), ""
        if state == "done":
            m = read_json(path / METRICS_JSON).get("mean", {})
            status, detail = "finished", f"ATE {m.get('ate_m', float('nan')):.2f} m"
        elif rec is not None:
            result = _result(out, rec["job_id"])
            if result is not None and result[0] == "error":
                status, detail = "failed", result[1] or _last_log_line(out, rec["job_id"])
            elif result is None and (job := job_state(out, rec, states)) != "dead":
                if job == "unknown":
                    status = "unknown"
                    detail = (f"job {rec['job_id']}: Slurm did not answer (sacct); counted as in flight, not "
                              "resubmitted")
                else:
                    status = "running" if state == "partial" else "queued"
                    detail = _epoch(path) if state == "partial" else f"job {rec['job_id']}"
            else:  # the job is gone without a result: killed (node failure, scancel, SIGKILL)
                done = f"{_epoch(path)}; " if state == "partial" else ""
                last = _last_log_line(out, rec["job_id"])
                status = "failed"
                detail = (f"job {rec['job_id']} ended without a result ({done}the next invocation "
                          f"{'resumes' if done else 'resubmits'} it){': ' + last if last else ''}")
        elif state == "partial":
            status, detail = "partial", f"{_epoch(path)} (the next invocation resumes it)"
        else:
            status = "not started"
        rows.append({"column": column.name, "method": method, "state": status, "detail": detail,
                     "job_id": rec["job_id"] if rec else ""})
    return rows


def _executor(lc: LaunchConfig, out: Path):
    import submitit
    folder = out / JOBS_DIR / "submitit"
    if lc.launcher == "submitit-local":
        ex = submitit.LocalExecutor(folder=folder)
        ex.update_parameters(timeout_min=lc.time_per_cell, gpus_per_node=lc.gpus_per_cell)
        return ex
    ex = submitit.SlurmExecutor(folder=folder)
    params = dict(time=lc.time_per_cell, cpus_per_task=lc.cpus_per_cell, array_parallelism=lc.array_parallelism,
                  job_name="ckanio-cell", signal_delay_s=120)
    if lc.slurm_partition:
        params["partition"] = lc.slurm_partition
    if lc.gpus_per_cell:
        params["gpus_per_node"] = lc.gpus_per_cell
    extra = lc.extra()
    if extra:
        params["additional_parameters"] = extra
    ex.update_parameters(**params)
    return ex


def launch(cfg, out: Path, lc: LaunchConfig, quiet: bool = False, poll_s: float = 2.0) -> dict:
    """Submit every cell that is neither finished nor queued/running; with submitit-local wait for them
    (at most ``array_parallelism`` at once). Returns {"cells", "submitted", "skipped", "failed", ...}."""
    from ckanio.study.matrix import (
        _jsonable,
        cell_dir,
        cell_state,
        cells,
        prepare,
        tune_matrix,
    )
    out = Path(out)
    t0 = time.monotonic()
    if cfg.tune_lr and not cfg.tune_from and not (out / "matrix.json").is_file():
        raise UsageError("--tune-lr tunes in this process, not through the launcher: run the tuning with "
                         "--launcher local, or give --tune-from a matrix folder that was tuned")
    prepare(cfg, out, quiet)
    if cfg.tune_lr:
        if not cfg.tune_from and not read_json(out / "matrix.json").get("tuned_lr"):
            raise UsageError(f"{out}: not tuned yet; --tune-lr tunes only with --launcher local (or give --tune-from)")
        tune_matrix(cfg, out, quiet=quiet)  # copies --tune-from's choice into matrix.json
    records = _records(out)
    states = slurm_states(out, records)
    todo, skipped, in_flight = [], 0, 0
    for column, method in cells(cfg):
        key, path = cell_key(column.name, method), cell_dir(out, column, method)
        rec = records.get(key)
        if cell_state(path) == "done":
            skipped += 1
        elif rec is not None and _result(out, rec["job_id"]) is None and (job := job_state(out, rec, states)) != "dead":
            skipped, in_flight = skipped + 1, in_flight + 1
            log(f"{key}: job {rec['job_id']} is " + ("still queued or running" if job == "alive" else
                "of unknown state (Slurm did not answer)") + "; not resubmitted", quiet)
        else:
            todo.append((column.name, method))
    cfg_dict = _jsonable(cfg.to_dict())
    (out / JOBS_DIR).mkdir(exist_ok=True)
    ex = _executor(lc, out)

    def record(jobs, batch) -> None:
        for job, (column, method) in zip(jobs, batch):
            records[cell_key(column, method)] = {"job_id": str(job.job_id), "launcher": lc.launcher,
                                                 "submitted": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        atomic_write_json(out / JOBS_DIR / "jobs.json", records)

    def submit(batch):
        args = [list(a) for a in zip(*batch)] if batch else [[], []]
        n = len(batch)
        jobs = ex.map_array(CellJob(), [cfg_dict] * n, args[0], args[1], [str(out)] * n, [lc.cpus_per_cell] * n)
        record(jobs, batch)
        return jobs

    log(f"matrix: {len(todo) + skipped} cells, {skipped} finished or in flight, {len(todo)} to submit "
        f"({lc.launcher})", quiet)
    failed: list[str] = []
    if lc.launcher == "slurm":
        jobs = submit(todo) if todo else []
        if jobs:
            log(f"submitted {len(jobs)} job(s) as array {str(jobs[0].job_id).split('_')[0]}; "
                f"`workbench reproduce {out} --status` shows their progress", quiet)
    else:  # submitit-local: the jobs are this command's children; wait, and stop them if it is stopped
        running: list = []
        queue = list(todo)
        try:
            while queue or running:
                while queue and len(running) < lc.array_parallelism:
                    item = queue.pop(0)
                    running.append((submit([item])[0], item))
                time.sleep(poll_s)
                for job, item in list(running):
                    if job.done():
                        running.remove((job, item))
                        result = _result(out, str(job.job_id))
                        ok = result is not None and result[0] == "success"
                        if not ok:
                            failed.append(f"{cell_key(*item)}: {result[1] if result else 'no result'}")
                        log(f"{cell_key(*item)}: {'finished' if ok else 'FAILED'} "
                            f"({time.monotonic() - t0:.0f} s since start)", quiet)
        finally:
            for job, _ in running:  # interrupted: no child outlives the command
                job.cancel(check=False)
    return {"cells": len(todo) + skipped, "submitted": len(todo), "skipped": skipped, "in_flight": in_flight,
            "failed": failed,
            "launcher": lc.launcher, "wall_seconds": time.monotonic() - t0, "cpu_count": os.cpu_count()}
