"""Beam element kernels against hand-derived values, the strain-energy gradient,
equilibrium; the 1D return mapping; the rotation helpers.

Everything goes through :class:`fibredyn.elements.beam.BeamForces.compute` (the
solver's entry point) or the public Numba helpers, so a refactoring of the kernel
internals does not break these tests.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fibredyn.elements._plasticity import return_map, yield_stress
from fibredyn.elements.beam import BeamForces
from fibredyn.elements.section import cowper_shear_factor
from fibredyn.materials import ElastoPlastic, material_arrays
from fibredyn.model import Model
from fibredyn.rotations import (
    inv_left_jacobian_T_apply,
    matrix_to_rotvec,
    rotvec_to_matrix,
    update_rotations,
)
from fibredyn.verify import single_thread

E = 20.77
NU = 0.3
G = E / (2 * (1 + NU))
D = 1.0
A = math.pi * D**2 / 4
I = math.pi * D**4 / 64
JP = 2 * I
KS = cowper_shear_factor(NU)


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with single_thread():
        yield


def elastic():
    return ElastoPlastic.elastic(E, poisson=NU)


def beam(points, material=None, diameter=D):
    m = Model()
    m.add_fibre(np.asarray(points, dtype=float), diameter, material or elastic())
    return BeamForces(m, failure=False)


def forces(bf, x, R, es=None):
    es = bf.init_state() if es is None else es
    f = np.zeros((x.shape[0], 6))
    U, dWp, nf = bf.compute(np.ascontiguousarray(x), np.ascontiguousarray(R), es, f)
    return f, U, es


def rot(rv):
    out = np.empty((3, 3))
    rotvec_to_matrix(float(rv[0]), float(rv[1]), float(rv[2]), out)
    return out


def eye(n):
    return np.tile(np.eye(3), (n, 1, 1))


# ------------------------------------------------------------------ hand-derived values
@pytest.mark.parametrize("eps", [1e-4, 0.01, 0.1, -0.05])
def test_tension_axial_force_is_EA_eps(eps):
    rng = np.random.default_rng(1)
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    L = 3.0
    bf = beam([[0, 0, 0], L * d])
    x = np.array([[0, 0, 0], L * (1 + eps) * d])
    f, U, es = forces(bf, x, eye(2))
    N = E * A * eps
    np.testing.assert_allclose(f[1, :3], N * d, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(f[0, :3], -N * d, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(f[:, 3:], 0.0, atol=1e-12 * abs(N) * L)
    assert es["el_out"][0, 0] == pytest.approx(eps, rel=1e-12)
    assert es["el_out"][0, 1] == pytest.approx(N, rel=1e-12)
    assert U == pytest.approx(0.5 * E * A * eps**2 * L, rel=1e-10)


@pytest.mark.parametrize("axis,dof", [(2, 5), (1, 4)])
@pytest.mark.parametrize("phi", [1e-3, 0.3, 1.0])
def test_pure_bending_moment_is_EI_kappa(axis, dof, phi):
    """Nodes rotated by ∓φ/2 about a transverse axis, chord unchanged: κ = φ/L."""
    L = 2.0
    bf = beam([[0, 0, 0], [L, 0, 0]])
    x = np.array([[0.0, 0, 0], [L, 0, 0]])
    ax = np.zeros(3)
    ax[axis] = 1.0
    R = np.stack([rot(-0.5 * phi * ax), rot(0.5 * phi * ax)])
    f, U, _ = forces(bf, x, R)
    M = E * I * phi / L
    assert f[1, dof] == pytest.approx(M, rel=1e-12)
    assert f[0, dof] == pytest.approx(-M, rel=1e-12)
    others = [k for k in range(6) if k != dof]
    np.testing.assert_allclose(f[:, others], 0.0, atol=1e-12 * M)
    assert U == pytest.approx(0.5 * E * I * (phi / L) ** 2 * L, rel=1e-12)


@pytest.mark.parametrize("phi", [1e-3, 0.5, 2.0])
def test_torsion_is_GJ_kappa(phi):
    L = 2.5
    bf = beam([[0, 0, 0], [L, 0, 0]])
    x = np.array([[0.0, 0, 0], [L, 0, 0]])
    R = np.stack([np.eye(3), rot([phi, 0, 0])])
    f, U, _ = forces(bf, x, R)
    T = G * JP * phi / L
    assert f[1, 3] == pytest.approx(T, rel=1e-12)
    assert f[0, 3] == pytest.approx(-T, rel=1e-12)
    np.testing.assert_allclose(f[:, [0, 1, 2, 4, 5]], 0.0, atol=1e-12 * T)
    assert U == pytest.approx(0.5 * G * JP * (phi / L) ** 2 * L, rel=1e-12)


@pytest.mark.parametrize("delta", [1e-6, 1e-3, 0.2])
def test_shear_transverse_offset(delta):
    """Node b offset by δ across the element, triads fixed: the chord turns by
    β = atan(δ/L), both local rotations are −β, so γ = β and κ = 0.
    Hand-derived resultants: V = k_s G A β, N = EA(l/L − 1); force at b
    N e1 + (L/l) V e2, moment −L V/2 about z at both nodes."""
    L = 2.0
    bf = beam([[0, 0, 0], [L, 0, 0]])
    x = np.array([[0.0, 0, 0], [L, delta, 0]])
    f, U, _ = forces(bf, x, eye(2))
    l = math.hypot(L, delta)
    beta = math.atan2(delta, L)
    V = KS * G * A * beta
    N = E * A * (l / L - 1)
    e1 = np.array([math.cos(beta), math.sin(beta), 0])
    e2 = np.array([-math.sin(beta), math.cos(beta), 0])
    fb = N * e1 + (L / l) * V * e2
    scale = abs(V)
    np.testing.assert_allclose(f[1, :3], fb, rtol=1e-10, atol=1e-12 * scale)
    np.testing.assert_allclose(f[0, :3], -fb, rtol=1e-10, atol=1e-12 * scale)
    np.testing.assert_allclose(f[:, 5], -0.5 * L * V, rtol=1e-10)
    np.testing.assert_allclose(f[:, 3:5], 0.0, atol=1e-12 * scale)
    assert U == pytest.approx(0.5 * L * (E * A * (l / L - 1) ** 2 + KS * G * A * beta**2),
                              rel=1e-10)
    if delta <= 1e-6:  # linear limit: V = k_s G A δ/L
        assert f[1, 1] == pytest.approx(KS * G * A * delta / L, rel=1e-6)


def test_rigid_motion_gives_no_force():
    rng = np.random.default_rng(3)
    pts = np.cumsum(rng.normal(size=(5, 3)), axis=0)
    bf = beam(pts)
    for _ in range(5):
        Q = Rotation.random(random_state=rng).as_matrix()
        c = rng.normal(size=3) * 5
        x = pts @ Q.T + c
        f, U, _ = forces(bf, x, np.tile(Q, (5, 1, 1)))
        assert np.abs(f).max() < 1e-12
        assert abs(U) < 1e-20


# ------------------------------------------------------------------ variational consistency
def _random_config(rng, n_nodes=4, spin=0.3, strain=0.02):
    """A curved 3D fibre, and a deformed configuration of it: large common rotation
    Q, translations, random stretch/shear of ~``strain`` and nodal spins up to
    ``spin`` rad on top of Q."""
    pts = np.cumsum(np.vstack([[0, 0, 0], 1.5 * _unit_rows(rng, n_nodes - 1, bias=[1, 0.3, 0])]),
                    axis=0)
    Q = Rotation.random(random_state=rng).as_matrix()
    x = pts @ Q.T + rng.normal(size=3) + strain * rng.normal(size=pts.shape)
    R = np.stack([rot(rng.uniform(-spin, spin, 3)) @ Q for _ in range(n_nodes)])
    return pts, x, R


def _unit_rows(rng, n, bias=(0, 0, 0)):
    v = rng.normal(size=(n, 3)) * 0.4 + np.asarray(bias, dtype=float)
    return v / np.linalg.norm(v, axis=1)[:, None]


@pytest.mark.parametrize("seed,spin", [(0, 0.05), (1, 0.3), (2, 0.8), (3, 1.2)])
def test_forces_are_exact_gradient_of_strain_energy(seed, spin):
    """f_int = ∂U/∂x and, for spins δR = exp(W(δφ)) R, f_moment = ∂U/∂φ
    (central differences), at large rotations."""
    rng = np.random.default_rng(seed)
    pts, x, R = _random_config(rng, spin=spin)
    bf = beam(pts)
    f, U, _ = forces(bf, x, R)
    n = x.shape[0]
    h = 1e-6
    fd = np.zeros_like(f)
    for i in range(n):
        for k in range(3):
            xp, xm = x.copy(), x.copy()
            xp[i, k] += h
            xm[i, k] -= h
            fd[i, k] = (forces(bf, xp, R)[1] - forces(bf, xm, R)[1]) / (2 * h)
            e = np.zeros(3)
            e[k] = h
            Rp, Rm = R.copy(), R.copy()
            Rp[i] = rot(e) @ R[i]
            Rm[i] = rot(-e) @ R[i]
            fd[i, 3 + k] = (forces(bf, x, Rp)[1] - forces(bf, x, Rm)[1]) / (2 * h)
    scale_f = np.abs(f[:, :3]).max()
    scale_m = np.abs(f[:, 3:]).max()
    assert scale_f > 1e-6 and scale_m > 1e-6  # a genuinely loaded state
    np.testing.assert_allclose(f[:, :3], fd[:, :3], rtol=0, atol=1e-8 * scale_f)
    np.testing.assert_allclose(f[:, 3:], fd[:, 3:], rtol=0, atol=1e-8 * scale_m)


@pytest.mark.parametrize("seed", range(6))
def test_element_forces_are_in_equilibrium(seed):
    """Σ F = 0 and Σ (x × F + M) = 0 about the origin, element by element."""
    rng = np.random.default_rng(100 + seed)
    pts, x, R = _random_config(rng, spin=1.0, strain=0.1)
    x = x + 50.0  # far from the origin: moment arms matter
    bf = beam(pts)
    f, U, es = forces(bf, x, R)
    fe = es["f_el"]
    for e, (a, b) in enumerate(bf.conn):
        Fa, Ma, Fb, Mb = fe[e, :3], fe[e, 3:6], fe[e, 6:9], fe[e, 9:]
        s = max(np.abs(Fa).max() * 50.0, np.abs(Ma).max(), 1e-30)
        np.testing.assert_allclose(Fa + Fb, 0.0, atol=1e-12 * np.abs(Fa).max())
        mom = np.cross(x[a], Fa) + np.cross(x[b], Fb) + Ma + Mb
        np.testing.assert_allclose(mom, 0.0, atol=1e-11 * s)
    np.testing.assert_allclose(f[:, :3].sum(axis=0), 0.0, atol=1e-12 * np.abs(f).max())


def test_elastic_shortcut_matches_section_integration():
    """Below yield, a plastic material (section quadrature path, once 'yielded') gives
    the closed-form elastic resultants: the rule integrates A and I exactly."""
    rng = np.random.default_rng(5)
    pts, x, R = _random_config(rng, spin=0.02, strain=0.002)
    mat = ElastoPlastic.bilinear(E, 10.0, 1.0, poisson=NU)
    bf_el = beam(pts)
    bf_pl = beam(pts, mat)
    f1, U1, _ = forces(bf_el, x, R)
    es = bf_pl.init_state()
    es["yielded"][:] = True  # force the quadrature path
    f2, U2, _ = forces(bf_pl, x, R, es)
    np.testing.assert_allclose(f2, f1, rtol=0, atol=1e-10 * np.abs(f1).max())
    assert U2 == pytest.approx(U1, rel=1e-10)


@pytest.mark.parametrize("n_elements", [8, 32, 100])
def test_both_drivers_give_the_same_bits_on_one_chunk(n_elements, monkeypatch):
    """The chunked driver (used from GUFUNC_MIN_ELEMENTS elements on, one chunk or more)
    and its serial twin: the same forces, state and sums, bit for bit, on a plastic
    fibre of one chunk; ``BeamForces.compute`` picks the chunked one from 32 elements."""
    from fibredyn.elements import _beam_kernel as bk

    rng = np.random.default_rng(11)
    pts, x, R = _random_config(rng, n_nodes=n_elements + 1, spin=0.2, strain=0.05)
    bf = beam(pts, ElastoPlastic.bilinear(E, 0.05, 1.0, poisson=NU))
    assert bf.n_chunks == 1
    assert bk.use_chunked_kernel(n_elements, 1) == (n_elements >= bk.GUFUNC_MIN_ELEMENTS)
    out = []
    for kern in (bk.beam_internal_forces_serial, bk.beam_internal_forces):
        es = bf.init_state()
        f = np.zeros((x.shape[0], 6))
        (conn, e0, L0, radius, mat, props, table, ntab, shear_k, qy, qz, qw, scratch, sums,
         failure, active) = bf.kernel_arrays(es)
        r = kern(np.ascontiguousarray(x), np.ascontiguousarray(R), conn, e0, L0, radius, mat,
                 props, table, ntab, shear_k, qy, qz, qw, es["eps_p"], es["alpha"],
                 es["yielded"], active, failure, es["f_el"], es["el_out"], scratch, sums, f)
        out.append((f, es, r))
    (f1, es1, r1), (f2, es2, r2) = out
    assert es1["yielded"].any()  # the section loops ran
    assert np.array_equal(f1, f2) and r1 == r2
    assert all(np.array_equal(es1[k], es2[k]) for k in ("eps_p", "alpha", "f_el", "el_out"))
    f3, _, es3 = forces(bf, x, R)  # the driver BeamForces picks: the same bits again
    assert np.array_equal(f3, f1) and np.array_equal(es3["eps_p"], es1["eps_p"])
    # and it is the chunked one from GUFUNC_MIN_ELEMENTS on
    import fibredyn.elements.beam as beam_mod

    called = []
    for name in ("beam_internal_forces", "beam_internal_forces_serial"):
        real = getattr(beam_mod, name)
        monkeypatch.setattr(beam_mod, name,
                            lambda *a, _r=real, _n=name: called.append(_n) or _r(*a))
    forces(bf, x, R)
    chunked = n_elements >= bk.GUFUNC_MIN_ELEMENTS
    assert called == ["beam_internal_forces" if chunked else "beam_internal_forces_serial"]


# ------------------------------------------------------------------ return mapping
def _bilinear(Et=0.1853, sy=0.46307):
    m = ElastoPlastic.bilinear(E, sy, Et)
    _, table, ntab = material_arrays([m])
    return m, table[0], int(ntab[0])


def test_return_map_elastic_below_yield():
    m, tab, n = _bilinear()
    eps = 0.9 * m.yield_strain
    s, ep, al, dg = return_map(E, tab, n, eps, 0.0, 0.0)
    assert s == pytest.approx(E * eps) and ep == 0.0 and al == 0.0 and dg == 0.0


@pytest.mark.parametrize("eps", [0.03, 0.2, 0.726, 2.0])
def test_return_map_bilinear_after_yield(eps):
    m, tab, n = _bilinear()
    s, ep, al, dg = return_map(E, tab, n, eps, 0.0, 0.0)
    s_ref = m.yield_stress + m.tangent_modulus * (eps - m.yield_strain)
    assert s == pytest.approx(s_ref, rel=1e-12)
    assert ep == pytest.approx(eps - s_ref / E, rel=1e-12)
    assert al == pytest.approx(ep, rel=1e-12) and dg == pytest.approx(al, rel=1e-12)
    assert abs(s) == pytest.approx(yield_stress(tab, n, al), rel=1e-12)  # on the yield surface
    # compression: odd
    s2, ep2, al2, _ = return_map(E, tab, n, -eps, 0.0, 0.0)
    assert s2 == pytest.approx(-s, rel=1e-12)
    assert ep2 == pytest.approx(-ep) and al2 == pytest.approx(al)


def test_return_map_incremental_equals_one_step_and_unloads_elastically():
    m, tab, n = _bilinear()
    ep, al = 0.0, 0.0
    for eps in np.linspace(0, 0.3, 301)[1:]:
        s, ep, al, _ = return_map(E, tab, n, eps, ep, al)
    s1, ep1, al1, _ = return_map(E, tab, n, 0.3, 0.0, 0.0)
    assert s == pytest.approx(s1, rel=1e-12) and ep == pytest.approx(ep1, rel=1e-12)
    # unloading: elastic with the frozen plastic strain
    for eps in (0.29, 0.28, ep + 0.5 * m.yield_strain):
        su, epu, alu, dgu = return_map(E, tab, n, eps, ep, al)
        assert su == pytest.approx(E * (eps - ep), rel=1e-12)
        assert epu == ep and alu == al and dgu == 0.0
    # reversed loading yields in compression at the hardened stress (isotropic hardening)
    sy_now = yield_stress(tab, n, al)
    eps_rev = ep - sy_now / E - 0.01
    sr, epr, alr, dgr = return_map(E, tab, n, eps_rev, ep, al)
    assert dgr > 0 and sr < 0
    assert abs(sr) == pytest.approx(yield_stress(tab, n, alr), rel=1e-12)
    assert abs(sr) > sy_now


def test_return_map_perfectly_plastic():
    mat = ElastoPlastic(name="epp", youngs_modulus=E, yield_stress=0.46307, tangent_modulus=0.0)
    _, table, ntab = material_arrays([mat])
    s, ep, al, dg = return_map(E, table[0], int(ntab[0]), 0.1, 0.0, 0.0)
    assert s == pytest.approx(0.46307) and al == pytest.approx(0.1 - 0.46307 / E)


@pytest.mark.parametrize("eps_target", [0.03, 0.06, 0.12, 0.3, 0.8])
def test_return_map_piecewise_linear_crossing_segments(eps_target):
    """One large strain step from the virgin state crosses several hardening segments
    (and the extrapolated last slope): the result is the monotonic curve."""
    sy = 0.4
    tab_pts = [(0.0, sy), (0.01, 0.5), (0.05, 0.56), (0.2, 0.6)]
    mat = ElastoPlastic(name="pl", youngs_modulus=E, yield_stress=sy, hardening_table=tab_pts)
    _, table, ntab = material_arrays([mat])
    s, ep, al, dg = return_map(E, table[0], int(ntab[0]), eps_target, 0.0, 0.0)
    assert s == pytest.approx(mat.engineering_stress(eps_target), rel=1e-12)
    assert al == pytest.approx(eps_target - s / E, rel=1e-12)
    assert s == pytest.approx(yield_stress(table[0], int(ntab[0]), al), rel=1e-12)
    # the same reached in small steps
    ep2 = al2 = 0.0
    for e in np.linspace(0, eps_target, 57)[1:]:
        s2, ep2, al2, _ = return_map(E, table[0], int(ntab[0]), e, ep2, al2)
    assert s2 == pytest.approx(s, rel=1e-12) and al2 == pytest.approx(al, rel=1e-12)


# ------------------------------------------------------------------ rotation helpers
def _rotvecs():
    rng = np.random.default_rng(11)
    out = [np.zeros(3), np.array([1e-12, 0, 0]), np.array([0, 3e-9, -1e-9]),
           np.array([0.0, 0.0, 1e-4]), np.array([0.3, -0.2, 0.1])]
    for ang in (1.0, 2.0, 3.0, math.pi - 1e-3, math.pi - 1e-7, math.pi - 1e-10):
        for _ in range(3):
            a = rng.normal(size=3)
            out.append(ang * a / np.linalg.norm(a))
    for a in np.eye(3):  # axis-aligned near π (Shepperd branches)
        out.append((math.pi - 1e-8) * a)
    return out


@pytest.mark.parametrize("th", _rotvecs(), ids=lambda t: f"|θ|={np.linalg.norm(t):.3e}")
def test_exp_matches_scipy_and_log_roundtrip(th):
    R = rot(th)
    np.testing.assert_allclose(R, Rotation.from_rotvec(th).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
    out = np.empty(3)
    matrix_to_rotvec(R, out)
    t = np.linalg.norm(th)
    # near π the log is ill-conditioned: a rounding δR moves θ by ~δR / (π − |θ|)
    tol = 1e-13 * max(1.0, t) + 1e-15 / max(math.pi - t, 1e-16)
    np.testing.assert_allclose(out, th, rtol=0, atol=tol)


def test_log_at_pi_returns_an_equivalent_vector():
    rng = np.random.default_rng(2)
    for _ in range(10):
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        R = rot(math.pi * a)
        out = np.empty(3)
        matrix_to_rotvec(R, out)
        assert np.linalg.norm(out) == pytest.approx(math.pi, abs=1e-7)
        np.testing.assert_allclose(rot(out), R, atol=1e-12)


@pytest.mark.parametrize("ang", [0.0, 1e-6, 0.05, 0.5, 1.5, 2.5, 3.0])
def test_inverse_left_jacobian_transpose(ang):
    """δφ = J_l(θ) δθ for exp(W(θ + δθ)) = exp(W(δφ)) exp(W(θ)); compare the kernel's
    J_l^{-T} m with the finite-difference J_l."""
    rng = np.random.default_rng(int(ang * 100) + 1)
    a = rng.normal(size=3)
    th = ang * a / np.linalg.norm(a)
    R0 = rot(th)
    h = 1e-6
    Jl = np.zeros((3, 3))
    out = np.empty(3)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        matrix_to_rotvec(rot(th + e) @ R0.T, out)
        dp = out.copy()
        matrix_to_rotvec(rot(th - e) @ R0.T, out)
        Jl[:, k] = (dp - out) / (2 * h)
    ref = np.linalg.inv(Jl).T
    for _ in range(3):
        m = rng.normal(size=3)
        inv_left_jacobian_T_apply(th, m, out)
        np.testing.assert_allclose(out, ref @ m, atol=1e-8 * np.linalg.norm(m) * max(1, ang**2))


def test_update_rotations_is_left_exponential_update():
    rng = np.random.default_rng(4)
    R = Rotation.random(5, random_state=rng).as_matrix()
    w = rng.normal(size=(5, 3))
    w[2] = 0.0
    dt = 0.37
    R1 = R.copy()
    update_rotations(R1, w, dt)
    for n in range(5):
        np.testing.assert_allclose(R1[n], Rotation.from_rotvec(w[n] * dt).as_matrix() @ R[n],
                                   atol=1e-14)
    np.testing.assert_array_equal(R1[2], R[2])


@pytest.mark.parametrize("material", [
    ElastoPlastic.bilinear(E, 0.3, 2.0, poisson=NU),
    ElastoPlastic("table", E, poisson=NU, yield_stress=0.3,
                  hardening_table=[(0.0, 0.3), (0.002, 0.36), (0.01, 0.4), (0.05, 0.42)]),
], ids=["bilinear", "4-point table"])
def test_section_update_matches_return_map(material):
    """The kernel's section loops (the vectorised linear-hardening one and the table one)
    give, point by point, the state and stress of the reference return mapping along a
    strain history that yields, crosses hardening segments, unloads and reloads."""
    L = 2.0
    bf = beam([[0, 0, 0], [L, 0, 0]], material)
    _, table, ntab = material_arrays([material])
    es = bf.init_state()
    R = eye(2)
    history = np.concatenate([np.linspace(0, 0.03, 25), np.linspace(0.03, -0.01, 15),
                              np.linspace(-0.01, 0.06, 30)])
    ep = al = 0.0
    for eps in history[1:]:
        x = np.array([[0.0, 0, 0], [L * (1 + eps), 0, 0]])
        f, _, es = forces(bf, x, R, es)
        sig, ep, al, _ = return_map(E, table[0], int(ntab[0]), eps, ep, al)
        np.testing.assert_allclose(es["eps_p"][0], ep, rtol=1e-11, atol=1e-15)
        np.testing.assert_allclose(es["alpha"][0], al, rtol=1e-11, atol=1e-15)
        assert f[1, 0] == pytest.approx(sig * A, rel=1e-10, abs=1e-15)
    assert al > 0.03  # the history crossed every segment of the table
