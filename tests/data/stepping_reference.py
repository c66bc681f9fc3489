"""Three small runs through the public Simulation API that exercise every part of a
step: a tensile test (clamped and moving rigid bodies, a displacement history given as a
Python callable, contact, plasticity and erosion), a deposition-like run (nodal motions
with displacement histories, a constraint released by ``until``, point loads with a
history, a frictional rigid plane, contact, damping) and a relaxation (kinetic damping,
a rigid body with free DOFs, a constant load).

``python tests/data/stepping_reference.py`` writes ``stepping_reference.npz`` next to
this file. The stored file was made with the code of main at commit c00d7d3 (the
damped contact of issue 12 merged; its solver and integrator are those of 2760393,
before the fused step kernel), on 2026-12-16 with 2 Numba threads, by::

    git worktree add /tmp/ref c00d7d3 && cp tests/data/stepping_reference.py /tmp/ref/tests/data/
    cd /tmp/ref && PYTHONPATH=/tmp/ref/src python3 tests/data/stepping_reference.py

``tests/test_stepping_reference.py`` runs the same scenarios with the current code and
compares every history and the final state. The contacts are built by :func:`_contact`
with the friction moments of that code (every moment, ``friction_moments="full"``, the
default until 2026-12-24); with the code of c00d7d3, which has no such argument, it
builds them with the defaults, which were those.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

#: five fibres across a 30 µm × 30 µm cell (x–z), stacked in y 0.7 µm apart (d = 0.6 µm)
FIBRES = [((0.0, 4.0), (30.0, 22.0)), ((0.0, 25.0), (30.0, 6.0)), ((0.0, 12.0), (30.0, 14.0)),
          ((2.0, 0.0), (20.0, 30.0)), ((28.0, 0.0), (9.0, 30.0))]
CELL = 30.0


def _contact():
    """The beam contact of the reference runs: every friction moment (see above)."""
    from fibredyn import BeamContact

    try:
        return BeamContact(friction_moments="full")
    except TypeError:  # the code that made the stored file
        return BeamContact()


def _model(material):
    from fibredyn import Model

    m = Model()
    for k, ((x0, z0), (x1, z1)) in enumerate(FIBRES):
        s = np.linspace(0.0, 1.0, 31)
        pts = np.stack([x0 + (x1 - x0) * s, np.full_like(s, 0.7 * k),
                        z0 + (z1 - z0) * s + 0.8 * np.sin(3.0 * s + k)], 1)
        m.add_fibre(pts, 0.6, material, element_length=2.0)
    return m


def tensile() -> dict[str, np.ndarray]:
    from fibredyn import RigidBody, Simulation
    from fibredyn.materials import ElastoPlastic
    from fibredyn.solver import CentralDifference

    # a soft-yielding, early-failing material so that a short run yields and breaks
    mat = ElastoPlastic("weak", 20.77, yield_stress=0.1, hardening_table=[(0.0, 0.1), (1.0, 0.2)],
                        failure_strain=0.08)
    model = _model(mat)
    ends = model.fibre_end_nodes().ravel()
    right = model.x0[ends, 0] >= 0.5 * CELL
    left, right = ends[~right], ends[right]
    v = 10.0

    def u(t: float) -> float:
        return v * t * t / 2.0 if t < 1.0 else v * (t - 0.5)

    cons = [RigidBody.clamped(left, name="left"),
            RigidBody(right, prescribed={d: 0.0 for d in range(1, 6)}, displacement={0: u},
                      name="right")]
    sim = Simulation(model, CentralDifference(safety=0.8), contact=[_contact()],
                     constraints=cons, history_every=25)
    sim.run(n_steps=2500)
    return _pack(sim)


def deposition() -> dict[str, np.ndarray]:
    from fibredyn import NodalMotion, PointLoad, RigidPlane, Simulation
    from fibredyn.contact.beam_contact import Friction
    from fibredyn.materials import pan_table1
    from fibredyn.solver import CentralDifference

    model = _model(pan_table1())
    ends = model.fibre_end_nodes()
    y_sub = float(model.x0[:, 1].min()) - 1.0
    cons = []
    loads = []
    for f in range(model.n_fibres):
        for k, e in enumerate(ends[f]):
            cons.append(NodalMotion([e], dofs="x", name=f"side_{f}_{k}"))
            drop = float(model.x0[e, 1] - y_sub) * 0.5

            def lower(t: float, d: float = drop) -> float:
                return -min(d, 5.0 * t)
            cons.append(NodalMotion([e], dofs="y", displacement=lower, name=f"end_{f}_{k}"))
        interior = np.arange(model.fibre_nodes[f] + 1, model.fibre_nodes[f + 1] - 1)
        if f >= 3:
            cons.append(NodalMotion(interior, dofs="all", name=f"wait_{f}", until=0.3 * f))

        def hist(t: float, f: int = f) -> float:
            return 1.0 if t >= 0.2 * f else 0.0
        loads.append(PointLoad(interior, "y", -2e-4, history=hist, name=f"pull_{f}"))
    sim = Simulation(model, CentralDifference(damping=0.5, safety=0.9),
                     contact=[_contact(),
                              RigidPlane(point=(0.0, y_sub, 0.0), friction=Friction())],
                     constraints=cons, loads=loads, failure=False, history_every=20)
    sim.run(n_steps=2000)
    return _pack(sim)


def relaxation() -> dict[str, np.ndarray]:
    from fibredyn import Model, PointLoad, RigidBody, Simulation
    from fibredyn.bc import Fixed
    from fibredyn.materials import pan_table1
    from fibredyn.solver import CentralDifference

    m = Model()
    for k in range(3):
        s = np.linspace(0.0, 12.0, 7)
        pts = np.stack([s, 0.5 * np.sin(0.4 * s + k), np.full_like(s, 2.0 * k)], 1)
        m.add_fibre(pts, 0.3, pan_table1(), element_length=2.0)
    ends = m.fibre_end_nodes()
    cons = [Fixed(ends[:, 0], name="root"),
            RigidBody(ends[:, 1], prescribed={"y": 0.05}, name="block")]
    mid = np.array([(m.fibre_nodes[f] + m.fibre_nodes[f + 1]) // 2 for f in range(m.n_fibres)])
    sim = Simulation(m, CentralDifference(kinetic_damping=True, safety=0.9), constraints=cons,
                     loads=[PointLoad(mid, "z", 1e-3, name="push")], failure=False,
                     history_every=10)
    sim.run(n_steps=1500)
    return _pack(sim)


SCENARIOS = {"tensile": tensile, "deposition": deposition, "relaxation": relaxation}


def _pack(sim) -> dict[str, np.ndarray]:
    out = {f"h_{k}": v for k, v in sim.histories().items()}
    s = sim.state
    out.update({"x": s.x, "v": s.v, "R": s.R, "w": s.w, "f_int": s.f_int,
                "f_con": s.f_con, "react": s.react, "active": s.es["active"],
                "n_breaks": np.array(len(sim.breaks))})
    return out


def main() -> None:
    data = {}
    for name, fn in SCENARIOS.items():
        for k, v in fn().items():
            data[f"{name}/{k}"] = v
        print(name, "done", file=sys.stderr)
    np.savez_compressed(Path(__file__).with_name("stepping_reference.npz"), **data)


if __name__ == "__main__":
    main()
