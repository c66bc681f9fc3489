"""Tests for fibredyn.fit (tensile-curve reading and material calibration)."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fibredyn.fit import (
    CurveError,
    FitResult,
    check_curve,
    fit_bilinear,
    fit_piecewise,
    plot_fit,
    read_curve,
    synthetic_curve,
)
from fibredyn.materials import ElastoPlastic, pan_table1


def _write(path, header, e, s):
    lines = [header] + [f"{float(a)!r},{float(b)!r}" for a, b in zip(e, s, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


# ---------------------------------------------------------------- fitting
def _rel(a, b):
    return abs(a / b - 1.0)


def test_table1_recovered_from_noise_free_curve():
    m = pan_table1()
    e, s = synthetic_curve(m)
    fit = fit_bilinear(e, s)
    b = fit.bilinear
    assert isinstance(fit, FitResult)
    assert b.youngs_modulus == pytest.approx(20.77, rel=1e-9)
    assert b.yield_stress == pytest.approx(0.46307, rel=1e-9)
    assert b.tangent_modulus == pytest.approx(0.18530, rel=1e-9)
    assert b.failure_strain == 0.726
    assert b.failure_plastic_strain() == pytest.approx(m.failure_plastic_strain(), rel=1e-9)
    assert fit.max_relative < 1e-9
    assert fit.n_points == 200


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noisy_bilinear_within_2_percent(seed):
    m = pan_table1()
    e, s = synthetic_curve(m, noise=0.005, seed=seed)
    fit = fit_bilinear(e, s)
    b = fit.bilinear
    for got, want in [
        (b.youngs_modulus, m.youngs_modulus),
        (b.yield_stress, m.yield_stress),
        (b.tangent_modulus, m.tangent_modulus),
        (b.failure_strain, m.failure_strain),
    ]:
        assert _rel(got, want) < 0.02
    assert fit.rms_relative < 0.01
    assert fit.rms_error == pytest.approx(fit.rms_relative * s.max(), rel=1e-2)


@pytest.mark.parametrize("noise", [0.0, 0.005])
def test_piecewise_table_monotone_and_reproduces_curve(noise):
    m = pan_table1()
    e, s = synthetic_curve(m, noise=noise, seed=3)
    pw = fit_piecewise(e, s, n_points=12)
    t = np.array(pw.hardening_table)
    assert t.shape == (12, 2)
    assert t[0, 0] == 0.0 and t[0, 1] == pw.yield_stress
    assert np.all(np.diff(t[:, 0]) > 0) and np.all(np.diff(t[:, 1]) >= 0)
    ee = e[:-1]
    err = np.abs(pw.engineering_stress(ee) - m.engineering_stress(ee)).max() / s.max()
    assert err < 0.02
    assert pw.failure_strain == pytest.approx(0.726)


def test_piecewise_on_curved_hardening():
    # a smooth saturating hardening law, tabulated finely, fitted with 12 points
    E = 10.0
    a = np.linspace(0, 1.0, 400)
    true = ElastoPlastic(
        "sat",
        E,
        yield_stress=0.1,
        hardening_table=np.column_stack([a, 0.1 + 0.2 * (1 - np.exp(-5 * a))]),
        failure_strain=0.9,
    )
    e, s = synthetic_curve(true, n=300)
    pw = fit_piecewise(e, s, n_points=12)
    err = np.abs(pw.engineering_stress(e[:-1]) - s[:-1]).max() / s.max()
    assert err < 0.02
    fit = fit_bilinear(e, s)
    assert fit.piecewise_max_error < fit.max_error


def test_toml_block_parses_back():
    e, s = synthetic_curve(pan_table1(), noise=0.005)
    fit = fit_bilinear(e, s, name="PAN fit")
    for which in ("bilinear", "piecewise"):
        text = fit.to_toml_block(which)
        assert "# GPa" in text
        d = tomllib.loads(text)["material"]
        m = ElastoPlastic.from_dict(d)
        ref = fit.bilinear if which == "bilinear" else fit.piecewise
        assert m == ref
    assert "tangent_modulus" in fit.to_toml_block()
    assert "hardening_table" in fit.to_toml_block("piecewise")
    with pytest.raises(ValueError):
        fit.to_toml_block("spline")
    assert "true" in fit.summary()


def test_plot_fit(tmp_path):
    e, s = synthetic_curve(pan_table1(), noise=0.005)
    fit = fit_bilinear(e, s)
    out = plot_fit(e, s, fit, tmp_path / "fit.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_no_drop_curve_failure_strain_is_last_point():
    m = pan_table1()
    e, s = synthetic_curve(m, drop=False)
    assert fit_bilinear(e, s).bilinear.failure_strain == e[-1]
    e2, s2 = synthetic_curve(m.with_failure(False), max_strain=0.4)
    assert fit_bilinear(e2, s2).bilinear.failure_strain == pytest.approx(0.4)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    E=st.floats(1.0, 200.0),
    eps_y=st.floats(0.005, 0.05),
    ratio=st.floats(0.0, 0.3),
    ef_over_ey=st.floats(3.0, 35.0),
)
def test_random_bilinear_roundtrip(E, eps_y, ratio, ef_over_ey):
    m = ElastoPlastic.bilinear(E, E * eps_y, ratio * E, failure_strain=ef_over_ey * eps_y)
    e, s = synthetic_curve(m, n=200)
    fit = fit_bilinear(e, s)
    b = fit.bilinear
    assert fit.piecewise_max_error < 0.02 * s.max()
    assert _rel(b.youngs_modulus, E) < 1e-3
    assert _rel(b.yield_stress, m.yield_stress) < 1e-3
    assert abs(b.tangent_modulus - m.tangent_modulus) < 1e-3 * E
    assert b.failure_strain == m.failure_strain
    e_chk = np.linspace(0, m.failure_strain, 50)
    assert np.abs(b.engineering_stress(e_chk) - m.engineering_stress(e_chk)).max() < 1e-3 * s.max()


# ---------------------------------------------------------------- reading
@pytest.mark.parametrize(
    "header, kwargs, factor",
    [
        ("strain,stress_MPa", {}, 1e-3),
        ("strain,stress [MPa]", {}, 1e-3),
        ("Strain (-),Stress (GPa)", {}, 1.0),
        ("strain,stress", {"stress_unit": "Pa"}, 1e-9),
    ],
)
def test_read_curve_stress_units(tmp_path, header, kwargs, factor):
    e, s = synthetic_curve(pan_table1(), n=50)
    p = _write(tmp_path / "c.csv", header, e, s / factor)
    e2, s2 = read_curve(p, **kwargs)
    assert np.allclose(e2, e) and np.allclose(s2, s, rtol=1e-12)


@pytest.mark.parametrize("unit, factor", [("mN", 1.0), ("N", 1e3)])
def test_read_curve_force_elongation(tmp_path, unit, factor):
    e, s = synthetic_curve(pan_table1(), n=50)
    D, L0 = 0.6, 1000.0
    force_mN = s * math.pi * D**2 / 4
    p = tmp_path / "f.csv"
    rows = [f"# single fibre test\nelongation_um,force_{unit}"] + [
        f"{float(a * L0)!r},{float(b / factor)!r}" for a, b in zip(e, force_mN, strict=True)
    ]
    p.write_text("\n".join(rows) + "\n")
    e2, s2 = read_curve(p, diameter=D, gauge_length=L0)
    assert np.allclose(e2, e) and np.allclose(s2, s, rtol=1e-12)
    with pytest.raises(CurveError, match="diameter"):
        read_curve(p, gauge_length=L0)
    with pytest.raises(CurveError, match="gauge_length"):
        read_curve(p, diameter=D)


def test_read_curve_semicolon_and_percent(tmp_path):
    e, s = synthetic_curve(pan_table1(), n=30)
    p = tmp_path / "c.csv"
    p.write_text(
        "strain [%];stress [GPa]\n" + "\n".join(f"{100 * a};{b}" for a, b in zip(e, s, strict=True))
    )
    e2, s2 = read_curve(p)
    assert np.allclose(e2, e)


_GOOD = (np.array([0.0, 0.01, 0.02, 0.05, 0.1, 0.2]), np.array([0.0, 0.2, 0.4, 0.45, 0.47, 0.5]))


@pytest.mark.parametrize(
    "header, e, s, kwargs, match",
    [
        ("strain,stress_GPa", _GOOD[0][:4], _GOOD[1][:4], {}, "at least 5"),
        (
            "strain,stress_GPa",
            [0, 0.01, 0.03, 0.02, 0.05, 0.1],
            _GOOD[1],
            {},
            "strictly increasing",
        ),
        (
            "strain,stress_GPa",
            [0, 0.01, 0.01, 0.02, 0.05, 0.1],
            _GOOD[1],
            {},
            "strictly increasing",
        ),
        ("strain,stress_GPa", _GOOD[0], [0, 0.2, -0.1, 0.45, 0.47, 0.5], {}, "negative"),
        ("strain,stress_GPa", [-0.001, 0.01, 0.02, 0.05, 0.1, 0.2], _GOOD[1], {}, "negative"),
        ("strain,stress_GPa", _GOOD[0], [0, 0.2, float("nan"), 0.45, 0.47, 0.5], {}, "NaN"),
        ("strain,stress", *_GOOD, {}, "no unit"),
        ("strain,stress_psi", *_GOOD, {}, "not known"),
        ("strain,stress_MPa", *_GOOD, {"stress_unit": "GPa"}, "conflicts"),
        ("strain,force", *_GOOD, {"diameter": 0.6}, "no unit"),
        ("strain,force_lbf", *_GOOD, {"diameter": 0.6}, "not known"),
        ("strain [furlong],stress_GPa", *_GOOD, {}, "not known"),
        ("eps,stress_GPa", *_GOOD, {}, "no 'strain' or 'elongation'"),
        ("strain,sigma_GPa", *_GOOD, {}, "no 'stress' or 'force'"),
        (
            "strain,stress_GPa",
            [0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3],
            [0, 0.2, 0.4, 0.45, 0.1, 0.47, 0.5],
            {},
            "recovers",
        ),
        (
            "strain,stress_GPa",
            [0, 0.01, 0.02, 0.03, 0.05, 0.1],
            [0, 0.2, 0.4, 0.45, 0.0, 0.0],
            {},
            "before the failure",
        ),
    ],
)
def test_bad_curves_raise_curve_error(tmp_path, header, e, s, kwargs, match):
    p = _write(tmp_path / "bad.csv", header, e, s)
    with pytest.raises(CurveError, match=match):
        read_curve(p, **kwargs)


def test_column_names_are_matched_whole(tmp_path):
    e, s = synthetic_curve(pan_table1(), n=30)
    p = tmp_path / "c.csv"
    p.write_text("strain,strain_energy_nJ,true_strain,stress_GPa,stress_peak_GPa\n" + "".join(
        f"{a!r},1.0,0.5,{b!r},2.0\n" for a, b in zip(e.tolist(), s.tolist(), strict=True)))
    e2, s2 = read_curve(p)
    assert np.array_equal(e2, e) and np.array_equal(s2, s)
    p.write_text("strain,strain [%],stress_GPa\n" + "".join(
        f"{a!r},{100 * a!r},{b!r}\n" for a, b in zip(e.tolist(), s.tolist(), strict=True)))
    with pytest.raises(CurveError, match=r"'strain' and 'strain \[%\]' are both a 'strain'"):
        read_curve(p)


def test_a_runs_curve_csv_is_refused_with_what_is_needed(tmp_path):
    from fibredyn.run_folder import CURVE_COLUMNS

    e, s = synthetic_curve(pan_table1(), n=30)
    p = tmp_path / "curve.csv"
    p.write_text(",".join(CURVE_COLUMNS) + "\n" + "".join(
        ",".join([repr(a), repr(b)] + ["0"] * (len(CURVE_COLUMNS) - 2)) + "\n"
        for a, b in zip(e.tolist(), s.tolist(), strict=True)))
    for kwargs in ({}, {"diameter": 0.6}):
        with pytest.raises(CurveError) as ei:
            read_curve(p, **kwargs)
        msg = str(ei.value)
        assert "network run's curve.csv" in msg and "appears twice" not in msg
        assert "single-fibre" in msg and "--diameter" in msg and "µm" in msg
        assert "\n" not in msg


def test_non_numeric_and_missing_file(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("strain,stress_GPa\n0,0\n0.01,abc\n0.02,0.4\n0.03,0.45\n0.04,0.46\n")
    with pytest.raises(CurveError, match="line 3.*not a number"):
        read_curve(p)
    with pytest.raises(CurveError, match="cannot read"):
        read_curve(tmp_path / "nope.csv")
    (tmp_path / "e.csv").write_text("# only a comment\n")
    with pytest.raises(CurveError, match="empty"):
        read_curve(tmp_path / "e.csv")
    assert issubclass(CurveError, ValueError)


def test_check_curve_failure_drop():
    e, s = synthetic_curve(pan_table1(), n=40)
    e = np.append(e, [e[-1] + 0.01, e[-1] + 0.02])
    s = np.append(s, [0.01, 0.0])
    _, _, n_pre = check_curve(e, s)
    assert n_pre == 40
    with pytest.raises(CurveError, match="strain has"):
        check_curve([0, 1, 2, 3, 4], [0, 1, 2, 3])
    with pytest.raises(CurveError):
        fit_bilinear(_GOOD[0][:4], _GOOD[1][:4])
