"""Automatic beam-to-beam contact and rigid planes, as solver force providers.

Thin classes that validate parameters, own the neighbour list and the contact
history, and call the kernels of :mod:`._forces`. Units: µm, µs, mN.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from ..schema import check_field
from ..units import J_PER_M2
from ._bonds import bond_forces, bond_reference, pairs_within_gap, unbonded_friction
from ._forces import (
    FRICTION_AXES,
    FRICTION_FULL,
    FRICTION_TORSION,
    MODE_BONDED,
    MODE_FRICTIONAL,
    MODE_FRICTIONLESS,
    PCI_N_ACTIVE,
    WORK_COLUMNS,
    beam_contact_step,
    plane_step,
    sphere_contact_forces,
)
from .bonds import BondLaw
from .broadphase import NeighbourList
from .settings import (
    DEFAULT_ADHESION_RANGE,
    DEFAULT_DAMPING_RATIO,
    DEFAULT_FRICTION_MOMENTS,
    DEFAULT_TANGENTIAL_RATIO,
    FRICTION_MOMENTS,
    ContactConfig,
    Friction,
)

# the kernel's friction-moment codes are the indices of the names
assert [FRICTION_MOMENTS.index(m) for m in ("full", "torsion", "none")] == \
    [FRICTION_FULL, FRICTION_TORSION, FRICTION_AXES]

#: penalty stiffness k = PENALTY_BASE · penalty_scale · m_eff / dt²
PENALTY_BASE = 0.5

#: cost of a neighbour-list rebuild per active element over the per-step cost of one
#: candidate pair that is not in contact (measured with bench/bench_contact.py's mats:
#: about 1 µs against 18 ns on one core, 0.55 µs against 9 ns on two); the automatic
#: skin balances the two
REBUILD_COST_RATIO = 60.0
#: range of the automatic skin, in units of the smallest fibre radius
AUTO_SKIN_RANGE = (0.5, 10.0)

MODES = {"frictional": MODE_FRICTIONAL, "frictionless": MODE_FRICTIONLESS,
         "bonded": MODE_BONDED}


def node_contact_radius(model) -> np.ndarray:
    """(N,) contact radius of every node against rigid surfaces: the largest radius of
    the fibre elements attached to it, µm."""
    r = np.zeros(model.n_nodes)
    for k in range(2):
        np.maximum.at(r, model.conn[:, k], model.radius)
    return r


def _check(name: str, value: float, lo: float, hi: float = np.inf, lo_open=False) -> float:
    v = float(value)
    ok = np.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        rng = f"{'>' if lo_open else '>='} {lo}" + (f" and <= {hi}" if np.isfinite(hi) else "")
        raise ValueError(f"contact.{name} = {value!r}: must be {rng}")
    return v


def _field(name: str, value: Any, label: str | None = None) -> float:
    """``value`` checked by the rule of :class:`ContactConfig`'s field ``name``."""
    return float(check_field(ContactConfig, name, value, label or f"contact.{name}"))


class BeamContact:
    """Automatic contact between all non-adjacent beam elements (capsules).

    Parameters
    ----------
    mode : "frictional" (default), "frictionless" or "bonded" (crossings welded by
        bonds that carry tension and shear and break by the cohesive law ``bonds``;
        contacts no intact bond holds are frictional).
    friction : Friction (eq. 1 parameters).
    penalty_scale : SFS-like factor on the default penalty stiffness
        ``k = 0.5·m_i m_j/(m_i + m_j)/dt²`` (m = half element mass; the factor 0.5 is
        PENALTY_BASE). Up to 1 it keeps the step stable with an integrator safety factor
        of 0.8 (the contact spring alone has ω·dt ≈ 1, so ω·dt of element and contact
        together stays below 2); larger values reduce penetration but need a lower
        safety factor.
    tangential_ratio : k_t / k_n, the stiffness of the elastic stick spring (> 0; slip
        below μ F_n / k_t is elastic). Default DEFAULT_TANGENTIAL_RATIO.
    damping_ratio : fraction ξ of critical damping of the normal contact spring, in
        [0, 1]: a dashpot ``c = 2ξ√(k m_eff)`` acting while the contact closes and while
        it opens, the total normal force clipped at 0 (no adhesion). Its work is
        reported apart from the friction work (``contact_damping_work``). Default
        DEFAULT_DAMPING_RATIO.
    friction_moments : where the friction acts (:data:`.settings.FRICTION_MOMENTS`):
        "torsion" (default, DEFAULT_FRICTION_MOMENTS) at the contact points on the
        fibres' surfaces, c − r n, with only the moments ``r n × f_t`` and the spin
        terms ``ω × r`` about each fibre's own axis (fibres roll on each other; their
        bending rotations stay out of the slip); "full" with every moment and spin term;
        "none" at the closest points of the axes, translational forces only
        (docs/verification.md, "Friction moments": with every moment the sliding at
        μ = 0.7 chatters and falls short of the capstan law).
    work_of_adhesion : W, mN/µm (= nJ/µm²; 1 J/m² = 1e-3 mN/µm), >= 0. Default 0: no
        adhesion. W > 0: element pairs closer than ``adhesion_range`` attract; the
        attraction reaches the DMT pull-off force ``2π W √(r_i r_j)/sin θ`` (θ the
        angle between the fibres, held at 10° below it) at contact and falls linearly
        to 0 over the range, so two crossed fibres separate at that force whatever
        the penalty (:mod:`._adhesion`, docs/theory.md §5). Its potential (≤ 0) is
        part of the stored energy; :attr:`adhesion_energy` holds it alone.
    adhesion_range : δ_a, µm, in (0, MAX_ADHESION_RANGE]. Default
        DEFAULT_ADHESION_RANGE. The neighbour list holds every pair within it.
    skin : Verlet skin of the neighbour list, µm. Default (None): automatic, starting
        at 0.5 × the smallest radius and adapted at each rebuild (×1.25 or ×0.8, within
        0.5–10 radii) so that the rebuild cost per step (rebuilds come sooner when
        fibres move fast, e.g. broken ends that snap back) balances the cost of the
        extra candidate pairs a larger skin brings. The skin only changes which pairs
        are tested, never which are in contact: the forces do not depend on it.
    exclusion_factor : same-fibre pairs closer along the fibre than this × (r_i + r_j)
        are not checked (neighbours in a bent fibre never touch; a fold does).
    max_penetration : a penetration beyond this fraction of r_i + r_j stops the run
        with a diagnosis (pass-through would follow).
    bonds : :class:`~fibredyn.contact.bonds.BondLaw` of the bonded mode (default:
        bonds that never break, formed at first contact).
    """

    def __init__(self, mode: str = "frictional", friction: Friction | None = None,
                 penalty_scale: float = 1.0,
                 tangential_ratio: float = DEFAULT_TANGENTIAL_RATIO,
                 damping_ratio: float = DEFAULT_DAMPING_RATIO, skin: float | None = None,
                 friction_moments: str = DEFAULT_FRICTION_MOMENTS,
                 exclusion_factor: float = 1.5, max_penetration: float = 0.5,
                 work_of_adhesion: float = 0.0,
                 adhesion_range: float = DEFAULT_ADHESION_RANGE,
                 bonds: BondLaw | None = None) -> None:
        if mode not in MODES:
            raise ValueError(f"contact.mode = {mode!r}: allowed {sorted(MODES)}")
        self.mode = mode
        self.friction = friction or Friction()
        self.penalty_scale = _field("penalty_scale", penalty_scale)
        self.tangential_ratio = _field("tangential_ratio", tangential_ratio)
        self.damping_ratio = _field("damping_ratio", damping_ratio)
        self.friction_moments = str(check_field(ContactConfig, "friction_moments",
                                                friction_moments, "contact.friction_moments"))
        self.skin = None if skin is None else _check("skin", skin, 0.0, lo_open=True)
        self.exclusion_factor = _check("exclusion_factor", exclusion_factor, 0.0)
        self.max_penetration = _check("max_penetration", max_penetration, 0.0, 1.0,
                                      lo_open=True)
        _field("work_of_adhesion_J_per_m2", float(work_of_adhesion) / J_PER_M2)
        self.work_of_adhesion = float(work_of_adhesion)
        self.adhesion_range = _field("adhesion_range", adhesion_range)
        #: adhesive potential of the last step, nJ (≤ 0; included in the stored energy)
        self.adhesion_energy = 0.0
        self.bond_law = bonds or BondLaw()
        #: junction break events (dicts: time, step, fibre, element, fibre_2, element_2,
        #: x, y, z, mode_mixity), in the order they happened
        self.bond_breaks: list[dict] = []
        self._ready = False
        self.n_active = 0
        self.max_penetration_seen = 0.0
        self.worst_penetration: dict = {}
        self.info = np.zeros((0, 8))
        self.new_keys = np.zeros(0, dtype=np.int64)
        self.new_springs = np.zeros((0, 3))
        self._rows = np.zeros(0, dtype=np.int64)
        self._cnod = np.zeros((0, 4), dtype=np.int64)
        self._cdat = np.zeros((0, 5))
        self._work = np.zeros((0, WORK_COLUMNS))

    @classmethod
    def from_config(cls, cfg: ContactConfig, *, mode: str | None = None,
                    penalty_scale: float | None = None, bonds: BondLaw | None = None,
                    **kwargs: Any) -> BeamContact:
        """The contact of a ``[contact]`` record (:class:`ContactConfig`); ``mode`` and
        ``penalty_scale`` replace the record's (the deposition's own), ``kwargs`` are
        further constructor arguments (skin, exclusion_factor, max_penetration)."""
        return cls(mode=cfg.mode if mode is None else mode, friction=cfg.friction,
                   penalty_scale=cfg.penalty_scale if penalty_scale is None else penalty_scale,
                   bonds=bonds, **cfg.beam(), **kwargs)

    def _setup(self, sim) -> None:
        model = sim.model
        b = sim.beams
        self.conn = b.conn
        self.radius = b.radius
        self.fibre = np.ascontiguousarray(model.fibre, dtype=np.int64)
        self.arc0, self.arc1 = model.arc_coordinates()
        self.m_el = 0.5 * b.element_masses() * sim.mass_scale
        #: half-element rotary inertia (µg·µm²), as in the solver's lumped inertia
        self.j_el = self.m_el * 0.5 * self.radius ** 2 * sim.rotary_scale
        r_min = float(self.radius.min())
        skin = self.skin if self.skin is not None else AUTO_SKIN_RANGE[0] * r_min
        self._skin_range = (AUTO_SKIN_RANGE[0] * r_min, AUTO_SKIN_RANGE[1] * r_min)
        self._last_build_step = -1
        self.nlist = NeighbourList(skin=skin, exclusion_factor=self.exclusion_factor,
                                   initial_capacity=max(1024, 4 * model.n_elements),
                                   cutoff=self._adhesion_reach())
        cap = 1024
        self.keys = np.zeros(cap, dtype=np.int64)
        self.springs = np.zeros((cap, 3))
        self.n_keys = 0
        self.bonds_i = np.zeros(0, dtype=np.int64)
        self.bonds_j = np.zeros(0, dtype=np.int64)
        self.bonds_s = np.zeros(0)
        self.bonds_t = np.zeros(0)
        self.bonds_rest = np.zeros(0)
        self.bonds_spring = np.zeros((0, 3))
        self.bonds_damage = np.zeros(0)
        self.bonds_ref = np.zeros((0, 3, 3))
        self.bonds_psi = np.zeros((0, 3))
        self.fric_keys = np.zeros(0, dtype=np.int64)
        self.fric_springs = np.zeros((0, 3))
        self._bond_keys: set[int] = set()
        self._intact = np.zeros(0, dtype=np.int64)
        self._broke = np.zeros(0, dtype=np.int8)
        self.bond_breaks = []
        self.bond_damage_work = 0.0
        self._bonded_at_start = False
        self._ready = True

    @property
    def ready(self) -> bool:
        """Whether the provider is set up (its first step has run, or a state was set)."""
        return self._ready

    def list_counters(self) -> dict[str, int]:
        """The neighbour list's work so far (performance only; the forces do not depend
        on it): ``contact_list_builds``, ``contact_list_partial_updates``; empty before
        the first step."""
        if not self._ready:
            return {}
        return {"contact_list_builds": int(self.nlist.n_builds),
                "contact_list_partial_updates": int(self.nlist.n_partial)}

    def kernel_inputs(self, n_pairs: int) -> tuple:
        """The force kernel's record for a step with ``n_pairs`` candidate pairs,
        ``(arrays, params, mode)`` as :func:`._forces.beam_contact_step` takes it:
        arrays named by :data:`._forces.KERNEL_ARRAYS` (this provider's element arrays,
        conn (E, 2), radius (E,) µm, fibre (E,), half element masses m_el (E,) µg; the
        history buffers keys (K,) / springs (K, 3) mN holding the previous step's
        :attr:`n_keys` entries and new_keys / new_springs for this step's; info (P, 8)
        and the kernel's scratch), grown first to hold ``n_pairs``; params a tuple of 9
        floats named by :data:`._forces.KERNEL_PARAMS`; mode (``MODES[self.mode]``). Valid until
        the next step of this provider (buffers may be replaced)."""
        self._buffers(n_pairs)
        fr = self.friction
        arrays = (self.conn, self.radius, self.fibre, self.m_el, self.keys, self.springs,
                  self.new_keys, self.new_springs, self.info, self._rows, self._cnod,
                  self._cdat, self._work)
        params = (float(PENALTY_BASE * self.penalty_scale), float(self.tangential_ratio),
                  float(self.damping_ratio), float(fr.fs), float(fr.fd), float(fr.dc),
                  float(self.work_of_adhesion), float(self._adhesion_reach()),
                  float(FRICTION_MOMENTS.index(self.friction_moments)))
        return arrays, params, MODES[self.mode]

    def commit_steps(self, swapped: bool, n_keys: int, last_relative: float,
                     worst: dict | None) -> None:
        """Take over the results of steps made with :meth:`kernel_inputs`' buffers
        outside :meth:`compute` (compiled blocks, :mod:`._block`): ``swapped`` — the
        current history is in the other buffer pair; ``n_keys`` its entries;
        ``last_relative`` the last step's largest relative penetration (the run stops
        beyond :attr:`max_penetration`); ``worst`` a new worst penetration record
        (keys of :attr:`worst_penetration`) or None."""
        if swapped:
            self.keys, self.new_keys = self.new_keys, self.keys
            self.springs, self.new_springs = self.new_springs, self.springs
        self.n_keys = self.n_active = int(n_keys)
        if worst is not None:
            self.max_penetration_seen = float(worst["relative"])
            self.worst_penetration = worst
        self._pen_alarm = float(last_relative) if last_relative > self.max_penetration \
            else 0.0

    def _adhesion_reach(self) -> float:
        """Gap (µm) up to which pairs interact: the adhesion range, 0 without adhesion."""
        return self.adhesion_range if self.work_of_adhesion > 0.0 else 0.0

    def _buffers(self, n: int) -> None:
        """Room for ``n`` candidate pairs in every per-step buffer (the history arrays
        ``keys``/``new_keys`` swap roles each step, so both are checked)."""
        cap = max(1024, 2 * n)
        if self.info.shape[0] < n:
            self.info = np.zeros((cap, 8))
            self._rows = np.zeros(cap, dtype=np.int64)
            self._cnod = np.zeros((cap, 4), dtype=np.int64)
            self._cdat = np.zeros((cap, 5))
            self._work = np.zeros((cap, WORK_COLUMNS))
        if self.new_keys.shape[0] < n:
            self.new_keys = np.zeros(cap, dtype=np.int64)
            self.new_springs = np.zeros((cap, 3))

    def compute(self, sim) -> tuple[float, float, float, float]:
        """Add contact forces into ``sim.state.f_con``; return (stored, friction work,
        normal-damping work, bond damage work) nJ, the works over this step."""
        if not self._ready:
            self._setup(sim)
        s = sim.state
        active = s.es["active"]
        builds = self.nlist.n_builds
        pairs, _ = self.nlist.update(s.x, self.conn, self.radius, active, self.fibre,
                                     self.arc0, self.arc1)
        n_pairs = pairs.shape[0]
        if self.nlist.n_builds > builds:  # a full rebuild (not a partial update)
            if self.skin is None and self._last_build_step >= 0:
                self._adapt_skin(s.step - self._last_build_step, int(np.count_nonzero(active)),
                                 n_pairs)
            self._last_build_step = s.step
        nl = self.nlist
        n_act, stored, dissip, damp, rel, k_rel, adh = beam_contact_step(
            s.x, s.v, s.w, active, sim.dt, sim.n_threads or numba.get_num_threads(), s.f_con,
            self.kernel_inputs(n_pairs), self.n_keys, 0, pairs, n_pairs, nl.gaps,
            nl.min_stretch, nl.gap_correction, nl.max_displacement, nl.element_displacement2)
        # this step's history (sorted by key) becomes the next step's
        self.keys, self.new_keys = self.new_keys, self.keys
        self.springs, self.new_springs = self.new_springs, self.springs
        self.n_keys = n_act
        self.n_active = n_act
        self.adhesion_energy = adh
        bond_work = 0.0
        if self.mode == "bonded":
            st_b, fr_b, bond_work = self._bond_step(sim, pairs, n_pairs, n_act)
            stored += st_b
            dissip += fr_b
        if rel > self.max_penetration_seen:
            self.max_penetration_seen = rel
            self.worst_penetration = {"time_us": s.t, "step": s.step,
                                      "i": int(self.info[k_rel, 0]),
                                      "j": int(self.info[k_rel, 1]), "relative": rel,
                                      "normal_force_mN": float(self.info[k_rel, 5])}
        if rel > self.max_penetration:
            self._pen_alarm = rel
        else:
            self._pen_alarm = 0.0
        return stored, dissip, damp, bond_work

    # ------------------------------------------------------------------ bonds
    def _bond_step(self, sim, pairs, n_pairs: int, n_act: int) -> tuple[float, float, float]:
        """Bonded mode, after the contact kernel: form the bonds of the bonding rule,
        add the bond forces and the friction of the contacts no intact bond holds.
        Returns (stored, friction work, bond damage work) nJ of this step."""
        s = sim.state
        law = self.bond_law
        k_scale = PENALTY_BASE * self.penalty_scale
        if not self._bonded_at_start:
            self._bonded_at_start = True
            if law.bond_gap > 0.0:
                self._add_bonds_within_gap(sim, pairs, n_pairs)
            self._add_bonds(s.R, n_act, sim.dt)
        elif law.bonding == "contact":
            self._add_bonds(s.R, n_act, sim.dt)
        nb = self.bonds_i.shape[0]
        if self._broke.shape[0] != nb:
            self._broke = np.zeros(nb, dtype=np.int8)
        if self.bonds_psi.shape[0] != nb:
            self.bonds_psi = np.zeros((nb, 3))
        stored, work = bond_forces(
            s.x, s.v, s.w, s.R, self.conn, self.radius, s.es["active"], self.m_el, self.j_el,
            self.bonds_i, self.bonds_j, self.bonds_s, self.bonds_t, self.bonds_rest,
            self.bonds_spring, self.bonds_ref, self.bonds_psi, self.bonds_damage, nb, sim.dt,
            k_scale, self.tangential_ratio, PENALTY_BASE * law.moment_stiffness, law.law(),
            law.breakable, self._broke, s.f_con)
        self.bond_damage_work += work
        if law.breakable and self._broke.any():
            self._record_bond_breaks(sim)
        # friction of the contacts that no intact bond holds (after a break; contacts
        # made after the bonding under the "initial" rule)
        fr = self.friction
        cap = max(1, n_act)
        new_keys = np.zeros(cap, dtype=np.int64)
        new_spr = np.zeros((cap, 3))
        n_new, st_f, dis_f = unbonded_friction(
            s.x, s.v, s.w, self.conn, self.radius, self.fibre, self.m_el, self.info, n_act,
            self._intact, self._intact.shape[0], self.fric_keys, self.fric_springs,
            self.fric_keys.shape[0], new_keys, new_spr, sim.dt, k_scale,
            self.tangential_ratio, self.damping_ratio, self.work_of_adhesion > 0.0, fr.fs,
            fr.fd, fr.dc, FRICTION_MOMENTS.index(self.friction_moments), s.f_con)
        o = np.argsort(new_keys[:n_new], kind="stable")
        self.fric_keys = new_keys[:n_new][o]
        self.fric_springs = new_spr[:n_new][o]
        return stored + st_f, dis_f, work

    def _record_bond_breaks(self, sim) -> None:
        """Junction break events of this step; the broken pairs and the pairs next to
        them are never bonded again."""
        s = sim.state
        E = self.conn.shape[0]
        law = self.bond_law
        for k in np.nonzero(self._broke)[0]:
            i, j = int(self.bonds_i[k]), int(self.bonds_j[k])
            a, b = self.conn[i]
            c, d = self.conn[j]
            sb, tb = float(self.bonds_s[k]), float(self.bonds_t[k])
            p = 0.5 * (((1 - sb) * s.x[a] + sb * s.x[b]) + ((1 - tb) * s.x[c] + tb * s.x[d]))
            kn = PENALTY_BASE * self.penalty_scale * self.m_el[i] * self.m_el[j] / \
                ((self.m_el[i] + self.m_el[j]) * sim.dt ** 2)
            kt = self.tangential_ratio * kn
            sp = self.bonds_spring[k]
            dn = max(float(np.linalg.norm((1 - sb) * s.x[a] + sb * s.x[b] - (1 - tb) * s.x[c]
                                          - tb * s.x[d])) - float(self.bonds_rest[k]), 0.0)
            ds = float(np.linalg.norm(sp)) / kt
            en, es = kn * dn * dn, kt * ds * ds
            if law.moment_stiffness > 0.0:  # the rotational modes count as non-opening
                ji, jj = self.j_el[i], self.j_el[j]
                kr = PENALTY_BASE * law.moment_stiffness * ji * jj / ((ji + jj) * sim.dt ** 2)
                es += kr * float(self.bonds_psi[k] @ self.bonds_psi[k])
            self.bond_breaks.append({
                "time": s.t, "step": s.step, "fibre": int(self.fibre[i]), "element": i,
                "fibre_2": int(self.fibre[j]), "element_2": j,
                "x": float(p[0]), "y": float(p[1]), "z": float(p[2]),
                "mode_mixity": es / (en + es) if en + es > 0 else 0.0})
            if law.bonding == "contact":
                for di in (-1, 0, 1):
                    for dj in (-1, 0, 1):
                        ii, jj = i + di, j + dj
                        if 0 <= ii < E and 0 <= jj < E and self.fibre[ii] == self.fibre[i] \
                                and self.fibre[jj] == self.fibre[j]:
                            self._bond_keys.add(min(ii, jj) * E + max(ii, jj))
        self._update_intact()

    def _update_intact(self) -> None:
        E = self.conn.shape[0]
        keep = self.bonds_damage < 1.0
        self._intact = np.unique(self.bonds_i[keep] * E + self.bonds_j[keep])

    def bond_counts(self) -> dict[str, float]:
        """Bonds formed and broken so far, and the work their damage dissipated (nJ)."""
        if not self._ready:
            return {"n_bonds_formed": 0, "n_bonds_broken": 0, "bond_damage_work_nJ": 0.0}
        return {"n_bonds_formed": int(self.bonds_i.shape[0]),
                "n_bonds_broken": int(np.count_nonzero(self.bonds_damage >= 1.0)),
                "bond_damage_work_nJ": float(self.bond_damage_work)}

    def bond_stiffnesses(self, dt: float) -> dict[str, np.ndarray]:
        """Stiffnesses of the bonds at the time step ``dt`` (µs): normal ``kn`` and
        tangential ``kt`` (mN/µm), rotational ``kr`` (mN·µm/rad; 0 for pin joints),
        each (K,)."""
        if not self._ready:
            z = np.zeros(0)
            return {"kn": z, "kt": z, "kr": z}
        mi, mj = self.m_el[self.bonds_i], self.m_el[self.bonds_j]
        kn = PENALTY_BASE * self.penalty_scale * mi * mj / ((mi + mj) * dt * dt)
        ji, jj = self.j_el[self.bonds_i], self.j_el[self.bonds_j]
        kr = PENALTY_BASE * self.bond_law.moment_stiffness * ji * jj / ((ji + jj) * dt * dt)
        return {"kn": kn, "kt": self.tangential_ratio * kn, "kr": kr}

    def bond_moments(self, dt: float) -> np.ndarray:
        """(K, 3) moment each bond exerts on its second element (mN·µm, spatial; the
        first gets the opposite) at the last step: (1 − d) k_r ψ, 0 for broken bonds
        and pin joints."""
        if not self._ready or self.bonds_psi.shape[0] != self.bonds_i.shape[0]:
            return np.zeros((self.bonds_i.shape[0] if self._ready else 0, 3))
        keep = np.where(self.bonds_damage < 1.0, 1.0 - self.bonds_damage, 0.0)
        return (keep * self.bond_stiffnesses(dt)["kr"])[:, None] * self.bonds_psi

    def _adapt_skin(self, interval: int, n_active_el: int, n_pairs: int) -> None:
        """Next build's skin from the last rebuild interval (steps): grow it while the
        rebuilds cost more per step than the candidate pairs, shrink it when they cost
        less than half as much (a dead band against oscillation). Counts only, no
        timings, so a run is reproducible."""
        rebuild = REBUILD_COST_RATIO * n_active_el / max(interval, 1)
        nl = self.nlist
        lo, hi = self._skin_range
        if rebuild > n_pairs:
            nl.skin = min(hi, 1.25 * nl.skin)
        elif rebuild < 0.5 * n_pairs:
            nl.skin = max(lo, 0.8 * nl.skin)

    # ------------------------------------------------------------------ checkpoints
    _STATE = ("keys", "springs", "bonds_i", "bonds_j", "bonds_s", "bonds_t", "bonds_rest",
              "bonds_spring")
    #: bond state added with breakable bonds (absent from older checkpoints)
    _BOND_STATE = ("bonds_damage", "fric_keys", "fric_springs", "bonds_ref")

    def get_state(self) -> tuple[dict, dict]:
        """(arrays, scalars) that restore this provider exactly (history springs, bonds
        and the neighbour list)."""
        if not self._ready:
            return {}, {"ready": False}
        arr = {k: getattr(self, k) for k in self._STATE + self._BOND_STATE}
        nl_arr, nl_sc = self.nlist.get_state()
        arr.update({f"nl_{k}": v for k, v in nl_arr.items()})
        sc = {"ready": True, "n_keys": self.n_keys, "n_active": self.n_active,
              "max_penetration_seen": self.max_penetration_seen,
              "last_build_step": self._last_build_step,
              "bond_breaks": list(self.bond_breaks), "bond_damage_work": self.bond_damage_work,
              "bonded_at_start": self._bonded_at_start,
              "bond_keys": sorted(self._bond_keys)}
        sc.update({f"nl_{k}": v for k, v in nl_sc.items()})
        return arr, sc

    def set_state(self, sim, arr: dict, sc: dict) -> None:
        if not sc.get("ready"):
            return
        self._setup(sim)
        for k in self._STATE:
            setattr(self, k, np.array(arr[k]))
        self.bonds_damage = np.array(arr.get("bonds_damage", np.zeros(self.bonds_i.shape[0])),
                                     dtype=np.float64)
        self.fric_keys = np.array(arr.get("fric_keys", np.zeros(0)), dtype=np.int64)
        self.fric_springs = np.array(arr.get("fric_springs", np.zeros((0, 3))),
                                     dtype=np.float64).reshape(-1, 3)
        # reference rotations of the moments (absent before moment transfer: those
        # checkpoints were pin joints, the reference is then unused)
        nb = self.bonds_i.shape[0]
        self.bonds_ref = np.array(arr.get("bonds_ref", np.tile(np.eye(3), (nb, 1, 1))),
                                  dtype=np.float64).reshape(nb, 3, 3)
        self.bonds_psi = np.zeros((nb, 3))
        self._bond_keys = {int(i) * self.conn.shape[0] + int(j)
                           for i, j in zip(self.bonds_i, self.bonds_j, strict=True)}
        self._bond_keys.update(int(k) for k in sc.get("bond_keys", ()))
        self.bond_breaks = [dict(b) for b in sc.get("bond_breaks", ())]
        self.bond_damage_work = float(sc.get("bond_damage_work", 0.0))
        # a checkpoint of the earlier format was taken after the first step
        self._bonded_at_start = bool(sc.get("bonded_at_start", self.bonds_i.size > 0))
        self._update_intact()
        self.n_keys = int(sc["n_keys"])
        self.n_active = int(sc["n_active"])
        self.max_penetration_seen = float(sc["max_penetration_seen"])
        nl = self.nlist
        nl.set_state({k[3:]: v for k, v in arr.items() if k.startswith("nl_")},
                     {k[3:]: v for k, v in sc.items() if k.startswith("nl_")},
                     self.conn, self.radius)
        self._last_build_step = int(sc.get("last_build_step", -1))
        self._buffers(max(nl.n_pairs, 1))

    def _add_bonds(self, R, n_act: int, dt: float) -> None:
        """Bond the contacts of this step that were never bonded (nor excluded); R
        (N, 3, 3) the nodal rotations (the reference of the bonds' moments)."""
        info = self.info[:n_act]
        E = self.conn.shape[0]
        once = self.bond_law.breakable
        new = []
        for row in info:
            if row[4] > 0.0:  # held by adhesion only, not touching
                continue
            i, j = int(row[0]), int(row[1])
            key = i * E + j
            if key not in self._bond_keys:
                self._bond_keys.add(key)
                # breakable bonds: a crossing is bonded once; its contact point moving
                # on to the next element pair (sliding) is not welded again
                if once and any(k2 in self._bond_keys for k2 in self._neighbour_keys(i, j)):
                    continue
                new.append((i, j, row[2], row[3], self.radius[i] + self.radius[j] + row[4]))
        self._append_bonds(new, R, dt)

    def _add_bonds_within_gap(self, sim, pairs, n_pairs: int) -> None:
        """Bond every crossing whose surfaces are within ``bond_gap`` (µm) at the first
        step: the element pair of each crossing closest to the other fibre (a local
        minimum of the distance over the neighbouring element pairs)."""
        s = sim.state
        gap = self.bond_law.bond_gap
        E = self.conn.shape[0]
        nl = NeighbourList(skin=gap, exclusion_factor=self.exclusion_factor,
                           initial_capacity=max(1024, 4 * E))
        cand, _ = nl.update(s.x, self.conn, self.radius, s.es["active"], self.fibre,
                            self.arc0, self.arc1)
        rows = pairs_within_gap(s.x, self.conn, self.radius, cand, cand.shape[0], gap)
        ij = cand[rows[:, 0].astype(np.int64)] if rows.size else np.zeros((0, 2), np.int64)
        dist = {int(i) * E + int(j): float(r[3]) for (i, j), r in zip(ij, rows, strict=True)}
        new = []
        for (i, j), r in zip(ij, rows, strict=True):
            i, j = int(i), int(j)
            key = i * E + j
            mine = (r[3], key)
            best = all(mine <= (dist[k2], k2) for k2 in self._neighbour_keys(i, j)
                       if k2 in dist)
            if best and key not in self._bond_keys:
                self._bond_keys.add(key)
                new.append((i, j, r[1], r[2], r[3]))
        self._append_bonds(new, s.R, sim.dt)

    def _neighbour_keys(self, i: int, j: int) -> list[int]:
        """Keys of the element pairs next to (i, j) (±1 along either fibre)."""
        E = self.conn.shape[0]
        out = []
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                ii, jj = i + di, j + dj
                if (di or dj) and 0 <= ii < E and 0 <= jj < E and ii != jj and \
                        self.fibre[ii] == self.fibre[i] and self.fibre[jj] == self.fibre[j]:
                    out.append(min(ii, jj) * E + max(ii, jj))
        return out

    def _append_bonds(self, new: list, R, dt: float) -> None:
        if not new:
            return
        arr = np.array(new)
        bi = arr[:, 0].astype(np.int64)
        bj = arr[:, 1].astype(np.int64)
        mi, mj = self.m_el[bi], self.m_el[bj]
        kn = PENALTY_BASE * self.penalty_scale * mi * mj / ((mi + mj) * dt * dt)
        ji, jj = self.j_el[bi], self.j_el[bj]
        kr = PENALTY_BASE * self.bond_law.moment_stiffness * ji * jj / ((ji + jj) * dt * dt)
        self.bond_law.check_stiffness(kn, self.tangential_ratio * kn, kr)
        ref = np.zeros((len(new), 3, 3))
        bond_reference(R, self.conn, bi, bj, np.ascontiguousarray(arr[:, 2]),
                       np.ascontiguousarray(arr[:, 3]), ref)
        self.bonds_ref = np.concatenate([self.bonds_ref, ref])
        self.bonds_i = np.concatenate([self.bonds_i, bi])
        self.bonds_j = np.concatenate([self.bonds_j, bj])
        self.bonds_s = np.concatenate([self.bonds_s, arr[:, 2]])
        self.bonds_t = np.concatenate([self.bonds_t, arr[:, 3]])
        self.bonds_rest = np.concatenate([self.bonds_rest, arr[:, 4]])
        self.bonds_spring = np.concatenate([self.bonds_spring, np.zeros((len(new), 3))])
        self.bonds_damage = np.concatenate([self.bonds_damage, np.zeros(len(new))])
        self._update_intact()

    # ------------------------------------------------------------------ reporting
    def contacts(self) -> dict[str, np.ndarray]:
        """Active contacts of the last step: element pair, parameters, gap (µm),
        normal and tangential force (mN), friction coefficient. With adhesion, a pair
        within the adhesion range is a contact too (gap > 0, fn < 0: the attraction)
        and fn is the net normal force (< 0 where the attraction exceeds the penalty)."""
        n = self.n_active
        info = self.info[:n] if n else np.zeros((0, 8))
        return {"i": info[:, 0].astype(np.int64), "j": info[:, 1].astype(np.int64),
                "s": info[:, 2], "t": info[:, 3], "gap": info[:, 4], "fn": info[:, 5],
                "ft": info[:, 6], "mu": info[:, 7]}

    def fibre_contacts(self) -> np.ndarray:
        """(K, 2) fibre pairs of the active contacts (one row per element pair)."""
        c = self.contacts()
        fi = self.fibre[c["i"]]
        fj = self.fibre[c["j"]]
        return np.stack([np.minimum(fi, fj), np.maximum(fi, fj)], axis=1)

    def check(self, sim) -> str | None:
        """A message if the penetration limit was exceeded (the solver stops)."""
        if getattr(self, "_pen_alarm", 0.0) > 0.0:
            c = self.contacts()
            rr = self.radius[c["i"]] + self.radius[c["j"]]
            k = int(np.argmax(-c["gap"] / rr))
            return (f"contact penetration {-c['gap'][k]:.3g} µm = {self._pen_alarm:.0%} of "
                    f"r_i + r_j between elements {c['i'][k]} (fibre {self.fibre[c['i'][k]]}) "
                    f"and {c['j'][k]} (fibre {self.fibre[c['j'][k]]}), normal force "
                    f"{c['fn'][k]:.3g} mN")
        return None

    def diagnose(self, sim) -> dict | None:
        msg = self.check(sim)
        if msg is None and self.n_active:
            c = self.contacts()
            k = int(np.argmax(c["fn"]))
            return {"what": f"largest contact force {c['fn'][k]:.3g} mN between elements "
                            f"{c['i'][k]} and {c['j'][k]}", "i": int(c["i"][k]),
                    "j": int(c["j"][k])}
        return None if msg is None else {"what": msg}


class RigidPlane:
    """A rigid plane (e.g. the deposition substrate) that fibres cannot cross.

    ``point`` on the plane, ``normal`` towards the free side (µm). Node-to-plane
    penalty ``k = 0.5·penalty_scale·m_node/dt²``; the node's contact radius is the
    largest radius of its fibre elements. ``friction=None`` makes it frictionless.
    ``tangential_ratio`` and ``damping_ratio`` as for :class:`BeamContact` (the dashpot
    ``c = 2ξ√(k m_node)``).
    """

    def __init__(self, point=(0.0, 0.0, 0.0), normal=(0.0, 1.0, 0.0),
                 friction: Friction | None = None, penalty_scale: float = 1.0,
                 tangential_ratio: float = DEFAULT_TANGENTIAL_RATIO,
                 damping_ratio: float = DEFAULT_DAMPING_RATIO) -> None:
        self.point = np.asarray(point, dtype=np.float64)
        n = np.asarray(normal, dtype=np.float64)
        nn = float(np.linalg.norm(n))
        if self.point.shape != (3,) or n.shape != (3,) or not np.isfinite(nn) or nn == 0:
            raise ValueError(f"plane: point {point!r} and non-zero normal {normal!r} must be 3-vectors")
        self.normal = n / nn
        self.friction = friction
        self.penalty_scale = _field("penalty_scale", penalty_scale, "plane.penalty_scale")
        self.tangential_ratio = _field("plane_tangential_ratio", tangential_ratio,
                                       "plane.tangential_ratio")
        self.damping_ratio = _field("plane_damping_ratio", damping_ratio, "plane.damping_ratio")
        self._ready = False
        self.n_active = 0

    @property
    def ready(self) -> bool:
        """Whether the plane is set up (its first step has run, or a state was set)."""
        return self._ready

    def get_state(self) -> tuple[dict, dict]:
        if not self._ready:
            return {}, {"ready": False}
        return {"spring": self.spring}, {"ready": True, "n_active": self.n_active}

    def set_state(self, sim, arr: dict, sc: dict) -> None:
        if sc.get("ready"):
            self._ready = False
            self._init(sim)
            self.spring = np.array(arr["spring"])
            self.n_active = int(sc["n_active"])

    def _init(self, sim) -> None:
        self.node_radius = node_contact_radius(sim.model)
        self.spring = np.zeros((sim.model.n_nodes, 3))
        self._ready = True

    def compute(self, sim) -> tuple[float, float, float]:
        """Add the plane's forces; return (stored, friction work, damping work) nJ."""
        s = sim.state
        if not self._ready:
            self._init(sim)
        rec = self.kernel_inputs()
        stored, dissip, damp = plane_step(s.x, s.v, sim.m, sim.dt, s.f_con, *rec)
        self.n_active = int(rec[2][PCI_N_ACTIVE])
        return stored, dissip, damp

    def kernel_inputs(self) -> tuple:
        """The plane's record for :func:`._forces.plane_step` (called by :meth:`compute`
        and inside compiled blocks): ``(arrays, pcs, pci)`` with arrays = (node contact
        radius (N,) µm, point (3,) µm, unit normal (3,), tangential springs (N, 3) mN,
        updated in place), ``pcs`` float64 = (penalty factor, k_t/k_n, ξ, fs, fd, dc µm),
        ``pci`` int64 = (frictional, active nodes: written by the kernel)."""
        fr = self.friction
        fs, fd, dc = (fr.fs, fr.fd, fr.dc) if fr is not None else (0.0, 0.0, 0.0)
        pcs = np.array([PENALTY_BASE * self.penalty_scale, self.tangential_ratio,
                        self.damping_ratio, fs, fd, dc])
        pci = np.array([int(fr is not None), self.n_active], dtype=np.int64)
        return (self.node_radius, self.point, self.normal, self.spring), pcs, pci


class RigidSphere:
    """A rigid sphere (an indenter, a particle) moving with a prescribed velocity,
    in frictional or frictionless contact with the fibre nodes.

    ``centre`` (µm) at t = 0, ``radius`` (µm), ``velocity`` (µm/µs, constant). The force
    the fibres exert on the sphere is ``self.force`` (mN) after every step; its history
    is kept in ``self.history`` as (t, fx, fy, fz) rows. Penalty
    ``k = 0.5·penalty_scale·m_node/dt²`` as for :class:`RigidPlane`. The work the moving
    sphere does on the fibres (``work_in``, nJ) is subtracted from the stored energy this
    provider reports, so the solver's energy balance stays closed. ``tangential_ratio``
    and ``damping_ratio`` as for :class:`RigidPlane`.
    """

    def __init__(self, centre, radius: float, velocity=(0.0, 0.0, 0.0),
                 friction: Friction | None = None, penalty_scale: float = 1.0,
                 tangential_ratio: float = DEFAULT_TANGENTIAL_RATIO,
                 damping_ratio: float = DEFAULT_DAMPING_RATIO) -> None:
        self.centre0 = np.asarray(centre, dtype=np.float64)
        self.velocity = np.asarray(velocity, dtype=np.float64)
        if self.centre0.shape != (3,) or self.velocity.shape != (3,) or \
                not (np.all(np.isfinite(self.centre0)) and np.all(np.isfinite(self.velocity))):
            raise ValueError(f"sphere: centre {centre!r} and velocity {velocity!r} must be "
                             "finite 3-vectors")
        self.radius = _check("sphere.radius", radius, 0.0, lo_open=True)
        self.friction = friction
        self.penalty_scale = _field("penalty_scale", penalty_scale, "sphere.penalty_scale")
        self.tangential_ratio = _field("plane_tangential_ratio", tangential_ratio,
                                       "sphere.tangential_ratio")
        self.damping_ratio = _field("plane_damping_ratio", damping_ratio,
                                    "sphere.damping_ratio")
        self._ready = False
        self.n_active = 0
        self.force = np.zeros(3)
        self.work_in = 0.0
        self.history: list[tuple[float, float, float, float]] = []

    def centre(self, t: float) -> np.ndarray:
        return self.centre0 + t * self.velocity

    def compute(self, sim) -> tuple[float, float, float]:
        """Add the sphere's forces; return (stored − work in, friction work, damping
        work) nJ."""
        s = sim.state
        if not self._ready:
            self.node_radius = node_contact_radius(sim.model)
            self.spring = np.zeros((sim.model.n_nodes, 3))
            self._ready = True
        fr = self.friction
        fs, fd, dc = (fr.fs, fr.fd, fr.dc) if fr is not None else (0.0, 0.0, 0.0)
        nc, stored, dissip, damp, _ = sphere_contact_forces(
            s.x, s.v, self.node_radius, sim.m, self.centre(s.t), self.velocity, self.radius,
            sim.dt, PENALTY_BASE * self.penalty_scale, self.tangential_ratio,
            self.damping_ratio, fs, fd, dc, fr is not None, self.spring, s.f_con, self.force)
        self.n_active = nc
        # work the moving sphere does on the fibres, −f_body·v per unit time: it enters
        # the energy balance as (negative) stored energy of this provider
        self.work_in += -sim.dt * float(self.force @ self.velocity)
        if s.step % sim.history_every == 0:
            fx, fy, fz = (float(c) for c in self.force)
            self.history.append((float(s.t), fx, fy, fz))
        return stored - self.work_in, dissip, damp
