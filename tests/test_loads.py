"""The test's loads as frame strategies (procedures/loads.py)."""

from __future__ import annotations

import numpy as np
import pytest

from fibredyn.config import CaseConfig
from fibredyn.model import Model
from fibredyn.procedures.frame import Frame
from fibredyn.procedures.loads import LOADS, load_named
from fibredyn.procedures.tensile import TestConfig


@pytest.fixture(scope="module")
def model():
    cfg = CaseConfig.smoke()
    return Model.from_network(cfg.generate_network(), cfg.to_materials())


def test_every_configurable_load_has_a_strategy():
    assert set(LOADS) == set(TestConfig.model_fields["load"].annotation.__args__)
    with pytest.raises(ValueError, match="test.load = 'torsion'"):
        load_named("torsion")


@pytest.mark.parametrize("name", ["tension", "shear", "biaxial"])
def test_layout_ties_every_end_once_and_moves_along_its_axis(model, name):
    frame = Frame.of((40.0, 40.0), "x", (0.0, 0.0))
    lay = load_named(name).layout(model, model.x0, frame, "x", (0.0, 0.0))
    tied = np.concatenate(list(lay.sides.values()))
    assert np.array_equal(np.sort(tied), np.sort(model.fibre_end_nodes().ravel()))
    assert set(lay.fixed).isdisjoint(lay.movers) and set(lay.fixed) | set(lay.movers) \
        == set(lay.sides)
    main = lay.movers[lay.main]
    expect = {"tension": frame.d, "shear": frame.t, "biaxial": frame.d}[name]
    np.testing.assert_array_equal(main, expect)
    assert lay.lengths[lay.main] == pytest.approx(40.0)
    fixed, moving = lay.halves()
    assert fixed.size + moving.size == tied.size
    assert (lay.extra != []) == (name == "biaxial")
