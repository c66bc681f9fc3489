"""Tests for fibredyn.verify.references (analytic references)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from fibredyn.verify import references as vr


def test_elastica_unit_load_matches_literature():
    u, w = vr.elastica_cantilever_tip(1.0)
    assert u == pytest.approx(0.05643, abs=1e-4)
    assert w == pytest.approx(0.30172, abs=1e-4)


@pytest.mark.parametrize("lam", [0.01, 0.5, 1.0, 3.0, 10.0, 30.0])
def test_elastica_shooting_vs_elliptic(lam):
    u, w = vr.elastica_cantilever_tip(lam)
    ue, we = vr.elastica_cantilever_tip_elliptic(lam)
    assert u == pytest.approx(ue, abs=1e-9)
    assert w == pytest.approx(we, abs=1e-9)


def test_elastica_known_values_and_small_load_limit():
    assert vr.elastica_cantilever_tip(3.0) == pytest.approx((0.25442, 0.60325), abs=1e-5)
    assert vr.elastica_cantilever_tip(10.0) == pytest.approx((0.55500, 0.81061), abs=1e-5)
    lam = 1e-3
    u, w = vr.elastica_cantilever_tip(lam)
    assert w == pytest.approx(lam / 3.0, rel=1e-5)  # linear theory PL³/3EI
    assert vr.elastica_cantilever_tip(0.0) == (0.0, 0.0)
    with pytest.raises(ValueError):
        vr.elastica_cantilever_tip(-1.0)


def test_circle_rollup():
    EI, L = 2.0, 10.0
    M = vr.circle_rollup_moment(EI, L)
    assert M == pytest.approx(2 * math.pi * EI / L)
    x, y = vr.cantilever_end_moment_shape(M, EI, L, np.array([0.0, L / 2, L]))
    assert x[-1] == pytest.approx(0.0, abs=1e-12) and y[-1] == pytest.approx(0.0, abs=1e-12)
    R = EI / M
    assert y[1] == pytest.approx(2 * R)
    x0, y0 = vr.cantilever_end_moment_shape(0.0, EI, L)
    assert x0[-1] == L and not y0.any()


D, E, SY = 0.6, 20.77, 0.46307


def test_moment_curvature_limits():
    My = vr.circular_yield_moment(D, SY)
    Mp = vr.circular_plastic_moment(D, SY)
    assert My == pytest.approx(SY * math.pi * D**3 / 32)
    assert Mp == pytest.approx(SY * D**3 / 6)
    ky = 2 * SY / (E * D)
    EI = E * math.pi * D**4 / 64
    k = np.array([0.3, 1.0, 1.0 + 1e-9]) * ky
    M = vr.circular_section_moment_curvature(k, D, E, SY)
    assert np.allclose(M[:2], EI * k[:2], rtol=1e-12)
    assert M[1] == pytest.approx(My, rel=1e-12)
    assert M[2] == pytest.approx(My, rel=1e-6)  # continuous at onset
    big = vr.circular_section_moment_curvature(1e6 * ky, D, E, SY)
    assert big == pytest.approx(Mp, rel=1e-6)
    assert big < Mp
    kk = np.linspace(0, 50, 400) * ky
    Mk = vr.circular_section_moment_curvature(kk, D, E, SY)
    assert np.all(np.diff(Mk) > 0)
    assert vr.circular_section_moment_curvature(-2 * ky, D, E, SY) == pytest.approx(
        -vr.circular_section_moment_curvature(2 * ky, D, E, SY)
    )


@pytest.mark.parametrize("H", [0.0, 0.1869, 5.0])
@pytest.mark.parametrize("factor", [0.5, 1.5, 4.0, 30.0])
def test_moment_curvature_vs_quadrature(H, factor):
    R = D / 2
    ky = 2 * SY / (E * D)
    k = factor * ky
    Et = E * H / (E + H)

    def sig(y):
        eps = k * y
        return E * eps if abs(eps) <= SY / E else math.copysign(SY + Et * (abs(eps) - SY / E), eps)

    c = SY / (E * k)
    pts = [-c, c] if c < R else None
    num = quad(
        lambda y: sig(y) * y * 2 * math.sqrt(R * R - y * y),
        -R,
        R,
        points=pts,
        epsabs=0,
        epsrel=1e-12,
    )[0]
    assert vr.circular_section_moment_curvature(k, D, E, SY, H) == pytest.approx(num, rel=1e-9)


def test_frequency_wave_speed_bilinear():
    rho, L = 1.18e-6, 20.0
    f = vr.cantilever_first_frequency(E, rho, D, L)
    I, A = math.pi * D**4 / 64, math.pi * D**2 / 4
    assert f == pytest.approx(
        1.8751**2 / (2 * math.pi) * math.sqrt(E * I / (rho * A * L**4)), rel=1e-4
    )
    assert vr.CANTILEVER_BETA1 == pytest.approx(1.87510407, abs=1e-8)
    assert 1 + math.cos(vr.CANTILEVER_BETA1) * math.cosh(vr.CANTILEVER_BETA1) == pytest.approx(
        0, abs=1e-12
    )
    c = vr.bar_wave_speed(E, rho)
    assert c == pytest.approx(math.sqrt(20.77e9 / 1180.0) * 1.0, rel=1e-12)  # m/s == µm/µs
    eps = np.array([-0.1, 0.0, 0.01, 0.5])
    s = vr.bilinear_uniaxial(eps, E, SY, 0.1853)
    assert s[2] == pytest.approx(E * 0.01)
    assert s[3] == pytest.approx(SY + 0.1853 * (0.5 - SY / E))
    assert s[0] == pytest.approx(-(SY + 0.1853 * (0.1 - SY / E)))
