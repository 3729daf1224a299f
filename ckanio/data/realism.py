"""Realism as numbers: how far a dataset's gait statistics (ckanio/data/gait.py) lie from a reference dataset's
(the first real one), one distance per figure of the realism report. 0 is "the same"; every distance grows as the
datasets part. Read on the walking windows (speed >= gait.WALKING_M_S) except the turn rate, read on all windows.

    lsd_acc_db, lsd_gyro_db   log-spectral distance of the mean |acc| and |gyro| spectra over LSD_BAND_HZ:
                              sqrt(mean_f (10 log10(P(f) / P_ref(f)))^2), in dB, on the shared 0.125-Hz grid
    step_power_gyro, step_power_acc
                              the power in STEP_POWER_BAND_HZ over the reference's (a ratio; 1 is the same);
                              its distance is |log2 ratio| (1: twice or half the reference's power)
    w1_turn_deg_s, w1_speed_m_s, w1_acc_std_m_s2
                              1-Wasserstein distance between the distributions of the turn rate (deg/s), the
                              walking speed (m/s) and the |acc| std (m/s^2): the mean shift of mass needed to move
                              one distribution onto the other, in the figure's unit (exact for the empirical CDFs)

    distances(g, ref)         -> {figure: distance}, plus the step-band power ratios themselves

Coverage, beside the distances (a pooled distribution can match while one walker lies outside it):

    acc_std_walks_outside     how many of the reference's walks have their median walking |acc| std outside the
                              dataset's 5-95 % band of walking windows (0: every real walker is inside the world)
    acc_std_band_m_s2         that band, (5 %, 95 %)

Like against like: where the reference's windows say their placement (OxIOD's handheld folder), the other
dataset's windows are those of the same placements (a synthetic world mixes pockets, bags and swinging arms);
``placements`` in the result names them ("all" where the reference does not say).
"""

from __future__ import annotations

import math

import numpy as np

from ckanio.data.gait import GaitWindows, spectrum_hz

LSD_BAND_HZ = (0.5, 5.0)
STEP_POWER_BAND_HZ = (1.2, 1.8)
"""The step band where real hand-held phones rock and yaw with every step (issue "Real phones, round two")."""
FLOOR = 1e-12
"""PSD floor before the logarithm ((unit)^2/Hz)."""
DISTANCES = ("lsd_acc_db", "lsd_gyro_db", "step_power_gyro_log2", "step_power_acc_log2", "w1_turn_deg_s",
             "w1_speed_m_s", "w1_acc_std_m_s2")
"""Every distance, in the order the report prints them."""
COVERAGE_PCT = (5.0, 95.0)
"""The band of a dataset's walking-window |acc| std that a reference walk's median must lie in to be covered."""


def wasserstein_1(a: np.ndarray, b: np.ndarray) -> float:
    """The 1-Wasserstein distance between the empirical distributions of samples a and b:
    the integral of |F_a(x) - F_b(x)| over x (exact). NaN when either is empty."""
    a, b = np.sort(np.asarray(a, float)[np.isfinite(a)]), np.sort(np.asarray(b, float)[np.isfinite(b)])
    if not len(a) or not len(b):
        return math.nan
    x = np.sort(np.concatenate([a, b]))
    fa = np.searchsorted(a, x[:-1], side="right") / len(a)
    fb = np.searchsorted(b, x[:-1], side="right") / len(b)
    return float(np.sum(np.abs(fa - fb) * np.diff(x)))


def _mean_psd(psd: np.ndarray, walking: np.ndarray) -> np.ndarray:
    rows = psd[walking] if walking.any() else psd
    return rows.mean(0) if len(rows) else np.full(psd.shape[1], np.nan)


def log_spectral_distance(p: np.ndarray, ref: np.ndarray, band: tuple[float, float] = LSD_BAND_HZ) -> float:
    """sqrt(mean over the band of (10 log10(p / ref))^2), dB; p and ref on gait.spectrum_hz()."""
    f = spectrum_hz()
    sel = (f >= band[0]) & (f <= band[1])
    d = 10 * np.log10(np.maximum(p[sel], FLOOR) / np.maximum(ref[sel], FLOOR))
    return float(np.sqrt(np.mean(d ** 2)))


def band_power(p: np.ndarray, band: tuple[float, float] = STEP_POWER_BAND_HZ) -> float:
    """The power of a PSD on gait.spectrum_hz() within ``band`` (rectangle rule on the grid)."""
    f = spectrum_hz()
    sel = (f >= band[0]) & (f <= band[1])
    return float(p[sel].sum() * (f[1] - f[0]))


def _select(g: GaitWindows, keep: np.ndarray) -> GaitWindows:
    return GaitWindows(*(getattr(g, f)[keep] for f in GaitWindows.__dataclass_fields__))


def matching_placements(g: GaitWindows, ref: GaitWindows) -> tuple[GaitWindows, str]:
    """``g``'s windows of the placements ``ref`` has, where ``ref`` labels them and ``g`` has such windows."""
    known = sorted({str(p) for p in ref.placement if p})
    if not known:
        return g, "all"
    keep = np.isin(g.placement.astype(str), known)
    return (_select(g, keep), ", ".join(known)) if keep.any() else (g, "all")


def distances(g: GaitWindows, ref: GaitWindows) -> dict[str, float]:
    """Every distance of ``g`` from ``ref`` (module docstring), and the step-band power ratios."""
    g, placements = matching_placements(g, ref)
    out: dict = {"placements": placements}
    for name in ("acc", "gyro"):
        p, r = _mean_psd(getattr(g, f"{name}_psd"), g.walking), _mean_psd(getattr(ref, f"{name}_psd"), ref.walking)
        out[f"lsd_{name}_db"] = log_spectral_distance(p, r)
        ratio = band_power(p) / max(band_power(r), FLOOR)
        out[f"step_power_{name}_ratio"] = ratio
        out[f"step_power_{name}_log2"] = abs(math.log2(ratio)) if ratio > 0 else math.inf
    out["w1_turn_deg_s"] = wasserstein_1(g.turn_deg_s, ref.turn_deg_s)
    out["w1_speed_m_s"] = wasserstein_1(g.speed_m_s[g.walking], ref.speed_m_s[ref.walking])
    out["w1_acc_std_m_s2"] = wasserstein_1(g.acc_std_m_s2[g.walking], ref.acc_std_m_s2[ref.walking])
    band, outside = acc_std_coverage(g, ref)
    out["acc_std_band_m_s2"], out["acc_std_walks_outside"] = band, outside
    return out


def acc_std_coverage(g: GaitWindows, ref: GaitWindows, pct: tuple[float, float] = COVERAGE_PCT) -> tuple[list[float], int]:
    """(g's ``pct`` band of walking |acc| std, m/s^2; how many of ``ref``'s walks have their median outside it)."""
    a = g.acc_std_m_s2[g.walking]
    if not len(a):
        return [math.nan, math.nan], int(len(np.unique(ref.walk)))
    lo, hi = (float(x) for x in np.percentile(a, pct))
    outside = 0
    for w in np.unique(ref.walk):
        m = ref.walking & (ref.walk == w)
        if m.any() and not lo <= float(np.median(ref.acc_std_m_s2[m])) <= hi:
            outside += 1
    return [lo, hi], outside


def reference_label(specs: dict[str, str]) -> str:
    """The dataset the others are measured against: the first that is not synthetic (label -> KIND:PATH spec), or the
    first of all when every one is synthetic."""
    for label, spec in specs.items():
        if not spec.startswith("synthetic:"):
            return label
    return next(iter(specs))
