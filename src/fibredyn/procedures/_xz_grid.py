"""A uniform x–z grid of node positions: which nodes may lie near a set of points.

The active-set deposition asks, many times per stage, for the nodes within a radius of
a fibre's nodes (hundreds of query points whose balls overlap). A k-d tree answers each
point separately and returns every node once per ball it falls in; this grid merges the
balls at the level of its cells (the sorted unique keys of the cells around the points,
in one compiled pass: :func:`_candidates`), so each candidate comes once, and the exact
distance test is left to the caller.

Units: µm.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: offset that keeps cell indices positive in the packed key (cells of ≥ 0.1 µm: any
#: coordinate within ±10⁵ µm)
_OFF = 1 << 20


@njit(cache=True)
def _candidates(keys: np.ndarray, order: np.ndarray, pts: np.ndarray, cell: float,
                k: int) -> np.ndarray:
    """Ids ``order[...]`` of the binned nodes (``keys`` (K,) sorted cell keys, ``order``
    (K,) their ids) in the cells within ``k`` cells (per axis) of a cell of ``pts``
    (M, 2) µm, cells of ``cell`` µm: each id once, grouped by cell in ascending key
    order and within a cell in binning order."""
    m = pts.shape[0]
    w = 2 * k + 1
    # the points' own cells, each once (neighbouring points mostly share one)
    base = np.empty(m, dtype=np.int64)
    for p in range(m):
        i0 = np.int64(np.floor(pts[p, 0] / cell))
        j0 = np.int64(np.floor(pts[p, 1] / cell))
        base[p] = (i0 + _OFF) * (2 * _OFF) + (j0 + _OFF)
    base = np.unique(base)
    q = np.empty(base.shape[0] * w * w, dtype=np.int64)
    n = 0
    for b in base:
        for di in range(-k, k + 1):
            for dj in range(-k, k + 1):
                q[n] = b + di * (2 * _OFF) + dj
                n += 1
    q = np.sort(q[:n])
    out = np.empty(keys.shape[0], dtype=np.int64)
    c = 0
    prev = np.int64(-1)
    for t in range(n):
        if t > 0 and q[t] == prev:
            continue
        prev = q[t]
        lo = np.searchsorted(keys, prev, side="left")
        hi = np.searchsorted(keys, prev, side="right")
        for r in range(lo, hi):
            out[c] = order[r]
            c += 1
    return out[:c].copy()  # not a view of the grid-sized buffer


class XZGrid:
    """Nodes binned by their x–z position ``xz`` (N, 2) into square cells of ``cell`` µm;
    ``ids`` (N,): the node ids that :meth:`candidates` returns (default 0..N−1)."""

    def __init__(self, xz: np.ndarray, cell: float, ids: np.ndarray | None = None) -> None:
        self.cell = float(cell)
        keys = self._keys(np.floor(xz / self.cell).astype(np.int64))
        order = np.argsort(keys, kind="stable")
        self.keys = keys[order]
        self.order = np.ascontiguousarray(order if ids is None else
                                          np.asarray(ids, dtype=np.int64)[order], dtype=np.int64)

    @staticmethod
    def _keys(ij: np.ndarray) -> np.ndarray:
        return (ij[:, 0] + _OFF) * (2 * _OFF) + (ij[:, 1] + _OFF)

    def candidates(self, pts: np.ndarray, radius: float) -> np.ndarray:
        """Ids (unsorted, each once) of the binned nodes in the cells that a disc of
        ``radius`` µm around any of ``pts`` (M, 2) overlaps: a superset of the nodes
        within ``radius`` of the points at their binned positions."""
        if self.keys.size == 0 or pts.shape[0] == 0:
            return np.zeros(0, dtype=np.int64)
        k = int(np.ceil(radius / self.cell))
        return _candidates(self.keys, self.order, np.ascontiguousarray(pts, dtype=np.float64),
                           self.cell, k)
