"""Measured curves: loading (units, formats, bad files), metrics, Fig. 9 plot, Table 2."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from fibredyn.analysis import total_failure_strain
from fibredyn.errors import ConfigError
from fibredyn.experiment import (
    PAPER_TABLE2,
    Curve,
    ExperimentFileError,
    compare_plot,
    comparison_table,
    experiment_metrics,
    format_comparison,
    load_curve,
    load_curves,
)


def _curve(peak=0.117, fail=1.78, end=2.0, n=201):
    s = np.linspace(0.0, end, n)
    f = np.where(s < fail, peak * np.sin(np.pi * s / fail), 0.0)
    return s, np.maximum(f, 0.0)


@pytest.mark.parametrize("header, factor", [
    ("strain,force_mN", 1.0),
    ("strain,force", 1.0),
    ("strain,force [N]", 1e3),
    ("strain,Force (mN)", 1.0),
    ("Strain,load (uN)", 1e-3),
    ("strain,force/µN", 1e-3),
    ("engineering_strain,force_kN", 1e6),
    ("strain [-],force [mN]", 1.0),
])
def test_units(tmp_path, header, factor):
    p = tmp_path / "c.csv"
    p.write_text(header + "\n0,0\n0.5,2\n1.0,1\n")
    c = load_curve(p)
    np.testing.assert_allclose(c.force_mN, np.array([0, 2, 1]) * factor)
    np.testing.assert_allclose(c.strain, [0, 0.5, 1.0])
    assert c.name == "c" and c.kind == "experiment"


def test_formats(tmp_path):
    p = tmp_path / "semi.csv"
    p.write_text("# exported by the UTM\nstrain [%];force [N];time\n0;0;0\n50;0.0001;1\n"
                 "100;0.00005;2\n")
    c = load_curve(p)
    np.testing.assert_allclose(c.strain, [0, 0.5, 1.0])
    np.testing.assert_allclose(c.force_mN, [0, 0.1, 0.05])
    p = tmp_path / "bom.csv"
    p.write_bytes("\ufeffstrain,force_mN\n0,0\n1,1\n2,0\n".encode())
    assert load_curve(p).force_mN.tolist() == [0, 1, 0]
    p = tmp_path / "tab.txt"
    p.write_text("strain\tforce_mN\n0\t0\n1\t1\n2\t0\n")
    assert load_curve(p, name="exp 1").name == "exp 1"
    # a simulation's curve.csv (more columns) loads too
    p = tmp_path / "curve.csv"
    pd.DataFrame({"strain": [0, 1, 2], "force_mN": [0, 1, 0], "breaks": [0, 0, 1],
                  "kinetic_nJ": [0, 1, 2]}).to_csv(p, index=False)
    assert load_curve(p, kind="simulation").force_mN.tolist() == [0, 1, 0]


@pytest.mark.parametrize("content, needle", [
    (None, "no such file"),
    ("", "empty file"),
    ("time,force\n0,0\n1,1\n2,0\n", "no strain column"),
    ("strain,stress\n0,0\n1,1\n2,0\n", "no force column"),
    ("strain,force_lbf\n0,0\n1,1\n2,0\n", "unknown force unit"),
    ("strain [mm],force\n0,0\n1,1\n2,0\n", "unknown strain unit"),
    ("strain,force_N,force_std\n0,0,0\n1,1,1\n2,0,0\n", None),
    ("strain,force\n0,0\n1,abc\n2,0\n", "data row 2: force = 'abc'"),
    ("strain,force\n0,0\n1,nan\n2,0\n", "data row 2"),
    ("strain,force\n0,0\n1,inf\n2,0\n", "data row 2"),
    ("strain,force\n0,0\n1,1\n", "at least 3"),
    ("strain,force\n0,0\n1,1\n0.5,1\n", "strain decreases"),
    ("strain,force\n0,0\n1,-1\n2,0\n", "never positive"),
    ("strain,force,force_N\n0,0,0\n1,1,1\n2,0,0\n", "several force columns"),
])
def test_bad_files(tmp_path, content, needle):
    p = tmp_path / "bad.csv"
    if content is not None:
        p.write_text(content)
    if needle is None:  # force_std beside a force column is ignored
        assert load_curve(p).force_mN.tolist() == [0, 1000, 0]
        return
    with pytest.raises(ExperimentFileError) as ei:
        load_curve(p)
    assert needle in str(ei.value) and str(p) in str(ei.value)
    assert isinstance(ei.value, ConfigError)


def test_binary_garbage(tmp_path):
    p = tmp_path / "junk.csv"
    p.write_bytes(bytes(range(256)) * 8)
    with pytest.raises(ExperimentFileError):
        load_curve(p)


def test_metrics_match_analysis():
    s, f = _curve()
    m = experiment_metrics(s, f)
    assert m["max_force_mN"] == pytest.approx(0.117, rel=1e-3)
    assert m["total_failure_strain"] == total_failure_strain(s, f)
    assert m["total_failure_strain"] == pytest.approx(1.78, abs=0.02)
    assert m["strain_at_max_force"] == pytest.approx(0.89, abs=0.02)
    # a test stopped right at the failure (no tail) still gets a failure strain
    s2, f2 = _curve(end=1.79, n=180)
    assert total_failure_strain(s2, f2) is None
    assert experiment_metrics(s2, f2)["total_failure_strain"] == pytest.approx(1.78, abs=0.02)
    # never failing
    s3 = np.linspace(0, 1, 50)
    assert experiment_metrics(s3, s3)["total_failure_strain"] is None
    with pytest.raises(ConfigError):
        experiment_metrics([0, 1], [0, 1, 2])


def test_comparison_table_and_text():
    sims = [{"max_force_mN": 0.13, "total_failure_strain": 1.0},
            {"max_force_mN": 0.15, "total_failure_strain": None}]
    s, f = _curve()
    exps = [Curve("exp 1", s, f), {"max_force_mN": 0.12, "total_failure_strain": 1.7}]
    t = comparison_table(sims, exps).set_index("source")
    assert t.loc["numerical", "n"] == 2
    assert t.loc["numerical", "max_force_mN_mean"] == pytest.approx(0.14)
    assert t.loc["numerical", "max_force_mN_std"] == pytest.approx(np.std([0.13, 0.15], ddof=1))
    assert t.loc["numerical", "total_failure_strain_mean"] == 1.0
    assert t.loc["numerical", "total_failure_strain_n"] == 1
    assert math.isnan(t.loc["numerical", "total_failure_strain_std"])
    assert t.loc["experimental", "n"] == 2
    assert t.loc["paper experimental", "max_force_mN_mean"] == PAPER_TABLE2["experimental"][
        "max_force_mN"] == 0.117
    assert t.loc["paper numerical", "total_failure_strain_mean"] == 1.04
    text = format_comparison(comparison_table({"p000": sims}, exps, labels={"p000": "base"}))
    assert "numerical p000 (base)" in text and "1 of 2 failed" in text and "1.78" in text
    assert "paper" not in format_comparison(comparison_table(sims, exps, include_paper=False))


def test_compare_plot(tmp_path):
    s, f = _curve()
    exp_csv = tmp_path / "exp1.csv"
    pd.DataFrame({"strain": s, "force_mN": f}).to_csv(exp_csv, index=False)
    sims = [pd.DataFrame({"strain": s, "force_mN": 1.2 * f}), ("num 2", s, 0.9 * f)]
    out = compare_plot(sims, [exp_csv], tmp_path / "fig9.png", title="Fig. 9")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(load_curves([exp_csv, Curve("x", s, f)])) == 2
    with pytest.raises(ConfigError):
        compare_plot([object()], [], tmp_path / "bad.png")
