"""Property-based: random and mutated network / checkpoint / keyword files end in a
clean error or a valid load, never a crash or code execution (issue 7)."""

from __future__ import annotations

import io

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fibredyn.io.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from fibredyn.io.lsdyna import KeywordError, read_keyword, write_keyword
from fibredyn.io.network_file import NetworkFileError, load_network, save_network
from fibredyn.materials import pan_table1
from fibredyn.network.generate import generate_network

NET = generate_network(cell=(20.0, 20.0), n_fibres=3, element_length=2.0, seed=1)


def _good_bytes(tmp_path_factory, kind):
    d = tmp_path_factory.mktemp(kind)
    p = d / f"good.{kind}"
    if kind == "npz":
        save_network(p, NET)
    elif kind == "ckpt":
        save_checkpoint(p, {"x": np.arange(6.0)}, {"t": 1.0})
    else:
        write_keyword(p, NET, [pan_table1()])
    return p.read_bytes()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_mutated_files_fail_cleanly(tmp_path_factory, data):
    for kind, loader, err in (("npz", load_network, NetworkFileError),
                              ("ckpt", load_checkpoint, CheckpointError),
                              ("k", read_keyword, KeywordError)):
        good = _good_bytes(tmp_path_factory, kind)
        mode = data.draw(st.sampled_from(["truncate", "flip", "random", "splice"]))
        b = bytearray(good)
        if mode == "truncate":
            b = b[: data.draw(st.integers(0, len(b)))]
        elif mode == "flip":
            for _ in range(data.draw(st.integers(1, 20))):
                i = data.draw(st.integers(0, len(b) - 1))
                b[i] = data.draw(st.integers(0, 255))
        elif mode == "random":
            b = bytearray(data.draw(st.binary(max_size=2000)))
        else:
            i = data.draw(st.integers(0, len(b)))
            b = b[:i] + data.draw(st.binary(max_size=200)) + b[i:]
        p = tmp_path_factory.mktemp("bad") / f"bad.{kind}"
        p.write_bytes(bytes(b))
        try:
            loader(p)
        except err:
            pass  # a clean, named error


def test_pickle_payload_never_loaded(tmp_path):
    class Boom:
        def __reduce__(self):
            return (print, ("EXECUTED",))
    buf = io.BytesIO()
    np.savez(buf, points=np.array([Boom()], dtype=object))
    p = tmp_path / "evil.npz"
    p.write_bytes(buf.getvalue())
    try:
        load_network(p)
    except NetworkFileError:
        pass
    else:  # pragma: no cover
        raise AssertionError("a pickle-bearing file was accepted")
