"""Figures of a network: planar (x–z) and vertical (x–y) views, as the seed paper's Fig. 2.

Uses :class:`matplotlib.figure.Figure` with the Agg canvas directly (no pyplot
global state), so it is safe in worker processes and threads.
"""

from __future__ import annotations

import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from fibredyn.io.network_file import atomic_output
from fibredyn.network.types import Network

__all__ = ["network_views_figure", "plot_network_views"]


def _fibre_colours(n: int) -> np.ndarray:
    """(n, 4) RGBA, one per fibre, from a qualitative colour cycle."""
    from matplotlib import colormaps

    cmap = colormaps["tab20"]
    return np.array([cmap(i % 20) for i in range(n)])


def _segments_2d(network: Network, a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
    """(E, 2, 2) segment end points in coordinates (a, b) and (E,) fibre index."""
    seg = network.segments()
    pts = network.points[:, [a, b]]
    return pts[seg], network.segment_fibre()


def network_views_figure(network: Network, title: str | None = None,
                         figsize: tuple[float, float] = (12.0, 5.5)) -> Figure:
    """Figure with the planar view (x–z, left) and vertical view (x–y, right).

    Each fibre has its own colour; line widths are nominal (not to scale with the
    diameter). Axes in µm; the planar view has equal aspect and shows the cell
    outline.
    """
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    ax_p, ax_v = fig.subplots(1, 2, width_ratios=[1.0, 1.25])
    colours = _fibre_colours(network.n_fibres)
    lx, lz = float(network.cell[0]), float(network.cell[1])
    if network.n_fibres:
        for ax, (a, b) in ((ax_p, (0, 2)), (ax_v, (0, 1))):
            segs, fib = _segments_2d(network, a, b)
            ax.add_collection(LineCollection(list(segs), colors=colours[fib], linewidths=0.8))
            ax.autoscale_view()
    ax_p.plot([0, lx, lx, 0, 0], [0, 0, lz, lz, 0], color="0.4", lw=0.8, ls="--")
    ax_p.set_aspect("equal")
    ax_p.set_xlabel("x (µm)")
    ax_p.set_ylabel("z (µm)")
    ax_p.set_title("a  planar view (x–z)", loc="left")
    ax_v.set_xlabel("x (µm)")
    ax_v.set_ylabel("y (µm)")
    ax_v.set_title("b  vertical view (x–y)", loc="left")
    if network.n_fibres:
        y = network.points[:, 1]
        r = float(network.diameter.max()) / 2.0
        pad = max(0.02 * float(y.max() - y.min()), r)
        ax_v.set_ylim(float(y.min()) - pad, float(y.max()) + pad)
    if title:
        fig.suptitle(title)
    return fig


def plot_network_views(network: Network, path: str | os.PathLike, title: str | None = None,
                       *, dpi: int = 150) -> None:
    """Write :func:`network_views_figure` as a PNG to ``path`` (atomically)."""
    fig = network_views_figure(network, title)
    with atomic_output(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
