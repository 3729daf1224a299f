"""The cheaper Chebyshev-KAN convolution (issue 33), each step alone, side by side in one run (2 threads):

1. the basis alone, forward and backward, for each of CKANIO's KAN layer inputs at batch 512: the paper's trig stack
   (cos(n arccos tanh x)), the recurrence stack, and the basis written into the convolution's layout
   (ckanio/models/layers/chebykan_layout.py);
2. one KAN layer, forward + backward, trig against layout (the convolution included; layout also drops T_0);
3. the training step at batch 512 (forward, MSE, backward, Adam), eager: CKANIO with each ``chebyshev`` method and
   RoNIN ResNet, interleaved round by round (this machine's speed drifts 20-40 % within minutes);
4. inference of the inference copy (ckanio/deploy/fold.py) at batch 1024: the former basis (a stack, sliced and
   flattened) against the layout, each called whole and in chunks of TORCH_CHUNK (ckanio/deploy/backends.py),
   beside RoNIN ResNet's; the layout and ResNet both with every convolution channels-last (the default,
   ckanio/deploy/channels_last.py) and in plain NCW (``channels_last.ncw()``); and the two backends ``auto`` chooses
   between (ckanio/deploy/backends.py), torch and compiled, with the compile time and the batches that repay it.

Every figure is a median over rounds, with the fp32 matmul peak measured in the same run (benchmarks/machine.py).
Writes benchmarks/kan_layout.json.

    python benchmarks/kan_layout.py [--rounds 5]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import sys
import time
from pathlib import Path

import torch
import torch.nn.functional as F

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ckanio.deploy.backends import TORCH_CHUNK, Backend  # noqa: E402
from ckanio.deploy.channels_last import ncw  # noqa: E402
from ckanio.deploy.fold import FoldedChebyKANConv1d, inference_copy  # noqa: E402
from ckanio.models import create_model  # noqa: E402
from ckanio.models.layers.chebykan import ChebyKANConv1d, chebyshev_basis, chebyshev_terms  # noqa: E402
from ckanio.models.layers.chebykan_layout import layout_basis, signs  # noqa: E402

LAYERS = {"stem (6 x 200)": (6, 200), "stage 1 (32 x 100)": (32, 100), "stage 2 (64 x 50)": (64, 50),
          "stage 3 (128 x 25)": (128, 25)}
"""CKANIO's KAN layer inputs (channels x length) at the default window of 200."""
METHODS = ("trig", "recurrence", "fused", "layout")


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def interleaved(fns: dict, rounds: int) -> dict:
    """Median seconds per call of each fn, the fns taking turns every round (one warm-up round first)."""
    for f in fns.values():
        f()
    times = {k: [] for k in fns}
    for _ in range(rounds):
        for k, f in fns.items():
            times[k].append(timed(f))
    return {k: statistics.median(v) for k, v in times.items()}


def basis_fns(c: int, length: int, batch: int = 512) -> dict:
    x = torch.randn(batch, c, length, requires_grad=True)

    def stack(method):
        def f():
            b = chebyshev_basis(x, 4, method)[:, :, 1:].flatten(1, 2)
            b.backward(torch.ones_like(b))
        return f

    def layout():
        b = layout_basis(x, 4)
        b.backward(torch.ones_like(b))
    return {"trig stack": stack("trig"), "recurrence stack": stack("recurrence"), "layout": layout}


def layer_fns(c: int, length: int, batch: int = 512) -> dict:
    x = torch.randn(batch, c, length, requires_grad=True)
    out = {}
    for method in ("trig", "layout"):
        layer = ChebyKANConv1d(c, c, 3, 1, 4, method)

        def f(layer=layer):
            y = layer(x)
            y.backward(torch.ones_like(y))
        out[method] = f
    return out


def train_fns(batch: int = 512) -> dict:
    x, y = torch.randn(batch, 6, 200), torch.randn(batch, 2)
    models = {f"ckanio ({m})": create_model("ckanio", chebyshev=m) for m in METHODS}
    models["ronin-resnet"] = create_model("ronin-resnet")
    fns = {}
    for name, model in models.items():
        opt = torch.optim.Adam(model.parameters(), 1e-3)

        def step(model=model, opt=opt):
            opt.zero_grad(set_to_none=True)
            F.mse_loss(model(x), y).backward()
            opt.step()
        fns[name] = step
    return fns


class _FormerFolded(torch.nn.Module):
    """The inference copy's KAN layer as it was before the layout: the basis as a stack, sliced, flattened."""

    def __init__(self, layer: FoldedChebyKANConv1d) -> None:
        super().__init__()
        self.new = layer

    def forward(self, x):
        n = self.new
        b = chebyshev_terms(torch.tanh(x), n.degree)[:, :, 1:]                      # (B, C, n, L): (c, i) order
        w = n.weight.view(n.out_channels, n.degree, n.in_channels, n.kernel_size)   # term-major, signed
        s = torch.tensor(signs(n.degree)[1:])                                       # undo the signs
        w = (w * s.view(1, -1, 1, 1)).transpose(1, 2).reshape(n.out_channels, -1, n.kernel_size)
        y = F.conv1d(b.flatten(1, 2), w, stride=n.stride, padding=n.kernel_size // 2)
        return y + (n.t0_share(x.shape[-1], y) + n.bias[:, None])


def former(model: torch.nn.Module) -> torch.nn.Module:
    import copy
    out = copy.deepcopy(model)
    for m in list(out.modules()):
        for name, child in list(m._modules.items()):
            if isinstance(child, FoldedChebyKANConv1d):
                m._modules[name] = _FormerFolded(child)
    return out


def infer_fns(batch: int = 1024) -> tuple[dict, float]:
    x = torch.randn(batch, 6, 200)
    ck = inference_copy(create_model("ckanio").eval())
    old = former(ck)
    resnet = inference_copy(create_model("ronin-resnet").eval())
    with torch.no_grad():
        err = float((old(x[:64]) - ck(x[:64])).abs().max())

    def whole(m, layout=contextlib.nullcontext):
        def f():
            with layout():
                return m(x)
        return f

    def chunked(m, layout=contextlib.nullcontext):
        def f():
            with layout():
                return [m(x[i:i + TORCH_CHUNK]) for i in range(0, batch, TORCH_CHUNK)]
        return f
    return ({"ckanio, former basis, whole batch": whole(old, ncw), "ckanio, former basis, chunked": chunked(old, ncw),
             "ckanio, layout NCW, whole batch": whole(ck, ncw), "ckanio, layout NCW, chunked": chunked(ck, ncw),
             "ckanio, layout, whole batch": whole(ck), "ckanio, layout, chunked": chunked(ck),
             "ronin-resnet NCW, whole batch": whole(resnet, ncw), "ronin-resnet NCW, chunked": chunked(resnet, ncw),
             "ronin-resnet, whole batch": whole(resnet), "ronin-resnet, chunked": chunked(resnet)}, err)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path(__file__).with_suffix(".json"))
    args = ap.parse_args(argv)
    torch.set_num_threads(2)
    torch.manual_seed(0)
    t0 = time.perf_counter()
    result: dict = {"rounds": args.rounds, "threads": 2, "torch": torch.__version__, "basis": {}, "layer": {}}
    for name, (c, length) in LAYERS.items():
        result["basis"][name] = {k: v * 1e3 for k, v in interleaved(basis_fns(c, length), args.rounds).items()}
        print(f"basis fwd+bwd, batch 512, {name}: " + ", ".join(f"{k} {v:.1f} ms"
                                                               for k, v in result["basis"][name].items()), flush=True)
    for name, (c, length) in list(LAYERS.items())[1:]:
        result["layer"][name] = {k: v * 1e3 for k, v in interleaved(layer_fns(c, length), args.rounds).items()}
        print(f"KAN layer {c}->{c} k3 fwd+bwd, batch 512, {name}: "
              + ", ".join(f"{k} {v:.1f} ms" for k, v in result["layer"][name].items()), flush=True)
    train = interleaved(train_fns(), args.rounds)
    result["train_win_s"] = {k: 512 / v for k, v in train.items()}
    base = result["train_win_s"]["ronin-resnet"]
    result["train_vs_resnet"] = {k: v / base for k, v in result["train_win_s"].items()}
    for k, v in result["train_win_s"].items():
        print(f"training step, batch 512, eager: {k} {v:.0f} windows/s ({v / base:.2f}x ResNet)", flush=True)
    fns, err = infer_fns()
    result["compile_seconds"] = {}
    for name in ("ckanio", "ronin-resnet"):  # what backend "auto" chooses between: torch and compiled, as Backends
        x = torch.randn(1024, 6, 200)
        for kind in ("torch", "compiled"):
            runner = Backend(create_model(name).eval(), kind, batch_size=1024)
            first = timed(lambda runner=runner: runner(x))
            if kind == "compiled":
                result["compile_seconds"][name] = first
            fns[f"{name}, backend {kind}"] = lambda runner=runner, x=x: runner(x)
    with torch.no_grad():
        infer = interleaved(fns, args.rounds)
    result["infer_win_s"] = {k: 1024 / v for k, v in infer.items()}
    result["former_vs_layout_max_abs_difference"] = err
    r = result["infer_win_s"]
    result["infer_ratios"] = {"layout chunked / former whole": r["ckanio, layout, chunked"] / r["ckanio, former basis, whole batch"],
                              "ckanio channels-last / NCW, chunked": r["ckanio, layout, chunked"] / r["ckanio, layout NCW, chunked"],
                              "resnet channels-last / NCW, whole": r["ronin-resnet, whole batch"] / r["ronin-resnet NCW, whole batch"],
                              "ckanio / ronin-resnet, each as the torch backend runs it":
                                  r["ckanio, layout, chunked"] / r["ronin-resnet, chunked"]}
    for name in ("ckanio", "ronin-resnet"):
        c = result["compile_seconds"][name]
        gain = r[f"{name}, backend compiled"] / r[f"{name}, backend torch"]
        per_batch = 1024 / r[f"{name}, backend torch"]
        repaid = c / (per_batch * (1 - 1 / gain)) if gain > 1 else float("inf")
        result["infer_ratios"][f"{name} compiled / torch backend"] = gain
        result.setdefault("compile_repaid_after_batches", {})[name] = repaid if repaid != float("inf") else None
        print(f"backend compiled / torch for {name}: x{gain:.2f}, compile {c:.1f} s, repaid after "
              f"{repaid:.0f} batches of 1024", flush=True)
    for k, v in r.items():
        print(f"inference copy, batch 1024 (chunks of {TORCH_CHUNK}): {k} {v:.0f} windows/s", flush=True)
    result["seconds"] = time.perf_counter() - t0
    stamp(result, threads=2)
    args.out.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
