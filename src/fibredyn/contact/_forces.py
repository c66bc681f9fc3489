"""Contact force kernels (Numba): penalty normal force, friction of eq. (1); bonds: _bonds.

Beam–beam (capsule) contact between element pairs from the neighbour list.
For a pair (i, j) with closest points at parameters s, t and unit normal n (from j
to i), gap g = d − (r_i + r_j):

* normal force (penalty, Wriggers & Zavarise 1997): ``F_n = max(0, k p + c ṗ)`` for
  penetration ``p = −g > 0``, the dashpot ``c = 2ξ√(k m_eff)`` (ξ = damping_ratio)
  acting while the contact closes and while it opens, clipped so that the contact
  never pulls (:func:`_damped_normal`); its work is reported apart from the friction
  work;
* optional adhesion (work of adhesion W > 0): an attraction that reaches the DMT
  pull-off force at g = 0 and vanishes over the range δ_a (:mod:`._adhesion`),
  subtracted from F_n; pairs with 0 < g < δ_a are then contacts too (no friction);
* friction: an elastic tangential spring ``s ← P_t s + k_t Δu_t`` with the slip
  limit ``μ F_n`` (return mapping onto the Coulomb cone, Wriggers,
  *Computational Contact Mechanics* §5.2), and μ from the seed paper's eq. (1)
  ``μ = FD + (FS − FD)·exp(−DC·|v_rel|)`` with v_rel in µm/µs (= m/s) and DC in
  µs/µm (= s/m);
* the force on i acts at its surface point ``c_i − r_i n``: nodes get it split
  (1 − s, s) together with the moment ``r_i n × f_t``, and the slip velocity includes
  the surface points' spin terms ``ω × r``; j gets the opposite force
  (``friction_moments = "full"``). ``"torsion"`` keeps only the moments and spin about
  each fibre's own axis (rolling), ``"none"`` applies the friction at the axes (forces
  only; ``contact.settings.FRICTION_MOMENTS``).

A closest point at a node shared with the next element of the same fibre
(s = 1 or t = 1) is left to that next element (where it has s = 0 or t = 0), so a
contact moving across a node is counted once and its force does not jump.
Tangential springs are keyed by element pair; a pair that appears next to a pair
of the previous step (element ±1 along either fibre) inherits its spring, so
stick survives the contact point moving to a neighbouring element.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._adhesion import adhesive_normal, crossed_cylinder_radius, dmt_pull_off
from .narrowphase import closest_of_nodes, edge_vectors

MODE_FRICTIONAL = 0
MODE_FRICTIONLESS = 1
MODE_BONDED = 2


@njit(cache=True, inline="always")
def _lower_bound(keys, lo, n, key):
    """First index in ``[lo, n)`` of the sorted ``keys`` with ``keys[idx] >= key``."""
    hi = n
    while lo < hi:
        mid = (lo + hi) // 2
        if keys[mid] < key:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, inline="always")
def _find_key(keys, n, key):
    """Index of ``key`` in the sorted ``keys[:n]``, or −1."""
    lo = _lower_bound(keys, 0, n, key)
    if lo < n and keys[lo] == key:
        return lo
    return -1


@njit(cache=True, inline="always")
def _advance(keys, n, cur, cur_key, key):
    """Lower bound of ``key`` in the sorted ``keys[:n]``, given ``cur``, the lower bound
    of an earlier ``cur_key`` (−1: none): walks forward when the keys come in increasing
    order (the candidates are sorted), searches otherwise."""
    if cur < 0 or key < cur_key:
        return _lower_bound(keys, 0, n, key)
    k = 0
    while cur < n and keys[cur] < key:
        cur += 1
        k += 1
        if k == 8:
            return _lower_bound(keys, cur, n, key)
    return cur


@njit(cache=True, inline="always")
def _parallel_weight(x, a, b, c, d, n):
    """1 for crossing segments (x[a], x[b]) and (x[c], x[d]); for segments within 10° of
    parallel, the fraction of the shorter one covered by the overlap of their
    projections (smoothly blended), so a line contact gets the same total stiffness
    however the nodes of the two fibres are staggered."""
    d1x, d1y, d1z, d2x, d2y, d2z = edge_vectors(x, a, b, c, d)
    l1 = d1x * d1x + d1y * d1y + d1z * d1z
    l2 = d2x * d2x + d2y * d2y + d2z * d2z
    if l1 <= 0.0 or l2 <= 0.0:
        return 1.0
    dot = d1x * d2x + d1y * d2y + d1z * d2z
    c0 = 0.984807753012208  # cos 10°
    # |cos| <= cos 10° without a square root or division
    if dot * dot <= c0 * c0 * l1 * l2:
        return 1.0
    cs = abs(dot) / np.sqrt(l1 * l2)
    blend = (cs - c0) / (1.0 - c0)
    # overlap of q's projection on p, as a fraction of the shorter segment
    ta = ((x[c, 0] - x[a, 0]) * d1x + (x[c, 1] - x[a, 1]) * d1y + (x[c, 2] - x[a, 2]) * d1z) / l1
    tb = ((x[d, 0] - x[a, 0]) * d1x + (x[d, 1] - x[a, 1]) * d1y + (x[d, 2] - x[a, 2]) * d1z) / l1
    lo = max(0.0, min(ta, tb))
    hi = min(1.0, max(ta, tb))
    ov = max(0.0, hi - lo) * np.sqrt(l1)
    frac = min(1.0, ov / min(np.sqrt(l1), np.sqrt(l2)))
    # lateral share of the normal: 1 side by side, 0 end to end along the axis
    na = (n[0] * d1x + n[1] * d1y + n[2] * d1z)
    lat = max(0.0, 1.0 - na * na / l1)
    return 1.0 - blend * lat * (1.0 - frac)


@njit(cache=True, inline="always")
def _distribute(f_con, a, b, c, d, s, t, ri, rj, fn, n, sp, lo, hi):
    """Force ``fn·n − sp`` on element (a, b) at parameter s and the opposite on (c, d)
    at t, split linearly, with the moments ``r (n × sp)`` of the tangential part acting
    at the fibre surfaces — added to the nodes ``lo <= node < hi`` only (the nodes of
    a distinct pair are distinct, so every node gets the same sums whatever the
    range)."""
    mx = n[1] * sp[2] - n[2] * sp[1]
    my = n[2] * sp[0] - n[0] * sp[2]
    mz = n[0] * sp[1] - n[1] * sp[0]
    ina = lo <= a < hi
    inb = lo <= b < hi
    inc = lo <= c < hi
    ind = lo <= d < hi
    for q in range(3):
        fq = fn * n[q] - sp[q]
        mq = mx if q == 0 else (my if q == 1 else mz)
        if ina:
            f_con[a, q] += (1.0 - s) * fq
            f_con[a, 3 + q] += (1.0 - s) * ri * mq
        if inb:
            f_con[b, q] += s * fq
            f_con[b, 3 + q] += s * ri * mq
        if inc:
            f_con[c, q] -= (1.0 - t) * fq
            f_con[c, 3 + q] += (1.0 - t) * rj * mq
        if ind:
            f_con[d, q] -= t * fq
            f_con[d, 3 + q] += t * rj * mq


#: where the friction of a beam–beam contact acts (the ``moments`` kernel parameter,
#: ``settings.FRICTION_MOMENTS`` names them): at the surface points with every moment
#: ``r n × f_t``; at the surface points with only the moments about each fibre's own
#: axis (torsion: a fibre rolls on another, its bending rotations do not enter the
#: slip); at the axes (forces only)
FRICTION_FULL = 0
FRICTION_TORSION = 1
FRICTION_AXES = 2
#: (the names, ``ContactConfig.friction_moments``, are :data:`.settings.FRICTION_MOMENTS`
#: in this order)


@njit(cache=True, inline="always")
def _axial_part(x, a, b, w):
    """In place: ``w`` (3,) ← its component along the element axis x[b] − x[a] (zero for
    an element of zero length, whose moment :func:`distribute_friction` drops too)."""
    ex = x[b, 0] - x[a, 0]
    ey = x[b, 1] - x[a, 1]
    ez = x[b, 2] - x[a, 2]
    ll = ex * ex + ey * ey + ez * ez
    if ll <= 0.0:
        w[0] = 0.0
        w[1] = 0.0
        w[2] = 0.0
        return
    f = (w[0] * ex + w[1] * ey + w[2] * ez) / ll
    w[0] = f * ex
    w[1] = f * ey
    w[2] = f * ez


@njit(cache=True, inline="always")
def surface_velocity(x, v, w, a, b, c, d, s, t, ri, rj, n, moments, vt, wi, wj):
    """Relative velocity ``vt`` (3,) of the contact points of elements (a, b) at s and
    (c, d) at t (i minus j; µm/µs), the normal ``n`` from j to i: the axis points'
    velocities plus the surface points' spin terms ω_i × (−r_i n) − ω_j × (r_j n) —
    with every component of ω (``moments`` = FRICTION_FULL), only its component along
    each element's axis (FRICTION_TORSION) or none (FRICTION_AXES). wi, wj : (3,)
    scratch, left holding the angular velocities used."""
    for q in range(3):
        vt[q] = ((1.0 - s) * v[a, q] + s * v[b, q]) - ((1.0 - t) * v[c, q] + t * v[d, q])
        wi[q] = (1.0 - s) * w[a, q] + s * w[b, q]
        wj[q] = (1.0 - t) * w[c, q] + t * w[d, q]
    if moments == FRICTION_AXES:
        return
    if moments == FRICTION_TORSION:
        _axial_part(x, a, b, wi)
        _axial_part(x, c, d, wj)
    vt[0] += -ri * (wi[1] * n[2] - wi[2] * n[1]) - rj * (wj[1] * n[2] - wj[2] * n[1])
    vt[1] += -ri * (wi[2] * n[0] - wi[0] * n[2]) - rj * (wj[2] * n[0] - wj[0] * n[2])
    vt[2] += -ri * (wi[0] * n[1] - wi[1] * n[0]) - rj * (wj[0] * n[1] - wj[1] * n[0])


@njit(cache=True, inline="always")
def distribute_friction(f_con, x, a, b, c, d, s, t, ri, rj, fn, n, sp, lo, hi, moments):
    """:func:`_distribute` with the friction moments ``moments`` says
    (FRICTION_FULL / _TORSION / _AXES): all of ``r (n × sp)``, only their components along
    each element's axis (torsion), or none (the friction at the axes)."""
    if moments == FRICTION_FULL:
        _distribute(f_con, a, b, c, d, s, t, ri, rj, fn, n, sp, lo, hi)
        return
    if moments == FRICTION_AXES:
        _distribute(f_con, a, b, c, d, s, t, 0.0, 0.0, fn, n, sp, lo, hi)
        return
    mx = n[1] * sp[2] - n[2] * sp[1]
    my = n[2] * sp[0] - n[0] * sp[2]
    mz = n[0] * sp[1] - n[1] * sp[0]
    for side in range(2):
        p = a if side == 0 else c
        r = b if side == 0 else d
        ex = x[r, 0] - x[p, 0]
        ey = x[r, 1] - x[p, 1]
        ez = x[r, 2] - x[p, 2]
        ll = ex * ex + ey * ey + ez * ez
        g = 0.0 if ll <= 0.0 else (mx * ex + my * ey + mz * ez) / ll
        g *= ri if side == 0 else rj
        wp = (1.0 - s) if side == 0 else (1.0 - t)
        wr = s if side == 0 else t
        sg = 1.0 if side == 0 else -1.0
        for q in range(3):
            fq = sg * (fn * n[q] - sp[q])
            eq = ex if q == 0 else (ey if q == 1 else ez)
            if lo <= p < hi:
                f_con[p, q] += wp * fq
                f_con[p, 3 + q] += wp * g * eq
            if lo <= r < hi:
                f_con[r, q] += wr * fq
                f_con[r, 3 + q] += wr * g * eq


# Columns of the per-pair work array of :func:`beam_contact_forces` (pass 1 writes a
# row for every candidate in contact, pass 2 reads it).
_W_S = 0
_W_T = 1
_W_FN = 2
_W_N = 3  # 3..5 unit normal
_W_SP = 6  # 6..8 tangential spring
_W_PEN = 9
_W_STORED = 10
_W_DISSIP = 11
_W_FT = 12
_W_MU = 13
_W_DAMP = 14
_W_ADH = 15
WORK_COLUMNS = 16


@njit(cache=True, inline="always")
def _damped_normal(kn, pen, vn, cdamp, dt):
    """Normal contact force ``F_n = max(0, k p − c v_n)`` (mN) of a penetration p > 0
    (µm) closing at ``−v_n`` (µm/µs; v_n > 0 separating) with the dashpot ``c`` (mN·µs/µm)
    acting while the contact closes *and* while it opens, clipped so that the contact
    never pulls (no adhesion). Returns ``(F_n, ΔW_d)``, ΔW_d ≥ 0 the work the dashpot
    dissipates over the step (nJ).

    Damping only while closing (the earlier form) removes energy in half of each cycle
    of the normal contact oscillation; with ξ = 0.1 that left the oscillation excited by
    sliding friction practically undamped, the contacts chattered (lift-off, reversing
    slip) and sliding friction fell short of Coulomb's law (issue 12)."""
    fe = kn * pen
    fdmp = -cdamp * vn
    if fe + fdmp < 0.0:
        fdmp = -fe
    return fe + fdmp, -fdmp * vn * dt


@njit(cache=True, inline="always")
def _pair_contact(k, row, x, v, w, conn, radius, active, fibre, m_el, pairs, par, mode,
                  prev_keys, prev_spring, n_prev, cur, cur_key, work, n, pi, pj, vrel, sp,
                  vt):
    """Contact of candidate pair k: returns ``(hit, cur, cur_key)``, with hit True and
    ``work[row]`` filled when the pair is in contact (and is the element pair that owns
    the contact point). ``cur`` is the history cursor (lower bound of ``cur_key`` in
    ``prev_keys``; −1 at the start of a chunk). Reads only shared state, so candidates
    may be processed in parallel. par : ``[dt, k_scale, kt_ratio, damp_ratio, fs, fd,
    dc, w_adh, adh_range]`` (work of adhesion mN/µm and its range µm, 0: no adhesion,
    :mod:`._adhesion`). n, pi, pj, vrel, sp, vt : (3,) scratch."""
    dt = par[0]
    k_scale = par[1]
    kt_ratio = par[2]
    damp_ratio = par[3]
    fs = par[4]
    fd = par[5]
    dc = par[6]
    w_adh = par[7]
    adh_range = par[8]
    moments = int(par[9])
    n_el = conn.shape[0]
    i = pairs[k, 0]
    j = pairs[k, 1]
    if not (active[i] and active[j]):
        return False, cur, cur_key
    a = conn[i, 0]
    b = conn[i, 1]
    c = conn[j, 0]
    d = conn[j, 1]
    s, t, d2 = closest_of_nodes(x, a, b, c, d)
    ri = radius[i]
    rj = radius[j]
    rr = ri + rj
    # in contact, or within the adhesion range (0 without adhesion)
    rc = rr + adh_range
    if d2 >= rc * rc:
        return False, cur, cur_key
    # a closest point on the shared end node belongs to the next element
    if s >= 1.0 - 1e-12 and i + 1 < n_el and fibre[i + 1] == fibre[i] \
            and conn[i + 1, 0] == b and active[i + 1] and i + 1 != j:
        return False, cur, cur_key
    if t >= 1.0 - 1e-12 and j + 1 < n_el and fibre[j + 1] == fibre[j] \
            and conn[j + 1, 0] == d and active[j + 1] and j + 1 != i:
        return False, cur, cur_key
    # a closest point clamped to the start node is left to the previous element when
    # that element sees the contact inside itself (else it is counted twice)
    if s <= 1e-12 and i > 0 and fibre[i - 1] == fibre[i] and conn[i - 1, 1] == a \
            and active[i - 1] and i - 1 != j:
        s2, t2, _ = closest_of_nodes(x, conn[i - 1, 0], a, c, d)
        if s2 < 1.0 - 1e-12:
            return False, cur, cur_key
    if t <= 1e-12 and j > 0 and fibre[j - 1] == fibre[j] and conn[j - 1, 1] == c \
            and active[j - 1] and j - 1 != i:
        s2, t2, _ = closest_of_nodes(x, a, b, conn[j - 1, 0], c)
        if t2 < 1.0 - 1e-12:
            return False, cur, cur_key
    dist = np.sqrt(d2)
    for q in range(3):
        pi[q] = (1.0 - s) * x[a, q] + s * x[b, q]
        pj[q] = (1.0 - t) * x[c, q] + t * x[d, q]
    if dist > 1e-12 * rr:
        inv = 1.0 / dist
        for q in range(3):
            n[q] = (pi[q] - pj[q]) * inv
    else:
        # coincident axes: push along the direction perpendicular to both
        e1x, e1y, e1z, e2x, e2y, e2z = edge_vectors(x, a, b, c, d)
        n[0] = e1y * e2z - e1z * e2y
        n[1] = e1z * e2x - e1x * e2z
        n[2] = e1x * e2y - e1y * e2x
        nn = np.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
        if nn < 1e-30:
            n[0] = -e1y
            n[1] = e1x
            n[2] = 0.0
            nn = np.sqrt(n[0] ** 2 + n[1] ** 2)
            if nn < 1e-30:
                n[0] = 0.0
                n[1] = 0.0
                n[2] = 1.0
                nn = 1.0
        for q in range(3):
            n[q] /= nn
    pen = rr - dist
    # near-parallel pairs side by side share a line contact: weight each pair by the
    # length over which the segments overlap, blended into point contact between
    # 0° and 10° (end-to-end contact along the axis keeps its full weight)
    wpar = _parallel_weight(x, a, b, c, d, n)
    mi = m_el[i]
    mj = m_el[j]
    kn = wpar * k_scale * mi * mj / ((mi + mj) * dt * dt)
    if kn <= 0.0:
        return False, cur, cur_key
    # relative velocity of the contact points (i minus j), with the spin terms the
    # friction moments call for
    surface_velocity(x, v, w, a, b, c, d, s, t, ri, rj, n, moments, vrel, pi, pj)
    vn = vrel[0] * n[0] + vrel[1] * n[1] + vrel[2] * n[2]
    fn = 0.0
    damp_w = 0.0
    stored = 0.0
    if pen >= 0.0:  # always without adhesion (the pair is then within r_i + r_j)
        fn, damp_w = _damped_normal(kn, pen, vn,
                                    damp_ratio * 2.0 * np.sqrt(kn * mi * mj / (mi + mj)), dt)
        stored = 0.5 * kn * pen * pen
    # friction's slip limit follows the repulsive force (Derjaguin's two-term law:
    # μ (L + F_a) with an adhesive load F_a), the pair's net normal force adds the
    # attraction (docs/theory.md §5, "Adhesion")
    f_rep = fn
    u_adh = 0.0
    if w_adh > 0.0:
        e1x, e1y, e1z, e2x, e2y, e2z = edge_vectors(x, a, b, c, d)
        f_pull = wpar * dmt_pull_off(w_adh, crossed_cylinder_radius(ri, rj, e1x, e1y, e1z,
                                                                    e2x, e2y, e2z))
        f_att, u_adh = adhesive_normal(-pen, f_pull, adh_range)
        fn -= f_att
        stored += u_adh
    dissip = 0.0
    # --- tangential spring with history ---------------------------------------
    sp[0] = 0.0
    sp[1] = 0.0
    sp[2] = 0.0
    key = i * n_el + j
    cur = _advance(prev_keys, n_prev, cur, cur_key, key)
    cur_key = key
    h = cur if cur < n_prev and prev_keys[cur] == key else -1
    if h < 0:
        for di in range(-1, 2):
            ii = i + di
            if ii < 0 or ii >= n_el or fibre[ii] != fibre[i]:
                continue
            for dj in range(-1, 2):
                jj = j + dj
                if jj < 0 or jj >= n_el or fibre[jj] != fibre[j] or (di == 0 and dj == 0):
                    continue
                lo = min(ii, jj)
                hi = max(ii, jj)
                h = _find_key(prev_keys, n_prev, lo * n_el + hi)
                if h >= 0:
                    break
            if h >= 0:
                break
    if h >= 0:
        for q in range(3):
            sp[q] = prev_spring[h, q]
    ft = 0.0
    mu = 0.0
    if mode == MODE_FRICTIONAL:
        kt = kt_ratio * kn
        # rotate the old spring into the current tangent plane (keep its length)
        sn = sp[0] * n[0] + sp[1] * n[1] + sp[2] * n[2]
        old = np.sqrt(sp[0] ** 2 + sp[1] ** 2 + sp[2] ** 2)
        for q in range(3):
            sp[q] -= sn * n[q]
        new = np.sqrt(sp[0] ** 2 + sp[1] ** 2 + sp[2] ** 2)
        if new > 0.0:
            for q in range(3):
                sp[q] *= old / new
        for q in range(3):
            vt[q] = vrel[q] - vn * n[q]
        vtn = np.sqrt(vt[0] ** 2 + vt[1] ** 2 + vt[2] ** 2)
        for q in range(3):
            sp[q] += kt * dt * vt[q]
        trial = np.sqrt(sp[0] ** 2 + sp[1] ** 2 + sp[2] ** 2)
        mu = fd + (fs - fd) * np.exp(-dc * vtn)
        limit = mu * f_rep
        if trial > limit:
            scale = limit / trial
            dissip += (trial - limit) / kt * limit
            for q in range(3):
                sp[q] *= scale
            trial = limit
        ft = trial
        stored += 0.5 * trial * trial / kt
    work[row, _W_S] = s
    work[row, _W_T] = t
    work[row, _W_FN] = fn
    for q in range(3):
        work[row, _W_N + q] = n[q]
        work[row, _W_SP + q] = sp[q]
    work[row, _W_PEN] = pen
    work[row, _W_STORED] = stored
    work[row, _W_DISSIP] = dissip
    work[row, _W_FT] = ft
    work[row, _W_MU] = mu
    work[row, _W_DAMP] = damp_w
    work[row, _W_ADH] = u_adh
    return True, cur, cur_key


@njit(cache=True, parallel=True)
def beam_contact_forces(
    x, v, w, conn, radius, active, fibre, m_el, pairs, n_pairs, dt, law, mode,
    prev_keys, prev_spring, n_prev, new_keys, new_spring, info, rows, cnod, cdat, work,
    gap0, stretch, gap_shift, reach, edisp2, n_threads, f_con,
):
    """Add contact forces of the candidate pairs into ``f_con`` (N, 6).

    law : the contact law, a tuple of 9 floats named by :data:`KERNEL_PARAMS`:
    ``(k_scale, kt_ratio, damp_ratio, fs, fd, dc, w_adh, adh_range, moments)`` — penalty
    factor, k_t/k_n, normal damping ξ, friction FS, FD, DC µs/µm (seed paper eq. 1), work
    of adhesion mN/µm and its range µm, the friction moments (FRICTION_FULL,
    FRICTION_TORSION or FRICTION_AXES, as a float); mode : MODE_FRICTIONAL / MODE_FRICTIONLESS /
    MODE_BONDED. m_el : (E,) half element mass (µg) used for the penalty stiffness
    ``k = k_scale·m_i m_j/(m_i + m_j)/dt²``. prev_keys/prev_spring : sorted pair keys
    ``i·E + j`` and tangential springs (mN) of the previous step. new_keys/new_spring
    receive this step's, in candidate order (sorted when the candidates are sorted by
    key, as :class:`NeighbourList` keeps them). w_adh : work of adhesion (mN/µm =
    nJ/µm²) and adh_range its range δ_a (µm), both 0 without adhesion (the result is
    then bit for bit the one of the kernel without adhesion): pairs with a gap below
    δ_a attract with the law of :mod:`._adhesion`, and the neighbour list must hold
    every pair within δ_a (``NeighbourList(cutoff=δ_a)``). info : (P, 8) out, per
    active contact ``[i, j, s, t, gap, F_n, |F_t|, μ]`` (F_n the net normal force,
    < 0 where adhesion pulls; gap > 0 for a pair held only by adhesion). rows (P,) int64, cnod (P, 4) int64, cdat
    (P, 5) and work (P, WORK_COLUMNS) are scratch (cnod/cdat: each contact's nodes, normal and
    radii, packed for the scatter). gap0 (P,) : capsule gaps of the candidates at the
    list's reference positions, a lower bound (µm); stretch σ and gap_shift (µm): the
    least stretch of the neighbour list's affine motion and its gap correction
    (:class:`NeighbourList`; 1 and 0 without one), so that ``g = σ·gap0 − gap_shift``
    bounds the gap before the relative displacements; reach : twice the largest node
    displacement relative to that motion (µm). A candidate with ``g − δ_a > reach``
    cannot come within δ_a (its gap shrank by at most ``reach``) and is skipped exactly; pass
    ``gap0 = −inf`` to test every candidate. edisp2 (E,) : the larger squared relative
    displacement of each element's nodes (µm²): a candidate is also skipped when
    ``(g − δ_a)² > 4 max(δ²)`` over its two elements (its gap shrank by at most
    δ_i + δ_j ≤ 2 max δ). n_threads : the number of node ranges of
    the scatter (``numba.get_num_threads()``; any value gives the same result).

    Three passes over fixed chunks of the candidates: (1) in parallel, every candidate
    is tested and, in contact, its forces and friction update computed (reading shared
    state only) into the next row of its chunk's part of ``work`` (rows stay packed, so
    little memory is touched); (2) in parallel, each chunk writes its contacts to their
    places in the compacted history and ``info`` (offsets from a prefix sum of the
    chunk counts); (3) the forces are added to the nodes by node ranges. Sums and
    maxima are combined in chunk order, so the result does not depend on the number of
    threads.

    Returns ``(n_active, stored_energy, friction_dissipated, damping_dissipated,
    max_penetration, worst_candidate, max_relative_penetration, worst_contact,
    keys_sorted, adhesion_energy)``: energies in nJ (the slip work of the friction
    springs and the work of the normal dashpots over this step, kept apart; the
    adhesive potential, ≤ 0, is part of stored_energy and also returned alone),
    penetrations in µm and as a fraction of r_i + r_j; worst_contact indexes ``info``.
    """
    n_el = conn.shape[0]
    k_scale, kt_ratio, damp_ratio, fs, fd, dc, w_adh, adh_range, moments = law
    par = np.array([dt, k_scale, kt_ratio, damp_ratio, fs, fd, dc, w_adh, adh_range, moments])
    mom = int(moments)
    n_chunks = min(max(1, n_pairs // 512), 256)
    c_hits = np.zeros(n_chunks + 1, dtype=np.int64)
    c_sum = np.zeros((n_chunks, 6))
    c_at = np.full((n_chunks, 2), -1, dtype=np.int64)
    # pass 1: test and compute every candidate, contacts packed at the chunk's start
    for ch in prange(n_chunks):
        lo = (n_pairs * ch) // n_chunks
        hi = (n_pairs * (ch + 1)) // n_chunks
        n = np.empty(3)
        pi = np.empty(3)
        pj = np.empty(3)
        vrel = np.empty(3)
        sp = np.empty(3)
        vt = np.empty(3)
        cur = -1
        cur_key = -1
        nh = 0
        for k in range(lo, hi):
            # lower bound of the gap before displacements, less the adhesion range
            g = stretch * gap0[k] - gap_shift - adh_range
            if g > reach:
                continue
            if g > 0.0:
                dm = max(edisp2[pairs[k, 0]], edisp2[pairs[k, 1]])
                if g * g > 4.0 * dm * (1.0 + 1e-9) + 1e-24:
                    continue
            h, cur, cur_key = _pair_contact(
                k, lo + nh, x, v, w, conn, radius, active, fibre, m_el, pairs, par, mode,
                prev_keys, prev_spring, n_prev, cur, cur_key, work, n, pi, pj, vrel, sp, vt)
            if h:
                rows[lo + nh] = k
                nh += 1
        c_hits[ch + 1] = nh
    for ch in range(n_chunks):
        c_hits[ch + 1] += c_hits[ch]
    # pass 2: compact the contacts of each chunk to their places; chunk sums and maxima
    for ch in prange(n_chunks):
        lo = (n_pairs * ch) // n_chunks
        m = c_hits[ch]
        st = 0.0
        di = 0.0
        dw = 0.0
        ua = 0.0
        pmax = 0.0
        rmax = 0.0
        kmax = -1
        mmax = -1
        for row in range(lo, lo + c_hits[ch + 1] - c_hits[ch]):
            k = rows[row]
            i = pairs[k, 0]
            j = pairs[k, 1]
            pen = work[row, _W_PEN]
            st += work[row, _W_STORED]
            di += work[row, _W_DISSIP]
            dw += work[row, _W_DAMP]
            ua += work[row, _W_ADH]
            if pen > pmax:
                pmax = pen
                kmax = k
            rel = pen / (radius[i] + radius[j])
            if rel > rmax:
                rmax = rel
                mmax = m
            new_keys[m] = i * n_el + j
            cnod[m, 0] = conn[i, 0]
            cnod[m, 1] = conn[i, 1]
            cnod[m, 2] = conn[j, 0]
            cnod[m, 3] = conn[j, 1]
            for q in range(3):
                new_spring[m, q] = work[row, _W_SP + q]
                cdat[m, q] = work[row, _W_N + q]
            cdat[m, 3] = radius[i]
            cdat[m, 4] = radius[j]
            info[m, 0] = i
            info[m, 1] = j
            info[m, 2] = work[row, _W_S]
            info[m, 3] = work[row, _W_T]
            info[m, 4] = -pen
            info[m, 5] = work[row, _W_FN]
            info[m, 6] = work[row, _W_FT]
            info[m, 7] = work[row, _W_MU]
            m += 1
        c_sum[ch, 0] = st
        c_sum[ch, 1] = di
        c_sum[ch, 2] = pmax
        c_sum[ch, 3] = rmax
        c_sum[ch, 4] = dw
        c_sum[ch, 5] = ua
        c_at[ch, 0] = kmax
        c_at[ch, 1] = mmax
    stored = 0.0
    dissip = 0.0
    damp = 0.0
    adhesion = 0.0
    max_pen = 0.0
    worst = -1
    max_rel = 0.0
    worst_rel = -1
    for ch in range(n_chunks):
        stored += c_sum[ch, 0]
        dissip += c_sum[ch, 1]
        damp += c_sum[ch, 4]
        adhesion += c_sum[ch, 5]
        if c_sum[ch, 2] > max_pen:
            max_pen = c_sum[ch, 2]
            worst = c_at[ch, 0]
        if c_sum[ch, 3] > max_rel:
            max_rel = c_sum[ch, 3]
            worst_rel = c_at[ch, 1]
    n_act = c_hits[n_chunks]
    _scatter_contacts(x, cnod, cdat, info, new_spring, n_act, max(1, n_threads), mom, f_con)
    keys_sorted = True
    for m in range(1, n_act):
        if new_keys[m] < new_keys[m - 1]:
            keys_sorted = False
            break
    return (n_act, stored, dissip, damp, max_pen, worst, max_rel, worst_rel, keys_sorted,
            adhesion)


#: the arrays of a :class:`~fibredyn.contact.beam_contact.BeamContact`'s kernel record
#: (:meth:`~fibredyn.contact.beam_contact.BeamContact.kernel_inputs`), in this order
KERNEL_ARRAYS = ("conn", "radius", "fibre", "m_el", "keys", "springs", "new_keys",
                 "new_springs", "info", "rows", "cnod", "cdat", "work")
#: its parameters (a tuple of floats), in this order
KERNEL_PARAMS = ("k_scale", "kt_ratio", "damp_ratio", "fs", "fd", "dc", "w_adh", "adh_range",
                 "moments")


@njit(cache=True)
def beam_contact_step(x, v, w, active, dt, n_threads, f_con, inputs, n_keys, swapped,
                      pairs, n_pairs, gap0, stretch, gap_shift, max_displacement, edisp2):
    """One step of beam–beam contact: :func:`beam_contact_forces` with a provider's
    record, then this step's history sorted by key. The one call of the force kernel,
    made by :meth:`BeamContact.compute` (step by step) and by
    :func:`fibredyn.contact._block.contact_step` (inside compiled blocks).

    ``inputs`` = (arrays, params, mode) of
    :meth:`~fibredyn.contact.beam_contact.BeamContact.kernel_inputs`: arrays named by
    :data:`KERNEL_ARRAYS` (conn (E, 2), radius (E,) µm, fibre (E,), m_el (E,) µg, the
    two history buffers keys (K,) / springs (K, 3) mN and new_keys / new_springs, info
    (P, 8), scratch rows (P,), cnod (P, 4), cdat (P, 5), work (P, WORK_COLUMNS)),
    params (9 floats) named by :data:`KERNEL_PARAMS` (penalty factor, k_t/k_n, ξ, fs, fd, dc
    µm, W mN/µm, adhesion reach µm, FRICTION_* code), mode (MODE_*). ``swapped`` = 0: the previous
    step's history is in keys/springs (``n_keys`` entries) and this step's goes to
    new_keys/new_springs; 1: the other way round. pairs (P, 2), n_pairs, gap0 (P,) µm,
    stretch σ, gap_shift µm, max_displacement µm and edisp2 (E,) µm² come from the
    neighbour list (:class:`~fibredyn.contact.broadphase.NeighbourList`); the kernel's
    reach is ``2·max_displacement`` (with a round-off margin).

    Returns (n_active, stored, friction work, damping work, max relative penetration,
    worst contact (row of info), adhesion energy): energies nJ. The written history
    holds n_active entries, sorted by key."""
    arrays, par, mode = inputs
    conn, radius, fibre, m_el, k0, s0, k1, s1, info, rows, cnod, cdat, work = arrays
    if swapped == 0:
        keys, springs, new_keys, new_springs = k0, s0, k1, s1
    else:
        keys, springs, new_keys, new_springs = k1, s1, k0, s0
    n_act, stored, dissip, damp, _, _, rel, k_rel, keys_sorted, adh = beam_contact_forces(
        x, v, w, conn, radius, active, fibre, m_el, pairs, n_pairs, dt, par, mode,
        keys, springs, n_keys, new_keys, new_springs, info, rows, cnod, cdat, work,
        gap0, stretch, gap_shift, 2.0 * max_displacement * (1.0 + 1e-9) + 1e-12, edisp2,
        n_threads, f_con)
    if not keys_sorted:
        order = np.argsort(new_keys[:n_act], kind="mergesort")  # stable, as NumPy's
        k_sorted = new_keys[:n_act][order]
        s_sorted = new_springs[:n_act][order]
        new_keys[:n_act] = k_sorted
        new_springs[:n_act] = s_sorted
    return n_act, stored, dissip, damp, rel, k_rel, adh


@njit(cache=True, parallel=True)
def _scatter_contacts(x, cnod, cdat, info, spring, n_act, n_ranges, moments, f_con):
    """Pass 3 of :func:`beam_contact_forces`: add the contact forces to the nodes, from
    the packed contacts (nodes ``cnod``, normal and radii ``cdat``, s/t/F_n in ``info``,
    tangential force ``spring``). The nodes are split into ranges, one per thread;
    every range goes through all contacts in order and adds only to its own nodes, so
    each node's sum is formed in the same order as by one thread (bit-identical results
    for any thread count)."""
    n_nodes = f_con.shape[0]
    for r in prange(n_ranges):
        lo = (n_nodes * r) // n_ranges
        hi = (n_nodes * (r + 1)) // n_ranges
        n = np.empty(3)
        sp = np.empty(3)
        for m in range(n_act):
            a = cnod[m, 0]
            b = cnod[m, 1]
            c = cnod[m, 2]
            d = cnod[m, 3]
            if not (lo <= a < hi or lo <= b < hi or lo <= c < hi or lo <= d < hi):
                continue
            for q in range(3):
                n[q] = cdat[m, q]
                sp[q] = spring[m, q]
            distribute_friction(f_con, x, a, b, c, d, info[m, 2], info[m, 3], cdat[m, 3],
                                cdat[m, 4], info[m, 5], n, sp, lo, hi, moments)


@njit(cache=True, inline="always")
def _node_friction(spring, p, normal, vr0, vr1, vr2, kt, fn, dt, fs, fd, dc):
    """Tangential spring of node p against a rigid surface with unit ``normal`` and
    relative velocity (vr0, vr1, vr2): rotate into the tangent plane, add k_t·v_t·dt,
    return-map onto μ(v_t)·F_n (eq. 1). Updates ``spring[p]``; returns (stored, dissipated)."""
    vn = vr0 * normal[0] + vr1 * normal[1] + vr2 * normal[2]
    sn = spring[p, 0] * normal[0] + spring[p, 1] * normal[1] + spring[p, 2] * normal[2]
    vt2 = 0.0
    for q in range(3):
        vq = (vr0 if q == 0 else (vr1 if q == 1 else vr2)) - vn * normal[q]
        spring[p, q] += kt * dt * vq - sn * normal[q]
        vt2 += vq * vq
    trial = np.sqrt(spring[p, 0] ** 2 + spring[p, 1] ** 2 + spring[p, 2] ** 2)
    limit = (fd + (fs - fd) * np.exp(-dc * np.sqrt(vt2))) * fn
    dissip = 0.0
    if trial > limit:
        dissip = (trial - limit) / kt * limit
        for q in range(3):
            spring[p, q] *= limit / trial
        trial = limit
    return 0.5 * trial * trial / kt, dissip


@njit(cache=True)
def plane_contact_forces(x, v, node_radius, m, point, normal, dt, k_scale, kt_ratio,
                         damp_ratio, fs, fd, dc, frictional, spring, f_con):
    """Nodes against a rigid plane (point, unit normal pointing to the free side).

    node_radius : (N,) contact radius (largest attached fibre radius), µm.
    spring : (N, 3) tangential springs (mN), updated. Penalty ``k = k_scale·m/dt²`` and
    the normal dashpot ``c = 2ξ√(k m)`` (ξ = damp_ratio, m the node mass) of
    :func:`_damped_normal`. Returns ``(n_contacts, stored, friction_dissipated,
    damping_dissipated, max_penetration, worst_node)`` (nJ, µm).
    """
    n_c = 0
    stored = 0.0
    dissip = 0.0
    damp = 0.0
    max_pen = 0.0
    worst = -1
    for p in range(x.shape[0]):
        h = ((x[p, 0] - point[0]) * normal[0] + (x[p, 1] - point[1]) * normal[1]
             + (x[p, 2] - point[2]) * normal[2])
        pen = node_radius[p] - h
        if pen <= 0.0:
            spring[p, 0] = 0.0
            spring[p, 1] = 0.0
            spring[p, 2] = 0.0
            continue
        n_c += 1
        kn = k_scale * m[p] / (dt * dt)
        vn = v[p, 0] * normal[0] + v[p, 1] * normal[1] + v[p, 2] * normal[2]
        fn, dw = _damped_normal(kn, pen, vn, damp_ratio * 2.0 * np.sqrt(kn * m[p]), dt)
        damp += dw
        stored += 0.5 * kn * pen * pen
        if pen > max_pen:
            max_pen = pen
            worst = p
        if frictional:
            st, di = _node_friction(spring, p, normal, v[p, 0], v[p, 1], v[p, 2],
                                    kt_ratio * kn, fn, dt, fs, fd, dc)
            stored += st
            dissip += di
        for q in range(3):
            f_con[p, q] += fn * normal[q] - spring[p, q]
    return n_c, stored, dissip, damp, max_pen, worst


@njit(cache=True)
def sphere_contact_forces(x, v, node_radius, m, centre, velocity, radius, dt, k_scale,
                          kt_ratio, damp_ratio, fs, fd, dc, frictional, spring, f_con,
                          f_body):
    """Nodes against a rigid sphere (centre, µm; velocity, µm/µs; radius, µm) that moves
    with a prescribed velocity. Penalty ``k = k_scale·m/dt²`` on the penetration
    ``r_node + R − |x − c|`` with the normal dashpot ``c = 2ξ√(k m)`` of
    :func:`_damped_normal` (ξ = damp_ratio), friction of eq. (1) on the slip relative to
    the sphere's surface. f_body (3,) receives the force the fibres exert on the sphere
    (mN). Returns ``(n_contacts, stored, friction_dissipated, damping_dissipated,
    max_penetration)`` (nJ, µm)."""
    n_c = 0
    stored = 0.0
    dissip = 0.0
    damp = 0.0
    max_pen = 0.0
    f_body[0] = 0.0
    f_body[1] = 0.0
    f_body[2] = 0.0
    nrm = np.empty(3)
    for p in range(x.shape[0]):
        dx = x[p, 0] - centre[0]
        dy = x[p, 1] - centre[1]
        dz = x[p, 2] - centre[2]
        d = np.sqrt(dx * dx + dy * dy + dz * dz)
        pen = node_radius[p] + radius - d
        if pen <= 0.0 or d <= 1e-12:
            spring[p, 0] = 0.0
            spring[p, 1] = 0.0
            spring[p, 2] = 0.0
            continue
        nrm[0] = dx / d
        nrm[1] = dy / d
        nrm[2] = dz / d
        n_c += 1
        kn = k_scale * m[p] / (dt * dt)
        vr0 = v[p, 0] - velocity[0]
        vr1 = v[p, 1] - velocity[1]
        vr2 = v[p, 2] - velocity[2]
        fn, dw = _damped_normal(kn, pen, vr0 * nrm[0] + vr1 * nrm[1] + vr2 * nrm[2],
                                damp_ratio * 2.0 * np.sqrt(kn * m[p]), dt)
        damp += dw
        stored += 0.5 * kn * pen * pen
        if pen > max_pen:
            max_pen = pen
        if frictional:
            st, di = _node_friction(spring, p, nrm, vr0, vr1, vr2, kt_ratio * kn, fn, dt,
                                    fs, fd, dc)
            stored += st
            dissip += di
        for q in range(3):
            fq = fn * nrm[q] - spring[p, q]
            f_con[p, q] += fq
            f_body[q] -= fq
    return n_c, stored, dissip, damp, max_pen


#: plane record scalars: ``pcs`` = (k_scale, kt_ratio, damping ratio, fs, fd, dc),
#: ``pci`` = (frictional, active nodes)
PCI_FRICTIONAL, PCI_N_ACTIVE = 0, 1


@njit(cache=True)
def plane_step(x, v, m, dt, f_con, parr, pcs, pci):
    """One step of :meth:`RigidPlane.compute` (and of a rigid plane inside compiled
    blocks, :mod:`._block`): ``parr`` = (node_radius (N,), point (3,),
    normal (3,), spring (N, 3)); returns (stored, friction work, damping work), nJ."""
    nc, stored, dissip, damp, _, _ = plane_contact_forces(
        x, v, parr[0], m, parr[1], parr[2], dt, pcs[0], pcs[1], pcs[2], pcs[3], pcs[4],
        pcs[5], pci[PCI_FRICTIONAL] != 0, parr[3], f_con)
    pci[PCI_N_ACTIVE] = nc
    return stored, dissip, damp
