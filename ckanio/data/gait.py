"""Gait statistics of a walk, per window: how fast the person walked, how often they stepped, how much
the phone shook. The realism report (``workbench data realism``) compares datasets by these numbers,
and the synthetic generator is calibrated against them (tests/test_generator_calibration.py).

Windows are ``WINDOW_S`` seconds long, every ``HOP_S`` seconds, on any sample rate. Per window:

    speed_m_s       horizontal ground-truth speed: path length of the positions taken every
                    ``SPEED_STEP_S`` seconds, over the window's duration (m/s; the sub-step sway and
                    surge of the body average out at that step)
    step_hz         step frequency: the peak of the |acc| spectrum (Hann window, zero-padded to
                    ``NFFT_S`` seconds) between ``STEP_BAND_HZ``; NaN in windows that are not walking
    acc_std_m_s2    standard deviation of |acc| (specific force magnitude, gravity included), m/s^2
    gyro_rms_rad_s  RMS of |gyro| (device frame), rad/s
    turn_deg_s      |mean world-z angular rate| (the orientation applied to gyro), deg/s
    walking         speed >= ``WALKING_M_S``; standing: speed < ``STANDING_M_S``
    placement       the phone's placement at the window's centre, where the data says it
                    (synthetic walks' schedules, OxIOD's folder), else ""

|acc| is used for the step frequency because it does not depend on how the phone is held: every
heel strike shows in it, whichever axis is up (a swinging arm's f/2 shows in the gyro instead).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ckanio.data.sequence import ImuSequence
from ckanio.utils.geometry import quat_rotate

WINDOW_S = 4.0
HOP_S = 2.0
SPEED_STEP_S = 0.5
NFFT_S = 32.0
STEP_BAND_HZ = (0.8, 3.2)
WALKING_M_S = 0.3
STANDING_M_S = 0.1
SPECTRUM_MAX_HZ = 10.0
SPECTRUM_BIN_HZ = 0.125
"""The spectra are averaged on this grid (0 .. SPECTRUM_MAX_HZ) so datasets at 100 and 200 Hz line up."""


@dataclass
class GaitWindows:
    """Per-window gait statistics of one or more walks; all arrays (K,)."""
    walk: np.ndarray
    t_center_s: np.ndarray
    speed_m_s: np.ndarray
    step_hz: np.ndarray
    acc_std_m_s2: np.ndarray
    gyro_rms_rad_s: np.ndarray
    turn_deg_s: np.ndarray
    placement: np.ndarray
    acc_psd: np.ndarray
    """(K, F) power spectral density of |acc| - mean, (m/s^2)^2/Hz, on ``spectrum_hz``."""
    gyro_psd: np.ndarray
    """(K, F) the same for |gyro|, (rad/s)^2/Hz."""

    @property
    def walking(self) -> np.ndarray:
        return self.speed_m_s >= WALKING_M_S

    @property
    def standing(self) -> np.ndarray:
        return self.speed_m_s < STANDING_M_S

    @staticmethod
    def concat(parts: list["GaitWindows"]) -> "GaitWindows":
        return GaitWindows(*(np.concatenate([getattr(p, f) for p in parts]) for f in GaitWindows.__dataclass_fields__))


def spectrum_hz() -> np.ndarray:
    return np.arange(0.0, SPECTRUM_MAX_HZ + 1e-9, SPECTRUM_BIN_HZ)


def placement_labels(seq: ImuSequence, t: np.ndarray) -> np.ndarray:
    """The placement at times ``t`` from the sequence's meta: a schedule [{"placement", "start_s", "end_s"}]
    (synthetic walks) or one "placement" for the whole walk (OxIOD's folder); "" where unknown."""
    if seq.meta.get("placements"):
        return label_at(t, seq.meta["placements"], "placement")
    return np.full(len(t), seq.meta.get("placement") or "", dtype=object)


def label_at(t: np.ndarray, spans: list[dict], field: str) -> np.ndarray:
    """(len(t),) the ``field`` of the span [start_s, end_s) holding each time; after the last span, its
    label; "" before the first."""
    labels = np.full(len(t), "", dtype=object)
    for s in spans:
        labels[(t >= s["start_s"]) & (t < s["end_s"])] = s[field]
    if len(spans):
        labels[t >= spans[-1]["end_s"]] = spans[-1][field]
    return labels


def _psd(x: np.ndarray, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided periodogram of a Hann-windowed, mean-removed segment: (freqs, psd)."""
    x = x - x.mean()
    w = np.hanning(len(x))
    nfft = max(len(x), int(NFFT_S * rate_hz))
    spec = np.fft.rfft(x * w, n=nfft)
    psd = (np.abs(spec) ** 2) / (rate_hz * np.sum(w ** 2))
    psd[1:-1] *= 2.0
    return np.fft.rfftfreq(nfft, 1.0 / rate_hz), psd


def gait_windows(seq: ImuSequence) -> GaitWindows:
    """Gait statistics of one walk (see the module docstring)."""
    rate = seq.rate_hz
    n_win, n_hop = int(round(WINDOW_S * rate)), int(round(HOP_S * rate))
    sub = max(1, int(round(SPEED_STEP_S * rate)))
    acc_norm = np.linalg.norm(seq.acc, axis=1)
    gyro_norm = np.linalg.norm(seq.gyro, axis=1)
    gyro_z = quat_rotate(seq.q_world_device, seq.gyro)[:, 2]
    grid = spectrum_hz()
    starts = np.arange(0, seq.n - n_win + 1, n_hop)
    rows = {k: [] for k in ("t", "speed", "step", "acc_std", "gyro_rms", "turn", "acc_psd", "gyro_psd")}
    for s in starts:
        sl = slice(s, s + n_win)
        p = seq.p_world[s:s + n_win:sub, :2]
        dur = (len(p) - 1) * sub / rate
        speed = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() / dur) if dur > 0 else 0.0
        f, pa = _psd(acc_norm[sl], rate)
        _, pg = _psd(gyro_norm[sl], rate)
        band = (f >= STEP_BAND_HZ[0]) & (f <= STEP_BAND_HZ[1])
        step = float(f[band][np.argmax(pa[band])]) if speed >= WALKING_M_S else np.nan
        rows["t"].append(float(seq.t[s + n_win // 2]))
        rows["speed"].append(speed)
        rows["step"].append(step)
        rows["acc_std"].append(float(acc_norm[sl].std()))
        rows["gyro_rms"].append(float(np.sqrt(np.mean(gyro_norm[sl] ** 2))))
        rows["turn"].append(float(abs(np.degrees(gyro_z[sl].mean()))))
        rows["acc_psd"].append(np.interp(grid, f, pa))
        rows["gyro_psd"].append(np.interp(grid, f, pg))
    k = len(starts)
    t = np.asarray(rows["t"])
    f_count = len(grid)
    return GaitWindows(
        walk=np.full(k, seq.name, dtype=object), t_center_s=t, speed_m_s=np.asarray(rows["speed"]),
        step_hz=np.asarray(rows["step"]), acc_std_m_s2=np.asarray(rows["acc_std"]),
        gyro_rms_rad_s=np.asarray(rows["gyro_rms"]), turn_deg_s=np.asarray(rows["turn"]),
        placement=placement_labels(seq, t),
        acc_psd=np.asarray(rows["acc_psd"]).reshape(k, f_count),
        gyro_psd=np.asarray(rows["gyro_psd"]).reshape(k, f_count))


def cadence_line(g: GaitWindows) -> tuple[float, float]:
    """Least-squares step_hz = a + b * speed over the walking windows: (a, b). NaN, NaN under 3 windows."""
    ok = g.walking & np.isfinite(g.step_hz)
    if ok.sum() < 3:
        return float("nan"), float("nan")
    b, a = np.polyfit(g.speed_m_s[ok], g.step_hz[ok], 1)
    return float(a), float(b)


def summary(g: GaitWindows) -> dict:
    """The headline figures of a dataset (plain JSON types)."""
    a, b = cadence_line(g)
    walk = g.walking
    out = {
        "windows": int(len(g.speed_m_s)),
        "walking_windows": int(walk.sum()),
        "standing_fraction": float(g.standing.mean()) if len(g.speed_m_s) else float("nan"),
        "speed_median_m_s": float(np.median(g.speed_m_s[walk])) if walk.any() else float("nan"),
        "step_hz_median": float(np.nanmedian(g.step_hz[walk])) if walk.any() else float("nan"),
        "cadence_line": {"intercept_hz": a, "slope_hz_per_m_s": b, "at_0.8_m_s_hz": a + 0.8 * b},
        "acc_std_walking_m_s2": float(np.median(g.acc_std_m_s2[walk])) if walk.any() else float("nan"),
        "gyro_rms_walking_rad_s": float(np.median(g.gyro_rms_rad_s[walk])) if walk.any() else float("nan"),
        "turn_p90_deg_s": float(np.percentile(g.turn_deg_s, 90)) if len(g.turn_deg_s) else float("nan"),
        "acc_std_by_placement_m_s2": {},
    }
    for p in sorted({str(x) for x in g.placement[walk]}):
        sel = walk & (g.placement == p)
        out["acc_std_by_placement_m_s2"][p or "unknown"] = float(np.median(g.acc_std_m_s2[sel]))
    return out


def dataset_gait(spec: str, progress=None) -> tuple[GaitWindows, dict]:
    """Gait windows of every walk of a dataset (any reader, native rate) and its summary."""
    from ckanio.data.dataset import load_dataset

    seqs = load_dataset(spec, progress=progress)
    g = GaitWindows.concat([gait_windows(s) for s in seqs])
    return g, {"spec": spec, "walks": len(seqs), "hours": float(sum(s.duration_s for s in seqs) / 3600),
               "rate_hz": sorted({round(s.rate_hz, 1) for s in seqs}), **summary(g)}
