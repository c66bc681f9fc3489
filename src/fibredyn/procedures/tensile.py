"""The paper's mechanical test (§2, Fig. 4) and the other loads of its conclusion.

The deposited network is the stress-free reference. Fibre ends are tied to a rigid
square frame; the frame is cut at its centre; the left half is clamped (all DOFs) and
the right half moves in +x with all its other DOFs fixed (``load="tension"``).
``"shear"`` moves the right half in +z instead (simple shear of the frame), and
``"biaxial"`` cuts the frame into its four sides and pulls the right side in +x and the
top side in +z.

``direction`` turns the whole test in the x–z plane ("x", "z" or an angle in degrees
from +x toward +z; :mod:`.frame`): the cut runs across it, the moving half goes along
it (tension) or across it (shear, along ``t``). ``origin`` places the cell (frames of
cells that do not start at (0, 0)). ``tie`` is how fibre ends hold to their frame part:
``"clamped"`` (all six DOFs move with the rigid frame; the default, the paper's "the
ends of nanofibres were fixed to the frame", §2) or ``"pinned"`` (translations tied,
rotations free).

Strain = displacement of the moving part along its motion / gauge length (the cell's
extent along the direction); force = reaction on the moving part along its motion
(mN). The motion starts with a smooth velocity ramp (over ``ramp_strain``) to avoid a
shock.

Breaks are counted three ways (curve columns and summary keys): fibre ruptures
(``breaks``: break events, one per rupture of a fibre however many elements it
erodes), eroded elements (``eroded_elements``) and distinct break locations
(``break_sites``: runs of neighbouring eroded elements in a fibre); grip breaks
(ruptures in an element tied to the frame) are counted apart (``grip_breaks``).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, InstanceOf, model_validator

from ..analysis import curve_summary, hermans_from_positions
from ..bc import NodalMotion, RigidBody
from ..contact.beam_contact import BeamContact
from ..contact.bonds import BondLaw
from ..contact.settings import ContactConfig
from ..elements.section import CircularSection
from ..io.checkpoint import load_checkpoint, save_checkpoint
from ..materials import ElastoPlastic
from ..model import Model
from ..network.stats import count_fibre_contacts
from ..network.types import Network
from ..schema import Fraction, NonNegFloat, PosFloat, Section, field_error
from ..solver import DEFAULT_SAFETY, CentralDifference, MassOptions, Simulation
from .fragments import FragmentDelete, FragmentDrag
from .frame import (
    TIES,
    Frame,
    break_sites,
    bridging_fibres,
    direction_angle,
    grip_elements,
    network_origin,
)
from .loads import LOADS, load_named

#: treatments of free fragments (:mod:`.fragments`)
FRAGMENTS = ("free", "damp", "delete")
#: strains of the seed paper's Fig. 6 break counts and the counts it reports there
FIG6_BREAKS = {0.5: 2, 1.15: 15}


#: frame speed (m/s = µm/µs) of the quasi-static study (docs/performance.md,
#: "Quasi-static test": 0.2 /µs on the paper's 100 µm cell) and of the default test in
#: a cell of 100 µm or more (``TestConfig.frame_speed``); tensile_test warns above twice
#: it (a 1 000 µm cell at 200 m/s went unstable, "Scaling")
STUDIED_FRAME_SPEED = 20.0
#: strain rate (1/µs) of that study, the default's bound in a cell under 100 µm
STUDIED_STRAIN_RATE = 0.2


class TestConfig(Section):
    """The mechanical test, the ``[test]`` table (units µm, µs, m/s = µm/µs).

    Engineering strain = frame displacement / initial cell length in the loading
    direction; force = reaction on the moving frame part, mN.

    load : "tension" (the paper's), "shear" or "biaxial".
    direction : pull direction in the x–z plane: "x" (the paper's), "z" or an angle in
        degrees from +x toward +z (biaxial: a multiple of 90°).
    origin : (x, z) of the cell's corner, µm; None = the network's own
        (``meta["cell_origin"]``, (0, 0) for generated networks).
    tie : "clamped" (fibre ends take all DOFs of their frame part; the paper's) or
        "pinned" (translations only, rotations free).
    fragments : what happens to pieces that breaks have detached from every frame
        part: "free" (they keep flying, as in the paper's explicit model without air;
        the default), "damp" (drag ``−α m v`` on their nodes, α = ``fragment_drag``
        1/µs) or "delete" (eroded the step they come free, their energy booked);
        :mod:`.fragments`.
    max_strain : stop at this engineering strain.
    stop_at_failure : also stop once the network has failed completely (force below
        2 % of its peak for a further strain of 0.05).
    strain_rate : engineering strain rate, 1/µs; None (the default) = the slower of
        the study's speed and rate, min(``STUDIED_FRAME_SPEED`` = 20 m/s,
        ``STUDIED_STRAIN_RATE`` = 0.2 /µs × gauge): 20 m/s from 100 µm on, 0.2 /µs in a
        smaller cell, both on the paper's 100 µm cell (earlier defaults: 0.1 /µs, then
        0.2 /µs in every cell). There
        0.2 /µs is the fastest setting of the quasi-static study (issue 14 item 2)
        whose max force, strain at max force and total failure strain stay within 2 %
        of a 4–8× slower unscaled run: case 2, 3 seeds, worst 0.86 % against
        0.025 /µs; 30-fibre mats, 3 seeds, worst 1.59 % against 0.05 /µs; 0.4 and mass
        scaling were beyond. In a larger cell the frame speed, not the rate, keeps the
        test quasi-static (a wave crosses the cell in side / c while the test lasts
        strain / rate): in a 300 µm cell 0.2 /µs (60 m/s) was beyond 2 % on every seed,
        20 m/s within it but for the location of a flat maximum, and a 1 000 µm cell at
        0.2 /µs (200 m/s) went unstable (docs/performance.md, "Quasi-static test").
        The speed is the main moving part's, over the gauge length along the test
        direction (Lx |cos a| + Lz |sin a|): a 45° test in the 100 µm cell (141 µm)
        runs at 0.141 /µs where the earlier default ran 0.2 /µs (28 m/s); in a biaxial
        test of a cell that is not square the other side moves at the same strain rate,
        so faster or slower than 20 m/s. A cell smaller than 100 µm keeps the studied
        0.2 /µs (the 40 µm smoke cell at 8 m/s): a free span between contacts, whose
        length does not shrink with the cell, would see a higher rate at 20 m/s (a
        6-fibre 40 µm mat at 0.5 /µs broke the 2 % energy balance of a test).
    velocity : frame speed, µm/µs (= m/s); when given it overrides strain_rate.
    ramp_strain : strain over which the speed ramps up smoothly from 0.
    damping : mass-proportional damping α, 1/µs (0 = none).
    target_dt : mass scaling to this time step, µs (None = none).
    failure : erode elements at the failure strain (case 2) or not (case 1).
    snapshot_strains : strains at which structure snapshots are kept.
    output_points : number of points of the force–strain curve.
    """

    table = "test"

    __test__ = False  # not a pytest test class

    load: Literal[tuple(LOADS)] = Field(  # type: ignore[valid-type]
        default="tension", description="\"tension\" (the paper's), \"shear\" or \"biaxial\"")
    direction: Literal["x", "z"] | float = Field(
        default="x",
        description="pull direction in the x–z plane: \"x\" (the paper's), \"z\" or an "
                    "angle in degrees from +x toward +z (biaxial: a multiple of 90)")
    origin: list[float] | None = Field(
        default=None, min_length=2, max_length=2,
        description="(x, z) of the cell's corner, µm (\"none\" = the network's own: "
                    "(0, 0) for generated networks)",
        json_schema_extra={"example": [0.0, 0.0]})
    tie: Literal[TIES] = Field(  # type: ignore[valid-type]
        default="clamped",
        description="how fibre ends hold to the frame: \"clamped\" (all DOFs; the paper's "
                    "\"ends ... fixed to the frame\") or \"pinned\" (rotations free)")
    fragments: Literal[FRAGMENTS] = Field(  # type: ignore[valid-type]
        default="free",
        description="pieces of fibre detached from the frame by breaks: \"free\" (keep "
                    "flying, the paper's explicit model without air), \"damp\" (drag "
                    "−α m v on their nodes, brought to rest) or \"delete\" (eroded once "
                    "free, their energy booked)")
    fragment_drag: PosFloat = Field(
        default=1.0, description="drag rate α of free fragments, 1/µs (test.fragments = \"damp\")")
    max_strain: PosFloat = Field(default=1.6, description="stop at this engineering strain")
    stop_at_failure: bool = Field(default=True,
                                  description="also stop once the network has failed")
    strain_rate: PosFloat | None = Field(
        default=None,
        description="engineering strain rate, 1/µs (\"none\" = the frame at 20 m/s, "
                    "or 0.2 /µs where that is slower (a cell under 100 µm): 0.2 /µs on "
                    "the paper's 100 µm cell; the quasi-static study, "
                    "docs/performance.md)",
        json_schema_extra={"example": 0.2})
    velocity: PosFloat | None = Field(
        default=None,
        description="frame speed, m/s (= µm/µs); overrides strain_rate (\"none\" = "
                    "strain_rate × the cell side; when that is none too, 20 m/s or "
                    "0.2 /µs, whichever is slower)",
        json_schema_extra={"example": 10.0})
    ramp_strain: NonNegFloat = Field(default=0.005,
                                     description="strain over which the speed ramps up")
    damping: NonNegFloat = Field(default=0.0, description="mass-proportional damping, 1/µs")
    target_dt: PosFloat | None = Field(
        default=None, description="mass scaling time step, µs (\"none\" = off)",
        json_schema_extra={"example": 1e-3})
    safety: Fraction = Field(default=DEFAULT_SAFETY,
                             description="fraction of the critical time step")
    failure: bool = Field(default=True,
                          description="fibre breaks at material.failure_strain (case 2) "
                                      "or none (case 1)")
    snapshot_strains: list[NonNegFloat] = Field(
        default_factory=lambda: [0.0, 0.6, 1.2], max_length=1000,
        description="strains of the structure snapshots (those beyond max_strain are "
                    "skipped)")
    output_points: Annotated[int, Field(ge=10, le=1_000_000)] = Field(
        default=600, description="points of the force–strain curve")

    def frame_speed(self, length_um: float) -> float:
        """Speed of the moving frame part, m/s (= µm/µs), for a gauge ``length_um`` long
        in the loading direction: ``velocity``, else ``strain_rate`` × length, else the
        slower of the study's speed and rate, min(``STUDIED_FRAME_SPEED``,
        ``STUDIED_STRAIN_RATE`` × length): 20 m/s from 100 µm on, 0.2 /µs below."""
        if self.velocity is not None:
            return float(self.velocity)
        if self.strain_rate is not None:
            return float(self.strain_rate) * float(length_um)
        return min(STUDIED_FRAME_SPEED, STUDIED_STRAIN_RATE * float(length_um))

    @model_validator(mode="before")
    @classmethod
    def _direction(cls, data: Any) -> Any:
        # one clear message instead of one per member of the union
        if isinstance(data, Mapping) and "direction" in data:
            v = data["direction"]
            if isinstance(v, np.generic):  # NumPy numbers of Python callers
                data = dict(data)
                v = data["direction"] = v.item()
            ok = v in ("x", "z") if isinstance(v, str) else \
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            if not ok:
                raise field_error("direction", v, "allowed \"x\", \"z\" or an angle in "
                                  "degrees from +x toward +z (a finite number)")
        return data

    @model_validator(mode="after")
    def _check(self) -> TestConfig:
        if not self.ramp_strain < self.max_strain:
            raise field_error("ramp_strain", self.ramp_strain,
                              f"must be < max_strain = {self.max_strain:g}")
        if self.load == "biaxial" and direction_angle(self.direction) % 90.0 != 0.0:
            raise field_error("direction", self.direction, "the biaxial test needs \"x\", "
                              "\"z\" or a multiple of 90 degrees")
        return self


#: options of earlier versions that are fields of :class:`ContactConfig` now
MOVED_TO_CONTACT = ("friction", "contact_settings", "penalty_scale")


class TensileOptions(TestConfig):
    """Everything the test needs: the ``[test]`` table (:class:`TestConfig`), the run's
    ``contact`` record (:class:`~fibredyn.contact.settings.ContactConfig`: mode, friction,
    penalty, damping, adhesion; a string such as ``contact="none"`` stands for
    ``ContactConfig(mode="none")``), the bond law of the bonded contact (``bonds``,
    :class:`BondLaw`; default welds that never break) and the beam cross-section
    integration (``section``)."""

    contact: ContactConfig = Field(default_factory=ContactConfig)
    bonds: InstanceOf[BondLaw] = Field(default_factory=BondLaw)
    section: InstanceOf[CircularSection] = Field(default_factory=CircularSection)

    @model_validator(mode="before")
    @classmethod
    def _contact_mode(cls, data: Any) -> Any:
        moved = [k for k in MOVED_TO_CONTACT if isinstance(data, Mapping) and k in data]
        if moved:
            raise field_error(moved[0], data[moved[0]], "moved into contact = "
                              "ContactConfig(...) (docs/architecture.md, migration)")
        if isinstance(data, Mapping) and isinstance(data.get("contact"), str):
            data = dict(data)
            data["contact"] = {"mode": data["contact"]}
        return data


@dataclass
class TensileResult:
    """Curve, events and fields of one test. Arrays are NumPy; units as named."""

    curve: dict
    breaks: list
    summary: dict
    snapshots: list
    model: Model
    bridging: np.ndarray
    wall_time: float
    simulation: Simulation | None = None
    #: junction (bond) break events of the bonded contact: dicts with strain, type
    #: ("junction"), time, step, fibre, element, fibre_2, element_2, x, y, z, mode_mixity
    junction_breaks: list = field(default_factory=list)


def _smooth_displacement(v: float, t_ramp: float):
    """u(t) of a speed ramping from 0 to v over t_ramp with a C¹ cubic, then constant."""
    def u(t: float) -> float:
        if t <= 0.0:
            return 0.0
        if t < t_ramp:
            s = t / t_ramp
            return v * t_ramp * (s**3 - 0.5 * s**4)
        return v * (t - 0.5 * t_ramp)
    return u


class _FramePart:
    """One part of the cut frame and how the fibre ends are tied to it.

    ``vec`` (3,) unit direction of its motion (None: held fixed), ``u(t)`` its
    displacement along it (µm), ``length`` its gauge length (µm). ``tie="clamped"``:
    one rigid body (all six DOFs of the ends follow the frame); ``"pinned"``: nodal
    translations only (one constraint per moving axis, ``name.x`` / ``name.z``, and
    ``name.hold`` for the rest), rotations free."""

    def __init__(self, name: str, nodes: np.ndarray, vec: np.ndarray | None, length: float,
                 tie: str, u=None) -> None:
        self.name, self.nodes, self.vec, self.length, self.tie = name, nodes, vec, length, tie
        comps = {} if vec is None else {k: float(vec[k]) for k in (0, 2) if vec[k] != 0.0}
        self.comps = comps
        disp = {k: (u if c == 1.0 else _scaled(u, c)) for k, c in comps.items()}
        self.rigid: RigidBody | None = None
        self.constraints: list = []
        if tie == "clamped":
            if vec is None:
                self.rigid = RigidBody.clamped(nodes, name=name)
            else:
                pres = {d: 0.0 for d in range(6) if d not in disp}
                self.rigid = RigidBody(nodes, prescribed=pres, displacement=disp, name=name)
            self.constraints = [self.rigid]
        else:
            self.constraints = [NodalMotion(nodes, (k,), displacement=f,
                                            name=f"{name}.{'xyz'[k]}") for k, f in disp.items()]
            hold = tuple(k for k in range(3) if k not in disp)
            self.constraints.append(NodalMotion(nodes, hold, 0.0, name=f"{name}.hold"))
        self._n0 = int(nodes[0])

    def strain(self, sim: Simulation) -> float:
        """Displacement along the motion / gauge length."""
        if self.rigid is not None:
            du = self.rigid.translation()
        else:
            du = sim.state.x[self._n0] - sim.model.x0[self._n0]
        u = 0.0
        for k, c in self.comps.items():
            u = u + (du[k] if c == 1.0 else c * du[k])
        return float(u) / self.length

    def force(self, sim: Simulation) -> float:
        """Reaction on the part along its motion, mN (last history interval)."""
        h = sim.history
        F = 0.0
        for k, c in self.comps.items():
            key = f"{self.name}.f{'xyz'[k]}" if self.tie == "clamped" else \
                f"{self.name}.{'xyz'[k]}.f{'xyz'[k]}"
            f = float(h[key][-1])
            F = F + (f if c == 1.0 else c * f)
        return float(F)


def _scaled(u, c: float):
    def uc(t: float) -> float:
        return c * u(t)
    return uc


def _break_summary(curve: dict, breaks: list, L0: np.ndarray) -> dict:
    """Break counts of a run for summary.json: the three ways of counting at the end of
    the run and at the strains of the paper's Fig. 6 (None when the run stopped
    before that strain), the grip breaks and the eroded fibre length (µm)."""
    eps = curve["strain"]
    at = {}
    for e6, paper in FIG6_BREAKS.items():
        i = np.nonzero(eps >= e6 - 1e-9)[0]
        row = None
        if i.size:
            j = int(i[0])
            row = {"fibre_ruptures": int(curve["breaks"][j]),
                   "eroded_elements": int(curve["eroded_elements"][j]),
                   "break_sites": int(curve["break_sites"][j]),
                   "grip_breaks": int(curve["grip_breaks"][j]),
                   "paper_fig6_breaks": paper}
        at[f"{e6:g}"] = row
    n = len(breaks)
    eroded = float(curve["eroded_length_um"][-1]) if eps.size else 0.0
    return {"n_grip_breaks": int(sum(b["grip"] for b in breaks)),
            "n_eroded_elements": int(curve["eroded_elements"][-1]) if eps.size else 0,
            "n_break_sites": int(curve["break_sites"][-1]) if eps.size else 0,
            "eroded_length_um": eroded,
            "eroded_length_per_break_um": eroded / n if n else None,
            "break_counts_at_fig6_strains": at}


def tensile_test(network: Network, materials: list[ElastoPlastic],
                 options: TensileOptions | None = None, progress: bool = False,
                 keep_simulation: bool = False, on_output=None,
                 checkpoint: str | Path | None = None, checkpoint_every: float | None = None,
                 resume: bool = False) -> TensileResult:
    """Run the mechanical test on a (deposited) network; its geometry is the
    stress-free reference. ``on_output(sim, row)`` is called at every curve point.

    With ``checkpoint`` (a file path) and ``checkpoint_every`` (µs of simulated time) the
    complete state is written there periodically (atomically); with ``resume=True`` and
    an existing checkpoint the run continues from it and gives the same curve as an
    uninterrupted run."""
    opt = options or TensileOptions()
    t_wall = time.perf_counter()
    model = Model.from_network(network, materials)
    cell = np.asarray(network.cell, dtype=float)
    origin = opt.origin if opt.origin is not None else network_origin(network)
    frame = Frame.of(cell, opt.direction, origin)
    x0 = model.x0
    lay = load_named(opt.load).layout(model, x0, frame, opt.direction, origin)
    sides, movers, lengths, fixed = lay.sides, lay.movers, lay.lengths, lay.fixed
    left, right = lay.halves()
    for name in list(sides):
        if sides[name].size == 0:
            raise ValueError(f"network: no fibre end on the frame part '{name}'; "
                             "the test needs fibres tied to every part of the frame")
    main = lay.main
    L_main = float(lengths[main])
    vel = opt.frame_speed(L_main)
    # every moving side at the same strain rate: in a biaxial test of a cell that is
    # not square the other side moves at vel × its length / L_main
    L_fast = max([L_main] + [float(lengths[n]) for n in movers])
    v_fast = vel * L_fast / L_main
    if v_fast > 2.0 * STUDIED_FRAME_SPEED:
        warnings.warn(
            f"test: the frame moves at {v_fast:.0f} m/s ({L_fast:.0f} µm cell side): the "
            f"quasi-static study covers {STUDIED_FRAME_SPEED:.0f} m/s (the paper's 100 µm "
            "cell at 0.2 /µs), and a 1,000 µm cell pulled at 200 m/s went unstable; "
            "leave test.strain_rate and test.velocity at none (the frame at "
            f"{STUDIED_FRAME_SPEED:.0f} m/s in a cell of 100 µm or more: about "
            f"{STUDIED_FRAME_SPEED / L_fast:.3g} /µs here)",
            UserWarning, stacklevel=2)
    t_ramp = opt.ramp_strain * L_main / vel
    constraints = []
    for name in fixed:
        constraints += _FramePart(name, sides[name], None, 1.0, opt.tie).constraints
    parts = {}
    for name, vec in movers.items():
        # every moving side at the same strain rate (its own length × rate)
        v_side = vel * float(lengths[name]) / L_main
        parts[name] = _FramePart(name, sides[name], vec, float(lengths[name]), opt.tie,
                                 _smooth_displacement(v_side, t_ramp))
        constraints += parts[name].constraints
    contact = []
    if opt.contact.mode != "none":
        contact.append(BeamContact.from_config(opt.contact, bonds=opt.bonds))
    tied_all = np.concatenate(list(sides.values()))
    drag: FragmentDrag | FragmentDelete | None = None
    if opt.fragments == "damp":
        drag = FragmentDrag(model, tied_all, opt.fragment_drag)
    elif opt.fragments == "delete":
        drag = FragmentDelete(model, tied_all)
    t_end = opt.max_strain * L_main / vel + 0.5 * t_ramp
    n_out = max(10, int(opt.output_points))
    sim = Simulation(model, CentralDifference(safety=opt.safety, damping=opt.damping),
                     contact=contact + ([drag] if drag is not None else []), constraints=constraints, section=opt.section,
                     failure=opt.failure, mass=MassOptions(target_dt=opt.target_dt),
                     history_every=1)
    steps_total = int(np.ceil(t_end / sim.dt))
    sim.history_every = max(1, steps_total // n_out)
    curve: dict[str, list] = {k: [] for k in ("strain", "force_mN", "breaks", "time_us", "kinetic_nJ",
                             "strain_energy_nJ", "plastic_work_nJ", "external_work_nJ",
                             "contact_energy_nJ", "friction_work_nJ", "energy_error",
                             "hermans", "n_contacts", "eroded_elements", "break_sites",
                             "grip_breaks", "eroded_length_um")}
    grip = grip_elements(model, np.concatenate(list(sides.values())))
    L0 = model.lengths()
    for col_e, col_f, _ in lay.extra:
        curve[col_e] = []
        curve[col_f] = []
    if isinstance(drag, FragmentDrag):
        curve["fragment_drag_work_nJ"] = []
        curve["free_fragment_nodes"] = []
    elif drag is not None:
        curve["fragment_deleted_work_nJ"] = []
        curve["deleted_elements"] = []
    bonded = opt.contact.mode == "bonded"
    if bonded:
        curve["bonds_broken"] = []
        curve["bond_damage_work_nJ"] = []
    snaps: list = []
    snap_targets = sorted(float(s) for s in opt.snapshot_strains if 0 <= s <= opt.max_strain)
    peak = [0.0]
    low_since = [None]

    def record(s: Simulation) -> None:
        eps = parts[main].strain(s)
        F = parts[main].force(s)
        e = s.state.energy
        active = s.state.es["active"]
        # elements deleted as fragments count as neither eroded nor present
        failed_ok = (active | drag.deleted) if isinstance(drag, FragmentDelete) else active
        curve["strain"].append(eps)
        curve["force_mN"].append(F)
        curve["breaks"].append(len(s.breaks))
        curve["eroded_elements"].append(int(np.count_nonzero(~failed_ok)))
        curve["break_sites"].append(break_sites(model, failed_ok))
        curve["grip_breaks"].append(int(sum(bool(grip[b["element"]]) for b in s.breaks)))
        curve["eroded_length_um"].append(float(L0[~failed_ok].sum()))
        curve["time_us"].append(s.state.t)
        curve["kinetic_nJ"].append(e["kinetic"])
        curve["strain_energy_nJ"].append(e["strain"])
        curve["plastic_work_nJ"].append(e["plastic_work"])
        curve["external_work_nJ"].append(e["reaction_work"])
        curve["contact_energy_nJ"].append(e["contact_stored"])
        # the solver books the fragment drag with the friction work; reported apart
        curve["friction_work_nJ"].append(e["friction_work"] - (drag.work if drag else 0.0))
        curve["energy_error"].append(s.energy_error())
        curve["hermans"].append(hermans_from_positions(s.state.x, model.conn, active,
                                                       axis=movers[main]))
        curve["n_contacts"].append(contact[0].n_active if contact else 0)
        for col_e, col_f, name in lay.extra:
            curve[col_e].append(parts[name].strain(s))
            curve[col_f].append(parts[name].force(s))
        if isinstance(drag, FragmentDrag):
            curve["fragment_drag_work_nJ"].append(drag.work)
            curve["free_fragment_nodes"].append(drag.n_free_nodes)
        elif drag is not None:
            curve["fragment_deleted_work_nJ"].append(drag.work)
            curve["deleted_elements"].append(int(np.count_nonzero(drag.deleted)))
        if bonded:
            curve["bonds_broken"].append(len(contact[0].bond_breaks))
            curve["bond_damage_work_nJ"].append(e["bond_damage_work"])
        while snap_targets and eps >= snap_targets[0] - 1e-9:
            snap = s.snapshot()
            snap["strain"] = snap_targets.pop(0)
            snaps.append(snap)
        peak[0] = max(peak[0], F)
        if on_output is not None:
            on_output(s, {k: v[-1] for k, v in curve.items()})

    class _Recorder:
        every_step = False  # history samples only: the steps between run compiled

        def maybe_record(self, s: Simulation, force: bool = False) -> None:
            if force or s.state.step % s.history_every == 0:
                record(s)

    sim.outputs.append(_Recorder())

    ckpt = Path(checkpoint) if checkpoint is not None else None
    next_ckpt = [np.inf]
    if ckpt is not None and checkpoint_every:
        if not checkpoint_every > 0:
            raise ValueError(f"checkpoint_every = {checkpoint_every!r} µs: must be > 0")
        next_ckpt[0] = float(checkpoint_every)

    def write_checkpoint(s: Simulation) -> None:
        arr, meta = s.get_checkpoint()
        for i, sn in enumerate(snaps):
            for k, v in sn.items():
                if isinstance(v, np.ndarray):
                    arr[f"snap{i}_{k}"] = v
        meta["tensile"] = {"curve": curve, "snap_targets": snap_targets, "peak": peak[0],
                           "low_since": low_since[0],
                           "snaps": [{k: v for k, v in sn.items()
                                      if not isinstance(v, np.ndarray)} for sn in snaps]}
        assert ckpt is not None
        save_checkpoint(ckpt, arr, meta)

    class _Checkpointer:
        every_step = False  # at the first history sample after each checkpoint time

        def maybe_record(self, s: Simulation, force: bool = False) -> None:
            if s.state.t >= next_ckpt[0]:
                write_checkpoint(s)
                while next_ckpt[0] <= s.state.t:
                    next_ckpt[0] += float(checkpoint_every or np.inf)

    if ckpt is not None and checkpoint_every:
        sim.outputs.append(_Checkpointer())
    if resume and ckpt is not None and ckpt.exists():
        arr, meta = load_checkpoint(ckpt)
        sim.restore_checkpoint(arr, meta)
        tm = meta["tensile"]
        for k in curve:
            curve[k][:] = tm["curve"][k]
        snap_targets[:] = tm["snap_targets"]
        peak[0] = tm["peak"]
        low_since[0] = tm["low_since"]
        snaps.clear()
        for i, sc in enumerate(tm["snaps"]):
            sn = dict(sc)
            pre = f"snap{i}_"
            sn.update({k[len(pre):]: v for k, v in arr.items() if k.startswith(pre)})
            snaps.append(sn)
        while next_ckpt[0] <= sim.state.t:
            next_ckpt[0] += float(checkpoint_every or np.inf)

    def failed(s: Simulation) -> bool:
        if not opt.stop_at_failure or peak[0] <= 0 or not curve["force_mN"]:
            return False
        F = curve["force_mN"][-1]
        eps = curve["strain"][-1]
        if F < 0.02 * peak[0] and len(s.breaks) > 0:
            if low_since[0] is None:
                low_since[0] = eps
            return eps - low_since[0] >= 0.05
        low_since[0] = None
        return False

    desc = f"{opt.load} test" if progress else False
    sim.run(t_end=t_end, until=failed, check_every=sim.history_every, progress=desc)
    if not curve["time_us"] or curve["time_us"][-1] < sim.state.t:
        record(sim)  # the final state is always a curve point (and a due snapshot)
    arrays = {k: np.asarray(v) for k, v in curve.items()}
    br = []
    n_del = drag.deleted_per_break(sim.breaks) if isinstance(drag, FragmentDelete) \
        else [0] * len(sim.breaks)
    for b, nd in zip(sim.breaks, n_del, strict=True):
        # strain at the break from the time (prescribed motion)
        u = _smooth_displacement(vel, t_ramp)(b["time"])
        rec = {"strain": u / L_main, "type": "fibre", **b,
               "grip": bool(grip[b["element"]])}
        if isinstance(drag, FragmentDelete):
            # the solver counted the deleted fragment into the break's eroded elements
            rec["n_elements_eroded"] = int(b["n_elements_eroded"]) - nd
            rec["n_elements_deleted"] = nd
        br.append(rec)
    jbr = [{"strain": _smooth_displacement(vel, t_ramp)(b["time"]) / L_main,
            "type": "junction", **b} for b in (contact[0].bond_breaks if bonded else [])]
    internal = arrays["strain_energy_nJ"] + arrays["plastic_work_nJ"]
    summ = curve_summary(arrays["strain"], arrays["force_mN"],
                         np.array([b["strain"] for b in br]), arrays["kinetic_nJ"],
                         internal, L_main, skip_strain=max(2.0 * opt.ramp_strain, 0.03))
    bridging = bridging_fibres(model, left, right)
    summ.update({"n_fibres": model.n_fibres, "n_elements": model.n_elements,
                 "n_bridging_fibres": int(bridging.sum()),
                 "n_contacts": int(len(count_fibre_contacts(
                     network, gap_tol=0.05 * float(np.mean(network.diameter))))),
                 "n_contact_pairs": int(arrays["n_contacts"][0]) if arrays["n_contacts"].size else 0,
                 **_break_summary(arrays, br, L0),
                 "load": opt.load, "direction_deg": frame.angle, "tie": opt.tie,
                 "fragments": opt.fragments,
                 **({"n_deleted_elements": int(np.count_nonzero(drag.deleted)),
                     "deleted_length_um": float(L0[drag.deleted].sum()),
                     "fragment_deleted_work_nJ": drag.work}
                    if isinstance(drag, FragmentDelete) else {}),
                 "gauge_length_um": L_main, "cell_origin_um": list(frame.origin),
                 "velocity_m_per_s": vel, "strain_rate_per_us": vel / L_main,
                 "dt_us": sim.dt,
                 "added_mass_fraction": sim.added_mass / sim.physical_mass,
                 "n_steps": sim.state.step, "final_energy_error": sim.energy_error()})
    if bonded:
        summ.update(contact[0].bond_counts())
    if contact:
        # neighbour-list work of the run (performance only: results do not depend on it)
        summ.update(contact[0].list_counters())
    return TensileResult(arrays, br, summ, snaps, model, bridging,
                         time.perf_counter() - t_wall, sim if keep_simulation else None, jbr)
