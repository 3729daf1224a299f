"""A model read at its turns and their mirrors (ckanio/models/ensemble.py ``mirrors``, `workbench ensemble RUN
--rotations K --mirrors`): the mirror against its matrix (the gyro a pseudo-vector), the average equivariant under
every element of the dihedral group where the turns alone are not under a mirror, the folder and its label, and what
the demo's scoring reads at the same setting."""

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch
from conftest import TINY_MODEL

from ckanio.models.ensemble import EnsembleModel, reading, turned, turned_back
from ckanio.models.registry import create_model
from ckanio.storage.run_folder import load_model, read_config

ROOT = Path(__file__).resolve().parents[1]
S = torch.diag(torch.tensor([1.0, -1.0, 1.0]))


def rz(theta: float) -> torch.Tensor:
    c, s = math.cos(theta), math.sin(theta)
    return torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_the_mirror_flips_y_of_vectors_and_the_gyro_as_a_pseudo_vector():
    x = torch.randn(4, 9, 30)
    got = turned(x, 0.4, mirrored=True)
    g = rz(0.4) @ S                                                   # the mirror first, then the turn; det -1
    torch.testing.assert_close(got[:, 0:3], -torch.einsum("ij,bjt->bit", g, x[:, 0:3]))   # w -> det(G) G w
    for k in (1, 2):                                                  # acc and a device axis: v -> G v
        torch.testing.assert_close(got[:, 3 * k:3 * k + 3], torch.einsum("ij,bjt->bit", g, x[:, 3 * k:3 * k + 3]))
    w = x[:, 0:3, 0]                                                  # a left turn (w_z > 0) becomes a right one
    assert torch.equal(torch.sign(got[:, 2, 0]), -torch.sign(w[:, 2]))
    v = torch.randn(5, 3)
    torch.testing.assert_close(turned_back(v, 0.4, True), v @ g)      # G^T v (G^-1 = G^T), row-wise
    torch.testing.assert_close(turned_back(v @ g.T, 0.4, True), v)


def test_the_average_over_turns_and_mirrors_is_equivariant_under_a_mirror_where_turns_alone_are_not():
    torch.manual_seed(1)
    member = create_model("ckanio", **TINY_MODEL, head="polar").eval()
    both, turns = EnsembleModel([member], 4, mirrors=True).eval(), EnsembleModel([member], 4).eval()
    x = torch.randn(5, 6, 200)
    with torch.no_grad():
        for j, m in ((0, True), (1, True), (3, False)):
            th = 2 * math.pi * j / 4
            g = (rz(th) @ S if m else rz(th))[:2, :2]
            torch.testing.assert_close(both(turned(x, th, m)), both(x) @ g.T, rtol=1e-4, atol=1e-5)   # G v(x)
        gap = (turns(turned(x, 0.0, True)) - turns(x) @ S[:2, :2].T).abs().max()
        assert gap > 1e-3                                             # the turns alone do not average the mirror out
    assert reading(4, True) == " at 4 rotations and their mirrors" and reading(1, True) == " and its mirror"
    assert reading(4) == " at 4 rotations" and reading(1) == ""


def test_one_run_read_mirrored_is_a_folder_and_the_demo_s_scoring_reads_the_same(tiny_run, tiny_dataset, tmp_path):
    from ckanio.deploy.infer import infer_dataset, score_walks
    from workbench.run_view import run_label
    out = tmp_path / "rot2m"
    r = subprocess.run([sys.executable, "-m", "workbench", "ensemble", str(tiny_run), "--rotations", "2", "--mirrors",
                        "--out", str(out), "--quiet"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "a seed ensemble of 1 run at 2 rotations and their mirrors" in r.stdout
    config = read_config(out)
    assert config["model"]["args"]["mirrors"] is True and run_label(config) == "ensemble of 1 at 2 rotations and their mirrors"
    model, member = load_model(out), load_model(tiny_run)
    x = torch.randn(3, 6, 200)
    with torch.no_grad():
        want = torch.stack([turned_back(member(turned(x, th, m)), th, m) for th in (0.0, math.pi)
                            for m in (False, True)]).mean(0)
        torch.testing.assert_close(model(x), want, rtol=1e-4, atol=1e-5)
    data = f"ronin:{tiny_dataset}"
    infer_dataset(out, data, tmp_path / "inferred", backend="torch", quiet=True, heading_fusion_s="walk")
    with open(tmp_path / "inferred" / "metrics.csv", newline="") as f:
        folder = {r["sequence"]: float(r["ate_yaw_aligned_m"]) for r in csv.DictReader(f)}
    mine = {r["name"]: r["heading_fusion"]["ate_yaw_aligned_m"]
            for r in score_walks(tiny_run, data, None, "walk", rotations=2, mirrors=True)}
    assert set(mine) == set(folder)
    np.testing.assert_allclose([mine[k] for k in sorted(mine)], [folder[k] for k in sorted(folder)], rtol=1e-4)
    alone = subprocess.run([sys.executable, "-m", "workbench", "ensemble", str(tiny_run), "--mirrors", "--out",
                            str(tmp_path / "m"), "--quiet"], capture_output=True, text=True, cwd=ROOT)
    assert alone.returncode == 0 and "1 run and its mirror" in alone.stdout, alone.stderr
