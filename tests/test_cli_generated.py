"""The train/demo/reproduce command lines are generated from the config dataclasses: every field
is there with its default, a changed dataclass default changes the CLI, presets are named
deltas; and a model registered in a test shows up in reproduce, the table and the viewer."""

from __future__ import annotations

import dataclasses
import re
import typing

import pytest

from ckanio.config.presets import PRESETS
from ckanio.config.train import TrainConfig
from workbench import cli as cli_config


def leaves(cls, obj, flat: bool = False) -> dict[str, object]:
    """Flag name -> default for every CLI-visible leaf field of a command dataclass (markers read
    from the type hints; OmitArgPrefixes propagates to the nested fields, as in tyro)."""
    import tyro

    hints = typing.get_type_hints(cls, include_extras=True)
    out = {}
    for f in dataclasses.fields(cls):
        value = getattr(obj, f.name)
        marks = getattr(hints[f.name], "__metadata__", ())
        if tyro.conf.Suppress in marks or tyro.conf.Positional in marks:  # positionals have no --flag
            continue
        if dataclasses.is_dataclass(value):
            inner = flat or tyro.conf.OmitArgPrefixes in marks
            for k, v in leaves(type(value), value, inner).items():
                out[k if inner else f"{f.name.replace('_', '-')}.{k}"] = v
        else:
            out[f.name.replace("_", "-")] = value
    return out


def help_text(capsys, command: str, *extra: str) -> str:
    with pytest.raises(SystemExit) as e:
        cli_config.parse(command, [*extra, "--help"])
    assert e.value.code in (0, None)
    text = capsys.readouterr().out
    text = re.sub(r"[│╭╮╰╯─]", " ", text)
    return re.sub(r"\s+", " ", text)


def shown(v) -> str:
    if isinstance(v, (dict, tuple, list)) and not v:
        return ""
    if v == "":  # tyro quotes an empty string
        return "''"
    return str(v)


@pytest.mark.parametrize("command", list(cli_config.PRESET_COMMANDS))
def test_every_field_is_in_help_with_its_default(capsys, monkeypatch, command):
    monkeypatch.setenv("COLUMNS", "100")
    text = help_text(capsys, command)
    expected = leaves(cli_config.COMMANDS[command], cli_config.defaults(command))
    assert "epochs" in expected and "window" in expected and "history" not in expected
    for flag, default in expected.items():
        if "MISSING" in repr(default):  # a required option
            assert re.search(rf"--{re.escape(flag)} \S+ .*?\(required\)", text), flag
            continue
        if default == () and re.search(rf"--{re.escape(flag)} \S+ [^(]*\(repeatable\)", text):  # empty append list
            continue
        m = re.search(rf"--{re.escape(flag)}[ ,](.*?)\(default: ([^)]*)\)", text)
        assert m, f"--{flag} missing from `workbench {command} --help`"
        other = re.search(r"--[a-z][a-z.-]* (STR|INT|FLOAT|PATH|\{|\[)|--[a-z][a-z.-]*, --no-", m.group(1))
        assert not other, (flag, "the default found belongs to another option", other.group(0))
        assert m.group(2).strip() == shown(default), (flag, m.group(2), default)


def test_all_train_settings_can_be_set():
    names = {f.name for f in dataclasses.fields(TrainConfig)}
    argv = []
    values = {"epochs": 7, "batch_size": 33, "lr": 0.003, "weight_decay": 0.01, "patience": 4, "lr_patience": 2,
              "lr_factor": 0.25, "windows_per_epoch": 99, "val_windows": 11, "protocol": "sequence", "seq_window": 300,
              "seq_stride": 50, "loss": "nll", "nll_warmup_epochs": 2, "seed": 5, "device": "cpu",
              "compile": "on", "precision": "bf16", "lr_schedule": "cosine", "input_treatment": "as-published",
              "schedule_epochs": 9, "warmup_steps": 12, "grad_clip": 0.5, "xy_stats": "pooled", "health_every": 7,
              "stop_levelled": 0.05, "stop_min_epochs": 6, "displacement_windows": 4}
    assert set(values) | {"augment_yaw", "epoch_snapshots"} == names
    for k, v in values.items():
        argv += [f"--{k.replace('_', '-')}", str(v)]
    t = cli_config.parse("train", [*argv, "--no-augment-yaw", "--no-epoch-snapshots"]).experiment.train
    assert dataclasses.asdict(t) == {**values, "augment_yaw": False, "epoch_snapshots": False}


def test_a_changed_dataclass_default_changes_the_cli(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    names = [f.name for f in dataclasses.fields(TrainConfig)]
    defaults = list(TrainConfig.__init__.__defaults__)
    defaults[names.index("patience")] = 17
    monkeypatch.setattr(TrainConfig.__init__, "__defaults__", tuple(defaults))
    assert cli_config.parse("train", []).experiment.train.patience == 17
    assert re.search(r"--patience INT .*?\(default: 17\)", help_text(capsys, "train"))


def test_presets_are_deltas_on_the_dataclass_defaults():
    for name, delta in PRESETS.items():
        t = cli_config.parse("train", ["--preset", name]).experiment.train
        assert dataclasses.asdict(t) == {**dataclasses.asdict(TrainConfig()), **delta}
    assert cli_config.parse("demo", []).experiment.train.epochs == PRESETS["demo"]["epochs"]
    t = cli_config.parse("reproduce", ["--out", "x", "--preset", "reduced", "--epochs", "2"]).train
    assert t.epochs == 2 and t.lr == PRESETS["reduced"]["lr"]  # a given option overrides the preset


def test_the_demo_trains_its_method_under_the_demo_preset_and_train_keeps_the_plain_defaults():
    """ckanio/config/demo.py: the demo's loss, window, wrappers and world; a given option wins; the preset is its budget."""
    from ckanio.config.demo import DEMO_MODEL_ARGS, with_demo_model_args
    a = cli_config.parse("demo", [])
    cfg = with_demo_model_args(a.experiment)
    assert (cfg.train.loss, cfg.windows.window, a.synthetic.version) == ("speed-heading", 400, 6)
    assert cfg.model_args == DEMO_MODEL_ARGS == {"amplitude": "normalized", "head": "polar"}
    assert {k: getattr(cfg.train, k) for k in PRESETS["demo"]} == PRESETS["demo"]
    b = cli_config.parse("demo", ["--preset", "reduced", "--loss", "mse", "--window", "200", "--model-args", "head",
                                  "vector", "channels", "[8,16,16]"])
    cfg = with_demo_model_args(b.experiment)
    assert (cfg.train.loss, cfg.windows.window, cfg.train.epochs) == ("mse", 200, PRESETS["reduced"]["epochs"])
    assert cfg.model_args == {"amplitude": "normalized", "head": "vector", "channels": [8, 16, 16]}
    assert cli_config.parse("demo", ["--preset", "standard"]).experiment.train.loss == "speed-heading"
    t = cli_config.parse("train", [])
    assert (t.experiment.train.loss, t.experiment.windows.window, t.experiment.model_args) == ("mse", 200, {})


def test_model_args_take_json_values():
    cfg = cli_config.parse("train", ["--model-args", "channels", "[8,16,16]", "chebyshev", "recurrence",
                                     "head_hidden", "16"]).experiment
    assert cfg.model_args == {"channels": [8, 16, 16], "chebyshev": "recurrence", "head_hidden": 16}


def test_a_model_registered_here_shows_up_everywhere(tmp_path, tiny_dataset, capsys):
    import torch.nn as nn

    from ckanio.models.registry import register_model, unregister_model
    from ckanio.study.matrix import default_methods
    from workbench.cli import main
    from workbench.viewer.data import ViewerData

    class MeanLinear(nn.Module):
        def __init__(self, in_channels=6, out_dim=2, window=200):
            super().__init__()
            self.lin = nn.Linear(in_channels, out_dim)

        def forward(self, x):
            return self.lin(x.mean(-1))

    register_model("test-mean-linear", display="Mean Linear", group="comparison", cost_rank=1,
                   table_order=5)(lambda **kw: MeanLinear(**kw))
    try:
        assert "test-mean-linear" in default_methods()
        out = tmp_path / "m"
        rc = main(["reproduce", "--out", str(out), "--data", f"ronin:{tiny_dataset}", "--methods", "test-mean-linear",
                   "--no-gravity-column", "--epochs", "1", "--windows-per-epoch", "64", "--batch-size", "32",
                   "--val-windows", "32", "--stride", "40", "--quiet"])
        assert rc == 0, capsys.readouterr().err
        md = (out / "table" / "table1.md").read_text()
        assert "| Mean Linear |" in md
        data = ViewerData([out])
        assert data.labels == ["test-mean-linear"]
    finally:
        unregister_model("test-mean-linear")


def test_an_options_help_is_its_docstring_in_one_paragraph():
    """tyro 1.0.17 kept every indented continuation line of a field docstring as a line break (the help broke
    mid-sentence); workbench/cli/parsing.py dedents before tyro joins the lines. A line that opens a list stays one."""
    import tyro._docstrings as docstrings

    from workbench.cli.parsing import _reflowed
    from workbench.cli.runs import EnsembleArgs
    assert _reflowed("Read it\n    at four turns;\n    - a list item\n    stays.") == "Read it at four turns;\n- a list item stays."
    text = docstrings.get_field_docstring(EnsembleArgs, "rotations", ())
    assert "\n" not in text and "all averaged (frame averaging: the speed" in text, text
