"""Ctrl-C is never lost, even when it lands in a callback from C (where Python can only
print "Exception ignored" and go on: Numba's cache writer is such a callback)."""
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import ctypes, os, signal, sys
    from fibredyn import interrupt
    interrupt.install()
    CB = ctypes.CFUNCTYPE(None)
    def cb():
        os.kill(os.getpid(), signal.SIGINT)   # the handler runs inside the callback
        for _ in range(1000):
            pass
    CB(cb)()
    print("swallowed:", interrupt.requested(), flush=True)
    try:
        interrupt.check()
    except KeyboardInterrupt:
        print("raised at the safe point", flush=True)
        sys.exit(130)
    sys.exit(0)
""")


def test_interrupt_in_c_callback_is_raised_at_the_next_safe_point():
    p = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 130, p.stderr
    assert "swallowed: True" in p.stdout and "raised at the safe point" in p.stdout
    assert "Exception ignored" not in p.stderr and "Traceback" not in p.stderr, p.stderr


def test_without_install_python_swallows_it():
    """The control: the same script without install() loses the interrupt (Python's
    own handler set explicitly: a process started in the background of a
    non-interactive shell inherits SIGINT ignored, and then nothing is raised at all)."""
    script = SCRIPT.replace("interrupt.install()",
                            "signal.signal(signal.SIGINT, signal.default_int_handler)")
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0 and "swallowed: False" in p.stdout
    assert "Exception ignored" in p.stderr


def test_step_loop_stops_on_a_recorded_request(monkeypatch):
    """Simulation.run raises at the next step once a request is recorded."""
    import numpy as np
    import pytest

    from fibredyn import interrupt
    from fibredyn.bc import Fixed
    from fibredyn.materials import ElastoPlastic
    from fibredyn.model import Model
    from fibredyn.solver import CentralDifference, Simulation

    m = Model()
    m.add_fibre(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]]), 0.5,
                ElastoPlastic.pan_table1(), element_length=2.5)
    sim = Simulation(m, CentralDifference(), constraints=[Fixed([0])])
    sim.run(n_steps=5)
    monkeypatch.setattr(interrupt, "_requested", True)
    with pytest.raises(KeyboardInterrupt):
        sim.run(n_steps=5)
    assert sim.state.step == 6  # stopped after the first step of the second call
    interrupt.reset()
    sim.run(n_steps=5)
    assert sim.state.step == 11


HALF_BUILT = textwrap.dedent("""
    import os, signal, sys
    from fibredyn import interrupt
    interrupt.install()
    # a class defined as if in llvmlite/binding/ffi.py (or elsewhere: argv[1]) whose
    # __del__ fails, as an llvmlite object does when Ctrl-C cut its __init__ short
    src = "class Half:\\n    def __del__(self):\\n        self.missing\\n"
    ns = {}
    exec(compile(src, sys.argv[1], "exec"), ns)
    keep = ns["Half"]()          # collected at interpreter shutdown
    if sys.argv[2] == "interrupt":
        try:
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(10**6):
                pass
        except KeyboardInterrupt:
            interrupt.reset()    # what the command line does after reporting it
    print("done", flush=True)
""")


def _half_built(where, interrupt_first):
    p = subprocess.run([sys.executable, "-c", HALF_BUILT, where,
                        "interrupt" if interrupt_first else "no"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "done" in p.stdout, p.stderr
    return p.stderr


def test_half_built_llvmlite_object_after_ctrl_c_prints_nothing():
    """The CI failure of 2026-12-24: Ctrl-C inside llvmlite's PipelineTuningOptions()
    left it without _as_parameter_, and its __del__ printed a traceback at exit."""
    err = _half_built("/site-packages/llvmlite/binding/ffi.py", True)
    assert "Traceback" not in err and "Exception ignored" not in err, err


def test_other_unraisable_errors_still_print():
    """Controls: the same failure elsewhere, or in llvmlite without an interrupt."""
    assert "AttributeError" in _half_built("/site-packages/mine/thing.py", True)
    assert "AttributeError" in _half_built("/site-packages/llvmlite/binding/ffi.py", False)
