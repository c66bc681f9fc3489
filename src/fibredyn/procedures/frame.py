"""The rigid square frame around the cell and its cut (seed paper §2, Fig. 4).

Every fibre end lies on the cell boundary (x = 0, x = Lx, z = 0 or z = Lz). The frame
is cut at its centre line x = Lx/2: ends with x < Lx/2 belong to the left half, the
others to the right half. For biaxial loading the frame is cut into its four sides
instead (each end goes to the side it is nearest to).
"""

from __future__ import annotations

import numpy as np

from ..model import Model


def end_nodes(model: Model) -> np.ndarray:
    """(2F,) every fibre's first and last node."""
    return model.fibre_end_nodes().ravel()


def split_halves(model: Model, x: np.ndarray, cell) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) end-node arrays of the frame cut at x = Lx/2."""
    ends = end_nodes(model)
    right = x[ends, 0] >= 0.5 * float(cell[0])
    return ends[~right], ends[right]


def split_sides(model: Model, x: np.ndarray, cell) -> dict[str, np.ndarray]:
    """End nodes by nearest side: ``left`` (x=0), ``right`` (x=Lx), ``bottom`` (z=0),
    ``top`` (z=Lz)."""
    ends = end_nodes(model)
    Lx, Lz = float(cell[0]), float(cell[1])
    p = x[ends]
    d = np.stack([p[:, 0], Lx - p[:, 0], p[:, 2], Lz - p[:, 2]], axis=1)
    side = np.argmin(np.abs(d), axis=1)
    names = ("left", "right", "bottom", "top")
    return {n: ends[side == k] for k, n in enumerate(names)}


def bridging_fibres(model: Model, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """(F,) bool: fibres with one end on each half (they carry load directly)."""
    ends = model.fibre_end_nodes()
    lset = np.isin(ends, left)
    rset = np.isin(ends, right)
    return (lset[:, 0] & rset[:, 1]) | (lset[:, 1] & rset[:, 0])
