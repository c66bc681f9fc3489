"""What the cases are built from: the PAN material, the fibre models (a straight fibre,
a crossed pair), their node lists, the smooth load ramp, the contact forces of a model
in its reference geometry and the contact kernel's penalty stiffness.

Units: µm, µs, µg → mN, GPa, nJ; velocities µm/µs (= m/s); the friction decay DC in
µs/µm (= s/m). Fibres: PAN elastic constants (E = 20.77 GPa, ρ = 1180 kg/m³,
ν = 0.3; Table 1 of the seed paper, ν and ρ assumed, see pan_table1); in the contact
cases diameter D = 0.6 µm and 1 µm elements unless stated. The contact loads
(N = F = 0.01 mN) are typical of fibre–fibre contacts in the paper's networks (a
0.6 µm PAN fibre breaks at ≈ 0.1 mN).
"""

from __future__ import annotations

import numpy as np

from ..contact import beam_contact as _beam_contact
from ..contact.beam_contact import BeamContact
from ..materials import ElastoPlastic
from ..model import Model
from ..solver import CentralDifference, Simulation

E_PAN = 20.77
RHO_PAN = 1.18e-6
NU = 0.3
#: fibre diameter of the contact cases, µm
D = 0.6
#: contact load used by the cases, mN (typical fibre–fibre contact force in a network)
LOAD = 0.01


def pan_elastic() -> ElastoPlastic:
    """Elastic PAN (E_PAN, NU, RHO_PAN)."""
    return ElastoPlastic.elastic(E_PAN, poisson=NU, density=RHO_PAN)


def straight_fibre(L: float, D: float, n: int, material: ElastoPlastic,
                   spacing: np.ndarray | None = None) -> Model:
    """A straight fibre along +x from the origin, ``n`` equal elements (or nodes at
    the abscissae ``spacing``)."""
    m = Model()
    if spacing is None:
        m.add_fibre(np.array([[0.0, 0.0, 0.0], [L, 0.0, 0.0]]), D, material,
                    element_length=L / n)
    else:
        pts = np.zeros((len(spacing), 3))
        pts[:, 0] = spacing
        m.add_fibre(pts, D, material)
    return m


def penalty_stiffness(contact: BeamContact, sim: Simulation, i: int, j: int) -> float:
    """Normal penalty stiffness (mN/µm) of the element pair (i, j) as the contact
    kernel computes it: ``base·penalty_scale·m_i m_j/(m_i + m_j)/dt²``, m = half
    element mass (after mass scaling); ``contact`` must have been set up by a run."""
    base = _beam_contact.PENALTY_BASE
    mi, mj = float(contact.m_el[i]), float(contact.m_el[j])
    return base * contact.penalty_scale * mi * mj / ((mi + mj) * sim.dt**2)


def smooth(t: float, t0: float, t1: float) -> float:
    """0 before t0, 1 after t1, C¹ smoothstep between."""
    s = min(max((t - t0) / (t1 - t0), 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def total_fn(sim: Simulation) -> float:
    """Sum of the normal forces of the active beam contacts (first provider), mN."""
    return float(sim.contact[0].contacts()["fn"].sum())


def crossed_pair(xc: float = 0.2, gap: float = 0.0, length_a: float = 7.0,
                 length_b: float = 7.0, element: float = 1.0) -> Model:
    """Fibre A along x (centred at the origin, y = 0) and fibre B along z at x = ``xc``
    above it, axis distance ``D + gap``. With 1 µm elements and length 7 µm, A's nodes
    are at x = ±0.5, ±1.5, …: ``xc = 0.2`` is at 70 % of A's middle element."""
    mat = pan_elastic()
    m = Model()
    ha, hb = 0.5 * length_a, 0.5 * length_b
    m.add_fibre(np.array([[-ha, 0.0, 0.0], [ha, 0.0, 0.0]]), D, mat, element_length=element)
    m.add_fibre(np.array([[xc, D + gap, -hb], [xc, D + gap, hb]]), D, mat,
                element_length=element)
    return m


def fibre_nodes(m: Model, f: int) -> np.ndarray:
    """The node indices of fibre ``f`` of ``m``."""
    return np.arange(m.fibre_nodes[f], m.fibre_nodes[f + 1])


def contact_forces(model: Model, contact: BeamContact) -> tuple[np.ndarray, BeamContact]:
    """Contact forces (N, 6) of a model in its reference geometry (one evaluation)."""
    sim = Simulation(model, CentralDifference(), contact=[contact], failure=False)
    sim.state.f_con[:] = 0.0
    contact.compute(sim)
    return sim.state.f_con.copy(), contact
