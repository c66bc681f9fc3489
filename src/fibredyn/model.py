"""The finite-element model: fibres as chains of 2-node 3D beams, as flat arrays.

A :class:`Model` is built once (Python, outside the time loop) and then read by the
kernels as struct-of-arrays. All lengths in µm. Every node has 6 DOF
(3 translations, 3 rotations); nodes and elements of a fibre are contiguous.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .materials import ElastoPlastic
from .network.types import Network


def resample_polyline(points: np.ndarray, element_length: float) -> np.ndarray:
    """Resample a polyline (P, 3) into ``ceil(length / element_length)`` equal arcs."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    n = max(1, int(np.ceil(total / element_length - 1e-9)))
    st = np.linspace(0.0, total, n + 1)
    return np.stack([np.interp(st, s, points[:, k]) for k in range(3)], axis=1)


def reference_frames(x: np.ndarray, conn: np.ndarray) -> np.ndarray:
    """(E, 3, 3) reference frames: column 0 along the element, column 1 the unit
    vector nearest to +y (vertical) orthogonal to it (or +x for vertical elements)."""
    d = x[conn[:, 1]] - x[conn[:, 0]]
    e1 = d / np.linalg.norm(d, axis=1)[:, None]
    ref = np.zeros_like(e1)
    ref[:, 1] = 1.0
    vertical = np.abs(e1[:, 1]) > 0.9
    ref[vertical] = [1.0, 0.0, 0.0]
    e2 = ref - np.sum(ref * e1, axis=1)[:, None] * e1
    e2 /= np.linalg.norm(e2, axis=1)[:, None]
    e3 = np.cross(e1, e2)
    return np.ascontiguousarray(np.stack([e1, e2, e3], axis=2))


@njit(cache=True)
def _arc_ends(L: np.ndarray, fibre_elems: np.ndarray) -> np.ndarray:
    """(E,) arc length at the far end of each element along its fibre, µm: the running
    sum of the lengths ``L`` (E,) µm within each fibre (``fibre_elems`` (F + 1,)), added
    in element order as ``np.cumsum`` adds."""
    arc1 = np.empty_like(L)
    for f in range(fibre_elems.shape[0] - 1):
        acc = 0.0
        for e in range(fibre_elems[f], fibre_elems[f + 1]):
            acc += L[e]
            arc1[e] = acc
    return arc1


@dataclass
class Model:
    """Beam model arrays (grow through the builders; read by the solver).

    Attributes (shapes; units)
    --------------------------
    x0 : (N, 3) reference node coordinates, µm.
    conn : (E, 2) int64 element connectivity.
    fibre : (E,) int64 fibre of each element.
    radius : (E,) section radius, µm (solid circle).
    mat : (E,) int64 index into ``materials``.
    fibre_nodes : (F+1,) int64 CSR pointer of nodes per fibre.
    fibre_elems : (F+1,) int64 CSR pointer of elements per fibre.
    materials : list of :class:`~fibredyn.materials.ElastoPlastic`.
    """

    x0: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    conn: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    fibre: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    radius: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mat: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    fibre_nodes: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    fibre_elems: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    materials: list[ElastoPlastic] = field(default_factory=list)

    # ------------------------------------------------------------------ builders
    def add_material(self, material: ElastoPlastic) -> int:
        """Register a material (once) and return its index."""
        if not isinstance(material, ElastoPlastic):
            raise TypeError(f"material: expected ElastoPlastic, got {type(material).__name__}")
        for i, m in enumerate(self.materials):
            if m is material or m == material:
                return i
        self.materials.append(material)
        return len(self.materials) - 1

    def add_fibre(
        self,
        points: np.ndarray,
        diameter: float,
        material: ElastoPlastic,
        element_length: float | None = None,
    ) -> int:
        """Add a fibre along the polyline ``points`` (P, 3) µm.

        With ``element_length`` (µm) the polyline is resampled into equal elements
        no longer than it; otherwise every point becomes a node. ``diameter`` in µm.
        Returns the fibre index.
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2:
            raise ValueError(f"points: shape {pts.shape} given, need (P >= 2, 3)")
        if not np.all(np.isfinite(pts)):
            raise ValueError("points: contain NaN or inf")
        if not (np.isfinite(diameter) and diameter > 0):
            raise ValueError(f"diameter = {diameter!r} µm: must be a positive finite number")
        if element_length is not None:
            if not (np.isfinite(element_length) and element_length > 0):
                raise ValueError(
                    f"element_length = {element_length!r} µm: must be positive and finite")
            pts = resample_polyline(pts, element_length)
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(seg <= 1e-12):
            raise ValueError("points: consecutive points coincide (zero-length element)")
        mid = self.add_material(material)
        n0 = self.x0.shape[0]
        ne = pts.shape[0] - 1
        idx = np.arange(n0, n0 + ne, dtype=np.int64)
        f = self.n_fibres
        self.x0 = np.concatenate([self.x0, pts])
        self.conn = np.concatenate([self.conn, np.stack([idx, idx + 1], axis=1)])
        self.fibre = np.concatenate([self.fibre, np.full(ne, f, dtype=np.int64)])
        self.radius = np.concatenate([self.radius, np.full(ne, 0.5 * diameter)])
        self.mat = np.concatenate([self.mat, np.full(ne, mid, dtype=np.int64)])
        self.fibre_nodes = np.append(self.fibre_nodes, n0 + pts.shape[0])
        self.fibre_elems = np.append(self.fibre_elems, self.conn.shape[0])
        return f

    @classmethod
    def from_network(cls, network: Network, materials: list[ElastoPlastic]) -> Model:
        """One fibre per network polyline; the network points become the nodes."""
        m = cls()
        for f in range(network.n_fibres):
            mi = int(network.material[f])
            if mi < 0 or mi >= len(materials):
                raise ValueError(f"network fibre {f}: material index {mi} not in 0..{len(materials) - 1}")
            m.add_fibre(network.fibre_points(f), float(network.diameter[f]), materials[mi])
        return m

    def to_network(self, x: np.ndarray | None = None, cell=(100.0, 100.0), **meta) -> Network:
        """The model's geometry (reference, or the given positions ``x``) as a Network."""
        pts = self.x0 if x is None else np.asarray(x, dtype=np.float64)
        nf = self.n_fibres
        diam = np.array([2.0 * self.radius[self.fibre_elems[f]] for f in range(nf)])
        matf = np.array([self.mat[self.fibre_elems[f]] for f in range(nf)], dtype=np.int64)
        ang = np.zeros(nf)
        for f in range(nf):
            p = pts[self.fibre_nodes[f + 1] - 1] - pts[self.fibre_nodes[f]]
            ang[f] = np.arctan2(p[2], p[0]) % np.pi
        return Network(np.ascontiguousarray(pts), self.fibre_nodes.copy(), diam, matf,
                       np.asarray(cell, dtype=np.float64), ang, dict(meta))

    def rebased(self, x: np.ndarray) -> Model:
        """A copy whose stress-free reference geometry is ``x`` (N, 3): the deposited
        shape becomes the new reference and all residual stress is dropped."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape != self.x0.shape:
            raise ValueError(f"x: shape {x.shape} does not match the model's {self.x0.shape}")
        return Model(x.copy(), self.conn.copy(), self.fibre.copy(), self.radius.copy(),
                     self.mat.copy(), self.fibre_nodes.copy(), self.fibre_elems.copy(),
                     list(self.materials))

    # ------------------------------------------------------------------ derived
    @property
    def n_nodes(self) -> int:
        return int(self.x0.shape[0])

    @property
    def n_elements(self) -> int:
        return int(self.conn.shape[0])

    @property
    def n_fibres(self) -> int:
        return int(self.fibre_nodes.shape[0] - 1)

    def lengths(self) -> np.ndarray:
        """(E,) reference element lengths, µm."""
        return np.linalg.norm(self.x0[self.conn[:, 1]] - self.x0[self.conn[:, 0]], axis=1)

    def frames(self) -> np.ndarray:
        """(E, 3, 3) reference element frames."""
        return reference_frames(self.x0, self.conn)

    def arc_coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """(E,), (E,): reference arc length of each element's ends along its fibre, µm."""
        L = self.lengths()
        arc1 = _arc_ends(L, np.ascontiguousarray(self.fibre_elems, dtype=np.int64))
        return arc1 - L, arc1

    def fibre_end_nodes(self) -> np.ndarray:
        """(F, 2) first and last node of every fibre."""
        return np.stack([self.fibre_nodes[:-1], self.fibre_nodes[1:] - 1], axis=1)

    def element_fibre_local_index(self) -> np.ndarray:
        """(E,) index of each element within its fibre."""
        return np.arange(self.n_elements) - self.fibre_elems[self.fibre]
