"""The beam element family as seen by the solver: parameters, masses, time steps.

:class:`BeamForces` holds the element arrays and calls the Numba kernels of
:mod:`._beam_kernel`; it has no time loop of its own.
"""

from __future__ import annotations

import numpy as np

from ..materials import material_arrays
from ..model import Model
from ._beam_kernel import (
    beam_internal_forces,
    beam_internal_forces_serial,
    use_chunked_kernel,
)
from .section import CircularSection, cowper_shear_factor

#: elements per chunk of the parallel kernel (at least) and the most chunks: the chunks
#: depend on the model only, never on the thread count, so sums are the same bits
CHUNK_MIN_ELEMENTS = 64
MAX_CHUNKS = 64


class BeamForces:
    """Internal forces of every beam of a model.

    Parameters
    ----------
    model : Model
    section : CircularSection
        Section integration rule (default 3 rings × 12 angles).
    failure : bool
        Erode elements whose effective plastic strain reaches the material's
        failure value (the paper's case 2). ``False`` reproduces its case 1.
    """

    def __init__(self, model: Model, section: CircularSection | None = None,
                 failure: bool = True) -> None:
        if model.n_elements == 0:
            raise ValueError("model: has no elements; add fibres first")
        self.model = model
        self.section = section or CircularSection()
        self.failure = bool(failure)
        self.conn = np.ascontiguousarray(model.conn, dtype=np.int64)
        self.e0 = model.frames()
        self.L0 = model.lengths()
        self.radius = np.ascontiguousarray(model.radius, dtype=np.float64)
        self.mat = np.ascontiguousarray(model.mat, dtype=np.int64)
        self.props, self.table, self.ntab = material_arrays(model.materials)
        nus = self.props[:, 1]
        if self.section.shear_factor is None:
            self.shear_k = np.array([cowper_shear_factor(nu) for nu in nus])
        else:
            self.shear_k = np.full(len(nus), float(self.section.shear_factor))
        self.qy, self.qz, self.qw = self.section.points()
        n_chunks = int(min(max(1, self.conn.shape[0] // CHUNK_MIN_ELEMENTS), MAX_CHUNKS))
        #: (C, 40 + 2K + 2Q) scratch of the section loops, one row per chunk
        self.scratch = np.zeros((n_chunks,
                                 40 + 2 * self.table.shape[1] + 2 * self.qw.shape[0]))
        #: (C, 3) the chunk sums (U, W_p, failures)
        self.chunk_sums = np.zeros((n_chunks, 3))
        #: (E,) bool or None: elements not computed (:meth:`skip`)
        self.skipped: np.ndarray | None = None

    def skip(self, elements: np.ndarray) -> None:
        """Leave the internal forces of ``elements`` (an (E,) bool mask) out: for
        elements whose two nodes are held in all DOFs, whose forces act only on held
        DOFs. Their strain energy is then not in ``U``; contact still sees them (it
        uses the state's ``active`` flags). Only without failure (erosion would mark
        the kernel's flags, not the state's)."""
        if self.failure:
            raise ValueError("skip: elements can be left out only with failure off")
        mask = np.asarray(elements, dtype=np.bool_)
        if mask.shape != self.L0.shape:
            raise ValueError(f"skip: a mask of shape {self.L0.shape} is needed, got {mask.shape}")
        self.skipped = mask if mask.any() else None

    def kernel_active(self, es: dict[str, np.ndarray]) -> np.ndarray:
        """(E,) the ``active`` flags the element kernel gets: the state's, or (elements
        skipped) a copy without the skipped ones."""
        if self.skipped is None:
            return es["active"]
        return es["active"] & ~self.skipped

    @property
    def n_chunks(self) -> int:
        """Chunks of elements of the kernel (> 1: the chunked, parallel kernel)."""
        return int(self.scratch.shape[0])

    def kernel_arrays(self, es: dict[str, np.ndarray]) -> tuple:
        """The element arrays of the beam kernels (:mod:`._beam_kernel`), in their order:
        ``(conn, e0, L0, radius, mat, props, table, ntab, shear_k, qy, qz, qw, scratch,
        chunk_sums, failure, active)``, ``active`` being :meth:`kernel_active` of ``es``
        (for :meth:`compute` and the solver's compiled blocks)."""
        return (self.conn, self.e0, self.L0, self.radius, self.mat, self.props,
                self.table, self.ntab, self.shear_k, self.qy, self.qz, self.qw,
                self.scratch, self.chunk_sums, self.failure, self.kernel_active(es))

    # ------------------------------------------------------------------ state
    def init_state(self) -> dict[str, np.ndarray]:
        """Fresh section state: plastic strain and equivalent plastic strain (E, Q),
        'yielded' and 'active' flags (E,), element outputs (E, 4)."""
        E, Q = self.conn.shape[0], self.qw.shape[0]
        return {
            "eps_p": np.zeros((E, Q)),
            "alpha": np.zeros((E, Q)),
            "yielded": np.zeros(E, dtype=np.bool_),
            "active": np.ones(E, dtype=np.bool_),
            "el_out": np.zeros((E, 4)),
            "f_el": np.zeros((E, 12)),
        }

    def compute(self, x, R, es: dict[str, np.ndarray], f_int: np.ndarray):
        """Fill ``f_int`` (N, 6) with the assembled internal forces at positions ``x``
        and rotations ``R``; update the section state ``es``.

        Returns ``(U, dW_plastic, n_new_failures)`` in nJ, nJ, count."""
        # the chunked kernel also on one thread and for one chunk: its compiled loop is
        # faster than the serial twin's (134 against 176 µs at 447 elements, one thread,
        # 2026-12-24; docs/performance.md), and the bits are the same
        kern = beam_internal_forces if use_chunked_kernel(self.conn.shape[0], self.n_chunks) \
            else beam_internal_forces_serial
        (conn, e0, L0, radius, mat, props, table, ntab, shear_k, qy, qz, qw, scratch,
         sums, failure, active) = self.kernel_arrays(es)
        return kern(x, R, conn, e0, L0, radius, mat, props, table, ntab, shear_k, qy, qz, qw,
                    es["eps_p"], es["alpha"], es["yielded"], active, failure, es["f_el"],
                    es["el_out"], scratch, sums, f_int)

    # ------------------------------------------------------------------ inertia
    def element_masses(self) -> np.ndarray:
        """(E,) element mass ρAL0, µg."""
        rho = self.props[self.mat, 2]
        return rho * np.pi * self.radius**2 * self.L0

    def auto_rotary_scale(self) -> np.ndarray:
        """(E,) factor on rotary inertia so that the shear–rotation mode of the
        Timoshenko element is no stiffer than the axial mode:
        ``s = max(1, k_s G L0² / (2 r² (E − k_s G)))`` (derivation in docs/theory.md).
        Rotary inertia hardly affects slender-fibre dynamics; LS-DYNA scales it too."""
        E = self.props[self.mat, 0]
        kG = self.shear_k[self.mat] * self.props[self.mat, 3]
        s = kG * self.L0**2 / (2.0 * self.radius**2 * np.maximum(E - kG, 1e-30))
        return np.maximum(1.0, s)

    def stable_time_steps(self, mass_scale: np.ndarray, rot_scale: np.ndarray) -> np.ndarray:
        """(E,) element critical time steps, µs, for the lumped masses.

        Axial: ``L0/c``; shear–rotation: ``2/√(2k_sG/(ρ r² s) + 4k_sG/(ρ L0²))``;
        bending: ``L0 √(2s)/c``; torsion: ``L0/√(G/ρ)·√s`` (ρ includes mass scaling)."""
        E = self.props[self.mat, 0]
        G = self.props[self.mat, 3]
        rho = self.props[self.mat, 2] * mass_scale
        kG = self.shear_k[self.mat] * G
        c = np.sqrt(E / rho)
        L, r, s = self.L0, self.radius, rot_scale
        dt_ax = L / c
        w2 = 2.0 * kG / (rho * r**2 * s) + 4.0 * kG / (rho * L**2)
        dt_sh = 2.0 / np.sqrt(w2)
        dt_b = L * np.sqrt(2.0 * s) / c
        dt_t = L * np.sqrt(s * rho / G)
        return np.minimum.reduce([dt_ax, dt_sh, dt_b, dt_t])

    def lumped_masses(self, n_nodes: int, mass_scale: np.ndarray,
                      rot_scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N,) translational mass (µg) and (N,) isotropic rotary inertia (µg·µm²)
        per node: half of each element's ρAL0, and half of ρ(πr⁴/2)L0·s."""
        me = self.element_masses() * mass_scale
        je = me * 0.5 * self.radius**2 * rot_scale
        m = np.zeros(n_nodes)
        J = np.zeros(n_nodes)
        for k in range(2):
            np.add.at(m, self.conn[:, k], 0.5 * me)
            np.add.at(J, self.conn[:, k], 0.5 * je)
        return m, J
