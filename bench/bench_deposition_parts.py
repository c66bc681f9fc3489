"""Where the active-set deposition's time goes, and two source trees compared
(docs/performance.md "Where a deposition step goes").

``split``: the paper's sequential deposition of ``--fibres`` fibres in the 100 µm cell
(seed 0, one thread), each run in a fresh process of one of ``--trees`` (a ``src``
folder; the trees alternate as ``--order`` says, e.g. ``ABBAAB``), timed from inside:
the wall time, the time in the compiled blocks (``run_steps``), in the sub-model
builds (``ActiveSetDeposition._build``) and the rest; ``--upto N`` stops after the
stage that reaches fibre N. A shared machine moves a run's speed by ±20–40 %, so the
ratios to the compiled blocks (the same code in both trees unless the kernels
changed) carry a comparison better than the wall times.

``parts``: one step of a mid-deposition sub-model (build ``--build`` of the 100-fibre
deposition) and of case 2's tensile test (at step ``--test-step``), each force family
and integration kernel timed alone on that state (µs per call) through its Python entry
point: ``BeamForces.compute``, each provider's ``compute`` (after a fill of ``f_con``),
``velocity_update``, ``energy_increments``, ``update_rotations``. Inside the compiled
blocks the same kernels run in one call per block (``run_steps``, which calls the
providers' compiled steps, not their ``compute``), so each figure carries one
Python-to-Numba call (a few µs) that the block does not pay: the small parts (the
substrate, the collector pull) are upper bounds. The beam forces are repeated at the
same positions, so after the first call no section point flows (the elasto-plastic
cost of flowing points is ``bench_elements.py``'s). ``step_in_blocks`` is the step as
runs take it. ``bench_tensile.py`` splits the compiled step itself.

Run::

    python bench/bench_deposition_parts.py split --trees /tmp/old/src src --order ABBAAB
    python bench/bench_deposition_parts.py parts

(``git worktree add /tmp/old COMMIT`` makes an old tree — the docs' baseline is
11cf249; run each tree once before timing it, so that its Numba cache is warm; a
tree whose ``src`` does not hold fibredyn stops the benchmark.)
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path


def _case(n_fibres: int):
    from fibredyn.config import CaseConfig, apply_overrides

    return apply_overrides(CaseConfig.paper_case(2), {"network.n_fibres": n_fibres,
                                                      "network.seed": 0})


def split_one(n_fibres: int, upto: int | None) -> dict:
    """One deposition in this process, timed by wrappers (see the module doc)."""
    import numba

    numba.set_num_threads(1)
    import fibredyn.solver as solver
    from fibredyn.procedures import active_set
    from fibredyn.procedures.deposit import deposit

    acc = {"blocks_s": 0.0, "blocks": 0, "builds_s": 0.0, "builds": 0}
    run_steps = solver.run_steps

    def timed_steps(*a, **k):
        t = time.perf_counter()
        r = run_steps(*a, **k)
        acc["blocks_s"] += time.perf_counter() - t
        acc["blocks"] += 1
        return r

    solver.run_steps = timed_steps
    build = active_set.ActiveSetDeposition._build

    def timed_build(self, act):
        t = time.perf_counter()
        r = build(self, act)
        acc["builds_s"] += time.perf_counter() - t
        acc["builds"] += 1
        return r

    active_set.ActiveSetDeposition._build = timed_build  # type: ignore[method-assign]
    cfg = _case(n_fibres)
    net = cfg.generate_network()
    seen = {"fibres": 0, "steps": 0}

    class _Stop(Exception):
        pass

    def on_stage(rec: dict) -> None:
        seen["fibres"] += len(rec["fibres"])
        seen["steps"] = rec["steps"]
        if upto is not None and seen["fibres"] >= upto:
            raise _Stop

    t0 = time.perf_counter()
    try:
        dep = deposit(net, cfg.to_materials(), cfg.to_deposition_options(), on_stage=on_stage)
        seen["steps"], contacts = int(dep.n_steps), int(dep.n_contacts)
    except _Stop:
        contacts = None
    wall = time.perf_counter() - t0
    import fibredyn

    return {"fibredyn": fibredyn.__file__, "fibres": n_fibres, "to_fibre": seen["fibres"],
            "wall_s": wall,
            "steps": seen["steps"], "contacts": contacts, **acc,
            "rest_s": wall - acc["blocks_s"] - acc["builds_s"]}


def _timeit(f, n: int = 300) -> float:
    f()
    t = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - t) / n * 1e6


def _step_parts(sim) -> dict:
    """µs per call of each part of a step of ``sim``, on its current state (the
    state is changed: the simulation is thrown away afterwards)."""
    import fibredyn._integrator_kernels as K

    s, integ, dt = sim.state, sim.integrator, sim.dt
    f = s.f_int.copy()
    out = {"beam_forces": _timeit(lambda: sim.beams.compute(s.x, s.R, s.es, f))}
    for c in sim.contact:
        out[type(c).__name__] = _timeit(lambda c=c: (s.f_con.fill(0.0), c.compute(sim)))
    v, w, v0, w0, react = s.v.copy(), s.w.copy(), sim._v0.copy(), sim._w0.copy(), s.react.copy()
    out["velocity_update"] = _timeit(lambda: K.velocity_update(
        v, w, s.f_int, s.f_con, s.f_ext, sim.m, sim.J, dt, integ.damping,
        integ.local_damping, v0, w0))
    out["energy_increments"] = _timeit(lambda: K.energy_increments(
        v0, w0, v, w, s.f_int, s.f_con, s.f_ext, sim.m, sim.J, dt, integ.damping,
        integ.local_damping, sim.cmask, react))
    R = s.R.copy()
    out["update_rotations"] = _timeit(lambda: K.update_rotations(R, w, dt))
    t = time.perf_counter()
    sim.run(n_steps=2000)
    out["step_in_blocks"] = (time.perf_counter() - t) / 2000 * 1e6
    return {k: round(v, 1) for k, v in out.items()}


def parts(build_no: int, test_step: int) -> dict:
    import numba

    numba.set_num_threads(1)
    import fibredyn.solver as solver
    from fibredyn.config import CaseConfig
    from fibredyn.procedures import active_set
    from fibredyn.procedures.deposit import deposit
    from fibredyn.procedures.tensile import tensile_test

    class _Stop(Exception):
        pass

    grab: dict = {}
    build = active_set.ActiveSetDeposition._build

    def grab_build(self, act):
        r = build(self, act)
        if self.n_builds == build_no:
            grab["b"] = r
            raise _Stop
        return r

    active_set.ActiveSetDeposition._build = grab_build  # type: ignore[method-assign]
    cfg = _case(100)
    try:
        deposit(cfg.generate_network(), cfg.to_materials(), cfg.to_deposition_options())
    except _Stop:
        pass
    active_set.ActiveSetDeposition._build = build  # type: ignore[method-assign]
    b = grab["b"]
    sim = b["sim"]
    sim.run(n_steps=200)
    skipped = sim.beams.skipped
    res = {"deposition_sub_model": {
        "build": build_no, "nodes": sim.model.n_nodes, "elements": sim.model.n_elements,
        "awake_nodes": int(b["act"].size),
        "elements_left_out": 0 if skipped is None else int(skipped.sum()),
        "us_per_call": _step_parts(sim)}}
    cfg = CaseConfig()
    dep = deposit(cfg.generate_network(), cfg.to_materials(), cfg.to_deposition_options())
    run = solver.Simulation.run

    def grab_run(self, *a, **k):
        grab["sim"] = self
        run(self, n_steps=test_step)
        raise _Stop

    solver.Simulation.run = grab_run  # type: ignore[method-assign]
    try:
        tensile_test(dep.network, cfg.to_materials(), cfg.to_tensile_options(()))
    except _Stop:
        pass
    solver.Simulation.run = run  # type: ignore[method-assign]
    sim = grab["sim"]
    res["case2_test"] = {"step": test_step, "elements": sim.model.n_elements,
                         "yielded": int(sim.state.es["yielded"].sum()),
                         "us_per_call": _step_parts(sim)}
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=["split", "parts"])
    ap.add_argument("--trees", nargs="+", default=["src"],
                    help="src folders, named A, B, … in this order")
    ap.add_argument("--order", default=None, help="run order of the trees, e.g. ABBAAB")
    ap.add_argument("--fibres", type=int, default=100)
    ap.add_argument("--upto", type=int, default=None, help="stop after fibre N")
    ap.add_argument("--build", type=int, default=1000, help="parts: the sub-model build")
    ap.add_argument("--test-step", type=int, default=6000, help="parts: the test step")
    ap.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.what == "parts":
        print(json.dumps(parts(a.build, a.test_step), indent=1))
        return
    if a.one:
        print(json.dumps(split_one(a.fibres, a.upto)))
        return
    names = {chr(65 + i): str(Path(t).resolve()) for i, t in enumerate(a.trees)}
    order = a.order or "".join(names)
    print(f"# {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC, {platform.node()}, "
          f"{os.cpu_count()} CPUs; trees {names}")
    for name in order:
        load = open("/proc/loadavg").read().split()[0] if os.path.exists("/proc/loadavg") else "?"
        env = dict(os.environ, PYTHONPATH=names[name])
        cmd = [sys.executable, __file__, "split", "--one", "--fibres", str(a.fibres)]
        if a.upto is not None:
            cmd += ["--upto", str(a.upto)]
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
        if out.returncode:
            sys.exit(f"tree {name} ({names[name]}) failed:\n{out.stderr}")
        r = json.loads(out.stdout.strip().splitlines()[-1])
        if not Path(r["fibredyn"]).resolve().is_relative_to(Path(names[name])):
            sys.exit(f"tree {name}: fibredyn came from {r['fibredyn']}, not {names[name]} "
                     "(give the tree's src folder)")
        print(f"{name} load {load}: to fibre {r['to_fibre']} of {r['fibres']}: wall "
              f"{r['wall_s']:.1f} s, {r['steps']} steps, blocks {r['blocks_s']:.1f} s "
              f"({r['blocks']} calls), builds {r['builds_s']:.1f} s ({r['builds']}), rest "
              f"{r['rest_s']:.1f} s; builds/blocks {r['builds_s'] / r['blocks_s']:.3f}, "
              f"wall/blocks {r['wall_s'] / r['blocks_s']:.3f}", flush=True)


if __name__ == "__main__":
    main()
