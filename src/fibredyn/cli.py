"""The ``fibredyn`` command line.

Subcommands live in :data:`COMMANDS` (name → :class:`Command`): each has a help line,
a function that adds its arguments to an ``argparse`` parser and a function that runs
it and returns the exit code. Adding one (``sweep``, ``report``, ...) is one
:func:`command` registration; nothing else needs to change.

Exit codes (one policy for every command, :func:`main`): 0 success; 1 a check failed
(``verify``) or some runs of a study failed (``sweep``); 2 invalid input (the message is
printed as ``error: ...`` without a traceback); 3 the run went unstable (diagnosis
printed); 130 interrupted (Ctrl-C: one line saying what is kept and, for ``run`` and
``sweep``, the command that resumes). Set ``FIBREDYN_TRACEBACK=1`` to get the traceback of an input
error as well.

Every command that computes takes ``--threads N`` (Numba threads, 1 to
``NUMBA_NUM_THREADS``). ``run`` and ``generate`` refuse an output folder that is not
empty unless ``--resume`` (``run``) or ``--overwrite`` is given.
"""

from __future__ import annotations

import argparse
import os
import shlex
import signal
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fibredyn import __version__, interrupt
from fibredyn._kernel_cache import cold as kernel_cache_cold
from fibredyn.errors import ConfigError, FibredynError, InstabilityError
from fibredyn.threads import max_threads
from fibredyn.threads import set_threads as _set_threads_policy

__all__ = ["COMMANDS", "Command", "command", "build_parser", "main", "check_threads",
           "set_threads"]

#: The paper's numerical means (Table 2), shown next to a run's summary.
PAPER_TABLE2 = {"max_force_mN": 0.141, "total_failure_strain": 1.04}


@dataclass(frozen=True)
class Command:
    """One subcommand: ``add_arguments(parser)`` then ``run(args) -> exit code``."""

    name: str
    help: str
    description: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    #: pass unknown arguments through to ``run`` as ``args.extra`` (``verify``)
    pass_through: bool = False


#: name → Command, in the order shown by ``fibredyn --help``
COMMANDS: dict[str, Command] = {}


def command(name: str, help: str, description: str | None = None,
            pass_through: bool = False) -> Callable:
    """Decorator registering ``run(args)``; the decorated function's ``arguments``
    attribute (set with :func:`arguments`) adds the parser arguments."""
    def deco(fn: Callable[[argparse.Namespace], int]) -> Callable:
        add = getattr(fn, "_add_arguments", lambda p: None)
        COMMANDS[name] = Command(name, help, description or help, add, fn, pass_through)
        return fn
    return deco


def arguments(add: Callable[[argparse.ArgumentParser], None]) -> Callable:
    """Attach an argument-adding function to a command function (use below @command)."""
    def deco(fn: Callable) -> Callable:
        fn._add_arguments = add  # type: ignore[attr-defined]
        return fn
    return deco


def _qs_limit() -> float:
    """The quasi-static limit of the kinetic/internal energy ratio (case.py)."""
    from fibredyn.case import QUASI_STATIC_LIMIT

    return QUASI_STATIC_LIMIT


def _eprint(*a: Any) -> None:
    print(*a, file=sys.stderr, flush=True)


# ============================================================================ threads
def check_threads(n: Any, flag: str = "--threads") -> int:
    """``n`` as a valid Numba thread count (1 … ``NUMBA_NUM_THREADS``), else a
    :class:`ConfigError` naming the flag, the value and the allowed range."""
    top = max_threads()
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= top:
        raise ConfigError(f"{flag} {n}: allowed 1 to {top} (NUMBA_NUM_THREADS; set that "
                          "variable before starting fibredyn to allow more)")
    return n


def set_threads(n: int) -> None:
    """Use ``n`` Numba threads for every later run of this process
    (:func:`fibredyn.threads.set_threads`; without ``--threads`` the thread policy
    chooses per model size and free cores)."""
    _set_threads_policy(check_threads(n))


def _threads_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--threads", type=int, metavar="N", default=None,
                   help="Numba threads (1 to NUMBA_NUM_THREADS; default: automatic — one "
                        "thread for small models, larger ones time 1, the free and all "
                        "cores and keep the fastest; also FIBREDYN_THREADS)")


# ============================================================================ shared options
def _config_options(p: argparse.ArgumentParser, out_default: str) -> None:
    p.add_argument("config", nargs="?", metavar="CONFIG",
                   help="case configuration (TOML); default: the paper's case 2")
    p.add_argument("-o", "--out", metavar="DIR", default=out_default,
                   help=f"output folder (default: {out_default})")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="KEY=VALUE",
                   help="override a field, e.g. --set network.n_fibres=12 "
                        "--set test.load=shear (repeatable; VALUE is read as TOML)")
    p.add_argument("--smoke", action="store_true",
                   help="tiny fast case (4 fibres, 40 µm cell, strain 0.25) for a quick check")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bars or stage messages")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the run in a non-empty output folder (its fibredyn files "
                        "are removed first; other files are left)")
    _threads_option(p)


def _resolve_config(args: argparse.Namespace):
    from fibredyn import config as cf

    if getattr(args, "resume", False) and not (args.config or args.overrides or args.smoke):
        from fibredyn.run_folder import RunFolder

        saved = RunFolder(args.out).file("config")
        if not saved.is_file():
            raise ConfigError(f"--resume: {str(saved)!r} does not exist, so there is no "
                              f"run to resume in {str(args.out)!r}; give CONFIG (or --smoke) "
                              "to start one")
        return RunFolder(args.out).saved_config()
    cfg = cf.load_config(args.config) if args.config else cf.CaseConfig()
    user: dict[str, Any] = {}
    for text in args.overrides:
        k, v = cf.parse_override(text)
        user[k] = v
    # the user's --set wins over --smoke's values (an amount key replaces the smoke
    # case's n_fibres), and two amount keys given by the user stay an error
    over = cf.combine_overrides(cf.SMOKE_OVERRIDES if args.smoke else {}, user)
    return cf.apply_overrides(cfg, over) if over else cfg


def _check_out_folder(args: argparse.Namespace) -> None:
    """Refuse a non-empty output folder unless --resume or --overwrite; with
    --overwrite remove the earlier run's files (:meth:`RunFolder.overwrite_names`)."""
    from fibredyn.run_folder import RunFolder

    out = Path(args.out)
    if not out.is_dir() or getattr(args, "resume", False):
        return
    entries = sorted(p.name for p in out.iterdir())
    if not entries:
        return
    if not args.overwrite:
        what = "a fibredyn run" if RunFolder(out).is_run() else \
            f"{len(entries)} entr{'y' if len(entries) == 1 else 'ies'}"
        resume = "--resume to continue or reuse it, " if args.command == "run" else ""
        raise ConfigError(f"output folder {str(out)!r} is not empty (it holds {what}); add "
                          f"{resume}--overwrite to replace it, or choose another -o DIR")
    for name in sorted(RunFolder(out).overwrite_names()):
        p = out / name
        if p.is_file() and not p.is_symlink():
            p.unlink()


def _resume_command(args: argparse.Namespace) -> str:
    """The command that continues an interrupted ``fibredyn run``."""
    return f"fibredyn run -o {shlex.quote(str(args.out))} --resume"


def _log(args: argparse.Namespace) -> Callable[[str], None] | None:
    if args.quiet:
        return None
    return lambda msg: _eprint(f"[fibredyn] {msg}")


# ============================================================================ compile note
#: printed before the stages when the kernels are not in Numba's cache (measured: the
#: deposition of the first run after installing sat at 0/10 for 2:47 on the 2-core VM)
COMPILE_NOTE = ("compiling the Numba kernels (first run after installing: about 3 min on "
                "2 cores; cached for later runs)")


def _compile_note(log: Callable[[str], None] | None) -> None:
    """Say that the kernels compile now (:data:`COMPILE_NOTE`) when the cache is cold
    (:func:`fibredyn._kernel_cache.cold`)."""
    if log is not None and kernel_cache_cold():
        log(COMPILE_NOTE)


# ============================================================================ init
def _init_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("path", nargs="?", default="fibredyn.toml", metavar="PATH",
                   help="file to write (default: fibredyn.toml)")
    p.add_argument("-f", "--force", action="store_true", help="overwrite an existing file")


@command("init", "write a commented configuration with the paper's defaults",
         "Write a commented case configuration (TOML) with the seed paper's case 2 "
         "defaults and the units of every value.")
@arguments(_init_args)
def _cmd_init(args: argparse.Namespace) -> int:
    from fibredyn._files import atomic_output
    from fibredyn.config import default_config_text

    path = Path(args.path)
    if path.exists() and not args.force:
        raise ConfigError(f"{str(path)!r} exists; use --force to overwrite it")
    if path.is_dir():
        raise ConfigError(f"{str(path)!r} is a folder; give a file name")
    text = default_config_text()
    try:
        with atomic_output(path, "w") as fh:
            fh.write(text)
    except OSError as exc:
        raise ConfigError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None
    print(f"wrote {path} (edit it, then: fibredyn run {path} -o DIR)")
    return 0


# ============================================================================ run
def _run_args(p: argparse.ArgumentParser) -> None:
    _config_options(p, "fibredyn-run")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in DIR (its deposition, its test checkpoint) or "
                        "load it if it finished; without CONFIG or --set, DIR/config.toml "
                        "is used")


def _fmt(v: Any, unit: str = "", digits: int = 4) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}g}{(' ' + unit) if unit else ''}"
    return f"{v}{(' ' + unit) if unit else ''}"


def format_summary(result: Any) -> str:
    """One screen: the case, the network, the curve's metrics (with units), timings."""
    cfg, s, t = result.config, result.summary, result.timings
    n_steps = (getattr(result, "counters", None) or {}).get("n_steps", s.get("n_steps", "?"))
    rows = [
        ("case", cfg.name),
        ("network", f"{s.get('n_fibres')} fibres, {s.get('n_elements', '?')} elements, "
                    f"{s.get('n_contacts')} contacts after "
                    f"deposition, {s.get('n_bridging_fibres', '?')} fibres bridging the cut"),
        ("load", f"{s.get('load', cfg.test.load)} at {_fmt(s.get('velocity_m_per_s'), 'm/s')}"
                 f", dt {_fmt(s.get('dt_us'), 'µs', 3)}, {n_steps} steps"),
        ("max force", f"{_fmt(s.get('max_force_mN'), 'mN')} at strain "
                      f"{_fmt(s.get('strain_at_max_force'))}"),
        ("yield strain", _fmt(s.get("yield_strain"))),
        ("total failure strain", _fmt(s.get("total_failure_strain"))
         + ("" if s.get("total_failure_strain") is not None else " (did not fail)")),
        ("fibre breaks", _fmt(s.get("n_breaks"))),
        ("absorbed energy", _fmt(s.get("absorbed_energy_nJ"), "nJ")),
        ("max kinetic/internal", _fmt(s.get("max_kinetic_to_internal_energy"), "", 3)
         + (f"  WARNING: not quasi-static (> {_qs_limit():.0%})"
            if s.get("quasi_static_warning") else f"  (quasi-static: < {_qs_limit():.0%})")),
        ("energy-balance error", _fmt(s.get("final_energy_error"), "", 3)),
    ]
    if cfg.test.load == "tension" and cfg.test.failure:
        rows.append(("paper (Table 2, num.)",
                     f"max force {PAPER_TABLE2['max_force_mN']} mN, total failure strain "
                     f"{PAPER_TABLE2['total_failure_strain']} (mean of 5 realizations)"))
    stages = ", ".join(f"{k} {v:.1f}" for k, v in t.items()
                       if k in ("generate", "deposit", "test", "outputs"))
    rows.append(("wall time", f"{t.get('total', 0.0):.1f} s ({stages} s)"))
    if result.paths:
        any_path = next(iter(result.paths.values()))
        rows.append(("outputs", f"{any_path.parent}/ ({len(result.paths)} files)"))
    w = max(len(k) for k, _ in rows)
    lines = ["", "fibredyn run summary", "-" * 20]
    lines += [f"{k.ljust(w)}  {v}" for k, v in rows]
    return "\n".join(lines)


@command("run", "generate, deposit and test a network (the paper's case 2 by default)",
         "Run a whole case: network generation, deposition, the mechanical test, "
         "analysis and every output file (see fibredyn.case). With no CONFIG the seed "
         "paper's case 2 runs.")
@arguments(_run_args)
def _cmd_run(args: argparse.Namespace) -> int:
    from fibredyn.case import run_case

    cfg = _resolve_config(args)
    _check_out_folder(args)
    log = _log(args)
    if log:
        log(f"output folder: {args.out}"
            + (" (configuration from its config.toml)" if args.resume and not
               (args.config or args.overrides or args.smoke) else ""))
    _compile_note(log)
    res = run_case(cfg, args.out, progress=not args.quiet, resume=args.resume, log=log)
    print(format_summary(res))
    return 0


# ============================================================================ generate
def _generate_args(p: argparse.ArgumentParser) -> None:
    _config_options(p, "fibredyn-network")


@command("generate", "generate and deposit a network (no test)",
         "Generate and deposit the case's network; write network.npz, network.vtu, "
         "network.k, network.json and the pictures into DIR.")
@arguments(_generate_args)
def _cmd_generate(args: argparse.Namespace) -> int:
    from fibredyn.case import generate_case

    cfg = _resolve_config(args)
    _check_out_folder(args)
    log = _log(args)
    _compile_note(log)
    res = generate_case(cfg, args.out, progress=not args.quiet, log=log)
    s = res.stats
    print(f"network: {s.get('n_fibres')} fibres, {s.get('n_segments')} elements, "
          f"{s.get('n_contacts')} contacts ({_fmt(s.get('contacts_per_fibre_mean'), '', 3)} "
          f"per fibre), length density {_fmt(s.get('length_density_um_per_um2'), 'µm/µm²', 3)}"
          f", basis weight {_fmt(s.get('basis_weight_g_per_m2'), 'g/m²', 3)}, thickness "
          f"{_fmt(s.get('thickness_um'), 'µm', 3)}, Hermans (x) {_fmt(s.get('hermans_x'), '', 3)}")
    print(f"wall time {res.timings.get('total', 0.0):.1f} s; outputs in {args.out}/")
    return 0


# ============================================================================ verify
def _verify_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="coarser, faster settings")
    _threads_option(p)
    p.epilog = "Further options are passed to the verification suite (see fibredyn verify " \
               "--list, --case NAME, --notes, --json FILE)."


@command("verify", "run the solver verification suite (table of cases)",
         "Run the solver's verification cases against analytic solutions and print the "
         "table (exit code 1 if any case fails).", pass_through=True)
@arguments(_verify_args)
def _cmd_verify(args: argparse.Namespace) -> int:
    from fibredyn import verify

    argv = (["--quick"] if args.quick else []) + list(getattr(args, "extra", []))
    if "--list" not in argv:
        _compile_note(lambda msg: _eprint(f"[fibredyn] {msg}"))
    return int(verify.main(argv))


# ============================================================================ fit-material
def _fit_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("curve", metavar="CURVE.csv",
                   help="single-fibre tensile curve: columns strain (or elongation) and "
                        "stress (or force), units in the header, e.g. 'stress [MPa]'")
    p.add_argument("--stress-unit", metavar="U", default=None,
                   help="stress unit when the header has none (GPa, MPa, kPa, Pa)")
    p.add_argument("--diameter", type=float, metavar="D", default=None,
                   help="fibre diameter, µm (to turn a force column into stress)")
    p.add_argument("--gauge-length", type=float, metavar="L", default=None,
                   help="gauge length, µm (to turn an elongation column into strain)")
    p.add_argument("--name", default="fitted", help="material name (default: fitted)")
    p.add_argument("--poisson", type=float, default=0.3, help="Poisson's ratio (not fitted)")
    p.add_argument("--density", type=float, default=1.18e-6,
                   help="density, µg/µm³ (not fitted; default 1.18e-6 = 1180 kg/m³)")
    p.add_argument("--piecewise-points", type=int, default=12, metavar="N",
                   help="knots of the piecewise-linear hardening table (default 12)")
    p.add_argument("-o", "--out", metavar="DIR", default=".",
                   help="folder for material.toml and fit.png (default: .)")
    _threads_option(p)


def _material_lines(m: Any) -> list[str]:
    from fibredyn.materials import true_stress_strain

    lines = [f"  E   = {m.youngs_modulus:.6g} GPa", f"  σ_y = {m.yield_stress:.6g} GPa "
             f"(yield strain {m.yield_strain:.5g})"]
    if m.tangent_modulus is not None:
        lines.append(f"  E_t = {m.tangent_modulus:.6g} GPa")
    if m.hardening_table is not None:
        lines.append(f"  hardening table, {len(m.hardening_table)} points (α, σ GPa): "
                     + ", ".join(f"({a:.4g}, {s:.4g})" for a, s in m.hardening_table[:6])
                     + (" ..." if len(m.hardening_table) > 6 else ""))
    if m.failure_strain is not None:
        sf = float(m.engineering_stress(m.failure_strain))
        lines.append(f"  ε_f = {m.failure_strain:.6g} (nominal stress there {sf:.5g} GPa; "
                     f"plastic strain at failure {m.failure_plastic_strain():.5g})")
        pts = [m.yield_strain, m.failure_strain]
        et, st = true_stress_strain(pts, m.engineering_stress(pts))
        lines.append(f"  for information, true (log) strain / true stress: at yield "
                     f"{et[0]:.5g} / {st[0]:.5g} GPa, at failure {et[1]:.5g} / {st[1]:.5g} GPa")
    return lines


@command("fit-material", "fit the elasto-plastic fibre material to a tensile curve",
         "Fit a bilinear (E, σ_y, E_t, ε_f) and a piecewise-linear hardening material "
         "to a single-fibre tensile curve; write material.toml and fit.png.")
@arguments(_fit_args)
def _cmd_fit(args: argparse.Namespace) -> int:
    from fibredyn import fit
    from fibredyn._files import atomic_output, atomic_path

    strain, stress = fit.read_curve(args.curve, stress_unit=args.stress_unit,
                                    diameter=args.diameter, gauge_length=args.gauge_length)
    pw = args.piecewise_points if args.piecewise_points and args.piecewise_points >= 2 else None
    res = fit.fit_bilinear(strain, stress, name=args.name, poisson=args.poisson,
                           density=args.density, piecewise_points=pw)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"output folder {str(out)!r}: {exc.strerror or exc}") from None
    block = res.to_toml_block("bilinear")
    text = ("# Material fitted by `fibredyn fit-material` from "
            f"{Path(args.curve).name}\n"
            "# Nominal (engineering) stress vs engineering strain: the solver's own measures,\n"
            "# used as they are (no conversion). Paste this table into a case config.\n"
            + block)
    if res.piecewise is not None:
        alt = res.to_toml_block("piecewise").splitlines()
        text += ("\n# Alternative: piecewise-linear hardening (replace the table above "
                 "with this one)\n" + "\n".join("# " + ln for ln in alt) + "\n")
    with atomic_output(out / "material.toml", "w") as fh:
        fh.write(text)
    with atomic_path(out / "fit.png", suffix=".png") as tmp:
        fit.plot_fit(strain, stress, res, tmp)

    print(f"fitted {res.n_points} points of {args.curve}")
    print("Measures: the curve is nominal (engineering) stress vs engineering strain, and "
          "these are also the solver's measures (the beam's Biot strain l/L0 − 1 and its "
          "work-conjugate nominal stress): the engineering and solver values below are the "
          "same numbers, no conversion is applied.")
    print("bilinear fit (engineering = solver measures):")
    for ln in _material_lines(res.bilinear):
        print(ln)
    print(f"  error: RMS {res.rms_error:.4g} GPa ({100 * res.rms_relative:.3g} % of max), "
          f"max {res.max_error:.4g} GPa ({100 * res.max_relative:.3g} %); E from "
          f"{res.n_elastic} points, R² = {res.elastic_r2:.6f}")
    if res.piecewise is not None:
        print("piecewise-linear fit (engineering = solver measures):")
        for ln in _material_lines(res.piecewise):
            print(ln)
        print(f"  error: RMS {res.piecewise_rms_error:.4g} GPa, max "
              f"{res.piecewise_max_error:.4g} GPa")
    if res.bilinear.failure_strain is not None:
        import numpy as np

        from fibredyn.single_fibre import single_fibre_test
        sim = single_fibre_test(res.bilinear)
        sel = (strain > 0.0) & (strain < min(res.bilinear.failure_strain, sim["strain"][-1]))
        pred = np.interp(strain[sel], sim["strain"], sim["stress"])
        dev = float(np.max(np.abs(pred - stress[sel])) / np.max(stress))
        br = sim["break_strain"]
        print(f"check: a simulated single-fibre test with the bilinear material follows the "
              f"data within {100 * dev:.3g} % of the peak stress and breaks at strain "
              f"{br if br is None else format(br, '.4g')}")
    print(f"wrote {out / 'material.toml'} and {out / 'fit.png'}")
    return 0


# ============================================================================ plot
def _plot_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", metavar="RUN_DIR", help="folder of one run (fibredyn run -o)")
    p.add_argument("-o", "--out", metavar="DIR", default=None,
                   help="folder for the pictures (default: RUN_DIR itself)")


@command("plot", "redraw the pictures of one run from its files (also while it runs)",
         "Redraw force_strain.png, orientation.png, energies.png, network_views_*.png and "
         "snapshots.png (from the stored ParaView frames) of one run from its files; a run "
         "that is still going or was interrupted is drawn up to its last curve point.")
@arguments(_plot_args)
def _cmd_plot(args: argparse.Namespace) -> int:
    from fibredyn.case import replot_run

    paths, notes = replot_run(args.run_dir, args.out)
    for note in notes:
        print(note)
    where = args.out or args.run_dir
    print(f"drew {len(paths)} picture(s) in {where}/: "
          + ", ".join(sorted(p.name for p in paths.values())))
    return 0


# ============================================================================ studies
def _sweep_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", help="study file (TOML)")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: all cores; 1: in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask distributed cluster (e.g. tcp://host:8786)")
    p.add_argument("--threads", "--threads-per-worker", dest="threads", type=int,
                   default=None, metavar="N",
                   help="Numba threads per run, set in each worker (1 to "
                        "NUMBA_NUM_THREADS; default 1 with several workers, the automatic "
                        "choice with --workers 1)")
    p.add_argument("--experiment", nargs="+", action="extend", default=[], metavar="CSV",
                   help="measured force–strain curves to compare with (strain, force); "
                        "default: the study file's study.experiment")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


@command("sweep", "run a study: realizations and parameter sweeps of a case",
         "Run a study (realizations and parameter grid) into DIR; rerun to resume. Exit "
         "code 1 if some runs failed (listed).")
@arguments(_sweep_args)
def _cmd_sweep(args: argparse.Namespace) -> int:
    from fibredyn.experiment import load_curves
    from fibredyn.study import ReportResult, load_study, run_study

    study = load_study(args.study)
    exp = load_curves(args.experiment) if args.experiment else None  # fail before running
    n = len(study.runs())
    _eprint(f"study {study.name!r}: {len(study.points)} point(s) × {len(study.seeds)} "
            f"seed(s) = {n} run(s) -> {args.out}")
    if not (args.scheduler or args.no_progress or getattr(args, "run_fn", None)):
        _compile_note(lambda msg: _eprint(f"[fibredyn] {msg}"))  # the local workers compile
    res = run_study(study, args.out, workers=args.workers, scheduler=args.scheduler,
                    progress=not args.no_progress, threads_per_worker=args.threads,
                    experiment=exp, run_fn=getattr(args, "run_fn", None))
    rep = res.report or ReportResult(res.out_dir, res.table, res.summary,
                                     files=res.files, notes=res.notes)
    print(rep.text())
    for extra in res.notes:
        if extra not in rep.notes:
            print(extra)
    if len(res.table) and res.table["warnings"].notna().any():
        n_w = int(res.table["warnings"].notna().sum())
        print(f"\n{n_w} run(s) emitted warnings (column 'warnings' of "
              f"{res.out_dir / 'results.csv'})")
    print(f"\n{res.n_finished}/{res.n_runs} runs finished ({res.n_skipped} from before, "
          f"{res.n_run} run now, {res.wall_s:.1f} s); {res.n_failed} failed. Output: {res.out_dir}")
    if res.n_failed:
        fails = res.table[res.table["status"] == "failed"]
        for _, r in fails.iterrows():
            _eprint(f"  failed {r['run_id']}: {r['error']}  "
                    f"(see {res.out_dir / 'runs' / r['run_id'] / 'error.txt'})")
        return 1
    return 0


def _report_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", help="study output directory")
    p.add_argument("--experiment", nargs="+", action="extend", default=[], metavar="CSV",
                   help="measured force–strain curves to compare with (strain, force); "
                        "default: the study file's study.experiment")


@command("report", "rebuild a study's tables and plots",
         "Rebuild a study's tables (results.csv, table.csv, fits.csv) and plots (Fig. 8 "
         "per point, Fig. 9 with a measured curve, metrics and power laws against the "
         "parameters) from its finished runs.")
@arguments(_report_args)
def _cmd_report(args: argparse.Namespace) -> int:
    from fibredyn.study import report

    rep = report(args.dir, experiment=args.experiment or None)
    print(rep.text())
    counts = rep.table["status"].value_counts().to_dict() if len(rep.table) else {}
    print("\nruns: " + ", ".join(f"{v} {k}" for k, v in counts.items()))
    print("written: " + ", ".join(p.name for p in rep.files))
    return 0


# ============================================================================ main
def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with one subparser per entry of :data:`COMMANDS`."""
    ap = argparse.ArgumentParser(
        prog="fibredyn",
        description="Explicit 3D finite-element simulation of nanofibre networks "
                    "(units: µm, µs, µg → mN, GPa, nJ; velocities m/s).",
        epilog="Run 'fibredyn COMMAND --help' for the options of a command.")
    ap.add_argument("--version", action="version", version=f"fibredyn {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    for cmd in COMMANDS.values():
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.description)
        cmd.add_arguments(p)
        p.set_defaults(_command=cmd)
    return ap


def _input_error_types() -> tuple[type[BaseException], ...]:
    types_: list[type[BaseException]] = [FibredynError, ConfigError, ValueError]
    for mod, name in (("fibredyn.fit", "CurveError"),
                      ("fibredyn.io.network_file", "NetworkFileError"),
                      ("fibredyn.io.lsdyna", "KeywordError")):
        try:
            module = __import__(mod, fromlist=[name])
            types_.append(getattr(module, name))
        except Exception:  # noqa: BLE001 - optional modules
            pass
    return tuple(types_)


def _print_instability(exc: InstabilityError, out: str | None) -> None:
    _eprint(f"error: {exc}")
    diag = getattr(exc, "diagnosis", None) or {}
    if diag:
        _eprint("diagnosis:")
        for k, v in diag.items():
            if k == "what":
                continue
            _eprint(f"  {k}: {v}")
    if out:
        _eprint(f"the curve so far and manifest.json (finished: false) are in {out}/")
    _eprint("hints: a slower frame (test.velocity below the default frame speed, 20 m/s "
            "from a 100 µm cell on, or a lower test.strain_rate), a lower contact penalty_scale, a higher test.damping, or "
            "a smaller test.safety")


def _show_warning(message: Warning | str, category: type[Warning], filename: str,
                  lineno: int, file: Any = None, line: str | None = None) -> None:
    """Warnings as one ``warning: ...`` line (no source line) while a command runs."""
    _eprint(f"warning: {message}")


def _interrupted(args: argparse.Namespace, seconds: float) -> None:
    """The one line printed after Ctrl-C (a second Ctrl-C while it is printed is
    ignored)."""
    try:
        old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        old = None
    try:
        out = getattr(args, "out", None)
        if args.command == "sweep":
            from fibredyn.study.folder import n_finished_runs

            _eprint(f"interrupted: queued runs cancelled, {n_finished_runs(Path(str(out)))} "
                    f"finished run(s) kept in {out}; resume with: fibredyn sweep "
                    f"{shlex.quote(args.study)} -o {shlex.quote(str(out))}")
            return
        from fibredyn.run_folder import RunFolder

        folder = RunFolder(str(out)) if out else None
        if args.command == "run" and folder is not None and folder.has("config"):
            hint = f"; finished stages are kept, continue with: {_resume_command(args)}"
        elif args.command in ("run", "generate") and folder is not None:
            hint = (f"; {out}/manifest.json records it; start again with --overwrite"
                    if folder.has("manifest") else "")
        else:
            hint = ""
        _eprint(f"interrupted after {seconds:.1f} s{hint}")
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)


def main(argv: Sequence[str] | None = None, **settings: Any) -> int:
    """Entry point of the ``fibredyn`` console script; returns the exit code.

    ``settings``: further attributes of the parsed arguments for Python callers (e.g.
    ``run_fn`` of ``sweep``, which replaces run_case in tests)."""
    ap = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args, extra = ap.parse_known_args(argv)
    cmd: Command | None = getattr(args, "_command", None)
    if cmd is None:
        ap.print_help()
        return 0 if not argv else 2
    if extra and not cmd.pass_through:
        ap.parse_args(argv)  # prints the usual "unrecognized arguments" error, exits 2
    args.extra = extra
    args.command = cmd.name
    for key, value in settings.items():
        setattr(args, key, value)
    debug = os.environ.get("FIBREDYN_TRACEBACK", "") not in ("", "0")
    t0 = time.perf_counter()
    interrupt.install()
    try:
        if getattr(args, "threads", None) is not None:
            set_threads(args.threads)
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            rc = int(cmd.run(args))
        interrupt.check()  # a Ctrl-C swallowed where no step loop saw it
        return rc
    except KeyboardInterrupt:
        _interrupted(args, time.perf_counter() - t0)
        interrupt.reset()
        return 130
    except InstabilityError as exc:
        if debug:
            raise
        _print_instability(exc, getattr(args, "out", None))
        return 3
    except _input_error_types() as exc:
        if debug:
            raise
        msg = str(exc) or type(exc).__name__
        _eprint(f"error: {msg}")
        return 2
    except OSError as exc:
        if debug:
            raise
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        _eprint(f"error: {exc.strerror or exc}{where}")
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
