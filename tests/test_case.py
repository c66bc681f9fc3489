"""run_case end to end on the smoke case: outputs, manifest, failures, resume, atomic writes."""

from __future__ import annotations

import json
import shutil
import warnings

import numpy as np
import pandas as pd
import pytest

from fibredyn import case as case_mod
from fibredyn.config import CaseConfig, apply_overrides
from fibredyn.errors import ConfigError, InstabilityError
from fibredyn.run_folder import summary_record

SUMMARY_KEYS = ("max_force_mN", "strain_at_max_force", "yield_strain", "total_failure_strain",
                "n_breaks", "absorbed_energy_nJ", "max_kinetic_to_internal_energy",
                "n_fibres", "n_contacts", "quasi_static_warning")


@pytest.fixture(scope="module", autouse=True)
def _one_thread():
    """Tiny models run faster on one thread (and do not fight other processes)."""
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(old)


@pytest.fixture(scope="module")
def smoke(smoke_run):
    """``(CaseResult, run folder)`` of the smoke case (tests/conftest.py, shared with
    test_regression.py): a test that changes the folder works on a copy."""
    return smoke_run


def test_summary_and_curve(smoke):
    res, out = smoke
    for k in SUMMARY_KEYS:
        assert k in res.summary, k
    s = json.loads((out / "summary.json").read_text())
    assert set(SUMMARY_KEYS) <= set(s)
    assert s["n_fibres"] == 4
    assert s["quasi_static_warning"] == (s["max_kinetic_to_internal_energy"] > case_mod.QUASI_STATIC_LIMIT)
    assert s["max_force_mN"] > 0
    curve = res.curve
    assert isinstance(curve, pd.DataFrame)
    assert list(curve.columns[:len(case_mod.CURVE_COLUMNS)]) == list(case_mod.CURVE_COLUMNS)
    eps = curve["strain"].to_numpy()
    assert eps[0] == 0.0 and np.all(np.diff(eps) > 0)
    assert eps[-1] == pytest.approx(CaseConfig.smoke().test.max_strain, rel=0.05)
    assert np.all(np.diff(curve["breaks"].to_numpy()) >= 0)
    on_disk = pd.read_csv(out / "curve.csv")
    assert list(on_disk.columns) == list(curve.columns)
    np.testing.assert_allclose(on_disk["force_mN"], curve["force_mN"], rtol=1e-12)
    assert list(res.breaks.columns[:7]) == list(case_mod.BREAK_COLUMNS)
    assert list(pd.read_csv(out / "breaks.csv").columns[:7]) == list(case_mod.BREAK_COLUMNS)
    assert res.deposited.n_points == res.network.n_points
    assert not np.array_equal(res.deposited.points, res.network.points)


def test_manifest_and_files(smoke):
    res, out = smoke
    m = json.loads((out / "manifest.json").read_text())
    assert m["finished"] is True and m["status"] == "finished" and m["error"] is None
    assert m["fibredyn_version"] and m["seed"] == 1
    for k in ("platform", "cpu_count", "python", "numpy", "numba"):
        assert k in m["machine"]
    for stage in ("generate", "deposit", "test", "analysis", "outputs"):
        assert m["stages"][stage]["done"] and m["timings_s"][stage] >= 0
    assert m["started"] <= m["ended"]
    for name in ("config.toml", "manifest.json", "network_initial.npz", "network.npz",
                 "network.vtu", "network.k", "network.json", "network_views_initial.png",
                 "network_views_deposited.png", "curve.csv", "breaks.csv", "summary.json",
                 "force_strain.png", "snapshots.png", "orientation.png", "energies.png",
                 "fields.pvd", "fields_0000.vtu"):
        assert (out / name).is_file(), name
        assert name in m["files"], name
    assert all(p.is_file() for p in res.paths.values())
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporaries
    n_frames = CaseConfig.smoke().output.vtk_frames
    assert len(list(out.glob("fields_*.vtu"))) == n_frames
    assert (out / "fields.pvd").read_text().count("<DataSet") == n_frames
    stats = json.loads((out / "network.json").read_text())
    assert stats["n_fibres"] == 4 and "n_contacts" in stats
    if res.summary["quasi_static_warning"]:
        assert any("quasi-static" in w for w in m["warnings"])


def test_vtk_frame_fields(smoke):
    import meshio

    _, out = smoke
    mesh = meshio.read(out / "fields_0001.vtu")
    for name in ("axial_stress_GPa", "axial_force_mN", "plastic_strain", "broken"):
        assert name in mesh.cell_data, name
    assert "displacement_um" in mesh.point_data


def test_resume_finished_run_loads_it(smoke):
    res, out = smoke
    again = case_mod.run_case(CaseConfig.smoke(), out, resume=True)
    pd.testing.assert_frame_equal(again.curve, res.curve, check_dtype=False)
    assert again.summary["max_force_mN"] == res.summary["max_force_mN"]


def test_resume_refuses_another_network(smoke, tmp_path):
    _, out = smoke
    d = tmp_path / "copy"
    shutil.copytree(out, d)
    other = apply_overrides(CaseConfig.smoke(), {"network.seed": 2})
    with pytest.raises(ConfigError, match="network.seed"):
        case_mod.run_case(other, d, resume=True)


def _interrupted_copy(out, d):
    """A copy of the finished run ``out`` at ``d`` as if it had been interrupted in
    its test (the manifest not finished; the deposition done)."""
    shutil.copytree(out, d)
    m = json.loads((d / "manifest.json").read_text())
    m.update(finished=False, status="interrupted")
    (d / "manifest.json").write_text(json.dumps(m))


def test_resume_refuses_to_replace_a_finished_run(smoke, tmp_path):
    """A finished run resumed with another [test] would rerun its test and replace the
    results: refused, naming the key, and the folder is left as it was."""
    _, out = smoke
    d = tmp_path / "finished"
    shutil.copytree(out, d)
    before = {p.name: p.read_bytes() for p in d.iterdir() if p.is_file()}
    cfg = apply_overrides(CaseConfig.smoke(), {"test.max_strain": 0.2})
    with pytest.raises(ConfigError, match=r"finished run.*test\.max_strain.*new output folder"):
        case_mod.run_case(cfg, d, resume=True)
    assert {p.name: p.read_bytes() for p in d.iterdir() if p.is_file()} == before


def _fake_test(exc_factory, n_rows=5):
    """A tensile_test stand-in: a few curve rows through on_output, then an exception."""
    def fake(network, materials, options, progress=False, keep_simulation=False,
             on_output=None, **checkpoint_kw):
        class _S:
            class state:
                t = 0.0
            breaks = [{"time": 0.15, "step": 3, "fibre": 1, "element": 7, "x": 1.0,
                       "y": 0.3, "z": 2.0}]
        for k in range(n_rows):
            _S.state.t = 0.1 * k
            row = {c: float(k) for c in case_mod.CURVE_COLUMNS}
            row.update(strain=0.01 * k, time_us=0.1 * k, breaks=int(k > 2))
            on_output(_S, row)
        raise exc_factory(_S)
    return fake


def test_instability_keeps_curve_so_far_and_deposition_is_reused(smoke, tmp_path, monkeypatch):
    _, out = smoke
    d = tmp_path / "unstable"
    _interrupted_copy(out, d)
    cfg = apply_overrides(CaseConfig.smoke(), {"test.max_strain": 0.2})  # test differs only

    def boom(sim):
        e = InstabilityError("run went unstable at step 3", {"step": 3, "what": "boom"})
        e.result = sim
        return e

    import fibredyn.procedures.deposit as dep_mod
    import fibredyn.procedures.tensile as ten_mod

    monkeypatch.setattr(ten_mod, "tensile_test", _fake_test(boom))
    monkeypatch.setattr(dep_mod, "deposit", lambda *a, **k: pytest.fail("deposit rerun"))
    with pytest.raises(InstabilityError) as ei:
        case_mod.run_case(cfg, d, resume=True)
    m = json.loads((d / "manifest.json").read_text())
    assert m["finished"] is False and m["status"] == "failed"
    assert "unstable" in m["error"] and m["diagnosis"]["step"] == 3
    assert m["stages"]["deposit"]["reused"] is True
    curve = pd.read_csv(d / "curve.csv")
    assert len(curve) == 5 and curve["strain"].iloc[-1] == pytest.approx(0.04)
    br = pd.read_csv(d / "breaks.csv")
    assert len(br) == 1 and br["strain"].iloc[0] == pytest.approx(0.015)
    assert "curve" in ei.value.paths


def test_interrupt_is_recorded(smoke, tmp_path, monkeypatch):
    _, out = smoke
    d = tmp_path / "interrupted"
    _interrupted_copy(out, d)
    import fibredyn.procedures.tensile as ten_mod

    monkeypatch.setattr(ten_mod, "tensile_test", _fake_test(lambda s: KeyboardInterrupt()))
    cfg = apply_overrides(CaseConfig.smoke(), {"output.checkpoint_every_us": 0.15})
    with pytest.raises(KeyboardInterrupt):
        case_mod.run_case(cfg, d, resume=True)
    m = json.loads((d / "manifest.json").read_text())
    assert m["finished"] is False and m["status"] == "interrupted"
    assert len(pd.read_csv(d / "curve.csv")) == 5


def test_killed_run_resumes_to_the_same_curve(smoke, tmp_path, monkeypatch):
    """Kill the test part-way (after a checkpoint), resume, compare with the uninterrupted run."""
    ref, _ = smoke
    cfg = CaseConfig.smoke()
    every = cfg.output.checkpoint_every_us
    t_total = float(ref.curve["time_us"].iloc[-1])
    assert every is not None and every < 0.6 * t_total
    import fibredyn.procedures.tensile as ten_mod

    real = ten_mod.tensile_test

    def killed(*a, on_output=None, **k):
        def oo(sim, row):
            on_output(sim, row)
            if sim.state.t > 0.6 * t_total:
                raise KeyboardInterrupt
        return real(*a, on_output=oo, **k)

    d = tmp_path / "killed"
    monkeypatch.setattr(ten_mod, "tensile_test", killed)
    with warnings.catch_warnings(), pytest.raises(KeyboardInterrupt):
        warnings.simplefilter("ignore")
        case_mod.run_case(cfg, d)
    assert (d / case_mod.CHECKPOINT_NAME).is_file()
    m = json.loads((d / "manifest.json").read_text())
    assert m["status"] == "interrupted" and m["finished"] is False
    n_partial = len(pd.read_csv(d / "curve.csv"))
    assert 0 < n_partial < len(ref.curve)
    monkeypatch.setattr(ten_mod, "tensile_test", real)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = case_mod.run_case(cfg, d, resume=True)
    m = json.loads((d / "manifest.json").read_text())
    assert m["finished"] is True and m["resumed"]["test_from_checkpoint_us"] > 0
    assert not (d / case_mod.CHECKPOINT_NAME).exists()
    for k in ("strain", "force_mN", "breaks", "kinetic_nJ", "hermans_x"):
        np.testing.assert_allclose(res.curve[k], ref.curve[k], rtol=1e-9, atol=1e-12)
    assert res.summary["max_force_mN"] == pytest.approx(ref.summary["max_force_mN"], rel=1e-9)


def test_run_without_output_folder(monkeypatch):
    """out_dir=None computes only (here up to a fake test that fails at once)."""
    import fibredyn.procedures.tensile as ten_mod

    monkeypatch.setattr(ten_mod, "tensile_test",
                        _fake_test(lambda s: ValueError("no fibre end"), n_rows=0))
    with pytest.raises(ValueError, match="no fibre end"):
        case_mod.run_case(CaseConfig.smoke(), None)


def test_write_atomic_leaves_nothing_on_error(tmp_path):
    p = tmp_path / "data.csv"

    def bad(fh):
        fh.write("strain,force_mN\n0,0\n")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        case_mod.write_atomic(p, bad)
    assert list(tmp_path.iterdir()) == []
    case_mod.write_atomic(p, lambda fh: fh.write("old\n"))
    with pytest.raises(RuntimeError):
        case_mod.write_atomic(p, bad)
    assert p.read_text() == "old\n"
    assert list(tmp_path.iterdir()) == [p]


def test_write_json_sanitises(tmp_path):
    p = case_mod.write_json(tmp_path / "x.json", {"a": np.float64(np.nan), "b": np.int64(3),
                                                  "c": np.arange(2), "d": np.bool_(True)})
    assert json.loads(p.read_text()) == {"a": None, "b": 3, "c": [0, 1], "d": True}


# ----------------------------------------------------------------------------- file names
ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def _documented_names() -> set[str]:
    """Every `name` in the tables of docs/outputs.md."""
    import re

    text = (ROOT / "docs" / "outputs.md").read_text(encoding="utf-8")
    return set(re.findall(r"^\| `([^`]+)`", text, flags=re.M))


def test_output_names_carry_units_and_are_documented(smoke):
    res, out = smoke
    net = json.loads((out / "network.json").read_text())
    for k in ("basis_weight_g_per_m2", "length_density_um_per_um2", "diameter_mean_um",
              "thickness_um", "material_density_kg_per_m3", "n_fibre_pairs_in_contact"):
        assert k in net, k
    for old in ("basis_weight", "length_density", "fibre_density", "thickness",
                "n_contact_pairs"):
        assert old not in net, old
    # the material density, in kg/m³ (the config holds µg/µm³)
    assert net["material_density_kg_per_m3"] == pytest.approx(
        CaseConfig.smoke().material.density * 1e9, rel=1e-12)
    assert res.stats == net
    summary = json.loads((out / "summary.json").read_text())
    for internal in ("n_steps", "n_contact_pairs", "n_contacts_deposited",
                     "contact_list_builds", "contact_list_partial_updates"):
        assert internal not in summary, internal
    assert summary["n_contacts"] == net["n_contacts"]  # one name, one value
    m = json.loads((out / "manifest.json").read_text())
    counters = m["counters"]
    assert counters["n_steps"] > 0 and counters["deposition_n_steps"] > 0
    assert "n_active_contact_pairs_at_start" in counters
    assert res.counters == counters
    curve_cols = list(pd.read_csv(out / "curve.csv").columns)
    breaks_cols = list(pd.read_csv(out / "breaks.csv").columns)
    assert {"x_um", "y_um", "z_um", "time_us"} <= set(breaks_cols)
    documented = _documented_names()

    def flat(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict):
                yield from flat(v, f"{prefix}{k}.")
            else:
                yield prefix + k

    names = set(flat(net)) | set(summary) | set(counters) | set(curve_cols) | set(breaks_cols)
    missing = sorted(n for n in names if n not in documented)
    assert not missing, f"not in docs/outputs.md: {missing}"


def test_files_of_earlier_versions_are_read_with_current_names(tmp_path):
    (tmp_path / "curve.csv").write_text("strain,force_mN,breaks,hermans,n_contacts\n"
                                        "0,0,0,0.1,3\n0.1,0.2,1,0.2,4\n")
    (tmp_path / "breaks.csv").write_text("strain,time_us,fibre,element,x,y,z\n"
                                         "0.1,2.0,1,7,1.5,0.5,2.5\n")
    c = case_mod.read_curve(tmp_path / "curve.csv")
    assert list(c.columns) == ["strain", "force_mN", "breaks", "hermans_x",
                               "n_active_contact_pairs"]
    b = case_mod.read_breaks(tmp_path / "breaks.csv")
    assert list(b.columns) == list(case_mod.BREAK_COLUMNS)
    assert b["x_um"].iloc[0] == 1.5
    summary, counters = summary_record(
        {"max_force_mN": 0.1, "n_contacts": 3, "n_contacts_deposited": 3, "n_contact_pairs": 5,
         "n_steps": 10})
    assert summary == {"max_force_mN": 0.1, "n_contacts": 3}
    assert counters == {"n_active_contact_pairs_at_start": 5, "n_steps": 10}


def test_curve_is_flushed_while_the_test_runs(smoke, tmp_path, monkeypatch):
    """Without checkpoints, curve.csv is still rewritten every CURVE_FLUSH_WALL_S."""
    _, out = smoke
    d = tmp_path / "watch"
    shutil.copytree(out, d)
    (d / "curve.csv").unlink()
    import fibredyn.procedures.tensile as ten_mod

    seen = []

    def fake(*a, on_output=None, **k):
        inner = _fake_test(lambda s: KeyboardInterrupt(), n_rows=4)

        def oo(sim, row):
            on_output(sim, row)
            seen.append(len(pd.read_csv(d / "curve.csv")) if (d / "curve.csv").is_file()
                        else 0)
        return inner(*a, on_output=oo, **k)

    monkeypatch.setattr(ten_mod, "tensile_test", fake)
    monkeypatch.setattr(case_mod, "CURVE_FLUSH_WALL_S", 0.0)
    cfg = apply_overrides(CaseConfig.smoke(), {"output.checkpoint_every_us": None,
                                               "test.max_strain": 0.2})
    with pytest.raises(KeyboardInterrupt):
        case_mod.run_case(cfg, d, resume=True)
    assert seen == [1, 2, 3, 4]


# ----------------------------------------------------------------------------- fibredyn plot
PICTURES = ("force_strain.png", "orientation.png", "energies.png", "snapshots.png",
            "paper_figure.png",
            "network_views_initial.png", "network_views_deposited.png")


def test_replot_a_finished_run(smoke, tmp_path):
    _, out = smoke
    d = tmp_path / "done"
    shutil.copytree(out, d)
    for name in PICTURES:
        (d / name).unlink()
    paths, notes = case_mod.replot_run(d)
    assert sorted(p.name for p in paths.values()) == sorted(PICTURES)
    for name in PICTURES:
        assert (d / name).stat().st_size > 5000, name
    assert not any("partial" in n or "running" in n for n in notes)


def test_replot_a_running_run_from_a_partial_curve(smoke, tmp_path):
    _, out = smoke
    d = tmp_path / "running"
    shutil.copytree(out, d)
    for name in PICTURES + ("summary.json", "breaks.csv"):
        (d / name).unlink()
    lines = (d / "curve.csv").read_text().splitlines()
    keep = len(lines) // 2
    # a copy taken while the file was written: cut in the middle of a line
    (d / "curve.csv").write_text("\n".join(lines[:keep]) + "\n" + lines[keep][:7])
    m = json.loads((d / "manifest.json").read_text())
    m.update(finished=False, status="running")
    (d / "manifest.json").write_text(json.dumps(m))
    curve = case_mod.read_curve(d / "curve.csv")
    assert len(curve) == keep - 1 and curve.notna().all().all()
    paths, notes = case_mod.replot_run(d)
    assert {"force_strain.png", "orientation.png", "energies.png"} <= \
        {p.name for p in paths.values()}
    assert any("running" in n and f"{keep - 1} curve points" in n for n in notes), notes


def test_break_strains_from_the_cumulative_count():
    curve = pd.DataFrame({"strain": [0.0, 0.1, 0.2, 0.3], "breaks": [0, 1, 1, 3]})
    assert case_mod._breaks_from_curve(curve)["strain"].tolist() == [0.1, 0.3, 0.3]


def test_replot_needs_a_run_folder(tmp_path):
    with pytest.raises(ConfigError, match="not the folder of a fibredyn run"):
        case_mod.replot_run(tmp_path)
    with pytest.raises(ConfigError, match="does not exist"):
        case_mod.replot_run(tmp_path / "nope")


def test_a_mat_not_at_rest_after_its_final_settle_is_warned_about(tmp_path):
    """A final settle too short for the rest test (a tenth of settle_time at least):
    the manifest keeps the deposition's diagnosis among its warnings."""
    cfg = apply_overrides(CaseConfig.smoke(), {"deposition.final_settle_time": 0.01,
                                               "output.plots": False})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        case_mod.generate_case(cfg, tmp_path / "g")
    assert any("did not come to rest" in str(w.message) for w in caught)
    m = json.loads((tmp_path / "g" / "manifest.json").read_text())
    assert any("did not come to rest" in w and "fibre" in w for w in m["warnings"])
