"""Boundary conditions: fixed and prescribed DOFs, rigid bodies, point loads.

DOFs are numbered 0..5 = (ux, uy, uz, rx, ry, rz); names "x", "y", "z", "rx", "ry",
"rz" and "all" are accepted. A motion is given as a *velocity* in µm/µs (= m/s) or
rad/µs: a constant, a callable ``v(t)`` (t in µs), or ``displacement=u(t)`` (µm),
whose exact increment ``(u(t+dt)-u(t))/dt`` gives the velocity of each step.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

DOF_NAMES = {"x": 0, "y": 1, "z": 2, "rx": 3, "ry": 4, "rz": 5}


def parse_dofs(dofs) -> tuple[int, ...]:
    """``'all'``, a name, an int or a sequence of those → sorted tuple of DOF indices."""
    if isinstance(dofs, str):
        if dofs == "all":
            return (0, 1, 2, 3, 4, 5)
        if dofs == "translations":
            return (0, 1, 2)
        if dofs == "rotations":
            return (3, 4, 5)
        dofs = [dofs]
    if isinstance(dofs, int | np.integer):
        dofs = [int(dofs)]
    out = []
    for d in dofs:
        if isinstance(d, str):
            if d not in DOF_NAMES:
                raise ValueError(f"dof {d!r}: allowed names are {sorted(DOF_NAMES)} or 'all'")
            out.append(DOF_NAMES[d])
        else:
            if int(d) not in range(6):
                raise ValueError(f"dof {d!r}: allowed integers are 0..5")
            out.append(int(d))
    return tuple(sorted(set(out)))


def _nodes(nodes) -> np.ndarray:
    n = np.array(nodes, dtype=np.int64).ravel()  # a copy: the caller's array may change
    if n.size > 1:  # sorted, each once (one node is both already)
        n = np.unique(n)
    if n.size == 0:
        raise ValueError("nodes: the node set is empty")
    return n


VelocitySpec = float | Callable[[float], float]


def velocity_at(spec, displacement, t: float, dt: float) -> float:
    """Velocity of the step ``[t, t+dt]`` from a velocity spec or a displacement history."""
    if displacement is not None:
        return (float(displacement(t + dt)) - float(displacement(t))) / dt
    if callable(spec):
        return float(spec(t + 0.5 * dt))
    return float(spec)


@dataclass
class NodalMotion:
    """Prescribed velocity (or displacement history) on DOFs of a node set.

    ``velocity=0`` (the default) fixes the DOFs. The reaction (sum over the nodes
    of the force needed to impose the motion, mN and mN·µm about ``moment_about``)
    is recorded in the histories under ``name``.
    """

    nodes: Any
    dofs: Any = (0, 1, 2, 3, 4, 5)
    velocity: Any = 0.0
    displacement: Callable[[float], float] | None = None
    name: str = "bc"
    moment_about: Any = (0.0, 0.0, 0.0)
    until: float | None = None
    _released: bool = field(default=False, init=False, repr=False)

    def __post_init__(self) -> None:
        """``until`` (µs): the constraint is released (the DOFs become free) at that time."""
        self.nodes = _nodes(self.nodes)
        self.dofs = parse_dofs(self.dofs)
        if self.displacement is not None and not callable(self.displacement):
            raise ValueError(f"{self.name}.displacement: must be a callable u(t) (µm)")
        self.moment_about = np.asarray(self.moment_about, dtype=np.float64)


def Fixed(nodes, dofs="all", name: str = "fixed") -> NodalMotion:  # noqa: N802
    """All listed DOFs held at zero velocity."""
    return NodalMotion(nodes, parse_dofs(dofs), 0.0, None, name)


@dataclass
class RigidBody:
    """A node set moving as one rigid body.

    ``prescribed`` maps DOFs of the body (x, y, z translations of its reference point
    and rx, ry, rz rotations about it) to velocity specs; DOFs not listed move
    freely under the net force of the attached fibres (rotations: Euler's equation
    without the gyroscopic term). ``fixed_all`` clamps every DOF. The reaction
    force/moment needed to impose the prescribed motion is recorded under ``name``.
    Reference point: the centroid of the nodes unless ``centre`` is given.
    """

    nodes: Any
    prescribed: dict = field(default_factory=dict)
    name: str = "rigid"
    centre: Sequence[float] | None = None
    displacement: dict = field(default_factory=dict)
    until: float | None = None
    # kinematic state of the body, set by the Simulation
    _released: bool = field(default=False, init=False, repr=False)
    _c: Any = field(default=None, init=False, repr=False)
    _c0: Any = field(default=None, init=False, repr=False)
    _V: Any = field(default=None, init=False, repr=False)
    _mass: float = field(default=0.0, init=False, repr=False)

    def __post_init__(self) -> None:
        self.nodes = _nodes(self.nodes)
        pres: dict[int, VelocitySpec] = {}
        for k, v in self.prescribed.items():
            for d in parse_dofs(k):
                pres[d] = v
        self.prescribed = pres
        disp: dict[int, Callable] = {}
        for k, u in self.displacement.items():
            for d in parse_dofs(k):
                if not callable(u):
                    raise ValueError(f"{self.name}.displacement[{k!r}]: must be a callable u(t)")
                disp[d] = u
                pres.setdefault(d, 0.0)
        self.displacement = disp

    @classmethod
    def clamped(cls, nodes, name: str = "clamp") -> RigidBody:
        return cls(nodes, {"all": 0.0}, name)

    def translation(self) -> np.ndarray:
        """(3,) displacement of the reference point from its start, µm (zeros before
        the body belongs to a :class:`~fibredyn.solver.Simulation`)."""
        if self._c is None or self._c0 is None:
            return np.zeros(3)
        return self._c - self._c0


@dataclass
class PointLoad:
    """Force (mN, DOF 0–2) or moment (mN·µm, DOF 3–5) on every node of a set:
    ``value`` times ``history(t)`` (default 1)."""

    nodes: Any
    dof: Any
    value: float
    history: Callable[[float], float] | None = None
    name: str = "load"

    def __post_init__(self) -> None:
        self.nodes = _nodes(self.nodes)
        d = parse_dofs(self.dof)
        if len(d) != 1:
            raise ValueError(f"{self.name}.dof: give exactly one DOF, got {self.dof!r}")
        self.dof = d[0]
        if not np.isfinite(self.value):
            raise ValueError(f"{self.name}.value = {self.value!r}: must be finite")

    def magnitude(self, t: float) -> float:
        return self.value * (1.0 if self.history is None else float(self.history(t)))
