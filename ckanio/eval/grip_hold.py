"""The live hold per grip (``--heading-fusion live-grip``): the live hold (ckanio/eval/heading_fusion.py, LIVE) that
starts again where the phone is put elsewhere, the grip change seen as the walk goes (ckanio/eval/grip.py's tilt
change, read causally). Causal, so ``workbench infer --stream`` runs it; between the model's window velocities and
the positions a phone shows: window velocity + the phone's heading and tilt -> fused velocity, hold, shown position.

Per window k of one walk (centre tau_k s; s_k, theta_k, psi_k as in heading_fusion.py; u_k the window's mean up in
the device frame, made unit, as in grip.py; U_k = s_k exp(i psi_k) the speed along the phone's heading, hold 0, the
plane as complex numbers):

    a_j       grip.py's tilt change at window j (the 2 s before against the 2 s after), known at the first k with
              tau_k >= tau_j + HALF_S; 0 where the walk so far began less than HALF_S before tau_j
    a cut at j  declared at the first k with tau_k >= tau_j + 2 HALF_S, when a_j > THRESHOLD_DEG, a_j is the largest
              a over |tau_i - tau_j| <= HALF_S (the earliest of equals) and tau_j is 2 HALF_S or more after the last
              cut declared: grip.py's cuts (the largest first, 2 HALF_S apart) wherever the changes are 2 HALF_S or
              more apart, known 2 HALF_S = 4 s late
    b         the first window of the grip as known at k (0, or the last cut declared by k)
    h_k       = arg sum_{i=b}^{k} s_i exp(i (theta_i - psi_i))       the hold of the grip so far (kept where the sum is 0)
    v'_k,xy   = s_k (cos(psi_k + h_k), sin(psi_k + h_k)),  v'_k,z = v_k,z       as every hold
    Q_k       = Q_{k-1} + (U_{k-1} + U_k) / 2 (tau_k - tau_{k-1}),  Q_0 = 0    the walk along the phone's heading
    P_k       = A + exp(i h_k) (D + Q_k - Q_b)                          the position shown at k, from the start

P_k is the walk so far integrated as heading_fusion's offline holds are (the trapezoid between window centres), every
window of a closed grip along its grip's final hold and every window of the open grip along h_k: when grip b opens
(cut at b, the closed grip's final hold H = arg of its sum), A = its end, P_{b-1} + exp(i H) U_{b-1} dt_b / 2, and
D = U_b dt_b / 2 (the step into b taken half at each hold). Before any cut, P_k = exp(i h_k) Q_k: the live hold. At the
walk's end P is one hold per grip's (GRIP) with these cuts. Until a cut is declared the open grip's hold takes in the
new grip's windows (4 s of them); the declaration turns them to the new grip, so the shown position jumps there, as a
phone's would.

Memory is bounded: the windows of the last 3 HALF_S + 1 s, and a few numbers.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ckanio.eval.grip import HALF_S, THRESHOLD_DEG, window_up
from ckanio.eval.heading_fusion import along_heading, hold_terms, window_phone_heading


@dataclass
class _Window:
    index: int
    tau: float
    up: np.ndarray
    term: complex           # s exp(i (theta - psi))
    cum: complex            # the sum of term since the grip's first window, this one included
    u: complex              # U: the speed along the phone's heading
    q: complex              # Q
    a: float | None = None  # the tilt change, once known


class GripHoldFilter:
    """The live hold per grip one window at a time (module doc), as ``workbench infer --stream`` runs it;
    ``fuse_live_grip`` is this filter run over a walk. ``cuts``: the windows where a grip began, in order;
    ``declared``: the window at which each was declared."""

    def __init__(self, threshold_deg: float = THRESHOLD_DEG, half_s: float = HALF_S) -> None:
        self.threshold_deg, self.half_s = float(threshold_deg), float(half_s)
        self.recent: deque[_Window] = deque()
        self.awaiting_tilt: deque[_Window] = deque()      # windows whose 2 s after have not all come
        self.awaiting_decision: deque[_Window] = deque()  # windows whose neighbourhood's tilt changes are not known
        self.k, self.tau0, self.hold = -1, None, 0.0
        self.anchor, self.half_step, self.qb, self.last_cut_tau = 0j, 0j, 0j, -np.inf   # A, D, Q_b (module doc)
        self.cuts: list[int] = []
        self.declared: list[int] = []

    def step(self, v: np.ndarray, psi: float, t: float, up: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """Window velocity ``v`` (D >= 2) m/s, the phone's heading ``psi`` rad and mean up ``up`` (3,) (device frame,
        unit) over the window, its centre time ``t`` s -> (v' (D,), the hold h rad, the shown position (2,) m from
        the start)."""
        v = np.asarray(v, dtype=np.float64)
        speed = float(np.hypot(v[0], v[1]))
        self.k += 1
        if self.tau0 is None:
            self.tau0 = float(t)
        u = speed * np.exp(1j * psi)
        prev = self.recent[-1] if self.recent else None
        q = 0j if prev is None else prev.q + 0.5 * (prev.u + u) * (t - prev.tau)
        term = complex(hold_terms(v, psi))
        cum = term + (prev.cum if prev is not None else 0j)  # a cut is declared later, never at a window's arrival
        w = _Window(self.k, float(t), np.asarray(up, np.float64), term, cum, u, q)
        self.recent.append(w)
        self.awaiting_tilt.append(w)
        self.awaiting_decision.append(w)
        self._tilt_changes(float(t))
        self._decide(float(t))
        while self.recent[0].tau < t - 3 * self.half_s - 1.0:
            self.recent.popleft()
        w = self.recent[-1]
        if abs(w.cum) > 0:
            self.hold = float(np.angle(w.cum))
        shown = self.anchor + np.exp(1j * self.hold) * (self.half_step + w.q - self.qb)
        return along_heading(v, psi, self.hold), self.hold, np.array([shown.real, shown.imag])

    def _tilt_changes(self, t: float) -> None:
        """a_j for every window whose 2 s after are now complete (module doc; grip.tilt_change's sums)."""
        while self.awaiting_tilt and self.awaiting_tilt[0].tau + self.half_s <= t:
            w = self.awaiting_tilt.popleft()
            if w.tau - self.half_s < self.tau0:
                w.a = 0.0
                continue
            before = sum((x.up for x in self.recent if w.tau - self.half_s <= x.tau < w.tau), np.zeros(3))
            after = sum((x.up for x in self.recent if w.tau <= x.tau < w.tau + self.half_s), np.zeros(3))
            cos = before @ after / max(np.linalg.norm(before) * np.linalg.norm(after), 1e-12)
            w.a = float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))

    def _decide(self, t: float) -> None:
        """Declare the cuts whose neighbourhood is now known (module doc)."""
        while self.awaiting_decision and self.awaiting_decision[0].tau + 2 * self.half_s <= t:
            w = self.awaiting_decision.popleft()
            if w.a is None or w.a <= self.threshold_deg or w.tau - self.last_cut_tau < 2 * self.half_s:
                continue
            near = [x for x in self.recent if abs(x.tau - w.tau) <= self.half_s and x is not w]
            if all((x.a or 0.0) < w.a if x.index < w.index else (x.a or 0.0) <= w.a for x in near):
                self._cut(w)

    def _cut(self, w: _Window) -> None:
        """A grip begins at window ``w``: close the open one at its final hold, start the new one's sums there."""
        windows = list(self.recent)
        i = windows.index(w)
        last = windows[i - 1]                               # the closed grip's last window
        closed = float(np.angle(last.cum)) if abs(last.cum) > 0 else self.hold
        end = self.anchor + np.exp(1j * closed) * (self.half_step + last.q - self.qb)
        dt = w.tau - last.tau
        self.anchor = end + np.exp(1j * closed) * last.u * dt / 2
        self.half_step, self.qb = w.u * dt / 2, w.q
        for x in windows[i:]:
            x.cum -= last.cum
        self.cuts.append(w.index)
        self.declared.append(self.k)
        self.last_cut_tau = w.tau


def fuse_live_grip(v: np.ndarray, psi: np.ndarray, tau: np.ndarray, up: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """The filter over a walk: window velocities ``v`` (K, D >= 2), the phone's headings ``psi`` (K,) rad, window
    centres ``tau`` (K,) s, mean ups ``up`` (K, 3) -> (v' (K, D), the hold h (K,) rad, the shown positions (K, 2) m
    from the start, the cuts)."""
    f = GripHoldFilter()
    v = np.asarray(v, dtype=np.float64)
    out, hold, shown = v.copy(), np.zeros(len(v)), np.zeros((len(v), 2))
    for k in range(len(v)):
        out[k], hold[k], shown[k] = f.step(v[k], float(psi[k]), float(tau[k]), up[k])
    return out, hold, shown, f.cuts


def live_grip_walk(v: np.ndarray, q_world_device: np.ndarray, starts: np.ndarray, window: int, tau: np.ndarray):
    """``fuse_live_grip`` for a walk's windows (starting at ``starts``, ``window`` samples, centred at ``tau``) with
    orientation ``q_world_device`` (N, 4): the phone's heading and tilt read from it as the offline holds read them."""
    return fuse_live_grip(v, window_phone_heading(q_world_device, starts, window), tau,
                          window_up(q_world_device, starts, window))
