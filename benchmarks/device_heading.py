"""How steady the walking direction is against the phone's own heading on the real OxIOD walks and in the synthetic
worlds' hands: what a model in the device's heading frame (``--model-args frame device``) can gain.

    python benchmarks/device_heading.py [--versions 5] [--walks 12] [--out benchmarks/device_heading.json]

Per walk and per heading (the twist, geometry.device_heading: where the phone faces, defined however far it is
tilted; and PDR's, the horizontal projection of the device's y axis), over its 1-s windows (stride 10 samples) where
the walker moves (true speed above 0.3 m/s): the angle from the window's mean heading to the true walking direction,
its circular mean (the hold: a constant a model can learn, and which the yaw-aligned ATE forgives), the median
and 90th percentile of its deviation from that mean (deg) and the hold's drift over the walk (the slope of the
unwrapped angle against time, deg/s: an orientation's yaw drift); and the yaw-aligned ATE (m) of the true window speeds
walked along the heading turned by the mean angle: the ATE a model would have that reads the speed exactly and
takes its direction from the phone. Beside it standing still's ATE. Real walks on the phone's orientation
(``oxiod``: CoreMotion, as every model reads them), on CoreMotion's with its yaw drift read from the magnetometer
(``oxiod-mag``, ckanio/data/compass.py) and on the Vicon rig's (``oxiod-rig``); each synthetic world:
``--walks`` walks of 120 s with the phone in the hand only, seed 0. About 20 s on 2 cores. Needs
../shared/data/oxiod_handheld (exits 2 without it).
"""

from __future__ import annotations

import sys
import sys as _sys
from pathlib import Path as _Path

import numpy as np

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from gait_phase import study  # noqa: E402  (the same real and hand-held walks, the same command line)

MOVING_M_S = 0.3
STRIDE = 10


def walk_headings(seq) -> dict:
    """One walk's rows (module doc)."""
    from ckanio.data.windows import window_targets
    from ckanio.eval.heading_fusion import window_mean_direction
    from ckanio.eval.integrate import integrate_velocity
    from ckanio.eval.metrics import trajectory_metrics
    from ckanio.utils.geometry import device_heading, quat_rotate
    window = int(round(seq.rate_hz))
    starts = np.arange(0, seq.n - window, STRIDE)
    v = window_targets(seq, window, 2)[starts]
    speed = np.linalg.norm(v, axis=1)
    moving = speed > MOVING_M_S
    walk_dir = np.arctan2(v[:, 1], v[:, 0])
    y = quat_rotate(seq.q_world_device, np.broadcast_to([0.0, 1.0, 0.0], (seq.n, 3)))
    h = device_heading(seq.q_world_device)
    frames, still = integrate_velocity(seq.t, starts, window, np.zeros_like(v), seq.p_world[starts[0] + window // 2, :2])
    out = {"seconds": round(seq.duration_s, 1), "standing_still_ate_m": trajectory_metrics(
        still, seq.p_world[frames, :2], seq.rate_hz)["ate_yaw_aligned_m"],
        "y_axis_horizontal_median": float(np.median(np.linalg.norm(y[:, :2], axis=1))),
        **({"compass_drift_deg_s": seq.meta["compass_drift_deg_s"]} if "compass_drift_deg_s" in seq.meta else {})}
    for label, vec in (("twist", h), ("y axis", y)):
        head = window_mean_direction(vec[:, :2] / np.linalg.norm(vec[:, :2], axis=1, keepdims=True), starts, window)
        diff = np.angle(np.exp(1j * (walk_dir - head)))
        hold = float(np.angle(np.mean(np.exp(1j * diff[moving]))))
        dev = np.degrees(np.abs(np.angle(np.exp(1j * (diff[moving] - hold)))))
        vel = speed[:, None] * np.stack([np.cos(head + hold), np.sin(head + hold)], 1)
        frames, pos = integrate_velocity(seq.t, starts, window, vel, seq.p_world[starts[0] + window // 2, :2])
        # how fast the hold moves over the walk (deg/s): an orientation's yaw drift against the walking direction
        drift = np.polyfit(seq.t[starts][moving], np.unwrap(diff[moving]), 1)[0]
        out[label] = {"hold_deg": round(float(np.degrees(hold)), 1), "deviation_median_deg": float(np.median(dev)),
                      "hold_drift_deg_s": float(np.degrees(drift)),
                      "deviation_p90_deg": float(np.percentile(dev, 90)),
                      "true_speed_ate_m": trajectory_metrics(pos, seq.p_world[frames, :2], seq.rate_hz)["ate_yaw_aligned_m"]}
    return out


def dataset_headings(spec: str) -> dict:
    from ckanio.data.dataset import load_dataset
    return {s.name: walk_headings(s) for s in load_dataset(spec, rate_hz=200.0)}


def main() -> int:
    out = study(__doc__.splitlines()[0], dataset_headings, [5], "device_heading.json", "ckanio-device-heading-",
                {"compass": "oxiod-mag"})
    if out is None:
        return 2
    for name, walks in out["datasets"].items():
        print(name)
        for w, r in list(walks.items())[:6]:
            print(f"  {w}: standing still {r['standing_still_ate_m']:.2f} m; " + "; ".join(
                f"{k} hold {r[k]['hold_deg']:+.0f}, off {r[k]['deviation_median_deg']:.0f}/{r[k]['deviation_p90_deg']:.0f} "
                f"deg, ATE {r[k]['true_speed_ate_m']:.2f} m" for k in ("twist", "y axis")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
