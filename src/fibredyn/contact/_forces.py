"""Contact force kernels (Numba): penalty normal force, friction of eq. (1), bonds.

Beam–beam (capsule) contact between element pairs from the neighbour list.
For a pair (i, j) with closest points at parameters s, t and unit normal n (from j
to i), gap g = d − (r_i + r_j):

* normal force (penalty, Wriggers & Zavarise 1997): ``F_n = k p + c ṗ`` for
  penetration ``p = −g > 0`` (damping only while approaching, F_n ≥ 0);
* friction: an elastic tangential spring ``s ← P_t s + k_t Δu_t`` with the slip
  limit ``μ F_n`` (return mapping onto the Coulomb cone, Wriggers,
  *Computational Contact Mechanics* §5.2), and μ from the seed paper's eq. (1)
  ``μ = FD + (FS − FD)·exp(−DC·|v_rel|)`` with v_rel in µm/µs (= m/s) and DC in
  µs/µm (= s/m);
* the force on i acts at its surface point ``c_i − r_i n``: nodes get it split
  (1 − s, s) together with the moment ``r_i n × f_t``; j gets the opposite force.

A closest point at a node shared with the next element of the same fibre
(s = 1 or t = 1) is left to that next element (where it has s = 0 or t = 0), so a
contact moving across a node is counted once and its force does not jump.
Tangential springs are keyed by element pair; a pair that appears next to a pair
of the previous step (element ±1 along either fibre) inherits its spring, so
stick survives the contact point moving to a neighbouring element.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .narrowphase import closest_of_nodes

MODE_FRICTIONAL = 0
MODE_FRICTIONLESS = 1
MODE_BONDED = 2


@njit(cache=True, inline="always")
def _find_key(keys, n, key):
    lo = 0
    hi = n
    while lo < hi:
        mid = (lo + hi) // 2
        if keys[mid] < key:
            lo = mid + 1
        else:
            hi = mid
    if lo < n and keys[lo] == key:
        return lo
    return -1


@njit(cache=True, inline="always")
def _parallel_weight(p0, p1, q0, q1, n):
    """1 for crossing segments; for segments within 10° of parallel, the fraction of
    the shorter one covered by the overlap of their projections (smoothly blended), so
    a line contact gets the same total stiffness however the nodes of the two fibres
    are staggered."""
    d1x = p1[0] - p0[0]
    d1y = p1[1] - p0[1]
    d1z = p1[2] - p0[2]
    d2x = q1[0] - q0[0]
    d2y = q1[1] - q0[1]
    d2z = q1[2] - q0[2]
    l1 = d1x * d1x + d1y * d1y + d1z * d1z
    l2 = d2x * d2x + d2y * d2y + d2z * d2z
    if l1 <= 0.0 or l2 <= 0.0:
        return 1.0
    c = abs(d1x * d2x + d1y * d2y + d1z * d2z) / np.sqrt(l1 * l2)
    c0 = 0.984807753012208  # cos 10°
    if c <= c0:
        return 1.0
    blend = (c - c0) / (1.0 - c0)
    # overlap of q's projection on p, as a fraction of the shorter segment
    ta = ((q0[0] - p0[0]) * d1x + (q0[1] - p0[1]) * d1y + (q0[2] - p0[2]) * d1z) / l1
    tb = ((q1[0] - p0[0]) * d1x + (q1[1] - p0[1]) * d1y + (q1[2] - p0[2]) * d1z) / l1
    lo = max(0.0, min(ta, tb))
    hi = min(1.0, max(ta, tb))
    ov = max(0.0, hi - lo) * np.sqrt(l1)
    frac = min(1.0, ov / min(np.sqrt(l1), np.sqrt(l2)))
    # lateral share of the normal: 1 side by side, 0 end to end along the axis
    na = (n[0] * d1x + n[1] * d1y + n[2] * d1z)
    lat = max(0.0, 1.0 - na * na / l1)
    return 1.0 - blend * lat * (1.0 - frac)


@njit(cache=True, inline="always")
def _distribute(f_con, a, b, c, d, s, t, ri, rj, fn, n, sp):
    """Force ``fn·n − sp`` on element (a, b) at parameter s and the opposite on (c, d)
    at t, split linearly, with the moments ``r (n × sp)`` of the tangential part acting
    at the fibre surfaces."""
    mx = n[1] * sp[2] - n[2] * sp[1]
    my = n[2] * sp[0] - n[0] * sp[2]
    mz = n[0] * sp[1] - n[1] * sp[0]
    for q in range(3):
        fq = fn * n[q] - sp[q]
        f_con[a, q] += (1.0 - s) * fq
        f_con[b, q] += s * fq
        f_con[c, q] -= (1.0 - t) * fq
        f_con[d, q] -= t * fq
    for q in range(3):
        mq = mx if q == 0 else (my if q == 1 else mz)
        f_con[a, 3 + q] += (1.0 - s) * ri * mq
        f_con[b, 3 + q] += s * ri * mq
        f_con[c, 3 + q] += (1.0 - t) * rj * mq
        f_con[d, 3 + q] += t * rj * mq


@njit(cache=True)
def bond_forces(x, v, w, conn, radius, active, m_el, bi, bj, bs, bt, brest, bspring,
                n_bonds, dt, k_scale, kt_ratio, f_con):
    """Welded cross-links ("bonded" contact mode): for every bond, the material points
    at fixed parameters (s, t) are held together by a normal spring acting in tension
    (distance above its rest value; compression is left to the penalty contact) and
    a tangential spring without slip limit, both with the penalty stiffness.
    Bonds of eroded elements are skipped. Returns the stored energy (nJ)."""
    stored = 0.0
    sp = np.empty(3)
    n = np.empty(3)
    vt = np.empty(3)
    wi = np.empty(3)
    wj = np.empty(3)
    for k in range(n_bonds):
        i = bi[k]
        j = bj[k]
        if not (active[i] and active[j]):
            continue
        a = conn[i, 0]
        b = conn[i, 1]
        c = conn[j, 0]
        d = conn[j, 1]
        s = bs[k]
        t = bt[k]
        dist2 = 0.0
        for q in range(3):
            n[q] = ((1.0 - s) * x[a, q] + s * x[b, q]) - ((1.0 - t) * x[c, q] + t * x[d, q])
            dist2 += n[q] * n[q]
        dist = np.sqrt(dist2)
        if dist < 1e-15:
            continue
        for q in range(3):
            n[q] /= dist
        mi = m_el[i]
        mj = m_el[j]
        kn = k_scale * mi * mj / ((mi + mj) * dt * dt)
        ext = dist - brest[k]
        fn = -kn * ext if ext > 0.0 else 0.0
        stored += 0.5 * kn * ext * ext if ext > 0.0 else 0.0
        vn = 0.0
        for q in range(3):
            sp[q] = bspring[k, q]
        sn = sp[0] * n[0] + sp[1] * n[1] + sp[2] * n[2]
        for q in range(3):
            sp[q] -= sn * n[q]
        for q in range(3):
            vt[q] = ((1.0 - s) * v[a, q] + s * v[b, q]) - ((1.0 - t) * v[c, q] + t * v[d, q])
            wi[q] = (1.0 - s) * w[a, q] + s * w[b, q]
            wj[q] = (1.0 - t) * w[c, q] + t * w[d, q]
        ri = radius[i]
        rj = radius[j]
        # surface points: ω_i × (−r_i n) − ω_j × (r_j n), as in the contact kernel
        vt[0] += -ri * (wi[1] * n[2] - wi[2] * n[1]) - rj * (wj[1] * n[2] - wj[2] * n[1])
        vt[1] += -ri * (wi[2] * n[0] - wi[0] * n[2]) - rj * (wj[2] * n[0] - wj[0] * n[2])
        vt[2] += -ri * (wi[0] * n[1] - wi[1] * n[0]) - rj * (wj[0] * n[1] - wj[1] * n[0])
        for q in range(3):
            vn += vt[q] * n[q]
        kt = kt_ratio * kn
        for q in range(3):
            sp[q] += kt * dt * (vt[q] - vn * n[q])
            bspring[k, q] = sp[q]
        stored += 0.5 * (sp[0] ** 2 + sp[1] ** 2 + sp[2] ** 2) / kt
        _distribute(f_con, a, b, c, d, s, t, radius[i], radius[j], fn, n, sp)
    return stored


@njit(cache=True)
def beam_contact_forces(
    x, v, w, conn, radius, active, fibre, m_el, pairs, n_pairs, dt,
    k_scale, kt_ratio, damp_ratio, fs, fd, dc, mode,
    prev_keys, prev_spring, n_prev, new_keys, new_spring, info, f_con,
):
    """Add contact forces of the candidate pairs into ``f_con`` (N, 6).

    m_el : (E,) half element mass (µg) used for the penalty stiffness
    ``k = k_scale·m_i m_j/(m_i + m_j)/dt²``. prev_keys/prev_spring : sorted pair keys
    ``i·E + j`` and tangential springs (mN) of the previous step; new_* receive this
    step's (caller sorts them). info : (P, 8) out, per active contact
    ``[i, j, s, t, gap, F_n, |F_t|, μ]``.

    Returns ``(n_active, stored_energy, dissipated, max_penetration, worst_pair)``.
    """
    n_el = conn.shape[0]
    n_act = 0
    stored = 0.0
    dissip = 0.0
    max_pen = 0.0
    worst = -1
    n = np.empty(3)
    pi = np.empty(3)
    pj = np.empty(3)
    vrel = np.empty(3)
    sp = np.empty(3)
    vt = np.empty(3)
    for k in range(n_pairs):
        i = pairs[k, 0]
        j = pairs[k, 1]
        if not (active[i] and active[j]):
            continue
        a = conn[i, 0]
        b = conn[i, 1]
        c = conn[j, 0]
        d = conn[j, 1]
        s, t, d2 = closest_of_nodes(x, a, b, c, d)
        ri = radius[i]
        rj = radius[j]
        rr = ri + rj
        if d2 >= rr * rr:
            continue
        # a closest point on the shared end node belongs to the next element
        if s >= 1.0 - 1e-12 and i + 1 < n_el and fibre[i + 1] == fibre[i] \
                and conn[i + 1, 0] == b and active[i + 1] and i + 1 != j:
            continue
        if t >= 1.0 - 1e-12 and j + 1 < n_el and fibre[j + 1] == fibre[j] \
                and conn[j + 1, 0] == d and active[j + 1] and j + 1 != i:
            continue
        # a closest point clamped to the start node is left to the previous element when
        # that element sees the contact inside itself (else it is counted twice)
        if s <= 1e-12 and i > 0 and fibre[i - 1] == fibre[i] and conn[i - 1, 1] == a \
                and active[i - 1] and i - 1 != j:
            s2, t2, _ = closest_of_nodes(x, conn[i - 1, 0], a, c, d)
            if s2 < 1.0 - 1e-12:
                continue
        if t <= 1e-12 and j > 0 and fibre[j - 1] == fibre[j] and conn[j - 1, 1] == c \
                and active[j - 1] and j - 1 != i:
            s2, t2, _ = closest_of_nodes(x, a, b, conn[j - 1, 0], c)
            if t2 < 1.0 - 1e-12:
                continue
        dist = np.sqrt(d2)
        for q in range(3):
            pi[q] = (1.0 - s) * x[a, q] + s * x[b, q]
            pj[q] = (1.0 - t) * x[c, q] + t * x[d, q]
        if dist > 1e-12 * rr:
            for q in range(3):
                n[q] = (pi[q] - pj[q]) / dist
        else:
            # coincident axes: push along the direction perpendicular to both
            e1x = x[b, 0] - x[a, 0]
            e1y = x[b, 1] - x[a, 1]
            e1z = x[b, 2] - x[a, 2]
            e2x = x[d, 0] - x[c, 0]
            e2y = x[d, 1] - x[c, 1]
            e2z = x[d, 2] - x[c, 2]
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
        wpar = _parallel_weight(x[a], x[b], x[c], x[d], n)
        mi = m_el[i]
        mj = m_el[j]
        kn = wpar * k_scale * mi * mj / ((mi + mj) * dt * dt)
        if kn <= 0.0:
            continue
        # relative velocity of the surface points (i minus j)
        for q in range(3):
            wi_q = (1.0 - s) * w[a, q] + s * w[b, q]
            wj_q = (1.0 - t) * w[c, q] + t * w[d, q]
            vrel[q] = ((1.0 - s) * v[a, q] + s * v[b, q]) - ((1.0 - t) * v[c, q] + t * v[d, q])
            # store angular velocities for the surface terms below
            pi[q] = wi_q
            pj[q] = wj_q
        # ω_i × (−r_i n) − ω_j × (r_j n)
        vrel[0] += -ri * (pi[1] * n[2] - pi[2] * n[1]) - rj * (pj[1] * n[2] - pj[2] * n[1])
        vrel[1] += -ri * (pi[2] * n[0] - pi[0] * n[2]) - rj * (pj[2] * n[0] - pj[0] * n[2])
        vrel[2] += -ri * (pi[0] * n[1] - pi[1] * n[0]) - rj * (pj[0] * n[1] - pj[1] * n[0])
        vn = vrel[0] * n[0] + vrel[1] * n[1] + vrel[2] * n[2]
        fn = kn * pen
        if vn < 0.0:
            cdamp = damp_ratio * 2.0 * np.sqrt(kn * mi * mj / (mi + mj))
            fn -= cdamp * vn
            dissip += cdamp * vn * vn * dt
        stored += 0.5 * kn * pen * pen
        if pen > max_pen:
            max_pen = pen
            worst = k
        # --- tangential spring with history ---------------------------------------
        key = i * n_el + j
        sp[0] = 0.0
        sp[1] = 0.0
        sp[2] = 0.0
        h = _find_key(prev_keys, n_prev, key)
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
            limit = mu * fn
            if trial > limit:
                scale = limit / trial
                dissip += (trial - limit) / kt * limit
                for q in range(3):
                    sp[q] *= scale
                trial = limit
            ft = trial
            stored += 0.5 * trial * trial / kt
        # --- forces on the nodes ---------------------------------------------------
        _distribute(f_con, a, b, c, d, s, t, ri, rj, fn, n, sp)
        new_keys[n_act] = key
        for q in range(3):
            new_spring[n_act, q] = sp[q]
        info[n_act, 0] = i
        info[n_act, 1] = j
        info[n_act, 2] = s
        info[n_act, 3] = t
        info[n_act, 4] = -pen
        info[n_act, 5] = fn
        info[n_act, 6] = ft
        info[n_act, 7] = mu
        n_act += 1
    return n_act, stored, dissip, max_pen, worst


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
                         fs, fd, dc, frictional, spring, f_con):
    """Nodes against a rigid plane (point, unit normal pointing to the free side).

    node_radius : (N,) contact radius (largest attached fibre radius), µm.
    spring : (N, 3) tangential springs (mN), updated. Penalty ``k = k_scale·m/dt²``.
    Returns ``(n_contacts, stored, dissipated, max_penetration, worst_node)``.
    """
    n_c = 0
    stored = 0.0
    dissip = 0.0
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
        fn = kn * pen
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
    return n_c, stored, dissip, max_pen, worst


@njit(cache=True)
def sphere_contact_forces(x, v, node_radius, m, centre, velocity, radius, dt, k_scale,
                          kt_ratio, fs, fd, dc, frictional, spring, f_con, f_body):
    """Nodes against a rigid sphere (centre, µm; velocity, µm/µs; radius, µm) that moves
    with a prescribed velocity. Penalty ``k = k_scale·m/dt²`` on the penetration
    ``r_node + R − |x − c|``, friction of eq. (1) on the slip relative to the sphere's
    surface. f_body (3,) receives the force the fibres exert on the sphere (mN).
    Returns ``(n_contacts, stored, dissipated, max_penetration)``."""
    n_c = 0
    stored = 0.0
    dissip = 0.0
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
        fn = kn * pen
        stored += 0.5 * kn * pen * pen
        if pen > max_pen:
            max_pen = pen
        if frictional:
            st, di = _node_friction(spring, p, nrm, v[p, 0] - velocity[0],
                                    v[p, 1] - velocity[1], v[p, 2] - velocity[2],
                                    kt_ratio * kn, fn, dt, fs, fd, dc)
            stored += st
            dissip += di
        for q in range(3):
            fq = fn * nrm[q] - spring[p, q]
            f_con[p, q] += fq
            f_body[q] -= fq
    return n_c, stored, dissip, max_pen
