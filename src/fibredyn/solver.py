"""The explicit solver: state arrays, the central-difference integrator, the run loop.

A :class:`Simulation` composes a model's beam forces, optional contact providers,
boundary conditions, loads and outputs; :class:`CentralDifference` advances any set
of forces without knowing what they are. Units: µm, µs, µg, mN, GPa, nJ.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from . import interrupt as _interrupt
from . import schema as _schema
from . import threads as _threads
from ._integrator_kernels import (
    BLOCK_CONTACT,
    BLOCK_DONE,
    I_LOADS,
    I_NF,
    I_STEP,
    I_THREADS,
    S_E0,
    S_IMPULSE_T,
    S_KE_HALF,
    S_RUNAWAY,
    S_T,
    assemble_loads,
    half_kinetic_energy,
    leapfrog_step,
    run_steps,
)
from .bc import NodalMotion, PointLoad, RigidBody, velocity_at
from .contact import _block
from .elements.beam import BeamForces
from .elements.section import CircularSection
from .errors import InstabilityError
from .model import Model
from .nodal_forces import ConstantForces
from .schema import Fraction

#: axial-wave transit times of a fibre that group its erosions into one break event
BREAK_WINDOW = 10.0

ENERGY_KEYS = (
    "kinetic", "strain", "plastic_work", "internal_work", "external_work",
    "reaction_work", "contact_work", "contact_stored", "friction_work", "damping_work",
    "contact_damping_work", "bond_damage_work",
)

#: the most steps of one compiled block (between two returns to Python: Ctrl-C, the
#: progress bar and the thread tuner are served at least this often)
BLOCK_STEPS = 200


# ------------------------------------------------------------------ the parts' seams
@runtime_checkable
class ForceProvider(Protocol):
    """A contact or force provider of a :class:`Simulation` (``contact=[...]``).

    ``compute(sim)`` adds its nodal forces/moments (mN, mN·µm) into ``sim.state.f_con``
    at the state of the step just completed and returns ``(stored, friction work)``,
    ``(stored, friction work, damping work)`` or ``(stored, friction work, damping
    work, bond damage work)``, nJ: the energy stored in it now and the work dissipated
    over the step (booked as ``friction_work``, ``contact_damping_work`` and
    ``bond_damage_work``). A provider may also implement :class:`Checked`,
    :class:`Diagnosed` and :class:`Checkpointable`."""

    def compute(self, sim: Simulation) -> tuple[float, ...]: ...


@runtime_checkable
class Checked(Protocol):
    """A part with a stop condition: ``check(sim)`` returns a message when the run must
    stop (the solver raises :class:`~fibredyn.errors.InstabilityError` with it), else
    None. Called after the forces of every step."""

    def check(self, sim: Simulation) -> str | None: ...


@runtime_checkable
class Diagnosed(Protocol):
    """A part that explains a failed run: ``diagnose(sim)`` returns a dict with at least
    ``"what"`` (one line), or None; it goes into the diagnosis under ``"contact"``."""

    def diagnose(self, sim: Simulation) -> dict | None: ...


@runtime_checkable
class Checkpointable(Protocol):
    """A part with run state of its own (contact history, neighbour list, counters).

    ``get_state()`` returns ``(arrays, scalars)``: a dict of NumPy arrays and a
    JSON-able dict; ``set_state(sim, arrays, scalars)`` restores them on an identically
    built simulation (:meth:`Simulation.get_checkpoint`)."""

    def get_state(self) -> tuple[dict, dict]: ...

    def set_state(self, sim: Simulation, arrays: dict, scalars: dict) -> None: ...


@runtime_checkable
class Output(Protocol):
    """An output of a :class:`Simulation` (``outputs=[...]``): ``maybe_record(sim,
    force=False)`` looks at the state and keeps what it wants. It is called with
    ``force=True`` at the start of a run and after every step (unless it is a
    :class:`SampledOutput`)."""

    def maybe_record(self, sim: Simulation, force: bool = False) -> None: ...


@runtime_checkable
class SampledOutput(Output, Protocol):
    """An :class:`Output` that declares ``every_step = False``: it needs the state only at
    history samples (steps that are multiples of ``sim.history_every``). It is then
    called after those steps and after every other step a run completes in Python (a
    break, a neighbour-list update), so that the steps between can run in compiled
    blocks; with ``every_step = True`` it is an ordinary :class:`Output`."""

    every_step: bool


#: what a watched DOF of :class:`WatchedOutput` tests: its reaction (``react``) or its
#: contact force negated (``−f_con``)
WATCH_REACTION, WATCH_CONTACT = 0, 1


@runtime_checkable
class WatchedOutput(SampledOutput, Protocol):
    """A :class:`SampledOutput` that also watches forces of single DOFs:
    ``watched_reactions(sim)`` returns ``(nodes, dofs, bounds)`` or ``(nodes, dofs,
    bounds, sources)`` (int64 (W,), int64 (W,), float64 (W,) in mN or mN·µm, int64
    (W,)), and the output is called as well after every step at which the watched
    value of some k is below ``bounds[k]`` (a compiled block ends after that step):
    ``react[nodes[k], dofs[k]]`` (source :data:`WATCH_REACTION`, the default) or
    ``−f_con[nodes[k], dofs[k]]`` (:data:`WATCH_CONTACT`); ``None`` when it must see
    the next step (that step then runs in Python). It is asked again before every
    block."""

    def watched_reactions(self, sim: Simulation) -> tuple[np.ndarray, ...] | None: ...


@dataclass
class State:
    """Everything that changes during a run, as contiguous arrays.

    x, v : (N, 3) positions (µm) and velocities at the last half step (µm/µs).
    R : (N, 3, 3) nodal rotations; w : (N, 3) spatial angular velocities (rad/µs).
    f_int, f_con, f_ext : (N, 6) internal (beam), contact and external nodal
    forces/moments at ``t`` (mN, mN·µm). react : (N, 6) constraint reactions.
    es : element state (see :meth:`BeamForces.init_state`).
    energy : dict of the accumulated energies (nJ), keys :data:`ENERGY_KEYS`.
    """

    t: float
    step: int
    x: np.ndarray
    v: np.ndarray
    R: np.ndarray
    w: np.ndarray
    f_int: np.ndarray
    f_con: np.ndarray
    f_ext: np.ndarray
    react: np.ndarray
    es: dict
    energy: dict = field(default_factory=lambda: {k: 0.0 for k in ENERGY_KEYS})

    @classmethod
    def initial(cls, model: Model, es: dict) -> State:
        n = model.n_nodes
        R = np.zeros((n, 3, 3))
        R[:, 0, 0] = R[:, 1, 1] = R[:, 2, 2] = 1.0
        z6 = np.zeros((n, 6))
        return cls(0.0, 0, model.x0.copy(), np.zeros((n, 3)), R, np.zeros((n, 3)),
                   z6.copy(), z6.copy(), z6.copy(), z6.copy(), es)

    def copy(self) -> State:
        return State(self.t, self.step, self.x.copy(), self.v.copy(), self.R.copy(),
                     self.w.copy(), self.f_int.copy(), self.f_con.copy(), self.f_ext.copy(),
                     self.react.copy(), {k: v.copy() for k, v in self.es.items()},
                     dict(self.energy))


#: fraction of the critical time step used by every procedure and by default here
DEFAULT_SAFETY = 0.8


@dataclass
class CentralDifference:
    """Explicit central-difference (leapfrog) time integration.

    Parameters
    ----------
    dt : float or None
        Time step, µs. ``None``: ``safety`` × the smallest element critical step.
        A fixed value above the stable limit is rejected.
    safety : float
        Fraction of the critical time step used (0 < safety ≤ 1).
    damping : float
        Mass-proportional damping coefficient α, 1/µs (force −α m v).
    kinetic_damping : bool
        Dynamic relaxation: zero all velocities whenever the kinetic energy passes a
        peak (for quasi-static settling stages).
    local_damping : float
        Local (non-viscous) damping λ, 0 ≤ λ < 1: on every free DOF a force
        −λ |f| sign(v) against the unbalanced force f (opposing the motion), v taken at the force's time
        (Cundall 1987; the damping of PFC and YADE for quasi-static assemblies;
        :func:`fibredyn._integrator_kernels.local_damping_force`). Frequency-independent, so ringing
        of short spans dies as fast as slow sway; a steady motion is not damped. For
        quasi-static stages only (the deposition); 0 = off.
    """

    dt: float | None = None
    safety: float = DEFAULT_SAFETY
    damping: float = 0.0
    kinetic_damping: bool = False
    local_damping: float = 0.0

    def __post_init__(self) -> None:
        self.safety = float(_schema.check(Fraction, self.safety, "integrator.safety"))
        if self.dt is not None and not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"integrator.dt = {self.dt!r} µs: must be positive and finite")
        if not (np.isfinite(self.damping) and self.damping >= 0):
            raise ValueError(f"integrator.damping = {self.damping!r} 1/µs: must be >= 0")
        if not (np.isfinite(self.local_damping) and 0.0 <= self.local_damping < 1.0):
            raise ValueError(f"integrator.local_damping = {self.local_damping!r}: "
                             "must be >= 0 and < 1")

    def time_step(self, dt_crit: float) -> float:
        if self.dt is None:
            return self.safety * dt_crit
        if self.dt > dt_crit:
            raise ValueError(
                f"integrator.dt = {self.dt:.4g} µs is above the stable limit "
                f"{dt_crit:.4g} µs of this model; use dt <= {dt_crit:.4g} or dt = None")
        return float(self.dt)


@dataclass
class MassOptions:
    """Mass and inertia options.

    target_dt : float or None
        Mass scaling (µs): elements whose critical step is below ``target_dt/safety``
        get their density raised by ``(target/dt_e)²``; the added mass is reported.
    rotary_scale : "auto" or float
        Factor on the lumped rotary inertia; "auto" raises it per element just enough
        that the rotational modes do not limit the time step below the axial one.
    """

    target_dt: float | None = None
    rotary_scale: str | float = "auto"

    def __post_init__(self) -> None:
        if self.target_dt is not None and not (self.target_dt > 0):
            raise ValueError(f"mass.target_dt = {self.target_dt!r} µs: must be > 0")
        if self.rotary_scale != "auto" and not (float(self.rotary_scale) >= 1.0):
            raise ValueError(f"mass.rotary_scale = {self.rotary_scale!r}: 'auto' or >= 1")


class Simulation:
    """An explicit dynamic run of a beam model.

    Parameters
    ----------
    model : Model
    integrator : CentralDifference
    contact : sequence of :class:`ForceProvider` objects (optionally also
        :class:`Checked`, :class:`Diagnosed`, :class:`Checkpointable`), e.g.
        :class:`fibredyn.contact.BeamContact`, :class:`fibredyn.contact.RigidPlane`.
    constraints : NodalMotion / RigidBody objects.
    loads : PointLoad objects.
    section, failure : passed to :class:`BeamForces`.
    mass : MassOptions.
    history_every : record histories every this many steps.
    outputs : :class:`Output` objects.
    runaway_factor : stop when kinetic + strain energy exceed this multiple of the
        energy put in (external, reaction and initial work).
    threads : Numba threads of :meth:`run` and :meth:`step` (an integer >= 1);
        ``None`` (default): :func:`fibredyn.threads.choose_threads` (the process
        setting, ``FIBREDYN_THREADS``, else automatic by model size and free cores).
        Results are bit-identical for any count.

    Stepping: when there is no rigid body with free DOFs, every output is a
    :class:`SampledOutput` (``every_step = False``), and the contact providers have
    compiled steppers (:func:`fibredyn.contact._block.stepper_for`: a frictional or
    frictionless :class:`~fibredyn.contact.BeamContact`, then a
    :class:`~fibredyn.contact.RigidPlane`, each at most once, and last a
    :class:`~fibredyn.nodal_forces.ConstantForces`), :meth:`run` advances blocks of up to
    :data:`BLOCK_STEPS` steps in one compiled call
    (:func:`fibredyn._integrator_kernels.run_steps`), in the same order of operations
    as the step by step path (the same bits); a block returns to Python for a history
    sample, a break, a neighbour-list update, a failed guard, a reaction watched by a
    :class:`WatchedOutput`, ``until`` and Ctrl-C.
    """

    #: False: every step in Python (the same results; for comparisons and benchmarks)
    compiled_blocks: bool = True

    def __init__(
        self,
        model: Model,
        integrator: CentralDifference | None = None,
        *,
        contact: Sequence = (),
        constraints: Sequence[NodalMotion | RigidBody] = (),
        loads: Sequence[PointLoad] = (),
        section: CircularSection | None = None,
        failure: bool = True,
        mass: MassOptions | None = None,
        history_every: int = 100,
        outputs: Sequence = (),
        runaway_factor: float = 50.0,
        threads: int | None = None,
    ) -> None:
        _threads.choose_threads(0, threads)  # validates the value
        self.threads = threads
        self.model = model
        self.integrator = integrator or CentralDifference()
        self.beams = BeamForces(model, section, failure)
        self.contact = list(contact)
        for c in self.contact:
            if not isinstance(c, ForceProvider):
                raise TypeError(f"contact: {type(c).__name__} is no force provider "
                                "(it needs a method compute(sim))")
        self.constraints = list(constraints)
        self.loads = list(loads)
        self.mass_options = mass or MassOptions()
        self.history_every = max(1, int(history_every))
        self.outputs = list(outputs)
        for o in self.outputs:
            if not isinstance(o, Output):
                raise TypeError(f"outputs: {type(o).__name__} is no output "
                                "(it needs a method maybe_record(sim, force=False))")
        self.runaway_factor = float(runaway_factor)
        self._setup_masses()
        self.state = State.initial(model, self.beams.init_state())
        self._setup_constraints()
        self.history: dict[str, list] = {}
        self.breaks: list[dict] = []
        self.timings: dict = {"run_s": 0.0, "threads": None, "compiled_steps": 0}
        self._impulse = np.zeros((len(self.constraints), 6))
        self._v0 = np.zeros((model.n_nodes, 3))
        self._w0 = np.zeros((model.n_nodes, 3))
        self._impulse_t = 0.0
        self._ke_half_prev = 0.0
        self._e0 = 0.0
        self._started = False
        self._load_mags: np.ndarray | None = None
        #: Numba threads of the run in progress (None outside run/step)
        self.n_threads: int | None = None
        self._tuner: _threads.ThreadTuner | None = None
        #: potential terms of the energy balance at the last step (_save_potentials)
        self._pot: tuple[float, ...] = (0.0,) * 5
        #: the constraint whose elements skip_held_elements left out (or None)
        self._skip_name: str | None = None

    # ------------------------------------------------------------------ setup
    def _setup_masses(self) -> None:
        b = self.beams
        rs = b.auto_rotary_scale() if self.mass_options.rotary_scale == "auto" else \
            np.full(b.L0.shape, float(self.mass_options.rotary_scale))
        ms = np.ones_like(b.L0)
        dt_e = b.stable_time_steps(ms, rs)
        self.dt_crit_unscaled = float(dt_e.min())
        tgt = self.mass_options.target_dt
        if tgt is not None:
            need = tgt / self.integrator.safety
            ms = np.maximum(1.0, (need / dt_e) ** 2)
            dt_e = b.stable_time_steps(ms, rs)
        self.mass_scale = ms
        self.rotary_scale = rs
        self.m, self.J = b.lumped_masses(self.model.n_nodes, ms, rs)
        if np.any(self.m <= 0):
            bad = int(np.argmin(self.m))
            raise ValueError(f"model: node {bad} has no mass (not attached to any element)")
        self.physical_mass = float(b.element_masses().sum())
        self.added_mass = float((b.element_masses() * (ms - 1.0)).sum())
        self.dt_crit = float(dt_e.min())
        if self.integrator.kinetic_damping and self.integrator.dt is None:
            # resets at kinetic-energy peaks pump energy into the highest modes when
            # ω·dt is close to 2: kinetic damping runs at safety <= 0.7
            self.dt = min(self.integrator.safety, 0.7) * self.dt_crit
        else:
            self.dt = self.integrator.time_step(self.dt_crit)

    def _setup_constraints(self) -> None:
        names = []
        for c in self.constraints:
            if not isinstance(c, NodalMotion | RigidBody):
                raise TypeError(f"constraints: unsupported object {type(c).__name__}")
            if c.name in names:
                raise ValueError(f"constraints: two constraints are named {c.name!r}")
            names.append(c.name)
            if isinstance(c, RigidBody):
                xc = self.state.x[c.nodes]
                c._c = (np.asarray(c.centre, dtype=np.float64) if c.centre is not None
                        else xc.mean(axis=0)).copy()
                c._c0 = c._c.copy()
                c._V = np.zeros(6)
                c._mass = float(self.m[c.nodes].sum())
        self.constraint_names = names
        self._compile_constraints()

    def _compile_constraints(self) -> None:
        """Flatten the active constraints into entry arrays for the kernels."""
        n = self.model.n_nodes
        self.cmask = np.zeros((n, 6), dtype=np.bool_)
        nodes, dofs, groups = [], [], []
        G = len(self.constraints)
        self._g_kind = np.zeros(G, dtype=np.int64)
        self._g_val = np.zeros(G)
        self._g_centre = np.zeros((G, 3))
        self._dynamic = []
        for g, c in enumerate(self.constraints):
            if c._released:
                self._g_kind[g] = 2
                continue
            if isinstance(c, NodalMotion):
                cd = c.dofs
                self._g_centre[g] = c.moment_about
                if c.displacement is not None or callable(c.velocity):
                    self._dynamic.append(g)
                else:
                    self._g_val[g] = float(c.velocity)
            else:
                cd = (0, 1, 2, 3, 4, 5)
                self._g_kind[g] = 1
            for d in cd:
                nodes.append(c.nodes)
                dofs.append(np.full(c.nodes.shape, d, dtype=np.int64))
                groups.append(np.full(c.nodes.shape, g, dtype=np.int64))
        if nodes:
            self._c_node = np.concatenate(nodes)
            self._c_dof = np.concatenate(dofs)
            self._c_group = np.concatenate(groups)
        else:
            self._c_node = np.zeros(0, dtype=np.int64)
            self._c_dof = np.zeros(0, dtype=np.int64)
            self._c_group = np.zeros(0, dtype=np.int64)
        self.cmask[self._c_node, self._c_dof] = True
        self._rigid = [c for c in self.constraints
                       if isinstance(c, RigidBody) and not c._released]
        self._compile_rigid()
        self._release_times = sorted({c.until for c in self.constraints
                                      if c.until is not None and not c._released})

    def _compile_rigid(self) -> None:
        """Arrays of the active rigid bodies for the step kernel. Their centres ``_c``
        and body velocities ``_V`` become views of rows of ``_rb_c``/``_rb_V`` (the
        kernel moves the centres in place); the prescribed DOFs given by callables are
        listed for evaluation before every step, constant ones are written once."""
        rig = self._rigid
        index = {id(c): g for g, c in enumerate(self.constraints)}
        self._rb_group = np.array([index[id(c)] for c in rig], dtype=np.int64)
        self._rb_ptr = np.zeros(len(rig) + 1, dtype=np.int64)
        self._rb_ptr[1:] = np.cumsum([c.nodes.size for c in rig])
        self._rb_nodes = (np.concatenate([c.nodes for c in rig]) if rig
                          else np.zeros(0, dtype=np.int64))
        self._rb_c = np.zeros((len(rig), 3))
        self._rb_V = np.zeros((len(rig), 6))
        self._rb_free = []
        self._rb_dynamic = []
        for b, c in enumerate(rig):
            self._rb_c[b] = c._c
            self._rb_V[b] = c._V
            c._c = self._rb_c[b]
            c._V = self._rb_V[b]
            if any(d not in c.prescribed for d in range(6)):
                self._rb_free.append(c)
            for d, spec in c.prescribed.items():
                disp = c.displacement.get(d)
                if disp is None and not callable(spec):
                    c._V[d] = float(spec)
                else:
                    self._rb_dynamic.append((c._V, d, spec, disp))

    def release(self, name: str) -> None:
        """Release a constraint now: its DOFs move freely from the next step on."""
        for c in self.constraints:
            if c.name == name:
                c._released = True
                self._unskip(name)
                self._compile_constraints()
                return
        raise KeyError(f"no constraint named {name!r}; have {self.constraint_names}")

    def _unskip(self, name: str) -> None:
        """The elements left out by :meth:`skip_held_elements` come back when the
        constraint that held them changes."""
        if self._skip_name == name:
            self.beams.skipped = None
            self._skip_name = None

    # ------------------------------------------------------------------ constraint API
    def skip_held_elements(self, name: str) -> int:
        """Leave out the internal forces of the elements whose two nodes both belong to
        the :class:`NodalMotion` ``name``, which must hold all 6 DOFs at rest (velocity
        0, no displacement history): they act only on held DOFs. Contact still sees
        those elements; their (constant) strain energy is not in ``energy["strain"]``.
        For sub-models with a held collar (the active-set deposition); needs failure
        off. Returns the number of elements left out."""
        c = self.constraint(name)
        if not (isinstance(c, NodalMotion) and len(c.dofs) == 6 and c.displacement is None
                and np.all(np.asarray(c.velocity) == 0.0) and c.until is None
                and not c._released):
            raise ValueError(f"skip_held_elements: {name!r} does not hold all 6 DOFs at "
                             "rest for the whole run")
        self._skip_name = name
        held = np.zeros(self.model.n_nodes, dtype=np.bool_)
        held[c.nodes] = True
        conn = self.beams.conn
        mask = held[conn[:, 0]] & held[conn[:, 1]]
        self.beams.skip(mask)
        return int(mask.sum())

    def constraint(self, name: str) -> NodalMotion | RigidBody:
        """The constraint called ``name``."""
        for c in self.constraints:
            if c.name == name:
                return c
        raise KeyError(f"no constraint named {name!r}; have {self.constraint_names}")

    def set_motions(self, displacements: dict[str, Callable[[float], float] | None]) -> None:
        """Prescribe new displacement histories u(t) (µm; None: the velocity spec again,
        e.g. 0 = held) of the named :class:`NodalMotion` constraints, from the next
        step on; the constraints are flattened once for all of them."""
        for name, u in displacements.items():
            c = self.constraint(name)
            if not isinstance(c, NodalMotion):
                raise TypeError(f"set_motions: {name!r} is a {type(c).__name__}, not a "
                                "NodalMotion")
            if u is not None and not callable(u):
                raise ValueError(f"set_motions: {name!r}: a callable u(t) (µm) or None "
                                 f"is required, got {type(u).__name__}")
            c.displacement = u
            self._unskip(name)
        self._compile_constraints()

    def translate_nodes(self, nodes: np.ndarray, shift: Sequence[float]) -> None:
        """Move ``nodes`` rigidly by ``shift`` (3,) µm (positions only; velocities and
        rotations are kept). Components that are 0 are left untouched."""
        x = self.state.x
        for k in range(3):
            d = float(shift[k])
            if d != 0.0:
                x[nodes, k] += d

    def rigid_translation(self, name: str) -> np.ndarray:
        """(3,) displacement of the reference point of the rigid body ``name``, µm."""
        c = self.constraint(name)
        if not isinstance(c, RigidBody):
            raise TypeError(f"rigid_translation: {name!r} is a {type(c).__name__}, not a "
                            "RigidBody")
        return c.translation()

    # ------------------------------------------------------------------ forces
    def _forces(self) -> int:
        """Beam, contact and external forces at the current state; returns the number
        of elements that failed."""
        nf = self._beam_forces()
        self._contact_forces()
        return nf

    def _beam_forces(self) -> int:
        s = self.state
        U, dWp, nf = self.beams.compute(s.x, s.R, s.es, s.f_int)
        s.energy["strain"] = U
        s.energy["plastic_work"] += dWp
        s.f_con[:] = 0.0
        return nf

    def _contact_forces(self) -> None:
        """The contact providers' forces into ``f_con`` (zeroed by :meth:`_beam_forces`)
        and the point loads into ``f_ext``."""
        s = self.state
        stored = 0.0
        for c in self.contact:
            res = c.compute(self)
            stored += res[0]
            s.energy["friction_work"] += res[1]
            if len(res) > 2:
                s.energy["contact_damping_work"] += res[2]
            if len(res) > 3:  # the work of damaging bonds (breakable junctions)
                s.energy["bond_damage_work"] += res[3]
        s.energy["contact_stored"] = stored
        if self.loads:
            if len(self.loads) != self._l_count:  # loads added since the start
                self._compile_loads()
            mags = np.array([ld.magnitude(s.t) for ld in self.loads])
            if self._load_mags is None or not np.array_equal(mags, self._load_mags):
                assemble_loads(s.f_ext, self._l_node, self._l_dof, self._l_load, mags)
                self._load_mags = mags

    def _record_breaks(self, prev_active: np.ndarray) -> None:
        s = self.state
        new = np.nonzero(prev_active & ~s.es["active"])[0]
        local = self.model.element_fibre_local_index()
        fib = self.model.fibre[new]
        for f in np.unique(fib):
            # elements of one fibre eroded within BREAK_WINDOW axial-wave transits of
            # the fibre after its last break belong to the same rupture event (the
            # snap-back of the released fibre erodes a few more elements): one
            # break, located at its first element
            els = new[fib == f]
            last = self._last_break.get(int(f))
            if last is not None and s.t - last["time"] <= self._break_window[f]:
                last["n_elements_eroded"] += int(els.size)
                continue
            e = int(els[np.argmax(s.es["el_out"][els, 2])])
            a, b = self.model.conn[e]
            p = 0.5 * (s.x[a] + s.x[b])
            self.breaks.append({"time": s.t, "step": s.step, "fibre": int(f),
                                "element": e, "element_in_fibre": int(local[e]),
                                "n_elements_eroded": int(els.size),
                                "x": float(p[0]), "y": float(p[1]), "z": float(p[2])})
            self._last_break[int(f)] = self.breaks[-1]
        prev_active[:] = s.es["active"]

    def _prescribed_values(self, t: float, dt: float) -> None:
        """Releases due at ``t`` and the prescribed velocities of the step [t, t + dt]
        that change: callables of nodal motions into ``_g_val``, rigid bodies' body
        velocities (free DOFs from the net force, prescribed ones from their specs)
        into ``_rb_V``; the step kernel applies them."""
        if self._release_times and t >= self._release_times[0] - 1e-12 * max(1.0, t):
            for c in self.constraints:
                if c.until is not None and t >= c.until - 1e-12 * max(1.0, t):
                    c._released = True
            self._compile_constraints()
        for g in self._dynamic:
            c = self.constraints[g]
            assert isinstance(c, NodalMotion)
            self._g_val[g] = velocity_at(c.velocity, c.displacement, t, dt)
        for c in self._rb_free:
            self._free_body_velocity(c, dt)
        for V, d, spec, disp in self._rb_dynamic:
            V[d] = velocity_at(spec, disp, t, dt)

    def _free_body_velocity(self, c: RigidBody, dt: float) -> None:
        """Explicit update of a rigid body's free DOFs under the net force and moment
        of the attached fibres (Euler's equation without the gyroscopic term)."""
        s = self.state
        nodes = c.nodes
        free = [d for d in range(6) if d not in c.prescribed]
        r = s.x[nodes] - c._c
        if free:
            fa = s.f_ext[nodes] + s.f_con[nodes] - s.f_int[nodes]
            F = fa[:, :3].sum(axis=0)
            M = np.cross(r, fa[:, :3]).sum(axis=0) + fa[:, 3:].sum(axis=0)
            for d in free:
                if d < 3:
                    c._V[d] += dt * F[d] / c._mass
            if any(d >= 3 for d in free):
                m = self.m[nodes]
                Jn = self.J[nodes]
                inertia = (np.eye(3) * (m * (r * r).sum(axis=1) + Jn).sum()
                           - np.einsum("n,ni,nj->ij", m, r, r))
                dW = np.linalg.solve(inertia, M) * dt
                for d in free:
                    if d >= 3:
                        c._V[d] += dW[d - 3]

    # ------------------------------------------------------------------ stepping
    def _start(self) -> None:
        b = self.beams
        c = np.sqrt(b.props[b.mat, 0] / (b.props[b.mat, 2] * self.mass_scale))
        t_el = b.L0 / c
        self._break_window = np.zeros(self.model.n_fibres)
        np.add.at(self._break_window, self.model.fibre, BREAK_WINDOW * t_el)
        self._last_break: dict[int, dict] = {}
        self._compile_loads()
        self._checks = [c.check for c in self.contact if isinstance(c, Checked)]
        self._forces()
        st = self.state
        # initial velocities written into the state count as initial kinetic energy
        st.energy["kinetic"] = half_kinetic_energy(st.v, st.w, self.m, self.J)
        self._save_potentials()
        self._prev_active = self.state.es["active"].copy()
        self._e0 = self.total_energy_now()
        self._record_history(force=True)
        for o in self.outputs:
            o.maybe_record(self, force=True)
        self._started = True

    def step(self) -> None:
        """Advance one time step (on the threads of :attr:`threads`)."""
        if not self._started:
            self._start()
        with _threads.use_threads(self._thread_count(self.threads)):
            try:
                self._step()
            finally:
                self.n_threads = None

    def _compile_loads(self) -> None:
        """Flat (node, DOF, load) entries of the point loads for :func:`assemble_loads`."""
        ld = self.loads
        self._l_node = (np.concatenate([x.nodes for x in ld]) if ld
                        else np.zeros(0, dtype=np.int64))
        self._l_dof = (np.concatenate([np.full(x.nodes.size, int(x.dof), dtype=np.int64)
                                       for x in ld]) if ld else np.zeros(0, dtype=np.int64))
        self._l_load = (np.concatenate([np.full(x.nodes.size, k, dtype=np.int64)
                                        for k, x in enumerate(ld)]) if ld
                        else np.zeros(0, dtype=np.int64))
        self._load_mags = None
        self._l_count = len(ld)

    def _step(self) -> None:
        self._advance()
        nf = self._beam_forces()
        self._contact_forces()
        self._end_step(nf)
        for o in self.outputs:
            o.maybe_record(self)

    def _advance(self) -> None:
        """The state from step n to n + 1 (prescribed values, the fused step kernel,
        energy sums, time), and the potentials of step n kept for the balance."""
        s = self.state
        dt = self.dt
        integ = self.integrator
        self._prescribed_values(s.t, dt)
        dWi, dWc, dWe, dWr, dWd, ke, removed, ke_half = leapfrog_step(
            s.x, s.v, s.w, s.R, s.f_int, s.f_con, s.f_ext, self.m, self.J, dt, integ.damping,
            integ.local_damping, self._v0, self._w0, self._c_node, self._c_dof, self._c_group, self._g_val,
            self._g_kind, self.cmask, s.react, self._g_centre, self._impulse, self._rb_group,
            self._rb_ptr, self._rb_nodes, self._rb_V, self._rb_c, integ.kinetic_damping,
            self._ke_half_prev)
        self._ke_half_prev = ke_half
        en = s.energy
        en["internal_work"] += dWi
        en["contact_work"] += dWc
        en["external_work"] += dWe
        en["reaction_work"] += dWr
        en["damping_work"] += dWd + removed
        en["kinetic"] = ke
        self._impulse_t += dt
        s.t += dt
        s.step += 1
        self._save_potentials()

    def _end_step(self, nf: int) -> None:
        """After the forces of a step: breaks, the guard, the history sample."""
        if nf:
            self._record_breaks(self._prev_active)
        self._guard()
        if self.state.step % self.history_every == 0:
            self._record_history()

    # ------------------------------------------------------------------ compiled blocks
    def _block_parts(self) -> tuple | None:
        """The compiled steppers ``(beam contact, plane, constant forces)`` (any may be
        None) and the :class:`WatchedOutput` outputs when the whole step can run in
        :func:`run_steps` (see the class docstring), else None."""
        contact = self.contact
        pull = None
        if contact and isinstance(contact[-1], ConstantForces) and \
                type(contact[-1]).compute is ConstantForces.compute:
            pull, contact = contact[-1], contact[:-1]
        if not self.compiled_blocks or self._rb_free or len(contact) > 2:
            return None
        if not all(isinstance(o, SampledOutput) and not o.every_step for o in self.outputs):
            return None
        steppers = [_block.stepper_for(c) for c in contact]
        kinds = [type(st) for st in steppers]
        if kinds not in ([], [_block.BeamContactStepper], [_block.PlaneStepper],
                         [_block.BeamContactStepper, _block.PlaneStepper]):
            return None
        bc = steppers[0] if kinds and kinds[0] is _block.BeamContactStepper else None
        plane = steppers[-1] if kinds and kinds[-1] is _block.PlaneStepper else None
        watched = [o for o in self.outputs if isinstance(o, WatchedOutput)]
        return bc, plane, pull, watched

    def _watches(self, watched: list) -> tuple[np.ndarray, ...] | None:
        """The forces watched by the ``watched`` outputs, concatenated
        ``(nodes, dofs, bounds, sources)``; None when one of them must see the next
        step."""
        parts = []
        for o in watched:
            w = o.watched_reactions(self)
            if w is None:
                return None
            src = np.asarray(w[3]) if len(w) > 3 else np.full(len(w[0]), WATCH_REACTION)
            if not ((src == WATCH_REACTION) | (src == WATCH_CONTACT)).all():
                raise ValueError(f"{type(o).__name__}.watched_reactions: sources must be "
                                 "WATCH_REACTION (0) or WATCH_CONTACT (1)")
            parts.append((w[0], w[1], w[2], src))
        if not parts:
            z = np.zeros(0, dtype=np.int64)
            return z, z, np.zeros(0), z
        return (np.concatenate([np.asarray(p[0], dtype=np.int64) for p in parts]),
                np.concatenate([np.asarray(p[1], dtype=np.int64) for p in parts]),
                np.concatenate([np.asarray(p[2], dtype=np.float64) for p in parts]),
                np.concatenate([np.asarray(p[3], dtype=np.int64) for p in parts]))

    def _prescribed_tables(self, n: int) -> tuple[int, np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray, np.ndarray, np.ndarray]:
        """The prescribed values of the next ``n`` steps (as :meth:`_prescribed_values`
        would compute them) and the load magnitudes at their ends (as
        :meth:`_contact_forces`), stopping before a step at which a constraint is
        released. Returns ``(steps, dyn_g, val_g, dyn_rb, dyn_rd, val_rb, val_l)``."""
        dt = self.dt
        t = self.state.t
        times = []
        rel = self._release_times[0] if self._release_times else None
        for _ in range(n):
            if rel is not None and t >= rel - 1e-12 * max(1.0, t):
                break
            times.append(t)
            t += dt
        k = len(times)
        dyn_g = np.array(self._dynamic, dtype=np.int64)
        val_g = np.empty((k, dyn_g.size))
        for j, g in enumerate(self._dynamic):
            c = self.constraints[g]
            assert isinstance(c, NodalMotion)
            val_g[:, j] = [velocity_at(c.velocity, c.displacement, ti, dt) for ti in times]
        index = {id(c._V): b for b, c in enumerate(self._rigid)}
        rows = [(index.get(id(V)), d) for V, d, _, _ in self._rb_dynamic]
        if any(b is None for b, _ in rows):  # a body velocity that is no row of _rb_V
            return 0, dyn_g, val_g, dyn_g, dyn_g, val_g, val_g
        dyn_rb = np.array([b for b, _ in rows], dtype=np.int64)
        dyn_rd = np.array([d for _, d in rows], dtype=np.int64)
        val_rb = np.empty((k, len(rows)))
        for j, (_, _, spec, disp) in enumerate(self._rb_dynamic):
            val_rb[:, j] = [velocity_at(spec, disp, ti, dt) for ti in times]
        val_l = np.empty((k, len(self.loads)))
        for i, ti in enumerate(times):
            t_end = ti + dt
            val_l[i] = [ld.magnitude(t_end) for ld in self.loads]
        return k, dyn_g, val_g, dyn_rb, dyn_rd, val_rb, val_l

    def _run_block(self, n: int, steppers: tuple) -> int:
        """Up to ``n`` steps in one :func:`run_steps` call (or one Python step when the
        next step must run in Python); returns the steps advanced (>= 1)."""
        if len(self.loads) != self._l_count:  # loads added since the start
            self._compile_loads()
        k, dyn_g, val_g, dyn_rb, dyn_rd, val_rb, val_l = self._prescribed_tables(n)
        bc, plane, pull, watched = steppers
        crec = bc.record(self) if bc is not None else _block.empty_record()
        prec = plane.record(self) if plane is not None else _block.empty_plane_record()
        z = np.zeros(0, dtype=np.int64)
        qrec = pull.block_record() if pull is not None else (z, z, np.zeros(0), np.zeros(0))
        watch = self._watches(watched)
        if k == 0 or crec is None or prec is None or qrec is None or watch is None:
            self._step()
            return 1
        s = self.state
        b = self.beams
        es = s.es
        en = np.array([s.energy[key] for key in ENERGY_KEYS])
        pot = np.array(self._pot)
        sc = np.zeros(5)
        sc[S_T], sc[S_IMPULSE_T], sc[S_KE_HALF] = s.t, self._impulse_t, self._ke_half_prev
        sc[S_RUNAWAY], sc[S_E0] = self.runaway_factor, self._e0
        si = np.zeros(4, dtype=np.int64)
        si[I_STEP] = s.step
        si[I_THREADS] = self.n_threads or 1
        l_prev = np.zeros(len(self.loads))
        if self._load_mags is not None:
            l_prev[:] = self._load_mags
            si[I_LOADS] = 1
        integ = self.integrator
        args = (
            k, self.history_every, s.x, s.v, s.w, s.R, s.f_int, s.f_con, s.f_ext, s.react,
            self.m, self.J, self.dt, integ.damping, integ.local_damping, self._v0, self._w0,
            self._c_node,
            self._c_dof, self._c_group, self._g_val, self._g_kind, self.cmask,
            self._g_centre, self._impulse, self._rb_group, self._rb_ptr, self._rb_nodes,
            self._rb_V, self._rb_c, integ.kinetic_damping, dyn_g, val_g, dyn_rb, dyn_rd,
            val_rb, b.kernel_arrays(es),
            (es["eps_p"], es["alpha"], es["yielded"], es["active"], es["f_el"],
             es["el_out"]), en, pot, sc, si, bc is not None, *crec, plane is not None,
            *prec, val_l, self._l_node, self._l_dof, self._l_load, l_prev, qrec, watch)
        done, how = run_steps(*args)
        s.energy.update(zip(ENERGY_KEYS, map(float, en), strict=True))
        self._pot = tuple(map(float, pot))
        s.t, self._impulse_t, self._ke_half_prev = (float(sc[S_T]), float(sc[S_IMPULSE_T]),
                                                    float(sc[S_KE_HALF]))
        s.step = int(si[I_STEP])
        self._load_mags = l_prev if si[I_LOADS] else None
        self.timings["compiled_steps"] += int(done)
        contact_done = how != BLOCK_CONTACT
        complete = int(done) - (0 if contact_done else 1)  # steps with their contact
        if bc is not None:
            bc.finish(crec, complete)
        if plane is not None:
            plane.finish(prec, complete)
        if how != BLOCK_DONE:  # the last step's rest in Python
            if not contact_done:
                self._contact_forces()
            self._end_step(int(si[I_NF]))
            for o in self.outputs:
                o.maybe_record(self)
        return int(done)

    def _thread_count(self, requested: int | None) -> int:
        """The thread count to use now; also kept as :attr:`n_threads` (None outside
        :meth:`run`/:meth:`step`) for the force providers, so that they need not ask
        Numba every step."""
        n = _threads.choose_threads(self.model.n_elements, requested)
        self.timings["threads"] = n
        self.n_threads = n
        return n

    def run(self, t_end: float | None = None, n_steps: int | None = None,
            until: Callable[[Simulation], bool] | None = None, check_every: int = 50,
            progress: bool | str = False, threads: int | None = None) -> Simulation:
        """Step until time ``t_end`` (µs), ``n_steps`` more steps, or ``until(sim)``
        returns True (checked every ``check_every`` steps). Returns ``self``.

        ``threads``: Numba threads for this call (default :attr:`threads`, see
        :mod:`fibredyn.threads`; with the automatic choice a
        :class:`~fibredyn.threads.ThreadTuner` times blocks of steps on the candidate
        counts and keeps the fastest). The previous thread count is restored afterwards;
        ``timings["steps_per_thread_count"]`` counts the steps run on each count.

        An :class:`~fibredyn.errors.InstabilityError` carries the diagnosis; the
        histories up to the failing step stay available on the simulation."""
        if t_end is None and n_steps is None and until is None:
            raise ValueError("run: give t_end, n_steps or until")
        req = self.threads if threads is None else threads
        n_threads = self._thread_count(req)
        tuner = None
        if _threads.is_automatic(req):
            cap = _threads.current_limit()  # a caller's numba.set_num_threads limits the choice
            if self._tuner is None or self._tuner.cap != cap:
                self._tuner = _threads.ThreadTuner(self.model.n_elements, cap)
            tuner = self._tuner
        if not self._started:
            self._start()
        n_target = None
        if t_end is not None:
            n_target = self.state.step + max(0, int(np.ceil((t_end - self.state.t) / self.dt - 1e-9)))
        if n_steps is not None:
            m = self.state.step + int(n_steps)
            n_target = m if n_target is None else min(n_target, m)
        bar = None
        if progress:
            from tqdm.auto import tqdm
            total = None if n_target is None else n_target - self.state.step
            bar = tqdm(total=total, desc=progress if isinstance(progress, str) else "run",
                       unit="step", leave=False, mininterval=0.5)
        t0 = _time.perf_counter()
        s = self.state
        step0 = s.step
        counts = self.timings.setdefault("steps_per_thread_count", {})
        try:
            with _threads.use_threads(n_threads):
                stop = False
                while not stop and (n_target is None or s.step < n_target):
                    n_block = 1 << 62
                    if tuner is not None:
                        # blocks of steps timed on the candidate thread counts (the
                        # results do not depend on the count)
                        n, n_block = tuner.next_block()
                        if n != n_threads:
                            import numba

                            numba.set_num_threads(n)
                            n_threads = n
                            self.n_threads = n
                            self.timings["threads"] = n
                    tb = _time.perf_counter()
                    k = 0
                    steppers = self._block_parts()
                    while k < n_block and (n_target is None or s.step < n_target):
                        if steppers is None:
                            self._step()
                            k += 1
                        else:
                            n = min(n_block - k, BLOCK_STEPS)
                            if n_target is not None:
                                n = min(n, n_target - s.step)
                            if until is not None:
                                n = min(n, check_every - s.step % check_every)
                            if _interrupt.requested():  # stop after the next step
                                n = 1
                            k += self._run_block(n, steppers)
                        s = self.state
                        _interrupt.check()  # a Ctrl-C swallowed in a C callback
                        if bar is not None and s.step - step0 - bar.n >= 200:
                            bar.update(s.step - step0 - bar.n)
                        if until is not None and s.step % check_every == 0 and until(self):
                            stop = True
                            break
                    if tuner is not None:
                        tuner.record(n_threads, k, _time.perf_counter() - tb)
                    counts[n_threads] = counts.get(n_threads, 0) + k
        finally:
            self.n_threads = None
            self.timings["run_s"] += _time.perf_counter() - t0
            if bar is not None:
                bar.close()
        self._record_history(force=True)
        return self

    # ------------------------------------------------------------------ guards
    def _save_potentials(self) -> None:
        """Keep the potential terms at x_n before the forces move on to x_{n+1}, so that
        the balance pairs them with the kinetic energy and works of the same instant."""
        e = self.state.energy
        self._pot = (e["strain"], e["plastic_work"], e["contact_stored"], e["friction_work"],
                     e["contact_damping_work"] + e["bond_damage_work"])

    def total_energy_now(self) -> float:
        """KE + U + W_p + E_c + W_f + W_cd + W_d − W_ext − W_r at the last completed step
        (W_cd: contact damping and bond damage work)."""
        e = self.state.energy
        U, Wp, Ec, Wf, Wcd = self._pot
        return (e["kinetic"] + U + Wp + Ec + Wf + Wcd + e["damping_work"] - e["external_work"]
                - e["reaction_work"])

    def energy_error(self) -> float:
        """Relative energy-balance error: |KE + U + W_p + E_c + W_f + W_cd + W_d − W_ext − W_r − E0|
        over the largest energy of the run."""
        e = self.state.energy
        scale = max(abs(e["external_work"]) + abs(e["reaction_work"]), e["kinetic"],
                    e["strain"] + e["plastic_work"], abs(self._e0), 1e-30)
        return abs(self.total_energy_now() - self._e0) / scale

    def _guard(self) -> None:
        s = self.state
        e = s.energy
        ke = e["kinetic"]
        bad = not (math.isfinite(ke) and math.isfinite(e["strain"]))
        if not bad and s.step % 10 == 0:
            e_in = (abs(e["external_work"]) + abs(e["reaction_work"]) + abs(self._e0)
                    + abs(e["contact_stored"]) + 1e-30)
            if ke + e["strain"] > self.runaway_factor * e_in and ke + e["strain"] > 1e-12:
                bad = True
        reason = None
        if not bad:
            for check in self._checks:
                reason = check(self)
                if reason:
                    bad = True
                    break
        if not bad:
            return
        if bad:
            self._record_history(force=True)
            diag = self.diagnose()
            if reason:
                diag["what"] = reason + "; " + diag["what"]
            err = InstabilityError(
                f"run went unstable at step {s.step} (t = {s.t:.6g} µs): {diag['what']}",
                diag)
            err.result = self
            raise err

    def diagnose(self) -> dict:
        """Where the run went wrong: worst node, element and contact (if any)."""
        s = self.state
        speed = np.linalg.norm(s.v, axis=1)
        speed = np.where(np.isfinite(speed), speed, np.inf)
        node = int(np.argmax(speed))
        eo = s.es["el_out"]
        ue = np.where(np.isfinite(eo[:, 3]), np.abs(eo[:, 3]), np.inf)
        el = int(np.argmax(ue))
        diag: dict = {"step": s.step, "time_us": s.t, "node": node,
                "node_speed_um_per_us": float(speed[node]), "element": el,
                "element_fibre": int(self.model.fibre[el]),
                "element_strain_energy_nJ": float(ue[el]),
                "kinetic_energy_nJ": float(s.energy["kinetic"]),
                "dt_us": self.dt}
        what = (f"kinetic energy {s.energy['kinetic']:.3g} nJ; fastest node {node} "
                f"({speed[node]:.3g} µm/µs); largest strain energy in element {el} "
                f"(fibre {diag['element_fibre']}, {ue[el]:.3g} nJ)")
        for c in self.contact:
            if isinstance(c, Diagnosed):
                cd = c.diagnose(self)
                if cd:
                    diag["contact"] = cd
                    what += f"; contact: {cd.get('what', cd)}"
        diag["what"] = what
        return diag

    # ------------------------------------------------------------------ checkpoints
    def get_checkpoint(self) -> tuple[dict, dict]:
        """(arrays, json-able scalars) that let :meth:`restore_checkpoint` continue this
        run exactly on an identically built simulation. Constraint histories given as
        Python callables are not stored: rebuild the simulation the same way."""
        if not self._started:
            self._start()
        s = self.state
        arr = {"x": s.x, "v": s.v, "R": s.R, "w": s.w, "f_int": s.f_int, "f_con": s.f_con,
               "f_ext": s.f_ext, "react": s.react, "impulse": self._impulse,
               "prev_active": self._prev_active}
        for k, a in s.es.items():
            arr[f"es_{k}"] = a
        meta: dict = {"t": s.t, "step": s.step, "energy": s.energy, "history": self.history,
                      "breaks": self.breaks, "impulse_t": self._impulse_t,
                      "last_break": {str(f): self.breaks.index(b)
                                     for f, b in self._last_break.items()},
                      "pot": list(self._pot), "e0": self._e0, "ke_half_prev": self._ke_half_prev,
                      "dt": self.dt, "n_nodes": self.model.n_nodes,
                      "n_elements": self.model.n_elements, "constraints": [], "contact": []}
        for g, c in enumerate(self.constraints):
            d = {"name": c.name, "released": bool(c._released)}
            if isinstance(c, RigidBody):
                arr[f"rb{g}"] = np.concatenate([c._c, c._c0, c._V])
            meta["constraints"].append(d)
        for k, c in enumerate(self.contact):
            if isinstance(c, Checkpointable):
                ca, cs = c.get_state()
                for name, a in ca.items():
                    arr[f"c{k}_{name}"] = a
                meta["contact"].append(cs)
            else:
                meta["contact"].append({})
        return arr, meta

    def restore_checkpoint(self, arr: dict, meta: dict) -> None:
        """Continue from :meth:`get_checkpoint` data (same model, same composition)."""
        if meta.get("n_nodes") != self.model.n_nodes or \
                meta.get("n_elements") != self.model.n_elements:
            raise ValueError("checkpoint: it belongs to a model of a different size "
                             f"({meta.get('n_nodes')} nodes, {meta.get('n_elements')} elements)")
        names = [c["name"] for c in meta["constraints"]]
        if names != [c.name for c in self.constraints]:
            raise ValueError("checkpoint: the constraints differ from this simulation's")
        if not self._started:
            self._start()
        s = self.state
        for k in ("x", "v", "R", "w", "f_int", "f_con", "f_ext", "react"):
            getattr(s, k)[...] = arr[k]
        for k in s.es:
            s.es[k][...] = arr[f"es_{k}"]
        s.t = float(meta["t"])
        s.step = int(meta["step"])
        s.energy = {**dict.fromkeys(ENERGY_KEYS, 0.0),
                    **{k: float(v) for k, v in meta["energy"].items()}}
        self.history = {k: list(v) for k, v in meta["history"].items()}
        self.breaks = list(meta["breaks"])
        self._last_break = {int(f): self.breaks[i] for f, i in meta["last_break"].items()}
        self._impulse[...] = arr["impulse"]
        self._impulse_t = float(meta["impulse_t"])
        self._prev_active = np.array(arr["prev_active"])
        self._pot = tuple(meta["pot"]) + (0.0,) * (5 - len(meta["pot"]))
        self._e0 = float(meta["e0"])
        self._ke_half_prev = float(meta["ke_half_prev"])
        self.dt = float(meta["dt"])
        for g, (c, d) in enumerate(zip(self.constraints, meta["constraints"], strict=True)):
            c._released = d["released"]
            if isinstance(c, RigidBody):
                v = arr[f"rb{g}"]
                c._c, c._c0, c._V = v[:3].copy(), v[3:6].copy(), v[6:].copy()
        self._compile_constraints()
        self._load_mags = None  # f_ext came from the checkpoint
        for ci, cp in enumerate(self.contact):
            if isinstance(cp, Checkpointable):
                pre = f"c{ci}_"
                cp.set_state(self, {n[len(pre):]: a for n, a in arr.items() if n.startswith(pre)},
                             meta["contact"][ci])

    # ------------------------------------------------------------------ outputs
    def _record_history(self, force: bool = False) -> None:
        s = self.state
        h = self.history
        if h.get("step") and h["step"][-1] == s.step:
            return
        h.setdefault("time", []).append(s.t)
        h.setdefault("step", []).append(s.step)
        for k in ENERGY_KEYS:
            h.setdefault(k, []).append(s.energy[k])
        h.setdefault("energy_error", []).append(self.energy_error() if self._started else 0.0)
        h.setdefault("n_broken", []).append(len(self.breaks))
        span = self._impulse_t
        # the mean reactions since the last record, (G, 6) mN / mN·µm, as Python floats
        avg = (self._impulse / span if span > 0 else np.zeros_like(self._impulse)).tolist()
        for g, c in enumerate(self.constraints):
            for lab, a in zip(("fx", "fy", "fz", "mx", "my", "mz"), avg[g], strict=True):
                h.setdefault(f"{c.name}.{lab}", []).append(a)
            if isinstance(c, RigidBody):
                d = c.translation()
                for i, lab in enumerate(("ux", "uy", "uz")):
                    h.setdefault(f"{c.name}.{lab}", []).append(float(d[i]))
        self._impulse[:] = 0.0
        self._impulse_t = 0.0

    def histories(self) -> dict[str, np.ndarray]:
        """All histories as arrays (time µs, energies nJ, reactions mN / mN·µm)."""
        return {k: np.asarray(v) for k, v in self.history.items()}

    def snapshot(self) -> dict:
        s = self.state
        eo = s.es["el_out"]
        return {"t": s.t, "step": s.step, "x": s.x.copy(), "axial_strain": eo[:, 0].copy(),
                "axial_force": eo[:, 1].copy(), "plastic_strain": eo[:, 2].copy(),
                "active": s.es["active"].copy()}

    def element_fields(self) -> dict[str, np.ndarray]:
        """(E,) arrays: axial strain, axial force (mN), axial stress (GPa, nominal),
        max equivalent plastic strain, strain energy (nJ), active flag."""
        eo = self.state.es["el_out"]
        A = np.pi * self.model.radius**2
        return {"axial_strain": eo[:, 0].copy(), "axial_force": eo[:, 1].copy(),
                "axial_stress": eo[:, 1] / A, "plastic_strain": eo[:, 2].copy(),
                "strain_energy": eo[:, 3].copy(), "active": self.state.es["active"].copy()}
