"""The verification suite (fibredyn.verify): every case as a test, and its CLI.

The whole suite takes ~10 s on one core (after the first Numba compilation), so no
case is marked slow; cases that share one simulation (free vibration, tension,
plastic bending, the bent state) run it once per session through verify's cache.
"""

from __future__ import annotations

import json
import math

import pytest

from fibredyn import verify


@pytest.fixture(scope="module", autouse=True)
def _fresh_cache():
    verify.clear_cache()
    yield
    verify.clear_cache()


#: the unit of each solver case's reference and computed value (what it really computes)
SOLVER_UNITS = {
    "axial_wave_speed": "m/s", "axial_wave_front": "m/s", "cantilever_frequency": "MHz",
    "elastica_1": "1", "elastica_3": "1", "elastica_10": "1",
    "elastica_deposition_damping": "1", "circle_rollup": "1", "tension_curve": "GPa",
    "tension_break": "1", "plastic_bending_curve": "mN·µm", "plastic_bending_yield": "mN·µm",
    "plastic_bending_plastic": "mN·µm", "energy_balance": "1", "energy_conservation": "1",
    "objectivity_static": "1", "objectivity_spin": "1", "torsion": "rad", "axial_patch": "1",
}


@pytest.mark.parametrize("name", verify.CASE_NAMES)
def test_case(name):
    r = verify.run_case(name)
    assert r.name == name
    assert r.unit == SOLVER_UNITS[name], r.note
    assert r.tolerance == verify.TOLERANCES[name]
    assert math.isfinite(r.rel_error), r.note
    assert r.passed, (f"{name}: computed {r.computed:.6g} vs reference {r.reference:.6g}, "
                      f"rel. error {r.rel_error:.3e} > tol {r.tolerance:.1e}; {r.note}")


def test_quick_mode_passes_too():
    results = verify.run_all(quick=True, names=["cantilever_frequency", "elastica_1",
                                                "tension_break", "objectivity_spin"])
    assert all(r.passed for r in results), verify.format_table(results, notes=True)


def test_required_tolerances():
    """The tolerances are requirements of the issue: guard them against loosening."""
    required = {"axial_wave_speed": 0.02, "cantilever_frequency": 0.02, "elastica_1": 0.015,
                "elastica_3": 0.015, "elastica_10": 0.015, "circle_rollup": 0.01,
                "tension_curve": 0.01, "tension_break": 0.01, "plastic_bending_curve": 0.03,
                "plastic_bending_yield": 0.03, "plastic_bending_plastic": 0.03,
                "energy_balance": 0.01, "energy_conservation": 0.01,
                "objectivity_static": 1e-9}
    assert set(verify.TOLERANCES) == set(verify.CASE_NAMES)
    for name, tol in required.items():
        assert verify.TOLERANCES[name] <= tol, name


def test_every_case_states_the_unit_of_its_values():
    """Each ``result(...)`` of the case modules names the unit of its reference and
    computed value (the contact cases run in other test files; this reads their code)."""
    import ast
    import inspect

    from fibredyn.verify import adhesion, beams, bonds, contact, friction, plasticity

    for mod in (adhesion, beams, bonds, contact, friction, plasticity):
        calls = [n for n in ast.walk(ast.parse(inspect.getsource(mod)))
                 if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
                 and n.func.id == "result"]
        assert calls, mod.__name__
        for c in calls:
            unit = [k.value for k in c.keywords if k.arg == "unit"]
            assert unit, f"{mod.__name__}:{c.lineno}: result() without a unit"
            if isinstance(unit[0], ast.Constant):
                assert isinstance(unit[0].value, str) and unit[0].value.strip()


def test_result_requires_a_unit():
    from fibredyn.verify.harness import result

    r = result("x", 2.0, 2.01, 0.01, unit="mN")
    assert r.unit == "mN" and r.passed
    with pytest.raises(TypeError):
        result("x", 2.0, 2.01, 0.01)  # type: ignore[call-arg]
    with pytest.raises(ValueError, match=r"unit = ''; allowed"):
        result("x", 2.0, 2.01, 0.01, unit="")


def test_format_table_and_main(capsys, tmp_path, monkeypatch):
    rs = [verify.CaseResult("a", 1.0, 1.01, 0.01, 0.02, True, "note a", unit="m/s"),
          verify.CaseResult("b", 0.0, 0.5, 0.5, 0.01, False, "note b", unit="mN")]
    text = verify.format_table(rs, notes=True)
    head = text.splitlines()[0]
    for col in ("case", "reference", "computed", "unit", "rel. error", "tol", "pass/fail"):
        assert col in head
    assert "FAIL" in text and "pass" in text and "note b" in text and "1/2 passed" in text
    row_a = next(ln for ln in text.splitlines() if ln.startswith("a "))
    assert row_a.split()[1:4] == ["1", "1.01", "m/s"]
    # a result made without a unit (an old pickle, a case that raised) shows "-"
    assert verify.format_table([verify.CaseResult("c", 1.0, 1.0, 0.0, 0.1, True)]
                               ).splitlines()[2].split()[3] == "-"

    out = tmp_path / "r.json"
    assert verify.main(["--case", "torsion", "--case", "axial_patch", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "torsion" in printed and "2/2 passed" in printed
    data = json.loads(out.read_text())
    assert [d["name"] for d in data] == ["torsion", "axial_patch"]
    assert [d["unit"] for d in data] == ["rad", "1"]
    row = next(ln for ln in printed.splitlines() if ln.startswith("torsion"))
    assert row.split()[3] == "rad"

    def bad(quick=False):
        return verify.CaseResult("torsion", 1.0, 2.0, 1.0, 0.01, False, "forced failure")

    monkeypatch.setattr(verify, "CASES",
                        [(n, bad if n == "torsion" else f) for n, f in verify.CASES])
    assert verify.main(["--case", "torsion"]) == 1
    assert verify.main(["--case", "nope"]) == 2
    assert verify.main(["--list"]) == 0


def test_exception_in_a_case_becomes_a_failed_result(monkeypatch):
    def boom(quick=False):
        raise RuntimeError("kaboom")

    monkeypatch.setattr(verify, "CASES", [("x", boom)])
    r = verify.run_case("x")
    assert not r.passed and "kaboom" in r.note
    with pytest.raises(KeyError):
        verify.run_case("no-such-case")
