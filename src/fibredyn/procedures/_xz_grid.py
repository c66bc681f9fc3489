"""A uniform x–z grid of node positions: which nodes may lie near a set of points.

The active-set deposition asks, many times per stage, for the nodes within a radius of
a fibre's nodes (hundreds of query points whose balls overlap). A k-d tree answers each
point separately and returns every node once per ball it falls in; this grid merges the
balls at the level of its cells (``np.unique`` over a few cell keys per point), so each
candidate comes once, and the exact distance test is left to the caller.

Units: µm.
"""

from __future__ import annotations

import numpy as np

#: offset that keeps cell indices positive in the packed key (cells of ≥ 0.1 µm: any
#: coordinate within ±10⁵ µm)
_OFF = 1 << 20


class XZGrid:
    """Nodes binned by their x–z position ``xz`` (N, 2) into square cells of ``cell`` µm;
    ``ids`` (N,): the node ids that :meth:`candidates` returns (default 0..N−1)."""

    def __init__(self, xz: np.ndarray, cell: float, ids: np.ndarray | None = None) -> None:
        self.cell = float(cell)
        keys = self._keys(np.floor(xz / self.cell).astype(np.int64))
        order = np.argsort(keys, kind="stable")
        self.keys = keys[order]
        self.order = order if ids is None else np.asarray(ids, dtype=np.int64)[order]

    @staticmethod
    def _keys(ij: np.ndarray) -> np.ndarray:
        return (ij[:, 0] + _OFF) * (2 * _OFF) + (ij[:, 1] + _OFF)

    def candidates(self, pts: np.ndarray, radius: float) -> np.ndarray:
        """Ids (unsorted, each once) of the binned nodes in the cells that a disc of
        ``radius`` µm around any of ``pts`` (M, 2) overlaps: a superset of the nodes
        within ``radius`` of the points at their binned positions."""
        k = int(np.ceil(radius / self.cell))
        ij = np.floor(pts / self.cell).astype(np.int64)
        ij = np.unique(ij, axis=0)
        d = np.arange(-k, k + 1)
        di, dj = np.meshgrid(d, d, indexing="ij")
        cells = (ij[:, None, :] + np.stack([di.ravel(), dj.ravel()], axis=1)[None]).reshape(-1, 2)
        q = np.unique(self._keys(cells))
        lo = np.searchsorted(self.keys, q, side="left")
        hi = np.searchsorted(self.keys, q, side="right")
        n = hi - lo
        keep = n > 0
        lo, n = lo[keep], n[keep]
        if n.size == 0:
            return np.zeros(0, dtype=np.int64)
        start = np.repeat(lo - np.concatenate([[0], np.cumsum(n)[:-1]]), n)
        return self.order[start + np.arange(int(n.sum()))]
