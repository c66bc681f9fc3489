"""Broad phase for capsule contact: a cell list over element AABBs, with a Verlet skin.

Candidate criterion (identical in :func:`find_pairs` and :func:`brute_force_pairs`):
elements ``i < j``, both active, whose capsule AABBs (segment AABB grown by the
element radius) are separated by at most ``cutoff_extra`` along every axis, i.e. the
AABBs overlap once each is inflated by ``cutoff_extra / 2``. Any pair whose capsule
surface distance (segment distance minus both radii) is ``<= cutoff_extra`` passes.

Exclusions (never emitted):

* inactive (eroded) elements, ``active[e] == False``;
* pairs sharing a node;
* pairs in the same fibre (``fibre[i] == fibre[j] >= 0``) whose reference arc-length
  gap ``max(0, max(arc0_i, arc0_j) - min(arc1_i, arc1_j))`` is
  ``< exclusion_factor * (radius[i] + radius[j])``. A negative fibre id means "not in a
  fibre" and disables this rule.

Cost of :func:`find_pairs` is O(E + pairs) at uniform density: elements are binned into a
uniform grid (at most ``8 * n_active`` cells) over the bounding box of the active
elements, each element into every cell its inflated AABB touches, and each pair is
tested only in the cells both touch and emitted only from the cell that holds the min
corner of their AABB intersection (so exactly once).

Units: µm. Arrays: ``x`` (N, 3) float64, ``conn`` (E, 2) int64, ``radius``/``arc0``/
``arc1`` (E,) float64, ``active`` (E,) bool, ``fibre`` (E,) int64, pairs (P, 2) int64.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .narrowphase import closest_of_nodes

# --------------------------------------------------------------------------- kernels


@njit(cache=True)
def _prune_by_distance(x, conn, radius, pairs, n, extra, gaps):
    """Compact ``pairs[:n]`` in place to those with capsule gap <= extra; return count.
    ``gaps[:count]`` receives their capsule gaps (µm) at ``x``."""
    m = 0
    for k in range(n):
        i = pairs[k, 0]
        j = pairs[k, 1]
        s, t, d2 = closest_of_nodes(x, conn[i, 0], conn[i, 1], conn[j, 0], conn[j, 1])
        rr = radius[i] + radius[j]
        lim = (rr + extra) * (1.0 + 1e-9)
        if d2 <= lim * lim:
            pairs[m, 0] = i
            pairs[m, 1] = j
            gaps[m] = np.sqrt(d2) - rr
            m += 1
    return m


@njit(cache=True)
def _capsule_aabbs(x, conn, radius, active, inflate):
    """(E, 3) lower and upper corners of each capsule AABB grown by ``inflate`` (µm)."""
    n_el = conn.shape[0]
    lo = np.empty((n_el, 3))
    hi = np.empty((n_el, 3))
    for e in range(n_el):
        if not active[e]:
            continue
        a = conn[e, 0]
        b = conn[e, 1]
        g = radius[e] + inflate
        for k in range(3):
            xa = x[a, k]
            xb = x[b, k]
            if xa <= xb:
                lo[e, k] = xa - g
                hi[e, k] = xb + g
            else:
                lo[e, k] = xb - g
                hi[e, k] = xa + g
    return lo, hi


@njit(cache=True, inline="always")
def _overlap(lo, hi, i, j):
    return (
        lo[i, 0] <= hi[j, 0]
        and lo[j, 0] <= hi[i, 0]
        and lo[i, 1] <= hi[j, 1]
        and lo[j, 1] <= hi[i, 1]
        and lo[i, 2] <= hi[j, 2]
        and lo[j, 2] <= hi[i, 2]
    )


@njit(cache=True, inline="always")
def _excluded(i, j, conn, radius, fibre, arc0, arc1, exclusion_factor):
    """True if the pair is excluded by topology (shared node or near along one fibre)."""
    a0 = conn[i, 0]
    a1 = conn[i, 1]
    b0 = conn[j, 0]
    b1 = conn[j, 1]
    if a0 == b0 or a0 == b1 or a1 == b0 or a1 == b1:
        return True
    if fibre[i] >= 0 and fibre[i] == fibre[j]:
        gap = max(arc0[i], arc0[j]) - min(arc1[i], arc1[j])
        if gap < 0.0:
            gap = 0.0
        if gap < exclusion_factor * (radius[i] + radius[j]):
            return True
    return False


@njit(cache=True)
def _grid_dims(ext, h, max_cells):
    """Cells per axis for extents ``ext`` (3,) at cell size ``h``; grows ``h`` past the cap."""
    while True:
        nx = int(ext[0] / h) + 1
        ny = int(ext[1] / h) + 1
        nz = int(ext[2] / h) + 1
        if float(nx) * float(ny) * float(nz) <= max_cells:
            return nx, ny, nz, h
        h *= 1.25


@njit(cache=True)
def find_pairs(
    x, conn, radius, active, fibre, arc0, arc1, cutoff_extra, exclusion_factor, cell_size, out_pairs
):
    """Candidate contact pairs by a cell list (see the module docstring for the criterion).

    Parameters
    ----------
    x, conn, radius, active, fibre, arc0, arc1
        Shapes and units as in the module docstring.
    cutoff_extra : float, µm
        Separation of capsule AABBs (per axis) up to which a pair is a candidate (skin).
    exclusion_factor : float
        Same-fibre exclusion: arc gap ``< exclusion_factor * (r_i + r_j)`` is skipped.
    cell_size : float, µm, > 0
        Edge of the grid cells; enlarged internally (×1.25 steps) if the grid over the
        bounding box of the active elements would exceed ``8 * n_active`` cells.
    out_pairs : (P, 2) int64
        Output buffer; pairs ``(i, j)`` with ``i < j`` are written in rows
        ``0 .. min(n, P) - 1``.

    Returns
    -------
    int
        ``n``, the true number of candidate pairs. If ``n > P`` only the first ``P`` were
        written: the caller must grow the buffer to at least ``n`` and call again.
    """
    n_el = conn.shape[0]
    cap = out_pairs.shape[0]
    if not (cell_size > 0.0) or not math.isfinite(cell_size):
        raise ValueError("find_pairs: cell_size must be finite and > 0")
    lo, hi = _capsule_aabbs(x, conn, radius, active, 0.5 * cutoff_extra)

    # bounding box of active elements
    n_act = 0
    org = np.full(3, np.inf)
    top = np.full(3, -np.inf)
    for e in range(n_el):
        if not active[e]:
            continue
        n_act += 1
        for k in range(3):
            if not (math.isfinite(lo[e, k]) and math.isfinite(hi[e, k])):
                raise ValueError("find_pairs: non-finite coordinates or radii in active elements")
            if lo[e, k] < org[k]:
                org[k] = lo[e, k]
            if hi[e, k] > top[k]:
                top[k] = hi[e, k]
    if n_act < 2:
        return 0
    ext = top - org
    nx, ny, nz, h = _grid_dims(ext, cell_size, 8.0 * n_act)
    n_cells = nx * ny * nz
    inv_h = 1.0 / h

    # cell index ranges per element (inclusive)
    c0 = np.zeros((n_el, 3), dtype=np.int64)
    c1 = np.zeros((n_el, 3), dtype=np.int64)
    dims = (nx, ny, nz)
    for e in range(n_el):
        if not active[e]:
            continue
        for k in range(3):
            i0 = int((lo[e, k] - org[k]) * inv_h)
            i1 = int((hi[e, k] - org[k]) * inv_h)
            m = dims[k] - 1
            c0[e, k] = min(i0, m)
            c1[e, k] = min(i1, m)

    # CSR binning: counts, prefix sum, fill (elements ascending within each cell)
    start = np.zeros(n_cells + 1, dtype=np.int64)
    for e in range(n_el):
        if not active[e]:
            continue
        for ix in range(c0[e, 0], c1[e, 0] + 1):
            for iy in range(c0[e, 1], c1[e, 1] + 1):
                for iz in range(c0[e, 2], c1[e, 2] + 1):
                    start[(ix * ny + iy) * nz + iz + 1] += 1
    for c in range(n_cells):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    items = np.empty(start[n_cells], dtype=np.int64)
    for e in range(n_el):
        if not active[e]:
            continue
        for ix in range(c0[e, 0], c1[e, 0] + 1):
            for iy in range(c0[e, 1], c1[e, 1] + 1):
                for iz in range(c0[e, 2], c1[e, 2] + 1):
                    c = (ix * ny + iy) * nz + iz
                    items[fill[c]] = e
                    fill[c] += 1

    # pairs per cell, each emitted only from the cell holding its intersection's min corner
    n = 0
    for ix in range(nx):
        for iy in range(ny):
            for iz in range(nz):
                c = (ix * ny + iy) * nz + iz
                b0 = start[c]
                b1 = start[c + 1]
                for u in range(b0, b1 - 1):
                    i = items[u]
                    for v in range(u + 1, b1):
                        j = items[v]
                        if max(c0[i, 0], c0[j, 0]) != ix:
                            continue
                        if max(c0[i, 1], c0[j, 1]) != iy:
                            continue
                        if max(c0[i, 2], c0[j, 2]) != iz:
                            continue
                        if not _overlap(lo, hi, i, j):
                            continue
                        if _excluded(i, j, conn, radius, fibre, arc0, arc1, exclusion_factor):
                            continue
                        if n < cap:
                            out_pairs[n, 0] = i
                            out_pairs[n, 1] = j
                        n += 1
    return n


@njit(cache=True)
def brute_force_pairs(
    x, conn, radius, active, fibre, arc0, arc1, cutoff_extra, exclusion_factor, out_pairs
):
    """All-pairs O(E²) reference for :func:`find_pairs` (tests only); same criterion.

    Writes pairs ``(i, j)``, ``i < j``, in lexicographic order into ``out_pairs`` as far as
    they fit and returns the true count (see :func:`find_pairs`).
    """
    n_el = conn.shape[0]
    cap = out_pairs.shape[0]
    lo, hi = _capsule_aabbs(x, conn, radius, active, 0.5 * cutoff_extra)
    n = 0
    for i in range(n_el):
        if not active[i]:
            continue
        for j in range(i + 1, n_el):
            if not active[j]:
                continue
            if not _overlap(lo, hi, i, j):
                continue
            if _excluded(i, j, conn, radius, fibre, arc0, arc1, exclusion_factor):
                continue
            if n < cap:
                out_pairs[n, 0] = i
                out_pairs[n, 1] = j
            n += 1
    return n


@njit(cache=True)
def default_cell_size(x, conn, radius, active, cutoff_extra):
    """Default cell edge (µm) for :func:`find_pairs`.

    ``max(max_e 2 r_e + cutoff_extra, 1.25 * mean edge of the inflated capsule AABBs)``
    over the active elements (mean over elements and the three axes); 1.0 if none is
    active. Each AABB then touches about 2 cells per axis at most, which measured
    fastest on fibre mats and isotropic segment sets (about 1.5x the element length).
    """
    rmax = 0.0
    total = 0.0
    n = 0
    for e in range(conn.shape[0]):
        if not active[e]:
            continue
        a = conn[e, 0]
        b = conn[e, 1]
        for k in range(3):
            total += abs(x[b, k] - x[a, k])
        total += 3.0 * (2.0 * radius[e] + cutoff_extra)
        rmax = max(rmax, radius[e])
        n += 1
    if n == 0:
        return 1.0
    h = max(2.0 * rmax + cutoff_extra, 1.25 * total / (3.0 * n))
    if not (h > 0.0) or not math.isfinite(h):
        return 1.0
    return h


@njit(cache=True)
def _live_nodes(conn, active, live):
    """``live[node]`` = the node belongs to an active element."""
    live[:] = False
    for e in range(conn.shape[0]):
        if active[e]:
            live[conn[e, 0]] = True
            live[conn[e, 1]] = True


@njit(cache=True)
def _max_displacement(x, x_ref, conn, active, active_ref, live, limit2):
    """Largest displacement since the build (µm) of a node of an active element, or −1
    if a rebuild is needed: an element became active again, or such a node moved more
    than ``sqrt(limit2)``. Elements that were eroded since the build need no rebuild
    (the contact kernels skip them); ``active_ref`` and ``live`` are updated for them,
    so that the nodes left only to eroded elements (debris) no longer count."""
    changed = False
    for e in range(active.shape[0]):
        if active[e] != active_ref[e]:
            if active[e]:
                return -1.0
            active_ref[e] = False
            changed = True
    if changed:
        _live_nodes(conn, active, live)
    dmax = 0.0
    for i in range(x.shape[0]):
        if not live[i]:
            continue
        d0 = x[i, 0] - x_ref[i, 0]
        d1 = x[i, 1] - x_ref[i, 1]
        d2 = x[i, 2] - x_ref[i, 2]
        dd = d0 * d0 + d1 * d1 + d2 * d2
        if not (dd <= limit2):  # also catches NaN
            return -1.0
        if dd > dmax:
            dmax = dd
    return np.sqrt(dmax)


# --------------------------------------------------------------------------- class


def _check_number(name, value, *, minimum, strict, allowed):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {allowed}, got {value!r}") from None
    if not math.isfinite(v) or (v <= minimum if strict else v < minimum):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return v


class NeighbourList:
    """Verlet neighbour list of candidate contact pairs, rebuilt by :func:`find_pairs`.

    Parameters
    ----------
    skin : float, µm, > 0
        Verlet skin. The list is rebuilt when a node has moved more than half the skin
        it was built with since the last build, so between builds it contains every
        pair whose capsule gap is ``<= cutoff`` (radii and connectivity unchanged).
        The attribute may be changed between updates: the new value is used from the
        next build on (the current list keeps the skin it was built with,
        ``built_skin``).
    exclusion_factor : float, >= 0
        Same-fibre exclusion factor (see the module docstring).
    initial_capacity : int, >= 1
        Initial number of rows of the pair buffer; doubled on overflow.
    cutoff : float, µm, >= 0
        Gap up to which pairs are guaranteed listed (0: touching/penetrating pairs).
        The AABB separation used is ``cutoff + skin``.
    cell_size : float or None, µm
        Grid cell edge; ``None`` uses :func:`default_cell_size` at each build.

    Attributes
    ----------
    n_builds, n_grows : int
        Number of builds (kernel runs that produced a list) and buffer growths.
    n_pairs : int
        Number of pairs in the current list.
    gaps : (n_pairs,) float64, µm
        Capsule gap (segment distance − r_i − r_j) of each pair at the last build.
    max_displacement : float, µm
        Largest node displacement since the last build (at the last :meth:`update`).
        No pair's gap can have shrunk by more than twice this, so a pair whose build
        gap exceeds ``2 · max_displacement`` cannot be in contact now: the contact
        kernel skips it without computing its closest points.
    """

    def __init__(
        self, skin, exclusion_factor=1.5, initial_capacity=4096, cutoff=0.0, cell_size=None
    ):
        self.skin = _check_number(
            "skin", skin, minimum=0.0, strict=True, allowed="a finite number > 0 (µm)"
        )
        self.exclusion_factor = _check_number(
            "exclusion_factor",
            exclusion_factor,
            minimum=0.0,
            strict=False,
            allowed="a finite number >= 0",
        )
        self.cutoff = _check_number(
            "cutoff", cutoff, minimum=0.0, strict=False, allowed="a finite number >= 0 (µm)"
        )
        if cell_size is not None:
            cell_size = _check_number(
                "cell_size",
                cell_size,
                minimum=0.0,
                strict=True,
                allowed="None or a finite number > 0 (µm)",
            )
        self.cell_size = cell_size
        if (
            isinstance(initial_capacity, bool)
            or not isinstance(initial_capacity, (int, np.integer))
            or initial_capacity < 1
        ):
            raise ValueError(f"initial_capacity must be an integer >= 1, got {initial_capacity!r}")
        self._buf = np.empty((int(initial_capacity), 2), dtype=np.int64)
        self._gaps = np.empty(int(initial_capacity))
        self.max_displacement = 0.0
        self.built_skin = self.skin
        self.n_pairs = 0
        self.n_builds = 0
        self.n_grows = 0
        self._x_ref = None
        self._active_ref = None
        self._conn_shape = None

    @property
    def capacity(self) -> int:
        return int(self._buf.shape[0])

    @property
    def pairs(self) -> np.ndarray:
        """(n_pairs, 2) int64 view of the current list, sorted by ``(i, j)`` (valid until
        the next rebuild)."""
        return self._buf[: self.n_pairs]

    @property
    def gaps(self) -> np.ndarray:
        """(n_pairs,) capsule gaps of the listed pairs at the last build, µm."""
        return self._gaps[: self.n_pairs]

    def invalidate(self) -> None:
        """Force a rebuild at the next :meth:`update` (e.g. after radii or topology change)."""
        self._x_ref = None

    def update(self, x, conn, radius, active, fibre, arc0, arc1):
        """Return ``(pairs, rebuilt)``; rebuild first if needed.

        Rebuilds on the first call, after :meth:`invalidate`, when the array shapes
        change, when an element that was inactive at the last build is active, or when a
        node of an active element has moved more than ``skin / 2`` since the last build.
        Erosion alone does not rebuild: pairs of eroded elements stay listed until the
        next rebuild, and the contact kernels skip them. ``pairs`` is a (n_pairs, 2)
        int64 view (``i < j``) valid until the next rebuild.
        """
        x = np.asarray(x, dtype=np.float64)
        conn = np.asarray(conn, dtype=np.int64)
        active = np.asarray(active, dtype=np.bool_)
        if x.ndim != 2 or x.shape[1] != 3:
            raise ValueError(f"x must have shape (N, 3), got {x.shape}")
        if conn.ndim != 2 or conn.shape[1] != 2:
            raise ValueError(f"conn must have shape (E, 2), got {conn.shape}")
        n_el = conn.shape[0]
        radius = np.asarray(radius, dtype=np.float64)
        fibre = np.asarray(fibre, dtype=np.int64)
        arc0 = np.asarray(arc0, dtype=np.float64)
        arc1 = np.asarray(arc1, dtype=np.float64)
        for name, arr in (
            ("radius", radius),
            ("active", active),
            ("fibre", fibre),
            ("arc0", arc0),
            ("arc1", arc1),
        ):
            if arr.shape != (n_el,):
                raise ValueError(f"{name} must have shape (E,) = ({n_el},), got {arr.shape}")

        if (
            self._x_ref is not None
            and self._x_ref.shape == x.shape
            and self._conn_shape == conn.shape
        ):
            dmax = _max_displacement(x, self._x_ref, conn, active, self._active_ref,
                                     self._live, (0.5 * self.built_skin) ** 2)
            if dmax >= 0.0:
                self.max_displacement = float(dmax)
                return self.pairs, False

        self.skin = _check_number(
            "skin", self.skin, minimum=0.0, strict=True, allowed="a finite number > 0 (µm)"
        )
        extra = self.cutoff + self.skin
        h = self.cell_size
        if h is None:
            h = default_cell_size(x, conn, radius, active, extra)
        while True:
            n = find_pairs(
                x,
                conn,
                radius,
                active,
                fibre,
                arc0,
                arc1,
                extra,
                self.exclusion_factor,
                h,
                self._buf,
            )
            if n <= self._buf.shape[0]:
                break
            cap = self._buf.shape[0]
            while cap < n:
                cap *= 2
            self._buf = np.empty((cap, 2), dtype=np.int64)
            self._gaps = np.empty(cap)
            self.n_grows += 1
        # keep only the pairs whose true capsule gap is within reach before the next
        # rebuild (about a third of the box-overlap candidates): less work every step
        if self._gaps.shape[0] < self._buf.shape[0]:
            self._gaps = np.empty(self._buf.shape[0])
        n = _prune_by_distance(x, conn, radius, self._buf, int(n), extra, self._gaps)
        # sorted by (i, j): the contact history (keyed i·E + j) then comes out sorted
        # from the force kernel, with no sort per step
        if n > 1:
            head = self._buf[:n]
            order = np.argsort(head[:, 0] * n_el + head[:, 1], kind="stable")
            head[:] = head[order]
            self._gaps[:n] = self._gaps[:n][order]
        self.n_pairs = int(n)
        self.max_displacement = 0.0
        self.built_skin = self.skin
        self.n_builds += 1
        self._x_ref = x.copy()
        self._active_ref = active.copy()
        self._live = np.zeros(x.shape[0], dtype=np.bool_)
        _live_nodes(conn, active, self._live)
        self._conn_shape = conn.shape
        return self.pairs, True
