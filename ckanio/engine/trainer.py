"""Training: Adam, MSE on window velocity, best-on-validation, plateau (or cosine) LR decay, early stopping.

The paper's protocol: lr 1e-4, batch 512, up to 100 epochs, MSE for every method. TLIO's own
loss, the Gaussian negative log-likelihood of its (mean, log sigma) heads, is ``loss="nll"``
(after ``nll_warmup_epochs`` of MSE, as TLIO warms up); the validation loss that picks the best
epoch is the MSE in both cases. Under torchrun each step is split across processes
(ckanio/engine/distributed.py). Every epoch writes
``checkpoint_last.pt`` (model, optimizer, scheduler, RNG, history) so ``resume=True`` continues a
killed run exactly where the last finished epoch left it; ``checkpoint.pt`` holds the best model.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn

from ckanio.config.train import LOSSES, TrainConfig
from ckanio.data.windows import WindowSet
from ckanio.engine import distributed as dist
from ckanio.engine.learning_curve import has_levelled
from ckanio.storage.atomic import atomic_torch_save, atomic_write_csv
from ckanio.storage.run_folder import (
    CHECKPOINT,
    CHECKPOINT_INIT,
    CHECKPOINT_LAST,
    HISTORY,
    load_checkpoint,
)
from ckanio.utils.arrays import evenly_spaced
from ckanio.utils.device import pick_device
from ckanio.utils.progress import Progress, log
from ckanio.utils.torch_compile import Timer, compile_module, decide


@torch.no_grad()
def evaluate_loss(model: nn.Module, windows: WindowSet, batch_size: int, device: torch.device,
                  limit: int | None = None) -> float:
    """Mean squared error over all windows, or ``limit`` evenly spaced ones."""
    model.eval()
    batch_size = max(1, batch_size // windows.cfg.history)
    total, count = 0.0, 0
    idx = np.arange(len(windows))
    if limit is not None and limit < len(idx):
        idx = evenly_spaced(len(idx), limit)
    for i in range(0, len(idx), batch_size):
        x, y = windows.gather(idx[i:i + batch_size])
        total += float(((model(x.to(device)) - y.to(device)) ** 2).sum())
        count += y.numel()
    return total / max(count, 1)


def _checkpoint(model: nn.Module, name: str, args: dict, epoch: int, val_loss: float) -> dict:
    return {"model": name, "model_args": args, "state_dict": {k: v.cpu() for k, v in model.state_dict().items()},
            "epoch": epoch, "val_loss": val_loss}


def speed_heading_loss(pred: torch.Tensor, y: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    """Speed and heading apart (TrainConfig.loss "speed-heading"): mean of (|v^| - |v|)^2 + |v|^2 (1 - cos(dtheta)),
    on the horizontal components (a vertical one, where there is one, by squared error). MSE regresses an uncertain
    heading's velocity towards zero (the mean of vectors pointing apart is short); here the speed term learns the
    speed whatever the heading's uncertainty, and the heading term weighs a direction error by the squared speed
    (|v|^2 (1 - cos) = |v|^2 |u^ - u|^2 / 2 for the unit directions u)."""
    s, s_hat = y[:, :2].norm(dim=1), pred[:, :2].norm(dim=1)
    cos = (pred[:, :2] * y[:, :2]).sum(1) / (s * s_hat).clamp(min=eps)
    loss = (s_hat - s) ** 2 + s ** 2 * (1 - cos)
    if y.shape[1] > 2:
        loss = loss + ((pred[:, 2:] - y[:, 2:]) ** 2).sum(1)
    return loss.mean() / y.shape[1]  # per component, on MSE's scale


def displacement_loss(pred: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Loss "displacement": pred (B G, D) window velocities of B groups of G windows laid end to end, y (B, G, D)
    -> the squared error of each group's summed velocity (its displacement over G windows, in window-velocity
    units), over G and D: independent window errors score as MSE does, errors that add up (a speed that is
    consistently short) G times more."""
    b, g, d = y.shape
    e = (pred.reshape(b, g, d) - y).sum(1)
    return (e ** 2).mean() / g


class StepLoss(nn.Module):
    """The training loss as a module, so DistributedDataParallel wraps one forward.
    x (B, 6, L), y (B, D) -> scalar; ``nll`` switches MSE to TLIO's Gaussian NLL,
    mean over components of (y - mu)^2 / (2 sigma^2) + log sigma; ``kind`` (TrainConfig.loss) "speed-heading"
    replaces MSE with ``speed_heading_loss``, "displacement" scores groups of windows (``displacement_loss``)."""

    def __init__(self, model: nn.Module, kind: str = "mse") -> None:
        super().__init__()
        self.model = model
        self.kind = kind

    def forward(self, x: torch.Tensor, y: torch.Tensor, nll: bool = False) -> torch.Tensor:
        if self.kind == "displacement":
            return displacement_loss(self.model(x), y)
        if y.ndim == 3:  # per-frame targets (B, W, D): RoNIN's loss on cumulative positions
            pred = self.model.forward_frames(x)
            return ((torch.cumsum(pred[:, 1:], 1) - torch.cumsum(y[:, 1:], 1)) ** 2).mean()
        if not nll:
            if self.kind == "speed-heading":
                return speed_heading_loss(self.model(x), y)
            return ((self.model(x) - y) ** 2).mean()
        if hasattr(self.model, "nll_loss"):  # a model in the canonical frame: the NLL under its rotated covariance
            return self.model.nll_loss(x, y)
        mean, log_sigma = self.model.forward_with_sigma(x)
        return (0.5 * (y - mean) ** 2 * torch.exp(-2 * log_sigma) + log_sigma).mean()


def _step(step_fn, opt, x, y, nll, clip: float = 0.0, lr_scale: float = 1.0, health=None) -> torch.Tensor:
    """One optimiser step. ``clip`` > 0 clips the global gradient norm; ``lr_scale`` < 1 (warmup) scales every
    group's LR for this step only, so the schedulers keep their own LR; ``health`` (a HealthRecorder armed for this
    step) reads the gradients before the step and the weights after it."""
    loss = step_fn(x, y, nll)
    opt.zero_grad(set_to_none=True)
    loss.backward()
    if health is not None:
        health.after_backward()
    if clip > 0:
        torch.nn.utils.clip_grad_norm_([p for g in opt.param_groups for p in g["params"]], clip)
    if lr_scale != 1.0:
        saved = [g["lr"] for g in opt.param_groups]
        for g in opt.param_groups:
            g["lr"] *= lr_scale
        opt.step()
        for g, lr in zip(opt.param_groups, saved):
            g["lr"] = lr
    else:
        opt.step()
    if health is not None:
        health.after_step(loss, opt.param_groups[0]["lr"] * lr_scale)
    return loss


def train(model: nn.Module, model_name: str, model_args: dict, train_set: WindowSet, val_set: WindowSet,
          cfg: TrainConfig, run_dir: Path, resume: bool = False, quiet: bool = False, on_epoch=None) -> list[dict]:
    """Train ``model`` in place and write checkpoints into ``run_dir``; returns the epoch history.
    Under torchrun only rank 0 writes and logs. ``on_epoch(epoch, row, model)`` is called after each
    epoch's checkpoints (rank 0), e.g. to stream the training live."""
    run_dir = Path(run_dir)
    device = pick_device(cfg.device)
    dist.init_from_env(device)
    main, rank, world = dist.is_main(), dist.rank(), dist.world_size()
    quiet = quiet or not main
    if cfg.loss not in LOSSES:
        raise ValueError(f"unknown loss '{cfg.loss}' ({', '.join(LOSSES)})")
    if cfg.loss == "displacement" and world > 1:
        raise ValueError("loss 'displacement' keeps groups of windows together; it does not run under torchrun")
    if cfg.protocol == "sequence" and not (hasattr(model, "forward_frames") and train_set.frame_v is not None):
        raise ValueError(f"protocol 'sequence' needs a per-frame model (ronin-lstm, ronin-tcn) and per-frame targets, "
                         f"not '{model_name}'")
    if cfg.loss == "nll" and not hasattr(model, "forward_with_sigma"):
        raise ValueError(f"loss 'nll' needs a model with a log-sigma head (tlio, rnin), not '{model_name}'")
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    model.to(device)
    step_loss: nn.Module = StepLoss(model, cfg.loss)
    if world > 1:
        step_loss = nn.parallel.DistributedDataParallel(
            step_loss, find_unused_parameters=hasattr(model, "forward_with_sigma"))
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    snapshots = None
    if cfg.epoch_snapshots and main and len(val_set):
        from ckanio.explain.kan.snapshots import N_WINDOWS, EpochSnapshots
        snapshots = EpochSnapshots(run_dir, model, val_set.gather(evenly_spaced(len(val_set), N_WINDOWS))[0])
    grouped = cfg.loss == "displacement"  # batches of windows laid end to end (WindowSet.group_batches)
    g = cfg.displacement_windows if grouped else 1
    available = len(train_set.group_anchors(g)) * g if grouped else len(train_set)
    n_train = min(available, cfg.windows_per_epoch or available)
    if grouped:
        if available == 0:
            raise ValueError(f"loss 'displacement': no {g} windows laid end to end in any training walk")
        steps_per_epoch = -(-max(1, n_train // g) // max(1, cfg.batch_size // g))
    else:
        steps_per_epoch = -(-n_train // cfg.batch_size)
    if cfg.lr_schedule == "cosine":  # stepped per optimiser step, not per epoch
        horizon = cfg.schedule_epochs or cfg.epochs  # a shorter run is a true prefix of the longer one
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, horizon * steps_per_epoch),
                                                           eta_min=cfg.lr / 100)
    else:
        sched = torch.optim.lr_scheduler.ReduceLROnPlateau(opt, factor=cfg.lr_factor, patience=cfg.lr_patience)
    history: list[dict] = []
    best, stale, start_epoch = float("inf"), 0, 1
    if resume and (run_dir / CHECKPOINT_LAST).is_file():
        state = load_checkpoint(run_dir / CHECKPOINT_LAST)
        model.load_state_dict(state["state_dict"])
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        torch.set_rng_state(state["torch_rng"])
        rng.bit_generator.state = state["numpy_rng"]
        history, best, stale = state["history"], state["best_val"], state["stale"]
        start_epoch = state["epoch"] + 1
        log(f"resuming after epoch {state['epoch']} (best val {best:.4f})", quiet)
    elif main:
        atomic_torch_save(run_dir / CHECKPOINT_INIT, _checkpoint(model, model_name, model_args, 0, float("nan")))

    steps = (cfg.epochs - start_epoch + 1) * steps_per_epoch
    use_compile, why = decide(cfg.compile, steps)
    if use_compile and world > 1:
        use_compile, why = False, "eager: compiling a DistributedDataParallel step is not supported here"
    step_fn = compile_module(step_loss) if use_compile else step_loss
    log(f"training step: {why}", quiet)
    health = None
    if cfg.health_every > 0 and main:
        from ckanio.explain.health import HealthRecorder
        health = HealthRecorder(model, cfg.health_every, run_dir, steps_per_epoch)
        health.resume((start_epoch - 1) * steps_per_epoch + 1)
    autocast = (torch.autocast(device.type, dtype=torch.bfloat16) if cfg.precision == "bf16"
                else contextlib.nullcontext())
    for epoch in range(start_epoch, cfg.epochs + 1):
        if stale >= cfg.patience:
            break
        if cfg.stop_levelled and has_levelled([r["val_loss"] for r in history], cfg.stop_levelled, cfg.stop_min_epochs):
            log(f"levelled off after epoch {epoch - 1}: the best validation loss improved by less than "
                f"{cfg.stop_levelled:.0%} over the last quarter", quiet)
            break
        model.train()
        nll = cfg.loss == "nll" and epoch > cfg.nll_warmup_epochs
        t0, seen, loss_sum = time.monotonic(), 0, 0.0
        timer = Timer()
        bar = Progress(f"epoch {epoch}/{cfg.epochs}", n_train, "win", quiet)
        batches = (train_set.group_batches(cfg.batch_size, g, rng, cfg.augment_yaw, limit=n_train) if grouped
                   else train_set.batches(cfg.batch_size, rng, cfg.augment_yaw, limit=n_train))
        for b, (x, y) in enumerate(batches):
            n = len(y) * g
            step = (epoch - 1) * steps_per_epoch + b + 1  # 1-based over the whole run
            x, y = x[rank::world], y[rank::world]  # this rank's slice of the global batch
            x, y = x.to(device, non_blocking=True), y.to(device, non_blocking=True)
            scale = min(1.0, step / cfg.warmup_steps) if cfg.warmup_steps else 1.0
            armed = health is not None and health.due(step)
            with autocast:
                if armed:  # an eager step: a compiled one does not call the recorder's module hooks
                    health.arm(step, model, y.reshape(-1, y.shape[-1]) if grouped else y)
                    try:
                        loss = _step(step_loss, opt, x, y, nll, cfg.grad_clip, scale, health)
                    finally:
                        health.disarm()
                else:
                    loss = timer(_step, step_fn, opt, x, y, nll, cfg.grad_clip, scale)
            if cfg.lr_schedule == "cosine":
                sched.step()
            seen += n
            loss_sum += loss.item() * n
            bar.update(seen, f"loss {loss_sum / seen:.4f}")
        val = dist.broadcast_float(evaluate_loss(model, val_set, 1024, device, cfg.val_windows) if main else 0.0)
        if cfg.lr_schedule == "plateau":
            sched.step(val)
        row = {"epoch": epoch, "train_loss": loss_sum / max(seen, 1), "val_loss": val,
               "lr": opt.param_groups[0]["lr"], "seconds": time.monotonic() - t0,
               "compiled": int(use_compile), "compile_seconds": timer.compile_seconds() if use_compile else 0.0}
        history.append(row)
        improved = val < best
        best, stale = (val, 0) if improved else (best, stale + 1)
        if snapshots is not None and snapshots.active:
            t_snap = time.monotonic()
            snapshots.record(model, epoch, val, row["train_loss"])
            row["snapshot_seconds"] = time.monotonic() - t_snap
        if main:
            if improved:
                atomic_torch_save(run_dir / CHECKPOINT, _checkpoint(model, model_name, model_args, epoch, val))
            last = _checkpoint(model, model_name, model_args, epoch, val)
            last.update(optimizer=opt.state_dict(), scheduler=sched.state_dict(), torch_rng=torch.get_rng_state(),
                        numpy_rng=rng.bit_generator.state, history=history, best_val=best, stale=stale)
            atomic_torch_save(run_dir / CHECKPOINT_LAST, last)
            atomic_write_csv(run_dir / HISTORY, history)
            if health is not None:
                health.write()
        log(f"epoch {epoch}: train {row['train_loss']:.4f}  val {val:.4f}{'  *best' if improved else ''}  "
            f"lr {row['lr']:.1e}  {row['seconds']:.0f}s", quiet)
        if on_epoch is not None and main:
            on_epoch(epoch, row, model)
    dist.barrier()
    return history
