"""Contact of beams with a moving rigid body (issue 3): a sphere indents a fibre."""

from __future__ import annotations

import numpy as np
import pytest

from fibredyn import (
    CentralDifference,
    ElastoPlastic,
    Fixed,
    Friction,
    Model,
    RigidSphere,
    Simulation,
)


def _indent(friction):
    m = Model()
    m.add_fibre(np.array([[0, 0, 0], [40.0, 0, 0]]), 0.6, ElastoPlastic.elastic(20.77),
                element_length=1.0)
    ends = [0, m.n_nodes - 1]
    R = 3.0
    v = -0.5  # µm/µs downwards
    sph = RigidSphere(centre=(20.3, 0.3 + R + 0.05, 0.0), radius=R, velocity=(0, v, 0),
                      friction=friction)
    sim = Simulation(m, CentralDifference(damping=2.0), contact=[sph],
                     constraints=[Fixed(ends, name="supports")], failure=False,
                     history_every=50)
    sim.run(t_end=2.0)  # 1 µm of indentation
    return sim, sph


@pytest.mark.parametrize("friction", [None, Friction()])
def test_sphere_indents_fibre_with_equal_reactions(friction):
    sim, sph = _indent(friction)
    h = sim.histories()
    # the fibre is pushed down: the sphere feels the fibre pushing it up ...
    assert sph.force[1] > 0 and sph.n_active > 0
    # ... and the supports carry what the sphere applies (quasi-static, damped)
    assert h["supports.fy"][-1] == pytest.approx(sph.force[1], rel=0.05)
    # the mid-span has come down with the sphere
    mid = sim.model.n_nodes // 2
    assert sim.state.x[mid, 1] < -0.5
    # the energy balance includes the sphere's work
    assert sim.energy_error() < 0.05


def test_bad_sphere_input():
    with pytest.raises(ValueError, match="sphere.radius"):
        RigidSphere((0, 0, 0), -1.0)
    with pytest.raises(ValueError, match="sphere"):
        RigidSphere((0, 0), 1.0)
