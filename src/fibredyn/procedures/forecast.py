"""How long a sequential deposition has left, when its cost per fibre grows.

In the paper's cell (a fixed 100 µm window) every new fibre is pulled down through a
mat that thickens and crosses a fixed share of the fibres already there, so the cost
of a stage grows with the number of fibres deposited — as n^2.2 at 300 fibres
(docs/performance.md, "Scaling"). A progress bar's usual ETA (fibres left × the recent
time per fibre) then reads far too short. :class:`Forecast` fits the growth instead,
on the cumulative integrated node-steps S(n) (nodes × steps summed over the stages'
sub-models: load-free, and smooth where single stages are not) after n fibres:

    S(n) ≈ A · n^q,   q from least squares on log S against log n over the later
                      half of the stages (at least ``min_stages``), 1 ≤ q ≤ 4.5,

and turns the node-steps still to come into seconds with the wall time per
node-step of the same stages:

    time left = (Σ wall / Σ node-steps) · S(n) · ((N/n)^q − 1).

At a fixed density (the cell grows with the mat) q comes out near 1 and this is the
ordinary estimate. Where the growth itself speeds up (the cell, until the sub-models
hold most of the mat) it still reads short, less so than the plain ETA: measured in
docs/performance.md ("Time left of a deposition"). A resumed deposition seeds S from
the stages in its checkpoint. The whole network's final settle is not in it.

Units: seconds; node-steps are counts.
"""

from __future__ import annotations

import numpy as np

#: the exponent q of the cumulative cost is kept in this range (a fit on few, noisy
#: stages can stray)
Q_RANGE = (1.0, 4.5)


class Forecast:
    """Time left of a deposition of ``total`` fibres from its stages (see module doc)."""

    def __init__(self, total: int, min_stages: int = 8) -> None:
        self.total = int(total)
        self.min_stages = int(min_stages)
        self._n: list[int] = []          # fibres deposited after each stage
        self._S: list[float] = []        # cumulative node-steps after each stage
        self._ns: list[float] = []       # node-steps of the stage
        self._w: list[float | None] = []  # its wall seconds (None: an earlier process's)

    def add(self, done: int, node_steps: float, wall_s: float | None = None) -> None:
        """Record one stage: ``done`` fibres deposited after it, ``node_steps``
        integrated in it (nodes × steps, summed over its sub-models), in ``wall_s``
        seconds (None for a stage of an earlier process, restored from a checkpoint:
        it counts for the shape, not for the rate)."""
        if done < 1 or node_steps < 0 or (self._n and done <= self._n[-1]):
            return
        self._n.append(int(done))
        self._S.append((self._S[-1] if self._S else 0.0) + float(node_steps))
        self._ns.append(float(node_steps))
        self._w.append(None if wall_s is None else float(wall_s))

    def _window(self) -> slice | None:
        m = len(self._n)
        if m < self.min_stages:
            return None
        return slice(m - max(self.min_stages, m // 2), m)

    def exponent(self) -> float | None:
        """q of S(n) ≈ A·n^q over the later stages (None before ``min_stages``)."""
        w = self._window()
        if w is None or self._S[w.start] <= 0.0:
            return None
        ln_n = np.log(np.asarray(self._n[w], dtype=np.float64))
        ln_s = np.log(np.asarray(self._S[w], dtype=np.float64))
        q = float(np.polyfit(ln_n, ln_s, 1)[0])
        return float(np.clip(q, *Q_RANGE))

    def _rate(self, w: slice) -> float | None:
        """Wall seconds per node-step over the stages of ``w`` timed by this process
        (all of this process's stages when none of ``w`` is)."""
        for idx in (range(w.start, w.stop), range(len(self._n))):
            t = [(self._w[i], self._ns[i]) for i in idx if self._w[i] is not None]
            steps = sum(ns for _, ns in t)
            if t and steps > 0:
                return sum(wall for wall, _ in t if wall is not None) / steps
        return None

    def seconds_left(self) -> float | None:
        """Forecast wall seconds to deposit the remaining fibres (None before
        ``min_stages`` stages or before a timed one; 0 when all are done)."""
        if self._n and self._n[-1] >= self.total:
            return 0.0
        w = self._window()
        q = self.exponent()
        if w is None or q is None:
            return None
        rate = self._rate(w)
        if rate is None:
            return None
        n = self._n[-1]
        return rate * self._S[-1] * ((self.total / n) ** q - 1.0)

    def describe(self) -> str | None:
        """E.g. ``"left ≈ 2 h 05 min (cost ∝ n^2.2)"`` (the exponent of the cumulative
        cost), or None."""
        s = self.seconds_left()
        q = self.exponent()
        if s is None or q is None:
            return None
        return f"left ≈ {format_duration(s)} (cost ∝ n^{q:.1f})"


def format_duration(seconds: float) -> str:
    """``"45 s"``, ``"12 min"``, ``"2 h 05 min"``, ``"3 d 4 h"``."""
    s = max(0.0, float(seconds))
    if s < 90:
        return f"{s:.0f} s"
    m = s / 60.0
    if m < 90:
        return f"{m:.0f} min"
    h, mm = divmod(int(round(m)), 60)
    if h < 48:
        return f"{h} h {mm:02d} min"
    d, hh = divmod(h, 24)
    return f"{d} d {hh} h"


__all__ = ["Forecast", "format_duration"]
