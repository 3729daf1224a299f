"""A method is a configuration: the model plus every setting that shapes what it learns, not the
model's name. Runs that differ only in their training seed (and in how they were run: device,
compile, snapshots) are seeds of one method; runs that differ in anything else are two methods.

    method_settings(config.json dict)      -> {"model": ..., "lr": ..., "channels": ..., ...} (flat)
    matrix_settings(matrix.json dict)      -> the same for a whole matrix (its methods and columns aside)
    method_labels({key: settings})         -> {key: "ckanio (lr=0.0003)"}: the model name, plus what differs
                                              between the configurations of the same model

Flat names: a model argument by its own name, a training or window setting by its field name (the
names do not collide today; if one ever did, the second gets its block as a prefix, e.g.
``windows.stride``). Used by ``workbench compare`` (ckanio/study/comparison.py), Table 1
(workbench/reports/table1.py) and the matrix (ckanio/study/matrix.py).
"""

from __future__ import annotations

import json
from typing import Any

NOT_THE_METHOD = {
    "args": {"chebyshev"},  # how T_n(tanh x) is evaluated: the same polynomials each way (ckanio/models/ckanio.py)
    "train": {"seed", "device", "compile", "epoch_snapshots"},
    "windows": {"frame_targets", "forward_axis", "device_heading", "history"},  # set by the plan from the model and protocol
}
"""Settings that do not make another method: the seed (runs of several seeds are one method's
samples) and how a run was executed (CKANIO's ``chebyshev``: trig, recurrence, fused or layout evaluate the same
polynomials); and the window fields the plan derives from the model."""
MODEL_ARG_DEFAULTS = {"frame": "world", "amplitude": "raw", "head": "vector"}
"""The wrappers' model arguments (ckanio/models/registry.py ``create_model``) as a run that names none ran them: the
model as published. So a run that wrote ``amplitude raw`` and one that did not are one method, and a label reads
"amplitude=raw", not "amplitude=None"."""
NOT_THE_MATRIX = {"columns", "methods", "synthetic", "split_seed", "tuned_lr", "tuning", "tune_from"}
"""A matrix's settings without its cells (columns, methods; which walks: checked apart) and without what LR
tuning chose or where it was taken from (the rule, ``tune_lr``, is the method; the LR it picked is its outcome)."""


def _value(v: Any) -> Any:
    return json.loads(json.dumps(v))  # tuples -> lists, so settings compare as JSON


def _defaults(block: str) -> dict:
    """Today's defaults of a train or windows block: a setting an older run or matrix did not record is the default,
    as its run used it (a new setting enters with a default that keeps the old behaviour; format migrations,
    ckanio/config/experiment.py, fill the ones that do not). Without this, a matrix written before a setting existed
    and one written after were two methods (the study to convergence's seed 0 and seed 1, "displacement_windows")."""
    import dataclasses

    from ckanio.config.train import TrainConfig
    from ckanio.data.windows import WindowConfig
    cls = {"train": TrainConfig, "windows": WindowConfig}.get(block)
    return _value(dataclasses.asdict(cls())) if cls else {}


def _flat(blocks: dict[str, dict], out: dict | None = None) -> dict:
    out = {} if out is None else out
    for block, values in blocks.items():
        defaults = MODEL_ARG_DEFAULTS if block == "args" else _defaults(block)
        for k, v in {**defaults, **(values or {})}.items():
            if k in NOT_THE_METHOD.get(block, set()):
                continue
            name = k if k not in out else f"{block}.{k}"
            out[name] = _value(v)
    return out


def method_settings(config: dict) -> dict:
    """The settings of one run (its config.json) that define its method."""
    model = config.get("model", {})
    out = {"model": model.get("name")}
    _flat({"args": model.get("args", {}), "train": config.get("train", {}), "windows": config.get("windows", {})}, out)
    init = config.get("init_from")
    if init:
        out["init_from"] = init.get("run") if isinstance(init, dict) else init
    fusion = (config.get("inference") or {}).get("heading_fusion_s")
    if fusion is not None:  # the speeds walked along the phone's heading (ckanio/eval/heading_fusion.py)
        out["heading_fusion_s"] = fusion
    return out


def matrix_settings(matrix: dict) -> dict:
    """The settings of a matrix (matrix.json) that are the same method for every cell: training, windows,
    per-method overrides, input treatment, LR tuning."""
    rest = {k: v for k, v in matrix.items() if k not in NOT_THE_MATRIX and k not in ("train", "windows", "model_args")}
    out = _flat({"args": matrix.get("model_args", {}), "train": matrix.get("train", {}),
                 "windows": matrix.get("windows", {})})
    for k, v in rest.items():
        out[k if k not in out else f"matrix.{k}"] = _value(v)
    return out


def differing(settings: list[dict]) -> list[str]:
    """The setting names whose value is not the same in all of ``settings`` (in first-seen order)."""
    names = list(dict.fromkeys(k for s in settings for k in s))
    return [k for k in names if len({json.dumps(s.get(k), sort_keys=True) for s in settings}) > 1]


def _show(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return json.dumps(v) if isinstance(v, (dict, list)) else str(v)


def method_labels(configs: dict[Any, dict]) -> dict[Any, str]:
    """A label per configuration: ``model`` alone where the model has one configuration, else
    ``model (k=v, ...)`` with the settings that differ between that model's configurations."""
    by_model: dict[str, list] = {}
    for key, s in configs.items():
        by_model.setdefault(s.get("model"), []).append(key)
    labels = {}
    for model, keys in by_model.items():
        names = differing([configs[k] for k in keys])
        for k in keys:
            detail = ", ".join(f"{n}={_show(configs[k].get(n))}" for n in names if n != "model")
            labels[k] = f"{model} ({detail})" if detail else str(model)
    return labels


def settings_key(settings: dict) -> str:
    return json.dumps(settings, sort_keys=True)
