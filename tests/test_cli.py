"""The ``fibredyn`` command line: help, init → run --smoke, errors and exit codes, fit-material."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pandas as pd
import pytest

from ctrl_c import default_sigint, interrupt, wait_for
from fibredyn import cli
from fibredyn._kernel_cache import cold as kc_cold
from fibredyn.config import CaseConfig, load_config, loads_config
from fibredyn.errors import InstabilityError

RUN_FILES = ("config.toml", "manifest.json", "network_initial.npz", "network.npz",
             "network.vtu", "network.k", "network.json", "network_views_initial.png",
             "network_views_deposited.png", "curve.csv", "breaks.csv", "summary.json",
             "force_strain.png", "snapshots.png", "orientation.png", "energies.png",
             "paper_figure.png", "fields.pvd", "fields_0000.vtu")
CURVE_HEAD = ["strain", "force_mN", "breaks"]
BREAKS_HEAD = ["strain", "time_us", "fibre", "element", "x_um", "y_um", "z_um"]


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
    cold = kc_cold()
    r = _fibredyn("run", "case.toml", "--smoke", "-o", "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    # the compile note comes exactly when the cache was cold; the run fills the cache
    assert (cli.COMPILE_NOTE in r.stderr) == cold
    assert not kc_cold()
    out = tmp_path / "out"
    for name in RUN_FILES:
        assert (out / name).is_file(), name
    curve = pd.read_csv(out / "curve.csv")
    assert list(curve.columns[:3]) == CURVE_HEAD
    for col in ("kinetic_nJ", "strain_energy_nJ", "plastic_work_nJ", "external_work_nJ",
                "hermans_x", "n_active_contact_pairs", "time_us", "energy_error"):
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


@pytest.mark.parametrize("argv", [
    ["--set", "network.length_density=0.2", "--set", "network.n_fibres=5"],
    ["--smoke", "--set", "network.length_density=0.2", "--set", "network.n_fibres=5"],
    ["--smoke", "--set", "network.n_fibres=5", "--set", "network.basis_weight=0.05"],
])
def test_two_amount_keys_exit_2_like_a_file(tmp_path, capsys, argv):
    assert cli.main(["run", "-q", "-o", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err
    assert "network.n_fibres / length_density / basis_weight = {" in err
    assert "exactly one of them" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("over, n_fibres, length_density", [
    (["network.n_fibres=5"], 5, None),
    (["network.length_density=0.2"], None, 0.2),
    (["network.n_fibres=3", "network.n_fibres=5"], 5, None),  # the last --set wins
])
def test_set_wins_over_smoke(tmp_path, monkeypatch, over, n_fibres, length_density):
    import fibredyn.case as case_mod

    seen: dict = {}
    monkeypatch.setattr(case_mod, "run_case", _fake_run_case(seen))
    argv = ["run", "--smoke", "-q", "-o", str(tmp_path / "o")]
    for o in over:
        argv += ["--set", o]
    assert cli.main(argv) == 2  # the fake stops
    net = seen["cfg"].network
    assert (net.n_fibres, net.length_density) == (n_fibres, length_density)
    assert net.cell == [40.0, 40.0] and seen["cfg"].name == "smoke"


def test_wrong_orientation_string_lists_every_form(tmp_path, capsys):
    argv = ["run", "-q", "-o", str(tmp_path / "o"), "--set", 'network.orientation="random"']
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "network.orientation = 'random': must be 'isotropic'" in err
    assert "dist = 'von_mises'" in err and "dist = 'table'" in err and "dist = 'fixed'" in err
    assert "Traceback" not in err


def test_init_template_lists_the_fixed_orientation(tmp_path):
    assert cli.main(["init", str(tmp_path / "c.toml")]) == 0
    text = (tmp_path / "c.toml").read_text(encoding="utf-8")
    assert '{dist = "fixed", angle_deg = 0}' in text


def test_fit_material_refuses_a_runs_curve_csv(tmp_path, capsys):
    from fibredyn.run_folder import CURVE_COLUMNS

    curve = tmp_path / "curve.csv"
    rows = [",".join(CURVE_COLUMNS)] + [
        ",".join([str(0.01 * i), str(0.02 * i)] + ["0"] * (len(CURVE_COLUMNS) - 2))
        for i in range(10)]
    curve.write_text("\n".join(rows) + "\n", encoding="utf-8")
    for extra in ([], ["--diameter", "0.6"]):
        assert cli.main(["fit-material", str(curve), "-o", str(tmp_path / "f"), *extra]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and len(err.strip().splitlines()) == 1
        assert "appears twice" not in err and "network run's curve.csv" in err
        assert "single-fibre" in err and "--diameter" in err and "--gauge-length" in err
    assert not (tmp_path / "f").exists()


# ----------------------------------------------------------------------------- compile note
@pytest.mark.parametrize("command", ["run", "generate"])
@pytest.mark.parametrize("cold, quiet", [(True, False), (True, True), (False, False)])
def test_compile_note_only_when_the_cache_is_cold(tmp_path, capsys, monkeypatch, command,
                                                  cold, quiet):
    import fibredyn.case as case_mod

    monkeypatch.setattr(cli, "kernel_cache_cold", lambda: cold)
    monkeypatch.setattr(case_mod, "run_case", _fake_run_case({}))
    monkeypatch.setattr(case_mod, "generate_case", _fake_run_case({}))
    argv = [command, "--smoke", "-o", str(tmp_path / "o")] + (["-q"] if quiet else [])
    assert cli.main(argv) == 2  # the fake stops
    err = capsys.readouterr().err
    assert (f"[fibredyn] {cli.COMPILE_NOTE}" in err) == (cold and not quiet)
    assert "about 3 min on 2 cores" in cli.COMPILE_NOTE


_CACHE_SCRIPT = """
import hashlib, os, sys
from fibredyn import _integrator_kernels as k, cli
from fibredyn import _kernel_cache as kc
from numba.core.registry import cpu_target
d = k.run_steps
out = [kc.cold(), kc._index_files_missing()]
cache = d._cache
assert cache.cache_path.startswith(os.environ["NUMBA_CACHE_DIR"]), cache.cache_path
magic = cpu_target.target_context.codegen().magic_tuple()
code = hashlib.sha256(d.py_func.__code__.co_code).hexdigest()
# an index entry for this machine whose data file is missing: still cold
cache._cache_file._save_index({("sig", magic, (code, "")): "fake.1.nbc"})
out.append(kc.cold())
open(os.path.join(cache.cache_path, "fake.1.nbc"), "wb").close()
out += [kc.cold(), kc._index_files_missing()]  # warm
cache._cache_file._save_index({("sig", ("another", "cpu"), (code, "")): "fake.1.nbc"})
out.append(kc.cold())  # compiled for another CPU only
cache._cache_file._save_index({("sig", magic, ("other bytecode", "")): "fake.1.nbc"})
out.append(kc.cold())
print(" ".join(str(x) for x in out))
print(sorted(sys.modules).count("fibredyn.case"))
"""


def test_kernel_cache_cold_asks_numbas_cache(tmp_path):
    """An empty NUMBA_CACHE_DIR is cold; an index entry for this CPU and bytecode (made
    with Numba's own index writer, nothing compiled) with its data file is warm."""
    env = dict(_env(), NUMBA_CACHE_DIR=str(tmp_path))
    r = subprocess.run([sys.executable, "-c", _CACHE_SCRIPT], env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    flags, n_case = r.stdout.split("\n")[:2]
    assert flags.split() == ["True", "True", "True", "False", "False", "True", "True"]
    assert n_case == "0"  # the check imports no more than the kernels module
    assert not list(tmp_path.rglob("*.nbc"))[1:]  # nothing but the fake was cached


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


# ----------------------------------------------------------------------------- output folders
class _Stop(Exception):
    pass


def _fake_run_case(seen):
    """run_case stand-in: records what it was given, then stops (exit 2 via ValueError)."""
    def fake(cfg, out, progress=False, resume=False, log=None):
        import numba

        seen.update(cfg=cfg, out=out, resume=resume, threads=numba.get_num_threads())
        raise ValueError("stopped by the test")
    return fake


@pytest.mark.parametrize("command", ["run", "generate"])
def test_non_empty_output_folder_is_refused(tmp_path, capsys, command):
    d = tmp_path / "out"
    d.mkdir()
    (d / "notes.txt").write_text("mine")
    assert cli.main([command, "--smoke", "-q", "-o", str(d)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: output folder") and "is not empty" in err
    assert "--overwrite" in err and ("--resume" in err) == (command == "run")
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_overwrite_removes_the_earlier_run_only(tmp_path, monkeypatch):
    import fibredyn.case as case_mod

    d = tmp_path / "out"
    d.mkdir()
    old = ["config.toml", "curve.csv", "fields_0007.vtu", "custom_output.dat"]
    for name in old + ["notes.txt"]:
        (d / name).write_text("old")
    (d / "manifest.json").write_text(json.dumps({"files": old + ["../outside.txt"]}))
    (tmp_path / "outside.txt").write_text("keep")
    seen = {}
    monkeypatch.setattr(case_mod, "run_case", _fake_run_case(seen))
    assert cli.main(["run", "--smoke", "-q", "-o", str(d), "--overwrite"]) == 2
    assert sorted(p.name for p in d.iterdir()) == ["notes.txt"]
    assert (tmp_path / "outside.txt").read_text() == "keep"
    assert seen["resume"] is False


def test_resume_uses_the_folders_config_and_interrupt_prints_the_command(
        tmp_path, capsys, monkeypatch):
    import fibredyn.case as case_mod
    from fibredyn.config import apply_overrides, dumps_config

    d = tmp_path / "my run"
    d.mkdir()
    cfg = apply_overrides(CaseConfig.smoke(), {"test.max_strain": 0.3, "network.seed": 7})
    (d / "config.toml").write_text(dumps_config(cfg))
    seen = {}

    def interrupted(c, out, progress=False, resume=False, log=None):
        seen.update(cfg=c, resume=resume)
        raise KeyboardInterrupt

    monkeypatch.setattr(case_mod, "run_case", interrupted)
    assert cli.main(["run", "-q", "-o", str(d), "--resume"]) == 130
    assert seen == {"cfg": cfg, "resume": True}
    err = capsys.readouterr().err
    assert f"continue with: fibredyn run -o '{d}' --resume" in err
    assert len(err.strip().splitlines()) == 1
    # nothing to resume
    (d / "config.toml").unlink()
    assert cli.main(["run", "-q", "-o", str(d), "--resume"]) == 2
    assert "config.toml' does not exist" in capsys.readouterr().err


def test_threads_option(tmp_path, capsys, monkeypatch):
    import fibredyn.case as case_mod
    import fibredyn.verify as verify

    top = cli.max_threads()
    for bad in ("0", str(top + 1)):
        assert cli.main(["run", "--smoke", "-q", "--threads", bad, "-o", str(tmp_path)]) == 2
        err = capsys.readouterr().err
        assert f"--threads {bad}: allowed 1 to {top}" in err
    seen = {}
    monkeypatch.setattr(case_mod, "run_case", _fake_run_case(seen))
    assert cli.main(["run", "--smoke", "-q", "--threads", "1", "-o", str(tmp_path)]) == 2
    assert seen["threads"] == 1
    got = {}
    monkeypatch.setattr(verify, "main", lambda argv: got.setdefault("argv", list(argv)) and 0)
    assert cli.main(["verify", "--threads", "1", "--case", "torsion"]) == 0
    assert got["argv"] == ["--case", "torsion"]
    for name in ("run", "generate", "verify", "fit-material"):
        with pytest.raises(SystemExit):
            cli.main([name, "--help"])
        assert "--threads" in capsys.readouterr().out, name
    from fibredyn.study import sweep_main

    assert sweep_main(["study.toml", "-o", str(tmp_path), "--threads", "0"]) == 2
    assert "--threads 0: allowed" in capsys.readouterr().err


# ----------------------------------------------------------------------------- messages
def test_unknown_keys_get_a_did_you_mean(tmp_path, capsys):
    assert cli.main(["run", "--set", "network.n_fibers=3"]) == 2
    assert "did you mean 'n_fibres'?" in capsys.readouterr().err
    assert cli.main(["run", "--set", "netwrk.n_fibres=3"]) == 2
    assert "did you mean 'network'?" in capsys.readouterr().err
    p = tmp_path / "typo.toml"
    p.write_text("[test]\nmax_strian = 0.5\n", encoding="utf-8")
    assert cli.main(["run", str(p), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "test.max_strian: unknown key (did you mean 'max_strain'?)" in err
    assert cli.main(["run", "--set", "network.zzzz=3"]) == 2
    assert "did you mean" not in capsys.readouterr().err


def test_fit_messages_name_the_cli_flags(tmp_path, capsys):
    curve = tmp_path / "elong.csv"
    curve.write_text("elongation_um,force_mN\n0,0\n1,0.1\n2,0.2\n", encoding="utf-8")
    assert cli.main(["fit-material", str(curve), "-o", str(tmp_path)]) == 2
    assert "--gauge-length" in capsys.readouterr().err
    assert cli.main(["fit-material", str(curve), "--gauge-length", "10",
                     "-o", str(tmp_path)]) == 2
    assert "--diameter" in capsys.readouterr().err
    curve.write_text("strain,stress\n0,0\n0.1,0.2\n", encoding="utf-8")
    assert cli.main(["fit-material", str(curve), "-o", str(tmp_path)]) == 2
    assert "--stress-unit" in capsys.readouterr().err


# ----------------------------------------------------------------------------- plot
def test_plot_command_on_a_partial_run(tmp_path, capsys):
    from fibredyn.config import dumps_config

    d = tmp_path / "run"
    d.mkdir()
    (d / "config.toml").write_text(dumps_config(CaseConfig.smoke()))
    (d / "manifest.json").write_text(json.dumps({"status": "interrupted", "finished": False}))
    eps = [0.01 * k for k in range(20)]
    pd.DataFrame({"strain": eps, "force_mN": [e * (0.3 - e) for e in eps],
                  "breaks": [0] * 10 + [1] * 10, "kinetic_nJ": 1e-4,
                  "strain_energy_nJ": eps, "hermans_x": 0.1}).to_csv(d / "curve.csv",
                                                                     index=False)
    assert cli.main(["plot", str(d), "-o", str(tmp_path / "pics")]) == 0
    out = capsys.readouterr().out
    assert "interrupted" in out and "20 curve points" in out
    assert sorted(p.name for p in (tmp_path / "pics").iterdir()) == [
        "energies.png", "force_strain.png", "orientation.png"]
    assert cli.main(["plot", str(tmp_path / "nothing")]) == 2


# ----------------------------------------------------------------------------- Ctrl-C
def _start(args, cwd):
    return subprocess.Popen([sys.executable, "-m", "fibredyn", *args], cwd=cwd, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sigint)


def _ctrl_c_when(proc, path, text, timeout=240.0, limit=5.0):
    """Wait until ``path`` exists and holds ``text``, send SIGINT; (rc, seconds, stderr)."""
    wait_for(lambda: path.is_file() and text in path.read_text(errors="replace"), proc,
             timeout, f"{path} to hold {text!r}")
    return interrupt(proc, limit)


@pytest.mark.parametrize("command", ["run", pytest.param("generate", marks=pytest.mark.slow)])
def test_ctrl_c_during_deposition(tmp_path, command):
    """Ctrl-C while the network is deposited: exit 130 within 5 s, one line, no traceback;
    for run the line is the command that resumes."""
    d = tmp_path / "out"
    proc = _start([command, "--smoke", "-q", "-o", str(d)], tmp_path)
    # the manifest records its first stage (generate) just before the deposition starts
    rc, seconds, err = _ctrl_c_when(proc, d / "manifest.json", '"wall_s"')
    assert rc == 130, err
    assert seconds < 5.0 and "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("interrupted after"), err
    m = json.loads((d / "manifest.json").read_text())
    assert m["status"] == "interrupted" and m["stages"]["generate"]["done"]
    if command == "run":
        assert lines[0].endswith(f"continue with: fibredyn run -o {d} --resume")


@pytest.mark.slow
def test_ctrl_c_during_the_test_then_resume(tmp_path):
    """Ctrl-C in the mechanical test, then the printed command finishes the run (the
    configuration, --set included, is taken from the folder)."""
    d = tmp_path / "out"
    proc = _start(["run", "--smoke", "-q", "--set", "test.max_strain=0.4",
                   "--set", "output.checkpoint_every_us=5.0", "-o", str(d)], tmp_path)
    rc, seconds, err = _ctrl_c_when(proc, d / "manifest.json", '"deposit"')
    assert rc == 130 and seconds < 5.0 and "Traceback" not in err, err
    command = err.strip().split("continue with: ")[-1]
    assert command == f"fibredyn run -o {d} --resume"
    r = _fibredyn(*command.split()[1:], "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    m = json.loads((d / "manifest.json").read_text())
    assert m["finished"] is True and m["stages"]["deposit"].get("reused") is True
    assert load_config(d / "config.toml").test.max_strain == 0.4


@pytest.mark.slow
def test_ctrl_c_stops_a_real_sweep(tmp_path):
    """fibredyn sweep with two workers: Ctrl-C after the first run finished stops the
    other at once and starts none of the queued ones."""
    from fibredyn.config import dumps_config

    (tmp_path / "case.toml").write_text(dumps_config(CaseConfig.smoke()))
    study = tmp_path / "study.toml"
    study.write_text('[study]\nname = "c"\nbase = "case.toml"\n'
                     '[study.grid]\n"test.max_strain" = [0.05, 3.0, 3.1, 3.2]\n'
                     '[base]\n"output.plots" = false\n"output.vtk_frames" = 0\n')
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "fibredyn", "sweep", str(study), "-o", str(out),
                             "--workers", "2", "--no-progress"], cwd=tmp_path, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sigint)
    runs = out / "runs"
    rc, seconds, err = _ctrl_c_when(proc, runs / "p000_s000" / "study_status.json",
                                    '"finished"', timeout=400)
    assert rc == 130 and seconds < 5.0 and "Traceback" not in err, err
    assert "interrupted: queued runs cancelled, 1 finished run(s) kept" in err
    import time

    time.sleep(1.0)
    assert json.loads((runs / "p000_s000" / "manifest.json").read_text())["finished"] is True
    started = [rd.name for rd in runs.iterdir() if (rd / "manifest.json").is_file()]
    assert len(started) <= 3  # the first, and the one or two that were going
    assert not (runs / "p003_s000" / "manifest.json").exists()  # queued: never started
    for rid in started:
        if rid != "p000_s000":
            assert json.loads((runs / rid / "manifest.json").read_text())["finished"] is False
