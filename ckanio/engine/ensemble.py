"""A seed ensemble's run folder, from trained runs of one method (``workbench ensemble RUN RUN ... --out DIR``).

    build_ensemble([run_0, run_1, ...], out)  -> out/ : a run folder like any other (ckanio/storage/run_folder.py)
    build_ensemble([run_0, ...], out, rotations=K)  : each member also read at K turns about gravity
                                                      (ckanio/models/ensemble.py); one run is enough then
    build_ensemble([run_0, ...], out, rotations=K, mirrors=True)  : and each turn also mirrored

The members must be seeds of one method (ckanio/study/identity.py: their configurations differ in the seed only), on
one dataset with one split (so the ensemble's test walks are theirs); two members of one seed are refused (the same
model twice). ``out`` holds

- config.json: the first member's, with ``model`` the ensemble's ({"name": "ensemble", "args": {"members": [{"name",
  "args"} per member]}, "n_parameters": their sum}) and an ``ensemble`` block naming each member's run, seed, best
  epoch and validation loss;
- checkpoint.pt: the members' best checkpoints in one state dict (``members.<m>.``), so ``load_model`` rebuilds it
  and ``workbench infer``, ``eval``, ``export``, ``view``, ``record``, ``analyze`` and ``compare`` read it as a run;
- metrics.csv / metrics.json / predictions.h5: the ensemble on the members' test split, as training's evaluation.

No history.csv, health.h5 or snapshots: it was never trained. Written into a hidden sibling folder (``.tmp-<name>``,
marked "partial": only such a folder of ours is ever removed), marked a run and renamed into place at the end, so a
failure leaves nothing under ``out``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from ckanio.models.ensemble import NAME, EnsembleModel, check_rotations, reading
from ckanio.storage.atomic import atomic_torch_save, atomic_write_json
from ckanio.storage.ownership import check_output_dir, claim_dir, is_owned, relabel, remove_owned
from ckanio.storage.run_folder import (
    CHECKPOINT,
    CONFIG,
    load_checkpoint,
    model_from_checkpoint,
    read_config,
    run_data_identity,
)
from ckanio.study.identity import differing, method_settings
from ckanio.utils.errors import OutputError, RunError, UsageError
from ckanio.utils.progress import log


def check_members(runs: list[Path], rotations: int = 1, mirrors: bool = False) -> list[dict]:
    """The members' config.json dicts, after every check of the module doc (one clear error naming the run)."""
    check_rotations(rotations, len(runs), mirrors=mirrors)
    resolved = [Path(r).resolve() for r in runs]
    if len(set(resolved)) < len(resolved):
        twice = [str(r) for r in runs if resolved.count(Path(r).resolve()) > 1]
        raise UsageError(f"a run is named twice: {', '.join(twice)}")
    configs = [read_config(r) for r in runs]
    for run, config in zip(runs, configs):
        if config.get("inference"):
            raise RunError(run, "is an inference folder (workbench infer); an ensemble is built from trained runs")
        if config["model"]["name"] == NAME:
            raise RunError(run, "is an ensemble already; name its members instead")
    settings = [method_settings(c) for c in configs]
    identity = run_data_identity(runs[0], configs[0])
    for i, s in enumerate(settings[1:], 1):
        diff = differing([settings[0], s])
        if diff:
            shown = ", ".join(f"{k}: {settings[0].get(k)!r} / {s.get(k)!r}" for k in diff[:3])
            raise RunError(runs[i], f"is not a seed of {runs[0]}'s method: they differ in {shown}")
        if configs[i]["data"]["split"] != configs[0]["data"]["split"]:
            raise RunError(runs[i], f"has another split of its data than {runs[0]}: the ensemble's test walks "
                                    "must be every member's")
        if run_data_identity(runs[i], configs[i]) != identity:
            raise RunError(runs[i], f"was trained on other data than {runs[0]}")
    seeds = [c["seed"] for c in configs]
    twice = sorted({s for s in seeds if seeds.count(s) > 1})
    if twice:
        raise UsageError(f"two members have seed {twice[0]}: the same model twice adds nothing to an ensemble")
    return configs


def build_ensemble(runs: list[Path], out: Path, quiet: bool = False, rotations: int = 1,
                   mirrors: bool = False) -> dict:
    """Write the seed ensemble of ``runs`` (each read at ``rotations`` turns about gravity, and mirrored where
    ``mirrors``) into ``out`` (module doc) and score it on their test split; returns the evaluation's summary with
    ``written_to``."""
    from ckanio.engine.execute import evaluate_run

    runs, out = [Path(r) for r in runs], Path(out)
    if (out / CONFIG).exists():
        raise RunError(out, "already holds a run; choose another --out")
    check_output_dir(out, "run")
    if out.exists() and any(out.iterdir()):
        raise OutputError(out, "is not empty; an ensemble is written into a new or empty folder")
    configs = check_members(runs, rotations, mirrors)
    ckpts = [load_checkpoint(r / CHECKPOINT) for r in runs]
    model = EnsembleModel([model_from_checkpoint(c, r / CHECKPOINT) for c, r in zip(ckpts, runs)], rotations, mirrors)
    members = [{"name": c["model"], "args": c["model_args"]} for c in ckpts]
    args = {"members": members, **({"rotations": rotations} if rotations > 1 else {}),   # K = 1: as before
            **({"mirrors": True} if mirrors else {})}
    n_parameters = int(sum(p.numel() for p in model.parameters()))
    seeds = ", ".join(str(c["seed"]) for c in configs)
    log(f"ensemble of {len(runs)} run{'s' if len(runs) > 1 else ''} (seeds {seeds})"
        + reading(rotations, mirrors) + f": {n_parameters:,} parameters", quiet)
    config = {**configs[0], "model": {"name": NAME, "args": args, "n_parameters": n_parameters},
              "ensemble": {"members": [{"run": str(r.resolve()), "seed": c["seed"], "epoch": k.get("epoch"),
                                        "val_loss": k.get("val_loss")} for r, c, k in zip(runs, configs, ckpts)]},
              "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    val = [float(k["val_loss"]) for k in ckpts if k.get("val_loss") is not None]
    tmp = out.with_name(f".tmp-{out.name}")
    remove_owned(tmp, "partial")  # our own leftover of a build that died (anything else: refused)
    try:
        claim_dir(tmp, "partial")
        atomic_write_json(tmp / CONFIG, config)
        atomic_torch_save(tmp / CHECKPOINT, {"model": NAME, "model_args": args,
                                             "state_dict": model.state_dict(), "epoch": None,
                                             "val_loss": float(np.mean(val)) if val else float("nan")})
        summary = evaluate_run(tmp, quiet=quiet, into_run=True)
        relabel(tmp, "partial", "run")
        os.replace(tmp, out)  # onto an empty folder too (checked above): rename(2) replaces an empty directory
    finally:
        if is_owned(tmp, "partial"):
            remove_owned(tmp, "partial")
    return {**summary, "written_to": str(out)}
