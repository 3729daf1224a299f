"""What a method of benchmarks/sim_to_real.py is: a model, a wrapper (frame, amplitude, polar head, ...), a loss and a
window, turned into the options `workbench train` takes, the row label of the JSON and the run folder's tag.

    label   "ckanio + amplitude+polar speed-heading / synthetic v6"        (the window the preset's: 1 s)
            "ckanio + amplitude+polar speed-heading, 2-s window / synthetic v6"
    tag     "ckanio-amp-polar-v6-speed-heading"  /  "ckanio-amp-polar-v6-speed-heading-w400"

The window is a method's setting as the loss is (``--windows``: samples at 200 Hz; the model's own ``window`` follows
the data's); None is the preset's (200 samples, 1 s), whose labels and tags are those the earlier JSONs and run
folders have.
"""

from __future__ import annotations

from ckanio.data.walk_amplitude import DEFAULT_HORIZON_S  # the horizon the benchmarks train with

FRAME_ARGS = ("--model-args", "frame", "canonical", "frame_hidden", "16", "frame_pool", "4")
"""--framed MODEL: the model in EqNIO's learned canonical frame, as benchmarks/frame_study.py wraps it."""


AMPLITUDE_ARGS = ("--model-args", "amplitude", "normalized")
"""--amplitude MODEL: the model reading windows with the step amplitude taken out (ckanio/models/amplitude.py)."""
POLAR_ARGS = ("--model-args", "head", "polar")
"""--polar MODEL: the model's velocity output split into a speed and a direction (ckanio/models/polar.py)."""
DEVICE_ARGS = ("--model-args", "frame", "device")
"""--device MODEL: the model in the device's heading frame (ckanio/models/device_frame.py)."""
WALK_AMPLITUDE_ARGS = ("--amplitude-horizon-s", f"{DEFAULT_HORIZON_S:g}")
"""--walk-amplitude-polar MODEL: the walker's own amplitude over the last 30 s taken out of the input, its changes
kept (ckanio/data/walk_amplitude.py: an input treatment, so a windows setting, not a model argument)."""
WALK_BOUNCE_ARGS = ("--model-args", "amplitude", "bounce", "head", "polar", *WALK_AMPLITUDE_ARGS,
                    "--amplitude-axes", "vertical")
"""--walk-bounce-polar MODEL: the polar head reading each window's bounce against the walker's over the last 30 s
(ckanio/models/amplitude.py ``bounce`` on ckanio/data/walk_amplitude.py's vertical form; round fifteen)."""
WRAPPER_ARGS = {"frame": FRAME_ARGS, "amplitude": AMPLITUDE_ARGS, "polar": POLAR_ARGS,
                "frame+polar": FRAME_ARGS + POLAR_ARGS[1:], "device": DEVICE_ARGS,
                "device+polar": DEVICE_ARGS + POLAR_ARGS[1:], "heading twist": ("--model-args", "heading", "twist"),
                "amplitude+polar": AMPLITUDE_ARGS + POLAR_ARGS[1:],
                "walk amplitude+polar": POLAR_ARGS + WALK_AMPLITUDE_ARGS, "walk bounce+polar": WALK_BOUNCE_ARGS,
                "device amplitude+polar": DEVICE_ARGS + AMPLITUDE_ARGS[1:] + POLAR_ARGS[1:]}
WRAPPER_TAGS = {"frame": "-frame", "amplitude": "-amp", "polar": "-polar", "frame+polar": "-frame-polar",
                "device": "-device", "device+polar": "-device-polar", "heading twist": "-twist",
                "amplitude+polar": "-amp-polar", "walk amplitude+polar": "-walkamp-polar",
                "walk bounce+polar": "-bounce-polar", "device amplitude+polar": "-device-amp-polar"}
"""Run-folder tags: "ckanio-frame-v4", "ckanio-amp-v4-nll", "ckanio-polar-v4-speed-heading"; --framed-polar MODEL: the
polar head inside the canonical frame; --device-polar MODEL: inside the device's heading frame; --twist pdr: PDR
along the device's heading (its twist) instead of its y axis; --amplitude-polar MODEL: the polar head reading windows
with the step amplitude taken out; --walk-amplitude-polar MODEL: the polar head reading the walker's own amplitude
out of a 30-s horizon; --walk-bounce-polar MODEL: the polar head reading each window's bounce against the walker's;
--device-amplitude-polar MODEL: the demo's method inside the device's heading frame (its speed cannot depend on the
world's heading: round fifteen)."""


WALK_PREFIX, WALK_SUFFIX = "walk amplitude ", " s+polar"
"""A walk amplitude at another horizon than DEFAULT_HORIZON_S: the wrapper key "walk amplitude 120 s+polar"."""


def walk_amplitude_wrapper(horizon_s: float) -> str:
    """The wrapper key of the polar head with the walker's amplitude over ``horizon_s`` taken out: "walk
    amplitude+polar" at DEFAULT_HORIZON_S (30 s, the first measured), "walk amplitude 120 s+polar" at another."""
    return "walk amplitude+polar" if horizon_s == DEFAULT_HORIZON_S else f"{WALK_PREFIX}{horizon_s:g}{WALK_SUFFIX}"


def _walk_horizon(wrapper: str | None) -> str | None:
    """The horizon ("120") of a walk amplitude key at another horizon; None for every other key."""
    if wrapper and wrapper.startswith(WALK_PREFIX) and wrapper.endswith(WALK_SUFFIX):
        return wrapper[len(WALK_PREFIX):-len(WALK_SUFFIX)]
    return None


def wrapper_args(wrapper: str | None) -> tuple[str, ...]:
    """The train options of a wrapper key (WRAPPER_ARGS, or a walk amplitude at another horizon)."""
    horizon = _walk_horizon(wrapper)
    return WRAPPER_ARGS.get(wrapper, ()) if horizon is None else POLAR_ARGS + ("--amplitude-horizon-s", horizon)


def wrapper_tag(wrapper: str | None) -> str:
    """The run-folder tag of a wrapper key: "-walkamp120-polar" for the walk amplitude over 120 s."""
    horizon = _walk_horizon(wrapper)
    return WRAPPER_TAGS.get(wrapper, "") if horizon is None else f"-walkamp{horizon}-polar"


def method_losses(model: str, wrapper: str | None, first: str, losses: tuple[str, ...]) -> tuple[str, ...]:
    """The losses a variant trains with: every --losses for the first model and for the amplitude-normalised and polar
    variants (the loss comparisons), MSE for the other models, the frame (as frame_study.py) and PDR's closed form.
    The NLL needs a sigma output, which the polar head has not: its polar variant skips it."""
    if model == "pdr" or wrapper == "frame" or (wrapper is None and model != first):
        return ("mse",)
    return tuple(x for x in losses if not ("polar" in (wrapper or "") and x.startswith("nll")))


def loss_args(loss: str) -> list[str]:
    """The train options of a --losses entry: a TrainConfig loss, or "nll-warmupN" (TLIO's recipe: the Gaussian NLL
    after N epochs of MSE)."""
    if loss.startswith("nll-warmup"):
        return ["--loss", "nll", "--nll-warmup-epochs", str(int(loss[len("nll-warmup"):]))]
    return ["--loss", loss]


def loss_model(model: str, loss: str) -> str:
    """The registered model a loss trains: "nll" needs a sigma output, so CKANIO's NLL runs train ckanio-sigma
    (CKANIO with a log-sigma output beside its head's last layer: the same network otherwise)."""
    from ckanio.models.registry import model_info, sigma_variant
    if loss.startswith("nll") and "nll" not in model_info(model).losses:
        return sigma_variant(model) or model
    return model


def inference_tag(tag: str, kind: str = "oxiod", fusion: float | str | None = None) -> str:
    """The folder a run TAG's inference on the real walks read as ``kind`` goes to: "TAG-oxiod", "TAG-oxiod-mag",
    "TAG-oxiod-fused15", "TAG-oxiod-fusedwalk" (``fusion``: the --heading-fusion setting)."""
    from ckanio.eval.heading_fusion import hold_name
    return f"{tag}-{kind}" + (f"-fused{hold_name(fusion)}" if fusion else "")


RATE_HZ = 200.0
"""The synthetic worlds' sample rate: a window of N samples spans N / 200 s."""


def window_arg(text: str) -> int | None:
    """A --windows entry: a window in samples (at least 8); the preset's (200) is None, so its runs and rows are the
    ones earlier JSONs have."""
    import argparse

    from ckanio.data.windows import WindowConfig
    if not text.isdigit() or int(text) < 8:
        raise argparse.ArgumentTypeError(f"{text!r}: a window in samples (an integer of at least 8)")
    return None if int(text) == WindowConfig().window else int(text)


def window_args(window: int | None) -> list[str]:
    """The train options of a window (None: the preset's, no option)."""
    return [] if window is None else ["--window", str(window)]


def window_label(window: int | None) -> str:
    """", 2-s window" after the method's loss in its row label ("" for the preset's)."""
    return "" if window is None else f", {window / RATE_HZ:g}-s window"


def window_tag(window: int | None) -> str:
    """"-w400" at the end of the run folder's tag ("" for the preset's)."""
    return "" if window is None else f"-w{window}"
