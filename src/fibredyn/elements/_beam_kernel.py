"""Internal forces of the co-rotational 3D Timoshenko beam (Numba kernels).

Element-independent co-rotational formulation (Crisfield 1990; Battini & Pacoste,
CMAME 191, 2002): the element frame ``E = [e1 e2 e3]`` follows the chord
(``e1 = (x_b − x_a)/l``) and the mean of the nodal triads' second axes
(``q = ½(R_a E0 ê2 + R_b E0 ê2)``, ``e3 ∝ e1 × q``). Local deformations are the
stretch ``u = l − L0`` and the nodal rotations relative to the frame,
``θ_a = log(Eᵀ R_a E0)``. The local element is a linear-interpolation Timoshenko
beam with one integration station at mid-length (the Hughes–Liu choice):

    ε0 = u/L0 (engineering = Biot axial strain)        κx = (θbx − θax)/L0
    κy = (θby − θay)/L0      κz = (θbz − θaz)/L0       γy = −(θaz + θbz)/2
    γz = (θay + θby)/2

Normal stress is integrated over the section points (y, z):
``ε = ε0 − y κz + z κy``, σ from the return mapping, ``N = Σ wσ``,
``My = Σ w z σ``, ``Mz = −Σ w y σ``; torsion ``T = G J κx`` and shear
``V = k_s G A γ`` are elastic resultants. The global forces are the exact
variation of the local work through the frame (the G-matrix of Battini & Pacoste
eq. 46 for this choice of e2) and ``J_l(θ)^{-T}``, so elastic forces derive from
the strain energy and rigid motions produce none.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..rotations import inv_left_jacobian_T, rotvec_of

# Floating-point licence of the section loops: contraction to FMA only. Reassociation
# is not allowed: with it (together with "contract" or "arcp") LLVM ordered the section
# sums differently when a kernel was compiled in the running process and when it was
# loaded from Numba's cache, so the same input gave results differing in the last bits
# and a run was not reproducible from one process to the next. The section loop is
# split instead (below) so that it vectorises without reassociation. The licence also
# keeps LLVM from inlining the section loops into the element kernel (its function
# attributes differ), which kept the elastic path 30-50 % faster; the loops are then
# compiled on their own, the same in every process. No "nnan"/"ninf": a NaN must still
# reach the solver's instability guard.
_SECTION_FASTMATH = {"contract"}


@njit(cache=True, fastmath=_SECTION_FASTMATH)
def _section_linear_hardening(E, a0, s0, H, r, L, eps0, ky, kz, qy, qz, qw, ep, al, sg, dgs):
    """Section integration with the 1D return mapping for linear isotropic hardening
    ``σ_y(α) = s0 + H (α − a0)`` (Simo & Hughes 1998, Box 1.4).

    Two loops over the Q section points: the return mapping, branch-free and without
    reductions, so that LLVM vectorises it (no reassociation needed), writing the stresses
    and plastic increments to the scratch ``sg``, ``dgs`` (Q,); then the resultants,
    summed in the fixed order of the points (bit-reproducible).

    ``ep``, ``al`` : (Q,) plastic strain and equivalent plastic strain, updated in place.
    Returns ``(N, My, Mz, U_e/L·L, W_p, max α, flowed)``: resultants (mN, mN·µm),
    elastic strain energy and plastic work of this step (nJ), whether any point flowed.
    """
    inv_e = 1.0 / E
    inv_eh = 1.0 / (E + H)
    for iq in range(qw.shape[0]):
        sig = E * (eps0 - r * qy[iq] * kz + r * qz[iq] * ky - ep[iq])
        sgn = 1.0 if sig > 0.0 else -1.0
        ov = abs(sig) - (s0 + H * (al[iq] - a0))
        dg = (ov if ov > 0.0 else 0.0) * inv_eh
        sg[iq] = sig - sgn * E * dg
        dgs[iq] = dg
        ep[iq] += sgn * dg
        al[iq] += dg
    r2 = r * r
    Nf = 0.0
    My = 0.0
    Mz = 0.0
    u2 = 0.0
    wp = 0.0
    flow = 0.0
    amax = 0.0
    for iq in range(qw.shape[0]):
        wq = r2 * qw[iq]
        sig = sg[iq]
        dg = dgs[iq]
        wp += abs(sig) * dg * wq
        flow += dg
        Nf += wq * sig
        My += wq * r * qz[iq] * sig
        Mz -= wq * r * qy[iq] * sig
        u2 += wq * sig * sig
        if al[iq] > amax:
            amax = al[iq]
    return Nf, My, Mz, 0.5 * u2 * inv_e, wp * L, amax, flow > 0.0


@njit(cache=True, fastmath=_SECTION_FASTMATH)
def _section_table_hardening(E, tab, nt, hs, ie, r, L, eps0, ky, kz, qy, qz, qw, ep, al):
    """As :func:`_section_linear_hardening` for a piecewise-linear yield table
    ``tab[:nt]`` of (α, σ_y) rows (``nt >= 3``), with segment slopes ``hs`` and
    ``ie = 1/(E + hs)`` precomputed: the return mapping of
    :func:`fibredyn.elements._plasticity.return_map` (walking the segments a step may
    cross) without divisions. Writes the state only where a point flows."""
    inv_e = 1.0 / E
    r2 = r * r
    Nf = 0.0
    My = 0.0
    Mz = 0.0
    u2 = 0.0
    wp = 0.0
    amax = 0.0
    flowed = False
    last = nt - 2
    for iq in range(qw.shape[0]):
        yq = r * qy[iq]
        zq = r * qz[iq]
        wq = r2 * qw[iq]
        sig = E * (eps0 - yq * kz + zq * ky - ep[iq])
        a = abs(sig)
        alq = al[iq]
        k = 0
        while k < last and alq >= tab[k + 1, 0]:
            k += 1
        if a > tab[k, 1] + hs[k] * (alq - tab[k, 0]):
            while True:
                dg = (a - tab[k, 1] - hs[k] * (alq - tab[k, 0])) * ie[k]
                if k < last and alq + dg > tab[k + 1, 0]:
                    k += 1
                    continue
                break
            if dg > 0.0:
                sgn = 1.0 if sig > 0.0 else -1.0
                sig -= sgn * E * dg
                ep[iq] += sgn * dg
                alq += dg
                al[iq] = alq
                wp += abs(sig) * dg * wq
                flowed = True
        if alq > amax:
            amax = alq
        Nf += wq * sig
        My += wq * zq * sig
        Mz -= wq * yq * sig
        u2 += wq * sig * sig
    return Nf, My, Mz, 0.5 * u2 * inv_e, wp * L, amax, flowed


@njit(cache=True, inline="always")
def _row_times(R, n, i, e0, e):
    """Row ``i`` of ``R[n] @ e0[e]`` (3,), each entry summed from 0 in the order k = 0, 1, 2."""
    r0 = R[n, i, 0]
    r1 = R[n, i, 1]
    r2 = R[n, i, 2]
    return ((0.0 + r0 * e0[e, 0, 0]) + r1 * e0[e, 1, 0]) + r2 * e0[e, 2, 0], \
        ((0.0 + r0 * e0[e, 0, 1]) + r1 * e0[e, 1, 1]) + r2 * e0[e, 2, 1], \
        ((0.0 + r0 * e0[e, 0, 2]) + r1 * e0[e, 1, 2]) + r2 * e0[e, 2, 2]


@njit(cache=True, inline="always")
def _log_in_frame(frame, m00, m01, m02, m10, m11, m12, m20, m21, m22):
    """``log(Eᵀ M)`` (rad) for the frame ``E = [e1 e2 e3]`` given as ``frame = (e1x, e1y,
    e1z, e2x, …, e3z)`` and the rotation ``M`` by its entries."""
    e1x, e1y, e1z, e2x, e2y, e2z, e3x, e3y, e3z = frame
    return rotvec_of(
        e1x * m00 + e1y * m10 + e1z * m20, e1x * m01 + e1y * m11 + e1z * m21,
        e1x * m02 + e1y * m12 + e1z * m22,
        e2x * m00 + e2y * m10 + e2z * m20, e2x * m01 + e2y * m11 + e2z * m21,
        e2x * m02 + e2y * m12 + e2z * m22,
        e3x * m00 + e3y * m10 + e3z * m20, e3x * m01 + e3y * m11 + e3z * m21,
        e3x * m02 + e3y * m12 + e3z * m22)


@njit(cache=True, inline="always")
def _cross(ax, ay, az, bx, by, bz):
    """a × b of two vectors given by their components."""
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx



@njit(cache=True, inline="always")
def _beam_element(
    e, x, R, conn, e0, L0, radius, mat, props, table, ntab, shear_k,
    qy, qz, qw, eps_p, alpha, yielded, active, check_fail, f_el, el_out, w1,
):
    """One element of the drivers below; w1 (≥ 40 + 2K + 2Q,) is scratch of the section
    loops (the frame and the forces live in scalars).
    Returns (U_e, W_p,e, 1 if it failed now else 0)."""
    if not active[e]:
        for k in range(12):
            f_el[e, k] = 0.0
        el_out[e, 0] = 0.0
        el_out[e, 1] = 0.0
        el_out[e, 3] = 0.0
        return 0.0, 0.0, 0
    a = conn[e, 0]
    b = conn[e, 1]
    m = mat[e]
    E_ = props[m, 0]
    G_ = props[m, 3]
    r = radius[e]
    L = L0[e]
    A = np.pi * r * r
    Ir = 0.25 * np.pi * r * r * r * r
    Jp = 2.0 * Ir
    # --- element frame (scalars: registers, no scratch memory) ----------------
    dx = x[b, 0] - x[a, 0]
    dy = x[b, 1] - x[a, 1]
    dz = x[b, 2] - x[a, 2]
    l = np.sqrt(dx * dx + dy * dy + dz * dz)
    e1x = dx / l
    e1y = dy / l
    e1z = dz / l
    # R_a E0 and R_b E0, row by row
    a00, a01, a02 = _row_times(R, a, 0, e0, e)
    a10, a11, a12 = _row_times(R, a, 1, e0, e)
    a20, a21, a22 = _row_times(R, a, 2, e0, e)
    b00, b01, b02 = _row_times(R, b, 0, e0, e)
    b10, b11, b12 = _row_times(R, b, 1, e0, e)
    b20, b21, b22 = _row_times(R, b, 2, e0, e)
    # q_a, q_b: the second columns; q their mean
    qx = 0.5 * (a01 + b01)
    qy_ = 0.5 * (a11 + b11)
    qz_ = 0.5 * (a21 + b21)
    e3x, e3y, e3z = _cross(e1x, e1y, e1z, qx, qy_, qz_)
    n3 = np.sqrt(e3x ** 2 + e3y ** 2 + e3z ** 2)
    e3x /= n3
    e3y /= n3
    e3z /= n3
    e2x, e2y, e2z = _cross(e3x, e3y, e3z, e1x, e1y, e1z)
    q1 = qx * e1x + qy_ * e1y + qz_ * e1z
    q2 = qx * e2x + qy_ * e2y + qz_ * e2z
    # --- local rotations θ = log(Eᵀ R E0), E = [e1 e2 e3] -------------------
    frame = (e1x, e1y, e1z, e2x, e2y, e2z, e3x, e3y, e3z)
    tha0, tha1, tha2 = _log_in_frame(frame, a00, a01, a02, a10, a11, a12, a20, a21, a22)
    thb0, thb1, thb2 = _log_in_frame(frame, b00, b01, b02, b10, b11, b12, b20, b21, b22)
    # --- local strains --------------------------------------------------------
    eps0 = (l - L) / L
    kx = (thb0 - tha0) / L
    ky = (thb1 - tha1) / L
    kz = (thb2 - tha2) / L
    gy = -0.5 * (tha2 + thb2)
    gz = 0.5 * (tha1 + thb1)
    # --- section integration ----------------------------------------------
    kap = np.sqrt(ky * ky + kz * kz)
    sy0 = table[m, 0, 1]
    Ue = 0.0
    amax = 0.0
    wpe = 0.0
    if (not yielded[e]) and E_ * (abs(eps0) + r * kap) <= sy0:
        Nf = E_ * A * eps0
        My = E_ * Ir * ky
        Mz = E_ * Ir * kz
        Ue = 0.5 * (E_ * A * eps0 * eps0 + E_ * Ir * kap * kap)
    else:
        nt = ntab[m]
        tab = table[m]
        if nt <= 2:
            # linear (or no) hardening: the branch-free, vectorisable section loop
            H = 0.0
            if nt == 2 and tab[1, 0] > tab[0, 0]:
                H = (tab[1, 1] - tab[0, 1]) / (tab[1, 0] - tab[0, 0])
            # scratch for the section stresses and increments, past the table's
            nq = qw.shape[0]
            o = 40 + 2 * tab.shape[0]
            Nf, My, Mz, Ue, wpe, amax, flowed = _section_linear_hardening(
                E_, tab[0, 0], tab[0, 1], H, r, L, eps0, ky, kz, qy, qz, qw,
                eps_p[e], alpha[e], w1[o:o + nq], w1[o + nq:o + 2 * nq])
            if flowed:
                yielded[e] = True
        else:
            # piecewise-linear hardening: slopes and 1/(E + h) per segment, once per
            # element (scratch beyond the first 40 entries of w1)
            hs = w1[40:40 + nt - 1]
            ie = w1[40 + tab.shape[0]:40 + tab.shape[0] + nt - 1]
            for k in range(nt - 1):
                da = tab[k + 1, 0] - tab[k, 0]
                h = (tab[k + 1, 1] - tab[k, 1]) / da if da > 0.0 else 0.0
                hs[k] = h
                ie[k] = 1.0 / (E_ + h)
            Nf, My, Mz, Ue, wpe, amax, flowed = _section_table_hardening(
                E_, tab, nt, hs, ie, r, L, eps0, ky, kz, qy, qz, qw, eps_p[e], alpha[e])
            if flowed:
                yielded[e] = True
    Tq = G_ * Jp * kx
    ksGA = shear_k[m] * G_ * A
    Vy = ksGA * gy
    Vz = ksGA * gz
    Ue += 0.5 * (G_ * Jp * kx * kx + ksGA * (gy * gy + gz * gz))
    Ue *= L
    # --- failure (erosion) -------------------------------------------------
    if check_fail and amax >= props[m, 4]:
        active[e] = False
        for k in range(12):
            f_el[e, k] = 0.0
        el_out[e, 0] = eps0
        el_out[e, 1] = 0.0
        el_out[e, 2] = amax
        el_out[e, 3] = 0.0
        return 0.0, wpe, 1
    # --- local generalised forces (virtual work of the local element) -------
    ma0 = -Tq
    ma1 = -My + 0.5 * L * Vz
    ma2 = -Mz - 0.5 * L * Vy
    mb0 = Tq
    mb1 = My + 0.5 * L * Vz
    mb2 = Mz - 0.5 * L * Vy
    mta0, mta1, mta2 = inv_left_jacobian_T(tha0, tha1, tha2, ma0, ma1, ma2)
    mtb0, mtb1, mtb2 = inv_left_jacobian_T(thb0, thb1, thb2, mb0, mb1, mb2)
    S1 = mta0 + mtb0
    S2 = mta1 + mtb1
    S3 = mta2 + mtb2
    c3 = (S1 * q1 / q2 + S2) / l
    c2 = -S3 / l
    c1 = S1 / (2.0 * q2)
    # forces at the nodes: N e1 + c3 e3 + c2 e2 (B&P eq. 46)
    g = c3 * e3x + c2 * e2x
    fb = Nf * e1x + g
    f_el[e, 0] = -fb
    f_el[e, 6] = fb
    g = c3 * e3y + c2 * e2y
    fb = Nf * e1y + g
    f_el[e, 1] = -fb
    f_el[e, 7] = fb
    g = c3 * e3z + c2 * e2z
    fb = Nf * e1z + g
    f_el[e, 2] = -fb
    f_el[e, 8] = fb
    # moments: E m̃ − c1 (q × e3) at each node
    qa_e3_0, qa_e3_1, qa_e3_2 = _cross(a01, a11, a21, e3x, e3y, e3z)
    qb_e3_0, qb_e3_1, qb_e3_2 = _cross(b01, b11, b21, e3x, e3y, e3z)
    f_el[e, 3] = e1x * mta0 + e2x * mta1 + e3x * mta2
    f_el[e, 4] = e1y * mta0 + e2y * mta1 + e3y * mta2
    f_el[e, 5] = e1z * mta0 + e2z * mta1 + e3z * mta2
    f_el[e, 9] = e1x * mtb0 + e2x * mtb1 + e3x * mtb2
    f_el[e, 10] = e1y * mtb0 + e2y * mtb1 + e3y * mtb2
    f_el[e, 11] = e1z * mtb0 + e2z * mtb1 + e3z * mtb2
    f_el[e, 3] -= c1 * qa_e3_0
    f_el[e, 4] -= c1 * qa_e3_1
    f_el[e, 5] -= c1 * qa_e3_2
    f_el[e, 9] -= c1 * qb_e3_0
    f_el[e, 10] -= c1 * qb_e3_1
    f_el[e, 11] -= c1 * qb_e3_2
    el_out[e, 0] = eps0
    el_out[e, 1] = Nf
    el_out[e, 2] = amax
    el_out[e, 3] = Ue
    return Ue, wpe, 0


_DOC = """Element internal forces and section state update.

    Parameters (shapes; units µm, GPa, mN)
    ----------
    x : (N, 3) current node positions. R : (N, 3, 3) nodal rotations.
    conn : (E, 2) int64. e0 : (E, 3, 3) reference element frames (columns).
    L0, radius : (E,). mat : (E,) int64 material index.
    props : (M, 5) ``[E, ν, ρ, G, α_f]``; table : (M, K, 2); ntab : (M,); shear_k : (M,).
    qy, qz, qw : (Q,) unit-radius section rule. eps_p, alpha : (E, Q) updated in place.
    yielded, active : (E,) bool, updated in place (erosion sets ``active`` False).
    check_fail : bool. f_el : (E, 12) out, internal force/moment at both nodes
    (global axes; ``[F_a, M_a, F_b, M_b]``). el_out : (E, 4) out,
    ``[ε0, N (mN), max α, strain energy (nJ)]``.

    w1 : (C, 40 + 2K + 2Q) scratch (K: table rows, Q: section points), one row per
    chunk of elements; the
    C chunks are shared among the threads. part : (C, 3) scratch, the chunk sums. The
    chunks do not depend on the thread count, and their sums are added in chunk order,
    so the results are bit-identical for any number of threads.
    f : (N, 6) out, the assembled internal forces (``f_el`` scattered to the nodes).

    Returns ``(U, dW_plastic, n_new_failures)``: total elastic strain energy (nJ),
    plastic work of this step (nJ) and the number of elements eroded now.
    """


@njit(cache=True, inline="always")
def _beam_chunk(
    c, n_chunks, x, R, conn, e0, L0, radius, mat, props, table, ntab, shear_k,
    qy, qz, qw, eps_p, alpha, yielded, active, check_fail, f_el, el_out, w1, part,
):
    """Elements of chunk ``c`` of ``n_chunks`` (contiguous ranges); their sums go to
    ``part[c] = (U, W_p, n_failed)``."""
    n_el = conn.shape[0]
    lo = (n_el * c) // n_chunks
    hi = (n_el * (c + 1)) // n_chunks
    uc = 0.0
    wc = 0.0
    fc = 0
    for e in range(lo, hi):
        ue, wp, nf = _beam_element(e, x, R, conn, e0, L0, radius, mat, props, table,
                                   ntab, shear_k, qy, qz, qw, eps_p, alpha, yielded,
                                   active, check_fail, f_el, el_out, w1[c])
        uc += ue
        wc += wp
        fc += nf
    part[c, 0] = uc
    part[c, 1] = wc
    part[c, 2] = fc


@njit(cache=True)
def _sum_chunks_and_scatter(conn, f_el, f, part):
    """Totals of the chunk sums in chunk order, and ``f`` (N, 6) = assembled ``f_el``."""
    U = 0.0
    dWp = 0.0
    n_fail = 0
    for c in range(part.shape[0]):
        U += part[c, 0]
        dWp += part[c, 1]
        n_fail += int(part[c, 2])
    f[:, :] = 0.0
    scatter_element_forces(conn, f_el, f)
    return U, dWp, n_fail


#: models with at least this many elements use the chunked kernel
#: (:func:`beam_internal_forces`) also when they have a single chunk or run on one
#: thread: its compiled chunk loop (Numba's parallel lowering: NumPy error model, no
#: aliasing) is 1.06-1.08x faster than the serial twin's at 32 elements and 1.2-1.3x
#: at 96-127, while the start of its parallel region costs about 1.5 µs
#: (docs/performance.md "One chunk on the chunked kernel"); the chunks and their sums
#: are the same, so are the bits
GUFUNC_MIN_ELEMENTS = 32


@njit(cache=True, inline="always")
def use_chunked_kernel(n_elements, n_chunks):
    """Whether a model of ``n_elements`` in ``n_chunks`` chunks calls
    :func:`beam_internal_forces` (else :func:`beam_internal_forces_serial`)."""
    return n_chunks > 1 or n_elements >= GUFUNC_MIN_ELEMENTS


@njit(cache=True, parallel=True)
def beam_internal_forces(
    x, R, conn, e0, L0, radius, mat, props, table, ntab, shear_k,
    qy, qz, qw, eps_p, alpha, yielded, active, check_fail, f_el, el_out, w1, part, f,
):
    n_chunks = w1.shape[0]
    for c in prange(n_chunks):
        _beam_chunk(c, n_chunks, x, R, conn, e0, L0, radius, mat, props, table, ntab,
                    shear_k, qy, qz, qw, eps_p, alpha, yielded, active, check_fail, f_el,
                    el_out, w1, part)
    return _sum_chunks_and_scatter(conn, f_el, f, part)


@njit(cache=True)
def beam_internal_forces_serial(
    x, R, conn, e0, L0, radius, mat, props, table, ntab, shear_k,
    qy, qz, qw, eps_p, alpha, yielded, active, check_fail, f_el, el_out, w1, part, f,
):
    n_chunks = w1.shape[0]
    for c in range(n_chunks):
        _beam_chunk(c, n_chunks, x, R, conn, e0, L0, radius, mat, props, table, ntab,
                    shear_k, qy, qz, qw, eps_p, alpha, yielded, active, check_fail, f_el,
                    el_out, w1, part)
    return _sum_chunks_and_scatter(conn, f_el, f, part)


beam_internal_forces.__doc__ = _DOC
beam_internal_forces_serial.__doc__ = _DOC + (
    "\n    Single-threaded twin (the same chunks and sums, so the same bits), used for\n"
    "    models below GUFUNC_MIN_ELEMENTS elements (use_chunked_kernel).\n")

@njit(cache=True)
def scatter_element_forces(conn, f_el, f):
    """``f[node] += f_el`` for both nodes of every element. f : (N, 6), zeroed by caller."""
    for e in range(conn.shape[0]):
        a = conn[e, 0]
        b = conn[e, 1]
        for k in range(6):
            f[a, k] += f_el[e, k]
            f[b, k] += f_el[e, 6 + k]
