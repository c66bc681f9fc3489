"""Bond kernels (Numba): breakable welded crossings of the ``bonded`` contact mode.

A bond k joins the material points at fixed parameters (s_k, t_k) of elements i and j
(docs/theory.md §5.2). Its separations are the normal opening δ_n = ⟨d − d_rest⟩ (the
Macaulay bracket: compression is left to the penalty contact) and the tangential slip
δ_s = |s_k|/k_t, s_k the force of an incremental tangential spring (mN) rotated into
the current tangent plane. The cohesive law is bilinear (linear softening) per mode,
with the quadratic initiation criterion and the Benzeggagh–Kenane propagation
criterion of Camanho & Dávila (2002) for mixed mode:

* λ = √(δ_n² + δ_s²), direction (e_n, e_s) = (δ_n, δ_s)/λ;
* onset λ₀ from (K_n e_n λ₀/N)² + (K_s e_s λ₀/S)² = 1 (N, S strengths, mN);
* mode mixity B = K_s e_s² / (K_n e_n² + K_s e_s²), critical energy
  G_c = G_n + (G_s − G_n) B^η (G fracture energies, nJ; η the B–K exponent);
* final λ_f = 2 G_c / (K_eff λ₀), K_eff = K_n e_n² + K_s e_s²;
* damage d = λ_f (λ − λ₀) / (λ (λ_f − λ₀)) in [0, 1], irreversible:
  d ← max(d, d(λ)); forces (1 − d) K δ; dissipated ΔW = Δd · ½(K_n δ_n² + K_s δ_s²).

Under proportional loading to full separation the dissipated work is G_c exactly
(the area ½ K_eff λ₀ λ_f of the bilinear law); it does not depend on the penalty
stiffnesses K_n = k, K_s = k_t (mN/µm), which set only the elastic part.

Moment transfer (``junctions.moment_stiffness`` > 0, docs/theory.md §5.2): the bond
also holds the relative rotation of the two fibres' material at its points. The
rotation of fibre i at parameter s is the geodesic interpolation of its element's
nodal triads, R_i(s) = exp(s·log(R_b R_aᵀ)) R_a; at formation the bond stores
G₀ = R_i(s)ᵀ R_j(t), so the relative rotation vector ψ = log(R_i(s) G₀ R_j(t)ᵀ) (rad,
spatial) is 0 for a fresh bond and for any rigid rotation of the pair. Split about
the current bond normal n: twisting ψ_t = ψ·n, bending ψ_b = |ψ − ψ_t n|. The moment
M = (1 − d) k_r ψ (mN·µm) acts as −M on i and +M on j, split (1 − s, s) and (1 − t, t)
over the element nodes like the force (its energy ½ k_r |ψ|² gives these moments
exactly: X ψ = ψ and J_l(ψ)^{-T} ψ = ψ for X = exp(W(ψ))); k_r = k_r,scale·J_i J_j/
(J_i + J_j)/dt², J the half-element rotary inertias, the rotational analogue of the
translational penalty. The shear force then acts at the point dividing the axis
distance in the ratio r_i : r_j (arms r·dist/(r_i + r_j)), so the bond pair's forces
and moments balance exactly. The four modes (n, s, b, t) enter one damage d:
:func:`bond_damage_moments`.
Units: µm, µs, mN, nJ (mN·µm), rad.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..rotations import matrix_to_rotvec, rotvec_to_matrix
from ._forces import (
    FRICTION_FULL,
    _damped_normal,
    _distribute,
    _find_key,
    _node_friction,
    _parallel_weight,
    distribute_friction,
    surface_velocity,
)
from .narrowphase import closest_of_nodes

#: indices of the law array of :func:`bond_forces`
LAW_N = 0
LAW_S = 1
LAW_GN = 2
LAW_GS = 3
LAW_ETA = 4
LAW_MB = 5
LAW_MT = 6
LAW_GB = 7
LAW_GT = 8


@njit(cache=True, inline="always")
def bond_damage(dn, ds, kn, ks, law):
    """Damage d(λ) ∈ [0, 1] of a bond at normal opening ``dn`` ≥ 0 and slip ``ds`` ≥ 0
    (µm) with stiffnesses ``kn``, ``ks`` (mN/µm), for the law ``[N, S, G_n, G_s, η]``
    (mN, mN, nJ, nJ, 1), and the mode mixity B (shear share of the energy). Quadratic
    initiation, B–K propagation (Camanho & Dávila 2002, eqs. 9, 15, 20)."""
    lam2 = dn * dn + ds * ds
    if lam2 <= 0.0:
        return 0.0, 0.0
    lam = np.sqrt(lam2)
    en = dn / lam
    es = ds / lam
    a = (kn * en / law[LAW_N]) ** 2 + (ks * es / law[LAW_S]) ** 2
    lam0 = 1.0 / np.sqrt(a)
    keff = kn * en * en + ks * es * es
    b = ks * es * es / keff
    if lam <= lam0:
        return 0.0, b
    gc = law[LAW_GN] + (law[LAW_GS] - law[LAW_GN]) * b ** law[LAW_ETA]
    lamf = 2.0 * gc / (keff * lam0)
    if lam >= lamf or lamf <= lam0:
        return 1.0, b
    return lamf * (lam - lam0) / (lam * (lamf - lam0)), b


@njit(cache=True, inline="always")
def bond_damage_moments(dn, ds, tb, tt, kn, ks, kr, law):
    """Damage d ∈ [0, 1] and the non-opening energy share B of a bond that also carries
    moments: normal opening ``dn`` ≥ 0 and slip ``ds`` ≥ 0 (µm), bending and twisting
    rotations ``tb``, ``tt`` ≥ 0 (rad), stiffnesses ``kn``, ``ks`` (mN/µm) and ``kr``
    (mN·µm/rad), law ``[N, S, G_n, G_s, η, M_b, M_t, G_b, G_t]`` (mN, mN, nJ, nJ, 1,
    mN·µm, mN·µm, nJ, nJ).

    The rule of :func:`bond_damage` over the four modes m with generalised separations
    q_m, stiffnesses K_m, tractions T_m = K_m q_m, strengths S_m (docs/theory.md §5.2,
    eqs. 5.2.5–5.2.8), written without a length scale (an effective separation
    λ = |(δ_n, δ_s, ℓθ_b, ℓθ_t)| gives the same d for any ℓ):

    * load factor ρ = √(Σ (T_m/S_m)²): onset at ρ = 1 (quadratic initiation);
    * elastic energy U = ½ Σ K_m q_m², shares β_m = ½ K_m q_m²/U, B = 1 − β_n;
    * G_c = G_n + (G_mix − G_n) B^η, G_mix = Σ_{m≠n} β_m G_m / B (the B–K law with
      the non-opening modes pooled as in Abaqus' three-mode form);
    * ratio f = λ_f/λ₀ = G_c/U₀, U₀ = U/ρ² the energy at onset on this ray;
    * d = f (ρ − 1) / (ρ (f − 1)), 1 from ρ ≥ f.

    With tb = tt = 0 this is the law of :func:`bond_damage` (the same d up to rounding)."""
    tn = kn * dn
    ts = ks * ds
    ub = kr * tb
    ut = kr * tt
    en = 0.5 * tn * dn
    es = 0.5 * ts * ds
    eb = 0.5 * ub * tb
    et = 0.5 * ut * tt
    u = en + es + eb + et
    if u <= 0.0:
        return 0.0, 0.0
    bshare = (es + eb + et) / u
    rho2 = (tn / law[LAW_N]) ** 2 + (ts / law[LAW_S]) ** 2 + (ub / law[LAW_MB]) ** 2 + \
        (ut / law[LAW_MT]) ** 2
    if rho2 <= 1.0:
        return 0.0, bshare
    rho = np.sqrt(rho2)
    gc = law[LAW_GN]
    if es + eb + et > 0.0:
        gmix = (es * law[LAW_GS] + eb * law[LAW_GB] + et * law[LAW_GT]) / (es + eb + et)
        gc += (gmix - law[LAW_GN]) * bshare ** law[LAW_ETA]
    f = gc * rho2 / u
    if rho >= f or f <= 1.0:
        return 1.0, bshare
    return f * (rho - 1.0) / (rho * (f - 1.0)), bshare


@njit(cache=True, inline="always")
def _interp_rotation(R, a, b, s, out, m1, th):
    """Rotation of the material of element (a, b) at parameter s: the geodesic
    interpolation ``out = exp(s·log(R_b R_aᵀ)) R_a`` of the nodal triads R (N, 3, 3).
    m1 (3, 3), th (3,) scratch."""
    for p in range(3):
        for q in range(3):
            m1[p, q] = R[b, p, 0] * R[a, q, 0] + R[b, p, 1] * R[a, q, 1] + \
                R[b, p, 2] * R[a, q, 2]
    matrix_to_rotvec(m1, th)
    rotvec_to_matrix(s * th[0], s * th[1], s * th[2], m1)
    for p in range(3):
        for q in range(3):
            out[p, q] = m1[p, 0] * R[a, 0, q] + m1[p, 1] * R[a, 1, q] + m1[p, 2] * R[a, 2, q]


@njit(cache=True)
def bond_reference(R, conn, bi, bj, bs, bt, out):
    """Reference relative rotations ``out`` (K, 3, 3) = R_i(s)ᵀ R_j(t) of the bonds
    (bi, bj, bs, bt) (K,) at their formation, from the nodal rotations R (N, 3, 3)."""
    ri = np.empty((3, 3))
    rj = np.empty((3, 3))
    m1 = np.empty((3, 3))
    th = np.empty(3)
    for k in range(bi.shape[0]):
        _interp_rotation(R, conn[bi[k], 0], conn[bi[k], 1], bs[k], ri, m1, th)
        _interp_rotation(R, conn[bj[k], 0], conn[bj[k], 1], bt[k], rj, m1, th)
        for p in range(3):
            for q in range(3):
                out[k, p, q] = ri[0, p] * rj[0, q] + ri[1, p] * rj[1, q] + ri[2, p] * rj[2, q]


@njit(cache=True, inline="always")
def _relative_rotation(R, a, b, c, d, s, t, g0, psi, ri, rj, m1, th):
    """Relative rotation vector ``psi`` (3,) = log(R_i(s) G₀ R_j(t)ᵀ) (rad) of a bond
    with reference g0 (3, 3) between element (a, b) at s and (c, d) at t.
    ri, rj, m1 (3, 3), th (3,) scratch."""
    _interp_rotation(R, a, b, s, ri, m1, th)
    _interp_rotation(R, c, d, t, rj, m1, th)
    for p in range(3):
        for q in range(3):
            m1[p, q] = ri[p, 0] * g0[0, q] + ri[p, 1] * g0[1, q] + ri[p, 2] * g0[2, q]
    for p in range(3):
        for q in range(3):
            ri[p, q] = m1[p, 0] * rj[q, 0] + m1[p, 1] * rj[q, 1] + m1[p, 2] * rj[q, 2]
    matrix_to_rotvec(ri, psi)


@njit(cache=True, inline="always")
def _inherited(prev_keys, n_prev, fibre, i, j, n_el):
    """Row of the history of pair (i, j) in the sorted ``prev_keys[:n_prev]``, else of
    a pair next to it (element ±1 along either fibre), else −1."""
    h = _find_key(prev_keys, n_prev, i * n_el + j)
    if h >= 0:
        return h
    for di in range(-1, 2):
        ii = i + di
        if ii < 0 or ii >= n_el or fibre[ii] != fibre[i]:
            continue
        for dj in range(-1, 2):
            jj = j + dj
            if jj < 0 or jj >= n_el or fibre[jj] != fibre[j] or (di == 0 and dj == 0):
                continue
            h = _find_key(prev_keys, n_prev, min(ii, jj) * n_el + max(ii, jj))
            if h >= 0:
                return h
    return -1


@njit(cache=True)
def bond_forces(x, v, w, R, conn, radius, active, m_el, j_el, bi, bj, bs, bt, brest,
                bspring, bref, bpsi, bdamage, n_bonds, dt, k_scale, kt_ratio, kr_scale, law,
                breakable, broke, f_con):
    """Forces of the bonds into ``f_con`` (N, 6): for every intact bond, the material
    points at fixed parameters (s, t) are held together by a normal spring acting in
    tension (distance above its rest value ``brest``, µm; compression is left to the
    penalty contact) and a tangential spring ``bspring`` (K, 3) (mN, undamaged force,
    updated) without slip limit, both with the penalty stiffness
    ``k = k_scale·m_i m_j/(m_i + m_j)/dt²`` (k_t = kt_ratio·k), scaled by (1 − d).

    With ``kr_scale`` > 0 the bonds also carry moments (module docstring): the relative
    rotation ψ of the material of the two elements against the reference ``bref``
    (K, 3, 3) from the nodal rotations R (N, 3, 3), the moment (1 − d) k_r ψ with
    ``k_r = kr_scale·J_i J_j/(J_i + J_j)/dt²`` (j_el (E,) half-element rotary inertia,
    µg·µm²), the shear force at the point dividing the axis distance r_i : r_j, and the
    damage of :func:`bond_damage_moments`; ``bpsi`` (K, 3) receives ψ (rad). With
    ``kr_scale`` = 0 (pin joints) R, j_el, bref and bpsi are not used and the
    arithmetic is that of the kernel before moment transfer.

    bdamage (K,) : damage d of each bond (updated; 1 = broken, skipped). law (9,) :
    ``[N, S, G_n, G_s, η, M_b, M_t, G_b, G_t]`` (mN, mN, nJ, nJ, 1, mN·µm, mN·µm, nJ,
    nJ), used when ``breakable``; otherwise the bonds never damage (the arithmetic is
    then that of unbreakable welds). broke (K,) int8 out: 1 for the bonds that broke at
    this step. Bonds of eroded elements are skipped. Returns ``(stored, dissipated)``
    nJ: the energy held by the bonds and the work their damage dissipated over this
    step."""
    stored = 0.0
    dissip = 0.0
    moments = kr_scale > 0.0
    sp = np.empty(3)
    n = np.empty(3)
    vt = np.empty(3)
    wi = np.empty(3)
    wj = np.empty(3)
    psi = np.zeros(3)
    mi3 = np.empty((3, 3))
    mj3 = np.empty((3, 3))
    m1 = np.empty((3, 3))
    th = np.empty(3)
    for k in range(n_bonds):
        broke[k] = 0
        i = bi[k]
        j = bj[k]
        if bdamage[k] >= 1.0 or not (active[i] and active[j]):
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
        e_n = 0.5 * kn * ext * ext if ext > 0.0 else 0.0
        vn = 0.0
        for q in range(3):
            sp[q] = bspring[k, q]
        sn = sp[0] * n[0] + sp[1] * n[1] + sp[2] * n[2]
        for q in range(3):
            sp[q] -= sn * n[q]
        ri = radius[i]
        rj = radius[j]
        kr = 0.0
        e_r = 0.0
        if moments:
            # shear at the point dividing the axis distance r_i : r_j: the pair's
            # moments balance (Σ (x × f + m) = 0) whatever the opening
            arm = dist / (ri + rj)
            ri *= arm
            rj *= arm
            _relative_rotation(R, a, b, c, d, s, t, bref[k], psi, mi3, mj3, m1, th)
            for q in range(3):
                bpsi[k, q] = psi[q]
            ji = j_el[i]
            jj = j_el[j]
            kr = kr_scale * ji * jj / ((ji + jj) * dt * dt)
            e_r = 0.5 * kr * (psi[0] ** 2 + psi[1] ** 2 + psi[2] ** 2)
        surface_velocity(x, v, w, a, b, c, d, s, t, ri, rj, n, FRICTION_FULL, vt, wi, wj)
        for q in range(3):
            vn += vt[q] * n[q]
        kt = kt_ratio * kn
        for q in range(3):
            sp[q] += kt * dt * (vt[q] - vn * n[q])
            bspring[k, q] = sp[q]
        e_s = 0.5 * (sp[0] ** 2 + sp[1] ** 2 + sp[2] ** 2) / kt
        keep = 1.0
        if breakable:
            ds = np.sqrt(sp[0] ** 2 + sp[1] ** 2 + sp[2] ** 2) / kt
            if moments:
                # twisting about the bond normal, bending the rest (eq. 5.2.4)
                p_t = psi[0] * n[0] + psi[1] * n[1] + psi[2] * n[2]
                p_b = np.sqrt(max(psi[0] ** 2 + psi[1] ** 2 + psi[2] ** 2 - p_t * p_t, 0.0))
                dtrial, _ = bond_damage_moments(max(ext, 0.0), ds, p_b, abs(p_t), kn, kt,
                                                kr, law)
            else:
                dtrial, _ = bond_damage(max(ext, 0.0), ds, kn, kt, law)
            d_old = bdamage[k]
            d_new = max(d_old, dtrial)
            dissip += (d_new - d_old) * (e_n + e_s + e_r)
            bdamage[k] = d_new
            if d_new >= 1.0:
                broke[k] = 1
                continue
            keep = 1.0 - d_new
            stored += keep * (e_n + e_s + e_r)
            fn *= keep
            for q in range(3):
                sp[q] *= keep
        else:
            stored += e_n
            stored += e_s
            stored += e_r
        _distribute(f_con, a, b, c, d, s, t, ri, rj, fn, n, sp, 0, f_con.shape[0])
        if moments:
            # −M on element i, +M on j, split by the shape weights of the force
            for q in range(3):
                mq = keep * kr * psi[q]
                f_con[a, 3 + q] -= (1.0 - s) * mq
                f_con[b, 3 + q] -= s * mq
                f_con[c, 3 + q] += (1.0 - t) * mq
                f_con[d, 3 + q] += t * mq
    return stored, dissip


@njit(cache=True)
def unbonded_friction(x, v, w, conn, radius, fibre, m_el, info, n_act, bond_keys, n_bond,
                      prev_keys, prev_spring, n_prev, new_keys, new_spring, dt, k_scale,
                      kt_ratio, damp_ratio, adhesive, fs, fd, dc, moments, f_con):
    """Friction of eq. (1) at the contacts of the ``bonded`` mode that no intact bond
    holds (broken bonds, contacts made after the bonding): the contacts of this step
    (``info`` (P, 8) rows ``[i, j, s, t, gap, F_n, |F_t|, μ]`` of the contact kernel)
    whose element-pair key ``i·E + j`` is not in the sorted ``bond_keys[:n_bond]`` get
    an elastic tangential spring k_t = kt_ratio·k (k the pair's penalty stiffness, with
    the parallel-pair weight of the contact kernel) with history per element pair
    (``prev_keys``/``prev_spring`` sorted; a pair next to one of the previous step
    inherits its spring), return-mapped onto μ(v_t)·F_n — with ``adhesive`` contacts
    onto μ times the repulsive part of F_n (the damped penalty force, ξ = damp_ratio,
    recomputed; the contact kernel's Derjaguin law). Writes this step's history to
    ``new_keys``/``new_spring`` (in the order of ``info``) and |F_t| to ``info[:, 6]``.
    ``moments``: the friction moments (``_forces.FRICTION_*``), as in the contact kernel.
    Returns ``(n_new, stored, dissipated)`` (count, nJ, nJ)."""
    n_el = conn.shape[0]
    n_new = 0
    stored = 0.0
    dissip = 0.0
    nrm = np.empty(3)
    vr = np.empty(3)
    wi = np.empty(3)
    wj = np.empty(3)
    sp = np.zeros((1, 3))
    for m in range(n_act):
        i = int(info[m, 0])
        j = int(info[m, 1])
        key = i * n_el + j
        if _find_key(bond_keys, n_bond, key) >= 0:
            continue
        a = conn[i, 0]
        b = conn[i, 1]
        c = conn[j, 0]
        d = conn[j, 1]
        s = info[m, 2]
        t = info[m, 3]
        dist2 = 0.0
        for q in range(3):
            nrm[q] = ((1.0 - s) * x[a, q] + s * x[b, q]) - ((1.0 - t) * x[c, q] + t * x[d, q])
            dist2 += nrm[q] * nrm[q]
        dist = np.sqrt(dist2)
        if dist < 1e-12 * (radius[i] + radius[j]):
            continue
        for q in range(3):
            nrm[q] /= dist
        h = _inherited(prev_keys, n_prev, fibre, i, j, n_el)
        for q in range(3):
            sp[0, q] = prev_spring[h, q] if h >= 0 else 0.0
        ri = radius[i]
        rj = radius[j]
        surface_velocity(x, v, w, a, b, c, d, s, t, ri, rj, nrm, moments, vr, wi, wj)
        mi = m_el[i]
        mj = m_el[j]
        kn = _parallel_weight(x, a, b, c, d, nrm) * k_scale * mi * mj / ((mi + mj) * dt * dt)
        f_rep = info[m, 5]
        if adhesive:
            pen = -info[m, 4]
            f_rep = 0.0
            if pen >= 0.0:
                vn = vr[0] * nrm[0] + vr[1] * nrm[1] + vr[2] * nrm[2]
                f_rep, _ = _damped_normal(kn, pen, vn, damp_ratio * 2.0 * np.sqrt(
                    kn * mi * mj / (mi + mj)), dt)
        if f_rep <= 0.0:
            continue
        st, di_ = _node_friction(sp, 0, nrm, vr[0], vr[1], vr[2], kt_ratio * kn, f_rep,
                                 dt, fs, fd, dc)
        stored += st
        dissip += di_
        new_keys[n_new] = key
        for q in range(3):
            new_spring[n_new, q] = sp[0, q]
        n_new += 1
        info[m, 6] = np.sqrt(sp[0, 0] ** 2 + sp[0, 1] ** 2 + sp[0, 2] ** 2)
        distribute_friction(f_con, x, a, b, c, d, s, t, ri, rj, 0.0, nrm, sp[0], 0,
                            f_con.shape[0], moments)
    return n_new, stored, dissip


@njit(cache=True)
def pairs_within_gap(x, conn, radius, pairs, n_pairs, gap):
    """Closest points of the candidate ``pairs[:n_pairs]`` whose capsule gap
    d − (r_i + r_j) is at most ``gap`` (µm): (M, 4) rows ``[k, s, t, d]`` (candidate
    index, parameters, axis distance µm)."""
    out = np.empty((n_pairs, 4))
    m = 0
    for k in range(n_pairs):
        i = pairs[k, 0]
        j = pairs[k, 1]
        s, t, d2 = closest_of_nodes(x, conn[i, 0], conn[i, 1], conn[j, 0], conn[j, 1])
        dist = np.sqrt(d2)
        if dist - (radius[i] + radius[j]) <= gap:
            out[m, 0] = k
            out[m, 1] = s
            out[m, 2] = t
            out[m, 3] = dist
            m += 1
    return out[:m]
