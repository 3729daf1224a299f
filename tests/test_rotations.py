"""An ensemble read at rotations about gravity (ckanio/models/ensemble.py ``rotations``, `workbench ensemble RUN
--rotations K`): the turns against a rotation matrix, the model's equivariance under its K turns whatever its members
(and a member alone is not), an equivariant member left as it is, one run's folder scoring the average of its turned
reads, the ONNX export, and the refusals."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import TINY_MODEL

from ckanio.engine.ensemble import build_ensemble
from ckanio.models.ensemble import EnsembleModel, turned, turned_back
from ckanio.models.registry import create_model
from ckanio.storage.run_folder import load_model, read_config, read_predictions
from ckanio.utils.errors import UsageError

ROOT = Path(__file__).resolve().parents[1]


def rz(theta: float) -> torch.Tensor:
    c, s = math.cos(theta), math.sin(theta)
    return torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_the_turns_are_rotations_about_z_of_every_vector():
    x = torch.randn(4, 9, 50)
    got = turned(x, 0.7)
    for g in range(3):   # gyro, acc, a third world-frame vector (the device's axis)
        torch.testing.assert_close(got[:, 3 * g:3 * g + 3], torch.einsum("ij,bjt->bit", rz(0.7), x[:, 3 * g:3 * g + 3]))
    v = torch.randn(4, 3)
    torch.testing.assert_close(turned_back(v, 0.7), v @ rz(0.7))          # R^T v, row-wise
    torch.testing.assert_close(turned_back(torch.randn(4, 2), 0.0).shape, torch.Size([4, 2]))


def test_the_average_is_equivariant_under_its_turns_where_a_member_is_not():
    torch.manual_seed(0)
    member = create_model("ckanio", **TINY_MODEL, head="polar").eval()
    avg = EnsembleModel([member], rotations=8).eval()
    x = torch.randn(6, 6, 200)
    with torch.no_grad():
        for j in (1, 3):
            th = 2 * math.pi * j / 8
            want = avg(x) @ rz(th)[:2, :2].T                               # R_j v(x)
            torch.testing.assert_close(avg(turned(x, th)), want, rtol=1e-4, atol=1e-5)
        th = 2 * math.pi / 8
        alone = (member(turned(x, th)) - member(x) @ rz(th)[:2, :2].T).abs().max()
        assert alone > 1e-3                                                # the member alone is not equivariant


class MeanAcc(torch.nn.Module):
    """An equivariant model: the window's mean horizontal acceleration."""
    def forward(self, x):
        return x[:, 3:5].mean(-1)


def test_an_equivariant_member_comes_out_as_it_is_and_channels_must_be_vectors():
    x = torch.randn(3, 6, 40)
    torch.testing.assert_close(EnsembleModel([MeanAcc()], rotations=5)(x), MeanAcc()(x), rtol=1e-5, atol=1e-6)
    with pytest.raises(UsageError, match="not 3-vectors"):
        EnsembleModel([MeanAcc()], rotations=2)(torch.randn(1, 7, 40))
    for bad in (0, 1.5, True):
        with pytest.raises(UsageError, match="positive integer"):
            EnsembleModel([MeanAcc()], rotations=bad)
    with pytest.raises(UsageError, match="at least 2 members, --rotations of at least 2 or --mirrors"):
        EnsembleModel([MeanAcc()], rotations=1)


def test_one_run_read_at_rotations_is_a_run_folder_scoring_the_turned_reads(tiny_run, tmp_path):
    out = tmp_path / "rot4"
    r = subprocess.run([sys.executable, "-m", "workbench", "ensemble", str(tiny_run), "--rotations", "4", "--out",
                        str(out), "--quiet"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "a seed ensemble of 1 run at 4 rotations" in r.stdout
    config = read_config(out)
    assert config["model"]["args"]["rotations"] == 4 and len(config["model"]["args"]["members"]) == 1
    model, member = load_model(out), load_model(tiny_run)
    x = torch.randn(3, 6, 200)
    with torch.no_grad():
        want = torch.stack([turned_back(member(turned(x, k * math.pi / 2)), k * math.pi / 2) for k in range(4)]).mean(0)
        torch.testing.assert_close(model(x), want, rtol=1e-4, atol=1e-5)
    mine, theirs = read_predictions(out), read_predictions(tiny_run)
    for name in mine:     # the same walks, other velocities (the member is not equivariant)
        assert mine[name]["v_pred"].shape == theirs[name]["v_pred"].shape
        assert not np.allclose(mine[name]["v_pred"], theirs[name]["v_pred"], atol=1e-4)
    assert json.loads((out / "metrics.json").read_text())["model"] == "ensemble"
    from workbench.run_view import run_label
    assert run_label(config) == "ensemble of 1 at 4 rotations"
    bad = subprocess.run([sys.executable, "-m", "workbench", "ensemble", str(tiny_run), "--out", str(tmp_path / "x")],
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "--rotations" in bad.stderr and not (tmp_path / "x").exists()
    with pytest.raises(UsageError, match="positive integer"):
        build_ensemble([tiny_run], tmp_path / "y", quiet=True, rotations=0)
    assert not (tmp_path / "y").exists()


def test_scoring_walks_at_rotations_is_the_rotated_folder_inferred(tiny_run, tiny_dataset, tmp_path):
    """What the demo prints for its real walks at K turns (score_walks, in memory) is what `workbench ensemble RUN
    --rotations K` then `workbench infer` on that folder write; the model's own directions differ from the run read
    once, standing still's do not, and K is checked."""
    from ckanio.deploy.infer import infer_dataset, score_walks
    data = f"ronin:{tiny_dataset}"
    out = tmp_path / "rot3"
    build_ensemble([tiny_run], out, quiet=True, rotations=3)
    infer_dataset(out, data, tmp_path / "inferred", backend="torch", quiet=True, heading_fusion_s="walk")
    import csv
    with open(tmp_path / "inferred" / "metrics.csv", newline="") as f:
        folder = {r["sequence"]: {k: float(v) for k, v in r.items() if k != "sequence"} for r in csv.DictReader(f)}
    mine = score_walks(tiny_run, data, None, "walk", rotations=3)
    once = score_walks(tiny_run, data, None, "walk")
    assert {r["name"] for r in mine} == set(folder) and len(mine) >= 2
    for r, o in zip(mine, once):
        for k in ("path_ratio", "ate_yaw_aligned_m"):
            assert r["heading_fusion"][k] == pytest.approx(folder[r["name"]][k], rel=1e-4, abs=1e-6), (r["name"], k)
        assert r["metrics"]["ate_yaw_aligned_m"] != pytest.approx(o["metrics"]["ate_yaw_aligned_m"], rel=1e-6)
        assert r["zero_velocity"] == o["zero_velocity"]
    with pytest.raises(UsageError, match="positive integer"):
        score_walks(tiny_run, data, None, "walk", rotations=0)


def test_the_demo_refuses_bad_rotations_before_writing(tmp_path, capsys):
    from workbench.cli import main
    assert main(["demo", "--real-rotations", "0", "--no-view", "--out", str(tmp_path / "run"),
                 "--data", f"synthetic:{tmp_path / 'data'}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--real-rotations must be a positive integer" in err[0], err
    assert not (tmp_path / "run").exists() and not (tmp_path / "data").exists()


@pytest.mark.slow   # 15 s: the plain ensemble's export is in the default run (tests/test_ensemble.py)
def test_it_exports_to_onnx_and_runs_the_same():
    pytest.importorskip("onnxruntime")
    from ckanio.deploy.backends import Backend
    from ckanio.deploy.onnx_export import onnx_bytes
    torch.manual_seed(1)
    ens = create_model("ensemble", members=[{"name": "ckanio", "args": {**TINY_MODEL, "head": "polar"}}],
                       rotations=2).eval()                 # two turns put every op of the turned graph in it
    b = Backend(ens, "onnxruntime", onnx_model=onnx_bytes(ens, 200))
    x = torch.randn(8, 6, 200)
    with torch.no_grad():
        torch.testing.assert_close(b(x), ens(x), rtol=1e-4, atol=1e-5)


def test_the_direction_bias_finds_a_speed_error_that_follows_the_heading():
    from ckanio.eval.ate_scale import direction_bias
    rng = np.random.default_rng(0)
    heading = np.cumsum(rng.normal(0, 0.05, 3000))                      # laps: every direction, many times
    u = np.column_stack([np.cos(heading), np.sin(heading)])
    speed = rng.uniform(0.6, 1.0, 3000)
    c = np.array([0.03, -0.01])
    planted = (speed + 0.05 + u @ c)[:, None] * u                        # an offset and a bias that follows u
    np.testing.assert_allclose(direction_bias(planted, speed[:, None] * u), c, atol=1e-9)
    noisy = (speed + rng.normal(0, 0.1, 3000))[:, None] * u               # an error that does not follow u
    assert np.hypot(*direction_bias(noisy, speed[:, None] * u)) < 0.01
    with pytest.raises(ValueError, match="moving windows"):
        direction_bias(np.zeros((5, 2)), np.zeros((5, 2)))


def test_the_benchmark_reads_each_run_at_its_rotations_and_pairs_them(tiny_run, tiny_dataset, tmp_path):
    import shutil
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import rotations
    walks = tmp_path / "walks"                                          # two walks of the layout keep it quick
    for name in sorted(p.name for p in tiny_dataset.iterdir() if p.is_dir())[:2]:
        shutil.copytree(tiny_dataset / name, walks / name)
    run = tmp_path / "tiny"
    shutil.copytree(tiny_run, run)
    data, work, out = f"ronin:{walks}", tmp_path / "work", tmp_path / "rot.json"
    import seed_ensemble
    pdr = seed_ensemble.inferred(run, data)             # any inference folder of the walks stands in for PDR here
    assert rotations.main(["--runs", str(run), "--rotations", "1", "--pdr", str(pdr), "--data", data,
                           "--work", str(work), "--out", str(out)]) == 2 and not out.exists()
    assert rotations.main(["--runs", str(run), "--rotations", "2", "4", "--pdr", str(pdr), "--data", data,
                           "--work", str(work), "--out", str(out)]) == 0
    r = json.loads(out.read_text())
    assert set(r["methods"]) == {"alone", "2 rotations", "4 rotations", "pdr along the twist"}
    four = read_config(Path(r["methods"]["4 rotations"]["folders"][0]))
    assert four["model"]["args"]["rotations"] == 4
    for w in r["walks"]:     # alone is its own folder, as infer scored it; each K its own
        assert r["methods"]["alone"]["seeds"][0][w]["ate_yaw_aligned_m"] == pytest.approx(
            r["methods"]["pdr along the twist"]["walks"][w]["ate_yaw_aligned_m"])
        assert r["methods"]["4 rotations"]["walks"][w]["direction_bias_m_s"] >= 0
    names = [c["comparison"] for c in r["comparisons"]]
    assert names[:2] == ["alone / PDR along the twist", "alone / standing still"] and len(names) == 14
    synth = {k: r["methods"][f"{k} rotations"]["synthetic_test_mean_ate_m"] for k in (2, 4)}
    k = r["chosen_rotations"]
    assert k == min(k for k, v in synth.items() if v <= min(synth.values()) * 1.01)
    other = 6 - k                                       # the chosen K against the other, last
    assert names[-2:] == [f"{k} rotations / {other} rotations",
                          f"{k} rotations / {other} rotations, on their synthetic test walks (ATE)"], names
    assert all(c["ci_low"] <= c["ratio"] <= c["ci_high"] for c in r["comparisons"])
    each = r["comparisons"][0]["per_walk"]              # each walk over its seeds, against PDR and standing still
    assert set(each["walks"]) == set(r["walks"]) and each["every_walk"] == "not on every walk"
    assert all(v["ratio"] == 1 and v["verdict"] == "tie" for v in each["walks"].values())   # the run is its PDR
    assert r["comparisons"][1]["per_walk"]["every_walk"] == "undecided"     # one seed against standing still
    assert "per_walk" not in r["comparisons"][4]        # a synthetic comparison: other walks, not named
    assert r["three_seed_blocks"] == [] and r["pooled_win_needs"]["walks_now"] == 2   # one run: no block of 3
    again = tmp_path / "mirrors.json"                   # with --mirrors: the same K's turns reused, then mirrored
    assert rotations.main(["--runs", str(run), "--rotations", "2", "--mirrors", "--pdr", str(pdr), "--data", data,
                           "--work", str(work), "--out", str(again)]) == 0
    m = json.loads(again.read_text())
    assert set(m["methods"]) == {"alone", "2 rotations", "2 rotations and their mirrors", "pdr along the twist"}
    assert m["methods"]["2 rotations"]["seeds"] == r["methods"]["2 rotations"]["seeds"]
    folder = Path(m["methods"]["2 rotations and their mirrors"]["folders"][0])
    assert folder.name == f"rot2m-{run.name}" and read_config(folder)["model"]["args"]["mirrors"] is True
    names = [c["comparison"] for c in m["comparisons"]]
    assert len(names) == 12 and names[7] == "2 rotations and their mirrors / 2 rotations", names
