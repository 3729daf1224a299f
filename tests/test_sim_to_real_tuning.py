"""benchmarks/sim_to_real.py's LR choice at the v4 study's budget: the study's rule (ckanio/study/tuning.py) on
3-epoch true prefixes of the seed-0 run, read from each prefix's validation losses only."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import sim_to_real  # noqa: E402


def fake_train(calls, val_by_lr):
    def train(run: Path, *args: str) -> None:
        calls.append(args)
        lr = float(args[args.index("--lr") + 1])
        run.mkdir(parents=True)
        rows = [f"{e},0.5,{v}" for e, v in enumerate(val_by_lr[lr], 1)]
        (run / "history.csv").write_text("epoch,train_loss,val_loss\n" + "\n".join(rows) + "\n")
    return train


@pytest.mark.parametrize("vals, chosen", [
    ({3e-4: [0.30, 0.20], 1e-3: [0.25, 0.10], 3e-3: [0.40, 0.15]}, 1e-3),   # the best alone
    ({3e-4: [0.30, 0.105], 1e-3: [0.25, 0.10], 3e-3: [0.40, 0.15]}, 3e-4),  # tied within TUNE_TIE: the smaller
    ({3e-4: [0.30, 0.20], 1e-3: [float("nan")] * 2, 3e-3: [0.40, 0.11]}, 3e-3),  # a diverged LR loses
    ({3e-4: [0.10, 0.30], 1e-3: [0.20, 0.20], 3e-3: [0.40, 0.25]}, 3e-4),  # the best epoch, not the last
])
def test_tune_lr_follows_the_rule(tmp_path, monkeypatch, vals, chosen):
    calls: list = []
    monkeypatch.setattr(sim_to_real, "train", fake_train(calls, vals))
    lr, table = sim_to_real.tune_lr(tmp_path, "ckanio-v4", ["--model", "ckanio", "--seed", "0"], tuple(vals), 16)
    assert lr == chosen
    assert set(table) == {f"{x:g}" for x in vals}
    for args in calls:  # a true prefix: 3 epochs of the 16-epoch cosine
        assert args[args.index("--epochs") + 1] == "3" and args[args.index("--schedule-epochs") + 1] == "16"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"ckanio-v4-tune-lr_{x:g}" for x in vals)


def test_each_loss_trains_the_model_and_options_it_names():
    """The NLL needs a sigma output: CKANIO's NLL runs train ckanio-sigma (the same network with a log-sigma output),
    the models that have one keep their own; "nll-warmupN" is TLIO's recipe, N epochs of MSE first."""
    assert sim_to_real.loss_model("ckanio", "nll") == "ckanio-sigma"
    assert sim_to_real.loss_model("ckanio", "nll-warmup2") == "ckanio-sigma"
    assert sim_to_real.loss_model("tlio", "nll") == "tlio"
    assert sim_to_real.loss_model("ckanio", "displacement") == "ckanio"
    assert sim_to_real.loss_args("nll-warmup2") == ["--loss", "nll", "--nll-warmup-epochs", "2"]
    assert sim_to_real.loss_args("speed-heading") == ["--loss", "speed-heading"]
    with pytest.raises(ValueError):
        sim_to_real.loss_args("nll-warmupx")


def test_each_variant_trains_the_losses_it_is_compared_on():
    """Every --losses for the first model and the amplitude and polar variants (the polar head has no sigma: no
    NLL), MSE for the frame, the other models and PDR; the polar head's options are the model's own."""
    losses = ("mse", "speed-heading", "nll")
    assert sim_to_real.method_losses("ckanio", None, "ckanio", losses) == losses
    assert sim_to_real.method_losses("ckanio", "amplitude", "ckanio", losses) == losses
    assert sim_to_real.method_losses("ckanio", "polar", "pdr", losses) == ("mse", "speed-heading")
    assert sim_to_real.method_losses("ckanio", "frame+polar", "pdr", losses) == ("mse", "speed-heading")
    for model, wrapper in (("ckanio", "frame"), ("ronin-resnet", None), ("pdr", None)):
        assert sim_to_real.method_losses(model, wrapper, "ckanio", losses) == ("mse",)
    assert sim_to_real.WRAPPER_ARGS["frame+polar"][-2:] == ("head", "polar")
    assert sim_to_real.WRAPPER_ARGS["frame+polar"].count("--model-args") == 1   # one option, its pairs continued


def _earlier(tmp_path, budget, walks=None):
    seeds = {s: {"w1": {"path_ratio": 0.5, "ate_yaw_aligned_m": 2.0 + int(s)}} for s in "012"}
    d = {"budget": budget, "real_walks": walks or f"oxiod:{sim_to_real.REAL.relative_to(sim_to_real.ROOT.parent)}",
         "methods": {"standing still": {"walks": {"w1": {"path_ratio": 0.0, "ate_yaw_aligned_m": 9.0}}},
                     "ckanio / synthetic v4": {"walks": sim_to_real.seed_mean(seeds), "seeds": seeds}}}
    f = tmp_path / "earlier.json"
    f.write_text(__import__("json").dumps(d))
    return f


def test_earlier_runs_join_only_at_the_same_budget_and_walks(tmp_path):
    budget = {"synthetic_walks": 120, "epochs": 16, "windows_per_epoch": 10_000, "lr_grid": [3e-4, 1e-3],
              "val_windows": 3000}
    methods = sim_to_real.read_earlier(_earlier(tmp_path, budget), budget)
    assert methods["ckanio / synthetic v4"]["from"] == "earlier.json"
    with pytest.raises(ValueError, match="earlier.json: measured at budget"):
        sim_to_real.read_earlier(_earlier(tmp_path, {**budget, "epochs": 4}), budget)
    with pytest.raises(ValueError, match="not this run's"):
        sim_to_real.read_earlier(_earlier(tmp_path, budget, walks="oxiod:elsewhere"), budget)
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(ValueError, match="bad.json: not a sim_to_real JSON"):
        sim_to_real.read_earlier(bad, budget)


def test_earlier_methods_are_compared_seed_paired_and_this_runs_rows_win(tmp_path):
    budget = {"synthetic_walks": 120, "epochs": 16, "windows_per_epoch": 10_000, "lr_grid": None, "val_windows": None}
    earlier = sim_to_real.read_earlier(_earlier(tmp_path, budget), budget)
    seeds = {s: {"w1": {"path_ratio": 0.7, "ate_yaw_aligned_m": 1.0 + int(s)}} for s in "012"}
    ours = {"standing still": {"walks": {"w1": {"path_ratio": 0.0, "ate_yaw_aligned_m": 5.0}}},
            "ckanio nll / synthetic v4": {"walks": sim_to_real.seed_mean(seeds), "seeds": seeds}}
    merged = sim_to_real.merge_earlier(ours, earlier)
    assert list(merged) == ["standing still", "ckanio nll / synthetic v4", "ckanio / synthetic v4"]
    assert merged["standing still"]["walks"]["w1"]["ate_yaw_aligned_m"] == 5.0  # this run's row kept
    rows = {(c["method"], c.get("baseline")): c for c in sim_to_real.comparisons(merged)}
    c = rows[("ckanio nll / synthetic v4", "ckanio / synthetic v4")]
    assert c["ratio"] == pytest.approx((1 + 2 + 3) / (2 + 3 + 4))  # mean over seeds, paired by seed
    assert rows[("ckanio / synthetic v4", "standing still")]["ratio"] == pytest.approx(3.0 / 5.0)


def test_worlds_name_a_version_and_optionally_the_hand_only():
    from ckanio.data.synthetic.generate import SynthConfig
    assert sim_to_real.world_config("v1") == SynthConfig.v1(duration_s=120.0)
    assert sim_to_real.world_config("v4") == SynthConfig.of(4, duration_s=120.0)
    hand = sim_to_real.world_config("v4-handheld")
    assert hand.placements == ("handheld",) and hand.version == 4
    with pytest.raises(ValueError, match="'v4-pocket'"):
        sim_to_real.world_config("v4-pocket")


def test_real_walks_are_inferred_once_per_orientation_and_fusion(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(sim_to_real, "sh", lambda *a: calls.append(a))
    run = tmp_path / "ckanio-amp-polar-v6-speed-heading"
    out = sim_to_real.infer_real(tmp_path, run, run.name, "oxiod-mag", 15.0)
    assert out == tmp_path / f"{run.name}-oxiod-mag-fused15"
    assert calls == [("infer", str(run), "--data", f"oxiod-mag:{sim_to_real.REAL}", "--heading-fusion", "15",
                      "--out", str(out))]
    assert sim_to_real.infer_real(tmp_path, run, run.name) == tmp_path / f"{run.name}-oxiod"  # the default kind
    (out / "metrics.json").parent.mkdir(parents=True)
    (out / "metrics.json").write_text("{}")
    sim_to_real.infer_real(tmp_path, run, run.name, "oxiod-mag", 15.0)  # there already: not run again
    assert len(calls) == 2
    # --amplitude-polar MODEL: the polar head reading amplitude-normalised windows
    assert sim_to_real.WRAPPER_ARGS["amplitude+polar"] == ("--model-args", "amplitude", "normalized", "head", "polar")
    # --walk-amplitude-polar MODEL [--walk-amplitude-horizon S]: the walker's amplitude out, an input setting
    w30, w120 = (sim_to_real.walk_amplitude_wrapper(h) for h in (30.0, 120.0))
    assert (w30, sim_to_real.wrapper_tag(w30)) == ("walk amplitude+polar", "-walkamp-polar")
    assert sim_to_real.wrapper_args(w30) == ("--model-args", "head", "polar", "--amplitude-horizon-s", "30")
    assert (w120, sim_to_real.wrapper_tag(w120)) == ("walk amplitude 120 s+polar", "-walkamp120-polar")
    assert sim_to_real.wrapper_args(w120)[-2:] == ("--amplitude-horizon-s", "120")
    # --walk-bounce-polar MODEL: the window's bounce against the walker's (a model argument on an input setting)
    assert sim_to_real.wrapper_tag("walk bounce+polar") == "-bounce-polar"
    assert sim_to_real.wrapper_args("walk bounce+polar") == (
        "--model-args", "amplitude", "bounce", "head", "polar", "--amplitude-horizon-s", "30", "--amplitude-axes",
        "vertical")
    assert sim_to_real.wrapper_args("device amplitude+polar") == (
        "--model-args", "frame", "device", "amplitude", "normalized", "head", "polar")
    assert sim_to_real.wrapper_tag("device amplitude+polar") == "-device-amp-polar"
    assert sim_to_real.wrapper_args("frame") == sim_to_real.WRAPPER_ARGS["frame"] and sim_to_real.wrapper_args(None) == ()


def test_a_window_is_a_setting_of_the_method_with_its_own_rows_and_runs(tmp_path, monkeypatch):
    """--windows: each learned method trained at each window (its option, ", 2-s window" in its row, "-w400" in its run
    folder); the preset's 200 samples keep the labels and folders earlier JSONs and runs have; PDR trains once."""
    import argparse
    assert sim_to_real.window_arg("400") == 400 and sim_to_real.window_arg("200") is None
    for bad in ("4x", "-400", "4"):
        with pytest.raises(argparse.ArgumentTypeError, match=repr(bad)):
            sim_to_real.window_arg(bad)
    assert (sim_to_real.window_args(None), sim_to_real.window_label(None), sim_to_real.window_tag(None)) == ([], "", "")
    assert sim_to_real.window_args(800) == ["--window", "800"]
    assert sim_to_real.window_label(400) == ", 2-s window" and sim_to_real.window_label(300) == ", 1.5-s window"
    assert sim_to_real.window_tag(400) == "-w400"
    trained = []

    def fake_train(run: Path, *args: str) -> None:
        trained.append((run.name, args))
    monkeypatch.setattr(sim_to_real, "train", fake_train)
    monkeypatch.setattr(sim_to_real, "infer_real", lambda work, run, tag, *a, **k: run)
    monkeypatch.setattr(sim_to_real, "per_walk", lambda run: {"w1": {"path_ratio": 1.0, "ate_yaw_aligned_m": 1.0}})
    still = {"w1": {"path_ratio": 0.0, "ate_yaw_aligned_m": 2.0}}
    monkeypatch.setattr(sim_to_real, "standing_still", lambda run: still)
    monkeypatch.setattr(sim_to_real.json, "loads", lambda text: {"mean": {"ate_m": 1.0}})
    monkeypatch.setattr(Path, "read_text", lambda self: "{}")
    monkeypatch.setattr("ckanio.data.synthetic.generate.write_dataset", lambda *a, **k: None)
    rows = sim_to_real.synthetic_runs(tmp_path, ["pdr"], ["v6"], ("speed-heading",), (0, 1), rig=False,
                                      wrapped={"amplitude+polar": ("ckanio",)}, windows=(None, 400))
    assert sorted(r for r, _ in trained) == sorted([
        "pdr-v6", "ckanio-amp-polar-v6-speed-heading", "ckanio-amp-polar-v6-speed-heading-s1",
        "ckanio-amp-polar-v6-speed-heading-w400", "ckanio-amp-polar-v6-speed-heading-w400-s1"])
    for run, args in trained:
        assert ("--window" in args) == run.startswith("ckanio-amp-polar-v6-speed-heading-w400")
        if "--window" in args:
            assert args[args.index("--window") + 1] == "400"
    assert {"ckanio + amplitude+polar speed-heading / synthetic v6",
            "ckanio + amplitude+polar speed-heading, 2-s window / synthetic v6", "pdr / synthetic v6"} <= set(rows)
