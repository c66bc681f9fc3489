"""Beam–beam contact inside a block of compiled steps (:func:`fibredyn._integrator_kernels.run_steps`).

:meth:`BeamContact.compute` is, per step, a neighbour-list test (:meth:`NeighbourList.update`)
followed by :func:`._forces.beam_contact_step` (the force kernel and the sort of this
step's contact history) and the swap of the history buffers. While the list stays valid
(no node past its Verlet limit, no element re-activated, no element eroded in this
step) the same operations, in the same order, are done by :func:`contact_step` inside
the compiled step loop; when the list must be updated the step returns to Python
*before* touching the list's state, and :meth:`BeamContact.compute` does the whole step
as it always did (the same bits).

:class:`BeamContactStepper` gathers the record through the public seams of the two
classes — :meth:`BeamContact.kernel_inputs` (the force kernel's record, the same one
``compute`` passes) and :meth:`NeighbourList.kernel_state` (the list's arrays) — and
hands the results back through :meth:`BeamContact.commit_steps` and
:meth:`NeighbourList.commit_steps`. :func:`stepper_for` is the registry the solver
asks: it returns a stepper for a provider that can be stepped in compiled code, else
None.

Record layout (units µm, µs, mN):

* ``arr`` = (``inputs``, ``lst``, ``scratch``): ``inputs`` the (arrays, params, mode)
  record of :meth:`BeamContact.kernel_inputs`; ``lst`` the arrays of
  :meth:`NeighbourList.kernel_state` (pairs (P, 2), gaps (P,), x_ref (N, 3), F (3, 3),
  c (3,), F_inv (3, 3), live (N,), ref_step (N,), eskin (E,), active_ref (E,), disp2
  (N,), edisp2 (E,)); ``scratch`` = (F, c, F_inv) of a refit not yet kept.
* ``cs`` float64 (CS_SIZE,), ``ci`` int64 (CI_SIZE,): the scalars named by the ``CS_*``
  and ``CI_*`` indices below.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import broadphase as _bp
from ._forces import KERNEL_PARAMS, PCI_N_ACTIVE, WORK_COLUMNS, beam_contact_step

# float scalars
CS_MIN_STRETCH, CS_GAP_CORR, CS_SHRINK, CS_MAX_DISP = 0, 1, 2, 3
CS_PEN_SEEN, CS_WORST_T, CS_WORST_REL, CS_WORST_FN = 4, 5, 6, 7
CS_LAST_REL, CS_RR_MAX, CS_CUTOFF, CS_PEN_LIMIT = 8, 9, 10, 11
CS_SIZE = 12
# integer scalars
CI_N_UPDATES, CI_N_KEYS, CI_SWAPPED, CI_WORST_STEP, CI_WORST_I, CI_WORST_J = 0, 1, 2, 3, 4, 5
CI_EVERY, CI_AFFINE, CI_SETTLE, CI_PARALLEL, CI_N_PAIRS = 6, 7, 8, 9, 10
CI_ALARM, CI_WORST_NEW = 11, 12
CI_SIZE = 13

#: contact_step results
CONTACT_OK, CONTACT_LIST_STALE = 0, 1


@njit(cache=True)
def _fit(x, lst, cs, ci, F, c, F_inv):
    """:meth:`NeighbourList._fit` into F, c, F_inv; returns (σ, gap_correction, shrink)."""
    rr_max = cs[CS_RR_MAX]
    if ci[CI_AFFINE]:
        sig = _bp.affine_fit(x, lst[2], lst[6], lst[7], ci[CI_N_UPDATES] + 1, ci[CI_SETTLE],
                             rr_max, F, c, F_inv)
    else:
        sig = 1.0
    return sig, max(0.0, 1.0 - sig) * rr_max, max(0.0, 1.0 - sig) * (cs[CS_CUTOFF] + rr_max)


@njit(cache=True)
def _displacements(x, conn, active, lst, F, c, sig, shrink, parallel):
    if parallel:
        return _bp.relative_displacements(x, lst[2], F, c, conn, active, lst[9], lst[6], lst[8],
                                     sig, shrink, lst[10], lst[11])
    return _bp.relative_displacements_serial(x, lst[2], F, c, conn, active, lst[9], lst[6],
                                        lst[8], sig, shrink, lst[10], lst[11])


@njit(cache=True)
def contact_step(x, v, w, active, dt, t, step, n_threads, f_con, arr, cs, ci):
    """One step of :meth:`BeamContact.compute` for a list that stays valid.

    First the list test of :meth:`NeighbourList.update` (update count, affine refit every
    ``ci[CI_EVERY]`` updates, relative displacements, a second fit when a node passed its
    limit); if the list must be updated, nothing of its state is kept (a refit went to
    the scratch arrays; the displacement arrays are rewritten by the same computation)
    and ``(CONTACT_LIST_STALE, 0, 0, 0)`` is returned. Otherwise
    :func:`._forces.beam_contact_step` adds the forces to ``f_con`` (N, 6), the history
    buffers are swapped, the penetration record updated, and ``(CONTACT_OK, stored,
    friction work, damping work)`` (nJ) returned; ``ci[CI_ALARM]`` is 1 when the
    penetration limit was passed."""
    inputs, lst, scratch = arr
    conn = inputs[0][0]
    active_ref = lst[9]
    for e in range(active.shape[0]):
        if active[e] != active_ref[e]:  # an element eroded or re-activated: Python's update
            return CONTACT_LIST_STALE, 0.0, 0.0, 0.0
    F = lst[3]
    c = lst[4]
    F_inv = lst[5]
    Fs, cs_, Fis = scratch
    sig = cs[CS_MIN_STRETCH]
    gcorr = cs[CS_GAP_CORR]
    shrink = cs[CS_SHRINK]
    refit = ci[CI_AFFINE] != 0 and (ci[CI_N_UPDATES] + 1) % ci[CI_EVERY] == 0
    use_scratch = False
    if refit:
        sig, gcorr, shrink = _fit(x, lst, cs, ci, Fs, cs_, Fis)
        use_scratch = True
    par = ci[CI_PARALLEL] != 0
    if use_scratch:
        dmax = _displacements(x, conn, active, lst, Fs, cs_, sig, shrink, par)
    else:
        dmax = _displacements(x, conn, active, lst, F, c, sig, shrink, par)
    if dmax == -1.0 and ci[CI_AFFINE] != 0 and not refit:
        sig, gcorr, shrink = _fit(x, lst, cs, ci, Fs, cs_, Fis)
        use_scratch = True
        dmax = _displacements(x, conn, active, lst, Fs, cs_, sig, shrink, par)
    if not (dmax >= 0.0):
        return CONTACT_LIST_STALE, 0.0, 0.0, 0.0
    # the list stays: commit the update as NeighbourList.update does
    ci[CI_N_UPDATES] += 1
    if use_scratch:
        F[:, :] = Fs
        c[:] = cs_
        F_inv[:, :] = Fis
        cs[CS_MIN_STRETCH] = sig
        cs[CS_GAP_CORR] = gcorr
        cs[CS_SHRINK] = shrink
    cs[CS_MAX_DISP] = dmax
    # no adhesion here (W = 0 in the record: the kernel's arithmetic is then the
    # non-adhesive one; adhesive providers run step by step, see BeamContactStepper.record)
    n_act, stored, dissip, damp, rel, k_rel, _ = beam_contact_step(
        x, v, w, active, dt, n_threads, f_con, inputs, ci[CI_N_KEYS], ci[CI_SWAPPED],
        lst[0], ci[CI_N_PAIRS], lst[1], cs[CS_MIN_STRETCH], cs[CS_GAP_CORR],
        cs[CS_MAX_DISP], lst[11])
    # this step's history becomes the next step's
    ci[CI_SWAPPED] = 1 - ci[CI_SWAPPED]
    ci[CI_N_KEYS] = n_act
    info = inputs[0][8]
    if rel > cs[CS_PEN_SEEN]:
        cs[CS_PEN_SEEN] = rel
        cs[CS_WORST_T] = t
        cs[CS_WORST_REL] = rel
        cs[CS_WORST_FN] = info[k_rel, 5]
        ci[CI_WORST_STEP] = step
        ci[CI_WORST_I] = int(info[k_rel, 0])
        ci[CI_WORST_J] = int(info[k_rel, 1])
        ci[CI_WORST_NEW] = 1
    cs[CS_LAST_REL] = rel
    ci[CI_ALARM] = 1 if rel > cs[CS_PEN_LIMIT] else 0
    return CONTACT_OK, stored, dissip, damp


def empty_record() -> tuple:
    """A record of the kernel's types for a simulation without beam contact."""
    i1 = np.zeros(0, dtype=np.int64)
    f1 = np.zeros(0)
    b1 = np.zeros(0, dtype=np.bool_)
    i2 = np.zeros((0, 2), dtype=np.int64)
    arrays = (i2, f1, i1, f1, i1, np.zeros((0, 3)), i1, np.zeros((0, 3)), np.zeros((0, 8)),
              i1, np.zeros((0, 4), dtype=np.int64), np.zeros((0, 5)),
              np.zeros((0, WORK_COLUMNS)))
    inputs = (arrays, (0.0,) * len(KERNEL_PARAMS), 0)
    lst = (i2, f1, np.zeros((0, 3)), np.eye(3), np.zeros(3), np.eye(3), b1, i1, f1, b1, f1, f1)
    return ((inputs, lst, (np.eye(3), np.zeros(3), np.eye(3))),
            np.zeros(CS_SIZE), np.zeros(CI_SIZE, dtype=np.int64))


class BeamContactStepper:
    """Packs a :class:`~fibredyn.contact.beam_contact.BeamContact` for :func:`contact_step`
    (:meth:`record`) and writes the results back (:meth:`finish`)."""

    def __init__(self, provider) -> None:
        self.p = provider

    def record(self, sim) -> tuple | None:
        """(arr, cs, ci) for the kernel, or None when this step needs Python (the list
        not built yet, bonded mode, adhesion)."""
        p = self.p
        if not p.ready or p.mode == "bonded" or p.work_of_adhesion > 0.0:
            return None
        got = p.nlist.kernel_state(sim.state.x, p.conn)
        if got is None:
            return None
        lst, ls = got
        n = sim.state.x.shape[0]
        inputs = p.kernel_inputs(ls["n_pairs"])
        arr = (inputs, lst, (np.eye(3), np.zeros(3), np.eye(3)))
        cs = np.zeros(CS_SIZE)
        cs[CS_MIN_STRETCH] = ls["min_stretch"]
        cs[CS_GAP_CORR] = ls["gap_correction"]
        cs[CS_SHRINK] = ls["shrink"]
        cs[CS_MAX_DISP] = ls["max_displacement"]
        cs[CS_PEN_SEEN] = p.max_penetration_seen
        cs[CS_RR_MAX] = ls["rr_max"]
        cs[CS_CUTOFF] = ls["cutoff"]
        cs[CS_PEN_LIMIT] = p.max_penetration
        ci = np.zeros(CI_SIZE, dtype=np.int64)
        ci[CI_N_UPDATES] = ls["n_updates"]
        ci[CI_N_KEYS] = p.n_keys
        ci[CI_EVERY] = 1 if n >= _bp.FIT_EVERY_NODES else _bp.FIT_SETTLE
        ci[CI_AFFINE] = int(ls["affine"])
        ci[CI_SETTLE] = _bp.FIT_SETTLE
        ci[CI_PARALLEL] = int(n >= _bp.PARALLEL_NODES)
        ci[CI_N_PAIRS] = ls["n_pairs"]
        return arr, cs, ci

    def finish(self, rec: tuple, steps: int) -> None:
        """Write back what ``steps`` (>= 0) compiled steps changed."""
        if steps <= 0:
            return
        _, cs, ci = rec
        p = self.p
        p.nlist.commit_steps(int(ci[CI_N_UPDATES]), float(cs[CS_MIN_STRETCH]),
                             float(cs[CS_GAP_CORR]), float(cs[CS_SHRINK]),
                             float(cs[CS_MAX_DISP]))
        worst = None
        if ci[CI_WORST_NEW]:
            worst = {"time_us": float(cs[CS_WORST_T]), "step": int(ci[CI_WORST_STEP]),
                     "i": int(ci[CI_WORST_I]), "j": int(ci[CI_WORST_J]),
                     "relative": float(cs[CS_WORST_REL]),
                     "normal_force_mN": float(cs[CS_WORST_FN])}
        p.commit_steps(bool(ci[CI_SWAPPED]), int(ci[CI_N_KEYS]), float(cs[CS_LAST_REL]),
                       worst)


def empty_plane_record() -> tuple:
    """A plane record of the kernel's types for a simulation without a plane."""
    return ((np.zeros(0), np.zeros(3), np.zeros(3), np.zeros((0, 3))), np.zeros(6),
            np.zeros(2, dtype=np.int64))


class PlaneStepper:
    """Packs a :class:`~fibredyn.contact.beam_contact.RigidPlane` for :func:`plane_step`."""

    def __init__(self, provider) -> None:
        self.p = provider

    def record(self, sim) -> tuple | None:
        """The plane's record (:meth:`RigidPlane.kernel_inputs`), None before its first
        step."""
        return self.p.kernel_inputs() if self.p.ready else None

    def finish(self, rec: tuple, steps: int) -> None:
        if steps > 0:
            self.p.n_active = int(rec[2][PCI_N_ACTIVE])


def stepper_for(provider) -> BeamContactStepper | PlaneStepper | None:
    """The compiled stepper of a contact provider, or None (it is called per step)."""
    from .beam_contact import BeamContact, RigidPlane

    if type(provider) is BeamContact:
        return BeamContactStepper(provider)
    if type(provider) is RigidPlane:
        return PlaneStepper(provider)
    return None
