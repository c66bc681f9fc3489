"""The network data structure: fibre centre lines as CSR polylines.

A :class:`Network` is pure geometry plus per-fibre data. Its points are already the
finite-element nodes (fibres are discretised at generation with a target element
length), so a network before deposition, after deposition, or read back from an
LS-DYNA deck are all the same kind of object.

Coordinates follow the seed paper: the cell lies in the x–z plane, y is vertical
(the stacking direction of the initial parallel planes). Units: µm.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Network:
    """Fibre centre lines.

    Attributes
    ----------
    points : (P, 3) float64, µm
        Node coordinates of all fibres, fibre after fibre.
    fibre_ptr : (F+1,) int64
        Fibre ``f`` owns ``points[fibre_ptr[f]:fibre_ptr[f+1]]`` (at least 2 points).
    diameter : (F,) float64, µm
        Fibre diameter (solid circular section).
    material : (F,) int64
        Index of each fibre's material in the case's material list (0 by default).
    cell : (2,) float64, µm
        ``(Lx, Lz)``: the cell spans ``[0, Lx] × [0, Lz]`` in the x–z plane.
    angle : (F,) float64, rad
        In-plane angle of each fibre's axis from the +x axis, in ``[0, π)``
        (as generated; not updated by deposition).
    meta : dict
        JSON-serialisable metadata (seed, generator parameters, stage, ...).
    """

    points: np.ndarray
    fibre_ptr: np.ndarray
    diameter: np.ndarray
    material: np.ndarray
    cell: np.ndarray
    angle: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_fibres(self) -> int:
        return int(self.fibre_ptr.shape[0] - 1)

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    def fibre_points(self, f: int) -> np.ndarray:
        """(n_f, 3) view of fibre ``f``'s points."""
        return self.points[self.fibre_ptr[f] : self.fibre_ptr[f + 1]]

    def fibre_lengths(self) -> np.ndarray:
        """(F,) arc length of each fibre, µm."""
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        out = np.empty(self.n_fibres)
        for f in range(self.n_fibres):
            a, b = self.fibre_ptr[f], self.fibre_ptr[f + 1]
            out[f] = seg[a : b - 1].sum()
        return out

    def segments(self) -> np.ndarray:
        """(E, 2) int64 node indices of every segment (element), fibre after fibre."""
        rows = []
        for f in range(self.n_fibres):
            a, b = int(self.fibre_ptr[f]), int(self.fibre_ptr[f + 1])
            idx = np.arange(a, b - 1, dtype=np.int64)
            rows.append(np.stack([idx, idx + 1], axis=1))
        if not rows:
            return np.zeros((0, 2), dtype=np.int64)
        return np.concatenate(rows, axis=0)

    def segment_fibre(self) -> np.ndarray:
        """(E,) int64 fibre index of every segment."""
        counts = np.diff(self.fibre_ptr) - 1
        return np.repeat(np.arange(self.n_fibres, dtype=np.int64), counts)

    def with_points(self, points: np.ndarray, **meta: Any) -> Network:
        """A copy with new point coordinates (same topology), metadata updated."""
        points = np.ascontiguousarray(points, dtype=np.float64)
        if points.shape != self.points.shape:
            raise ValueError(
                f"points: shape {points.shape} does not match the network's {self.points.shape}"
            )
        m = dict(self.meta)
        m.update(meta)
        return Network(points, self.fibre_ptr, self.diameter, self.material, self.cell,
                       self.angle, m)
