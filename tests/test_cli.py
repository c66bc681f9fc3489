"""The ``fibredyn`` command line: help, init → run --smoke, errors and exit codes, fit-material."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pandas as pd
import pytest

from fibredyn import cli
from fibredyn.config import CaseConfig, load_config, loads_config
from fibredyn.errors import InstabilityError

RUN_FILES = ("config.toml", "manifest.json", "network_initial.npz", "network.npz",
             "network.vtu", "network.k", "network.json", "network_views_initial.png",
             "network_views_deposited.png", "curve.csv", "breaks.csv", "summary.json",
             "force_strain.png", "snapshots.png", "orientation.png", "energies.png",
             "fields.pvd", "fields_0000.vtu")
CURVE_HEAD = ["strain", "force_mN", "breaks"]
BREAKS_HEAD = ["strain", "time_us", "fibre", "element", "x", "y", "z"]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["NUMBA_NUM_THREADS"] = "1"  # tiny models: one thread is fastest
    env.pop("FIBREDYN_TRACEBACK", None)
    return env


def _fibredyn(*args: str, cwd=None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fibredyn", *args], cwd=cwd, env=_env(),
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(autouse=True)
def _one_thread():
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(old)


# ----------------------------------------------------------------------------- help
@pytest.mark.parametrize("name", list(cli.COMMANDS))
def test_help_of_every_subcommand(name, capsys):
    with pytest.raises(SystemExit) as ei:
        cli.main([name, "--help"])
    assert ei.value.code == 0
    out = capsys.readouterr().out
    assert f"usage: fibredyn {name}" in out


def test_top_level_help_lists_commands(capsys):
    with pytest.raises(SystemExit) as ei:
        cli.main(["--help"])
    assert ei.value.code == 0
    out = capsys.readouterr().out
    for name in ("init", "run", "generate", "verify", "fit-material"):
        assert name in out
    assert cli.main([]) == 0  # no command: help, success


def test_python_dash_m_works():
    r = _fibredyn("--version")
    assert r.returncode == 0 and "fibredyn" in r.stdout


def test_commands_are_a_registry():
    assert {"init", "run", "generate", "verify", "fit-material"} <= set(cli.COMMANDS)
    for c in cli.COMMANDS.values():
        assert callable(c.run) and callable(c.add_arguments) and c.help


# ----------------------------------------------------------------------------- init + run
def test_init_then_run_smoke(tmp_path):
    r = _fibredyn("init", "case.toml", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert load_config(tmp_path / "case.toml") == CaseConfig()
    r = _fibredyn("init", "case.toml", cwd=tmp_path)
    assert r.returncode == 2 and "exists" in r.stderr
    r = _fibredyn("run", "case.toml", "--smoke", "-o", "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    out = tmp_path / "out"
    for name in RUN_FILES:
        assert (out / name).is_file(), name
    curve = pd.read_csv(out / "curve.csv")
    assert list(curve.columns[:3]) == CURVE_HEAD
    for col in ("kinetic_nJ", "strain_energy_nJ", "plastic_work_nJ", "external_work_nJ",
                "hermans", "n_contacts", "time_us", "energy_error"):
        assert col in curve.columns
    assert list(pd.read_csv(out / "breaks.csv").columns[:7]) == BREAKS_HEAD
    summary = json.loads((out / "summary.json").read_text())
    for k in ("max_force_mN", "strain_at_max_force", "yield_strain", "total_failure_strain",
              "n_breaks", "absorbed_energy_nJ", "max_kinetic_to_internal_energy",
              "n_fibres", "n_contacts", "quasi_static_warning"):
        assert k in summary
    assert json.loads((out / "manifest.json").read_text())["finished"] is True
    assert load_config(out / "config.toml") == CaseConfig.smoke()
    # one-screen summary with units
    assert "max force" in r.stdout and "mN" in r.stdout and "nJ" in r.stdout


def test_generate_smoke(tmp_path, capsys):
    code = cli.main(["generate", "--smoke", "-q", "-o", str(tmp_path / "net")])
    assert code == 0
    for name in ("network.npz", "network.vtu", "network.k", "network.json",
                 "network_views_initial.png", "network_views_deposited.png",
                 "manifest.json", "config.toml"):
        assert (tmp_path / "net" / name).is_file(), name
    assert "fibres" in capsys.readouterr().out


# ----------------------------------------------------------------------------- errors
def test_bad_config_exit_2_names_field_without_traceback(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[test]\nvelocity = -1\n[network]\nn_fibers = 3\n", encoding="utf-8")
    r = _fibredyn("run", str(p), "-o", str(tmp_path / "o"))
    assert r.returncode == 2
    assert "test.velocity = -1" in r.stderr and "network.n_fibers" in r.stderr
    assert r.stderr.startswith("error: ")
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "o").exists()  # validated before any work


@pytest.mark.parametrize("argv, expected", [
    (["run", "{cfg}"], "TOML syntax error"),
    (["run", "missing.toml"], "does not exist"),
    (["run", "--set", "network.nfibres=3"], "network.nfibres"),
    (["run", "--set", "network.n_fibres=-3"], "network.n_fibres = -3"),
    (["run", "--set", "network.n_fibres"], "key=value"),
    (["generate", "--set", "material.tangent_modulus=30"], "material.tangent_modulus = 30"),
    (["fit-material", "missing.csv"], "missing.csv"),
])
def test_input_errors_exit_2(tmp_path, capsys, monkeypatch, argv, expected):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "syntax.toml").write_text("[test\n", encoding="utf-8")
    argv = [a.replace("{cfg}", "syntax.toml") for a in argv]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and expected in err
    assert "Traceback" not in err


def test_instability_exit_3(tmp_path, capsys, monkeypatch):
    import fibredyn.case as case_mod

    def unstable(*a, **k):
        raise InstabilityError("run went unstable at step 12 (t = 0.1 µs): kinetic energy",
                               {"step": 12, "node": 4, "what": "kinetic energy"})

    monkeypatch.setattr(case_mod, "run_case", unstable)
    assert cli.main(["run", "--smoke", "-q", "-o", str(tmp_path)]) == 3
    err = capsys.readouterr().err
    assert "unstable" in err and "diagnosis" in err and "step: 12" in err
    assert "Traceback" not in err


def test_keyboard_interrupt_exit_130(tmp_path, monkeypatch):
    import fibredyn.case as case_mod

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(case_mod, "run_case", interrupted)
    assert cli.main(["run", "--smoke", "-q", "-o", str(tmp_path)]) == 130


def test_verify_delegates(monkeypatch):
    import fibredyn.verify as verify

    seen = {}

    def fake(argv):
        seen["argv"] = list(argv)
        return 1

    monkeypatch.setattr(verify, "main", fake)
    assert cli.main(["verify", "--quick"]) == 1
    assert seen["argv"] == ["--quick"]
    assert cli.main(["verify", "--case", "torsion"]) == 1
    assert seen["argv"] == ["--case", "torsion"]


def test_unknown_option_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as ei:
        cli.main(["run", "--no-such-option"])
    assert ei.value.code == 2


# ----------------------------------------------------------------------------- fit-material
def _write_curve(path, unit="MPa", factor=1000.0):
    from fibredyn.fit import synthetic_curve
    from fibredyn.materials import pan_table1

    e, s = synthetic_curve(pan_table1(), n=150, noise=0.002, seed=3)
    lines = [f"strain,stress [{unit}]"] + [f"{float(a)!r},{float(b) * factor!r}" for a, b in zip(e, s, strict=True)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def test_fit_material(tmp_path, capsys):
    curve = tmp_path / "curve.csv"
    _write_curve(curve)
    assert cli.main(["fit-material", str(curve), "-o", str(tmp_path / "fit")]) == 0
    out = capsys.readouterr().out
    assert "bilinear" in out and "piecewise" in out
    assert "same" in out and "nominal" in out and "true" in out
    text = (tmp_path / "fit" / "material.toml").read_text(encoding="utf-8")
    cfg = loads_config(text)
    m = cfg.to_materials()[0]
    assert m.youngs_modulus == pytest.approx(20.77, rel=0.02)
    assert m.yield_stress == pytest.approx(0.46307, rel=0.02)
    assert m.failure_strain == pytest.approx(0.726, rel=1e-6)
    assert (tmp_path / "fit" / "fit.png").stat().st_size > 1000


def test_fit_material_stress_unit_option(tmp_path, capsys):
    curve = tmp_path / "curve.csv"
    from fibredyn.fit import synthetic_curve
    from fibredyn.materials import pan_table1

    e, s = synthetic_curve(pan_table1(), n=80)
    curve.write_text("strain,stress\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(e, s, strict=True)),
                     encoding="utf-8")
    assert cli.main(["fit-material", str(curve), "-o", str(tmp_path)]) == 2
    assert "unit" in capsys.readouterr().err
    assert cli.main(["fit-material", str(curve), "--stress-unit", "GPa",
                     "-o", str(tmp_path)]) == 0


def test_fit_material_bad_curve_exit_2(tmp_path, capsys):
    curve = tmp_path / "bad.csv"
    curve.write_text("strain,stress [GPa]\n0,0\n0.1,0.2\n0.05,0.3\n", encoding="utf-8")
    assert cli.main(["fit-material", str(curve), "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err
