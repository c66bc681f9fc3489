"""Checkpoint and resume (issue 7): a killed run resumed from its checkpoint gives the
same curve as an uninterrupted run; corrupted checkpoints give clean errors."""

from __future__ import annotations

import numpy as np
import pytest

from fibredyn.io.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from fibredyn.materials import pan_table1
from fibredyn.procedures.tensile import TensileOptions, tensile_test


class Killed(Exception):
    pass


@pytest.fixture(scope="module")
def network(deposited_40um_6fibres):
    """A deposited 6-fibre network (tests/conftest.py: stored, not redeposited)."""
    return deposited_40um_6fibres


def test_resume_matches_uninterrupted(network, tmp_path):
    opt = TensileOptions(max_strain=1.0, output_points=120)
    ref = tensile_test(network, [pan_table1()], opt)
    assert ref.summary["n_breaks"] >= 1  # the interval covers fibre breaks
    ck = tmp_path / "run.ckpt.npz"
    t_total = ref.curve["time_us"][-1]

    def killer(sim, row):
        if sim.state.t > 0.6 * t_total:
            raise Killed()

    with pytest.raises(Killed):
        tensile_test(network, [pan_table1()], opt, on_output=killer, checkpoint=ck,
                     checkpoint_every=0.1 * t_total)
    assert ck.exists()
    arr, meta = load_checkpoint(ck)
    assert 0.4 * t_total < meta["t"] <= 0.7 * t_total
    res = tensile_test(network, [pan_table1()], opt, checkpoint=ck,
                       checkpoint_every=0.1 * t_total, resume=True)
    for k in ("strain", "force_mN", "breaks", "kinetic_nJ", "hermans"):
        np.testing.assert_allclose(res.curve[k], ref.curve[k], rtol=1e-9, atol=1e-12)
    assert res.summary["n_breaks"] == ref.summary["n_breaks"]
    assert [b["element"] for b in res.breaks] == [b["element"] for b in ref.breaks]
    assert len(res.snapshots) == len(ref.snapshots)


def test_corrupted_checkpoints(tmp_path):
    good = tmp_path / "good.npz"
    save_checkpoint(good, {"x": np.zeros(3)}, {"t": 1.0})
    arr, meta = load_checkpoint(good)
    assert meta["t"] == 1.0
    data = good.read_bytes()
    (tmp_path / "trunc.npz").write_bytes(data[: len(data) // 2])
    (tmp_path / "garbage.npz").write_bytes(b"not a zip at all" * 10)
    np.savez(tmp_path / "other.npz", x=np.zeros(2))
    for name in ("trunc.npz", "garbage.npz", "other.npz", "missing.npz"):
        with pytest.raises(CheckpointError, match="checkpoint"):
            load_checkpoint(tmp_path / name)
    # an object array (would need pickle) is refused on write and on read
    with pytest.raises(TypeError):
        save_checkpoint(tmp_path / "obj.npz", {"o": np.array([{}], dtype=object)}, {})
    np.savez(tmp_path / "pickled.npz", __meta__=np.array([{"a": 1}], dtype=object))
    with pytest.raises(CheckpointError):
        load_checkpoint(tmp_path / "pickled.npz")
