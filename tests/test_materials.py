"""Tests for fibredyn.materials (material records and kernel arrays)."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

from fibredyn.materials import ElastoPlastic, material_arrays, pan_table1, true_stress_strain

E, SY, ET, EF = 20.77, 0.46307, 0.18530, 0.726


def test_pan_table1_values():
    m = pan_table1()
    assert (m.youngs_modulus, m.yield_stress, m.tangent_modulus, m.failure_strain) == (
        E,
        SY,
        ET,
        EF,
    )
    assert m.poisson == 0.3
    assert m.density == pytest.approx(1.18e-6, rel=1e-12)
    assert m == ElastoPlastic.pan_table1()
    assert m.shear_modulus == pytest.approx(E / 2.6)


def test_plastic_modulus_and_failure_plastic_strain():
    m = pan_table1()
    H = E * ET / (E - ET)
    assert m.plastic_modulus() == pytest.approx(H, rel=1e-12)
    assert np.allclose(m.plastic_modulus(np.array([0.0, 0.5, 2e3])), H)
    sig_f = SY + ET * (EF - SY / E)
    assert m.failure_plastic_strain() == pytest.approx(EF - sig_f / E, rel=1e-12)
    assert m.failure_plastic_strain() == pytest.approx(0.6974267, abs=1e-6)
    assert m.with_failure(False).failure_plastic_strain() == math.inf
    assert ElastoPlastic.elastic(3.0).plastic_modulus() == math.inf


def test_engineering_stress_bilinear():
    m = pan_table1()
    eps = np.array([0.0, 0.01, SY / E, 0.1, 0.726, 2.0])
    expected = np.where(eps <= SY / E, E * eps, SY + ET * (eps - SY / E))
    assert np.allclose(m.engineering_stress(eps), expected, rtol=1e-12, atol=1e-15)
    assert m.engineering_stress(-0.1) == pytest.approx(-m.engineering_stress(0.1))
    assert isinstance(m.engineering_stress(0.1), float)
    assert m.engineering_stress(np.zeros((2, 3))).shape == (2, 3)
    withf = m.engineering_stress(np.array([0.7, 0.8]), include_failure=True)
    assert withf[0] > 0 and withf[1] == 0.0


def test_yield_table_forms():
    m = pan_table1()
    t = m.yield_table()
    assert t.dtype == np.float64 and t.shape == (2, 2)
    assert t[0].tolist() == [0.0, SY]
    assert t[1, 0] == 1e3
    assert (t[1, 1] - t[0, 1]) / t[1, 0] == pytest.approx(m.plastic_modulus(), rel=1e-12)
    pp = ElastoPlastic("pp", 10.0, yield_stress=0.2)
    assert pp.yield_table().tolist() == [[0.0, 0.2]]
    assert pp.engineering_stress(0.5) == pytest.approx(0.2)
    assert pp.plastic_modulus() == 0.0
    el = ElastoPlastic.elastic(5.0)
    assert el.is_elastic and el.yield_table().tolist() == [[0.0, math.inf]]
    assert el.engineering_stress(0.3) == pytest.approx(1.5)
    with pytest.raises(ValueError, match="n_max"):
        ElastoPlastic(
            "t", 10.0, yield_stress=0.1, hardening_table=[[0, 0.1], [0.1, 0.2], [0.2, 0.3]]
        ).yield_table(2)


def test_table_material_response_and_extrapolation():
    tab = [[0.0, 0.1], [0.1, 0.2], [0.3, 0.2]]
    m = ElastoPlastic("t", 10.0, yield_stress=0.1, hardening_table=tab)
    assert m.hardening_table == ((0.0, 0.1), (0.1, 0.2), (0.3, 0.2))
    # at total strain α + σ/E the stress equals the table's σ
    for a, s in tab:
        assert m.engineering_stress(a + s / 10.0) == pytest.approx(s, rel=1e-12)
    # beyond the last point the last slope (0) continues
    assert m.engineering_stress(5.0) == pytest.approx(0.2)
    rising = ElastoPlastic("r", 10.0, yield_stress=0.1, hardening_table=[[0.0, 0.1], [0.1, 0.2]])
    assert rising.engineering_stress(0.2 + 0.3 / 10.0) == pytest.approx(0.3, rel=1e-12)
    assert rising.plastic_modulus(5.0) == pytest.approx(1.0)
    # bilinear and equivalent table agree everywhere
    b = pan_table1()
    t = ElastoPlastic("t", E, yield_stress=SY, hardening_table=b.yield_table(), failure_strain=EF)
    eps = np.linspace(0, 3, 301)
    assert np.allclose(t.engineering_stress(eps), b.engineering_stress(eps), rtol=1e-12)
    assert t.failure_plastic_strain() == pytest.approx(b.failure_plastic_strain(), rel=1e-12)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(youngs_modulus=0.0), "youngs_modulus"),
        (dict(youngs_modulus=-1.0), "youngs_modulus"),
        (dict(youngs_modulus=math.nan), "youngs_modulus"),
        (dict(poisson=0.5), "poisson"),
        (dict(poisson=-0.1), "poisson"),
        (dict(density=0.0), "density"),
        (dict(yield_stress=0.0), "yield_stress"),
        (dict(yield_stress=-1.0), "yield_stress"),
        (dict(tangent_modulus=E), "tangent_modulus"),
        (dict(tangent_modulus=-0.1), "tangent_modulus"),
        (dict(failure_strain=0.01), "failure_strain"),
        (dict(failure_strain=math.inf), "failure_strain"),
        (dict(name=""), "name"),
    ],
)
def test_validation_names_field(kwargs, field):
    base = pan_table1().to_dict()
    base.update(kwargs)
    with pytest.raises(ValueError, match=field) as exc:
        ElastoPlastic.from_dict(base)
    assert f"material.{field} = " in str(exc.value)  # the field, then its value and rule


@pytest.mark.parametrize(
    "table, why",
    [
        ([[0.1, 0.46307]], "α_0 = 0"),
        ([[0.0, 0.5]], "σ_0"),
        ([[0.0, 0.46307], [0.1, 0.4]], "non-decreasing"),
        ([[0.0, 0.46307], [0.0, 0.5]], "strictly increasing"),
        ([[0.0, 0.46307, 1.0]], "(K, 2)"),
        ([[0.0, 0.46307], [math.nan, 0.5]], "finite"),
    ],
)
def test_table_validation(table, why):
    with pytest.raises(ValueError, match="hardening_table") as exc:
        ElastoPlastic("t", E, yield_stress=SY, hardening_table=table)
    assert why in str(exc.value)


def test_hardening_conflicts_and_elastic_rules():
    with pytest.raises(ValueError, match="both"):
        ElastoPlastic("t", E, yield_stress=SY, tangent_modulus=ET, hardening_table=[[0.0, SY]])
    with pytest.raises(ValueError, match="tangent_modulus"):
        ElastoPlastic("t", E, tangent_modulus=ET)
    with pytest.raises(ValueError, match="failure_strain"):
        ElastoPlastic("t", E, failure_strain=0.5)


def test_dict_roundtrip_json_and_toml():
    for m in (
        pan_table1(),
        pan_table1().with_failure(False),
        ElastoPlastic.elastic(3.0, name="el"),
        ElastoPlastic(
            "t", 10.0, yield_stress=0.1, hardening_table=[[0, 0.1], [0.2, 0.3]], failure_strain=0.5
        ),
    ):
        d = m.to_dict()
        assert ElastoPlastic.from_dict(json.loads(json.dumps(d))) == m
        toml_text = "[material]\n" + "\n".join(f"{k} = {json.dumps(v)}" for k, v in d.items())
        assert ElastoPlastic.from_dict(tomllib.loads(toml_text)["material"]) == m
    with pytest.raises(ValueError, match="not known"):
        ElastoPlastic.from_dict({"name": "x", "youngs_modulus": 1.0, "colour": "red"})


def test_with_failure():
    m = pan_table1()
    assert m.with_failure(False).failure_strain is None
    assert m.with_failure(None).failure_strain is None
    assert m.with_failure(True) is m
    assert m.with_failure(0.5).failure_strain == 0.5
    with pytest.raises(ValueError):
        m.with_failure(False).with_failure(True)


def test_material_arrays():
    mats = [
        pan_table1(),
        ElastoPlastic.elastic(3.0, poisson=0.25, density=2e-6),
        ElastoPlastic(
            "t", 10.0, yield_stress=0.1, hardening_table=[[0, 0.1], [0.1, 0.2], [0.3, 0.25]]
        ),
    ]
    props, table, n = material_arrays(mats)
    assert props.shape == (3, 5) and props.dtype == np.float64
    assert table.shape == (3, 3, 2) and table.dtype == np.float64
    assert n.dtype == np.int64 and n.tolist() == [2, 1, 3]
    assert props[0].tolist() == pytest.approx(
        [E, 0.3, 1.18e-6, E / 2.6, pan_table1().failure_plastic_strain()]
    )
    assert props[1, 3] == pytest.approx(3.0 / 2.5) and props[1, 4] == math.inf
    assert table[1, 0, 1] == math.inf
    assert np.array_equal(table[0, 2], table[0, 1])  # padding repeats the last point
    with pytest.raises(ValueError):
        material_arrays([])


def test_true_stress_strain():
    et, st = true_stress_strain([0.0, 0.726], [0.0, 0.5])
    assert et[1] == pytest.approx(math.log(1.726))
    assert st[1] == pytest.approx(0.5 * 1.726)
