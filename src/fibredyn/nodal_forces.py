"""Constant nodal forces as a force provider, stepped in Python or inside compiled blocks.

:class:`ConstantForces` adds fixed forces (mN) to one DOF of each of its nodes at every
step (into ``f_con``, after the providers before it) and reports the work they have
done since the first step, Σ f·(x − x_start) (nJ), as stored energy, so that the
solver's runaway guard counts it as energy put in (as it counts the external work of
a point load). The deposition's collector pull is one
(:class:`fibredyn.procedures.active_set._Pull`). Both the Python step
(:meth:`ConstantForces.compute`) and the compiled blocks
(:func:`fibredyn._integrator_kernels.run_steps`) call :func:`add_constant_forces`, so
the two give the same bits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

if TYPE_CHECKING:
    from .solver import Simulation


@njit(cache=True)
def add_constant_forces(f_con, x, q_node, q_dof, q_f, q_x0):
    """``f_con[q_node[k], q_dof[k]] += q_f[k]`` (f_con (N, 6), mN) for k in order and
    the work Σ_k q_f[k]·(x[q_node[k], q_dof[k]] − q_x0[k]) (nJ; x (N, 3) µm, q_x0 (Q,)
    the positions at the first step; translational DOFs 0–2 only), summed in the order
    of the entries."""
    work = 0.0
    for k in range(q_node.shape[0]):
        n = q_node[k]
        d = q_dof[k]
        f_con[n, d] += q_f[k]
        work += q_f[k] * (x[n, d] - q_x0[k])
    return work


class ConstantForces:
    """Forces ``forces`` (Q,) mN on translational DOF ``dof`` (0, 1, 2 = x, y, z) of
    ``nodes`` (Q,), as a contact-list force provider (see the module doc). Subclasses
    keep :meth:`compute` (the compiled blocks repeat it through
    :func:`add_constant_forces`)."""

    def __init__(self, nodes: np.ndarray, dof: int, forces: np.ndarray) -> None:
        self.nodes = np.ascontiguousarray(nodes, dtype=np.int64)
        if dof not in (0, 1, 2):
            raise ValueError(f"ConstantForces: dof = {dof!r}, allowed: 0, 1, 2 (x, y, z)")
        self.dof = int(dof)
        self.forces = np.ascontiguousarray(forces, dtype=np.float64)
        if self.forces.shape != self.nodes.shape:
            raise ValueError(f"ConstantForces: forces have shape {self.forces.shape}, "
                             f"nodes {self.nodes.shape}; they must match")
        self._dofs = np.full(self.nodes.size, self.dof, dtype=np.int64)
        #: positions of the DOFs at the first step (µm); None before it
        self.x_start: np.ndarray | None = None

    def compute(self, sim: Simulation) -> tuple[float, float]:
        s = sim.state
        if self.x_start is None:
            self.x_start = s.x[self.nodes, self.dof].copy()
        work = add_constant_forces(s.f_con, s.x, self.nodes, self._dofs, self.forces,
                                   self.x_start)
        return float(work), 0.0

    def block_record(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """``(nodes, dofs, forces, x_start)`` for :func:`add_constant_forces` in a
        compiled block, or None before the first step (``x_start`` not taken yet)."""
        if self.x_start is None:
            return None
        return self.nodes, self._dofs, self.forces, self.x_start


__all__ = ["ConstantForces", "add_constant_forces"]
