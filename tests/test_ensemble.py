"""The seed ensemble (ckanio/models/ensemble.py, ckanio/engine/ensemble.py, `workbench ensemble`,
benchmarks/seed_ensemble.py): its velocity is the members' mean, its run folder scores what its members would,
and what is not a seed ensemble is refused with nothing written."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import TINY_MODEL

from ckanio.engine.ensemble import build_ensemble
from ckanio.models.registry import create_model, list_models, model_info
from ckanio.storage.run_folder import load_model, read_config, read_predictions
from ckanio.utils.errors import OutputError, RunError, UsageError

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def seed_runs(tiny_run, tiny_dataset, tmp_path_factory) -> list[Path]:
    """The tiny run and the same method at seed 1."""
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    other = tmp_path_factory.mktemp("seeds") / "tiny-s1"
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args=dict(TINY_MODEL),
                           windows=WindowConfig(stride=20), train=TrainConfig(epochs=2, lr=1e-3, batch_size=64, seed=1))
    run_experiment(cfg, other, quiet=True)
    return [tiny_run, other]


@pytest.fixture(scope="module")
def built(seed_runs, tmp_path_factory) -> tuple[Path, str]:
    """`workbench ensemble` of the two seeds: (its folder, what it printed)."""
    out = tmp_path_factory.mktemp("ens") / "ensemble"
    r = subprocess.run([sys.executable, "-m", "workbench", "ensemble", *map(str, seed_runs), "--out", str(out),
                        "--quiet"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return out, r.stdout


@pytest.fixture(scope="module")
def ensemble_run(built) -> Path:
    return built[0]


def members(n: int, **args) -> list[dict]:
    torch.manual_seed(0)
    return [{"name": "ckanio", "args": {**TINY_MODEL, **args}} for _ in range(n)]


def test_its_velocity_is_the_mean_of_its_members_velocities():
    spec = members(3)
    ens = create_model("ensemble", members=spec).eval()
    x = torch.randn(5, 6, 200)
    with torch.no_grad():
        each = [m(x) for m in ens.members]
        want = (each[0] + each[1] + each[2]) / 3
        assert torch.allclose(ens(x), want, atol=1e-6)
        assert not torch.allclose(each[0], each[1])            # the members differ: a mean of copies proves nothing


def test_polar_members_average_vectors_so_disagreeing_directions_shorten_the_speed():
    ens = create_model("ensemble", members=members(2, head="polar")).eval()
    x = torch.randn(64, 6, 200)
    with torch.no_grad():
        each = torch.stack([m(x) for m in ens.members])
        v = ens(x)
    mean_speed = each.norm(dim=2).mean(0)
    cos = torch.nn.functional.cosine_similarity(each[0], each[1], dim=1)
    assert (v.norm(dim=1) <= mean_speed + 1e-6).all()
    # two vectors of speeds s0, s1 at angle a: |mean| = sqrt(s0^2 + s1^2 + 2 s0 s1 cos a) / 2
    s0, s1 = each[0].norm(dim=1), each[1].norm(dim=1)
    assert torch.allclose(v.norm(dim=1), torch.sqrt(s0 ** 2 + s1 ** 2 + 2 * s0 * s1 * cos) / 2, atol=1e-5)


def test_what_an_ensemble_cannot_be_is_refused():
    with pytest.raises(UsageError, match="built from trained runs"):
        create_model("ensemble")
    with pytest.raises(UsageError, match="at least 2 members"):
        create_model("ensemble", members=members(1))
    with pytest.raises(UsageError, match="canonical frame"):
        create_model("ensemble", members=members(2, frame="canonical"))
    with pytest.raises(UsageError, match="context_windows"):
        create_model("ensemble", members=[members(1)[0], {"name": "rnin", "args": {}}])
    assert "ensemble" not in list_models() and model_info("ensemble").built_from_runs
    assert "ensemble" in list_models(built_from_runs=True)


def test_the_folder_rebuilds_and_scores_the_members_mean(seed_runs, ensemble_run):
    config = read_config(ensemble_run)
    assert config["model"]["name"] == "ensemble" and len(config["model"]["args"]["members"]) == 2
    assert [m["seed"] for m in config["ensemble"]["members"]] == [0, 1]
    assert [m["run"] for m in config["ensemble"]["members"]] == [str(r.resolve()) for r in seed_runs]
    assert config["data"]["split"] == read_config(seed_runs[0])["data"]["split"]
    model = load_model(ensemble_run)
    mine, theirs = read_predictions(ensemble_run), [read_predictions(r) for r in seed_runs]
    for name, r in mine.items():                # the members' own evaluations, averaged by hand
        want = (theirs[0][name]["v_pred"] + theirs[1][name]["v_pred"]) / 2
        np.testing.assert_allclose(r["v_pred"], want, atol=1e-4)
        assert not np.allclose(theirs[0][name]["v_pred"], theirs[1][name]["v_pred"], atol=1e-3)
    x = torch.randn(2, 6, 200)
    with torch.no_grad():
        assert torch.allclose(model(x), (load_model(seed_runs[0])(x) + load_model(seed_runs[1])(x)) / 2, atol=1e-5)
    summary = json.loads((ensemble_run / "metrics.json").read_text())
    assert summary["model"] == "ensemble" and summary["n_sequences"] == len(mine)
    assert not (ensemble_run / "history.csv").exists() and not list(ensemble_run.parent.glob(".tmp-*"))


def test_runs_that_are_not_seeds_of_one_method_are_refused_and_nothing_is_written(seed_runs, two_runs, resnet_run,
                                                                                 tiny_run, tmp_path):
    out = tmp_path / "ens"
    cases = [([tiny_run, resnet_run], RunError, "not a seed of .*differ in model"),
             ([tiny_run, two_runs[1]], UsageError, "two members have seed 0"),
             ([tiny_run, tiny_run], UsageError, "named twice"),
             ([tiny_run], UsageError, "at least 2 members, --rotations of at least 2 or --mirrors"),
             ([tiny_run, tmp_path / "nowhere"], RunError, "does not exist")]
    for runs, error, match in cases:
        with pytest.raises(error, match=match):
            build_ensemble(runs, out, quiet=True)
        assert not out.exists() and not list(tmp_path.glob(".tmp-*"))
    inferred = tmp_path / "inferred"
    shutil.copytree(seed_runs[1], inferred)
    cfg = json.loads((inferred / "config.json").read_text())
    (inferred / "config.json").write_text(json.dumps({**cfg, "inference": {"source_run": "x"}}))
    with pytest.raises(RunError, match="inference folder"):
        build_ensemble([tiny_run, inferred], out, quiet=True)
    theirs = tmp_path / ".tmp-ens2"                       # a run of the user's under the hidden name: never removed
    shutil.copytree(seed_runs[1], theirs)
    with pytest.raises(OutputError, match="nothing was deleted"):
        build_ensemble(seed_runs, tmp_path / "ens2", quiet=True)
    assert (theirs / "checkpoint.pt").is_file() and not (tmp_path / "ens2").exists()
    out.mkdir()
    (out / "mine.txt").write_text("a user's file")
    with pytest.raises(OutputError):
        build_ensemble(seed_runs, out, quiet=True)
    assert [p.name for p in out.iterdir()] == ["mine.txt"]


def test_an_ensemble_is_not_a_member_and_a_folder_holding_a_run_is_not_written_over(seed_runs, ensemble_run):
    with pytest.raises(RunError, match="an ensemble already"):
        build_ensemble([ensemble_run, seed_runs[0]], ensemble_run.parent / "again", quiet=True)
    before = (ensemble_run / "checkpoint.pt").read_bytes()
    with pytest.raises(RunError, match="already holds a run"):
        build_ensemble(seed_runs, ensemble_run, quiet=True)
    assert (ensemble_run / "checkpoint.pt").read_bytes() == before


def test_the_cli_prints_its_table_and_next_steps_and_refuses_training_one(built, tiny_dataset, tmp_path, capsys):
    out, printed = built
    assert "a seed ensemble of 2 runs" in printed and f"workbench infer {out}" in printed and "ensemble" in printed
    from workbench.cli import main
    assert main(["train", "--data", f"ronin:{tiny_dataset}", "--model", "ensemble", "--out", str(tmp_path / "t")]) == 2
    assert "built from trained runs" in capsys.readouterr().err and not (tmp_path / "t").exists()


def test_infer_and_the_viewer_read_it_as_a_run(ensemble_run, tiny_dataset, tmp_path):
    import viser

    from ckanio.deploy.infer import infer_dataset
    from workbench.viewer.data import ViewerData
    from workbench.viewer.session import WorkbenchSession
    out = tmp_path / "ens-inferred"
    infer_dataset(ensemble_run, f"ronin:{tiny_dataset}", out, quiet=True)
    test = read_config(ensemble_run)["data"]["split"]["test"]
    here, there = read_predictions(out), read_predictions(ensemble_run)
    for name in test:                                     # the same walks through infer: the same velocities
        np.testing.assert_allclose(here[name]["v_pred"], there[name]["v_pred"], atol=1e-5)
    import csv

    from ckanio.data.dataset import load_dataset
    from ckanio.deploy.infer import infer_stream
    seq = next(s for s in load_dataset(f"ronin:{tiny_dataset}") if s.name == test[0])
    stream = tmp_path / "stream.csv"                      # the stream's windows are the batch's (the run's stride)
    infer_stream(ensemble_run, ((seq.t[i], seq.gyro[i], seq.acc[i], seq.q_world_device[i]) for i in range(seq.n)),
                 stream, "torch", quiet=True)
    v = np.array([[float(r["vx"]), float(r["vy"])] for r in csv.DictReader(stream.open())])
    batch = there[test[0]]["v_pred"]
    assert len(v) >= len(batch) > 3
    np.testing.assert_allclose(v[:len(batch)], batch, atol=1e-4)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        session = WorkbenchSession(ViewerData([ensemble_run]), server.gui, server.scene)
        assert session.data.runs[0].name == "ensemble of 2"  # its name in the legend and the tables
        layers = session.kan_graph.layer_dd.options     # every member's layers, each named by its member
        assert any(n.startswith("members.0.") for n in layers) and any(n.startswith("members.1.") for n in layers)
        session.close()
    finally:
        server.stop()


def test_the_benchmark_builds_replicates_pairs_them_and_refuses_a_bad_grouping(seed_runs, tiny_dataset, tmp_path):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import seed_ensemble
    copies = []
    for k, run in enumerate(seed_runs, 2):      # the same two models again as seeds 2 and 3: a second replicate
        copy = tmp_path / f"{run.name}-as-s{k}"
        shutil.copytree(run, copy)
        cfg = json.loads((copy / "config.json").read_text())
        (copy / "config.json").write_text(json.dumps({**cfg, "seed": k, "train": {**cfg["train"], "seed": k}}))
        copies.append(copy)
    members = [*seed_runs, *copies]
    walks = tmp_path / "walks"                              # two walks of the layout keep it quick
    for name in sorted(p.name for p in tiny_dataset.iterdir() if p.is_dir())[:2]:
        shutil.copytree(tiny_dataset / name, walks / name)
    work, out, data = tmp_path / "work", tmp_path / "ens.json", f"ronin:{walks}"
    pdr = seed_ensemble.inferred(copies[0], data)          # any inference folder of the walks stands in for PDR here
    assert seed_ensemble.main(["--members", *map(str, members[:3]), "--size", "2", "--pdr", str(pdr), "--data", data,
                               "--work", str(work), "--out", str(out)]) == 2 and not out.exists()
    assert seed_ensemble.main(["--members", *map(str, members[:2]), "--size", "2", "--pdr", str(pdr), "--data", data,
                               "--work", str(work), "--out", str(out)]) == 2 and not out.exists()
    assert seed_ensemble.main(["--members", *map(str, members), "--size", "2", "--pdr", str(pdr), "--data", data,
                               "--work", str(work), "--against", "a stand-in", str(tmp_path / "nowhere"),
                               "--out", str(out)]) == 2 and not out.exists()
    assert seed_ensemble.main(["--members", *map(str, members), "--size", "2", "--pdr", str(pdr), "--data", data,
                               "--work", str(work), "--against", "the copies alone", str(pdr), str(pdr),
                               "--out", str(out)]) == 0
    r = json.loads(out.read_text())
    ens, one, means = (r["methods"][k] for k in ("ensemble of 2", "one model", "ensemble of 2, the speeds' mean"))
    first, second = ens["replicates"]
    assert first == second                                  # replicates of the same members agree exactly
    from ckanio.storage.run_folder import read_metrics
    for row in read_metrics(Path(ens["folders"][0])):       # as its own inference folder scored it
        assert first[row["sequence"]]["ate_yaw_aligned_m"] == pytest.approx(row["ate_yaw_aligned_m"])
    for w in r["walks"]:                                    # the vectors' mean is never longer than the speeds' mean
        assert means["replicates"][0][w]["path_ratio"] >= first[w]["path_ratio"] - 1e-9
        assert one["seeds"][0][w] == one["seeds"][2][w]     # a copy scores as its run
    curve = r["size_curve"]                                 # size 1 is one model; the curve recomputes the built ones
    assert curve["recomputed_minus_built_max_m"] < 1e-6 and list(curve["sizes"]) == ["1", "2", "3", "4"]
    for w in r["walks"]:
        want = np.mean([one["seeds"][k][w]["ate_yaw_aligned_m"] for k in range(4)])
        assert curve["sizes"]["1"]["walks"][w] == pytest.approx(want, abs=1e-6)
    assert [curve["sizes"][k]["subsets"] for k in "1234"] == [4, 6, 4, 1]
    names = [c["comparison"] for c in r["comparisons"]]
    assert names[0] == "ensemble of 2 / PDR along the twist" and len(names) == 7
    against = r["comparisons"][-1]                          # the same walks, the other method's seeds apart
    assert against["comparison"] == "ensemble of 2 / the copies alone" and not against["seeds_paired"]
    assert r["methods"]["the copies alone"]["walks"] == {w: {k: v for k, v in one["seeds"][2][w].items()
                                                             if k != "standing_still_ate_m"} for w in r["walks"]}
    assert all(c["ci_low"] <= c["ratio"] <= c["ci_high"] for c in r["comparisons"])
    assert "matmul_peak_gflops" in json.dumps(r["machine"])


def test_it_exports_to_onnx_and_runs_the_same():
    pytest.importorskip("onnxruntime")
    from ckanio.deploy.backends import Backend
    from ckanio.deploy.onnx_export import onnx_bytes
    ens = create_model("ensemble", members=members(2, head="polar")).eval()
    b = Backend(ens, "onnxruntime", onnx_model=onnx_bytes(ens, 200))
    x = torch.randn(8, 6, 200)
    with torch.no_grad():
        torch.testing.assert_close(b(x), ens(x), rtol=1e-4, atol=1e-5)


def test_record_analyze_and_compare_read_it(ensemble_run, seed_runs, tmp_path, capsys):
    from workbench.cli import main
    assert main(["record", str(ensemble_run), "--out", str(tmp_path / "ens.rrd")]) == 0
    assert (tmp_path / "ens.rrd").read_bytes()[:3] == b"RRF"
    assert main(["analyze", str(ensemble_run), "--out", str(tmp_path / "why")]) == 0
    assert "ensemble" in (tmp_path / "why" / "summary.md").read_text()
    capsys.readouterr()
    assert main(["compare", str(ensemble_run), *map(str, seed_runs)]) == 0
    assert "ensemble" in capsys.readouterr().out
