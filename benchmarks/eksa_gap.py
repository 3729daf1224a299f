"""How far EKSA's finite map is from the kernel it approximates, exp(rho^2).

For random Gaussian queries/keys (C = 128, L = 25) and, given a run folder, for the real
projections Q, K of that model on its test windows, prints for each truncation order N:
- ``paper_map``: relative RMS error of <f(q), f(k)> (the paper's element-wise map) vs exp(rho^2);
- ``taylor``: the same for the true truncation sum_{n<=N} rho^2n / n! (an exact map of order N);
- ``attn_gap``: max |row-normalised paper map - row-normalised exp(rho^2)| over attention entries;
- ``uniform_gap``: max |row-normalised paper map - 1/L|, i.e. how far from plain averaging it is.
Writes benchmarks/eksa_gap.json.

    python benchmarks/eksa_gap.py [--run sessions/<run>]
"""

from __future__ import annotations

import argparse
import json
import sys as _sys
from pathlib import Path
from pathlib import Path as _Path

import torch

from ckanio.models.layers.eksa import eksa_map, exact_map, kernel_gap

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)


def gaps(q: torch.Tensor, k: torch.Tensor) -> dict:
    out = {}
    for order in (1, 2, 3, 4):
        g = kernel_gap(q, k, order)
        a, exact = eksa_map(q, k, order), exact_map(q, k)
        g["attn_gap"] = float((a - exact).abs().max())
        g["uniform_gap"] = float((a - 1.0 / a.shape[-1]).abs().max())
        out[order] = g
    return out


def run_qk(run: Path, max_windows: int = 256) -> tuple[torch.Tensor, torch.Tensor]:
    from ckanio.storage.run_folder import load_model, read_predictions

    model = load_model(run)
    xs = []
    for pred in read_predictions(run).values():
        for s in pred["window_start"][:: max(1, len(pred["window_start"]) // 64)]:
            xs.append(torch.from_numpy(pred["features"][s:s + 200].T.copy()))
    x = torch.stack(xs[:max_windows])
    with torch.no_grad():
        h = model.backbone(x).transpose(1, 2)
        return model.eksa.q(h), model.eksa.k(h)


def main(run: Path | None = None) -> dict:
    torch.manual_seed(0)
    results = {"random_gaussian_C128_L25": gaps(torch.randn(8, 25, 128), torch.randn(8, 25, 128))}
    if run is not None:
        results[f"trained:{run}"] = gaps(*run_qk(run))
    for name, res in results.items():
        print(name)
        for order, g in res.items():
            print(f"  order {order}: paper_map rel. error {g['paper_map']:8.2f}  taylor rel. error {g['taylor']:.2e}  "
                  f"attention gap to exp(rho^2) {g['attn_gap']:.2e}  gap to uniform {g['uniform_gap']:.2e}")
    Path(__file__).with_name("eksa_gap.json").write_text(json.dumps(stamp(results), indent=2))
    return results


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", type=Path)
    main(p.parse_args().run)
