"""The linear frame stiffness (issue 16 item 7): :func:`fibredyn.analysis.linear_stiffness`
against the force kernel (finite differences), the straight-fibre formula, and the
explicit tensile test's initial slope on a deposited network with contact off."""

from __future__ import annotations

import numpy as np
import pytest

from fibredyn.analysis import beam_stiffness_matrix, chord_stiffness, linear_stiffness
from fibredyn.elements.beam import BeamForces
from fibredyn.elements.section import cowper_shear_factor
from fibredyn.materials import ElastoPlastic
from fibredyn.model import Model
from fibredyn.network.generate import generate_network
from fibredyn.network.types import Network
from fibredyn.procedures.frame import transformed_network
from fibredyn.procedures.tensile import TensileOptions, tensile_test
from fibredyn.rotations import rotvec_to_matrix

E = 20.77  # GPa, Table 1
MAT = ElastoPlastic.elastic(E)
@pytest.fixture(scope="module")
def deposited_small(deposited_40um_6fibres):
    """The stored deposited 6-fibre network (tests/conftest.py; the geometry is the
    test's input)."""
    return deposited_40um_6fibres


def test_matrix_is_the_kernels_tangent():
    """K from beam_stiffness_matrix equals the central finite difference of the beam
    force kernel at the reference (every translation and rotation DOF)."""
    m = Model()
    pts = np.array([[0.0, 0.0, 0.0], [1.3, 0.4, 0.9], [2.1, -0.2, 2.4]])
    m.add_fibre(pts, 0.6, MAT)
    K = beam_stiffness_matrix(m).toarray()
    b = BeamForces(m, failure=False)
    n = m.n_nodes
    h = 1e-6
    Kfd = np.zeros_like(K)
    for j in range(6 * n):
        node, k = divmod(j, 6)
        cols = []
        for s in (1.0, -1.0):
            x = m.x0.copy()
            R = np.tile(np.eye(3), (n, 1, 1))
            if k < 3:
                x[node, k] += s * h
            else:
                t = np.zeros(3)
                t[k - 3] = s * h
                rotvec_to_matrix(t[0], t[1], t[2], R[node])
            f = np.zeros((n, 6))
            b.compute(x, R, b.init_state(), f)
            cols.append(f.ravel())
        Kfd[:, j] = (cols[0] - cols[1]) / (2 * h)
    np.testing.assert_allclose(K, Kfd, atol=1e-6 * np.abs(K).max())
    np.testing.assert_allclose(K, K.T, atol=1e-12 * np.abs(K).max())


def test_straight_fibres_give_the_formula():
    """Straight fibres, clamped: Σ_bridging EA/L cos²θ + 12EI/L³/(1+Φ) sin²θ
    (Φ = 12EI/(k_s G A L²), Timoshenko's correction, < 1e-3 here), and by hand for one
    fibre."""
    net = generate_network(cell=(60.0, 60.0), n_fibres=8, element_length=2.0, seed=11)
    k, br = chord_stiffness(net, [MAT])
    assert br.sum() >= 2
    kl = linear_stiffness(net, [MAT])
    assert kl == pytest.approx(k, rel=1e-6)
    assert linear_stiffness(net, [MAT], per="strain") == pytest.approx(kl * 60.0, rel=1e-12)
    # one fibre by hand: a straight fibre at θ = 30° across a 60 µm cell
    t = np.linspace(0.0, 1.0, 36)[:, None]
    pts = np.array([0.0, 0.0, 10.0]) + t * np.array([60.0, 0.0, 60.0 * np.tan(np.pi / 6)])
    one = Network(pts, np.array([0, 36]), np.array([0.6]), np.array([0]),
                  np.array([60.0, 60.0]), np.array([np.pi / 6]))
    L = 60.0 / np.cos(np.pi / 6)
    A, I = np.pi * 0.3**2, np.pi * 0.3**4 / 4
    G, ks = E / (2 * (1 + MAT.poisson)), cowper_shear_factor(MAT.poisson)
    k1 = E * A / L * 0.75 + 12 * E * I / L**3 / (1 + 12 * E * I / (ks * G * A * L**2)) * 0.25
    assert chord_stiffness(one, [MAT])[0] == pytest.approx(k1, rel=1e-12)
    assert linear_stiffness(one, [MAT]) == pytest.approx(k1, rel=1e-6)
    # the turned network along z: the same stiffness
    assert linear_stiffness(transformed_network(net, 1), [MAT], direction="z") == \
        pytest.approx(kl, rel=1e-9)
    # pinned ends: the transverse term drops to ~3EI/L³ (softer, axial part unchanged)
    kp = linear_stiffness(net, [MAT], tie="pinned")
    assert kp < k and kp == pytest.approx(k, rel=1e-3)


def test_explicit_initial_slope_matches_on_a_deposited_network(deposited_small):
    """Contact off, elastic: the explicit test's initial slope against the linear frame
    solution of the deposited geometry, within 2 %; the straight-chord formula is far
    off on the same network (waviness halves the axial stiffness)."""
    dn = deposited_small
    kl = linear_stiffness(dn, [MAT])
    k_chord, br = chord_stiffness(dn, [MAT])
    assert br.sum() >= 2
    assert k_chord > 1.5 * kl  # 2.1× on this network
    # the deposited network stiffens quickly (+8 % slope by ε = 5e-4): the initial
    # slope needs ε ≲ 1e-4, quasi-static (1.6 µs ≈ the lowest bending period of a
    # 40 µm fibre) and damped (α = 4/µs; its force offset is constant and drops out
    # of the slope)
    ms = 2e-5
    opt = TensileOptions(contact="none", failure=False, max_strain=ms, velocity=5e-4,
                         damping=4.0, ramp_strain=0.2 * ms, stop_at_failure=False,
                         output_points=200)
    res = tensile_test(dn, [MAT], opt)
    eps, F = res.curve["strain"], res.curve["force_mN"]
    sel = eps > 0.5 * eps[-1]
    k_num = np.polyfit(eps[sel] * dn.cell[0], F[sel], 1)[0]
    assert k_num == pytest.approx(kl, rel=0.02)


def test_section_rule_integrates_area_and_inertia_and_comes_as_copies():
    """The rule (computed once per size) integrates A = π and I = π/4 of the unit
    circle exactly; each call hands out its own writable arrays."""
    from fibredyn.elements.section import CircularSection

    sec = CircularSection(n_rings=3, n_angles=12)
    y, z, w = sec.points()
    assert abs(w.sum() - np.pi) < 1e-14
    assert abs((w * z * z).sum() - np.pi / 4.0) < 1e-14
    assert abs((w * y * y).sum() - np.pi / 4.0) < 1e-14
    y[:] = 0.0
    z[:] = 0.0
    w[:] = 0.0
    y2, z2, w2 = CircularSection(n_rings=3, n_angles=12).points()
    assert abs(w2.sum() - np.pi) < 1e-14
    assert np.abs(y2).max() > 0.5 and np.abs(z2).max() > 0.5
    assert CircularSection(n_rings=2, n_angles=8).points()[0].shape == (16,)
