"""Figures of a case: force–strain curve with breaks, structure snapshots, orientation,
energies, and the seed paper's Figs 5–6 as one composite.

Every function builds a :class:`matplotlib.figure.Figure` on the Agg canvas directly
(no pyplot global state, so it is safe in threads and worker processes) and returns
it; :func:`save_figure` writes one atomically. Curves are mappings of column name →
array (a pandas DataFrame works), with the columns of ``curve.csv``. Units: strain
dimensionless (engineering), force mN, energy nJ, stress GPa, lengths µm.

What a picture says about its run comes from a :class:`RunInfo` (name, load, test
direction, contact mode, failure, number of fibres, tie): titles carry the main
settings, axes name the test's own strain and force components (tension ε and F_x,
shear γ and F_z, biaxial both sides), and the orientation plot states its reference
axis. Legends are placed outside the axes (never over a curve). Structure panels
colour every element by its nominal axial stress N/(πr²) on a fixed range tied to the
material (:func:`stress_scale`), so panels of one run and runs of one material can be
compared colour for colour.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure, SubFigure
from matplotlib.lines import Line2D

from fibredyn.io.network_file import atomic_output

__all__ = [
    "save_figure",
    "RunInfo",
    "FrameView",
    "StressScale",
    "stress_scale",
    "name_warning",
    "paper_figure_strains",
    "PAPER_FIG5_STRAINS",
    "PAPER_FIG6_STRAINS",
    "PAPER_TABLE2",
    "force_strain_figure",
    "snapshots_figure",
    "orientation_figure",
    "energies_figure",
    "paper_figure",
]

#: strains of the structures in the paper's Fig. 5 (case 1, no fibre breaks; §3)
PAPER_FIG5_STRAINS = (0.0, 0.6, 1.2)
#: strains of the paper's Fig. 6 (case 2): the start, the maximum force (2 breaks at
#: ε = 0.50) and the softening stage (15 breaks at ε = 1.15; §3)
PAPER_FIG6_STRAINS = (0.0, 0.5, 1.15)
#: the paper's Table 2, numerical mean of five realizations
PAPER_TABLE2 = {"max_force_mN": 0.141, "total_failure_strain": 1.04}
#: (strain, cumulative fibre breaks) stated in the paper's §3 for Fig. 6
PAPER_FIG6_BREAKS = ((0.5, 2), (1.15, 15))

#: names of the paper's cases (a case named so but set up otherwise gets a warning)
_PAPER_NAMES = {"paper-case-1": 1, "paper-case-2": 2}
#: colour map of the stress panels: diverging with a dark centre, so that unloaded
#: fibres stay visible on white (blue compression, orange tension)
_STRESS_CMAP = "berlin"


def paper_figure_strains(failure: bool) -> tuple[float, ...]:
    """Strains of the structure panels of :func:`paper_figure`: the paper's Fig. 6
    (with fibre breaks) or Fig. 5 (without)."""
    return PAPER_FIG6_STRAINS if failure else PAPER_FIG5_STRAINS


def _new_figure(figsize: tuple[float, float]) -> Figure:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _col(curve: Mapping[str, Any], name: str) -> np.ndarray:
    return np.asarray(curve[name], dtype=np.float64) if name in curve else np.zeros(0)


def save_figure(fig: Figure, path: str | os.PathLike, *, dpi: int = 150) -> None:
    """Write ``fig`` as PNG to ``path`` atomically (temporary file, then rename)."""
    with atomic_output(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)


# ----------------------------------------------------------------------------- run info
def _axis_name(angle_deg: float) -> str:
    """Name of an in-plane direction: "x", "z", "−x", "−z" or "30°" (from +x toward +z)."""
    a = float(angle_deg) % 360.0
    return {0.0: "x", 90.0: "z", 180.0: "−x", 270.0: "−z"}.get(a, f"{a:g}°")


def _sub(axis: str) -> str:
    """Subscript of a force/strain component: x, z (also for −x, −z: the component
    along the motion); d for an oblique direction."""
    return axis.lstrip("−") if axis.lstrip("−") in ("x", "z") else "d"


def _F(axis: str) -> str:
    """Mathtext force component, e.g. $F_x$."""
    return f"$F_{_sub(axis)}$"


def _E(axis: str) -> str:
    """Mathtext strain component, e.g. $\\varepsilon_x$."""
    return f"$\\varepsilon_{_sub(axis)}$"


@dataclass(frozen=True)
class RunInfo:
    """What the pictures say about a run: its name and main settings.

    load : "tension" | "shear" | "biaxial"; direction_deg : the test direction, degrees
    from +x toward +z (0 = x); contact : contact mode; failure : fibre breaks on/off;
    n_fibres : fibres of the network; tie : "clamped" | "pinned"; warning : shown
    under the title (e.g. from :func:`name_warning`). None = not stated.
    """

    name: str = "run"
    load: str = "tension"
    direction_deg: float = 0.0
    contact: str | None = None
    failure: bool | None = None
    n_fibres: int | None = None
    tie: str | None = None
    warning: str | None = None

    @classmethod
    def from_config(cls, cfg: Any, n_fibres: int | None = None, *,
                    warning: str | None = None) -> RunInfo:
        """From a :class:`~fibredyn.config.CaseConfig`; ``n_fibres`` (the network's
        count) replaces the configured one (None when the amount is a length density
        or basis weight)."""
        from fibredyn.procedures.frame import direction_angle

        t = cfg.test
        n = n_fibres if n_fibres is not None else cfg.network.n_fibres
        return cls(name=str(cfg.name), load=str(t.load),
                   direction_deg=direction_angle(t.direction),
                   contact=str(cfg.contact.mode), failure=bool(t.failure),
                   n_fibres=None if n is None else int(n), tie=str(t.tie), warning=warning)

    # ---------------------------------------------------------------- directions
    @property
    def pull_axis(self) -> str:
        """The test direction (the cut runs across it)."""
        return _axis_name(self.direction_deg)

    @property
    def motion_axis(self) -> str:
        """Direction of the motion of the moving frame half (shear: across the test
        direction), the axis of the force and of the orientation parameter."""
        return _axis_name(self.direction_deg + (90.0 if self.load == "shear" else 0.0))

    @property
    def second_axis(self) -> str:
        """Biaxial: motion of the second moving side (across the test direction)."""
        return _axis_name(self.direction_deg + 90.0)

    # ---------------------------------------------------------------- labels
    def settings(self) -> str:
        """One line of the main settings, e.g. "tension along x · 10 fibres ·
        frictional contact · fibre breaks on · clamped ends"."""
        parts = [f"{self.load} along {self.pull_axis}" if self.load != "shear"
                 else f"shear (cut across {self.pull_axis}, moving half along "
                      f"{self.motion_axis})"]
        if self.n_fibres is not None:
            parts.append(f"{self.n_fibres} fibres")
        if self.contact is not None:
            parts.append("no contact" if self.contact == "none" else f"{self.contact} contact")
        if self.failure is not None:
            parts.append("fibre breaks " + ("on" if self.failure else "off"))
        if self.tie is not None:
            parts.append(f"{self.tie} ends")
        return " · ".join(parts)

    def title(self, what: str) -> str:
        """``name: what`` over the settings line (and the warning, if any)."""
        lines = [f"{self.name}: {what}", self.settings()]
        if self.warning:
            lines.append(f"⚠ {self.warning}")
        return "\n".join(lines)

    @property
    def strain_symbol(self) -> str:
        """ε (tension), γ (shear), ε_x (biaxial, the first side)."""
        return {"shear": "γ", "biaxial": _E(self.pull_axis)}.get(self.load, "ε")

    def strain_value(self, eps: float) -> str:
        """A panel's strain, e.g. "ε = 0.6", "γ = 0.6", "ε_x = ε_z = 0.6"."""
        if self.load == "biaxial":
            return f"{_E(self.pull_axis)} = {_E(self.second_axis)} = {eps:.4g}"
        return f"{self.strain_symbol} = {eps:.4g}"

    def strain_label(self) -> str:
        """Strain axis label, with the test's own strain component."""
        d, t, m = _sub(self.pull_axis), _sub(self.second_axis), _sub(self.motion_axis)
        if self.load == "shear":
            return f"shear strain γ = $\\Delta u_{m} / L_{d}$ (moving half, along the cut; –)"
        if self.load == "biaxial":
            return (f"engineering strain of the moving sides {_E(d)} = $\\Delta u_{d}/L_{d}$, "
                    f"{_E(t)} = $\\Delta u_{t}/L_{t}$ (–)")
        return f"engineering strain ε = $\\Delta u_{d} / L_{d}$ (moving frame half; –)"

    def force_label(self) -> str:
        """Force axis label, with the test's own force component(s)."""
        if self.load == "shear":
            return f"shear reaction {_F(self.motion_axis)} on the moving half (mN)"
        if self.load == "biaxial":
            return f"reactions {_F(self.pull_axis)}, {_F(self.second_axis)} on the " \
                   "moving sides (mN)"
        return f"reaction {_F(self.motion_axis)} on the moving frame half (mN)"


def name_warning(cfg: Any, n_fibres: int | None = None) -> str | None:
    """A warning when the case is named after one of the paper's cases ("paper-case-1",
    "paper-case-2": the default name) but its main settings (contact mode, fibre
    breaks, test kind and direction, number of fibres, tie) differ from that case;
    None otherwise."""
    k = _PAPER_NAMES.get(str(cfg.name))
    if k is None:
        return None
    from fibredyn.config import CaseConfig

    ref = RunInfo.from_config(CaseConfig.paper_case(k))
    got = RunInfo.from_config(cfg, n_fibres)
    diffs = []
    for attr, what in (("load", "test"), ("direction_deg", "direction"),
                       ("contact", "contact"), ("failure", "fibre breaks"),
                       ("n_fibres", "fibres"), ("tie", "ends")):
        a = getattr(got, attr)
        if a == getattr(ref, attr):
            continue
        show = {"failure": "on" if a else "off", "direction_deg": got.pull_axis}.get(attr, a)
        diffs.append(f"{what} {'set by amount' if show is None else show}")
    if not diffs:
        return None
    return (f"named {cfg.name!r} (the paper's case {k}) but {', '.join(diffs)}; "
            "set name to label this case")


# ----------------------------------------------------------------------------- stress scale
@dataclass(frozen=True)
class StressScale:
    """Fixed colour range of the nominal axial stress (GPa) and the material values
    marked on the colour bar (label, GPa)."""

    vmin: float
    vmax: float
    marks: tuple[tuple[str, float], ...] = ()
    basis: str = ""

    @property
    def norm(self) -> Normalize:
        return Normalize(self.vmin, self.vmax)


def stress_scale(material: Any) -> StressScale:
    """The colour range of stress pictures, fixed by the material (not by the data):
    ±σ(ε_f), the nominal stress at the failure strain (the fibre's tensile strength:
    0.593 GPa for the paper's PAN, σ_y = 0.463 GPa marked); without a failure strain
    ±1.5 σ_y; for an elastic material without failure ±E/100 (1 % strain). Values
    beyond are drawn in the end colours (arrows on the colour bar)."""
    E = float(material.youngs_modulus)
    sy = float(material.yield_stress)
    marks: list[tuple[str, float]] = []
    if not math.isinf(sy):
        marks.append(("$\\sigma_y$", sy))
    if material.failure_strain is not None:
        s = float(material.engineering_stress(material.failure_strain))
        marks.append(("$\\sigma_f$", s))
        basis = f"fixed by the material: ±$\\sigma_f$ = ±{s:.3g} GPa (stress at failure)"
    elif not math.isinf(sy):
        s = 1.5 * sy
        basis = f"fixed by the material: ±1.5 $\\sigma_y$ = ±{s:.3g} GPa"
    else:
        s = E / 100.0
        basis = f"fixed by the material: ±E/100 = ±{s:.3g} GPa"
    return StressScale(-s, s, tuple(marks), basis)


def _default_scale(snaps: Sequence[Mapping[str, Any]], radius: np.ndarray) -> StressScale:
    """Without a material: ± the largest nominal stress of the intact elements drawn."""
    area = np.pi * np.asarray(radius, dtype=np.float64) ** 2
    s = 0.0
    for sn in snaps:
        a = np.asarray(sn["active"], dtype=bool)
        if a.any():
            s = max(s, float(np.abs(np.asarray(sn["axial_force"], dtype=np.float64)[a]
                                    / area[a]).max()))
    s = s if s > 0 else 1.0
    return StressScale(-s, s, (), "± the largest stress drawn (no material given)")


# ----------------------------------------------------------------------------- frame
@dataclass
class FrameView:
    """The cut rigid frame as drawn in the structure panels.

    origin : (x, z) of the cell's corner, µm; cell : (Lx, Lz) µm; angle : test
    direction, degrees; load : "tension" | "shear" | "biaxial"; parts : frame part
    name → tied end-node indices (``left``/``right`` halves; biaxial ``left``,
    ``right``, ``bottom``, ``top`` sides), from :mod:`fibredyn.procedures.frame`;
    x0 : (N, 3) reference node positions, µm. A part is drawn where its tied nodes
    are (their mean displacement), so the picture shows where the frame really is.
    """

    origin: tuple[float, float]
    cell: tuple[float, float]
    angle: float
    load: str
    parts: dict[str, np.ndarray]
    x0: np.ndarray
    moving: tuple[str, ...] = field(default=("right", "top"))

    def _units(self) -> tuple[np.ndarray, np.ndarray]:
        a = np.deg2rad(self.angle)
        d = np.array([math.cos(a), math.sin(a)])
        d[np.abs(d) < 1e-15] = 0.0
        return d, np.array([-d[1], d[0]])

    def _corners(self) -> np.ndarray:
        ox, oz = self.origin
        lx, lz = self.cell
        return np.array([[ox, oz], [ox + lx, oz], [ox + lx, oz + lz], [ox, oz + lz]])

    def _displacement(self, name: str, x: np.ndarray) -> np.ndarray:
        nodes = np.asarray(self.parts.get(name, ()), dtype=np.int64)
        if nodes.size == 0:
            return np.zeros(2)
        return (x[nodes][:, [0, 2]] - self.x0[nodes][:, [0, 2]]).mean(axis=0)

    def pieces(self) -> list[tuple[str, np.ndarray]]:
        """(part name, (k, 2) x–z polyline of the undeformed frame part)."""
        V = self._corners()
        d, t = self._units()
        o = np.asarray(self.origin)
        if self.load == "biaxial":
            u, r = (V - o) @ d, (V - o) @ t
            out = []
            for i in range(4):
                j = (i + 1) % 4
                mu, mr = 0.5 * (u[i] + u[j]), 0.5 * (r[i] + r[j])
                k = int(np.argmin([mu - u.min(), u.max() - mu, mr - r.min(), r.max() - mr]))
                out.append((("left", "right", "bottom", "top")[k], V[[i, j]]))
            return out
        s = (V - o) @ d
        s = s - 0.5 * (s.min() + s.max())
        loop: list[tuple[np.ndarray, bool | None]] = []
        for i in range(4):
            j = (i + 1) % 4
            loop.append((V[i], bool(s[i] >= 0)))
            if (s[i] >= 0) != (s[j] >= 0):
                loop.append((V[i] + s[i] / (s[i] - s[j]) * (V[j] - V[i]), None))
        start = next(k for k, (_, side) in enumerate(loop) if side is None)
        loop = loop[start:] + loop[:start + 1]
        out, cur = [], [loop[0][0]]
        side = None
        for p, sd in loop[1:]:
            cur.append(p)
            if sd is not None:
                side = sd
            if sd is None:
                out.append(("right" if side else "left", np.array(cur)))
                cur = [p]
        return out

    def cut(self) -> np.ndarray | None:
        """(2, 2) the cut line across the undeformed cell (None for biaxial)."""
        if self.load == "biaxial":
            return None
        ends = [pl[[0, -1]] for name, pl in self.pieces() if name == "left"]
        return np.array([ends[0][-1], ends[0][0]]) if ends else None

    def drawn(self, x: np.ndarray) -> list[tuple[str, bool, np.ndarray]]:
        """(part, moving?, (k, 2) polyline at the current position) for nodes ``x``."""
        return [(n, n in self.moving, pl + self._displacement(n, x)) for n, pl in self.pieces()]


# ----------------------------------------------------------------------------- force–strain
def _break_strains(breaks: Any, grip_only: bool = False, kind: str | None = None) -> np.ndarray:
    """Strains of break rows; ``grip_only`` rows with a true ``grip``; ``kind`` rows of
    that ``type`` ("fibre"/"junction"; rows without a ``type`` are fibre breaks)."""
    if breaks is None:
        return np.zeros(0)
    if hasattr(breaks, "columns"):  # DataFrame
        if "strain" not in breaks.columns or (grip_only and "grip" not in breaks.columns):
            return np.zeros(0)
        sel = np.ones(len(breaks), dtype=bool)
        if grip_only:
            sel &= breaks["grip"].astype(bool).to_numpy()
        if kind is not None:
            types = breaks["type"].astype(str).to_numpy() if "type" in breaks.columns \
                else np.full(len(breaks), "fibre")
            sel &= types == kind
        vals = np.asarray(breaks["strain"], dtype=np.float64)[sel]
        return vals[np.isfinite(vals)]
    rows = [float(b["strain"]) for b in breaks if b.get("strain") is not None
            and (not grip_only or b.get("grip"))
            and (kind is None or str(b.get("type", "fibre")) == kind)]
    return np.asarray(rows, dtype=np.float64)


def _steps(order: np.ndarray, end: float) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative count of sorted event strains as a step line up to ``end``."""
    xs = np.concatenate([[0.0], np.repeat(order, 2), [max(end, order[-1])]])
    ys = np.concatenate([[0, 0], np.repeat(np.arange(1, order.size + 1), 2)])[: xs.size]
    return xs, ys


def _draw_force_strain(ax: Any, curve: Mapping[str, Any], breaks: Any,
                       summary: Mapping[str, Any] | None, info: RunInfo,
                       reference: Mapping[str, float] | None,
                       paper_breaks: Sequence[tuple[float, int]] = ()) -> None:
    eps = _col(curve, "strain")
    force = _col(curve, "force_mN")
    if info.load == "biaxial" and "force_z_mN" in curve:
        d, t = info.pull_axis, info.second_axis
        ax.plot(eps, force, "-", color="C0", lw=1.3,
                label=f"{_F(d)} vs {_E(d)} (the side moving along {d})")
        eps_z = _col(curve, "strain_z") if "strain_z" in curve else eps
        ax.plot(eps_z, _col(curve, "force_z_mN"), "-", color="C9", lw=1.3,
                label=f"{_F(t)} vs {_E(t)} (the side moving along {t})")
    else:
        ax.plot(eps, force, "-", color="C0", lw=1.3, label=f"force {_F(info.motion_axis)}")
    end = float(eps.max()) if eps.size else 0.0
    fib = _break_strains(breaks, kind="fibre")
    jun = _break_strains(breaks, kind="junction")
    ax2 = None
    if (fib.size or jun.size) and eps.size:
        ax2 = ax.twinx()
        for vals, mk, col, lab in ((fib, "v", "C3", "fibre break"),
                                   (jun, "X", "C2", "junction (bond) break")):
            if not vals.size:
                continue
            ax.plot(vals, np.interp(vals, eps, force), mk, color=col, ms=5, mfc="none",
                    mew=1.0, label=f"{lab} ({vals.size})")
            ax.plot(vals, np.zeros_like(vals), "|", color=col, ms=10, mew=1.0,
                    transform=ax.get_xaxis_transform(), clip_on=False)
            xs, ys = _steps(np.sort(vals), end)
            ax2.plot(xs, ys, "-", color=col, lw=0.8, alpha=0.6,
                     label=f"cumulative {lab}s (right axis)")
        g_eps = _break_strains(breaks, grip_only=True)
        if g_eps.size:
            ax.plot(g_eps, np.interp(g_eps, eps, force), "s", color="C1", ms=7, mfc="none",
                    mew=1.0, label=f"grip break, in the element tied to the frame ({g_eps.size})")
        ax2.set_ylabel("cumulative breaks (count)")
    if paper_breaks:
        ax2 = ax2 if ax2 is not None else ax.twinx()
        pe, pn = zip(*paper_breaks, strict=True)
        ax2.plot(pe, pn, "*", color="C2", ms=9, mfc="none",
                 label="paper §3: cumulative breaks (right axis)")
        ax2.set_ylabel("cumulative breaks (count)")
    if summary:
        fmax = summary.get("max_force_mN")
        emax = summary.get("strain_at_max_force")
        if fmax is not None and emax is not None:
            ax.plot([emax], [fmax], "o", color="k", ms=4,
                    label=f"max {fmax:.3g} mN at {info.strain_symbol} = {emax:.3g}")
        ey = summary.get("yield_strain")
        if ey is not None:
            ax.axvline(ey, color="0.5", lw=0.8, ls="--", label=f"yield {info.strain_symbol} = {ey:.3g}")
        ef = summary.get("total_failure_strain")
        if ef is not None:
            ax.axvline(ef, color="C3", lw=0.8, ls="--",
                       label=f"total failure {info.strain_symbol} = {ef:.3g}")
    if reference:
        if reference.get("max_force_mN") is not None:
            ax.axhline(reference["max_force_mN"], color="C2", lw=0.8, ls=":",
                       label=f"paper max force {reference['max_force_mN']:.3g} mN")
        if reference.get("total_failure_strain") is not None:
            ax.axvline(reference["total_failure_strain"], color="C2", lw=0.8, ls=":",
                       label=f"paper total failure ε = {reference['total_failure_strain']:.3g}")
    ax.set_xlabel(info.strain_label())
    ax.set_ylabel(info.force_label())
    ax.set_xlim(left=0.0)
    ax.grid(alpha=0.3)
    if ax2 is not None:
        ax2.set_xlim(ax.get_xlim())
        ax2.set_ylim(0.0, max(1.0, ax2.get_ylim()[1]))


def _legend_below(fig: Figure | SubFigure, axes: Sequence[Any], ncols: int = 2) -> Any:
    """One legend of every labelled artist of ``axes``, outside below them."""
    handles, labels = [], []
    for a in axes:
        h, lab = a.get_legend_handles_labels()
        handles += h
        labels += lab
    if not handles:
        return None
    return fig.legend(handles, labels, loc="outside lower center", ncols=ncols, fontsize=8,
                      frameon=False)


def force_strain_figure(curve: Mapping[str, Any], breaks: Any = None,
                        summary: Mapping[str, Any] | None = None, *,
                        title: str | None = None,
                        reference: Mapping[str, float] | None = None,
                        info: RunInfo | None = None) -> Figure:
    """Force (mN) vs strain, breaks marked on the curve and as ticks along the strain
    axis (fibre breaks ▼, junction breaks ✕ when ``breaks`` has a ``type`` column;
    grip breaks, rows with a true ``grip``, also boxed □), their cumulative counts on
    the right axis. Biaxial runs show both sides' forces.

    ``breaks``: rows with a ``strain`` column/key (DataFrame, list of dicts or None).
    ``summary``: marks the maximum force, the yield strain and the total failure strain.
    ``reference``: e.g. :data:`PAPER_TABLE2` drawn as dotted guide lines.
    ``title``: default ``info.title("force–strain")``. The legend sits below the axes.
    """
    info = info or RunInfo()
    fig = _new_figure((7.6, 5.6))
    ax = fig.add_subplot(1, 1, 1)
    _draw_force_strain(ax, curve, breaks, summary, info, reference)
    _legend_below(fig, fig.axes)
    ax.set_title(title if title is not None else info.title("force–strain"), fontsize=9)
    return fig


# ----------------------------------------------------------------------------- snapshots
def _segments(x: np.ndarray, conn: np.ndarray, active: np.ndarray) -> np.ndarray:
    return x[conn[active]][:, :, [0, 2]]


def _view_box(x: np.ndarray, frame: FrameView | None, cell: Any) -> np.ndarray:
    """(2, 2) [[xmin, zmin], [xmax, zmax]] of the cell and the drawn frame."""
    if frame is not None:
        pts = np.concatenate([frame._corners()] + [pl for _, _, pl in frame.drawn(x)])
    else:
        lx, lz = float(cell[0]), float(cell[1])
        pts = np.array([[0.0, 0.0], [lx, lz]])
    return np.array([pts.min(axis=0), pts.max(axis=0)])


def _draw_structures(fig: Figure | SubFigure, snaps: Sequence[Mapping[str, Any]],
                     conn: np.ndarray, radius: np.ndarray, cell: Any, *,
                     frame: FrameView | None, scale: StressScale, info: RunInfo,
                     max_cols: int = 4, letters: str = "", spare_um: float = 0.0) -> list[Any]:
    """Draw the x–z structure panels into ``fig``; returns their axes. ``spare_um``:
    width (µm at the panels' scale) left empty on both sides together, so that the
    panels stand side by side without gaps when the figure is wider than they are."""
    conn = np.asarray(conn)
    area = np.pi * np.asarray(radius, dtype=np.float64) ** 2
    n = len(snaps)
    ncol = min(n, max_cols)
    nrow = int(np.ceil(n / ncol))
    xs = [np.asarray(s["x"], dtype=np.float64) for s in snaps]
    boxes = [_view_box(x, frame, cell) for x in xs]
    pad = 0.04 * max(float(cell[0]), float(cell[1]))
    zlo = min(b[0, 1] for b in boxes) - pad
    zhi = max(b[1, 1] for b in boxes) + pad
    widths = [max(boxes[k][1, 0] - boxes[k][0, 0] + 2 * pad
                  for k in range(c, n, ncol)) for c in range(ncol)]
    if spare_um > 0.0:
        gs = fig.add_gridspec(nrow, ncol + 2, width_ratios=[spare_um / 2, *widths,
                                                            spare_um / 2])
        axes = np.array([fig.add_subplot(gs[r, c + 1]) for r in range(nrow)
                         for c in range(ncol)])
    else:
        axes = fig.subplots(nrow, ncol, squeeze=False, width_ratios=widths).ravel()
    cmap = _STRESS_CMAP
    for k, ax in enumerate(axes):
        if k >= n:
            ax.set_visible(False)
            continue
        s, x, (lo, hi) = snaps[k], xs[k], boxes[k]
        a = np.asarray(s["active"], dtype=bool)
        stress = np.asarray(s["axial_force"], dtype=np.float64) / area
        lc = LineCollection(list(_segments(x, conn, a)), cmap=cmap, norm=scale.norm,
                            linewidths=1.1)
        lc.set_array(stress[a])
        ax.add_collection(lc)
        xlim = (lo[0] - pad, hi[0] + pad)
        pts = x[conn[a]][:, :, [0, 2]]
        inside = ((pts[..., 0] >= xlim[0]) & (pts[..., 0] <= xlim[1])
                  & (pts[..., 1] >= zlo) & (pts[..., 1] <= zhi)).all(axis=1)
        n_out = int((~inside).sum())
        if frame is not None:
            for _, moving, pl in frame.drawn(x):
                ax.plot(pl[:, 0], pl[:, 1], "-", color="C1" if moving else "0.25",
                        lw=2.6, solid_capstyle="butt", zorder=3)
            c = frame.cut()
            if c is not None:
                ax.plot(c[:, 0], c[:, 1], ":", color="0.45", lw=0.9, zorder=2)
        else:
            lx, lz = float(cell[0]), float(cell[1])
            ax.plot([0, lx, lx, 0, 0], [0, 0, lz, lz, 0], color="0.6", lw=0.6, ls="--")
        ax.set_xlim(*xlim)
        ax.set_ylim(zlo, zhi)
        ax.set_aspect("equal", adjustable="box")
        head = s.get("label") or info.strain_value(float(s["strain"]))
        if letters and k < len(letters):
            head = f"({letters[k]}) {head}"
        n_eroded = int((~a).sum())
        sub = []
        if n_eroded:
            sub.append(f"{n_eroded} eroded element" + ("s" if n_eroded > 1 else ""))
        if n_out:
            sub.append(f"{n_out} outside the view")
        ax.set_title(head + ("\n" + ", ".join(sub) if sub else ""), fontsize=8.5)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (µm)", fontsize=8)
        if k % ncol == 0:
            ax.set_ylabel("z (µm)", fontsize=8)
        else:
            ax.tick_params(labelleft=False)
    from matplotlib.cm import ScalarMappable

    used = list(axes[:n])
    sm = ScalarMappable(norm=scale.norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=used, extend="both", shrink=0.9, pad=0.01, aspect=25)
    cb.set_label(f"nominal axial stress N/(πr²) (GPa)\nrange {scale.basis}",
                 fontsize=7.5)
    for lab, v in scale.marks:
        if scale.vmin <= v <= scale.vmax:
            cb.ax.axhline(v, color="w", lw=0.8)
            cb.ax.text(1.6, v, f" {lab}", transform=cb.ax.get_yaxis_transform(),
                       va="center", fontsize=7)
    cb.ax.tick_params(labelsize=7)
    return used


def _structures_size(snaps: Sequence[Mapping[str, Any]], frame: FrameView | None,
                     cell: Any, max_cols: int, width_in: float,
                     row_in: float) -> tuple[float, float, float]:
    """(width, height, scale) in inches, inches per µm, of the structure panels at
    one scale that fits ``width_in`` and at most ``row_in`` per row, titles included."""
    ncol = min(len(snaps), max_cols)
    nrow = int(np.ceil(len(snaps) / ncol))
    boxes = [_view_box(np.asarray(s["x"], dtype=np.float64), frame, cell) for s in snaps]
    w_um = sum(max(b[1, 0] - b[0, 0] for b in boxes[c::ncol]) for c in range(ncol))
    h_um = max(b[1, 1] for b in boxes) - min(b[0, 1] for b in boxes)
    s_in = min(width_in / w_um, row_in / h_um)
    return s_in * w_um * 1.08, (s_in * h_um * 1.08 + 0.75) * nrow, s_in


def _frame_legend(fig: Figure | SubFigure, frame: FrameView | None, note: str) -> None:
    if frame is None:
        return
    h = [Line2D([], [], color="0.25", lw=2.6), Line2D([], [], color="C1", lw=2.6)]
    lab = ["fixed frame " + ("sides" if frame.load == "biaxial" else "half"),
           "moving frame " + ("sides" if frame.load == "biaxial" else "half")]
    if frame.load != "biaxial":
        h.append(Line2D([], [], color="0.45", ls=":", lw=0.9))
        lab.append("the cut (undeformed)")
    h.append(Line2D([], [], lw=0))
    lab.append(note)
    wide = fig.figure.get_figwidth() >= 9.0
    fig.legend(h, lab, loc="outside lower center", ncols=len(h) if wide else 2,
               fontsize=7.5, frameon=False)


_VIEW_NOTE = "view: the cell and the frame; detached pieces beyond it are clipped"


def snapshots_figure(snapshots: Sequence[Mapping[str, Any]], conn: np.ndarray,
                     radius: np.ndarray, cell: Any, *,
                     max_panels: int = 8, title: str | None = None,
                     frame: FrameView | None = None, scale: StressScale | None = None,
                     info: RunInfo | None = None) -> Figure:
    """Planar (x–z) structure at each snapshot, as the paper's Figs 5–6.

    Each snapshot needs ``x`` (N, 3), ``axial_force`` (E,) mN, ``active`` (E,) and
    ``strain``; an optional ``label`` replaces the panel's "ε = …" (e.g. "final
    state"). Broken (eroded) elements are omitted; elements are coloured by their
    nominal axial stress N/(πr²) in GPa on the fixed range ``scale`` (from
    :func:`stress_scale`; without one, ± the largest stress drawn). ``frame`` draws
    the fixed and the moving frame part where their tied nodes are and the cut; the
    view of each panel is the cell and the frame (pieces that flew beyond it are
    clipped and counted in the panel title). Panels are as wide as their view (no
    dead space), up to 4 per row; more than ``max_panels`` snapshots are thinned,
    keeping the first and the last.
    """
    info = info or RunInfo()
    snaps = list(snapshots)
    if len(snaps) > max_panels:
        keep = np.unique(np.linspace(0, len(snaps) - 1, max_panels).round().astype(int))
        snaps = [snaps[int(k)] for k in keep]
    if not snaps:
        fig = _new_figure((5.0, 3.0))
        fig.text(0.5, 0.5, "no snapshots recorded", ha="center", va="center")
        return fig
    scale = scale or _default_scale(snaps, radius)
    w_in, h_in, _ = _structures_size(snaps, frame, cell, 4, 11.5, 2.6)
    fig = _new_figure((w_in + 1.6, h_in + 1.2))
    _draw_structures(fig, snaps, conn, radius, cell, frame=frame, scale=scale, info=info)
    _frame_legend(fig, frame, _VIEW_NOTE)
    fig.suptitle(title if title is not None else info.title("structure (x–z)"), fontsize=9)
    return fig


# ----------------------------------------------------------------------------- orientation
def _hermans_name(curve: Mapping[str, Any]) -> str:
    return "hermans_x" if "hermans_x" in curve else "hermans"  # earlier curve.csv files


def _draw_orientation(ax: Any, curve: Mapping[str, Any], info: RunInfo) -> None:
    ax.plot(_col(curve, "strain"), _col(curve, _hermans_name(curve)), "-", color="C4")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel(info.strain_label())
    ax.set_ylabel(f"Hermans orientation parameter f = 2⟨cos²φ⟩ − 1\n"
                  f"(φ: element angle in x–z from {info.motion_axis}; –)")
    ax.set_ylim(-1.05, 1.05)
    ax.set_xlim(left=0.0)
    ax.grid(alpha=0.3)
    sec = ax.secondary_yaxis("right", functions=(lambda f: 0.5 * (f + 1.0),
                                                 lambda c: 2.0 * c - 1.0))
    sec.set_ylabel("⟨cos²φ⟩ (–)")


def orientation_figure(curve: Mapping[str, Any], *, title: str | None = None,
                       info: RunInfo | None = None) -> Figure:
    """Hermans orientation parameter f = 2⟨cos²φ⟩ − 1 vs strain; φ is each element's
    in-plane (x–z) angle from the direction of the moving half's motion (the test
    direction for tension and biaxial, across it for shear; the axis of the
    ``hermans_x`` column): 0 isotropic, 1 all along that axis, −1 all across it."""
    info = info or RunInfo()
    fig = _new_figure((6.6, 4.4))
    ax = fig.add_subplot(1, 1, 1)
    _draw_orientation(ax, curve, info)
    ax.set_title(title if title is not None else
                 info.title(f"fibre orientation about {info.motion_axis} ("
                            + ("the shear motion, across the test direction)"
                               if info.load == "shear" else "the test direction)")),
                 fontsize=9)
    return fig


# ----------------------------------------------------------------------------- energies
_ENERGY_COLUMNS = (
    ("external_work_nJ", "external work (frame)"),
    ("strain_energy_nJ", "elastic strain energy"),
    ("plastic_work_nJ", "plastic dissipation"),
    ("kinetic_nJ", "kinetic energy"),
    ("contact_energy_nJ", "contact energy (stored)"),
    ("friction_work_nJ", "friction dissipation"),
    ("fragment_drag_work_nJ", "drag on detached pieces"),
)


def energies_figure(curve: Mapping[str, Any], *, warn_ratio: float | None = None,
                    title: str | None = None, info: RunInfo | None = None) -> Figure:
    """Energies (nJ) vs strain, and below the kinetic-to-internal energy ratio with the
    quasi-static limit ``warn_ratio`` (default ``case.QUASI_STATIC_LIMIT``, 6 %) and the
    energy-balance error."""
    if warn_ratio is None:
        from .case import QUASI_STATIC_LIMIT

        warn_ratio = QUASI_STATIC_LIMIT
    info = info or RunInfo()
    eps = _col(curve, "strain")
    fig = _new_figure((7.2, 7.0))
    ax, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=[2.0, 1.0])
    for k, (name, label) in enumerate(_ENERGY_COLUMNS):
        if name in curve:
            ax.plot(eps, _col(curve, name), "-", color=f"C{k}", lw=1.1, label=label)
    ax.set_ylabel("energy (nJ)")
    ax.grid(alpha=0.3)
    ke = _col(curve, "kinetic_nJ")
    internal = _col(curve, "strain_energy_nJ") + _col(curve, "plastic_work_nJ") \
        if "plastic_work_nJ" in curve else _col(curve, "strain_energy_nJ")
    if ke.size and internal.size == ke.size:
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(internal > 1e-12, ke / internal, np.nan)
        ax2.semilogy(eps, np.clip(ratio, 1e-8, None), "-", color="C8", lw=1.0,
                     label="kinetic / internal energy")
    if "energy_error" in curve:
        err = _col(curve, "energy_error")
        ax2.semilogy(eps, np.clip(err, 1e-8, None), "-", color="0.4", lw=0.8,
                     label="energy-balance error")
    ax2.axhline(warn_ratio, color="C8", lw=0.8, ls="--",
                label=f"quasi-static limit {warn_ratio:.0%}")
    ax2.set_xlabel(info.strain_label())
    ax2.set_ylabel("ratio (–)")
    ax2.grid(alpha=0.3, which="both")
    ax2.set_xlim(left=0.0)
    _legend_below(fig, [ax, ax2], ncols=3)
    ax.set_title(title if title is not None else info.title("energies"), fontsize=9)
    return fig


# ----------------------------------------------------------------------------- Figs 5–6
def paper_figure(curve: Mapping[str, Any], breaks: Any, summary: Mapping[str, Any] | None,
                 snapshots: Sequence[Mapping[str, Any]], conn: np.ndarray,
                 radius: np.ndarray, cell: Any, *, info: RunInfo,
                 frame: FrameView | None = None, scale: StressScale | None = None,
                 title: str | None = None) -> Figure:
    """The seed paper's Fig. 5 (no fibre breaks) or Fig. 6 (with breaks) for one run,
    in one picture: the force–strain curve with the strains of the structure panels
    marked (b, c, d …), the reorientation (Hermans parameter about the motion axis)
    against strain, and the stress-coloured x–z structures at those strains
    (``snapshots``, e.g. at :func:`paper_figure_strains`; a run that ended before the
    last of them shows its final state instead). With fibre breaks the paper's
    numbers (Table 2 means, the §3 break counts) are drawn as guides."""
    snaps = list(snapshots)
    w_in, h_in, s_in = _structures_size(snaps, frame, cell, 7, 10.0, 3.4) if snaps \
        else (0.0, 0.0, 1.0)
    h_bottom = h_in + 1.1
    fig = _new_figure((12.5, 5.0 + h_bottom))
    subs: Any = fig.subfigures(2, 1, height_ratios=[5.0, h_bottom])
    top, bottom = subs[0], subs[1]
    ax_f, ax_o = top.subplots(1, 2, width_ratios=[1.9, 1.0])
    fail = bool(info.failure)
    _draw_force_strain(ax_f, curve, breaks, summary, info,
                       PAPER_TABLE2 if fail and info.load == "tension" else None,
                       PAPER_FIG6_BREAKS if fail and info.load == "tension" else ())
    letters = "bcdefgh"
    eps = _col(curve, "strain")
    force = _col(curve, "force_mN")
    for k, s in enumerate(snaps[: len(letters)]):
        e = float(s["strain"])
        ax_f.axvline(e, color="0.3", lw=0.6, ls=":")
        if eps.size:
            ax_f.annotate(f"({letters[k]})", (e, float(np.interp(e, eps, force))),
                          textcoords="offset points", xytext=(3, 6), fontsize=8)
    ax_f.set_title("(a) force–strain", loc="left", fontsize=9)
    _draw_orientation(ax_o, curve, info)
    ax_o.set_title("reorientation", loc="left", fontsize=9)
    _legend_below(top, top.axes, ncols=3)
    if snaps:
        scale = scale or _default_scale(snaps, radius)
        _draw_structures(bottom, snaps, conn, radius, cell, frame=frame, scale=scale,
                         info=info, max_cols=len(letters), letters=letters,
                         spare_um=max(0.0, (10.0 - w_in) / s_in))
        _frame_legend(bottom, frame, _VIEW_NOTE)
    else:
        bottom.text(0.5, 0.5, "no structure snapshots stored", ha="center", va="center")
    which = "Fig. 6 (with fibre breaks)" if fail else "Fig. 5 (without fibre breaks)"
    fig.suptitle(title if title is not None else info.title(f"as the seed paper's {which}"),
                 fontsize=10)
    return fig
