"""Sequential deposition at linear cost: integrate only what can move.

The paper's procedure (seed paper §2: one fibre after another, its ends pulled down to
the lowest plane, contact and friction active, the network damped to rest) is kept;
what changes is which part of the network is stepped. The state of the whole network
(x, R, v, w, element state ``es``, substrate and contact friction histories) lives in
one global store (:class:`_Store`). Each stage builds a sub-model of (the description
is of the default, ``deposition.wake = "contact"``; with ``"holding"``, the first
version, the window is the whole x–z column of mat within ``reach``, a sleeping collar
node wakes when the force *holding* it changes by more than ``wake_force`` and wakes
that column within reach/2, and the last stage settles what is awake — see "Why"
below and docs/performance.md)

* the *active* nodes: the falling fibre(s); the nodes of deposited fibres they can
  reach (:meth:`ActiveSetDeposition.window`: within ``reach`` µm of a falling node in
  3D, and at every depth within ``reach`` (x–z) of a falling fibre's ends, which are
  pulled down through the mat); nodes still moving after earlier stages (awake: a
  mean speed over the last ``sleep_window`` of the settling above ``sleep_speed``);
  and nodes woken during the stage, and
* a *collar* of sleeping nodes held fixed (all 6 DOF): the fibre neighbours of active
  nodes (so every active node has all its elements) and the elements that an active
  element could touch (midpoints within one element length + both diameters (+ the
  adhesion range) + a margin, in 3D) — present as contact obstacles,

with the global reference geometry of those fibres (pieces of fibres become fibres of
the sub-model), the global time step, masses and damping, the substrate plane, the
collector pull on released fibres (a force provider here, so one per sub-model instead
of one load per fibre) and the fibre-end constraints. Its state is copied in from the
store, it is run, and the active part is copied back. Sleeping nodes do not move at
all, so they cannot drift. The active set grows during a stage (the sub-model is
rebuilt from the store, so a woken node starts from its true state, friction history
included) when

* the *contact* force on a sleeping collar node changes by more than ``wake_force``
  (mN) and by more than ``wake_relative`` times its value at the start of the run —
  something new touches it: it wakes with what lies within reach/2 of it in 3D;
* an active node whose fibre neighbour sleeps has moved ``WAKE_MOVE`` (0.1 µm): the
  neighbour wakes, with what lies within reach/2 of it (the active part of a fibre
  grows along it only as far as the motion goes);
* a falling node has moved half the collar margin (x–z; in 3D away from the ends):
  a new window around the falling nodes joins the active set.

The sub-model is also rebuilt when an active node has moved far enough that the
collar may no longer cover what it can touch (a Verlet-skin test). The last stage
settles the whole network (the paper's final rest; one phase of the whole model,
linear cost).

Why (issue 14, measured on 30 fibres in the 100 µm cell, docs/performance.md): the
first version woke a sleeping node on any change of its *holding* force, and the
elements tying it to an active neighbour change that force with any motion of the
neighbour (10⁻⁵ mN is 0.05 nm of bending), so the active part spread along every
fibre it touched and over the whole mat (30 fibres: 1 380 of 1 438 nodes within 20
stages); and the window was the whole x–z column of mat under the falling fibre. The
other cause: a stage ends at ``settle_time`` with the mat still moving (median node
speed 0.25–0.4 m/s at the end of a stage, 30 fibres), so few nodes fell below a speed limit. Most
of that is ringing about a fixed place (over the last 0.2 µs the median node moves
0.015–0.02 D, a fifth of speed × time), so the sleep test takes the mean speed over
the last ``sleep_window`` of the settling; and with the ends held (the paper's
boundary condition, ``end_slide = False``) whole fibres no longer creep sideways.

Setup cost per stage: the candidate nodes come from a uniform x–z grid of the released
fibres' nodes at their last binning (:mod:`._xz_grid`; rebinned at every stage and once
a node has moved ``GRID_REFRESH`` µm) queried with the radius grown by the largest
horizontal displacement since, with the compiled exact test of :mod:`._near`; the
waiting fibres (held at their initial heights, obstacles as in the full integration)
enter the collar only when they are low enough to be reached. So the queries of a
build cost O(active + candidates) (a few sums of a build still run over all nodes,
elements and stored contacts, and each stage rebins the released nodes). The settling criterion is the full
network's: kinetic energy of the sub-model (the sleeping rest has none) against the
strain energy of the sub-model plus the stored strain energy of everything else.

Units: µm, µs, µg, mN, nJ.
"""

from __future__ import annotations

import contextlib
import hashlib
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..bc import NodalMotion, parse_dofs
from ..io.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from ..materials import ElastoPlastic
from ..model import Model
from ..network.types import Network
from ..nodal_forces import ConstantForces
from ..solver import MassOptions, Simulation
from ._near import within
from ._xz_grid import XZGrid
from .deposit import (
    DepositionOptions,
    DepositionResult,
    _EndRamp,
    at_rest,
    block_pushed_ends,
    contact_providers,
    end_held_dofs,
    finish_ramps,
    prelower_shift,
    pushed_end_watch,
)
from .forecast import Forecast

#: the settling criterion is evaluated on steps that are multiples of this (as in the
#: full integration); wake and skin tests on multiples of WAKE_CHECK
REST_CHECK = 100
WAKE_CHECK = 20
#: clearance (µm) of the collar beyond the contact distance; the sub-model is rebuilt
#: when an active node has moved half of it (falling nodes: horizontally)
MARGIN = 1.0
#: the x–z grid of :meth:`ActiveSetDeposition.nodes_near` (cells of GRID_CELL µm) is
#: rebinned at the current positions once a node has moved GRID_REFRESH µm from where
#: it was binned
GRID_REFRESH = 1.0
GRID_CELL = 2.5
#: sleeping-node gaps of up to this many nodes inside a fibre are filled (one piece)
GAP_FILL = 2
#: an active node whose fibre neighbour sleeps wakes that neighbour (and what lies
#: within reach/2 of it) once it has moved this far, µm (0.17 D at the default 0.6 µm)
WAKE_MOVE = 0.1
#: the window of a falling fibre as a 3D ball plus the columns under its ends (True)
#: or as the whole x–z column of mat under it (False, the first version's); measured
#: against the full integration in docs/performance.md
WINDOW_3D = True
#: the deposition bar once :class:`.forecast.Forecast` has its fit: tqdm's
#: ``{remaining}`` gives way to the forecast in the postfix
BAR_FORMAT = "{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}, {rate_fmt}{postfix}]"
#: a fibre whose sleeping part is dragged along wakes whole (True) or by reach/2 (False)
WAKE_WHOLE_FIBRE = True


class _Pull(ConstantForces):
    """Constant downward nodal forces (the collector's attraction, mN) as a force
    provider: one object for all released fibres of a sub-model (instead of one load
    per fibre). It reports the work it has done, Σ f_y·(y − y_start) (nJ), as stored
    energy, so that the solver's runaway guard counts it as energy put in (as it counts
    the external work of a load); the sub-simulations' energy balances are not used.
    A :class:`~fibredyn.nodal_forces.ConstantForces`, so it runs in compiled blocks."""

    def __init__(self, nodes: np.ndarray, fy: np.ndarray) -> None:
        super().__init__(nodes, 1, fy)


class _Store:
    """The global state of the network between stages (arrays over all N nodes and E
    elements; contact history as sorted global pair keys ``i·E + j`` with springs)."""

    ARRAYS = ("x", "v", "R", "w", "plane_spring", "keys", "springs", "awake", "released",
              "done")

    def __init__(self, sim: Simulation, n_fibres: int) -> None:
        s = sim.state
        self.x, self.v, self.R, self.w = s.x.copy(), s.v.copy(), s.R.copy(), s.w.copy()
        self.es = {k: a.copy() for k, a in s.es.items()}
        n = s.x.shape[0]
        self.plane_spring = np.zeros((n, 3))
        self.keys = np.zeros(0, dtype=np.int64)
        self.springs = np.zeros((0, 3))
        self.awake = np.zeros(0, dtype=np.int64)         # sorted node ids
        self.released = np.zeros(n_fibres, dtype=np.bool_)  # deposited or falling
        self.done = np.zeros(n_fibres, dtype=np.bool_)      # deposited
        self.t = 0.0
        self.step = 0

    def arrays(self) -> dict[str, np.ndarray]:
        out = {k: getattr(self, k) for k in self.ARRAYS}
        out.update({f"es_{k}": a for k, a in self.es.items()})
        return out

    def load(self, arr: dict[str, np.ndarray]) -> None:
        for k in self.ARRAYS:
            cur = getattr(self, k)
            a = arr[k]
            if k not in ("keys", "springs", "awake") and a.shape != cur.shape:
                raise CheckpointError(f"deposition checkpoint: array {k!r} has shape "
                                      f"{a.shape}, this model needs {cur.shape}")
            setattr(self, k, np.array(a, dtype=cur.dtype))
        for k in self.es:
            self.es[k] = np.array(arr[f"es_{k}"], dtype=self.es[k].dtype)


#: deposition options added after checkpoints were written (dotted: a field of a
#: nested record), with the value that computes what the version before them computed:
#: left out of the fingerprint at that value, so that a checkpoint of the earlier
#: version still resumes when that value is asked for (the friction moments' default
#: changed with them, so an earlier checkpoint resumes with ``friction_moments="full"``)
_NEUTRAL_LATER_OPTIONS = {"wake_relative": 0.0, "contact.friction_moments": "full"}


def _fingerprint(network: Network, materials: list[ElastoPlastic], opt: DepositionOptions,
                 y_sub: float) -> str:
    """sha256 of what a deposition checkpoint belongs to: the network's arrays, the
    materials, the options (those of :data:`_NEUTRAL_LATER_OPTIONS` at their neutral
    value left out) and the substrate height."""
    h = hashlib.sha256()
    for a in (network.points, network.fibre_ptr, network.diameter, network.material,
              network.cell):
        h.update(np.ascontiguousarray(a).tobytes())
    text = repr((materials, opt, y_sub))
    for path, neutral in _NEUTRAL_LATER_OPTIONS.items():
        value: object = opt
        for part in path.split("."):
            value = getattr(value, part)
        if value == neutral:
            name = path.rsplit(".", 1)[-1]
            text = text.replace(f", {name}={neutral!r}", "", 1)
    h.update(text.encode())
    return h.hexdigest()


class ActiveSetDeposition:
    """One sequential deposition of ``network`` with the active set (see module doc)."""

    def __init__(self, network: Network, materials: list[ElastoPlastic],
                 opt: DepositionOptions, y_substrate: float | None) -> None:
        self.network, self.materials, self.opt = network, materials, opt
        model = Model.from_network(network, materials)
        self.model = model
        F = model.n_fibres
        self.F = F
        self.fn = model.fibre_nodes
        self.fe = model.fibre_elems
        self.radius_f = model.radius[self.fe[:-1]].copy()
        self.node_fibre = np.repeat(np.arange(F), np.diff(self.fn))
        self.ends = model.fibre_end_nodes()
        self.y_sub = float(np.min(network.points[:, 1] - self.radius_f[self.node_fibre])) \
            if y_substrate is None else float(y_substrate)
        self.order = np.argsort([network.fibre_points(f)[:, 1].mean() for f in range(F)],
                                kind="stable")
        L = model.lengths()
        self.le_f = L[self.fe[:-1]].copy()
        self.L_max = float(L.max())
        self.r_max = float(model.radius.max())
        # the full model once, for the global time step and the initial state
        self.integrator = opt.integrator()
        full = Simulation(model, self.integrator, failure=False,
                          mass=MassOptions(target_dt=opt.target_dt))
        self.dt = full.dt
        self.store = _Store(full, F)
        del full
        #: wake rule: the contact force (True) or the holding force (the first version)
        self.contact_wake = opt.wake == "contact"
        self.side = {int(e): end_held_dofs(network, int(e), opt.end_slide)
                     for e in self.ends.ravel()}
        self.is_end = np.zeros(model.n_nodes, dtype=np.bool_)
        self.is_end[self.ends.ravel()] = True
        self.xz0 = network.points[:, [0, 2]].copy()
        # the grid holds the nodes of released fibres (none yet; rebinned at every
        # stage): the waiting fibres above are found by _waiting_near
        self.grid0 = XZGrid(np.zeros((0, 2)), GRID_CELL)
        self.dmax = 0.0           # largest horizontal displacement since the binning, µm
        self.rr_dep = 0.0         # largest radius of the deposited fibres, µm
        self.max_pen = 0.0
        self.ramps: dict[tuple[int, int], tuple[int, _EndRamp]] = {}
        self.blocked: list[dict] = []
        self.stages: list[dict] = []
        self.n_builds = 0
        self.n_wakes = 0
        self.last_active = np.zeros(0, dtype=np.int64)  # nodes integrated in the last stage
        #: the last sub-model run's energy sums (nJ), and the final settle's diagnosis
        #: when it ended at its cap instead of at rest (:meth:`_rest_diagnosis`)
        self.last_energy: dict[str, float] = {}
        self.not_at_rest: dict | None = None
        self.trace: list[dict] = []   # per-stage diagnostics (bench/bench_deposition.py)
        self._trace: dict = {}
        # horizontal motion of a falling node that the collar still covers, µm
        self._fall_skin = max(0.5 * MARGIN,
                              0.5 * (opt.reach - self.L_max - 4.0 * self.r_max - MARGIN))
        self.fingerprint = _fingerprint(network, materials, opt, self.y_sub)
        # two elements can touch when their midpoints are closer than half of each
        # length plus the contact distance (both radii, plus the adhesion range when it
        # attracts); the collar takes both diameters (a margin kept: a collar of the
        # radii alone moved the 30-fibre deposition by up to 0.26 D, round-off then
        # 0.14 D, and saved 12 %); MARGIN is what an active node may move before the rebuild
        c = opt.contact
        rng = c.adhesion_range if c.work_of_adhesion_J_per_m2 > 0 else 0.0
        self._collar_reach = self.L_max + 4.0 * self.r_max + rng + MARGIN

    # ------------------------------------------------------------------ geometry
    def nodes_near(self, pts_xz: np.ndarray, radius: float) -> np.ndarray:
        """Sorted ids of the nodes of released fibres whose current x–z position lies
        within ``radius`` µm of one of ``pts_xz`` (the x–z grid of the positions at its
        last binning, queried with the radius grown by the largest displacement since,
        then the exact test :func:`._near.within`)."""
        if pts_xz.shape[0] == 0:
            return np.zeros(0, dtype=np.int64)
        if self.dmax > GRID_REFRESH:
            self._rebin_grid()
        c = self.grid0.candidates(pts_xz, radius + self.dmax + 1e-9)
        if c.size == 0:
            return c
        return np.sort(c[within(pts_xz, self.store.x[c][:, [0, 2]], radius)])

    def _waiting_near(self, pts: np.ndarray, radius: float) -> np.ndarray:
        """Sorted ids of the nodes of waiting (not released) fibres within ``radius`` µm
        (x–z) of one of ``pts`` (M, 3), among the fibres low enough that an element of
        theirs can lie within ``radius`` of an element at ``pts`` in 3D (lowest node at
        most ``radius + L_max`` above the highest point): the waiting fibres that
        :meth:`_collar` must see, as obstacles."""
        st = self.store
        if pts.shape[0] == 0:
            return np.zeros(0, dtype=np.int64)
        low = np.minimum.reduceat(st.x[:, 1], self.fn[:-1])
        fibres = np.nonzero(~st.released & (low <= pts[:, 1].max() + radius + self.L_max))[0]
        if fibres.size == 0:
            return np.zeros(0, dtype=np.int64)
        c = self.fibre_nodes_of(fibres)
        return c[within(pts[:, [0, 2]], st.x[c][:, [0, 2]], radius)]

    def _rebin_grid(self) -> None:
        """Rebin the x–z grid of the released fibres' nodes at the current positions
        (the candidates of :meth:`nodes_near` grow with ``dmax``; its exact test makes
        the result the same with any binning)."""
        self.xz0 = self.store.x[:, [0, 2]].copy()
        ids = np.nonzero(self.store.released[self.node_fibre])[0]
        self.grid0 = XZGrid(self.xz0[ids], GRID_CELL, ids)
        self.dmax = 0.0

    def window(self, falling: np.ndarray) -> np.ndarray:
        """Nodes of released fibres (sorted) that the falling nodes can reach: within
        ``reach`` µm of a falling node in 3D, and at every depth within ``reach`` (x–z)
        of a falling fibre end (the ends are pulled down through the mat to the
        substrate). The mat deeper under the middle of a falling fibre is not in it:
        it enters through the contact wake when it is pushed, or through a new window
        when the falling nodes have moved (``_phase``)."""
        st, reach = self.store, self.opt.reach
        x = st.x
        cand = self.nodes_near(x[falling][:, [0, 2]], reach)
        cand = cand[st.released[self.node_fibre[cand]]]
        if cand.size == 0:
            return cand
        if not (WINDOW_3D and self.contact_wake):
            return cand
        keep = within(x[falling], x[cand], reach)
        ends = falling[self.is_end[falling]]
        if ends.size:
            keep |= np.isin(cand, self.nodes_near(x[ends][:, [0, 2]], reach))
        return cand[keep]

    def fibre_nodes_of(self, fibres) -> np.ndarray:
        return np.concatenate([np.arange(self.fn[f], self.fn[f + 1]) for f in fibres]) \
            if len(fibres) else np.zeros(0, dtype=np.int64)

    def _elements_of_nodes(self, nodes: np.ndarray) -> np.ndarray:
        """Elements attached to ``nodes`` (sorted unique)."""
        f = self.node_fibre[nodes]
        loc = nodes - self.fn[f]
        e_left = self.fe[f] + loc - 1
        e_right = self.fe[f] + loc
        left = e_left[loc > 0]
        right = e_right[nodes < self.fn[f + 1] - 1]
        return np.unique(np.concatenate([left, right]))

    def _collar(self, active: np.ndarray) -> np.ndarray:
        """Nodes (sorted) the sub-model needs besides ``active``: fibre neighbours of
        the active nodes and the elements an active element could touch."""
        conn = self.model.conn
        x = self.store.x
        nb = np.concatenate([active - 1, active + 1])
        f = np.concatenate([self.node_fibre[active]] * 2)
        nb = nb[(nb >= self.fn[f]) & (nb < self.fn[f + 1])]
        reach = self._collar_reach
        a_el = self._elements_of_nodes(active)
        cand_nodes = np.union1d(self.nodes_near(x[active][:, [0, 2]], reach),
                                self._waiting_near(x[active], reach))
        cand_el = np.setdiff1d(self._elements_of_nodes(cand_nodes), a_el, assume_unique=True)
        extra = np.zeros(0, dtype=np.int64)
        if cand_el.size and a_el.size:
            mid_a = 0.5 * (x[conn[a_el, 0]] + x[conn[a_el, 1]])
            mid_c = 0.5 * (x[conn[cand_el, 0]] + x[conn[cand_el, 1]])
            extra = conn[cand_el[within(mid_a, mid_c, reach)]].ravel()
        return np.unique(np.concatenate([nb, extra]))

    # ------------------------------------------------------------------ sub-model
    def _build(self, active: np.ndarray) -> dict:
        """The sub-simulation of the ``active`` nodes (sorted) and their collar."""
        need = np.union1d(active, self._collar(active))
        # fill short gaps inside a fibre, then split into contiguous runs
        f = self.node_fibre[need]
        gap = np.diff(need)
        same = f[1:] == f[:-1]
        fill = np.nonzero(same & (gap > 1) & (gap <= GAP_FILL + 1))[0]
        if fill.size:
            need = np.union1d(need, np.concatenate(
                [np.arange(need[k] + 1, need[k + 1]) for k in fill]))
        return self._build_runs(need, active)

    def _build_runs(self, need: np.ndarray, active: np.ndarray) -> dict:
        st, opt, model = self.store, self.opt, self.model
        f = self.node_fibre[need]
        cut = np.nonzero((f[1:] != f[:-1]) | (np.diff(need) > 1))[0] + 1
        starts = np.concatenate([[0], cut])
        counts = np.diff(np.concatenate([starts, [need.size]]))
        gn = need
        n_run = counts.size
        run_f = f[starts]
        first = gn[starts]
        ecounts = counts - 1
        e_first = self.fe[run_f] + first - self.fn[run_f]
        eoff = np.concatenate([[0], np.cumsum(ecounts)])
        noff = np.concatenate([[0], np.cumsum(counts)])
        k_in = np.arange(eoff[-1]) - np.repeat(eoff[:-1], ecounts)
        ge = np.repeat(e_first, ecounts) + k_in
        c0 = np.repeat(noff[:-1], ecounts) + k_in
        conn = np.stack([c0, c0 + 1], axis=1).astype(np.int64)
        sub = Model(model.x0[gn].copy(), conn, np.repeat(np.arange(n_run), ecounts),
                    model.radius[ge].copy(), model.mat[ge].copy(), noff.astype(np.int64),
                    eoff.astype(np.int64), model.materials)
        is_act = np.zeros(gn.size, dtype=np.bool_)
        is_act[np.searchsorted(gn, active)] = True
        frozen = np.nonzero(~is_act)[0]
        released = st.released[f]
        cons: list[NodalMotion] = []
        if frozen.size:
            cons.append(NodalMotion(frozen, "all", name="asleep"))
        ends_here: list[tuple[int, _EndRamp]] = []
        sides: dict[tuple, list[int]] = {}   # the ends held across (or in) their side
        for loc in np.nonzero(is_act & self.is_end[gn])[0]:
            e = int(gn[loc])
            sides.setdefault(tuple(parse_dofs(self.side[e])), []).append(int(loc))
            fe_ = int(self.node_fibre[e])
            k = 0 if e == self.ends[fe_, 0] else 1
            ramp = self.ramps.get((fe_, k))
            cons.append(NodalMotion([loc], dofs="y", velocity=0.0, name=f"end_y_{e}",
                                    displacement=None if ramp is None else ramp[1]))
            if ramp is not None:
                ends_here.append((int(loc), ramp[1]))
        for k, (dofs, locs) in enumerate(sorted(sides.items())):
            cons.append(NodalMotion(locs, dofs=dofs, name=f"sides_{k}"))
        contact, plane = contact_providers(opt, self.y_sub)
        providers: list[Any] = [contact, plane]
        if opt.attraction > 0:
            pull = released & ~self.is_end[gn]
            if pull.any():
                providers.append(_Pull(np.nonzero(pull)[0],
                                       -opt.attraction * self.le_f[f[pull]]))
        integ = opt.integrator(self.dt)
        # runaway guard off in sub-models (their energy books restart at every build;
        # the NaN and contact-penetration guards stay): see notes/deposit-readme.md
        sim = Simulation(sub, integ, contact=providers, constraints=cons, failure=False,
                         mass=MassOptions(target_dt=opt.target_dt), history_every=10**9,
                         runaway_factor=np.inf)
        if frozen.size:
            # the collar's own elements move nothing: only their contact is needed
            sim.skip_held_elements("asleep")
        s = sim.state
        s.x[:] = st.x[gn]
        s.R[:] = st.R[gn]
        s.v[:] = st.v[gn]
        s.w[:] = st.w[gn]
        s.v[frozen] = 0.0
        s.w[frozen] = 0.0
        for k, a in s.es.items():
            a[...] = st.es[k][ge]
        s.t, s.step = st.t, st.step
        plane.set_state(sim, {"spring": st.plane_spring[gn]}, {"ready": True, "n_active": 0})
        # friction history of the pairs inside the sub-model, in its element numbering
        E, Es = model.n_elements, sub.n_elements
        gi, gj = st.keys // E, st.keys % E
        li, lj = np.searchsorted(ge, gi), np.searchsorted(ge, gj)
        inside = (li < Es) & (lj < Es)
        inside[inside] = (ge[li[inside]] == gi[inside]) & (ge[lj[inside]] == gj[inside])
        skeys = li[inside] * Es + lj[inside]
        o = np.argsort(skeys, kind="stable")
        cap = max(1024, 4 * Es)
        contact.set_state(sim, {"keys": skeys[o], "springs": st.springs[inside][o],
                                "bonds_i": np.zeros(0, dtype=np.int64),
                                "bonds_j": np.zeros(0, dtype=np.int64),
                                "bonds_s": np.zeros(0), "bonds_t": np.zeros(0),
                                "bonds_rest": np.zeros(0), "bonds_spring": np.zeros((0, 3)),
                                "nl_buf": np.zeros((cap, 2), dtype=np.int64),
                                "nl_gaps": np.zeros(cap)},
                          {"ready": True, "n_keys": int(skeys.size), "n_active": 0,
                           "max_penetration_seen": 0.0, "last_build_step": -1,
                           "nl_n_pairs": 0, "nl_n_builds": 0, "nl_n_grows": 0})
        # wake test only on sleeping nodes of deposited fibres (waiting fibres are held)
        watch = frozen[released[frozen]]
        mon = _Monitor(ends_here, watch, opt.end_block_force, self.contact_wake,
                       opt.end_block, opt.wake_relative)
        sim.outputs.append(mon)
        el_act = is_act[conn[:, 0]] | is_act[conn[:, 1]]
        # stored strain energy outside what the sub-model computes (the collar's own
        # elements are left out of its beam forces)
        u_out = float(st.es["el_out"][:, 3].sum() - st.es["el_out"][ge[el_act], 3].sum())
        self.n_builds += 1
        return {"sim": sim, "gn": gn, "ge": ge, "act": np.nonzero(is_act)[0], "el_act": el_act,
                "contact": contact, "plane": plane, "mon": mon, "u_out": u_out,
                "x_start": s.x.copy(), "falling": None}

    def _copy_back(self, b: dict) -> None:
        st = self.store
        s = b["sim"].state
        act, gn, ge = b["act"], b["gn"], b["ge"]
        ga = gn[act]
        st.x[ga] = s.x[act]
        st.v[ga] = s.v[act]
        st.R[ga] = s.R[act]
        st.w[ga] = s.w[act]
        self.last_energy = dict(s.energy)
        # the rest test's strain energy: the collar's, constant, is kept out of the run's
        self.last_energy["strain"] = float(s.energy["strain"]) + float(b["u_out"])
        ea = b["el_act"]
        for k, a in s.es.items():
            st.es[k][ge[ea]] = a[ea]
        st.plane_spring[gn] = b["plane"].spring
        c = b["contact"]
        E, Es = self.model.n_elements, ge.size
        gi, gj = st.keys // E, st.keys % E
        li, lj = np.searchsorted(ge, gi), np.searchsorted(ge, gj)
        inside = (li < Es) & (lj < Es)
        inside[inside] = (ge[li[inside]] == gi[inside]) & (ge[lj[inside]] == gj[inside])
        nk = c.n_keys
        sk = c.keys[:nk]
        new = ge[sk // Es] * E + ge[sk % Es]
        keys = np.concatenate([st.keys[~inside], new])
        springs = np.concatenate([st.springs[~inside], c.springs[:nk]])
        o = np.argsort(keys, kind="stable")
        st.keys, st.springs = keys[o], springs[o]
        st.t, st.step = s.t, s.step
        self.max_pen = max(self.max_pen, c.max_penetration_seen)
        if ga.size:
            dh = np.sqrt(((st.x[ga][:, [0, 2]] - self.xz0[ga]) ** 2).sum(axis=1)).max()
            self.dmax = max(self.dmax, float(dh))

    # ------------------------------------------------------------------ phases
    def _phase(self, active: np.ndarray, falling: np.ndarray, t_end: float,
               rest: tuple | None, window_start: bool = False) -> np.ndarray:
        """Step the active set until ``t_end`` (µs) or, with ``rest = (t_start, t_min)``,
        until the network is at rest; wake and rebuild on the way. Returns the final
        active set (sorted global node ids). ``window_start``: ``t_end`` is the start of
        the sleep test's window, not the settle cap (the trace's "window")."""
        opt = self.opt
        while True:
            b = self._build(active)
            sim = b["sim"]
            mon = b["mon"]
            gn = b["gn"]
            # no collar, nothing to test
            everything = self.contact_wake and active.size == self.model.n_nodes
            fall_loc = np.searchsorted(gn, falling) if not everything else \
                np.zeros(0, dtype=np.int64)
            # falling nodes away from the fibre ends (whose x–z columns are active at
            # every depth) must stay within the 3D window: their test is 3D
            fall_y = self._mid_weight(falling[:fall_loc.size])
            other_loc = np.setdiff1d(b["act"], fall_loc, assume_unique=True) \
                if not everything else np.zeros(0, dtype=np.int64)
            edge_loc, edge_nb = self._edges(b) if self.contact_wake else \
                (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
            why: list[str] = []

            def check(s: Simulation, b=b, mon=mon, fall_loc=fall_loc, other_loc=other_loc,
                      why=why, edge_loc=edge_loc, edge_nb=edge_nb, fall_y=fall_y) -> bool:
                x = s.state.x
                if mon.woken(s, opt.wake_force):
                    why.append("wake")
                    return True
                x0 = b["x_start"]
                if edge_loc.size:
                    d3 = ((x[edge_loc] - x0[edge_loc]) ** 2).sum(axis=1)
                    hit = d3 > WAKE_MOVE ** 2
                    if hit.any():
                        mon.woken_nodes = edge_nb[hit]
                        why.append("edge")
                        return True
                if fall_loc.size:
                    u = x[fall_loc] - x0[fall_loc]
                    u[:, 1] *= fall_y
                    if (u * u).sum(axis=1).max() > self._fall_skin ** 2:
                        why.append("fall" if self.contact_wake else "skin")
                        return True
                if other_loc.size:
                    d3 = ((x[other_loc] - x0[other_loc]) ** 2).sum(axis=1)
                    if d3.max() > (0.5 * MARGIN) ** 2:
                        why.append("skin")
                        return True
                if rest is not None and s.state.step % REST_CHECK == 0:
                    e = s.state.energy
                    if at_rest(e["kinetic"], e["strain"] + b["u_out"], s.state.t - rest[0],
                               rest[1], opt.rest_tolerance):
                        why.append("rest")
                        return True
                return False

            n0, w0 = sim.state.step, time.perf_counter()
            sim.run(t_end=t_end, until=check, check_every=WAKE_CHECK)
            self._trace_run(b, sim.state.step - n0, time.perf_counter() - w0,
                            why[0] if why else ("window" if window_start else "time"),
                            rest is not None)
            self._copy_back(b)
            if not why or why[0] == "rest":
                return active
            if why[0] == "fall":
                active = np.union1d(active, self.window(falling))
            if why[0] in ("wake", "edge"):
                self.n_wakes += 1
                woken = gn[mon.woken_nodes]
                if why[0] == "edge" and WAKE_WHOLE_FIBRE:
                    # a fibre dragged along wakes whole (with sliding ends,
                    # end_slide, its rigid sliding is a mode that a piece held at both
                    # sides cannot follow)
                    woken = self.fibre_nodes_of(np.unique(self.node_fibre[woken]))
                near = self.nodes_near(self.store.x[woken][:, [0, 2]], 0.5 * opt.reach)
                near = near[self.store.released[self.node_fibre[near]]]
                # in 3D: a touched node wakes what lies around it, not the column of mat
                # under it
                if near.size and self.contact_wake:
                    near = near[within(self.store.x[woken], self.store.x[near],
                                       0.5 * opt.reach)]
                active = np.union1d(active, np.union1d(woken, near))

    def _trace_run(self, b: dict, steps: int, wall: float, why: str, settling: bool) -> None:
        """Diagnostics of one sub-model run (not part of the result or the checkpoint)."""
        t = self._trace
        t["steps_settle" if settling else "steps_fall"] += steps
        t["wall_s"] += wall
        t["node_steps"] += steps * int(b["gn"].size)
        t["act_node_steps"] += steps * int(b["act"].size)
        t["max_sub_nodes"] = max(t["max_sub_nodes"], int(b["gn"].size))
        t["end_" + why] = t.get("end_" + why, 0) + 1
        if settling and why != "rest" and why in ("time",):
            t["settle_capped"] = 1

    def _mid_weight(self, falling: np.ndarray) -> np.ndarray:
        """1.0 for the falling nodes farther than reach/2 (x–z) from every falling
        fibre end, else 0.0: the weight of their vertical motion in the skin test
        (0.0 for all without the 3D window: the x–z column is active at every depth)."""
        if not (WINDOW_3D and self.contact_wake):
            return np.zeros(falling.size)
        ends = falling[self.is_end[falling]]
        if falling.size == 0 or ends.size == 0:
            return np.ones(falling.size)
        x = self.store.x
        de, _ = cKDTree(x[ends][:, [0, 2]]).query(x[falling][:, [0, 2]])
        return (de > 0.5 * self.opt.reach).astype(np.float64)

    def _edges(self, b: dict) -> tuple[np.ndarray, np.ndarray]:
        """Active nodes (local ids) that have a sleeping fibre neighbour in the
        sub-model, and that neighbour (local id): the boundary of the active set along
        the fibres."""
        gn, act = b["gn"], b["act"]
        is_act = np.zeros(gn.size, dtype=np.bool_)
        is_act[act] = True
        f = self.node_fibre[gn]
        loc: list[np.ndarray] = []
        nbs: list[np.ndarray] = []
        for step in (-1, 1):
            nb = act + step
            ok = (nb >= 0) & (nb < gn.size)
            a, nb = act[ok], nb[ok]
            ok = (f[nb] == f[a]) & (gn[nb] == gn[a] + step) & ~is_act[nb]
            ok &= self.store.released[f[nb]]
            loc.append(a[ok])
            nbs.append(nb[ok])
        return np.concatenate(loc), np.concatenate(nbs)

    # ------------------------------------------------------------------ stages
    def _footprint_far(self, a: int, b: int) -> bool:
        xa = self.store.x[self.fn[a]:self.fn[a + 1]][:, [0, 2]]
        xb = self.store.x[self.fn[b]:self.fn[b + 1]][:, [0, 2]]
        return not within(xa, xb, self._batch_distance()).any()

    def _batch_distance(self) -> float:
        return 2.0 * self.opt.reach + 2.0 * (self.L_max + 4.0 * self.r_max + MARGIN)

    def next_group(self) -> list[int]:
        """The next stage's fibres: the lowest waiting fibre and (``batch``) the next
        ones in order whose footprints are far from it, from the others taken and from
        those passed over (so the order of any two fibres that can meet is kept)."""
        rest = [int(f) for f in self.order if not self.store.done[f]]
        group = [rest[0]]
        if not self.opt.batch:
            return group
        passed: list[int] = []
        for g in rest[1:33]:
            if all(self._footprint_far(g, h) for h in group + passed):
                group.append(g)
            else:
                passed.append(g)
            if len(group) >= 16:
                break
        return group

    def stage(self, group: list[int], last: bool) -> dict:
        st, opt = self.store, self.opt
        t0 = st.t
        longest = 0.0
        first = int(self.order[0])
        for f in group:
            nodes_f = np.arange(self.fn[f], self.fn[f + 1])
            r_f = self.radius_f[f]
            if f != first:
                near = self.nodes_near(st.x[nodes_f][:, [0, 2]],
                                       r_f + self.rr_dep + 1.0 + 1e-9)
                near = near[st.done[self.node_fibre[near]]]
                shift = prelower_shift(st.x[nodes_f], st.x[near],
                                       self.radius_f[self.node_fibre[near]], r_f,
                                       self.rr_dep, self.y_sub, opt.gap)
                if shift > 0:
                    st.x[nodes_f, 1] -= shift
            st.released[f] = True
            for k, e in enumerate(self.ends[f]):
                dist = max(float(st.x[e, 1] - (self.y_sub + r_f)), 0.0)
                self.ramps[(f, k)] = (int(e), _EndRamp(t0, dist, opt.velocity))
                longest = max(longest, dist / opt.velocity)
            st.done[f] = True   # counted as deposited material from now on
            self.rr_dep = max(self.rr_dep, float(r_f))
        # the grid of the released fibres, with the group's (the pre-lowering above
        # looked for done fibres near each member: the group's own members lie farther
        # apart than the batch distance, so they need not be in the grid yet)
        self._rebin_grid()
        falling = self.fibre_nodes_of(group)
        near = self.window(falling)
        active = np.union1d(np.union1d(falling, near), st.awake)
        b0 = self.n_builds
        w0 = self.n_wakes
        self._trace = {"steps_fall": 0, "steps_settle": 0, "wall_s": 0.0, "node_steps": 0,
                       "act_node_steps": 0, "max_sub_nodes": 0, "settle_capped": 0,
                       "awake_in": int(st.awake.size), "near_in": int(near.size),
                       "falling": int(falling.size)}
        w_stage = time.perf_counter()
        active = self._phase(active, falling, t0 + longest, None)
        finish_ramps(self.ramps, group, st.x, self.y_sub, self.radius_f, self.blocked)
        t_start = st.t
        t_max = opt.final_settle_time if last else opt.settle_time
        if last and self.contact_wake:
            # the paper's final rest: the whole network settles together (linear cost:
            # one phase of the whole model), so that what slept while still moving a
            # little comes to rest with the rest of the mat
            active = np.arange(self.model.n_nodes)
        rest = (t_start, 0.1 * opt.settle_time)
        # the sleep test's window: the last sleep_window µs of the settling (all of it
        # when it is shorter); its start is a sub-model restart
        win = min(opt.sleep_window, t_max)
        x_w, t_w, in_w = None, 0.0, np.zeros(0, dtype=np.int64)
        if win > 0.0:
            if t_max > win:
                active = self._phase(active, falling, t_start + t_max - win, rest,
                                     window_start=True)
            if st.t >= t_start + t_max - win - 0.5 * self.dt:
                x_w, t_w, in_w = st.x.copy(), st.t, active
            else:
                t_max = st.t - t_start  # at rest before the window: the stage ends here
        if st.t < t_start + t_max - 0.5 * self.dt:
            active = self._phase(active, falling, t_start + t_max, rest)
        self.last_active = active
        if last and self._trace["settle_capped"]:
            self.not_at_rest = self._rest_diagnosis(active, opt)
        # who stays awake: nodes still moving
        r_node = self.radius_f[self.node_fibre[active]]
        if x_w is not None and st.t > t_w:
            # mean (translational) speed over the window; what ringing does about a
            # fixed place averages out, drift does not
            speed = np.linalg.norm(st.x[active] - x_w[active], axis=1) / (st.t - t_w)
        else:
            speed = np.maximum(np.linalg.norm(st.v[active], axis=1),
                               np.linalg.norm(st.w[active], axis=1) * r_node)
        moving = speed > opt.sleep_speed
        if x_w is not None:
            # woken during the window: moved only for part of it, stays awake
            moving |= ~np.isin(active, in_w)
        if speed.size:
            self._trace.update(speed_p50=float(np.median(speed)),
                               speed_p90=float(np.quantile(speed, 0.9)),
                               speed_max=float(speed.max()),
                               moving_falling=int(np.isin(active[moving], falling).sum()))
        asleep = active[~moving]
        st.v[asleep] = 0.0
        st.w[asleep] = 0.0
        st.awake = active[moving]
        rec = {"fibres": [int(f) for f in group], "t_end": st.t, "steps": st.step,
               "contacts": int(st.keys.size), "active_nodes": int(active.size),
               "awake_nodes": int(st.awake.size), "builds": self.n_builds - b0,
               "wakes": self.n_wakes - w0, "node_steps": int(self._trace["node_steps"])}
        self.stages.append(rec)
        tr = self._trace
        tr["stage_wall_s"] = time.perf_counter() - w_stage
        tr.update({k: rec[k] for k in ("active_nodes", "awake_nodes", "builds", "wakes")})
        tr["fibres"] = len(group)
        self.trace.append(tr)
        return rec

    def _rest_diagnosis(self, active: np.ndarray, opt: DepositionOptions) -> dict:
        """What still moves when the final settle ends at its cap (not at rest): the
        kinetic and strain energy (nJ) of the active nodes and the fastest of them."""
        st = self.store
        e = self.last_energy
        sp = np.linalg.norm(st.v[active], axis=1)
        k = int(np.argmax(sp)) if sp.size else 0
        node = int(active[k]) if active.size else -1
        return {"kinetic_nJ": float(e.get("kinetic", 0.0)),
                "strain_nJ": float(e.get("strain", 0.0)),
                "rest_tolerance": float(opt.rest_tolerance),
                "final_settle_time_us": float(opt.final_settle_time),
                "node": node, "fibre": int(self.node_fibre[node]) if node >= 0 else -1,
                "speed_m_per_s": float(sp[k]) if sp.size else 0.0}

    # ------------------------------------------------------------------ checkpoints
    def snapshot(self) -> tuple[dict[str, np.ndarray], dict]:
        """``(arrays, meta)``: the checkpoint of the state now, copied (what
        :meth:`save` writes), to be written later by ``save(path, snapshot)``."""
        arrays = {k: a.copy() for k, a in self.store.arrays().items()}
        return arrays, self._meta()

    def _meta(self) -> dict:
        return {"kind": "deposition", "fingerprint": self.fingerprint, "t": self.store.t,
                "step": self.store.step, "dmax": self.dmax, "rr_dep": self.rr_dep,
                "max_pen": self.max_pen, "blocked": list(self.blocked),
                "stages": list(self.stages), "n_builds": self.n_builds,
                "n_wakes": self.n_wakes, "not_at_rest": self.not_at_rest}

    def save(self, path: Path, snapshot: tuple[dict, dict] | None = None) -> None:
        """Write the checkpoint of now (or a ``snapshot`` taken earlier) to ``path``."""
        arrays, meta = snapshot if snapshot is not None else (self.store.arrays(),
                                                              self._meta())
        save_checkpoint(path, arrays, meta)

    def restore(self, path: Path) -> None:
        arr, meta = load_checkpoint(path)
        if meta.get("kind") != "deposition":
            raise CheckpointError(f"checkpoint {path}: not a deposition checkpoint")
        if meta.get("fingerprint") != self.fingerprint:
            raise CheckpointError(
                f"checkpoint {path}: it belongs to another network or other deposition "
                "options; remove it or run without resume (a checkpoint written before "
                "2026-12-24 resumes with contact.friction_moments = \"full\", the "
                "friction moments of that version)")
        self.store.load(arr)
        self.store.t, self.store.step = float(meta["t"]), int(meta["step"])
        self.rr_dep = float(meta["rr_dep"])
        self._rebin_grid()   # the grid of the restored positions (dmax = 0)
        self.max_pen = float(meta["max_pen"])
        self.blocked = list(meta["blocked"])
        self.stages = list(meta["stages"])
        self.n_builds, self.n_wakes = int(meta["n_builds"]), int(meta["n_wakes"])
        # the final settle's diagnosis, when the checkpoint was written after it
        self.not_at_rest = meta.get("not_at_rest")

    # ------------------------------------------------------------------ result
    def final_simulation(self) -> Simulation:
        """The whole network in its final state, its contacts evaluated once."""
        opt, st = self.opt, self.store
        contact, plane = contact_providers(opt, self.y_sub)
        integ = opt.integrator(self.dt)
        sim = Simulation(self.model, integ, contact=[contact, plane], failure=False,
                         mass=MassOptions(target_dt=opt.target_dt), history_every=10**9)
        s = sim.state
        s.x[:], s.R[:], s.v[:], s.w[:] = st.x, st.R, st.v, st.w
        for k, a in s.es.items():
            a[...] = st.es[k]
        s.t, s.step = st.t, st.step
        sim.run(n_steps=0)
        return sim


class _Monitor:
    """Per-step watch of a sub-simulation: blocks a pulled end pushed onto a fibre
    with more than ``block`` mN, and keeps the contact forces (fibre–fibre and
    substrate, ``f_con``) on the watched sleeping nodes after the first step (the
    reference for the wake test: something touches them). The forces of the elements
    that tie a sleeping node to an active neighbour are not watched — they change with
    any motion of that neighbour (0.05 nm of bending is 10⁻⁵ mN) and woke whole fibres
    one element at a time; the active set grows along a fibre by the boundary-motion
    test of :meth:`ActiveSetDeposition._phase` instead. ``relative``: with the contact
    rule a node wakes only when the change also exceeds that fraction of its reference
    force (``DepositionConfig.wake_relative``)."""

    def __init__(self, ends: list[tuple[int, _EndRamp]], watch: np.ndarray,
                 block: float, contact: bool = True, rule: str = "contact",
                 relative: float = 0.0) -> None:
        self.ends, self.watch, self.block, self.contact = ends, watch, block, contact
        self.relative = relative
        self.rule = rule
        self.base: np.ndarray | None = None
        self.woken_nodes = np.zeros(0, dtype=np.int64)

    #: a WatchedOutput: compiled blocks stop where an end is pushed (after the first
    #: step, which takes the reference forces in Python)
    every_step = False

    def maybe_record(self, s: Simulation, force: bool = False) -> None:
        if force:
            return
        block_pushed_ends(self.ends, s.state, s.state.t, self.block, self.rule)
        if self.base is None and self.watch.size:
            self.base = self._force(s).copy()

    def watched_reactions(self, s: Simulation) -> tuple | None:
        if self.base is None and self.watch.size:
            return None
        return pushed_end_watch(self.ends, self.block, self.rule, s.state.t)

    def _force(self, s: Simulation) -> np.ndarray:
        st = s.state
        return st.f_con[self.watch, :3] if self.contact else st.react[self.watch, :3]

    def woken(self, s: Simulation, limit: float) -> bool:
        if self.base is None:
            return False
        d = self._force(s) - self.base
        lim2 = limit * limit
        if self.relative > 0.0 and self.contact:
            # max(wake_force, wake_relative · |F0|): DepositionConfig.wake_relative
            lim2 = np.maximum(lim2, self.relative ** 2 * (self.base * self.base).sum(axis=1))
        hit = (d * d).sum(axis=1) > lim2
        if hit.any():
            self.woken_nodes = self.watch[hit]
            return True
        return False


def deposit_active(network: Network, materials: list[ElastoPlastic], opt: DepositionOptions,
                   progress: bool, y_substrate: float | None, checkpoint_path,
                   resume: bool, checkpoint_every_s: float,
                   on_stage: Callable[[dict], None] | None) -> DepositionResult:
    """:func:`~fibredyn.procedures.deposit.deposit` with the active set."""
    t_wall = time.perf_counter()
    run = ActiveSetDeposition(network, materials, opt, y_substrate)
    path = None if checkpoint_path is None else Path(checkpoint_path)
    if path is not None and resume and path.is_file():
        run.restore(path)
    bar = None
    forecast = Forecast(run.F)
    done = 0
    for r in run.stages:     # restored: the shape of the cost so far, not its rate
        done += len(r["fibres"])
        if "node_steps" in r:
            forecast.add(done, r["node_steps"])
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=run.F, initial=int(run.store.done.sum()), desc="deposition",
                   unit="fibre", leave=False)
    last_save = time.perf_counter()
    # the state after the last finished stage that is not on disk yet: written when the
    # deposition stops for any reason (Ctrl-C, an error) in the middle of the next
    # stage, whose partial state cannot be resumed
    pending: tuple[dict, dict] | None = None
    try:
        while not run.store.done.all():
            group = run.next_group()
            last = int(run.store.done.sum()) + len(group) == run.F
            rec = run.stage(group, last)
            if path is not None:
                if time.perf_counter() - last_save >= checkpoint_every_s or last:
                    pending = None  # (an interrupt during the save keeps its file)
                    run.save(path)
                    last_save = time.perf_counter()
                else:
                    pending = run.snapshot()
            if on_stage is not None:
                on_stage(rec)
            forecast.add(int(run.store.done.sum()), rec["node_steps"],
                         run.trace[-1]["stage_wall_s"])
            if bar is not None:
                left = forecast.describe()
                if left is not None:
                    # the bar's own ETA (remaining × recent rate) reads far too short
                    # when the cost per fibre grows: the fitted forecast replaces it
                    bar.bar_format = BAR_FORMAT
                active = f"active={rec['active_nodes']}"
                bar.set_postfix_str(f"{left}, {active}" if left else active, refresh=False)
                bar.update(len(group))
    except BaseException:
        if path is not None and pending is not None:
            with contextlib.suppress(Exception):
                run.save(path, pending)
        raise
    finally:
        if bar is not None:
            bar.close()
    sim = run.final_simulation()
    c = sim.contact[0]
    st = run.store
    net = network.with_points(st.x.copy(), stage="deposited", deposition_mode=opt.mode,
                              y_substrate=run.y_sub)
    if path is not None and path.is_file():
        path.unlink()
    return DepositionResult(net, st.step, st.t, time.perf_counter() - t_wall, c.n_active,
                            max(run.max_pen, c.max_penetration_seen), c.fibre_contacts(),
                            run.stages, sim, run.blocked, run.trace, run.not_at_rest)


__all__ = ["ActiveSetDeposition", "deposit_active"]
