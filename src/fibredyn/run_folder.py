"""The folder of one run: its file names, its manifest, reading its tables back, and
what a resume can reuse of it.

:class:`RunFolder` is the one place that names the files of a run folder (every name
and unit is listed in docs/outputs.md; :data:`FILES` maps the keys of
``CaseResult.paths`` to them). :class:`Manifest` is ``manifest.json`` (rewritten
atomically after every change: ``finished`` false until the very end, ``status``
running / finished / failed / interrupted). :meth:`RunFolder.resume_state` says what a
``resume`` can reuse (:class:`ResumeState`), :meth:`RunFolder.stored_run` reads a
finished run back (:class:`StoredRun`). :func:`read_curve` / :func:`read_breaks` read
``curve.csv`` / ``breaks.csv`` (also of earlier versions and of runs still going);
:func:`curve_frame` / :func:`breaks_frame` build those tables from a test's results.

The files (one folder per run)
------------------------------
=============================  ==========================================================
``config.toml``                the resolved configuration (every value written out)
``manifest.json``              fibredyn version, seed, stage timings, machine, start/end
                               time, ``finished`` (false until the very end), ``status``
                               (running / finished / failed / interrupted), ``error``
``network_initial.npz``        generated network (before deposition)
``network.npz``                deposited network (the test's stress-free reference)
``network.vtu``                deposited network for ParaView
``network.k``                  LS-DYNA keyword deck of the deposited network
``tensile_test.k``             the whole test as a runnable LS-DYNA deck (docs/lsdyna.md)
``network.json``               :func:`~fibredyn.network.stats.network_stats` of the
                               deposited network (unit in each key, e.g.
                               ``basis_weight_g_per_m2``), contacts counted per crossing
``network_views_*.png``        planar (x–z) and vertical (x–y) views (paper Figs 2–3)
``curve.csv``                  strain, force_mN, breaks (cumulative), energies (nJ),
                               hermans_x, n_active_contact_pairs, time_us, energy_error,
                               eroded_elements, break_sites, grip_breaks (cumulative
                               counts), eroded_length_um (rewritten every 10 s while the
                               test runs)
``breaks.csv``                 strain, time_us, fibre, element, x_um, y_um, z_um, grip, ...
``summary.json``               the test's metrics + n_fibres, n_contacts (fibre–fibre
                               contacts of the deposited network), quasi_static_warning;
                               the solver's counters (steps, neighbour-list builds) are
                               in manifest.json ``counters``
``force_strain.png``           the curve with the breaks marked
``snapshots.png``              x–z structure at ``test.snapshot_strains`` and the final
                               state, stress-coloured on a fixed range, with the frame
``paper_figure.png``           the seed paper's Fig. 5 / Fig. 6 for this run (curve,
                               structures at the paper's strains, reorientation)
``orientation.png``            Hermans parameter vs strain
``energies.png``               energies and the kinetic/internal energy ratio
``fields.pvd``, ``fields_XXXX.vtu``  ParaView series; the pvd "time" is the engineering
                               strain; cell data axial_stress_GPa, axial_force_mN,
                               axial_strain, plastic_strain, broken; point data
                               displacement (µm, from the deposited reference)
=============================  ==========================================================

Besides them, while a run goes: ``test_checkpoint.npz`` (the test's state, every
``output.checkpoint_every_us``) and ``deposit_checkpoint.npz`` (the active-set
deposition's), both removed when their stage finishes.

Used by :mod:`fibredyn.case` (the pipeline), :mod:`fibredyn.cli` and the study
(:mod:`fibredyn.study.folder`, :mod:`fibredyn.study.worker`).
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from fibredyn import __version__, interrupt
from fibredyn._files import now_iso, read_json, write_atomic, write_json
from fibredyn.errors import ConfigError, InstabilityError

if TYPE_CHECKING:
    from fibredyn.config import CaseConfig
    from fibredyn.network.types import Network

__all__ = ["FILES", "RESULT_FILES", "OVERWRITE_PATTERNS", "CHECKPOINT_NAME",
           "DEPOSIT_CHECKPOINT_NAME", "CURVE_COLUMNS", "CURVE_NAMES", "BREAK_COLUMNS",
           "BREAK_NAMES", "COUNTER_NAMES", "RunFolder", "Manifest", "ResumeState",
           "StoredRun", "machine_info", "curve_frame", "breaks_frame", "read_curve",
           "read_breaks", "summary_record", "write_csv"]

#: the files of a run folder: key (as in ``CaseResult.paths``) → name (docs/outputs.md);
#: besides them ``network_views_<which>.png`` (:meth:`RunFolder.views`) and the ParaView
#: frames ``fields_XXXX.vtu`` (:meth:`RunFolder.frame`)
FILES = {
    "config": "config.toml",
    "manifest": "manifest.json",
    "network_initial": "network_initial.npz",
    "network": "network.npz",
    "network_vtu": "network.vtu",
    "network_k": "network.k",
    "tensile_test_k": "tensile_test.k",
    "network_json": "network.json",
    "curve": "curve.csv",
    "breaks": "breaks.csv",
    "summary": "summary.json",
    "force_strain": "force_strain.png",
    "snapshots": "snapshots.png",
    "paper_figure": "paper_figure.png",
    "orientation": "orientation.png",
    "energies": "energies.png",
    "fields_pvd": "fields.pvd",
    "network_views_initial": "network_views_initial.png",
    "network_views_deposited": "network_views_deposited.png",
    "test_checkpoint": "test_checkpoint.npz",
    "deposit_checkpoint": "deposit_checkpoint.npz",
}
#: the files a finished run may hold (not the checkpoints, removed when it finishes)
RESULT_FILES = tuple(k for k in FILES if not k.endswith("_checkpoint"))
#: the files of generation and deposition (reused by a resume)
NETWORK_FILES = ("network_initial", "network", "network_vtu", "network_k", "tensile_test_k",
                 "network_json", "network_views_initial", "network_views_deposited")
#: a finished run is loaded by a resume only when these are all there
FINISHED_NEEDS = ("curve", "breaks", "summary", "network", "network_initial")
#: the mechanical test's checkpoint (removed when the run finishes)
CHECKPOINT_NAME = FILES["test_checkpoint"]
#: the deposition's checkpoint
DEPOSIT_CHECKPOINT_NAME = FILES["deposit_checkpoint"]
#: files a run or generate writes besides those named in its manifest (``fibredyn run
#: --overwrite`` removes these and the manifest's; other files in the folder stay)
OVERWRITE_PATTERNS = (*FILES.values(), "*checkpoint*.npz", "network*.npz", "network*.vtu",
                      "*.png", "fields_*.vtu")

#: leading columns of curve.csv (further curve columns, e.g. biaxial ones, follow);
#: every name and unit in docs/outputs.md
CURVE_COLUMNS = ("strain", "force_mN", "breaks", "kinetic_nJ", "strain_energy_nJ",
                 "plastic_work_nJ", "external_work_nJ", "contact_energy_nJ",
                 "friction_work_nJ", "hermans_x", "n_active_contact_pairs", "time_us",
                 "energy_error")
#: the test's curve keys → their curve.csv names (also applied to files of earlier
#: versions when they are read back)
CURVE_NAMES = {"hermans": "hermans_x", "n_contacts": "n_active_contact_pairs"}
#: leading columns of breaks.csv
BREAK_COLUMNS = ("strain", "time_us", "fibre", "element", "x_um", "y_um", "z_um")
#: break-event keys → their breaks.csv names (earlier versions wrote x, y, z)
BREAK_NAMES = {"time": "time_us", "x": "x_um", "y": "y_um", "z": "z_um"}
#: the test summary's internal counters: written to manifest.json ("counters"), not to
#: summary.json (key in the test's summary → name in the manifest)
COUNTER_NAMES = {"n_steps": "n_steps",
                 "n_contact_pairs": "n_active_contact_pairs_at_start",
                 "contact_list_builds": "contact_list_builds",
                 "contact_list_partial_updates": "contact_list_partial_updates"}
#: summary keys of earlier versions that were second names of a quantity
_SUMMARY_DUPLICATES = ("n_contacts_deposited",)
#: the configuration sections a reused deposition must share with the new run
DEPOSITION_SECTIONS = ("network", "material", "contact", "deposition")
#: the further sections a finished run must share to be loaded instead of rerun
TEST_SECTIONS = ("section", "test", "output")


# ============================================================================ tables
def write_csv(path: Path, df: pd.DataFrame) -> Path:
    """A table as CSV, atomically (no index, ``\\n`` line ends)."""
    return write_atomic(path, lambda fh: df.to_csv(fh, index=False, lineterminator="\n"))


def curve_frame(curve: Mapping[str, Any]) -> pd.DataFrame:
    """curve.csv's table from the test's curve (or rows of an earlier file): names
    of :data:`CURVE_NAMES`, :data:`CURVE_COLUMNS` first."""
    named = {CURVE_NAMES.get(k, k): v for k, v in curve.items()}
    cols = [c for c in CURVE_COLUMNS if c in named] + \
        [c for c in named if c not in CURVE_COLUMNS]
    df = pd.DataFrame({c: np.asarray(named[c]) for c in cols})
    for c in ("breaks", "n_active_contact_pairs", "eroded_elements", "break_sites",
              "grip_breaks"):
        if c in df:
            df[c] = df[c].astype(np.int64)
    return df


def rows_frame(rows: list[dict]) -> pd.DataFrame:
    """:func:`curve_frame` of curve rows (dicts of one output point each)."""
    return curve_frame({k: [r[k] for r in rows] for k in rows[0]})


def breaks_frame(breaks: list[dict]) -> pd.DataFrame:
    """breaks.csv's table from the break events: names of :data:`BREAK_NAMES`,
    :data:`BREAK_COLUMNS` first."""
    rows = []
    for b in breaks:
        named = {BREAK_NAMES.get(k, k): v for k, v in b.items()}
        r = {c: named.get(c) for c in BREAK_COLUMNS}
        r.update((k, v) for k, v in named.items() if k not in r)
        rows.append(r)
    return pd.DataFrame(rows, columns=None if rows else list(BREAK_COLUMNS))


def _read_table(path: Path) -> pd.DataFrame:
    """A CSV written by a run, also one cut short (a copy taken while it was written):
    unreadable lines are skipped and a last row with missing values is dropped."""
    try:
        df = pd.read_csv(path, on_bad_lines="skip")
    except pd.errors.EmptyDataError:
        return pd.DataFrame()
    if len(df) and df.iloc[-1].isna().any():
        df = df.iloc[:-1]
    return df


def read_curve(path: str | os.PathLike) -> pd.DataFrame:
    """A run's ``curve.csv`` with the current column names (files of earlier versions,
    and files of a run still going or killed, included)."""
    df = _read_table(Path(path))
    df = df.rename(columns={k: v for k, v in CURVE_NAMES.items() if v not in df.columns})
    for c in ("strain", "force_mN"):
        if c in df:
            df[c] = pd.to_numeric(df[c], errors="coerce")
    if "strain" in df:
        df = df[np.isfinite(df["strain"].to_numpy(dtype=np.float64))]
    return df.reset_index(drop=True)


def read_breaks(path: str | os.PathLike) -> pd.DataFrame:
    """A run's ``breaks.csv`` with the current column names (``x, y, z`` of earlier
    versions become ``x_um, y_um, z_um``)."""
    df = _read_table(Path(path))
    if not len(df.columns):
        return pd.DataFrame(columns=list(BREAK_COLUMNS))
    return df.rename(columns={k: v for k, v in BREAK_NAMES.items() if v not in df.columns})


def summary_record(test_summary: Mapping[str, Any]) -> tuple[dict, dict]:
    """(summary.json, manifest counters) from the test's summary: each quantity once,
    the solver's counters (:data:`COUNTER_NAMES`) apart."""
    summary = {k: v for k, v in test_summary.items()
               if k not in COUNTER_NAMES and k not in _SUMMARY_DUPLICATES}
    counters = {COUNTER_NAMES[k]: v for k, v in test_summary.items() if k in COUNTER_NAMES}
    return summary, counters


# ============================================================================ manifest
def machine_info() -> dict[str, Any]:
    """Platform, CPU count and the versions that matter for reproducing a run."""
    info: dict[str, Any] = {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor() or None,
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "pandas": pd.__version__,
    }
    try:
        import numba

        info["numba"] = numba.__version__
        info["numba_threads"] = int(numba.get_num_threads())
    except Exception:  # noqa: BLE001 - informational only
        info["numba"] = None
    try:
        import scipy

        info["scipy"] = scipy.__version__
    except Exception:  # noqa: BLE001
        info["scipy"] = None
    return info


class Manifest:
    """manifest.json of a run (``folder`` None: kept in memory only), rewritten
    atomically after every change."""

    def __init__(self, folder: RunFolder | None, cfg: CaseConfig, kind: str) -> None:
        self.path = None if folder is None else folder.file("manifest")
        self.data: dict[str, Any] = {
            "fibredyn_version": __version__,
            "kind": kind,
            "case": cfg.name,
            "seed": cfg.network.seed,
            "config": FILES["config"],
            "started": now_iso(),
            "ended": None,
            "finished": False,
            "status": "running",
            "error": None,
            "stages": {},
            "timings_s": {},
            "machine": machine_info(),
            "warnings": [],
            "counters": {},
            "files": [],
        }

    def stage(self, name: str, seconds: float, **extra: Any) -> None:
        """A stage done: recorded, written; a swallowed Ctrl-C stops here."""
        self.data["stages"][name] = {"done": True, "wall_s": seconds, **extra}
        self.data["timings_s"][name] = seconds
        self.write()
        interrupt.check()  # the stage is kept; a swallowed Ctrl-C stops before the next

    def write(self) -> None:
        if self.path is not None:
            write_json(self.path, self.data)

    def fail(self, exc: BaseException, timings: dict[str, float],
             paths: dict[str, Path]) -> None:
        """The run stopped with ``exc``: status failed / interrupted, the error and
        (an instability) its diagnosis recorded."""
        d = self.data
        d["finished"] = False
        d["ended"] = now_iso()
        d["status"] = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
        d["error"] = "interrupted (KeyboardInterrupt)" if isinstance(exc, KeyboardInterrupt) \
            else f"{type(exc).__name__}: {exc}"
        if isinstance(exc, InstabilityError):
            d["diagnosis"] = exc.diagnosis
        d["timings_s"] = dict(timings)
        d["files"] = sorted(p.name for p in paths.values())
        with contextlib.suppress(Exception):
            self.write()

    def finish(self, timings: dict[str, float], paths: dict[str, Path]) -> None:
        """The run finished: ``finished: true``, the files written listed."""
        d = self.data
        d["timings_s"] = dict(timings)
        d["ended"] = now_iso()
        d["finished"] = True
        d["status"] = "finished"
        d["files"] = sorted({p.name for p in paths.values()} | {FILES["manifest"]})
        self.write()


# ============================================================================ the folder
@dataclass
class ResumeState:
    """What a resume can reuse of a folder: ``kind`` "none", "finished" (load the run)
    or "deposited" (reuse generation and deposition); ``manifest`` the old manifest;
    ``same_test`` whether the test options are unchanged (its checkpoint may be
    continued)."""

    kind: str
    manifest: dict = field(default_factory=dict)
    same_test: bool = False


@dataclass
class StoredRun:
    """A finished run read back from its folder (:meth:`RunFolder.stored_run`)."""

    network: Network
    deposited: Network
    curve: pd.DataFrame
    breaks: pd.DataFrame
    summary: dict
    counters: dict
    stats: dict
    paths: dict[str, Path]
    timings: dict[str, float]
    warnings: list[str]


def _differing(a: CaseConfig, b: CaseConfig, names: tuple[str, ...]) -> list[str]:
    """Dotted keys that differ between ``a`` and ``b`` in the given sections."""
    diff = []
    for n in names:
        da, db = getattr(a, n).model_dump(), getattr(b, n).model_dump()
        for k in sorted(set(da) | set(db)):
            if da.get(k) != db.get(k):
                diff.append(f"{n}.{k}")
    return diff


class RunFolder:
    """The output folder of one run (``fibredyn run -o DIR``, a study's
    ``runs/<run_id>``): the names of its files, reading its manifest, what a resume
    can reuse and the checkpoints."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)

    def __repr__(self) -> str:
        return f"RunFolder({str(self.path)!r})"

    @classmethod
    def prepare(cls, out_dir: str | os.PathLike) -> RunFolder:
        """The folder ``out_dir``, created if needed (ConfigError if it cannot be)."""
        out = Path(out_dir)
        if out.exists() and not out.is_dir():
            raise ConfigError(f"output folder {str(out)!r} exists and is not a folder")
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"output folder {str(out)!r} cannot be created: "
                              f"{exc.strerror or exc}") from None
        return cls(out)

    # ------------------------------------------------------------------ names
    def file(self, key: str) -> Path:
        """The path of the file ``key`` of :data:`FILES`."""
        return self.path / FILES[key]

    def has(self, key: str) -> bool:
        return self.file(key).is_file()

    def views(self, which: str) -> Path:
        """``network_views_<which>.png`` (which: initial / deposited)."""
        return self.path / f"network_views_{which}.png"

    def frame(self, k: int) -> Path:
        """The ParaView frame ``fields_XXXX.vtu`` number ``k``."""
        return self.path / f"fields_{k:04d}.vtu"

    def frames(self) -> list[Path]:
        """The ParaView frames in the folder, in order."""
        return sorted(self.path.glob("fields_*.vtu"))

    def present(self, keys: tuple[str, ...] = RESULT_FILES) -> dict[str, Path]:
        """key → path of the files of ``keys`` that are in the folder."""
        return {k: self.file(k) for k in keys if self.has(k)}

    def overwrite_names(self) -> set[str]:
        """The names of an earlier run's files in the folder (those its manifest
        lists and those of :data:`OVERWRITE_PATTERNS`), for ``--overwrite``."""
        names: set[str] = set()
        with contextlib.suppress(OSError, ValueError, TypeError, AttributeError):
            listed = json.loads(self.file("manifest").read_text(encoding="utf-8")).get("files")
            names |= {n for n in listed if isinstance(n, str) and Path(n).name == n}
        for pattern in OVERWRITE_PATTERNS:
            names |= {p.name for p in self.path.glob(pattern)}
        return names

    # ------------------------------------------------------------------ manifest
    def is_run(self) -> bool:
        """Whether the folder holds a run (a manifest)."""
        return self.file("manifest").is_file()

    def manifest(self) -> dict[str, Any]:
        """The manifest ({} when missing or unreadable)."""
        man = read_json(self.file("manifest"))
        return man if isinstance(man, dict) else {}

    def finished(self) -> bool:
        """The run finished: its manifest says so and its summary.json is readable."""
        return (self.manifest().get("finished") is True
                and isinstance(read_json(self.file("summary")), dict))

    # ------------------------------------------------------------------ resume
    def saved_config(self) -> CaseConfig:
        """The run's ``config.toml`` (ConfigError if missing or invalid). Its
        ``[contact]`` table lists every value; a folder written before
        ``contact.friction_moments`` existed (2026-12-24) ran with every friction moment,
        so there the missing key reads as ``"full"``, not as today's default."""
        import tomllib

        from fibredyn.config import apply_overrides, load_config

        path = self.file("config")
        cfg = load_config(path)
        try:
            contact = tomllib.loads(path.read_text(encoding="utf-8")).get("contact", {})
        except (OSError, ValueError):
            return cfg
        if isinstance(contact, dict) and "damping_ratio" in contact \
                and "friction_moments" not in contact:
            cfg = apply_overrides(cfg, {"contact.friction_moments": "full"})
        return cfg

    def resume_state(self, cfg: CaseConfig) -> ResumeState:
        """What a run of ``cfg`` resumed in this folder can reuse; ConfigError when the
        folder holds a run of another configuration (or an unreadable one)."""
        mpath = self.file("manifest")
        if not mpath.is_file():
            return ResumeState("none")
        try:
            old = json.loads(mpath.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ConfigError(f"resume: {str(mpath)!r} cannot be read ({exc}); start a new "
                              "run without --resume") from None
        if not isinstance(old, dict):
            raise ConfigError(f"resume: {str(mpath)!r} is not a manifest")
        try:
            old_cfg = self.saved_config()
        except ConfigError as exc:
            msg = f"resume: the folder's config.toml is not usable: {exc}"
            raise ConfigError(msg) from None
        diff = _differing(cfg, old_cfg, DEPOSITION_SECTIONS)
        if diff:
            raise ConfigError(
                f"resume: {str(self.path)!r} holds a run of another configuration (differs "
                f"in {', '.join(diff)}); to continue that run give no CONFIG and no --set "
                "(fibredyn run -o DIR --resume uses DIR/config.toml), or use a new output "
                "folder")
        full = _differing(cfg, old_cfg, TEST_SECTIONS)
        if old.get("finished") is True and old.get("kind") == "run" \
                and all(self.has(k) for k in FINISHED_NEEDS):
            if not full:
                return ResumeState("finished", old)
            # a rerun of the test would replace the finished results: refused
            raise ConfigError(
                f"resume: {str(self.path)!r} holds a finished run, and this configuration "
                f"differs in {', '.join(full)}: its test would run again and replace the "
                "finished results. Give no CONFIG and no --set to load that run "
                "(fibredyn run -o DIR --resume), or use a new output folder for the new "
                "test (its deposition is then done again: the same network and deposition "
                "settings give the same mat)")
        stages = old.get("stages") or {}
        if isinstance(stages, dict) and isinstance(stages.get("deposit"), dict) \
                and stages["deposit"].get("done") \
                and self.has("network") and self.has("network_initial"):
            try:
                same = cfg.to_tensile_options() == old_cfg.to_tensile_options()
            except ConfigError:
                same = False
            return ResumeState("deposited", old, bool(same))
        return ResumeState("none", old)

    def stored_run(self, manifest: dict) -> StoredRun:
        """The finished run in the folder (``manifest``: its manifest)."""
        from fibredyn.io.network_file import load_network, read_network_json

        summary, counters = summary_record(
            json.loads(self.file("summary").read_text(encoding="utf-8")))
        counters.update(manifest.get("counters") or {})
        stats = read_network_json(self.file("network_json")) if self.has("network_json") \
            else {}
        paths = self.present()
        for f in self.frames():
            paths[f.stem] = f
        timings = {k: float(v) for k, v in (manifest.get("timings_s") or {}).items()
                   if isinstance(v, (int, float))}
        return StoredRun(load_network(self.file("network_initial")),
                         load_network(self.file("network")), read_curve(self.file("curve")),
                         read_breaks(self.file("breaks")), summary, counters, stats, paths,
                         timings, list(manifest.get("warnings") or []))

    def checkpoint_rows(self) -> list[dict] | None:
        """The curve rows stored in the test's checkpoint (None if there is none or it
        cannot be read)."""
        from fibredyn.io.checkpoint import CheckpointError, load_checkpoint

        path = self.file("test_checkpoint")
        if not path.is_file():
            return None
        try:
            _, meta = load_checkpoint(path)
            curve = meta["tensile"]["curve"]
            n = len(curve["strain"])
            return [{k: v[i] for k, v in curve.items()} for i in range(n)]
        except (CheckpointError, KeyError, TypeError, IndexError):
            return None

    def remove_checkpoint(self) -> None:
        """Remove the test's checkpoint (the run finished, or it is stale)."""
        with contextlib.suppress(OSError):
            self.file("test_checkpoint").unlink()
