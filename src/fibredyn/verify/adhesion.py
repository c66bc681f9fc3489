"""Adhesion cases: the pull-off force of adhesive crossed fibres (W = 0.1 J/m², at 90°
and 45°) against the DMT force of crossed cylinders."""

from __future__ import annotations

import math

import numpy as np

from ..bc import Fixed, NodalMotion
from ..contact.beam_contact import BeamContact
from ..model import Model
from ..solver import CentralDifference, Simulation
from ..units import J_PER_M2
from .harness import CaseResult, Probe, cached, result
from .references import dmt_pull_off_crossed
from .setups import D, fibre_nodes, pan_elastic, smooth

# ---------------------------------------------------------------------------- adhesion
#: work of adhesion of the adhesion cases, J/m² (polymer surfaces: W = 2γ ≈ 0.06–0.1)
ADHESION_W = 0.1
#: pulling speed of the adhesion cases, µm/µs (= m/s), full and quick run
ADHESION_V = (0.005, 0.01)


def adhesive_crossing(angle_deg: float = 90.0, length: float = 7.0) -> Model:
    """Fibre A along x (centred at the origin, y = 0) and fibre B crossing it at
    ``angle_deg`` in the x–z plane, its axis D above A's (touching), through
    (0.2, D, 0) (70 % of A's middle element)."""
    mat = pan_elastic()
    m = Model()
    h = 0.5 * length
    th = math.radians(angle_deg)
    u = np.array([math.cos(th), 0.0, math.sin(th)])
    c = np.array([0.2, D, 0.0])
    m.add_fibre(np.array([[-h, 0.0, 0.0], [h, 0.0, 0.0]]), D, mat, element_length=1.0)
    m.add_fibre(np.array([c - h * u, c + h * u]), D, mat, element_length=1.0)
    return m


def _adhesion_run(angle_deg: float, quick: bool, penalty_scale: float = 1.0) -> dict:
    """Two clamped–clamped crossed fibres in adhesive contact (contact defaults of the
    pipeline, work of adhesion ADHESION_W): A's ends fixed; B's ends held in x, z and
    all rotations, at rest for 0.3 µs (the adhesion pulls the fibres into contact),
    then pulled off in +y at ADHESION_V (smooth start over 0.2 µs) until 0.02–0.03 µm
    past contact. Mass damping 100/µs settles the start; the pull-off force is A's
    support reaction (A moves at about v/2, so its damping force is ≈ 0.1 % of it)."""
    model = adhesive_crossing(angle_deg)
    a = fibre_nodes(model, 0)
    b = fibre_nodes(model, 1)
    contact = BeamContact(work_of_adhesion=ADHESION_W * J_PER_M2, penalty_scale=penalty_scale)
    v = ADHESION_V[1] if quick else ADHESION_V[0]
    t_set, t_ramp = 0.3, 0.2
    travel = 0.02 if quick else 0.03

    def vel(t: float) -> float:
        return v * smooth(t, t_set, t_set + t_ramp)

    probe = Probe(lambda s: (s.state.t, float(s.contact[0].contacts()["fn"].min())
                              if s.contact[0].n_active else 0.0,
                              s.contact[0].adhesion_energy), every=5)
    sim = Simulation(
        model, CentralDifference(damping=100.0), contact=[contact],
        constraints=[Fixed([a[0], a[-1]], name="A"),
                     NodalMotion([b[0], b[-1]], dofs=("x", "z", "rx", "ry", "rz"), name="B"),
                     NodalMotion([b[0], b[-1]], dofs="y", velocity=vel, name="pull")],
        failure=False, history_every=5, outputs=[probe])
    sim.run(t_end=t_set + t_ramp + travel / v)
    h = sim.histories()
    pv = probe.arrays()[1]
    pulling = h["time"] > t_set
    k = int(np.argmax(np.abs(h["A.fy"]) * pulling))
    held = pv[:, 0] <= t_set
    return {"peak_support_force": float(abs(h["A.fy"][k])), "t_peak": float(h["time"][k]),
            "peak_pull_force": float(np.max(h["pull.fy"][pulling])),
            "peak_contact_tension": float(-pv[pv[:, 0] > t_set, 1].min()),
            "adhesion_energy_held": float(pv[held, 2][-1]),
            "contacts_at_end": int(contact.n_active), "energy_error": sim.energy_error(),
            "dt": sim.dt, "steps": int(sim.state.step), "v": v}


def _adhesion_case(name: str, angle_deg: float, quick: bool) -> CaseResult:
    r = cached(("adhesion", angle_deg, quick), lambda: _adhesion_run(angle_deg, quick))
    ref = dmt_pull_off_crossed(ADHESION_W * J_PER_M2, 0.5 * D, 0.5 * D, math.radians(angle_deg))
    ok = r["contacts_at_end"] == 0 and r["energy_error"] < 0.01
    return result(name, ref, r["peak_support_force"], 0.05,
                   f"W = {ADHESION_W} J/m², fibres at {angle_deg:g}°, pulled at {r['v']} m/s: "
                   f"peak support force {r['peak_support_force']:.5g} mN (pulled ends "
                   f"{r['peak_pull_force']:.5g} mN, contact tension "
                   f"{r['peak_contact_tension']:.5g} mN) vs DMT {ref:.5g} mN; separated at the "
                   f"end: {r['contacts_at_end'] == 0}; energy error {r['energy_error']:.2g}",
                   passed=ok, unit="mN", **r)


def case_adhesion_pull_off(quick: bool = False) -> CaseResult:
    """Two PAN fibres (D = 0.6 µm) crossing at 90° with W = 0.1 J/m², pulled apart
    quasi-statically: the largest force is the DMT pull-off force of crossed cylinders
    2π W √(R_i R_j) (:func:`fibredyn.verify.references.dmt_pull_off_crossed`)."""
    return _adhesion_case("contact_adhesion_pull_off_90", 90.0, quick)


def case_adhesion_pull_off_45(quick: bool = False) -> CaseResult:
    """As :func:`case_adhesion_pull_off`, the fibres crossing at 45°: 2π W √(R_i R_j)/sin 45°."""
    return _adhesion_case("contact_adhesion_pull_off_45", 45.0, quick)
