"""Deposition that mimics electrospinning (seed paper §2, Figs 2–3).

Fibres start in parallel planes at distinct heights y (fibre k above fibre k−1).
One by one, from the lowest up, each fibre's two ends are pulled down by prescribed
displacement to the lowest plane (the substrate, a rigid plane), with beam contact
and friction active, and the network is damped to rest before the next fibre
moves. Deposited fibres keep their ends on the substrate (the paper's "mechanical
gripping"); fibres still waiting are held in their planes and stay in contact (a
fibre that bows up while draping meets them). The final positions become a new stress-free network:
residual stresses are dropped, as the paper does.

Acceleration that does not change the outcome: before a fibre's ends are pulled, the
fibre is translated rigidly down to just above the highest deposited material
under its footprint (its free fall through empty space has no mechanics in it).

Toward linear cost (``active_set=True``, the default): each stage integrates only
what can move — the falling fibre, the parts of the mat within ``reach`` of it, parts
still moving from earlier stages (in the paper's cell most of the mat: it creeps
between stages, docs/performance.md), and parts woken by a change of the force on
them —
with the rest of the mat asleep: held fixed and present as contact obstacles only
where it can be touched (:mod:`.active_set`). Fibres whose footprints cannot meet fall
in the same stage (``batch``). ``active_set=False`` steps the whole network at every
stage (the reference, cost ∝ fibres²).

The variant ``mode="simultaneous"`` lowers all fibres together (faster, not the
paper's procedure).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ..bc import NodalMotion, PointLoad
from ..contact.beam_contact import BeamContact, RigidPlane
from ..contact.settings import ContactConfig
from ..materials import ElastoPlastic
from ..model import Model
from ..network.types import Network
from ..schema import Fraction, NonNegFloat, PosFloat, Section, field_error
from ..solver import (
    DEFAULT_SAFETY,
    WATCH_CONTACT,
    WATCH_REACTION,
    CentralDifference,
    MassOptions,
    Simulation,
)


class DepositionConfig(Section):
    """The deposition stage, the ``[deposition]`` table (units µm, µs).

    velocity : speed at which fibre ends are pulled down, µm/µs (= m/s). The paper
        gives none; 20 m/s (since the local damping; 5 before) is still slow against
        the fibre's waves (axial 4 200 m/s) and, with ``local_damping``, gives the
        tensile results of the 5 m/s deposition (docs/performance.md).
    damping : mass-proportional damping α during deposition, 1/µs. (A larger one, 2.0,
        near critical for a 100 µm fibre's slowest bending modes, was faster at 30
        fibres but kept a growing mat awake longer: docs/performance.md.)
    local_damping : local (non-viscous) damping λ, 0 ≤ λ < 1 (Cundall 1987; the
        damping of PFC and YADE for quasi-static assemblies): on every free DOF a
        force −λ|f| sign(v) against the unbalanced force f (it opposes the motion)
        (:func:`fibredyn._integrator_kernels.local_damping_force`). Mass-proportional
        damping hardly touches the ringing of short spans and contact springs
        (ζ = α/2ω < 1 % above 30 /µs), which kept stages from coming to rest; the
        local damping takes the same share of every mode's energy per cycle, so a
        stage ends at rest after a few hundred steps instead of at ``settle_time``.
        It changes the path, not the static solution (``fibredyn verify``,
        ``elastica_deposition_damping``). 0 = off (the earlier deposition).
    settle_time : time each fibre is left to come to rest after its ends arrive, µs
        (the geometry is rebased stress-free afterwards, so residual motion of earlier
        fibres only carries on into the next stage).
    final_settle_time : settling after the last fibre, µs.
    rest_tolerance : a stage ends early when the kinetic energy falls below this
        fraction of the strain energy (and after at least a tenth of settle_time).
    gap : clearance left by the rigid pre-lowering, µm.
    mode : "sequential" (the paper's) or "simultaneous".
    attraction : force per unit length pulling a released fibre toward the substrate,
        mN/µm (the collector's electric field in electrospinning). The paper pulls only
        the fibre ends; without a distributed pull, long slender spans stay arched over
        the fibres below instead of resting on them, and crossings are left without
        contact. The default 2e-5 mN/µm sags a 30 µm free span by about 1.6 µm and is
        0.2 % of a fibre's yield force per 100 µm; 0 gives the paper's ends-only pull.
    end_block_force : an end pushed up by a fibre under it — typically the end of
        another fibre on the same cell side — with more than this force (mN; about 15 %
        of a fibre's yield force) is blocked and stops where it is instead of being
        driven through it; such ends are listed in ``blocked_ends``.
    end_block : the force that ``end_block_force`` bounds: "contact" (the default) —
        the upward contact force on the end node, i.e. what the fibre under it pushes
        (the end node's share of its element's contacts), and, 2.5 times it
        (``END_PULL_FACTOR``), the force pulling the end down (a fibre under the part
        near the end); an end lowered the whole way rests on the substrate and is
        not tested;
        "reaction" — the earlier rule: the force the end's constraint needs to pull it
        down, which also holds the end's own inertia and the fibre's bending and wave
        resistance. At the default 20 m/s that part alone is about 0.02 mN: at the
        time step of a 1 000-fibre model (3.2e-4 µs) every end stopped after one step
        and the mat piled up to 84 µm at fibre 692 (issue 14; docs/performance.md).
    target_dt : mass scaling for the (quasi-static) deposition, µs; None = none.
    active_set : integrate only the parts of the mat that can move (sequential mode;
        see the module doc); False steps the whole network at every stage.
    reach : x–z distance from a falling fibre within which deposited fibres are
        integrated, µm (≥ one element plus both diameters: the collar of fixed
        obstacles around the integrated part must be reached by nothing that falls).
    sleep_speed : after a stage, nodes whose mean speed over the last ``sleep_window``
        of its settling is below this (µm/µs = m/s) fall asleep (held, velocity 0) until
        a stage reaches or wakes them; the last stage settles the whole network. The
        stages end at ``settle_time`` before the mat is at rest; most of what still
        moves then rings about a fixed place (short spans and contact springs, periods
        well below 0.2 µs), which the window's mean filters out, while slow drift stays
        awake (docs/performance.md: 30 fibres, 0.05 m/s against the full integration).
    sleep_window : the time over which the sleep test's mean speed is taken, µs
        (0: the speed at the end of the stage).
    wake : the rule that wakes a sleeping node (with ``wake_force``): "contact" (the
        default) — the contact force on it changed, i.e. something touches it; it wakes
        with what lies within reach/2 of it in 3D, the window is a 3D ball, and the last
        stage settles the whole network; "holding" — the first version: the force
        holding it changed (any motion of an active fibre neighbour does that, so the
        active part spreads along every fibre it touches), x–z column window.
    end_slide : an end pulled down may also slide along its cell side (the earlier
        behaviour). False (the default) is the paper's displacement boundary condition:
        an end moves only down, and stays at its x–z place on the cell boundary, where
        the tensile test ties it to the frame. Sliding ends let whole fibres creep
        sideways between stages and make the deposition chaotic (round-off moves nodes
        by 0.3–1 D; held ends: 0.03 D, docs/performance.md).
    wake_force : a sleeping node next to the integrated part wakes when the contact
        force on it (``wake = "contact"``) or the force needed to hold it
        (``"holding"``) changes by more than this, mN (a quarter of the collector pull
        on one 2 µm element at the default attraction); with ``"contact"``, along a
        fibre a sleeping node also wakes when its active neighbour has moved 0.1 µm
        (``active_set.WAKE_MOVE``).
    wake_relative : with ``wake = "contact"``, a sleeping node that already carries a
        contact force ``F0`` (the start of the sub-model's run) wakes when the change
        exceeds max(``wake_force``, ``wake_relative`` · |F0|): a node that rests under
        the weight of the mat above it wakes when something new touches it, not when
        a load that arrives through the mat redistributes a little of what it already
        carries. 0 (the default) turns it off (the absolute test alone). No effect
        with ``"holding"``. A trade-off, not a free gain: 300 fibres in the paper's cell
        deposit 2.6× faster at 0.2, but the mat misses part of its compaction under
        the later fibres (6.6 % thicker, 5.7 % fewer contacts; the tensile result
        within 1.2 %; docs/performance.md, "What a falling fibre touches").
    batch : fibres whose footprints lie more than 2·reach apart fall in one stage.
    """

    table = "deposition"

    mode: Literal["sequential", "simultaneous"] = Field(
        default="sequential",
        description="\"sequential\" (the paper's: one fibre after the other) or "
                    "\"simultaneous\" (faster variant)")
    velocity: PosFloat = Field(default=20.0,
                               description="speed of the fibre ends pulled down, m/s")
    damping: NonNegFloat = Field(default=0.5, description="mass-proportional damping, 1/µs")
    settle_time: PosFloat = Field(default=1.0, description="settling after each fibre, µs")
    final_settle_time: NonNegFloat = Field(default=5.0,
                                           description="settling after the last fibre, µs")
    rest_tolerance: PosFloat = Field(
        default=1e-3, description="at rest when kinetic energy < this × strain energy")
    gap: NonNegFloat = Field(default=0.05, description="clearance of the rigid pre-lowering, µm")
    target_dt: PosFloat | None = Field(
        default=None, description="mass scaling time step, µs (\"none\" = off)",
        json_schema_extra={"example": 1e-3})
    contact_mode: Literal["frictional", "frictionless", "bonded"] = Field(
        default="frictional", description="contact during deposition")
    penalty_scale: PosFloat = Field(default=1.0,
                                    description="contact penalty factor during deposition")
    safety: Fraction = Field(default=DEFAULT_SAFETY,
                             description="fraction of the critical time step")
    attraction: NonNegFloat = Field(
        default=2e-5,
        description="collector pull per unit length on released fibres, mN/µm "
                    "(0 = the paper's ends-only pull)")
    end_block_force: NonNegFloat = Field(
        default=0.02,
        description="an end pushed up by more than this (mN, see end_block) rests on the "
                    "fibre under it")
    end_block: Literal["contact", "reaction"] = Field(
        default="contact",
        description="what end_block_force bounds: the contact force on the end "
                    "(\"contact\") or the force pulling it down (\"reaction\", the "
                    "earlier rule, which inertia trips at 20 m/s)")
    active_set: bool = Field(
        default=True,
        description="sequential mode: integrate only what can move (linear cost); "
                    "false steps the whole network at every stage")
    reach: PosFloat = Field(default=5.0, description="x–z reach of a falling fibre into the mat, µm")
    sleep_speed: PosFloat = Field(
        default=0.05, description="nodes whose mean speed over sleep_window is below this "
                                  "after a stage sleep, m/s")
    sleep_window: NonNegFloat = Field(
        default=0.2, description="time of the sleep test's mean speed, µs (0 = end speed)")
    wake: Literal["contact", "holding"] = Field(
        default="contact",
        description="a sleeping node wakes when the contact force on it changes "
                    "(\"contact\") or the force holding it (\"holding\", the first version)")
    end_slide: bool = Field(
        default=False, description="fibre ends may slide along their cell side while "
                                   "pulled down (false: the paper's, ends move only down)")
    wake_force: PosFloat = Field(default=1e-5,
                                 description="a sleeping node wakes when the force on it (see wake) "
                                             "changes by more than this, mN")
    wake_relative: NonNegFloat = Field(
        default=0.0,
        description="wake = \"contact\": a sleeping node wakes only when its contact force "
                    "also changes by more than this fraction of its value at the start of "
                    "the run (0 = off)")
    batch: bool = Field(default=True,
                        description="fibres whose footprints cannot meet fall in one stage")
    local_damping: float = Field(
        default=0.5, ge=0.0, lt=1.0,
        description="local (non-viscous) damping fraction λ of the unbalanced force, "
                    "0 <= λ < 1 (0 = off)")

    def integrator(self, dt: float | None = None) -> CentralDifference:
        """The time integration of the deposition (its damping and safety; ``dt`` µs:
        a fixed step, as the sub-models of the active set take the full model's)."""
        return CentralDifference(dt=dt, damping=self.damping, safety=self.safety,
                                 local_damping=self.local_damping)


class DepositionOptions(DepositionConfig):
    """Everything the deposition needs: the ``[deposition]`` table
    (:class:`DepositionConfig`) and the run's ``contact`` record
    (:class:`~fibredyn.contact.settings.ContactConfig`: friction, normal damping,
    tangential stiffness and adhesion; its ``mode`` and ``penalty_scale`` are replaced by
    ``contact_mode`` and ``penalty_scale`` of the deposition)."""

    contact: ContactConfig = Field(default_factory=ContactConfig)

    @model_validator(mode="before")
    @classmethod
    def _moved(cls, data: Any) -> Any:
        moved = [k for k in ("friction", "contact_settings") if isinstance(data, Mapping)
                 and k in data]
        if moved:
            raise field_error(moved[0], data[moved[0]], "moved into contact = "
                              "ContactConfig(...) (docs/architecture.md, migration)")
        return data


@dataclass
class DepositionResult:
    """The deposited network plus what happened on the way."""

    network: Network
    n_steps: int
    sim_time: float
    wall_time: float
    n_contacts: int
    max_penetration: float
    contact_pairs: np.ndarray
    stages: list
    simulation: Simulation | None = None
    blocked_ends: list = field(default_factory=list)
    #: per-stage diagnostics of the active set (steps of the fall and the settling,
    #: integrated and sub-model nodes, why its runs ended, wall time; not checkpointed,
    #: so a resumed run has only the stages after the resume); empty otherwise
    trace: list = field(default_factory=list)
    #: None when the mat came to rest in its final settle; else why it did not, at
    #: the end of ``final_settle_time``: ``kinetic_nJ``, ``strain_nJ``, and the
    #: fastest node's ``node``, ``fibre`` and ``speed_m_per_s``. Only the active-set
    #: deposition (the default) makes it; with ``active_set = false`` it stays None
    not_at_rest: dict | None = None

    def rest_warning(self) -> str | None:
        """A one-line diagnosis when the mat did not come to rest, else None (also
        None for the full integration, ``active_set = false``, which does not check)."""
        r = self.not_at_rest
        if r is None:
            return None
        ratio = r["kinetic_nJ"] / max(r["strain_nJ"], 1e-30)
        return (f"deposition: the mat did not come to rest within "
                f"deposition.final_settle_time = {r['final_settle_time_us']:g} µs "
                f"(kinetic energy {r['kinetic_nJ']:.3g} nJ = {100 * ratio:.2g} % of the "
                f"strain energy, rest needs {100 * r['rest_tolerance']:.2g} %); the fastest "
                f"node is {r['node']} of fibre {r['fibre']} at {r['speed_m_per_s']:.3g} m/s. "
                "The deposited positions are those at the cap (docs/verification.md, "
                "\"Open findings\")")


class _EndRamp:
    """Displacement history of a pulled end: 0 before t0, then −vel·(t − t0) down to
    −dist; :meth:`block` freezes it where it is (the end rests on a fibre)."""

    def __init__(self, t0: float, dist: float, vel: float) -> None:
        self.t0, self.dist, self.vel = t0, dist, vel
        self.blocked: float | None = None

    def __call__(self, t: float) -> float:
        if self.blocked is not None:
            return self.blocked
        return -min(self.dist, max(0.0, t - self.t0) * self.vel)

    def block(self, t: float) -> None:
        if self.blocked is None:
            self.blocked = self(t)

    def arrived(self, t: float) -> bool:
        """The end has been lowered the whole way (it is at the lowest plane)."""
        return self.blocked is None and self(t) <= -self.dist


#: with the contact end-block rule an end also stops when the force pulling it down
#: exceeds this many times ``end_block_force`` (0.05 mN at the default): the fibre
#: near it is pressed onto a fibre that the end node itself does not touch — a fibre
#: pulled down at both ends over a fibre under its body presses on it with the sum of
#: its ends' pulls. 300-fibre depositions without this bound, and with 5×, drove such
#: a contact to 50 % penetration (0.205 mN, the guard's limit). 2.5 × is above the
#: part that inertia and the fibre's wave resistance alone give at 20 m/s (about
#: 0.02 mN), which tripped the earlier reaction rule.
END_PULL_FACTOR = 2.5


def block_pushed_ends(ends, state, t: float, block: float, rule: str = "contact") -> None:
    """Block every ramp of ``ends`` ((node, ramp) pairs; node a row of the state's
    arrays) whose end rests on a fibre at time ``t`` (µs). ``rule = "contact"``: the
    upward contact force on the end node exceeds ``block`` mN (``f_con[node, 1] >
    block``: a fibre under it), or the force needed to pull it down exceeds
    :data:`END_PULL_FACTOR` × ``block`` (``react[node, 1] < −2.5 block``: a fibre under
    the part next to it); an end lowered the whole way rests on the substrate and is
    not tested. ``"reaction"`` (the earlier rule): the force needed to pull it down
    exceeds ``block`` (``react[node, 1] < −block``) — which also counts the end's own
    inertia and the fibre's bending and wave resistance (about 0.02 mN at 20 m/s, so
    that at a time step of 3.2e-4 µs every end stopped after one step)."""
    for e, ramp in ends:
        if ramp.blocked is not None:
            continue
        if rule == "contact":
            # an end that has arrived rests on the substrate, whose force is in f_con
            # too (its dashpot pushes on the last step of the ramp): not a block
            if not ramp.arrived(t) and (state.f_con[e, 1] > block or
                                        state.react[e, 1] < -END_PULL_FACTOR * block):
                ramp.block(t)
        elif state.react[e, 1] < -block:
            ramp.block(t)


def pushed_end_watch(ends, block: float, rule: str = "contact",
                     t: float = 0.0) -> tuple[np.ndarray, ...]:
    """What :func:`block_pushed_ends` tests, for compiled blocks
    (:class:`~fibredyn.solver.WatchedOutput`), for every end not yet blocked:
    ``rule = "contact"`` (ends not yet arrived at time ``t``): the y contact force
    (source 1, ``−f_con < −block``) and the y reaction (source 0, bound
    −:data:`END_PULL_FACTOR` × ``block``); ``"reaction"``: the y reaction, bound
    −``block``."""
    if rule == "contact":
        n = np.array([e for e, ramp in ends if ramp.blocked is None and not ramp.arrived(t)],
                     dtype=np.int64)
        k = n.size
        return (np.concatenate([n, n]), np.ones(2 * k, dtype=np.int64),
                np.concatenate([np.full(k, -block), np.full(k, -END_PULL_FACTOR * block)]),
                np.concatenate([np.full(k, WATCH_CONTACT), np.full(k, WATCH_REACTION)]))
    n = np.array([e for e, ramp in ends if ramp.blocked is None], dtype=np.int64)
    return (n, np.ones(n.size, dtype=np.int64), np.full(n.size, -block),
            np.full(n.size, WATCH_REACTION, dtype=np.int64))


def end_held_dofs(network: Network, node: int, slide: bool) -> tuple[str, ...]:
    """The horizontal DOFs held at a fibre end while it is pulled down: both (the
    paper's displacement boundary condition, ``slide=False``), or only the one across
    its cell side, so that it may slide along the side (``slide=True``)."""
    if not slide:
        return ("x", "z")
    px, pz = network.points[node, 0], network.points[node, 2]
    Lx, Lz = float(network.cell[0]), float(network.cell[1])
    return ("x",) if min(abs(px), abs(Lx - px)) <= min(abs(pz), abs(Lz - pz)) else ("z",)


def prelower_shift(foot: np.ndarray, pts: np.ndarray, rr: np.ndarray, r_f: float,
                   rr_max: float, y_sub: float, gap: float) -> float:
    """Rigid pre-lowering of a fibre (nodes ``foot`` (n, 3), µm) onto the deposited
    material (points ``pts`` (m, 3) with radii ``rr`` (m,)) under its footprint: the
    downward shift (µm, ≤ 0 means none) that leaves ``gap`` above the highest material
    within ``r_f + rr_max + 1`` µm (x–z) of the fibre, or above the substrate."""
    from scipy.spatial import cKDTree

    top = y_sub + r_f
    if pts.shape[0]:
        tree = cKDTree(foot[:, [0, 2]])
        near = tree.query_ball_point(pts[:, [0, 2]], r=r_f + rr_max + 1.0)
        hit = np.array([len(q) > 0 for q in near])
        if hit.any():
            top = max(top, float(np.max(pts[hit, 1] + rr[hit])) + r_f + gap)
    return float(foot[:, 1].min()) - top


def at_rest(kinetic: float, strain: float, elapsed: float, t_min: float,
            tolerance: float) -> bool:
    """The settling criterion: at least ``t_min`` µs elapsed and the kinetic energy
    below ``tolerance`` × the strain energy (nJ)."""
    return elapsed >= t_min and kinetic <= tolerance * max(strain, 1e-12)


def finish_ramps(ramps: dict, group, x: np.ndarray, y_sub: float, radius_f: np.ndarray,
                 blocked: list, node_of=lambda e: e) -> None:
    """The ends of ``group`` have arrived: drop their ramps and list the blocked ones
    (``node_of`` maps a global end node to its row of ``x``)."""
    for f in group:
        for k in range(2):
            e, ramp = ramps.pop((int(f), k))
            if ramp.blocked is not None:
                blocked.append({"fibre": int(f), "end": k, "node": e,
                                "height_um": float(x[node_of(e), 1] - y_sub - radius_f[f])})


def contact_providers(opt: DepositionOptions, y_sub: float) -> tuple[BeamContact, RigidPlane]:
    """The deposition's fibre–fibre contact and its substrate (the plane y = ``y_sub``,
    µm), with the options' friction, penalty and contact settings (damping, tangential
    spring) — one place for the full integration and the active-set sub-models."""
    c = opt.contact
    contact = BeamContact.from_config(c, mode=opt.contact_mode, penalty_scale=opt.penalty_scale)
    plane = RigidPlane(point=(0.0, y_sub, 0.0), normal=(0.0, 1.0, 0.0), friction=c.friction,
                       **c.rigid())
    return contact, plane


def deposit(network: Network, materials: list[ElastoPlastic],
            options: DepositionOptions | None = None, progress: bool = False,
            y_substrate: float | None = None, checkpoint_path=None, resume: bool = False,
            checkpoint_every_s: float = 60.0,
            on_stage: Callable[[dict], None] | None = None) -> DepositionResult:
    """Run the deposition and return the deposited (stress-free) network.

    progress : a tqdm bar over the fibres; its time left is the forecast of
        :mod:`.forecast` (fitted to how the cost per fibre grows) once it has a fit.
    checkpoint_path : with the active set, the state is saved there (NPZ + JSON,
        atomic) after a stage when ``checkpoint_every_s`` seconds of wall time have
        passed since the last save (0: after every stage), and removed at the end; a
        deposition stopped in between (Ctrl-C, an error) writes the state after its
        last finished stage on its way out (kept in memory, a copy of the store, until
        then), so only the stage in progress is computed again on resume.
        The full integration (``active_set=False``, ``mode="simultaneous"``, bonded
        contact) writes none.
    resume : continue from ``checkpoint_path`` if it exists (it must belong to the same
        network and options); the result is the same as an uninterrupted run's.
    on_stage : called after every stage (and its checkpoint) with the stage record.
    """
    opt = options or DepositionOptions()
    if opt.active_set and opt.mode == "sequential" and opt.contact_mode != "bonded":
        from .active_set import deposit_active

        return deposit_active(network, materials, opt, progress, y_substrate,
                              checkpoint_path, resume, checkpoint_every_s, on_stage)
    if checkpoint_path is not None and resume:
        warnings.warn("deposition checkpoints need deposition.active_set = true with "
                      "mode = 'sequential' and a non-bonded contact: this deposition "
                      "starts from the beginning", stacklevel=2)
    return _deposit_full(network, materials, opt, progress, y_substrate, on_stage)


def _deposit_full(network: Network, materials: list[ElastoPlastic], opt: DepositionOptions,
                  progress: bool, y_substrate: float | None,
                  on_stage: Callable[[dict], None] | None) -> DepositionResult:
    """The whole network stepped at every stage (the reference; cost ∝ fibres²)."""
    t_wall = time.perf_counter()
    model = Model.from_network(network, materials)
    F = model.n_fibres
    radius_f = np.array([model.radius[model.fibre_elems[f]] for f in range(F)])
    ends = model.fibre_end_nodes()
    y_sub = float(np.min(network.points[:, 1] - np.repeat(
        radius_f, np.diff(model.fibre_nodes)))) if y_substrate is None else y_substrate
    order = np.argsort([network.fibre_points(f)[:, 1].mean() for f in range(F)], kind="stable")

    constraints = []
    waiting: dict[int, str] = {}
    for f in range(F):
        nodes_f = np.arange(model.fibre_nodes[f], model.fibre_nodes[f + 1])
        for k, e in enumerate(ends[f]):
            constraints.append(NodalMotion([e], dofs=end_held_dofs(network, e, opt.end_slide),
                                           name=f"end_side_{f}_{k}"))
        for k, e in enumerate(ends[f]):
            constraints.append(NodalMotion([e], dofs="y", velocity=0.0, name=f"ends_y_{f}_{k}"))
        if opt.mode == "sequential" and f != order[0]:
            interior = nodes_f[1:-1]
            if interior.size:
                constraints.append(NodalMotion(interior, dofs="all", name=f"wait_{f}"))
                waiting[f] = f"wait_{f}"
    loads = []
    starts: dict[int, float] = {}
    if opt.attraction > 0:
        L = model.lengths()
        for f in range(F):
            interior = np.arange(model.fibre_nodes[f] + 1, model.fibre_nodes[f + 1] - 1)
            if interior.size == 0:
                continue
            le = float(L[model.fibre_elems[f]])
            starts[f] = 0.0 if (opt.mode == "simultaneous" or f == order[0]) else np.inf

            def hist(t: float, f: int = f) -> float:
                return 1.0 if t >= starts[f] else 0.0
            loads.append(PointLoad(interior, "y", -opt.attraction * le, history=hist,
                                   name=f"attraction_{f}"))
    contact, plane = contact_providers(opt, y_sub)
    sim = Simulation(model, opt.integrator(), contact=[contact, plane],
                     constraints=constraints, loads=loads, failure=False,
                     mass=MassOptions(target_dt=opt.target_dt), history_every=500)
    # elements of the fibres already down (waiting fibres stay in contact as obstacles,
    # held in their planes, as in the paper where every fibre is present throughout)
    deposited = np.zeros(model.n_elements, dtype=bool)
    f0 = int(order[0])
    deposited[model.fibre_elems[f0]:model.fibre_elems[f0 + 1]] = True

    def settle(t_min: float, t_max: float) -> None:
        t_start = sim.state.t
        def rest(s: Simulation) -> bool:
            e = s.state.energy
            return at_rest(e["kinetic"], e["strain"], s.state.t - t_start, t_min,
                           opt.rest_tolerance)
        sim.run(t_end=t_start + t_max, until=rest, check_every=100)

    # an end pushed down onto another fibre's end with more than end_block_force stops
    # there (it rests on that fibre) instead of being driven through it
    ramps: dict[tuple[int, int], tuple[int, _EndRamp]] = {}
    blocked: list[dict] = []

    class _Watch:
        every_step = False  # a WatchedOutput: compiled blocks stop where an end is pushed

        def maybe_record(self, s: Simulation, force: bool = False) -> None:
            block_pushed_ends(ramps.values(), s.state, s.state.t, opt.end_block_force,
                              opt.end_block)

        def watched_reactions(self, s: Simulation) -> tuple:
            return pushed_end_watch(ramps.values(), opt.end_block_force, opt.end_block,
                                    s.state.t)

    sim.outputs.append(_Watch())

    stages = []
    groups = [list(order)] if opt.mode == "simultaneous" else [[f] for f in order]
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(groups), desc="deposition", unit="fibre", leave=False)
    for gi, group in enumerate(groups):
        t0 = sim.state.t
        longest = 0.0
        lowering: dict[str, Callable[[float], float] | None] = {}
        for f in group:
            nodes_f = np.arange(model.fibre_nodes[f], model.fibre_nodes[f + 1])
            r_f = radius_f[f]
            if opt.mode == "sequential" and gi > 0:
                # rigid pre-lowering onto the current stack
                lo = min(model.fibre_elems[f], model.fibre_elems[f + 1])
                el = np.arange(lo, model.fibre_elems[f + 1])
                others = np.nonzero(deposited)[0]
                x = sim.state.x
                rr = np.repeat(model.radius[others], 2)
                shift = prelower_shift(x[nodes_f], x[model.conn[others]].reshape(-1, 3), rr,
                                       r_f, float(rr.max()) if rr.size else 0.0, y_sub, opt.gap)
                if shift > 0:
                    sim.translate_nodes(nodes_f, (0.0, -shift, 0.0))
                deposited[el] = True
                sim.release(waiting[f])
                starts[f] = sim.state.t
            for k, e in enumerate(ends[f]):
                dist = max(float(sim.state.x[e, 1] - (y_sub + r_f)), 0.0)
                ramp = _EndRamp(t0, dist, opt.velocity)
                ramps[(int(f), k)] = (int(e), ramp)
                lowering[f"ends_y_{f}_{k}"] = ramp
                longest = max(longest, dist / opt.velocity)
        sim.set_motions(lowering)
        sim.run(t_end=t0 + longest)
        # ends have arrived: hold them (no per-step callable any more)
        held: dict[str, Callable[[float], float] | None] = dict.fromkeys(lowering)
        finish_ramps(ramps, group, sim.state.x, y_sub, radius_f, blocked)
        sim.set_motions(held)
        last = gi == len(groups) - 1
        settle(0.1 * opt.settle_time, (opt.final_settle_time if last else opt.settle_time))
        stages.append({"fibres": [int(f) for f in group], "t_end": sim.state.t,
                       "steps": sim.state.step, "contacts": contact.n_active})
        if on_stage is not None:
            on_stage(stages[-1])
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    x = sim.state.x.copy()
    net = network.with_points(x, stage="deposited", deposition_mode=opt.mode,
                              y_substrate=y_sub)
    return DepositionResult(net, sim.state.step, sim.state.t, time.perf_counter() - t_wall,
                            contact.n_active, contact.max_penetration_seen,
                            contact.fibre_contacts(), stages, sim, blocked)
