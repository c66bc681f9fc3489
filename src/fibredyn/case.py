"""One case end to end: generate → deposit → mechanical test → analysis → outputs.

:func:`run_case` is the Python form of ``fibredyn run``: it takes a
:class:`~fibredyn.config.CaseConfig` and returns a :class:`CaseResult` holding the
networks, the force–strain curve and the breaks as pandas DataFrames, the summary and
the paths of everything written. :func:`generate_case` is ``fibredyn generate``
(generation and deposition only).

Output folder (one per run): its files, their names and the manifest are
:class:`~fibredyn.run_folder.RunFolder`'s (the table is in :mod:`fibredyn.run_folder`).
Every name, with its unit, is listed in docs/outputs.md. ``fibredyn plot DIR``
(:func:`replot_run`) redraws the pictures from these files, also of a run that is
still going or was killed.

Every file is written atomically (temporary file in the folder, then rename), so a
killed run never leaves a half-written file. The manifest is written first with
``finished: false`` and rewritten after every stage; on an instability, an interrupt
or any other error the curve so far (``curve.csv``, ``breaks.csv``) is still written
and the manifest records the error.

Resume
------
With ``output.checkpoint_every_us`` the mechanical test writes its complete state to
``test_checkpoint.npz`` (arrays + JSON, no pickle, atomic) at that interval of
simulated time, and the curve so far is flushed to ``curve.csv`` at the same
interval; the checkpoint is removed when the run finishes.

``resume=True`` on a folder that holds a finished run of the same configuration
loads it instead of recomputing. If only generation and deposition had finished (and
the network, material, contact and deposition settings are unchanged) they are
reused; the test then continues from ``test_checkpoint.npz`` when there is one and
the test options are unchanged (giving the same curve as an uninterrupted run), and
runs from its start otherwise. ``fibredyn run -o DIR --resume`` without CONFIG or
``--set`` takes the configuration from ``DIR/config.toml``.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fibredyn._files import now_iso as _now
from fibredyn._files import write_atomic, write_json
from fibredyn.config import CaseConfig, dumps_config, load_config
from fibredyn.errors import ConfigError
from fibredyn.io.network_file import (
    load_network,
    network_json_record,
    read_network_json,
    save_network,
)
from fibredyn.network.types import Network
from fibredyn.painter import Painter
from fibredyn.run_folder import (
    BREAK_COLUMNS,
    CHECKPOINT_NAME,
    CURVE_COLUMNS,
    DEPOSIT_CHECKPOINT_NAME,
    NETWORK_FILES,
    Manifest,
    ResumeState,
    RunFolder,
    breaks_frame,
    curve_frame,
    machine_info,
    read_breaks,
    read_curve,
    rows_frame,
    summary_record,
    write_csv,
)

__all__ = [
    "CaseResult",
    "NetworkResult",
    "QuasiStaticWarning",
    "CURVE_COLUMNS",
    "BREAK_COLUMNS",
    "QUASI_STATIC_LIMIT",
    "run_case",
    "generate_case",
    "replot_run",
    "read_curve",
    "read_breaks",
    "write_atomic",
    "write_json",
    "machine_info",
]

#: a running test rewrites curve.csv at least this often (wall-clock seconds), so that
#: ``fibredyn plot DIR`` can draw a run that is still going
CURVE_FLUSH_WALL_S = 10.0
#: kinetic-to-internal energy ratio above which a run is not quasi-static: in the
#: quasi-static study (docs/performance.md) runs up to 5.6 % matched 4–8× slower runs
#: within 1.6 %; a 300-fibre mat at 7.5 % moved its strain at max force by 9 %, runs
#: at 8–12 % (0.4 /µs) changed by up to 9 %
QUASI_STATIC_LIMIT = 0.06
#: contact gap tolerance of the network statistics, as a fraction of the mean diameter
CONTACT_GAP_FRACTION = 0.05


class QuasiStaticWarning(UserWarning):
    """The kinetic energy exceeded QUASI_STATIC_LIMIT (6 %) of the internal energy during the test."""


# ============================================================================ results
@dataclass
class NetworkResult:
    """Outcome of :func:`generate_case`: the generated and the deposited network."""

    config: CaseConfig
    network: Network
    deposited: Network
    stats: dict
    paths: dict[str, Path]
    timings: dict[str, float]
    deposition: Any = None


@dataclass
class CaseResult:
    """Outcome of :func:`run_case`.

    Attributes
    ----------
    config : the resolved configuration.
    network : the generated network (before deposition).
    deposited : the deposited network (the test's stress-free reference).
    curve : DataFrame with the columns of ``curve.csv`` (strain -, force_mN, breaks,
        energies nJ, hermans, n_contacts, time_us, energy_error).
    breaks : DataFrame with the columns of ``breaks.csv`` (strain, time_us, fibre,
        element, x, y, z µm, ...).
    summary : the contents of ``summary.json``.
    paths : name → path of every file written (empty without ``out_dir``).
    timings : seconds per stage (generate, deposit, test, analysis, outputs, total).
    snapshots : the test's snapshots (empty when loaded from a finished folder).
    stats : network statistics of the deposited network (``network.json``).
    tensile, deposition : the procedures' own result objects (None when resumed).
    warnings : messages also recorded in the manifest.
    counters : the solver's internal counters (manifest.json ``counters``: n_steps,
        n_active_contact_pairs_at_start, neighbour-list builds).
    """

    config: CaseConfig
    network: Network
    deposited: Network
    curve: pd.DataFrame
    breaks: pd.DataFrame
    summary: dict
    paths: dict[str, Path]
    timings: dict[str, float]
    snapshots: list = field(default_factory=list)
    stats: dict = field(default_factory=dict)
    tensile: Any = None
    deposition: Any = None
    warnings: list[str] = field(default_factory=list)
    counters: dict = field(default_factory=dict)


# ============================================================================ pieces
@contextlib.contextmanager
def _timed(timings: dict[str, float], name: str) -> Iterator[None]:
    t0 = time.perf_counter()
    try:
        yield
    finally:
        timings[name] = timings.get(name, 0.0) + time.perf_counter() - t0


def _contact_pairs(network: Network) -> np.ndarray:
    from fibredyn.network.stats import count_fibre_contacts

    tol = CONTACT_GAP_FRACTION * float(network.diameter.mean()) if network.n_fibres else 0.0
    return count_fibre_contacts(network, tol)


def _network_stats(deposited: Network, dep: Any) -> dict[str, Any]:
    """network.json's content (names with units, :func:`network_json_record`)."""
    from fibredyn.network.stats import network_stats

    stats = network_json_record(network_stats(deposited, _contact_pairs(deposited)))
    stats["contact_gap_tolerance_um"] = CONTACT_GAP_FRACTION * float(deposited.diameter.mean())
    if dep is not None:
        stats["deposition"] = {
            "mode": deposited.meta.get("deposition_mode"),
            "sim_time_us": float(dep.sim_time),
            "max_penetration_ratio": float(dep.max_penetration),
        }
    return stats


def _deposition_counters(dep: Any) -> dict[str, Any]:
    """The deposition's internal counters (manifest.json ``counters``)."""
    return {"deposition_n_steps": int(dep.n_steps),
            "deposition_active_contact_pairs": int(dep.n_contacts)}


def _draw_views(network: Network, path: Path, title: str, key: str) -> dict[str, Path]:
    """Picture job (:class:`~fibredyn.painter.Painter`): ``network_views_*.png``."""
    from fibredyn.network.plots import plot_network_views

    plot_network_views(network, path, title=title)
    return {key: path}


def _draw_figure(key: str, path: Path, make: Callable[..., Any], args: tuple,
                 kwargs: dict) -> dict[str, Path]:
    """Picture job: ``make(*args, **kwargs)`` (a figure of :mod:`fibredyn.plots`) saved
    to ``path``."""
    from fibredyn import plots

    plots.save_figure(make(*args, **kwargs), path)
    return {key: path}


def _network_views(cfg: CaseConfig, out: Path, paths: dict[str, Path], network: Network,
                   which: str, caption: str, *, force: bool = False,
                   painter: Painter | None = None) -> None:
    """``network_views_<which>.png`` (planar and vertical views) when plots are on
    (or ``force``); drawn by ``painter`` (its path reaches ``paths`` at its
    ``finish``), else now."""
    if not (cfg.output.plots or force):
        return
    from fibredyn.plots import RunInfo

    p = RunFolder(out).views(which)
    job = (network, p, RunInfo.from_config(cfg, network.n_fibres).title(caption),
           f"network_views_{which}")
    if painter is None:
        paths.update(_draw_views(*job))
    else:
        painter.draw(_draw_views, *job)


def _network_outputs(cfg: CaseConfig, out: Path, deposited: Network, stats: dict,
                     paths: dict[str, Path], warn: Callable[[str], None],
                     painter: Painter | None = None) -> None:
    from fibredyn.io.vtk import write_network_vtu

    folder = RunFolder(out)
    p = folder.file("network")
    save_network(p, deposited)
    paths["network"] = p
    p = folder.file("network_vtu")
    write_network_vtu(p, deposited)
    paths["network_vtu"] = p
    if cfg.output.lsdyna:
        from fibredyn.io.lsdyna import write_keyword

        p = folder.file("network_k")
        try:
            write_keyword(p, deposited, cfg.to_materials(),
                          contact={"fs": cfg.contact.fs, "fd": cfg.contact.fd,
                                   "dc": cfg.contact.dc},
                          title=f"fibredyn {cfg.name}")
            paths["network_k"] = p
        except ValueError as exc:  # e.g. a hardening table the exporter cannot write
            warn(f"network.k not written: {exc}")
    if cfg.output.lsdyna_deck:
        from fibredyn.io.lsdyna import write_tensile_deck

        try:
            p = folder.file("tensile_test_k")
            write_tensile_deck(p, deposited, cfg.to_materials(), cfg.to_tensile_options(),
                               title=f"fibredyn {cfg.name}")
            paths["tensile_test_k"] = p
        except ValueError as exc:  # e.g. bonded contact, a hardening table
            warn(f"tensile_test.k not written: {exc}")
    paths["network_json"] = write_json(folder.file("network_json"), stats)
    _network_views(cfg, out, paths, deposited, "deposited", "deposited network",
                   painter=painter)


def _load_finished(cfg: CaseConfig, folder: RunFolder, old: dict) -> CaseResult:
    run = folder.stored_run(old)
    return CaseResult(cfg, run.network, run.deposited, run.curve, run.breaks, run.summary,
                      run.paths, run.timings, stats=run.stats, warnings=run.warnings,
                      counters=run.counters)


# ============================================================================ stages
def _generate_and_deposit(cfg: CaseConfig, folder: RunFolder | None, progress: bool,
                          timings: dict[str, float], manifest: Manifest,
                          paths: dict[str, Path], warn: Callable[[str], None],
                          log: Callable[[str], None], reuse: bool,
                          resume_deposit: bool = False, painter: Painter | None = None):
    """(network, deposited, stats, deposition result or None); ``resume_deposit``
    continues a killed deposition from its checkpoint (deposit_checkpoint.npz); the
    network pictures go to ``painter`` (None: drawn now)."""
    if reuse and folder is not None:
        log("generate + deposit: reusing network_initial.npz and network.npz")
        with _timed(timings, "generate"):
            network = load_network(folder.file("network_initial"))
        with _timed(timings, "deposit"):
            deposited = load_network(folder.file("network"))
        stats = read_network_json(folder.file("network_json")) \
            if folder.has("network_json") else _network_stats(deposited, None)
        paths.update(folder.present(NETWORK_FILES))
        manifest.data["resumed"] = {"reused": ["generate", "deposit"], "at": _now()}
        manifest.stage("generate", timings["generate"], reused=True)
        manifest.stage("deposit", timings["deposit"], reused=True)
        return network, deposited, stats, None

    from fibredyn.procedures.deposit import deposit

    log(f"generate: {cfg.network.n_fibres or 'target amount of'} fibres in a "
        f"{cfg.network.cell[0]:g} × {cfg.network.cell[1]:g} µm cell (seed {cfg.network.seed})")
    with _timed(timings, "generate"):
        network = cfg.generate_network()
        if folder is not None:
            p = folder.file("network_initial")
            save_network(p, network)
            paths["network_initial"] = p
            _network_views(cfg, folder.path, paths, network, "initial", "before deposition",
                           painter=painter)
    manifest.stage("generate", timings["generate"], n_fibres=network.n_fibres,
                   n_nodes=network.n_points)
    log(f"deposit: {network.n_fibres} fibres, {cfg.deposition.mode} "
        f"({network.n_points - network.n_fibres} elements)")
    with _timed(timings, "deposit"):
        dep = deposit(network, cfg.to_materials(), cfg.to_deposition_options(),
                      progress=progress, resume=resume_deposit,
                      checkpoint_path=None if folder is None
                      else folder.file("deposit_checkpoint"))
    deposited = dep.network
    rest = dep.rest_warning()
    if rest is not None:
        warn(rest)
    with _timed(timings, "deposit_outputs"):
        stats = _network_stats(deposited, dep)
        manifest.data["counters"].update(_deposition_counters(dep))
        if folder is not None:
            _network_outputs(cfg, folder.path, deposited, stats, paths, warn, painter)
    manifest.stage("deposit", timings["deposit"], n_contacts=stats.get("n_contacts"),
                   n_steps=int(dep.n_steps))
    return network, deposited, stats, dep


def _partial_breaks(sim: Any, rows: list[dict]) -> list[dict]:
    """Break events of a simulation with strain interpolated from the curve rows."""
    if sim is None:
        return []
    t = np.array([r["time_us"] for r in rows]) if rows else np.zeros(0)
    e = np.array([r["strain"] for r in rows]) if rows else np.zeros(0)
    events = [("fibre", b) for b in getattr(sim, "breaks", ())]
    for c in getattr(sim, "contact", ()):
        events += [("junction", b) for b in getattr(c, "bond_breaks", ())]
    out = []
    for kind, b in sorted(events, key=lambda kb: kb[1]["time"]):
        s = float(np.interp(b["time"], t, e)) if t.size else None
        out.append({"strain": s, "type": kind, **b})
    return out


def _vtk_series(cfg: CaseConfig, out: Path, deposited: Network, result: Any,
                paths: dict[str, Path]) -> None:
    from fibredyn.io.vtk import write_network_vtu, write_pvd

    folder = RunFolder(out)
    for old in folder.frames():
        with contextlib.suppress(OSError):
            old.unlink()
    wanted = cfg.frame_strains()
    snaps = sorted(result.snapshots, key=lambda s: float(s["strain"]))
    chosen = [s for s in snaps if any(abs(float(s["strain"]) - w) < 1e-9 for w in wanted)]
    radius = np.asarray(result.model.radius, dtype=np.float64)
    area = np.pi * radius**2
    x0 = deposited.points
    entries = []
    for k, s in enumerate(chosen):
        x = np.asarray(s["x"], dtype=np.float64)
        force = np.asarray(s["axial_force"], dtype=np.float64)
        active = np.asarray(s["active"], dtype=bool)
        cd = {"axial_stress_GPa": np.where(active, force / area, 0.0),
              "axial_force_mN": np.where(active, force, 0.0),
              "plastic_strain": np.asarray(s["plastic_strain"], dtype=np.float64),
              "broken": (~active).astype(np.int64)}
        if "axial_strain" in s:
            cd["axial_strain"] = np.asarray(s["axial_strain"], dtype=np.float64)
        p = folder.frame(k)
        write_network_vtu(p, deposited.with_points(x), cell_data=cd,
                          point_data={"displacement_um": x - x0})
        entries.append((float(s["strain"]), p.name))
        paths[p.stem] = p
    p = folder.file("fields_pvd")
    write_pvd(p, entries)
    paths["fields_pvd"] = p


class _Panels:
    """Structure states a picture can show: (strain, loader) candidates in order of
    strain, the last being the run's final state (or the last stored frame)."""

    #: a wanted state this close (strain) to the last one is shown by the last one
    MERGE = 5e-3

    def __init__(self, strains: Sequence[float], load: Callable[[int], dict | None],
                 last_label: str = "final state") -> None:
        self.strains = np.asarray(strains, dtype=np.float64)
        self.load = load
        self.last_label = last_label

    def pick(self, wanted: Sequence[float], info: Any) -> list[dict]:
        """For each wanted strain reached, the state nearest to it (exact when the test
        kept a snapshot there); then the last state, labelled, saying which wanted
        strains the run did not reach."""
        n = self.strains.size
        if n == 0:
            return []
        top = float(self.strains[-1])
        pick = {int(np.argmin(np.abs(self.strains - float(w)))) for w in wanted
                if float(w) <= top + 1e-9}
        pick = {k for k in pick if top - self.strains[k] > self.MERGE} | {n - 1}
        missing = [float(w) for w in wanted if float(w) > top + 1e-9]
        out = []
        for k in sorted(pick):
            snap = self.load(k)
            if snap is None:
                continue
            snap = dict(snap)
            if k == n - 1:
                label = f"{self.last_label}, {info.strain_value(top)}"
                if missing:
                    label += f"\n(run ended before {', '.join(f'{m:g}' for m in missing)})"
                snap["label"] = label
            out.append(snap)
        return out


def _result_panels(result: Any, final: dict | None) -> _Panels:
    """The test's snapshots and its final state (``final``, when it lies beyond)."""
    snaps = sorted(result.snapshots, key=lambda s: float(s["strain"]))
    if final is not None and (not snaps or float(final["strain"])
                              > float(snaps[-1]["strain"]) + 1e-9):
        snaps.append(final)
    return _Panels([float(s["strain"]) for s in snaps], lambda k: snaps[k])


def _frame_view(cfg: CaseConfig, deposited: Network, model: Any = None) -> Any:
    """The cut frame of the test for the pictures (None if it cannot be built)."""
    from fibredyn import plots
    from fibredyn.model import Model
    from fibredyn.procedures.frame import Frame, network_origin, split_halves, split_sides

    t = cfg.test
    try:
        origin = tuple(t.origin) if t.origin is not None else network_origin(deposited)
        fr = Frame.of(deposited.cell, t.direction, origin)
        model = model if model is not None else Model.from_network(deposited,
                                                                   cfg.to_materials())
        x0 = np.asarray(deposited.points, dtype=np.float64)
        if t.load == "biaxial":
            parts = split_sides(model, x0, deposited.cell, t.direction, origin)
        else:
            left, right = split_halves(model, x0, deposited.cell, t.direction, origin)
            parts = {"left": left, "right": right}
    except ValueError:
        return None
    return plots.FrameView(fr.origin, fr.cell, fr.angle, t.load, parts, x0)


def _plots(cfg: CaseConfig, out: Path, curve: pd.DataFrame, breaks: pd.DataFrame,
           summary: dict | None, deposited: Network | None, paths: dict[str, Path], *,
           panels: _Panels | None = None, conn: np.ndarray | None = None,
           radius: np.ndarray | None = None, model: Any = None,
           title: str | None = None, painter: Painter | None = None) -> None:
    """The run's pictures. Structure panels (snapshots.png, paper_figure.png) from
    ``panels`` with the elements ``conn`` (E, 2) and their ``radius`` (E,) µm, drawn
    when given; ``title`` replaces the case name (e.g. "… (partial)"). With a
    ``painter`` (:class:`~fibredyn.painter.Painter`) its worker draws the paper figure
    and the orientation plot while this process draws the others, and the paths reach
    ``paths`` at the painter's ``finish``; without one, all are drawn now."""
    import dataclasses

    from fibredyn import plots

    n_fib = deposited.n_fibres if deposited is not None else None
    info = plots.RunInfo.from_config(cfg, n_fib, warning=plots.name_warning(cfg, n_fib))
    if title:
        info = dataclasses.replace(info, name=title)
    folder = RunFolder(out)
    here: list[tuple[str, Callable[..., Any], tuple, dict]] = []  # (name, figure, args, kw)
    there: list[tuple[str, Callable[..., Any], tuple, dict]] = []
    there.append(("orientation", plots.orientation_figure, (curve,), {"info": info}))
    if panels is not None and deposited is not None and conn is not None \
            and radius is not None:
        frame = _frame_view(cfg, deposited, model)
        scale = plots.stress_scale(cfg.to_materials()[0])
        snaps = panels.pick(plots.paper_figure_strains(cfg.test.failure), info)
        if snaps:
            there.insert(0, ("paper_figure", plots.paper_figure,
                             (curve, breaks, summary, snaps, conn, radius, deposited.cell),
                             {"info": info, "frame": frame, "scale": scale}))
        wanted = [float(s) for s in cfg.test.snapshot_strains if s <= cfg.test.max_strain]
        snaps = panels.pick(wanted, info)
        if snaps:
            here.append(("snapshots", plots.snapshots_figure,
                         (snaps, conn, radius, deposited.cell),
                         {"frame": frame, "scale": scale, "info": info}))
    here[:0] = [("force_strain", plots.force_strain_figure, (curve, breaks, summary),
                 {"info": info}),
                ("energies", plots.energies_figure, (curve,),
                 {"warn_ratio": QUASI_STATIC_LIMIT, "info": info})]
    p = painter if painter is not None else Painter()
    for name, make, args, kw in there:
        p.draw(_draw_figure, name, folder.file(name), make, args, kw)
    for name, make, args, kw in here:
        p.draw_here(_draw_figure, name, folder.file(name), make, args, kw)
    if painter is None:
        p.finish(paths)


# ============================================================================ fibredyn plot
_PVD_ENTRY = re.compile(r'<DataSet\b[^>]*\btimestep="([^"]+)"[^>]*\bfile="([^"]+)"')


def _stored_frames(out: Path, deposited: Network, end_strain: float,
                   ) -> tuple[_Panels, np.ndarray, np.ndarray] | None:
    """The frames of ``fields.pvd`` (its ``fields_XXXX.vtu``, read when picked) as
    structure panels (None if there are none); the last frame stands for the final
    state (labelled "last stored frame" when the curve goes on to ``end_strain``).
    (panels, conn (E, 2), element radius (E,) µm)."""
    pvd = RunFolder(out).file("fields_pvd")
    if not pvd.is_file():
        return None
    try:
        text = pvd.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
    entries = []
    for t, name in _PVD_ENTRY.findall(text):
        if "/" in name or "\\" in name or name.startswith(".") or not (out / name).is_file():
            continue
        with contextlib.suppress(ValueError):
            entries.append((float(t), name))
    if not entries:
        return None
    entries.sort()
    conn = deposited.segments()
    radius = 0.5 * np.repeat(deposited.diameter, np.diff(deposited.fibre_ptr) - 1)

    def load(k: int) -> dict | None:
        import meshio

        try:
            mesh = meshio.read(out / entries[k][1])
            force = np.asarray(mesh.cell_data["axial_force_mN"][0], dtype=np.float64)
            broken = np.asarray(mesh.cell_data["broken"][0])
        except Exception:  # noqa: BLE001 - a frame that cannot be read is left out
            return None
        if mesh.points.shape != deposited.points.shape or force.shape != (conn.shape[0],):
            return None
        return {"strain": entries[k][0], "x": np.asarray(mesh.points, dtype=np.float64),
                "axial_force": force, "active": broken == 0}

    last = entries[-1][0]
    label = "final state" if end_strain <= last + 1e-6 else \
        f"last stored frame (the curve goes on to {end_strain:.3g})"
    return _Panels([e for e, _ in entries], load, label), conn, radius


def _breaks_from_curve(curve: pd.DataFrame) -> pd.DataFrame:
    """Break strains from the cumulative ``breaks`` column (a run still going has no
    breaks.csv yet): the strain of the output where the count rose, once per break."""
    if "breaks" not in curve or not len(curve):
        return pd.DataFrame(columns=list(BREAK_COLUMNS))
    n = np.nan_to_num(curve["breaks"].to_numpy(dtype=np.float64)).astype(np.int64)
    rise = np.diff(np.concatenate([[0], n]))
    eps = np.repeat(curve["strain"].to_numpy(dtype=np.float64), np.clip(rise, 0, None))
    return pd.DataFrame({"strain": eps})


def replot_run(run_dir: str | os.PathLike, out_dir: str | os.PathLike | None = None,
               ) -> tuple[dict[str, Path], list[str]]:
    """Redraw every picture of one run from its files (``fibredyn plot DIR``).

    Reads ``config.toml`` (titles, snapshot strains), ``curve.csv`` (or the curve in
    ``test_checkpoint.npz`` when there is no curve.csv yet), ``breaks.csv`` (else the
    break strains from the curve's cumulative ``breaks`` column), ``summary.json``,
    ``network_initial.npz``, ``network.npz`` and ``fields.pvd`` with its frames, and
    draws force_strain.png, orientation.png, energies.png, network_views_*.png and
    snapshots.png (from the stored ParaView frames) into ``out_dir`` (default: the run
    folder). A run that is still going, or was killed, is drawn up to its last curve
    point and marked "partial" in the titles. Returns (name → path written, notes).
    """
    run = RunFolder(run_dir)
    if not run.path.is_dir():
        raise ConfigError(f"run folder {str(run.path)!r} does not exist or is not a folder")
    if not run.has("config"):
        raise ConfigError(f"{str(run.path)!r} holds no config.toml: not the folder of a "
                          "fibredyn run (for a study folder use fibredyn report)")
    cfg = load_config(run.file("config"))
    out = run.path if out_dir is None else RunFolder.prepare(out_dir).path
    notes: list[str] = []
    man = run.manifest()
    status = str(man.get("status") or "unknown")
    paths: dict[str, Path] = {}
    networks: dict[str, Network] = {}
    for which, key, caption in (("initial", "network_initial", "before deposition"),
                                ("deposited", "network", "deposited network")):
        if run.has(key):
            networks[which] = load_network(run.file(key))
            _network_views(cfg, out, paths, networks[which], which, caption, force=True)
    if run.has("curve"):
        curve = read_curve(run.file("curve"))
    else:
        rows = run.checkpoint_rows()
        curve = rows_frame(rows) if rows else pd.DataFrame()
    if not len(curve) or "strain" not in curve or "force_mN" not in curve:
        notes.append("no curve yet (curve.csv missing or empty): only the network pictures")
        return paths, notes
    finished = status == "finished" and man.get("finished") is True
    summary = None
    if finished and run.has("summary"):
        summary, _ = summary_record(json.loads(run.file("summary").read_text(
            encoding="utf-8")))
    breaks = read_breaks(run.file("breaks")) if run.has("breaks") and \
        status != "running" else _breaks_from_curve(curve)
    eps_end = float(curve["strain"].iloc[-1])
    title = cfg.name
    if not finished:
        title += f" (partial, {status}: ε ≤ {eps_end:.3g})"
        notes.append(f"the run is {status}: drawn from {len(curve)} curve points up to "
                     f"strain {eps_end:.4g} of {cfg.test.max_strain:g}")
    frames = _stored_frames(run.path, networks["deposited"], eps_end) \
        if "deposited" in networks else None
    if frames is None:
        notes.append("no ParaView frames (fields.pvd) stored: snapshots.png and "
                      "paper_figure.png not drawn")
    panels, conn, radius = frames if frames is not None else (None, None, None)
    _plots(cfg, out, curve, breaks, summary, networks.get("deposited"), paths,
           panels=panels, conn=conn, radius=radius, title=title)
    return paths, notes


# ============================================================================ public API
def _prepare_out(out_dir: str | os.PathLike | None) -> RunFolder | None:
    return None if out_dir is None else RunFolder.prepare(out_dir)


def _write_config(cfg: CaseConfig, folder: RunFolder | None, manifest: Manifest,
                  paths: dict[str, Path]) -> None:
    """config.toml and the first manifest.json."""
    if folder is None:
        return
    paths["config"] = write_atomic(folder.file("config"),
                                   lambda fh: fh.write(dumps_config(cfg)))
    manifest.write()
    paths["manifest"] = folder.file("manifest")


def _logger(log: Callable[[str], None] | None) -> Callable[[str], None]:
    return log if log is not None else (lambda msg: None)


def generate_case(cfg: CaseConfig, out_dir: str | os.PathLike | None = None,
                  progress: bool = False,
                  log: Callable[[str], None] | None = None) -> NetworkResult:
    """Generate and deposit the case's network (``fibredyn generate``).

    Writes ``config.toml``, ``manifest.json``, ``network_initial.npz``, ``network.npz``,
    ``network.vtu``, ``network.k`` (if ``output.lsdyna``), ``network.json`` and the two
    ``network_views_*.png`` (if ``output.plots``) into ``out_dir`` when given."""
    if not isinstance(cfg, CaseConfig):
        raise ConfigError(f"cfg: a CaseConfig is required, got {type(cfg).__name__}")
    folder = _prepare_out(out_dir)
    logf = _logger(log)
    timings: dict[str, float] = {}
    paths: dict[str, Path] = {}
    manifest = Manifest(folder, cfg, "generate")
    warn_list: list[str] = []

    def warn(msg: str) -> None:
        warn_list.append(msg)
        manifest.data["warnings"].append(msg)
        warnings.warn(msg, UserWarning, stacklevel=3)

    t0 = time.perf_counter()
    painter = Painter.for_run(cfg.output.plots and folder is not None)
    try:
        _write_config(cfg, folder, manifest, paths)
        network, deposited, stats, dep = _generate_and_deposit(
            cfg, folder, progress, timings, manifest, paths, warn, logf, reuse=False,
            painter=painter)
        painter.finish(paths)
    except BaseException as exc:
        with contextlib.suppress(BaseException):
            painter.finish(paths, strict=False)
        timings["total"] = time.perf_counter() - t0
        manifest.fail(exc, timings, paths)
        raise
    finally:
        painter.close()
    timings["total"] = time.perf_counter() - t0
    manifest.finish(timings, paths)
    return NetworkResult(cfg, network, deposited, stats, paths, timings, dep)


def run_case(cfg: CaseConfig, out_dir: str | os.PathLike | None = None,
             progress: bool = False, resume: bool = False,
             log: Callable[[str], None] | None = None) -> CaseResult:
    """Run a whole case: generate → deposit → test → analysis → outputs.

    Parameters
    ----------
    cfg : the case (``CaseConfig()`` is the paper's case 2; ``CaseConfig.smoke()`` a tiny one).
    out_dir : folder for the outputs (see the module doc); None = compute only.
    progress : show progress bars (tqdm) for deposition and the test.
    resume : reuse a finished run, or the finished deposition, found in ``out_dir``
        (same configuration required; see the module doc).
    log : called with one-line stage messages (the CLI prints them).

    Returns a :class:`CaseResult`. An :class:`~fibredyn.errors.InstabilityError`
    (or any other exception) propagates after the curve so far and a manifest with
    ``finished: false`` and the error have been written; the exception gets a
    ``paths`` attribute with what was written.
    """
    if not isinstance(cfg, CaseConfig):
        raise ConfigError(f"cfg: a CaseConfig is required, got {type(cfg).__name__}")
    folder = _prepare_out(out_dir)
    logf = _logger(log)
    state = ResumeState("none")
    if resume:
        if folder is None:
            raise ConfigError("resume: needs an output folder (out_dir)")
        state = folder.resume_state(cfg)
        if state.kind == "finished":
            logf(f"resume: {str(folder.path)!r} holds a finished run of this configuration; "
                 "loading it")
            return _load_finished(cfg, folder, state.manifest)
        if state.kind == "none":
            if folder.has("deposit_checkpoint"):
                logf("resume: no finished stage to reuse; the deposition continues from "
                     f"its checkpoint ({DEPOSIT_CHECKPOINT_NAME})")
            else:
                logf("resume: nothing to reuse; starting from the beginning")

    timings: dict[str, float] = {}
    paths: dict[str, Path] = {}
    manifest = Manifest(folder, cfg, "run")
    warn_list: list[str] = []

    def warn(msg: str, category: type[Warning] = UserWarning) -> None:
        warn_list.append(msg)
        manifest.data["warnings"].append(msg)
        warnings.warn(msg, category, stacklevel=3)

    rows: list[dict] = []
    result = None
    t0 = time.perf_counter()
    # pictures on a free core while the run computes (fibredyn.painter)
    painter = Painter.for_run(cfg.output.plots and folder is not None)
    try:
        _write_config(cfg, folder, manifest, paths)
        network, deposited, stats, dep = _generate_and_deposit(
            cfg, folder, progress, timings, manifest, paths, warn, logf,
            reuse=state.kind == "deposited", resume_deposit=resume, painter=painter)

        # ---------------------------------------------------------------- test
        from fibredyn.plots import name_warning, paper_figure_strains
        from fibredyn.procedures.tensile import tensile_test

        if (msg := name_warning(cfg, deposited.n_fibres)) is not None:
            warn(msg)
        # snapshots also at the strains of the paper's Figs 5-6 (paper_figure.png)
        opts = cfg.to_tensile_options(paper_figure_strains(cfg.test.failure))
        every = cfg.output.checkpoint_every_us
        last_flush = [0.0]
        ckpt = None if folder is None else folder.file("test_checkpoint")
        continue_test = bool(ckpt is not None and state.kind == "deposited"
                             and state.same_test and ckpt.is_file())
        saved = folder.checkpoint_rows() if continue_test and folder is not None else None
        if continue_test and saved is None:
            logf(f"test: {CHECKPOINT_NAME} is unreadable; running the test from its start")
            continue_test = False
        if folder is not None and not continue_test:
            folder.remove_checkpoint()  # a stale checkpoint of another run
        if continue_test and saved is not None:
            rows.extend(saved)
            last_flush[0] = rows[-1]["time_us"] if rows else 0.0
            logf(f"test: continuing from {CHECKPOINT_NAME} (t = {last_flush[0]:.4g} µs)")
            manifest.data.setdefault("resumed", {})["test_from_checkpoint_us"] = last_flush[0]

        last_wall = [time.perf_counter()]

        def on_output(sim: Any, row: dict) -> None:
            rows.append(dict(row))
            if folder is None:
                return
            due = every is not None and sim.state.t - last_flush[0] >= every
            if due or time.perf_counter() - last_wall[0] >= CURVE_FLUSH_WALL_S:
                if due:
                    last_flush[0] = sim.state.t
                last_wall[0] = time.perf_counter()
                paths["curve"] = write_csv(folder.file("curve"), rows_frame(rows))

        logf(f"test: {cfg.test.load} to strain {cfg.test.max_strain:g}"
             + (" with fibre breaks" if cfg.test.failure else " without fibre breaks"))
        ck_kw: dict[str, Any] = {}
        if ckpt is not None and every is not None:
            ck_kw = {"checkpoint": ckpt, "checkpoint_every": every, "resume": continue_test}
        elif continue_test:
            ck_kw = {"checkpoint": ckpt, "resume": True}
        with _timed(timings, "test"):
            result = tensile_test(deposited, cfg.to_materials(), opts, progress=progress,
                                  on_output=on_output, keep_simulation=True, **ck_kw)
        # the final state (pictures); the simulation itself is not kept
        sim_end = result.simulation
        final = None if sim_end is None or not len(result.curve["strain"]) else \
            dict(sim_end.snapshot(), strain=float(result.curve["strain"][-1]))
        result.simulation = None
        manifest.stage("test", timings["test"], n_points=int(len(result.curve["strain"])),
                       n_breaks=len(result.breaks), n_steps=result.summary.get("n_steps"))
        got = [float(sn["strain"]) for sn in result.snapshots]
        missing = [float(w) for w in cfg.test.snapshot_strains
                   if w <= cfg.test.max_strain and not any(abs(g - w) < 1e-9 for g in got)]
        if missing:
            end = float(result.curve["strain"][-1]) if len(result.curve["strain"]) else 0.0
            note = (f"no snapshot at strain {', '.join(f'{m:g}' for m in missing)}: the test "
                    f"ended at strain {end:.4g}")
            manifest.data.setdefault("notes", []).append(note)
            logf(note)

        # ---------------------------------------------------------------- analysis
        with _timed(timings, "analysis"):
            curve = curve_frame(result.curve)
            breaks = breaks_frame(sorted(result.breaks + result.junction_breaks,
                                          key=lambda b: b["time"]))
            summary, counters = summary_record(result.summary)
            manifest.data["counters"].update(counters)
            summary.setdefault("n_fibres", int(deposited.n_fibres))
            summary.setdefault("n_contacts", int(stats.get("n_contacts", 0)))
            ratio = summary.get("max_kinetic_to_internal_energy")
            qs = bool(ratio is not None and ratio > QUASI_STATIC_LIMIT)
            summary["quasi_static_warning"] = qs
            summary["case"] = cfg.name
            summary["seed"] = cfg.network.seed
            if qs:
                warn(f"the test is not quasi-static: kinetic energy reached {ratio:.1%} of "
                     f"the internal energy (limit {QUASI_STATIC_LIMIT:.0%}); set test.velocity "
                     "below the default frame speed (20 m/s from a 100 µm cell on) or a "
                     "lower test.strain_rate, or add test.damping",
                     QuasiStaticWarning)
        manifest.stage("analysis", timings["analysis"])

        # ---------------------------------------------------------------- outputs
        with _timed(timings, "outputs"):
            if folder is not None:
                paths["curve"] = write_csv(folder.file("curve"), curve)
                paths["breaks"] = write_csv(folder.file("breaks"), breaks)
                paths["summary"] = write_json(folder.file("summary"), summary)
                if cfg.output.plots:
                    _plots(cfg, folder.path, curve, breaks, summary, deposited, paths,
                           panels=_result_panels(result, final), conn=result.model.conn,
                           radius=result.model.radius, model=result.model,
                           painter=painter)
                if cfg.output.vtk_frames > 0:
                    _vtk_series(cfg, folder.path, deposited, result, paths)
            painter.finish(paths)
        manifest.stage("outputs", timings["outputs"])
    except BaseException as exc:
        with contextlib.suppress(BaseException):  # the pictures already drawn are kept
            painter.finish(paths, strict=False)
        if folder is not None:
            _write_partial(folder, rows, exc, paths)
        timings["total"] = time.perf_counter() - t0
        manifest.fail(exc, timings, paths)
        with contextlib.suppress(Exception):
            exc.paths = dict(paths)  # type: ignore[attr-defined]
        raise
    finally:
        painter.close()
    if folder is not None:
        folder.remove_checkpoint()
    timings["total"] = time.perf_counter() - t0
    manifest.finish(timings, paths)
    return CaseResult(cfg, network, deposited, curve, breaks, summary, paths, timings,
                      snapshots=list(result.snapshots), stats=stats, tensile=result,
                      deposition=dep, warnings=warn_list,
                      counters=dict(manifest.data["counters"]))


def _write_partial(folder: RunFolder, rows: list[dict], exc: BaseException,
                   paths: dict[str, Path]) -> None:
    """The curve and breaks so far, after a failed or interrupted test."""
    with contextlib.suppress(Exception):
        if rows:
            paths["curve"] = write_csv(folder.file("curve"), rows_frame(rows))
            sim = getattr(exc, "result", None)
            br = _partial_breaks(sim, rows)
            paths["breaks"] = write_csv(folder.file("breaks"), breaks_frame(br))
