"""Which query points lie near a point set: a compiled exact distance test.

The active-set deposition filters thousands of candidate nodes or element midpoints
per sub-model build by their distance to the integrated part (:mod:`.active_set`).
A k-d tree built on the part and queried with every candidate cost about 0.8 µs per
candidate (40 ms per build of a 1 000-fibre model); here the points are hashed into
cubic cells of (a hair more than) the radius and each query looks at the 3^d cells
around it.

The test is strict, ``|q − p|² < r²`` with the squares summed in axis order, as
``scipy.spatial.cKDTree.query(..., distance_upper_bound=r)`` has a neighbour exactly
when the distance is below ``r`` — so the result is the same set.

Units: µm.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _cell_keys(ci: np.ndarray, lo: np.ndarray, span: np.ndarray) -> np.ndarray:
    """Row-major keys of integer cells ``ci`` (K, d) in the box ``lo + [0, span)``."""
    k = np.zeros(ci.shape[0], dtype=np.int64)
    for i in range(ci.shape[0]):
        key = 0
        for a in range(ci.shape[1]):
            key = key * span[a] + (ci[i, a] - lo[a])
        k[i] = key
    return k


@njit(cache=True)
def within(points: np.ndarray, queries: np.ndarray, r: float) -> np.ndarray:
    """``out[k]``: some row of ``points`` (M, d) lies at a distance below ``r`` µm of
    ``queries[k]`` (Q, d); d = 2 or 3. Returns bool (Q,)."""
    n_q, d = queries.shape
    out = np.zeros(n_q, dtype=np.bool_)
    m = points.shape[0]
    if m == 0 or n_q == 0 or not r > 0.0:
        return out
    # cells a hair wider than r: two points closer than r then lie in the same or
    # adjacent cells even where x / r rounds across a cell boundary (|x / r| ≲ 10⁶)
    inv = 1.0 / (r * (1.0 + 1e-9))
    ci = np.empty((m, d), dtype=np.int64)
    for i in range(m):
        for a in range(d):
            ci[i, a] = np.int64(np.floor(points[i, a] * inv))
    lo = np.empty(d, dtype=np.int64)
    span = np.empty(d, dtype=np.int64)
    for a in range(d):
        lo[a] = ci[:, a].min() - 1
        span[a] = ci[:, a].max() - lo[a] + 2
    keys = _cell_keys(ci, lo, span)
    order = np.argsort(keys, kind="mergesort")
    skeys = keys[order]
    r2 = r * r
    cq = np.empty(d, dtype=np.int64)
    n_nb = 3 ** d
    for k in range(n_q):
        outside = False
        for a in range(d):
            cq[a] = np.int64(np.floor(queries[k, a] * inv))
            # the points' cells lie in [lo + 1, lo + span − 2]: a query cell outside
            # [lo, lo + span − 1] has no neighbour cell with points
            if cq[a] < lo[a] or cq[a] > lo[a] + span[a] - 1:
                outside = True
        if outside:
            continue
        found = False
        for nb in range(n_nb):
            c = nb
            ok = True
            key = 0
            for a in range(d):
                off = (c // 3 ** (d - 1 - a)) % 3 - 1
                ca = cq[a] + off - lo[a]
                if ca < 0 or ca >= span[a]:
                    ok = False
                    break
                key = key * span[a] + ca
            if not ok:
                continue
            j = np.searchsorted(skeys, key)
            while j < m and skeys[j] == key:
                p = order[j]
                s = 0.0
                for a in range(d):
                    t = queries[k, a] - points[p, a]
                    s += t * t
                if s < r2:
                    found = True
                    break
                j += 1
            if found:
                break
        out[k] = found
    return out
