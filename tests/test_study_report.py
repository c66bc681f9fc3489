"""The study report: power-law fits (known exponents recovered from synthetic
tables), derived metrics, readable labels, and the report's files (Fig. 8, Fig. 9
with a measured curve named by the study file, fits.csv, the log–log figure)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fibredyn.study import FIT_METRICS, fit_power_laws, load_study, power_law, run_study
from fibredyn.study.figures import is_integer_values
from fibredyn.study.fits import derived_metrics, initial_stiffness
from fibredyn.study.labels import metric_label, param_label

# ----------------------------------------------------------------------------- power_law


def test_power_law_recovers_a_known_exponent():
    rng = np.random.default_rng(3)
    x = np.repeat([2.0, 4.0, 8.0, 16.0, 32.0], 5)
    y = 2.5 * x ** -1.3 * np.exp(rng.normal(0.0, 0.05, x.size))
    r = power_law(x, y)
    assert r["n_runs"] == 25 and r["n_values"] == 5 and r["n_left_out"] == 0
    assert r["exponent"] == pytest.approx(-1.3, abs=0.05)
    assert r["exponent_ci95_low"] < -1.3 < r["exponent_ci95_high"]
    assert r["prefactor_ci95_low"] < 2.5 < r["prefactor_ci95_high"]
    assert 0.0 < r["exponent_ci95_high"] - r["exponent_ci95_low"] < 0.2
    assert r["r2"] > 0.98 and r["note"] == ""


def test_power_law_exact_data_and_too_few_points():
    x = np.array([1.0, 3.0, 9.0])
    r = power_law(x, 0.7 * x ** 2.0)
    assert r["exponent"] == pytest.approx(2.0, rel=1e-12)
    assert r["prefactor"] == pytest.approx(0.7, rel=1e-12)
    assert r["exponent_ci95_high"] - r["exponent_ci95_low"] == pytest.approx(0.0, abs=1e-9)
    # non-positive values are left out and counted; too few points: NaN and a note
    r = power_law([1.0, 2.0, 4.0, 8.0], [1.0, -1.0, math.nan, 0.0])
    assert r["n_left_out"] == 3 and math.isnan(r["exponent"]) and "not fitted" in r["note"]


def _synthetic_table(exponents: dict[str, float], noise: float = 0.03) -> pd.DataFrame:
    """A results table: n_fibres 2..16, two contact modes, 4 seeds; each metric
    ∝ n^b with its own exponent per mode."""
    rng = np.random.default_rng(7)
    rows = []
    for mode, b in exponents.items():
        for n in (2, 4, 8, 16):
            for seed in range(4):
                row = {"run_id": f"{mode}-{n}-{seed}", "point": f"{mode}{n}", "seed": seed,
                       "network.n_fibres": n, "contact.mode": mode, "test.max_strain": 1.2,
                       "status": "finished"}
                for i, m in enumerate(FIT_METRICS):
                    row[m] = (1.0 + i) * n ** (b + 0.1 * i) * math.exp(rng.normal(0, noise))
                rows.append(row)
    rows.append({**rows[0], "run_id": "failed", "status": "failed",
                 **{m: None for m in FIT_METRICS}})
    df = pd.DataFrame(rows)
    df.attrs["params"] = ["network.n_fibres", "contact.mode", "test.max_strain"]
    return df


def test_fit_power_laws_per_group_of_the_other_parameters():
    table = _synthetic_table({"frictional": 1.5, "bonded": 0.8})
    fits, data = fit_power_laws(table)
    # only n_fibres spans a factor >= 4; contact.mode is not numeric; max_strain constant
    assert set(fits["parameter"]) == {"network.n_fibres"}
    assert len(fits) == 2 * len(FIT_METRICS)
    assert (fits["n_runs"] == 16).all()  # the failed run is not used
    for mode, b in (("frictional", 1.5), ("bonded", 0.8)):
        rows = fits[fits["group"].str.contains(f"contact.mode={mode}")]
        assert len(rows) == len(FIT_METRICS)
        for i, m in enumerate(FIT_METRICS):
            r = rows[rows["metric"] == m].iloc[0]
            true = b + 0.1 * i
            assert r["exponent"] == pytest.approx(true, abs=0.05), (mode, m)
            assert r["exponent_ci95_low"] < true < r["exponent_ci95_high"], (mode, m)
    assert set(data["_fit_group"]) == set(fits["group"])


def test_no_fit_when_the_span_is_below_four():
    table = _synthetic_table({"frictional": 1.0})
    table["network.n_fibres"] = table["network.n_fibres"].map({2: 4, 4: 6, 8: 8, 16: 12})
    fits, _ = fit_power_laws(table)
    assert len(fits) == 0


# ----------------------------------------------------------------------------- derived metrics
def test_initial_stiffness_and_strength():
    eps = np.linspace(0.0, 0.2, 201)
    k = 0.003  # mN/µm
    force = np.where(eps < 0.04, k * eps * 100.0, k * 0.04 * 100.0)
    assert initial_stiffness(eps, force, 100.0, yield_strain=0.04) == pytest.approx(k, rel=1e-12)
    assert initial_stiffness(eps[:2], force[:2], 100.0) is None
    cfg = {"network": {"cell": [100.0, 50.0]}}
    curve = {"strain": eps, "force_mN": force}
    d = derived_metrics(cfg, {"max_force_mN": 0.2, "direction_deg": 0.0,
                              "gauge_length_um": 100.0, "yield_strain": 0.04}, curve)
    assert d["strength_mN_per_um"] == pytest.approx(0.2 / 50.0)  # width across x: Lz
    assert d["initial_stiffness_mN_per_um"] == pytest.approx(k, rel=1e-12)
    d = derived_metrics(cfg, {"max_force_mN": 0.2, "direction_deg": 90.0})
    assert d["strength_mN_per_um"] == pytest.approx(0.2 / 100.0)  # pulled along z: Lx
    assert d["initial_stiffness_mN_per_um"] is None


# ----------------------------------------------------------------------------- labels
def test_readable_labels():
    assert metric_label("max_force_mN") == "max force (mN)"
    assert metric_label("total_failure_strain") == "total failure strain (–)"
    assert metric_label("something_else_nJ") == "something else (nJ)"
    assert param_label("network.n_fibres") == "number of fibres"
    assert param_label("network.diameter") == "fibre diameter (µm)"
    assert "(µm)" in param_label("network.waviness_wavelength")
    assert is_integer_values([2, 4, 8]) and is_integer_values([2.0, 4.0])
    assert not is_integer_values([0.4, 0.6]) and not is_integer_values(["a"])


# ----------------------------------------------------------------------------- the report
def density_run(cfg, out_dir, progress=False):
    """A stand-in for run_case whose stiffness and strength grow as n^1.5 and n^1.0."""
    out = Path(out_dir)
    n = cfg.network.n_fibres
    wob = 1.0 + 0.01 * (cfg.network.seed % 3)
    k = 1e-4 * n ** 1.5 * wob  # mN/µm
    L = float(cfg.network.cell[0])
    s = np.linspace(0.0, 1.2, 241)
    f = np.where(s < 0.04, k * L * s, k * L * 0.04 * (1.0 + 2.0 * (s - 0.04)))
    f = np.where(s > 1.0, 0.0, f)
    fmax = float(f.max())
    pd.DataFrame({"strain": s, "force_mN": f, "breaks": 0}).to_csv(out / "curve.csv", index=False)
    summary = {"max_force_mN": fmax, "strain_at_max_force": float(s[f.argmax()]),
               "yield_strain": 0.04, "total_failure_strain": 1.005, "n_breaks": n,
               "absorbed_energy_nJ": 1.0, "gauge_length_um": L, "direction_deg": 0.0}
    (out / "summary.json").write_text(json.dumps(summary))
    (out / "manifest.json").write_text(json.dumps({"finished": True}))


def test_report_writes_fits_figures_and_fig9(tmp_path):
    exp = tmp_path / "measured.csv"
    s = np.linspace(0.0, 1.5, 50)
    pd.DataFrame({"strain": s, "force_mN": 0.1 * np.sin(np.pi * s / 1.5)}).to_csv(exp, index=False)
    study = tmp_path / "study.toml"
    study.write_text('[study]\nname = "density"\nrealizations = 2\nexperiment = ["measured.csv"]\n'
                     '[study.grid]\n"network.n_fibres" = [2, 4, 8]\n'
                     '[base]\n"network.cell" = [40.0, 40.0]\n')
    st = load_study(study)
    assert st.experiment == [str(exp.resolve())]
    res = run_study(st, tmp_path / "out", workers=1, progress=False, run_fn=density_run)
    assert res.ok
    out = tmp_path / "out"
    names = {p.name for p in res.files}
    assert {"fits.csv", "power_laws_network.n_fibres.png", "curves_p000.png",
            "realization_vs_experiment_p000.png", "compare_p000.png", "comparison.csv",
            "metric_vs_network.n_fibres.png"} <= names
    for name in names:
        assert (out / name).is_file()
    fits = pd.read_csv(out / "fits.csv")
    k = fits[fits["metric"] == "initial_stiffness_mN_per_um"].iloc[0]
    assert k["exponent"] == pytest.approx(1.5, abs=0.02)
    strength = fits[fits["metric"] == "strength_mN_per_um"].iloc[0]
    assert strength["exponent"] == pytest.approx(1.5, abs=0.02)
    results = pd.read_csv(out / "results.csv")
    assert {"initial_stiffness_mN_per_um", "strength_mN_per_um"} <= set(results.columns)
    assert "power laws" in res.report.text()


def test_missing_experiment_file_is_named(tmp_path):
    from fibredyn.errors import ConfigError

    study = tmp_path / "study.toml"
    study.write_text('[study]\nname = "x"\nexperiment = ["nope.csv"]\n')
    with pytest.raises(ConfigError, match="study.experiment = 'nope.csv'"):
        load_study(study)


def test_table_csv_holds_the_exponents_and_intervals(tmp_path):
    """Issue 17 item 5: the exponents of the power laws and their 95 % intervals are
    columns of table.csv too, each point carrying the fit of its group."""
    study = tmp_path / "study.toml"
    study.write_text('[study]\nname = "density"\nrealizations = 2\n'
                     '[study.grid]\n"network.n_fibres" = [2, 4, 8]\n'
                     '[base]\n"network.cell" = [40.0, 40.0]\n')
    res = run_study(load_study(study), tmp_path / "out", workers=1, progress=False,
                    run_fn=density_run)
    assert res.ok
    table = pd.read_csv(tmp_path / "out" / "table.csv")
    fits = pd.read_csv(tmp_path / "out" / "fits.csv")
    assert len(table) == 3
    for m in FIT_METRICS:
        col = f"{m}_exponent_vs_network.n_fibres"
        assert {col, f"{col}_ci95_low", f"{col}_ci95_high"} <= set(table.columns)
        f = fits[fits["metric"] == m].iloc[0]
        for suffix, src in (("", "exponent"), ("_ci95_low", "exponent_ci95_low"),
                            ("_ci95_high", "exponent_ci95_high")):
            vals = table[col + suffix].to_numpy(float)
            ref = float(f[src])
            assert np.allclose(vals, ref, equal_nan=True) or (np.isnan(vals).all()
                                                              and np.isnan(ref))
    k = table["initial_stiffness_mN_per_um_exponent_vs_network.n_fibres"]
    assert k.iloc[0] == pytest.approx(1.5, abs=0.02)
    assert (table["initial_stiffness_mN_per_um_exponent_vs_network.n_fibres_ci95_low"] < 1.5
            ).all()
