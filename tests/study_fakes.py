"""Stand-ins for run_case in the study tests (test_study.py): module level, so that
spawned pool workers can import them, and light: this module imports neither pandas
nor pytest nor fibredyn, so a worker starts in about a second less (each pool start
counts in the default suite)."""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np


def _write_curve(path: Path, strain: np.ndarray, force: np.ndarray) -> None:
    """curve.csv as run_case writes it (strain, force_mN, breaks; shortest round-trip
    float text, as pandas writes it)."""
    rows = "".join(f"{float(e)!r},{float(v)!r},0\n" for e, v in zip(strain, force, strict=True))
    path.write_text("strain,force_mN,breaks\n" + rows, encoding="utf-8")


def _log_call(run_dir: Path) -> None:
    # <out>/runs/<id>/ -> <out>/calls.log, one line per call (O_APPEND: safe across processes)
    with open(run_dir.parent.parent / "calls.log", "a", encoding="utf-8") as fh:
        fh.write(run_dir.name + "\n")


def fake_run(cfg, out_dir, progress=False):
    """A deterministic stand-in for run_case: a curve from seed and diameter."""
    out = Path(out_dir)
    _log_call(out)
    seed = cfg.network.seed
    d = cfg.network.diameter if isinstance(cfg.network.diameter, float) else 0.5
    s = np.linspace(0.0, 1.0 + 0.05 * seed, 80)
    f = (0.1 + 0.01 * seed) * d * np.sin(np.pi * s / s[-1]) ** 2
    f[-8:] = 0.0
    _write_curve(out / "curve.csv", s, f)
    summary = {"max_force_mN": float(f.max()), "strain_at_max_force": float(s[f.argmax()]),
               "yield_strain": 0.04 + 0.001 * seed, "total_failure_strain": float(s[-8]),
               "n_breaks": seed + 1, "absorbed_energy_nJ": float(np.trapezoid(f, s) * 100),
               "max_kinetic_to_internal_energy": 0.01, "n_fibres": cfg.network.n_fibres,
               "n_contacts": 3}
    (out / "summary.json").write_text(json.dumps(summary))
    (out / "manifest.json").write_text(json.dumps({"finished": True}))
    return None


def flaky_run(cfg, out_dir, progress=False):
    """Fails on seed 1 the first time (as if the study were killed there)."""
    out = Path(out_dir)
    marker = out.parent.parent / f"flaky-{out.name}"
    if cfg.network.seed == 1 and not marker.exists():
        marker.write_text("x")
        _log_call(out)
        (out / "manifest.json").write_text(json.dumps({"finished": False}))
        raise RuntimeError("simulated interruption")
    return fake_run(cfg, out_dir, progress)


def failing_run(cfg, out_dir, progress=False):
    """Always fails on seed 1."""
    if cfg.network.seed == 1:
        _log_call(Path(out_dir))
        raise ValueError("contact blew up at step 123")
    return fake_run(cfg, out_dir, progress)


def dying_run(cfg, out_dir, progress=False):
    """Kills its worker process on seed 1 the first time (like an OOM kill)."""
    out = Path(out_dir)
    marker = out.parent.parent / f"died-{out.name}"
    if cfg.network.seed == 1 and not marker.exists():
        marker.write_text("x")
        os._exit(3)
    return fake_run(cfg, out_dir, progress)


def always_dying_run(cfg, out_dir, progress=False):
    """Kills its worker every time on one run (p000_s001)."""
    if cfg.network.seed == 1 and cfg.network.diameter == 0.4:
        os._exit(3)
    return fake_run(cfg, out_dir, progress)


def warning_run(cfg, out_dir, progress=False):
    warnings.warn("the test is not quasi-static (fake)", UserWarning, stacklevel=1)
    return fake_run(cfg, out_dir, progress)
