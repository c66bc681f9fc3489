"""Studies: study files, parallel/Dask execution, resume, failures, tables, plots.

Most tests use fake run functions (tests/study_fakes.py: module level and light, so
spawned workers import them quickly) that write what run_case writes; one test runs a
real tiny study (slow).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ctrl_c import default_sigint, interrupt, wait_for
from fibredyn.config import CaseConfig
from fibredyn.errors import ConfigError, FibredynError
from fibredyn.study import (
    SEED_FIELD,
    Study,
    aggregate,
    collect,
    load_study,
    mean_curve,
    report,
    report_main,
    run_study,
    sweep_main,
)
from study_fakes import (
    always_dying_run,
    dying_run,
    failing_run,
    fake_run,
    flaky_run,
    warning_run,
)

ROOT = Path(__file__).resolve().parents[1]
METRICS = ["max_force_mN", "total_failure_strain", "strain_at_max_force", "yield_strain",
           "n_breaks", "absorbed_energy_nJ"]


# ----------------------------------------------------------------------------- fakes
# the stand-ins for run_case are in study_fakes.py (light, for spawned workers)
def _calls(out: Path) -> list[str]:
    p = out / "calls.log"
    return p.read_text().split() if p.exists() else []


def _study(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


GRID_STUDY = """
[study]
name = "grid"
realizations = 3
[study.grid]
network.diameter = [0.4, 0.6]
"""


def _metrics(table: pd.DataFrame) -> pd.DataFrame:
    return table.set_index("run_id")[["seed", "network.diameter", "status", *METRICS]]


# ----------------------------------------------------------------------------- study files
def test_study_file_grid_points_and_base(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text('[network]\nn_fibres = 8\nseed = 10\n')
    p = _study(tmp_path, """
[study]
name = "s"
base = "case.toml"
realizations = 2
[study.grid]
"contact.mode" = ["frictional", "bonded"]
"network.orientation" = ["isotropic", {dist = "von_mises", angle_deg = 0, kappa = 2}]
[[study.points]]
network.diameter = 0.4
[[study.points]]
"network.diameter" = {dist = "lognormal", mean = 0.6, std = 0.1}
[base.test]
max_strain = 1.4
""")
    st = load_study(p)
    runs = st.runs()
    assert len(st.points) == 2 * 4 and len(runs) == 16
    assert st.param_keys == ["network.diameter", "contact.mode", "network.orientation"]
    assert [r.run_id for r in runs[:3]] == ["p000_s000", "p000_s001", "p001_s000"]
    assert st.seeds == [10, 11]  # base seed + 0, 1
    r = runs[-1]
    assert r.config.network.n_fibres == 8 and r.config.test.max_strain == 1.4
    assert r.config.network.seed == 11
    assert r.config.contact.mode == "bonded"
    assert r.config.network.orientation.kappa == 2
    assert r.config.network.diameter.mean == 0.6
    assert SEED_FIELD not in r.overrides


def test_realizations_only_and_explicit_seeds(tmp_path):
    st = load_study(_study(tmp_path, '[study]\nname = "r"\nseeds = [7, 3, 11]\n'))
    assert [r.seed for r in st.runs()] == [7, 3, 11]
    assert [r.run_id for r in st.runs()] == ["p000_s000", "p000_s001", "p000_s002"]
    assert st.param_keys == []
    # the first seed from [base]
    st = load_study(_study(tmp_path, '[study]\nname = "b"\nrealizations = 2\n'
                                     '[base]\n"network.seed" = 100\n', "b.toml"))
    assert st.seeds == [100, 101]
    # a bare study: one run of the defaults
    st = load_study(_study(tmp_path, '[study]\nname = "one"\n', "one.toml"))
    assert len(st.runs()) == 1
    assert st.runs()[0].config == CaseConfig()


def test_example_paper_study():
    st = load_study(ROOT / "examples" / "paper_realizations.toml")
    runs = st.runs()
    assert len(runs) == 5 and [r.seed for r in runs] == [0, 1, 2, 3, 4]
    for r in runs:  # the defaults (paper case 2) but for the seed
        assert r.config.model_copy(update={"network": r.config.network.model_copy(
            update={"seed": 0})}) == CaseConfig()
    assert runs[0].config.test.failure is True


@pytest.mark.parametrize("path", sorted((ROOT / "examples").glob("*.toml")), ids=lambda p: p.name)
def test_every_example_file_loads(path):
    """Every example TOML is a valid case file or a study whose runs all validate (a
    key renamed in the schema must not leave an example behind)."""
    import tomllib

    data = tomllib.loads(path.read_text())
    if "study" in data:
        runs = load_study(path).runs()
        assert runs and all(isinstance(r.config, CaseConfig) for r in runs)
    else:
        from fibredyn.config import load_config

        assert isinstance(load_config(path), CaseConfig)


@pytest.mark.parametrize("text, needle", [
    ('[study]\nname = "x"\nrealisations = 3\n', "study.realisations: unknown key"),
    ('[study]\nname = "x"\n[other]\na = 1\n', "other: unknown key"),
    ('[study]\nrealizations = 3\n', "study.name"),
    ('[study]\nname = "x"\nrealizations = 0\n', "study.realizations"),
    ('[study]\nname = "x"\nrealizations = "3"\n', "study.realizations"),
    ('[study]\nname = "x"\n[study.grid]\n"network.diamter" = [0.4]\n',
     "unknown config field 'network.diamter'"),
    ('[study]\nname = "x"\n[study.grid]\n"netwrk.diameter" = [0.4]\n', "netwrk"),
    ('[study]\nname = "x"\n[study.grid]\n"network.diameter" = 0.4\n', "must be a list"),
    ('[study]\nname = "x"\n[study.grid]\n"network.diameter" = []\n', "empty list"),
    ('[study]\nname = "x"\n[study.grid]\n"network.diameter" = [0.4, 0.4]\n', "repeated"),
    ('[study]\nname = "x"\n[study.grid]\n"network.seed" = [1, 2]\n', "network.seed"),
    ('[study]\nname = "x"\n[study.grid]\n"network" = [1, 2]\n', "whole section"),
    ('[study]\nname = "x"\n[study.grid]\nnetwork.diameter = [0.4]\n'
     '[[study.points]]\nnetwork.diameter = 0.5\n', "not both"),
    ('[study]\nname = "x"\nrealizations = 2\nseeds = [1, 2, 3]\n', "study.seeds has 3"),
    ('[study]\nname = "x"\nseeds = [1, 1]\n', "repeated seeds"),
    ('[study]\nname = "x"\nbase = "missing.toml"\n', "no such case file"),
    ('[study]\nname = "x"\n[base]\n"network.n_fibers" = 3\n', "network.n_fibers"),
    ('[study\nname = "x"\n', "invalid TOML"),
])
def test_study_file_errors(tmp_path, text, needle):
    with pytest.raises(ConfigError) as ei:
        load_study(_study(tmp_path, text))
    assert needle in str(ei.value)


def test_bad_value_names_run_and_field(tmp_path):
    p = _study(tmp_path, '[study]\nname = "x"\nrealizations = 2\n'
                         '[study.grid]\n"network.diameter" = [0.4, -1.0]\n')
    with pytest.raises(ConfigError) as ei:
        load_study(p)
    msg = str(ei.value)
    assert "p001_s000" in msg and "network.diameter" in msg and "-1" in msg


def test_create_programmatic():
    st = Study.create("prog", base=CaseConfig.smoke(), realizations=2,
                      grid={"network.n_fibres": [3, 5]}, base_overrides={"test.max_strain": 0.2})
    assert len(st.runs()) == 4
    assert {r.config.network.n_fibres for r in st.runs()} == {3, 5}
    assert all(r.config.test.max_strain == 0.2 for r in st.runs())
    with pytest.raises(ConfigError, match="network.n_fibres"):
        Study.create("bad", base=CaseConfig.smoke(), grid={"network.n_fibres": [0]}).runs()


# ----------------------------------------------------------------------------- running
def test_two_workers_same_as_serial(tmp_path):
    st = load_study(_study(tmp_path, GRID_STUDY))
    serial = run_study(st, tmp_path / "serial", workers=1, progress=False, run_fn=fake_run,
                       make_report=False)
    par = run_study(st, tmp_path / "par", workers=2, progress=False, run_fn=fake_run)
    assert serial.ok and par.ok and par.n_run == 6
    pd.testing.assert_frame_equal(_metrics(serial.table), _metrics(par.table))
    assert sorted(_calls(tmp_path / "par")) == sorted(r.run_id for r in st.runs())
    # the per-run curves are the same too
    for r in st.runs():
        a = pd.read_csv(tmp_path / "serial" / "runs" / r.run_id / "curve.csv")
        b = pd.read_csv(tmp_path / "par" / "runs" / r.run_id / "curve.csv")
        pd.testing.assert_frame_equal(a, b)
    # report files
    names = {p.name for p in par.files}
    assert {"results.csv", "table.csv", "curves_p000.png", "mean_curve_p001.png",
            "metric_vs_network.diameter.png"} <= names
    for p in par.files:
        assert p.exists() and p.stat().st_size > 0


def test_interrupted_study_resumes_without_redoing(tmp_path):
    st = load_study(_study(tmp_path, GRID_STUDY))
    out = tmp_path / "out"
    first = run_study(st, out, workers=1, progress=False, run_fn=flaky_run, make_report=False)
    assert first.n_failed == 2 and set(first.failed) == {"p000_s001", "p001_s001"}
    assert len(_calls(out)) == 6
    second = run_study(st, out, workers=1, progress=False, run_fn=flaky_run)
    assert second.ok and second.n_skipped == 4 and second.n_run == 2
    calls = _calls(out)
    assert len(calls) == 8 and sorted(calls[6:]) == ["p000_s001", "p001_s001"]
    assert not (out / "runs" / "p000_s001" / "error.txt").exists()
    third = run_study(st, out, workers=2, progress=False, run_fn=flaky_run, make_report=False)
    assert third.n_run == 0 and third.n_skipped == 6 and len(_calls(out)) == 8


def test_grown_study_runs_only_new_runs(tmp_path):
    out = tmp_path / "out"
    small = Study.create("g", base=CaseConfig.smoke(), realizations=2)
    run_study(small, out, workers=1, progress=False, run_fn=fake_run, make_report=False)
    # a run that was killed mid-way: manifest says not finished
    big = Study.create("g", base=CaseConfig.smoke(), realizations=4)
    run_study(big, out, workers=1, progress=False, run_fn=fake_run, make_report=False)
    assert _calls(out) == ["p000_s000", "p000_s001", "p000_s002", "p000_s003"]
    (out / "runs" / "p000_s003" / "manifest.json").write_text('{"finished": false}')
    res = run_study(big, out, workers=1, progress=False, run_fn=fake_run, make_report=False)
    assert res.n_run == 1 and _calls(out)[-1] == "p000_s003" and res.ok
    # the table follows the current plan
    assert len(run_study(small, out, workers=1, progress=False, run_fn=fake_run).table) == 2


def test_folder_of_other_study_is_refused(tmp_path):
    out = tmp_path / "out"
    run_study(Study.create("a", base=CaseConfig.smoke(), realizations=1), out, workers=1,
              progress=False, run_fn=fake_run, make_report=False)
    other = Study.create("a", base=CaseConfig.smoke(), realizations=1,
                         base_overrides={"network.n_fibres": 5})
    with pytest.raises(ConfigError, match="different study.*network.n_fibres"):
        run_study(other, out, workers=1, progress=False, run_fn=fake_run)


def test_failing_run_is_reported_and_others_complete(tmp_path, capsys):
    p = _study(tmp_path, GRID_STUDY)
    out = tmp_path / "out"
    res = run_study(load_study(p), out, workers=2, progress=False, run_fn=failing_run)
    assert res.n_failed == 2 and res.n_finished == 4 and not res.ok
    t = res.table.set_index("run_id")
    assert t.loc["p000_s001", "status"] == "failed"
    assert "ValueError: contact blew up at step 123" in t.loc["p000_s001", "error"]
    assert np.isnan(t.loc["p000_s001", "max_force_mN"])
    err = (out / "runs" / "p000_s001" / "error.txt").read_text()
    assert "contact blew up" in err and "Traceback" in err
    assert (t.loc[["p000_s000", "p000_s002", "p001_s000", "p001_s002"], "status"]
            == "finished").all()
    agg = res.summary.set_index("point")
    assert agg.loc["p000", "n_finished"] == 2 and agg.loc["p000", "n_failed"] == 1
    # the CLI reports it with exit code 1
    assert sweep_main([str(p), "-o", str(out), "--no-progress", "--workers", "1"],
                      run_fn=failing_run) == 1
    assert "failed p000_s001" in capsys.readouterr().err


def test_dead_worker_loses_nothing(tmp_path):
    st = load_study(_study(tmp_path, GRID_STUDY))
    out = tmp_path / "out"
    res = run_study(st, out, workers=2, progress=False, run_fn=dying_run, make_report=False)
    assert res.ok and res.n_finished == 6
    out2 = tmp_path / "out2"
    res = run_study(st, out2, workers=2, progress=False, run_fn=always_dying_run,
                    make_report=False, max_pool_restarts=0)
    assert res.n_finished == 5 and res.n_failed == 1 and list(res.failed) == ["p000_s001"]
    assert "worker process died" in res.table.set_index("run_id").loc["p000_s001", "error"]


def test_dask_local_cluster_same_table_as_pool(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    st = load_study(_study(tmp_path, GRID_STUDY))
    # the local reference is the serial run, which test_two_workers_same_as_serial
    # shows is the pool's table (starting a pool here cost ~10 s of the default suite)
    local = run_study(st, tmp_path / "local", workers=1, progress=False, run_fn=fake_run,
                      make_report=False)
    with distributed.LocalCluster(n_workers=2, processes=False, threads_per_worker=1,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        dk = run_study(st, tmp_path / "dask", scheduler=client, progress=False, run_fn=fake_run,
                       make_report=False)
        # by address too, and a failure there is recorded like locally
        dk2 = run_study(st, tmp_path / "dask2", scheduler=cluster.scheduler_address,
                        progress=False, run_fn=failing_run, make_report=False)
    assert dk.ok and local.ok
    pd.testing.assert_frame_equal(_metrics(local.table), _metrics(dk.table))
    pd.testing.assert_frame_equal(aggregate(local.table), aggregate(dk.table))
    assert dk2.n_failed == 2 and dk2.n_finished == 4


def test_scheduler_errors():
    st = Study.create("s", base=CaseConfig.smoke())
    with pytest.raises(ConfigError, match="exclude"):
        run_study(st, "unused", workers=2, scheduler="tcp://127.0.0.1:1", run_fn=fake_run)
    with pytest.raises(ConfigError, match="workers"):
        run_study(st, "unused", workers=0, run_fn=fake_run)


def test_unpicklable_run_fn_is_a_clean_error(tmp_path):
    st = Study.create("s", base=CaseConfig.smoke(), realizations=2)
    with pytest.raises(ConfigError, match="module-level"):
        run_study(st, tmp_path / "o", workers=2, progress=False,
                  run_fn=lambda c, d, progress=False: fake_run(c, d))


# ----------------------------------------------------------------------------- tables, plots
def test_collect_aggregate_and_files(tmp_path):
    st = load_study(_study(tmp_path, GRID_STUDY))
    out = tmp_path / "out"
    res = run_study(st, out, workers=1, progress=False, run_fn=fake_run)
    t = res.table
    assert list(t.columns[:4]) == ["run_id", "point", "seed", "network.diameter"]
    assert {"status", "error", "wall_s", *METRICS, "n_fibres", "n_contacts"} <= set(t.columns)
    back = pd.read_csv(out / "results.csv")
    assert len(back) == 6
    if res.table.attrs.get("parquet", "").endswith("results.parquet"):
        pq = pd.read_parquet(out / "results.parquet")
        assert list(pq.columns) == list(t.columns)
    agg = res.summary
    assert list(agg["network.diameter"]) == [0.4, 0.6]
    sub = t[t["network.diameter"] == 0.6]
    assert agg.loc[1, "max_force_mN_mean"] == pytest.approx(sub["max_force_mN"].mean())
    assert agg.loc[1, "max_force_mN_std"] == pytest.approx(sub["max_force_mN"].std(ddof=1))
    assert agg.loc[1, "n_breaks_count"] == 3
    # the same from results.csv (parameters are the dotted columns)
    agg2 = aggregate(back)
    assert agg2["max_force_mN_mean"].tolist() == pytest.approx(agg["max_force_mN_mean"].tolist())
    # one group for all runs: Table 2
    allr = aggregate(t, by=[])
    assert len(allr) == 1 and allr.loc[0, "n_runs"] == 6
    tab = pd.read_csv(out / "table.csv")
    assert len(tab) == 2 and "total_failure_strain_std" in tab
    # report again from the folder (fibredyn report DIR)
    (out / "table.csv").unlink()
    assert report_main([str(out)]) == 0 and (out / "table.csv").exists()
    assert collect(out, write=False)["status"].eq("finished").all()


def test_report_with_experiment(tmp_path, capsys):
    out = tmp_path / "out"
    run_study(Study.create("e", base=CaseConfig.smoke(), realizations=3), out, workers=1,
              progress=False, run_fn=fake_run, make_report=False)
    exp = tmp_path / "exp1.csv"
    s = np.linspace(0, 2.0, 100)
    f = 0.117 * np.sin(np.pi * np.minimum(s / 1.78, 1.0))
    pd.DataFrame({"strain": s, "force [N]": f * 1e-3}).to_csv(exp, index=False)
    rep = report(out, experiment=[exp])
    cmp_ = rep.comparison.set_index("source")
    assert cmp_.loc["experimental", "max_force_mN_mean"] == pytest.approx(0.117, rel=1e-3)
    assert cmp_.loc["numerical", "n"] == 3
    assert cmp_.loc["paper numerical", "max_force_mN_mean"] == 0.141
    assert (out / "comparison.csv").exists() and (out / "compare_p000.png").exists()
    assert report_main([str(out), "--experiment", str(exp)]) == 0
    text = capsys.readouterr().out
    assert "Table 2" in text and "0.117" in text


def test_mean_curve():
    from fibredyn.experiment import Curve

    s = np.linspace(0, 1, 11)
    a = Curve("a", s, 2 * s)
    b = Curve("b", s[:6], 4 * s[:6])  # ends at 0.5
    mc = mean_curve([a, b], failed=[False, True], n=11)
    np.testing.assert_allclose(mc["strain"], s)
    np.testing.assert_allclose(mc["mean"][:6], 3 * s[:6])
    np.testing.assert_allclose(mc["mean"][6:], s[6:])  # b failed: 0 after its end
    np.testing.assert_allclose(mc["std"][:6], np.std([2 * s[:6], 4 * s[:6]], axis=0, ddof=1))
    mc = mean_curve([a, b], failed=[False, False], n=11)
    assert mc["count"][-1] == 1 and mc["mean"][-1] == pytest.approx(2.0) and mc["std"][-1] == 0


# ----------------------------------------------------------------------------- CLI
def test_cli_errors_are_clean(tmp_path, capsys):
    bad = _study(tmp_path, '[study]\nname = "x"\nbogus = 1\n')
    assert sweep_main([str(bad), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "study.bogus: unknown key" in err
    assert "Traceback" not in err
    assert sweep_main([str(tmp_path / "nope.toml"), "-o", str(tmp_path / "o")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert report_main([str(tmp_path)]) == 2
    assert "not a study output directory" in capsys.readouterr().err
    good = _study(tmp_path, '[study]\nname = "x"\n', "good.toml")
    assert sweep_main([str(good), "-o", str(tmp_path / "o"), "--experiment",
                       str(tmp_path / "missing.csv")], run_fn=fake_run) == 2
    assert "missing.csv" in capsys.readouterr().err
    assert not (tmp_path / "o" / "runs").exists()  # nothing ran
    assert sweep_main([str(good), "-o", str(tmp_path / "o"), "--no-progress"],
                      run_fn=fake_run) == 0


# ----------------------------------------------------------------------------- Ctrl-C
_SLOW_RUN_MODULE = """
import json, time
from pathlib import Path


def slow_run(cfg, out_dir, progress=False):
    out = Path(out_dir)
    with open(out.parent.parent / "calls.log", "a", encoding="utf-8") as fh:
        fh.write(out.name + "\\n")
    if cfg.network.seed != 1:  # every run but the first goes on for two minutes
        t_end = time.monotonic() + 120.0
        while time.monotonic() < t_end:
            time.sleep(0.01)
    (out / "summary.json").write_text(json.dumps({"max_force_mN": 0.1}))
    (out / "manifest.json").write_text(json.dumps({"finished": True}))
"""


def test_ctrl_c_stops_a_pool_sweep(tmp_path):
    """The first Ctrl-C cancels the queued runs, stops the running ones, keeps the
    finished one, prints one line and exits 130 at once, without a traceback."""
    import subprocess
    import sys
    import time

    (tmp_path / "slowmod.py").write_text(_SLOW_RUN_MODULE)
    study = _study(tmp_path, '[study]\nname = "ctrl-c"\nseeds = [1, 2, 3, 4, 5]\n')
    out = tmp_path / "out"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), str(ROOT / "src"),
                                         env.get("PYTHONPATH", "")])
    code = ("import sys; from fibredyn.study import sweep_main; from slowmod import slow_run; "
            "sys.exit(sweep_main(sys.argv[1:], run_fn=slow_run))")
    proc = subprocess.Popen([sys.executable, "-c", code, str(study), "-o", str(out),
                             "--workers", "2", "--no-progress"], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=default_sigint)
    # the first run (seed 1) finishes at once; then two runs are going, three queued
    wait_for(lambda: len(_calls(out)) >= 3, proc, 120, "the sweep to start its runs")
    rc, seconds, err = interrupt(proc)
    assert rc == 130, err
    assert seconds < 5.0
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("study ")]
    assert len(lines) == 1 and lines[0].startswith("interrupted: queued runs cancelled, "
                                                   "1 finished run(s) kept"), err
    assert f"fibredyn sweep {study} -o {out}" in lines[0]
    time.sleep(1.0)  # nothing starts after the exit
    calls = _calls(out)
    # two workers: seed 1 (the quick run) and seed 2 start in either order
    assert len(calls) == 3 and "p000_s000" in calls[:2], calls
    calls = [c for c in calls if c != "p000_s000"]
    runs = out / "runs"
    assert json.loads((runs / "p000_s000" / "manifest.json").read_text())["finished"] is True
    for rid in calls:
        assert not (runs / rid / "manifest.json").exists()
        st = json.loads((runs / rid / "study_status.json").read_text())
        assert st["status"] == "interrupted", st
    for rid in ("p000_s003", "p000_s004"):
        if rid not in calls:
            assert not (runs / rid / "study_status.json").exists()
    assert not (out / ".sweep.lock").exists()


def test_second_sweep_on_same_folder_is_refused(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / ".sweep.lock").write_text(json.dumps({"host": "elsewhere", "pid": 1, "since": "t"}))
    with pytest.raises(FibredynError, match="in use by another sweep"):
        run_study(Study.create("a", base=CaseConfig.smoke()), out, workers=1,
                  progress=False, run_fn=fake_run)
    # a stale lock of a dead local process is taken over
    import socket

    (out / ".sweep.lock").write_text(json.dumps({"host": socket.gethostname(),
                                                 "pid": 2 ** 22 + 12345, "since": "t"}))
    assert run_study(Study.create("a", base=CaseConfig.smoke()), out, workers=1,
                     progress=False, run_fn=fake_run, make_report=False).ok
    assert not (out / ".sweep.lock").exists()


# ----------------------------------------------------------------------------- real runs
def test_warnings_are_recorded(tmp_path):
    res = run_study(Study.create("w", base=CaseConfig.smoke(), realizations=2), tmp_path / "o",
                    workers=1, progress=False, run_fn=warning_run, make_report=False)
    assert res.table["warnings"].str.contains("not quasi-static").all()


@pytest.mark.slow  # two real runs in a pool and one direct (~25 s); the default suite has
# the pool (fake runs, above) and run_case on the smoke case (test_case.py)
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_real_tiny_study(tmp_path):
    case = pytest.importorskip("fibredyn.case")
    st = Study.create("tiny", base=CaseConfig.smoke(), realizations=2,
                      base_overrides={"output.vtk_frames": 0, "output.plots": False,
                                      "output.lsdyna": False})
    out = tmp_path / "out"
    res = run_study(st, out, workers=2, progress=False)
    assert res.ok, res.failed
    t = res.table.set_index("run_id")
    for rid in ("p000_s000", "p000_s001"):
        man = json.loads((out / "runs" / rid / "manifest.json").read_text())
        assert man["finished"] is True
        assert t.loc[rid, "max_force_mN"] > 0
    # the pool gives what a direct serial run gives
    direct = case.run_case(st.runs()[1].config, tmp_path / "direct", progress=False)
    assert t.loc["p000_s001", "max_force_mN"] == pytest.approx(direct.summary["max_force_mN"],
                                                               rel=1e-12)
    assert run_study(st, out, workers=2, progress=False).n_run == 0


_KILLED_SWEEP = r"""
import os, sys, time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from fibredyn.study.worker import init_worker
from test_study import pid_then_sleep
out = Path(sys.argv[2])
ex = ProcessPoolExecutor(1, mp_context=get_context("spawn"), initializer=init_worker,
                         initargs=(1, os.getpid()))
ex.submit(pid_then_sleep, str(out / "worker.pid"))
while not (out / "worker.pid").exists():
    time.sleep(0.02)
time.sleep(600)
"""


def pid_then_sleep(path: str) -> None:
    """A run that takes long: writes its process id, then sleeps."""
    import time

    Path(path).write_text(str(os.getpid()))
    time.sleep(600)


def test_a_killed_sweep_leaves_no_worker_behind(tmp_path):
    """``kill -9`` of a sweep: its pool worker (running a run) ends within 5 s instead of
    waiting for work forever (it held the sweep's stdout)."""
    from orphans import running, start_parent, survivors_of_kill

    proc = start_parent(_KILLED_SWEEP, [str(Path(__file__).parent), str(tmp_path)], tmp_path,
                        tmp_path / "worker.pid")
    try:
        worker = int((tmp_path / "worker.pid").read_text())
        assert running(worker)
    except BaseException:
        proc.kill()
        raise
    left = survivors_of_kill(proc, {"worker": worker})
    assert not left, "the worker still runs 5 s after its sweep was killed"

