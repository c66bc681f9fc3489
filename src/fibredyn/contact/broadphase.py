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
from numba import njit, prange

from .narrowphase import closest_of_nodes

# --------------------------------------------------------------------------- kernels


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
def _bin_elements(x, conn, radius, active, cutoff_extra, cell_size):
    """The cell list shared by :func:`find_pairs`, :func:`close_pairs_binned` and
    :func:`partial_update`.

    Returns ``(n_active, lo, hi, c0, c1, start, items, nx, ny, nz, org, h)``: inflated
    capsule AABBs (E, 3), per-element inclusive cell ranges (E, 3), the CSR cell →
    element lists (elements ascending within each cell) of an ``nx × ny × nz`` grid,
    its origin (3,) and cell edge h (µm)."""
    n_el = conn.shape[0]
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
    c0 = np.zeros((n_el, 3), dtype=np.int64)
    c1 = np.zeros((n_el, 3), dtype=np.int64)
    if n_act < 2:
        return n_act, lo, hi, c0, c1, np.zeros(2, dtype=np.int64), \
            np.zeros(0, dtype=np.int64), 1, 1, 1, np.zeros(3), 1.0
    ext = top - org
    nx, ny, nz, h = _grid_dims(ext, cell_size, 8.0 * n_act)
    n_cells = nx * ny * nz
    inv_h = 1.0 / h

    # cell index ranges per element (inclusive)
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
    return n_act, lo, hi, c0, c1, start, items, nx, ny, nz, org, h


@njit(cache=True, inline="always")
def _owned_candidate(i, j, ix, iy, iz, c0, lo, hi, conn, radius, fibre, arc0, arc1,
                     exclusion_factor):
    """The pair (i, j) of cell (ix, iy, iz) is a candidate emitted from this cell: the
    cell holds the min corner of their AABB intersection, the AABBs overlap and the
    pair is not excluded by topology."""
    if max(c0[i, 0], c0[j, 0]) != ix:
        return False
    if max(c0[i, 1], c0[j, 1]) != iy:
        return False
    if max(c0[i, 2], c0[j, 2]) != iz:
        return False
    if not _overlap(lo, hi, i, j):
        return False
    return not _excluded(i, j, conn, radius, fibre, arc0, arc1, exclusion_factor)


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
    cap = out_pairs.shape[0]
    n_act, lo, hi, c0, c1, start, items, nx, ny, nz, _, _ = _bin_elements(
        x, conn, radius, active, cutoff_extra, cell_size)
    if n_act < 2:
        return 0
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
                        if not _owned_candidate(i, j, ix, iy, iz, c0, lo, hi, conn, radius,
                                                fibre, arc0, arc1, exclusion_factor):
                            continue
                        if n < cap:
                            out_pairs[n, 0] = i
                            out_pairs[n, 1] = j
                        n += 1
    return n


#: updates after its last re-reference before a node enters the affine fit again
FIT_SETTLE = 16
#: largest skin of a fast element (partial updates double it), in built skins
SKIN_GROWTH_CAP = 4.0
#: node count from which the per-step displacement pass runs on all threads
PARALLEL_NODES = 20000
#: node count from which the affine motion is refitted at every update
FIT_EVERY_NODES = 4096

#: fixed number of cell chunks of :func:`close_pairs_binned` (the output order, and so
#: every result downstream, does not depend on the thread count)
CLOSE_PAIR_CHUNKS = 64


@njit(cache=True, parallel=True)
def close_pairs_binned(x, conn, radius, fibre, arc0, arc1, cutoff_extra, exclusion_factor,
                       lo, hi, c0, start, items, nx, ny, nz, out_pairs, out_gaps):
    """The candidates of :func:`find_pairs` whose true capsule gap (segment distance
    minus both radii) is ``<= cutoff_extra`` — the Verlet list — with their gaps (µm)
    in ``out_gaps``, from the cell list of :func:`_bin_elements`, in parallel over
    chunks of cells.

    Each of the :data:`CLOSE_PAIR_CHUNKS` chunks writes into its own share of
    ``out_pairs``/``out_gaps`` (P rows each); the shares are then packed in chunk order.
    Returns ``(n, need)``: ``n`` pairs written in rows ``0 .. n − 1`` when ``need`` is
    0; otherwise a chunk overflowed its share and the caller must call again with at
    least ``need`` rows.
    """
    n_cells = nx * ny * nz
    n_chunks = CLOSE_PAIR_CHUNKS
    share = out_pairs.shape[0] // n_chunks
    counts = np.zeros(n_chunks, dtype=np.int64)
    for ch in prange(n_chunks):
        c_lo = (n_cells * ch) // n_chunks
        c_hi = (n_cells * (ch + 1)) // n_chunks
        base = ch * share
        m = 0
        for c in range(c_lo, c_hi):
            b0 = start[c]
            b1 = start[c + 1]
            if b1 - b0 < 2:
                continue
            iz = c % nz
            iy = (c // nz) % ny
            ix = c // (ny * nz)
            for u in range(b0, b1 - 1):
                i = items[u]
                for v in range(u + 1, b1):
                    j = items[v]
                    if not _owned_candidate(i, j, ix, iy, iz, c0, lo, hi, conn, radius,
                                            fibre, arc0, arc1, exclusion_factor):
                        continue
                    s_, t_, d2 = closest_of_nodes(x, conn[i, 0], conn[i, 1], conn[j, 0],
                                                  conn[j, 1])
                    rr = radius[i] + radius[j]
                    lim = (rr + cutoff_extra) * (1.0 + 1e-9)
                    if d2 > lim * lim:
                        continue
                    if m < share:
                        out_pairs[base + m, 0] = i
                        out_pairs[base + m, 1] = j
                        out_gaps[base + m] = np.sqrt(d2) - rr
                    m += 1
        counts[ch] = m
    worst = 0
    for ch in range(n_chunks):
        worst = max(worst, counts[ch])
    if worst > share:
        return 0, worst * n_chunks
    n = 0
    for ch in range(n_chunks):
        base = ch * share
        for m in range(counts[ch]):
            out_pairs[n, 0] = out_pairs[base + m, 0]
            out_pairs[n, 1] = out_pairs[base + m, 1]
            out_gaps[n] = out_gaps[base + m]
            n += 1
    return n, 0


@njit(cache=True)
def partial_update(x, x_ref, F, c, F_inv, conn, radius, active, fibre, arc0, arc1, cutoff,
                   eskin, skin_cap, sig, shrink, disp2, edisp2, exclusion_factor, lo, hi,
                   c0, start, items, nx, ny, nz, org, h, in_grid, side, n_side,
                   node_start, node_elems, ref_step, now, pairs, gaps, n_pairs):
    """Update the Verlet list for the nodes that moved, without a full rebuild.

    Invariant kept (the one a full build establishes at x_ref = x, with every element
    skin ``eskin`` equal to the built skin): the list holds every pair whose capsule
    gap at the *reference* positions ``x_ref`` is ``<= cutoff + (eskin_i + eskin_j)/2``,
    with ``gaps`` ≤ that gap. ``disp2``/``edisp2`` are the squared node and element
    displacements relative to the affine motion ``x ≈ F x_ref + c`` (see
    :func:`affine_fit`; ``F_inv`` its inverse) from :func:`relative_displacements`, and
    ``L_e = (σ·eskin_e − shrink)/2`` the element limits. The nodes of an active
    element e that moved more than ``L_e/2`` get the new reference
    ``x_ref = F⁻¹(x − c)``, where that relative displacement is zero; an element that
    passed its limit (a fast one: a broken end flying off) doubles its skin, up to
    ``skin_cap`` (µm), so that it needs updates less often; every element touching a
    re-referenced node ("moved") drops its
    pairs and is queried again at the new reference — against the elements still
    binned at their build position (``in_grid``: the cell list of the last full build,
    whose boxes hold them) and against the elements already re-referenced since
    (``side[:n_side]``, to which the moved ones are added; binned on the same grid at
    each update, O(S log S)). Pairs of two untouched
    elements keep their reference geometry, hence stay valid.

    Returns ``(n_pairs, n_side, n_kept)``, with ``n_pairs = −1`` when ``pairs`` or
    ``side`` is full (the caller then rebuilds from scratch). The first ``n_kept`` rows
    are the untouched pairs, in their old (sorted) order; the new pairs follow,
    unsorted (:func:`merge_new_pairs`).
    """
    n_el = conn.shape[0]
    moved = np.zeros(n_el, dtype=np.bool_)
    reref = np.zeros(x.shape[0], dtype=np.bool_)
    for e in range(n_el):
        if not active[e]:
            continue
        le = 0.5 * (sig * eskin[e] - shrink)
        half2 = 0.25 * le * le
        if edisp2[e] > half2:
            for k in range(2):
                if disp2[conn[e, k]] > half2:
                    reref[conn[e, k]] = True
            if edisp2[e] > le * le:
                eskin[e] = min(skin_cap, 2.0 * eskin[e])
    for nd in range(x.shape[0]):
        if reref[nd]:
            # new reference: the point the affine motion maps onto x (δ' = 0)
            ref_step[nd] = now
            for q in range(3):
                x_ref[nd, q] = (F_inv[q, 0] * (x[nd, 0] - c[0]) + F_inv[q, 1] * (x[nd, 1] - c[1])
                                + F_inv[q, 2] * (x[nd, 2] - c[2]))
            for u in range(node_start[nd], node_start[nd + 1]):
                moved[node_elems[u]] = True
    for e in range(n_el):
        if moved[e] and in_grid[e]:
            if n_side >= side.shape[0]:
                return -1, n_side, 0
            in_grid[e] = False
            side[n_side] = e
            n_side += 1
    m = 0
    for k in range(n_pairs):
        i = pairs[k, 0]
        j = pairs[k, 1]
        if moved[i] or moved[j]:
            continue
        pairs[m, 0] = i
        pairs[m, 1] = j
        gaps[m] = gaps[k]
        m += 1
    kept = m
    dims = (nx, ny, nz)
    inv_h = 1.0 / h
    # the re-referenced elements, binned on the same grid at their reference positions:
    # (cell, element) entries sorted by cell, and each element's first cell
    s_c0 = np.zeros((n_side, 3), dtype=np.int64)
    s_lo = np.empty((n_side, 3))
    s_hi = np.empty((n_side, 3))
    n_ent = 0
    for q in range(n_side):
        f = side[q]
        g = radius[f] + 0.5 * (cutoff + eskin[f])
        span = 1
        for k in range(3):
            s_lo[q, k] = min(x_ref[conn[f, 0], k], x_ref[conn[f, 1], k]) - g
            s_hi[q, k] = max(x_ref[conn[f, 0], k], x_ref[conn[f, 1], k]) + g
            top = dims[k] - 1
            a0 = min(max(int(np.floor((s_lo[q, k] - org[k]) * inv_h)), 0), top)
            a1 = min(max(int(np.floor((s_hi[q, k] - org[k]) * inv_h)), 0), top)
            s_c0[q, k] = a0
            span *= a1 - a0 + 1
        n_ent += span
    ent_cell = np.empty(n_ent, dtype=np.int64)
    ent_q = np.empty(n_ent, dtype=np.int64)
    u = 0
    for q in range(n_side):
        a1 = np.empty(3, dtype=np.int64)
        for k in range(3):
            a1[k] = min(max(int(np.floor((s_hi[q, k] - org[k]) * inv_h)), 0), dims[k] - 1)
        for ix in range(s_c0[q, 0], a1[0] + 1):
            for iy in range(s_c0[q, 1], a1[1] + 1):
                for iz in range(s_c0[q, 2], a1[2] + 1):
                    ent_cell[u] = (ix * ny + iy) * nz + iz
                    ent_q[u] = q
                    u += 1
    order = np.argsort(ent_cell, kind="mergesort")
    ent_cell = ent_cell[order]
    ent_q = ent_q[order]
    elo = np.empty(3)
    ehi = np.empty(3)
    ce0 = np.empty(3, dtype=np.int64)
    ce1 = np.empty(3, dtype=np.int64)
    cand = np.empty(256, dtype=np.int64)
    for e in range(n_el):
        if not (moved[e] and active[e]):
            continue
        a = conn[e, 0]
        b = conn[e, 1]
        g = radius[e] + 0.5 * (cutoff + eskin[e])
        for k in range(3):
            elo[k] = min(x_ref[a, k], x_ref[b, k]) - g
            ehi[k] = max(x_ref[a, k], x_ref[b, k]) + g
            top = dims[k] - 1
            ce0[k] = min(max(int(np.floor((elo[k] - org[k]) * inv_h)), 0), top)
            ce1[k] = min(max(int(np.floor((ehi[k] - org[k]) * inv_h)), 0), top)
        m, cand = _query_moved(e, elo, ehi, ce0, ce1, x_ref, conn, radius, active, fibre,
                               arc0, arc1, cutoff, eskin, exclusion_factor, lo, hi, c0, start,
                               items, ny, nz, in_grid, moved, side, s_c0, s_lo, s_hi,
                               ent_cell, ent_q, cand, pairs, gaps, m)
    if m > pairs.shape[0]:
        return -1, n_side, kept
    return m, n_side, kept


@njit(cache=True)
def _query_moved(e, elo, ehi, ce0, ce1, x_ref, conn, radius, active, fibre, arc0, arc1,
                 cutoff, eskin, exclusion_factor, lo, hi, c0, start, items, ny, nz, in_grid,
                 moved, side, s_c0, s_lo, s_hi, ent_cell, ent_q, cand, pairs, gaps, m):
    """The pairs of one re-referenced element e of :func:`partial_update` (box
    ``elo``/``ehi``, cells ``ce0..ce1``): appended from row m on; returns the new count,
    which exceeds ``pairs.shape[0]`` when the buffer is full (rows past the end are not
    written). ``cand`` is scratch for the elements whose boxes overlap e's (grown when
    full; returned with the count as ``(m, cand)``).

    A kernel of its own, called once per moved element, in two loops: the cell scan
    with the box tests written out, collecting candidates; then the topology exclusion
    and closest points. (Inlined into the scan, the helpers' array arguments were
    reference-counted at every candidate, ≈ 100 ns each.)"""
    n_ent = ent_cell.shape[0]
    nc = 0
    for ix in range(ce0[0], ce1[0] + 1):
        for iy in range(ce0[1], ce1[1] + 1):
            for iz in range(ce0[2], ce1[2] + 1):
                c = (ix * ny + iy) * nz + iz
                # against the elements still at their build position (the cell list)
                for u in range(start[c], start[c + 1]):
                    j = items[u]
                    if not (in_grid[j] and active[j]):
                        continue
                    if max(ce0[0], c0[j, 0]) != ix or max(ce0[1], c0[j, 1]) != iy \
                            or max(ce0[2], c0[j, 2]) != iz:
                        continue
                    if not (elo[0] <= hi[j, 0] and lo[j, 0] <= ehi[0] and elo[1] <= hi[j, 1]
                            and lo[j, 1] <= ehi[1] and elo[2] <= hi[j, 2] and lo[j, 2] <= ehi[2]):
                        continue
                    if nc == cand.shape[0]:
                        cand = np.concatenate((cand, np.empty_like(cand)))
                    cand[nc] = j
                    nc += 1
                # against the re-referenced elements (a pair of two moved ones once)
                v = np.searchsorted(ent_cell, c)
                while v < n_ent and ent_cell[v] == c:
                    q = ent_q[v]
                    v += 1
                    f = side[q]
                    if f == e or not active[f] or (moved[f] and f < e):
                        continue
                    if max(ce0[0], s_c0[q, 0]) != ix or max(ce0[1], s_c0[q, 1]) != iy \
                            or max(ce0[2], s_c0[q, 2]) != iz:
                        continue
                    if not (elo[0] <= s_hi[q, 0] and s_lo[q, 0] <= ehi[0]
                            and elo[1] <= s_hi[q, 1] and s_lo[q, 1] <= ehi[1]
                            and elo[2] <= s_hi[q, 2] and s_lo[q, 2] <= ehi[2]):
                        continue
                    if nc == cand.shape[0]:
                        cand = np.concatenate((cand, np.empty_like(cand)))
                    cand[nc] = f
                    nc += 1
    # topology exclusion (as :func:`_excluded`) and the reference gap, written out for
    # the same reason
    a0 = conn[e, 0]
    a1 = conn[e, 1]
    for k in range(nc):
        j = cand[k]
        b0 = conn[j, 0]
        b1 = conn[j, 1]
        if a0 == b0 or a0 == b1 or a1 == b0 or a1 == b1:
            continue
        rr = radius[e] + radius[j]
        if fibre[e] >= 0 and fibre[e] == fibre[j]:
            arc_gap = max(0.0, max(arc0[e], arc0[j]) - min(arc1[e], arc1[j]))
            if arc_gap < exclusion_factor * rr:
                continue
        s_, t_, d2 = closest_of_nodes(x_ref, a0, a1, b0, b1)
        lim = (rr + cutoff + 0.5 * (eskin[e] + eskin[j])) * (1.0 + 1e-9)
        if d2 > lim * lim:
            continue
        if m < pairs.shape[0]:
            pairs[m, 0] = min(e, j)
            pairs[m, 1] = max(e, j)
            gaps[m] = np.sqrt(d2) - rr
        m += 1
    return m, cand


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
def sort_pairs(pairs, gaps, n, n_el):
    """Sort ``pairs[:n]`` (and ``gaps[:n]`` with them) by ``(i, j)`` in place: a counting
    sort on i (O(n + E)), then insertion sort on j within each i (a few pairs each)."""
    count = np.zeros(n_el + 1, dtype=np.int64)
    for k in range(n):
        count[pairs[k, 0] + 1] += 1
    for e in range(n_el):
        count[e + 1] += count[e]
    fill = count[:-1].copy()
    tp = np.empty((n, 2), dtype=np.int64)
    tg = np.empty(n)
    for k in range(n):
        i = pairs[k, 0]
        q = fill[i]
        fill[i] += 1
        tp[q, 0] = i
        tp[q, 1] = pairs[k, 1]
        tg[q] = gaps[k]
    for e in range(n_el):
        for q in range(count[e] + 1, count[e + 1]):
            j = tp[q, 1]
            g = tg[q]
            r = q - 1
            while r >= count[e] and tp[r, 1] > j:
                tp[r + 1, 1] = tp[r, 1]
                tg[r + 1] = tg[r]
                r -= 1
            tp[r + 1, 1] = j
            tg[r + 1] = g
    for k in range(n):
        pairs[k, 0] = tp[k, 0]
        pairs[k, 1] = tp[k, 1]
        gaps[k] = tg[k]


@njit(cache=True)
def merge_new_pairs(pairs, gaps, n_sorted, n, n_el):
    """Sort ``pairs[:n]`` (and ``gaps``) by ``(i, j)`` when the first ``n_sorted`` rows are
    sorted already: the others (a partial update's new pairs, a few) are sorted by key
    and merged in, O(n + k log k) for k new rows."""
    k = n - n_sorted
    if k <= 0:
        return
    keys = np.empty(k, dtype=np.int64)
    for q in range(k):
        keys[q] = pairs[n_sorted + q, 0] * n_el + pairs[n_sorted + q, 1]
    order = np.argsort(keys, kind="mergesort")
    tp = pairs[n_sorted:n].copy()
    tg = gaps[n_sorted:n].copy()
    # merge from the back, in place: the sorted head stays where it is until overtaken
    a = n_sorted - 1
    b = k - 1
    for w in range(n - 1, -1, -1):
        if b < 0:
            break
        take_new = a < 0 or keys[order[b]] > pairs[a, 0] * n_el + pairs[a, 1]
        if take_new:
            r = order[b]
            pairs[w, 0] = tp[r, 0]
            pairs[w, 1] = tp[r, 1]
            gaps[w] = tg[r]
            b -= 1
        else:
            pairs[w, 0] = pairs[a, 0]
            pairs[w, 1] = pairs[a, 1]
            gaps[w] = gaps[a]
            a -= 1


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


@njit(cache=True, inline="always")
def _relative_displacement2(x, x_ref, i, f00, f01, f02, f10, f11, f12, f20, f21, f22,
                            c0, c1, c2):
    """|x_i − (F x_ref_i + c)|², µm²: node i's squared displacement from its reference
    position carried by the affine motion (F, c), given as scalars (row-major F)."""
    X0 = x_ref[i, 0]
    X1 = x_ref[i, 1]
    X2 = x_ref[i, 2]
    d0 = x[i, 0] - (f00 * X0 + f01 * X1 + f02 * X2 + c0)
    d1 = x[i, 1] - (f10 * X0 + f11 * X1 + f12 * X2 + c1)
    d2 = x[i, 2] - (f20 * X0 + f21 * X1 + f22 * X2 + c2)
    return d0 * d0 + d1 * d1 + d2 * d2


@njit(cache=True, inline="always")
def _inv3(a, out):
    """out = a⁻¹ for a (3, 3) by cofactors; returns det(a)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    if det == 0.0:
        return 0.0
    inv = 1.0 / det
    out[0, 0] = c00 * inv
    out[1, 0] = c01 * inv
    out[2, 0] = c02 * inv
    out[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) * inv
    out[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) * inv
    out[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) * inv
    out[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) * inv
    out[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) * inv
    out[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) * inv
    return det


@njit(cache=True, inline="always")
def _sym3_min_eigenvalue(a):
    """Smallest eigenvalue of a symmetric (3, 3) matrix (closed form: Smith 1961,
    trigonometric solution of the characteristic cubic)."""
    p1 = a[0, 1] ** 2 + a[0, 2] ** 2 + a[1, 2] ** 2
    q = (a[0, 0] + a[1, 1] + a[2, 2]) / 3.0
    if p1 == 0.0:
        return min(a[0, 0], min(a[1, 1], a[2, 2]))
    p2 = (a[0, 0] - q) ** 2 + (a[1, 1] - q) ** 2 + (a[2, 2] - q) ** 2 + 2.0 * p1
    p = np.sqrt(p2 / 6.0)
    b00 = (a[0, 0] - q) / p
    b11 = (a[1, 1] - q) / p
    b22 = (a[2, 2] - q) / p
    b01 = a[0, 1] / p
    b02 = a[0, 2] / p
    b12 = a[1, 2] / p
    r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
               + b02 * (b01 * b12 - b11 * b02))
    r = min(1.0, max(-1.0, r))
    phi = np.arccos(r) / 3.0
    return q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)


@njit(cache=True)
def affine_fit(x, x_ref, live, ref_step, now, settle, ridge, F, c, F_inv):
    """Least-squares affine motion of the live nodes from their reference positions,
    ``x ≈ F x_ref + c``: fills F (3, 3), c (3,) µm and F_inv (3, 3), and returns the
    smallest singular value σ of F (the least stretch of any direction).

    Used by :class:`NeighbourList` to measure displacements relative to the bulk
    motion: for material points p, q of two elements,
    ``|x_p − x_q| ≥ σ |X_p − X_q| − |δ'_p| − |δ'_q|`` with ``δ' = x − (F X + c)``,
    whatever F is, so the Verlet bounds stay exact; a good fit only makes δ' small in
    a mat that is stretched, sheared or rotated as a whole (a tensile test), where the
    plain displacements grow everywhere. The fit samples every ``N // 1024``-th node
    (all of them below 2048 nodes) among those not re-referenced in the last
    ``settle`` updates (``ref_step``: the update count at a node's last re-reference,
    ``now``: the current one): partial updates re-reference the fast
    nodes every few steps (broken fibre ends flying off), so they never tilt the fit,
    while a node re-referenced once (a vibration) joins it again. A direction in which the nodes
    spread (standard deviation) over no more than ``ridge`` (µm; the thickness of a
    thin mat: a few fibre diameters) keeps its unit stretch: there the fitted stretch
    would reflect contact penetrations and vibrations rather than a bulk motion, and
    (through σ) would shrink the list's reach; the others are fitted exactly (a
    pseudo-inverse of the covariance of the reference positions).
    Fewer than four fitted nodes, or a fit with σ ≤ 10⁻³: the identity (σ = 1,
    c = 0)."""
    for q in range(3):
        for r in range(3):
            F[q, r] = 1.0 if q == r else 0.0
            F_inv[q, r] = F[q, r]
        c[q] = 0.0
    # one pass of sums about a shift point (the first fitted node), scalars in registers
    o0 = o1 = o2 = 0.0
    found = False
    n = 0
    sX0 = sX1 = sX2 = sd0 = sd1 = sd2 = 0.0
    s00 = s01 = s02 = s11 = s12 = s22 = 0.0
    t00 = t01 = t02 = t10 = t11 = t12 = t20 = t21 = t22 = 0.0
    # at most ~2048 nodes (every stride-th): the bulk motion needs no more
    stride = max(1, x.shape[0] // 1024)
    for i in range(0, x.shape[0], stride):
        if not (live[i] and now - ref_step[i] >= settle):
            continue
        if not found:
            o0 = x_ref[i, 0]
            o1 = x_ref[i, 1]
            o2 = x_ref[i, 2]
            found = True
        X0 = x_ref[i, 0] - o0
        X1 = x_ref[i, 1] - o1
        X2 = x_ref[i, 2] - o2
        d0 = x[i, 0] - x_ref[i, 0]
        d1 = x[i, 1] - x_ref[i, 1]
        d2 = x[i, 2] - x_ref[i, 2]
        n += 1
        sX0 += X0
        sX1 += X1
        sX2 += X2
        sd0 += d0
        sd1 += d1
        sd2 += d2
        s00 += X0 * X0
        s01 += X0 * X1
        s02 += X0 * X2
        s11 += X1 * X1
        s12 += X1 * X2
        s22 += X2 * X2
        t00 += d0 * X0
        t01 += d0 * X1
        t02 += d0 * X2
        t10 += d1 * X0
        t11 += d1 * X1
        t12 += d1 * X2
        t20 += d2 * X0
        t21 += d2 * X1
        t22 += d2 * X2
    if n < 4:
        return 1.0
    m = np.array([sX0, sX1, sX2]) / n
    md = np.array([sd0, sd1, sd2]) / n
    cXX = np.array([[s00, s01, s02], [s01, s11, s12], [s02, s12, s22]])
    cdX = np.array([[t00, t01, t02], [t10, t11, t12], [t20, t21, t22]])
    for q in range(3):
        for r in range(3):
            cXX[q, r] -= n * m[q] * m[r]
            cdX[q, r] -= n * md[q] * m[r]
    # pseudo-inverse of cXX over the directions in which the nodes spread more than
    # ``ridge`` (eigenvalue n·ridge²): the others keep a zero gradient
    lam, V = np.linalg.eigh(cXX)
    floor = max(n * ridge * ridge, 1e-9 * lam[2], 1e-300)
    ci = np.zeros((3, 3))
    for k in range(3):
        if lam[k] > floor:
            for q in range(3):
                for r in range(3):
                    ci[q, r] += V[q, k] * V[r, k] / lam[k]
    # the displacement gradient A = cdX cXX⁻¹ (δ ≈ A (X − X̄) + δ̄), F = I + A, FᵀF
    A = np.zeros((3, 3))
    Fn = np.eye(3)
    for q in range(3):
        for r in range(3):
            for k in range(3):
                A[q, r] += cdX[q, k] * ci[k, r]
            Fn[q, r] += A[q, r]
    FtF = np.zeros((3, 3))
    for q in range(3):
        for r in range(3):
            for k in range(3):
                FtF[q, r] += Fn[k, q] * Fn[k, r]
    sig = np.sqrt(max(_sym3_min_eigenvalue(FtF), 0.0))
    Fi = np.empty((3, 3))
    if not (sig > 1e-3) or _inv3(Fn, Fi) == 0.0 or not np.isfinite(Fi.sum()):
        return 1.0
    for q in range(3):
        # c = δ̄ − A X̄ in absolute coordinates (X̄ = shift point + m)
        c[q] = md[q] - (A[q, 0] * (m[0] + o0) + A[q, 1] * (m[1] + o1) + A[q, 2] * (m[2] + o2))
        for r in range(3):
            F[q, r] = Fn[q, r]
            F_inv[q, r] = Fi[q, r]
    return sig


@njit(cache=True, inline="always")
def _relative_displacements_impl(x, x_ref, F, c, conn, active, active_ref, live, eskin, sig,
                                 shrink, disp2, edisp2):
    """Largest displacement (µm) of a node of an active element from its reference
    position carried by the affine motion (F, c) (:func:`_relative_displacement2`;
    F = I, c = 0: the plain displacement since the build), or −1 if a node of an
    active element e moved more than that element's limit
    ``L_e = (σ·eskin[e] − shrink)/2`` (:meth:`NeighbourList._fit`; the list must be
    updated), or −2 if an element became active again (it must be rebuilt). Elements that were eroded since the build need no rebuild
    (the contact kernels skip them); ``active_ref`` and ``live`` are updated for them,
    so that the nodes left only to eroded elements (debris) no longer count.
    ``disp2`` (N,) receives every node's squared displacement (µm²), ``edisp2`` (E,)
    the larger of its two nodes' for every element."""
    changed = False
    for e in range(active.shape[0]):
        if active[e] != active_ref[e]:
            if active[e]:
                return -2.0
            active_ref[e] = False
            changed = True
    if changed:
        _live_nodes(conn, active, live)
    # the motion in scalars, so that the loop keeps them in registers
    f00, f01, f02 = F[0, 0], F[0, 1], F[0, 2]
    f10, f11, f12 = F[1, 0], F[1, 1], F[1, 2]
    f20, f21, f22 = F[2, 0], F[2, 1], F[2, 2]
    c0_, c1_, c2_ = c[0], c[1], c[2]
    dmax = 0.0
    for i in prange(x.shape[0]):
        dd = _relative_displacement2(x, x_ref, i, f00, f01, f02, f10, f11, f12, f20, f21,
                                     f22, c0_, c1_, c2_)
        disp2[i] = dd
        if live[i]:
            dmax = max(dmax, dd)
    bad = 0
    for e in prange(conn.shape[0]):
        de = max(disp2[conn[e, 0]], disp2[conn[e, 1]])
        edisp2[e] = de
        if active[e]:
            le = 0.5 * (sig * eskin[e] - shrink)
            if not (le > 0.0 and de <= le * le):  # also NaN
                bad += 1
    if bad > 0:
        return -1.0
    return np.sqrt(dmax)


@njit(cache=True, parallel=True)
def relative_displacements(x, x_ref, F, c, conn, active, active_ref, live, eskin, sig, shrink,
                           disp2, edisp2):
    """:func:`_relative_displacements_impl` on all threads (large lists)."""
    return _relative_displacements_impl(x, x_ref, F, c, conn, active, active_ref, live, eskin,
                                        sig, shrink, disp2, edisp2)


@njit(cache=True)
def relative_displacements_serial(x, x_ref, F, c, conn, active, active_ref, live, eskin,
                                  sig, shrink, disp2, edisp2):
    """:func:`_relative_displacements_impl` on one thread: below ``PARALLEL_NODES`` nodes the
    start of a parallel region costs more than the pass."""
    return _relative_displacements_impl(x, x_ref, F, c, conn, active, active_ref, live, eskin,
                                        sig, shrink, disp2, edisp2)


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
    partial_updates : bool
        When nodes have moved past half the skin, re-reference only those and re-query
        the elements they belong to (:func:`partial_update`), keeping the cell list of
        the last full build; a full rebuild happens only when that is not possible
        (too many re-referenced elements, a full buffer, a reactivated element). Fast
        fibre ends then no longer force a full rebuild every few steps.
    affine : bool
        Measure node displacements relative to the affine motion of the whole set,
        fitted by least squares at every update (:func:`affine_fit`): a mat stretched,
        sheared or rotated as a whole (a tensile test) then keeps its list, where the
        plain displacements would pass half the skin everywhere. The bounds stay exact
        for any fit (they use the least stretch σ of the fitted F); False: plain
        displacements (F = I).

    Attributes
    ----------
    n_builds, n_grows, n_partial : int
        Number of full builds, of buffer growths and of partial updates.
    n_pairs : int
        Number of pairs in the current list.
    gaps : (n_pairs,) float64, µm
        Capsule gap (segment distance − r_i − r_j) of each pair at the last build.
    max_displacement : float, µm
        Largest node displacement from the reference positions carried by the fitted
        affine motion (the plain displacement since the build when ``affine`` is off or
        the fit is the identity), at the last :meth:`update`. A pair whose build gap g₀
        gives ``σ g₀ − gap_correction > 2 · max_displacement`` — or more than twice the
        largest displacement of its own four nodes (:attr:`element_displacement2`) —
        cannot be in contact now: the contact kernel skips it without computing its
        closest points.
    min_stretch : float
        σ, the smallest singular value of the fitted F (1 without the fit).
    gap_correction : float, µm
        ``max(0, 1 − σ) · max(r_i + r_j)``.
    """

    def __init__(
        self, skin, exclusion_factor=1.5, initial_capacity=4096, cutoff=0.0, cell_size=None,
        partial_updates=True, affine=True,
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
        self.partial_updates = bool(partial_updates)
        self.affine = bool(affine)
        self._identity_motion()
        self._rr_max = 0.0
        self._eskin = np.zeros(0)
        self._ref_step = np.zeros(0, dtype=np.int64)
        self._n_updates = 0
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
        self._disp2 = np.zeros(0)
        self._edisp2 = np.zeros(0)
        self.n_pairs = 0
        self.n_builds = 0
        self.n_grows = 0
        self._x_ref = None
        self._active_ref = None
        self._conn_shape = None
        self._grid = None
        self._node_elems = None
        self.n_partial = 0

    @property
    def capacity(self) -> int:
        return int(self._buf.shape[0])

    @property
    def pairs(self) -> np.ndarray:
        """(n_pairs, 2) int64 view of the current list, sorted by ``(i, j)`` (valid until
        the next rebuild)."""
        return self._buf[: self.n_pairs]

    @property
    def node_displacement2(self) -> np.ndarray:
        """(N,) squared displacement of every node from its reference position, µm² (at
        the last :meth:`update`)."""
        return self._disp2

    @property
    def element_displacement2(self) -> np.ndarray:
        """(E,) the larger :attr:`node_displacement2` of each element's two nodes, µm²."""
        return self._edisp2

    @property
    def gaps(self) -> np.ndarray:
        """(n_pairs,) capsule gaps of the listed pairs at the last build, µm."""
        return self._gaps[: self.n_pairs]

    def get_state(self) -> tuple[dict, dict]:
        """(arrays, scalars) that restore this list exactly for the contact kernels: the
        pairs and their reference gaps, the reference positions, element skins and
        affine motion. The cell list of the last full build is not kept, so the first
        update past a limit after a restore is a full rebuild."""
        arr = {"buf": self._buf, "gaps": self._gaps}
        if self._x_ref is not None:
            arr.update({"x_ref": self._x_ref, "active_ref": self._active_ref,
                        "ref_step": self._ref_step, "eskin": self._eskin,
                        "motion": np.concatenate([self._F.ravel(), self._c,
                                                  self._F_inv.ravel(),
                                                  [self.min_stretch, self.gap_correction,
                                                   self._shrink]])})
        sc = {"n_pairs": self.n_pairs, "n_builds": self.n_builds, "n_grows": self.n_grows,
              "n_partial": self.n_partial, "n_updates": self._n_updates, "skin": self.skin,
              "built_skin": self.built_skin}
        return arr, sc

    def set_state(self, arr: dict, sc: dict, conn, radius) -> None:
        """Restore :meth:`get_state` for the model of ``conn``/``radius``; older
        checkpoints without reference gaps, skins or motion get conservative values
        (every pair tested, the built skin, the identity motion)."""
        self._buf = np.array(arr["buf"])
        self._gaps = np.array(arr["gaps"]) if "gaps" in arr else \
            np.full(self._buf.shape[0], -np.inf)
        self.n_pairs = int(sc["n_pairs"])
        self.n_builds = int(sc["n_builds"])
        self.n_grows = int(sc["n_grows"])
        self.n_partial = int(sc.get("n_partial", 0))
        self.skin = float(sc.get("skin", self.skin))
        self.built_skin = float(sc.get("built_skin", self.skin))
        if "x_ref" not in arr:
            return
        conn = np.asarray(conn, dtype=np.int64)
        self._x_ref = np.array(arr["x_ref"])
        self._active_ref = np.array(arr["active_ref"])
        self._live = np.zeros(self._x_ref.shape[0], dtype=np.bool_)
        _live_nodes(conn, self._active_ref, self._live)
        self._conn_shape = conn.shape
        self._rr_max = 2.0 * float(np.max(radius))
        self._eskin = np.array(arr["eskin"]) if "eskin" in arr else \
            np.full(conn.shape[0], self.built_skin)
        self._identity_motion()
        if "motion" in arr:
            mo = np.array(arr["motion"], dtype=np.float64)
            self._F, self._c = mo[:9].reshape(3, 3), mo[9:12]
            self._F_inv = mo[12:21].reshape(3, 3)
            self.min_stretch, self.gap_correction, self._shrink = map(float, mo[21:24])
        if "ref_step" in arr:
            self._ref_step = np.array(arr["ref_step"])
            self._n_updates = int(sc["n_updates"])
        else:  # every node joins the fit at once
            self._ref_step = np.full(self._x_ref.shape[0], -FIT_SETTLE, dtype=np.int64)
            self._n_updates = 0

    def invalidate(self) -> None:
        """Force a rebuild at the next :meth:`update` (e.g. after radii or topology change)."""
        self._x_ref = None

    def kernel_state(self, x, conn) -> tuple | None:
        """The list's arrays and scalars for the compiled twin of :meth:`update`'s test
        (:func:`fibredyn.contact._block.contact_step`), or None when the list is not
        built for positions ``x`` (N, 3) and connectivity ``conn`` (E, 2) (the next
        :meth:`update` rebuilds). ``(arrays, scalars)``:

        * arrays: pairs (P, 2), gaps (P,) µm, x_ref (N, 3) µm, the affine motion F
          (3, 3), c (3,) µm, F⁻¹ (3, 3), live (N,) bool, ref_step (N,), element skins
          eskin (E,) µm, active_ref (E,) bool, disp2 (N,) µm², edisp2 (E,) µm² — the
          list's own arrays, changed in place by the compiled steps;
        * scalars (dict): min_stretch, gap_correction µm, shrink µm, max_displacement µm,
          rr_max µm, cutoff µm, n_updates, affine, n_pairs.

        After compiled steps, :meth:`commit_steps` writes the scalars back."""
        if self._x_ref is None or self._x_ref.shape != x.shape or \
                self._conn_shape != conn.shape or self._disp2.shape[0] != x.shape[0] or \
                self._edisp2.shape[0] != conn.shape[0]:
            return None
        arrays = (self.pairs, self.gaps, self._x_ref, self._F, self._c, self._F_inv,
                  self._live, self._ref_step, self._eskin, self._active_ref, self._disp2,
                  self._edisp2)
        scalars = {"min_stretch": self.min_stretch, "gap_correction": self.gap_correction,
                   "shrink": self._shrink, "max_displacement": self.max_displacement,
                   "rr_max": self._rr_max, "cutoff": self.cutoff,
                   "n_updates": self._n_updates, "affine": bool(self.affine),
                   "n_pairs": self.n_pairs}
        return arrays, scalars

    def commit_steps(self, n_updates: int, min_stretch: float, gap_correction: float,
                     shrink: float, max_displacement: float) -> None:
        """Take over the scalars of list tests done outside :meth:`update` on the arrays
        of :meth:`kernel_state` (the list itself stayed as built)."""
        self._n_updates = int(n_updates)
        self.min_stretch = float(min_stretch)
        self.gap_correction = float(gap_correction)
        self._shrink = float(shrink)
        self.max_displacement = float(max_displacement)

    def update(self, x, conn, radius, active, fibre, arc0, arc1):
        """Return ``(pairs, rebuilt)``; rebuild first if needed.

        Rebuilds on the first call, after :meth:`invalidate`, when the array shapes
        change, or when an element that was inactive at the last build is active. When a
        node of an active element has moved more than half the skin from its reference
        position, the list is updated: partially (:func:`partial_update`) if
        ``partial_updates`` and its buffers allow, else by a full rebuild. Erosion alone
        changes nothing: pairs of eroded elements stay listed until the next rebuild,
        and the contact kernels skip them. ``rebuilt`` is True after either kind of
        update. ``pairs`` is a (n_pairs, 2) int64 view (``i < j``, sorted) valid until
        the next update.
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
            if self._disp2.shape[0] != x.shape[0] or self._edisp2.shape[0] != n_el:
                self._disp2 = np.zeros(x.shape[0])
                self._edisp2 = np.zeros(n_el)
            self._n_updates += 1
            # the affine motion is refitted at every update (every FIT_SETTLE updates
            # below FIT_EVERY_NODES nodes, where the fit's fixed cost shows), and when
            # the relative displacements pass a limit (a fresher motion may keep the
            # list); any F gives exact bounds, so a stale one only tests more pairs
            every = 1 if x.shape[0] >= FIT_EVERY_NODES else FIT_SETTLE
            refit = self.affine and self._n_updates % every == 0
            if refit:
                self._fit(x, self._rr_max)
            dmax = self._displacements(x, conn, active)
            if dmax == -1.0 and self.affine and not refit:
                self._fit(x, self._rr_max)
                dmax = self._displacements(x, conn, active)
            if dmax >= 0.0:
                self.max_displacement = float(dmax)
                return self.pairs, False
            if dmax == -1.0 and self.min_stretch * self.built_skin > self._shrink and \
                    self._partial(x, conn, radius, active, fibre, arc0, arc1):
                return self.pairs, True

        self.skin = _check_number(
            "skin", self.skin, minimum=0.0, strict=True, allowed="a finite number > 0 (µm)"
        )
        extra = self.cutoff + self.skin
        h = self.cell_size
        if h is None:
            h = default_cell_size(x, conn, radius, active, extra)
        if self._gaps.shape[0] < self._buf.shape[0]:
            self._gaps = np.empty(self._buf.shape[0])
        n_act, lo, hi, c0, c1, start, items, nx, ny, nz, org, hh = _bin_elements(
            x, conn, radius, active, extra, h)
        while True:
            n, need = (0, 0) if n_act < 2 else close_pairs_binned(
                x, conn, radius, fibre, arc0, arc1, extra, self.exclusion_factor, lo, hi, c0,
                start, items, nx, ny, nz, self._buf, self._gaps)
            if need == 0:
                break
            cap = self._buf.shape[0]
            while cap < need:
                cap *= 2
            self._buf = np.empty((cap, 2), dtype=np.int64)
            self._gaps = np.empty(cap)
            self.n_grows += 1
        # sorted by (i, j): the contact history (keyed i·E + j) then comes out sorted
        # from the force kernel, with no sort per step
        if n > 1:
            sort_pairs(self._buf, self._gaps, n, n_el)
        self.n_pairs = int(n)
        self.max_displacement = 0.0
        self._disp2 = np.zeros(x.shape[0])
        self._edisp2 = np.zeros(n_el)
        self.built_skin = self.skin
        self.n_builds += 1
        self._identity_motion()
        self._rr_max = 2.0 * float(radius.max()) if n_el else 0.0
        self._x_ref = x.copy()
        self._eskin = np.full(n_el, self.skin)
        # a full build keeps the memory of the nodes re-referenced recently (fast ones
        # stay out of the affine fit)
        if self._ref_step.shape[0] != x.shape[0]:
            self._ref_step = np.full(x.shape[0], -FIT_SETTLE, dtype=np.int64)
            self._n_updates = 0
        self._active_ref = active.copy()
        self._live = np.zeros(x.shape[0], dtype=np.bool_)
        _live_nodes(conn, active, self._live)
        self._conn_shape = conn.shape
        # kept for partial updates: the cell list, and which elements it still holds
        self._grid = (lo, hi, c0, start, items, nx, ny, nz, org, hh) if n_act >= 2 else None
        self._in_grid = np.ones(n_el, dtype=np.bool_)
        self._side = np.empty(max(256, n_el // 4), dtype=np.int64)
        self._n_side = 0
        if self._node_elems is None or self._node_elems.shape[0] != 2 * n_el:
            order = np.argsort(conn.ravel(), kind="stable")
            self._node_elems = (order // 2).astype(np.int64)
            self._node_start = np.searchsorted(conn.ravel()[order],
                                               np.arange(x.shape[0] + 1)).astype(np.int64)
        return self.pairs, True

    def _identity_motion(self) -> None:
        self._F = np.eye(3)
        self._F_inv = np.eye(3)
        self._c = np.zeros(3)
        self.min_stretch = 1.0
        self.gap_correction = 0.0
        self._shrink = 0.0

    def _fit(self, x, rr_max: float) -> tuple[float, float]:
        """Fit the affine motion (if ``affine``; the identity otherwise); return
        ``(σ, shrink)``, also kept as ``min_stretch`` and ``_shrink``. A pair left
        out of the list had a reference gap g₀ above ``cutoff + (s_i + s_j)/2`` (s: the
        element skins); now its gap is at least
        ``σ (g₀ + r_i + r_j) − (r_i + r_j) − δ'_i − δ'_j`` with δ' the elements' largest
        relative node displacements (:func:`affine_fit`), which stays above ``cutoff``
        while every element keeps ``δ'_e ≤ L_e = (σ s_e − shrink)/2``,
        ``shrink = max(0, 1 − σ)·(cutoff + rr_max)`` (rr_max: the largest r_i + r_j).
        For the kernels' skip test, a listed pair's gap is at least
        ``σ g₀ − gap_correction − (δ'_i + δ'_j)`` with
        ``gap_correction = max(0, 1 − σ)·rr_max``."""
        if self.affine:
            sig = float(affine_fit(x, self._x_ref, self._live, self._ref_step,
                                   self._n_updates, FIT_SETTLE, rr_max, self._F,
                                   self._c, self._F_inv))
        else:
            sig = 1.0
        self.min_stretch = sig
        self.gap_correction = max(0.0, 1.0 - sig) * rr_max
        self._shrink = max(0.0, 1.0 - sig) * (self.cutoff + rr_max)
        return sig, self._shrink

    def _displacements(self, x, conn, active) -> float:
        """:func:`relative_displacements` with the current motion and element skins (on all
        threads from ``PARALLEL_NODES`` nodes): fills the node and element relative
        displacements; returns the largest, or −1 / −2 (update / rebuild needed)."""
        pass_ = relative_displacements if x.shape[0] >= PARALLEL_NODES else \
            relative_displacements_serial
        return float(pass_(x, self._x_ref, self._F, self._c, conn, active, self._active_ref,
                           self._live, self._eskin, self.min_stretch, self._shrink,
                           self._disp2, self._edisp2))

    def _partial(self, x, conn, radius, active, fibre, arc0, arc1) -> bool:
        """A partial update (see :func:`partial_update`) with the current motion; False
        if a full rebuild is needed instead (no cell list, or a buffer would overflow)."""
        if self._grid is None or not self.partial_updates:
            return False
        lo, hi, c0, start, items, nx, ny, nz, org, h = self._grid
        n, n_side, kept = partial_update(
            x, self._x_ref, self._F, self._c, self._F_inv, conn, radius, active, fibre,
            arc0, arc1, self.cutoff, self._eskin, SKIN_GROWTH_CAP * self.built_skin,
            self.min_stretch, self._shrink, self._disp2, self._edisp2, self.exclusion_factor, lo, hi, c0, start,
            items, nx, ny, nz, org, h, self._in_grid, self._side, self._n_side,
            self._node_start, self._node_elems, self._ref_step, self._n_updates, self._buf,
            self._gaps, self.n_pairs)
        if n < 0:
            return False
        self._n_side = int(n_side)
        if n > 1:
            merge_new_pairs(self._buf, self._gaps, kept, n, conn.shape[0])
        self.n_pairs = int(n)
        self.n_partial += 1
        dmax = self._displacements(x, conn, active)
        self.max_displacement = max(dmax, 0.0)
        return dmax >= 0.0
