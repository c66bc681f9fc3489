"""Verification suite: the solver against analytic references.

Every case builds a small model, runs the explicit solver through its public API
(:class:`~fibredyn.model.Model`, :class:`~fibredyn.solver.Simulation`, boundary
conditions of :mod:`fibredyn.bc`, contact providers of :mod:`fibredyn.contact`) and
compares one number with a closed-form or semi-analytic reference of
:mod:`.references`. The cases live by physics in :mod:`.beams`, :mod:`.plasticity`
(the solver cases, :data:`CASES`) and :mod:`.contact`, :mod:`.friction`,
:mod:`.bonds`, :mod:`.adhesion` (:data:`CONTACT_CASES`), built from the models of
:mod:`.setups`; :mod:`.harness` holds what they share (:class:`CaseResult`, the probe,
the run cache, one-thread execution, the runner and :func:`format_table`). This module
lists the suite in its order: :func:`run_all` runs it, :func:`main` is the
``fibredyn verify`` command (exit code 1 if any case fails). Cases that read one
simulation share it through a cache (:func:`clear_cache`); the kernels run on one
thread (:func:`single_thread`).

All cases run with the pipeline's defaults (``BeamContact()``, ``RigidPlane()``,
``RigidSphere()`` without damping or tangential settings) unless their module says
otherwise. Units: µm, µs, µg → mN, GPa, nJ; frequencies in MHz, speeds in µm/µs
(= m/s).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict

from .._files import write_json
from . import adhesion, beams, bonds, contact, friction, harness, plasticity
from .harness import CaseResult, Registry, clear_cache, format_table, single_thread

__all__ = ["CASES", "CONTACT_CASES", "CASE_NAMES", "CONTACT_CASE_NAMES", "TOLERANCES",
           "CaseResult", "Registry", "all_cases", "clear_cache", "format_table", "main",
           "run_all", "run_case", "single_thread"]

#: the solver cases, in the order of ``fibredyn verify``
CASES: list[tuple[str, Callable[..., CaseResult]]] = [
    ("axial_wave_speed", beams.case_axial_wave_speed),
    ("axial_wave_front", beams.case_axial_wave_front),
    ("cantilever_frequency", beams.case_cantilever_frequency),
    ("elastica_1", beams.case_elastica_1),
    ("elastica_3", beams.case_elastica_3),
    ("elastica_10", beams.case_elastica_10),
    ("elastica_deposition_damping", beams.case_elastica_deposition_damping),
    ("circle_rollup", beams.case_circle_rollup),
    ("tension_curve", plasticity.case_tension_curve),
    ("tension_break", plasticity.case_tension_break),
    ("plastic_bending_curve", plasticity.case_plastic_bending_curve),
    ("plastic_bending_yield", plasticity.case_plastic_bending_yield),
    ("plastic_bending_plastic", plasticity.case_plastic_bending_plastic),
    ("energy_balance", beams.case_energy_balance),
    ("energy_conservation", beams.case_energy_conservation),
    ("objectivity_static", beams.case_objectivity_static),
    ("objectivity_spin", beams.case_objectivity_spin),
    ("torsion", beams.case_torsion),
    ("axial_patch", beams.case_axial_patch),
]

#: the contact cases, after the solver cases
CONTACT_CASES: list[tuple[str, Callable[..., CaseResult]]] = [
    ("contact_press_reaction", contact.case_press_reaction),
    ("contact_press_penetration", contact.case_press_penetration),
    ("contact_friction_dynamic", friction.case_friction_dynamic),
    ("contact_friction_static", friction.case_friction_static),
    ("contact_collision_energy", contact.case_collision_energy),
    ("contact_sliding_energy", friction.case_sliding_energy),
    ("contact_self_no_false", contact.case_self_no_false),
    ("contact_self_fold", contact.case_self_fold),
    ("contact_parallel_sliding", contact.case_parallel_sliding),
    ("contact_end_to_end", contact.case_end_to_end),
    ("contact_crossing_continuity", contact.case_crossing_continuity),
    ("contact_parallel_continuity", contact.case_parallel_continuity),
    ("contact_stick_across_node", friction.case_stick_across_node),
    ("contact_rigid_plane", contact.case_rigid_plane),
    ("contact_erosion", contact.case_erosion),
    ("contact_bonded_tension", bonds.case_bonded_tension),
    ("contact_bond_normal_peak", bonds.case_bond_normal_peak),
    ("contact_bond_normal_energy", bonds.case_bond_normal_energy),
    ("contact_bond_shear_peak", bonds.case_bond_shear_peak),
    ("contact_bond_shear_energy", bonds.case_bond_shear_energy),
    ("contact_bond_bending_peak", bonds.case_bond_bending_peak),
    ("contact_bond_bending_energy", bonds.case_bond_bending_energy),
    ("contact_bond_twisting_peak", bonds.case_bond_twisting_peak),
    ("contact_bond_twisting_energy", bonds.case_bond_twisting_energy),
    ("contact_bond_mixed_onset", bonds.case_bond_mixed_onset),
    ("contact_bond_mixed_energy", bonds.case_bond_mixed_energy),
    ("contact_capstan_fibre_90", friction.case_capstan_fibre_half_pi),
    ("contact_capstan_fibre_180", friction.case_capstan_fibre_pi),
    ("contact_capstan_sphere_180", friction.case_capstan_sphere),
    ("contact_capstan_paper_180", friction.case_capstan_paper_pi),
    ("contact_capstan_paper_180_short_dt", friction.case_capstan_paper_short_dt),
    ("contact_capstan_stick", friction.case_capstan_stick),
    ("contact_damping_energy", contact.case_damping_energy),
    ("contact_adhesion_pull_off_90", adhesion.case_adhesion_pull_off),
    ("contact_adhesion_pull_off_45", adhesion.case_adhesion_pull_off_45),
]

CASE_NAMES = [n for n, _ in CASES]
CONTACT_CASE_NAMES = [n for n, _ in CONTACT_CASES]
#: pass tolerances of the solver cases (those of the contact cases are in their code)
TOLERANCES: dict[str, float] = {**beams.TOLERANCES, **plasticity.TOLERANCES}


def all_cases() -> list[tuple[str, Callable[..., CaseResult]]]:
    """The solver cases followed by the contact cases: the whole suite."""
    return list(CASES) + list(CONTACT_CASES)


def run_case(name: str, quick: bool = False, cases: Registry | None = None) -> CaseResult:
    """Run one case by name (from ``cases``, default the whole suite) on one Numba
    thread; an exception becomes a failed result naming it."""
    return harness.run_case(name, quick, all_cases() if cases is None else cases)


def run_all(quick: bool = False, names: Sequence[str] | None = None,
            progress: Callable[[CaseResult], None] | None = None,
            cases: Registry | None = None) -> list[CaseResult]:
    """Run every case of ``cases`` (default the solver cases), or those in ``names``,
    and return their results in order."""
    return harness.run_all(quick, names, progress, CASES if cases is None else cases)
def main(argv: Sequence[str] | None = None) -> int:
    """``fibredyn verify [--quick] [--case NAME ...] [--notes] [--json FILE] [--list]``;
    returns 1 if any case fails (an open finding's expected failure aside), else 0."""
    ap = argparse.ArgumentParser(prog="fibredyn verify",
                                 description="Run the solver verification suite.")
    ap.add_argument("--quick", action="store_true", help="coarser, faster settings")
    reg = all_cases()
    names_all = [n for n, _ in reg]
    ap.add_argument("--case", action="append", default=None, metavar="NAME",
                    help=f"run only this case (repeatable); one of {', '.join(names_all)}")
    ap.add_argument("--notes", action="store_true", help="print each case's note")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    args = ap.parse_args(list(argv) if argv is not None else None)
    if args.list:
        for name, fn in reg:
            doc = (fn.__doc__ or "").strip().splitlines()
            print(f"{name:26s} {doc[0] if doc else ''}")
        return 0
    names = args.case
    if names:
        bad = [n for n in names if n not in names_all]
        if bad:
            print(f"unknown case(s) {bad}; allowed: {names_all}", file=sys.stderr)
            return 2
    results = run_all(quick=args.quick, names=names, cases=reg)
    print(format_table(results, notes=args.notes))
    if args.json:
        write_json(args.json, [asdict(r) for r in results])
    return 1 if any(r.counts_as_failure for r in results) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
