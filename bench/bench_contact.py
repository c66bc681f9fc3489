"""Benchmark of beam–beam contact in the time loop (issue 3, "Performance").

Fibre mats of 10⁴ and 10⁵ elements: straight fibres of 1 µm elements, D = 0.6 µm,
PAN elastic, laid flat in ``--layers`` layers (a thin mat, ≈ 3 µm thick). Each layer
holds parallel fibres at random spacings of 1.1–2 D in a random in-plane direction;
adjacent layers are stacked 0.998 D apart, so every crossing of fibres of adjacent
layers is a contact (0.2 % overlap, no large initial forces) and parallel neighbours
in a layer are near misses inside the Verlet skin. The mat's area grows with the
element count at constant thickness, so the contact density per element is fixed.

Per step it times, best of ``--reps``:

(a) the neighbour list: a full rebuild (cell list, :meth:`NeighbourList.update` after
    ``invalidate``) and the per-step check when no rebuild is needed;
(b) the contact force kernel (``beam_contact_forces``) and the whole
    ``BeamContact.compute`` (check + kernel + history sort);
(c) the beam element kernel (``BeamForces.compute``);
(d) ``Simulation.run`` (compiled blocks of steps) over a short run with contact on and
    off, and the slowdown, both on the Numba thread count in effect (not tuned);
(e) the contact cost per step over a run in which the mat is still, or stretched in x
    (an affine motion whose edge moves at the paper's frame speed, 10 µm/µs, the rest
    proportionally, as in the tensile test before fibres break), or stretched with 2 %
    of its fibres flying off at 150 µm/µs (the speed of broken fibre ends snapping back
    measured in the paper's case 2) — rebuilds and the automatic skin included.

Run: ``python bench/bench_contact.py [--sizes 10000 100000] [--steps 200]``.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time

import numba
import numpy as np
from bench_elements import kernel_rate  # sibling script in bench/

from fibredyn import BeamContact, CentralDifference, ElastoPlastic, Model, Simulation
from fibredyn.contact._forces import MODE_FRICTIONAL, beam_contact_forces
from fibredyn.materials import pan_table1

D = 0.6


def layered_mat(n_target: int, layers: int = 5, seed: int = 0, material=None) -> Model:
    """A thin mat of about ``n_target`` 1 µm elements (see the module docstring)."""
    rng = np.random.default_rng(seed)
    mat = material or ElastoPlastic.elastic(20.77, poisson=0.3, density=1.18e-6)
    mean_spacing = 1.55 * D
    W = float(np.sqrt(n_target * mean_spacing / layers))
    m = Model()
    for k in range(layers):
        y = k * D * 0.998
        th = rng.uniform(0.0, np.pi)
        d = np.array([np.cos(th), 0.0, np.sin(th)])
        nrm = np.array([-np.sin(th), 0.0, np.cos(th)])
        centre = np.array([0.5 * W, y, 0.5 * W])
        c = -0.75 * W + rng.uniform(0, D)
        while c < 0.75 * W:
            p0 = centre + c * nrm
            # clip the line p0 + s d to the square [0, W]² (x, z)
            lo, hi = -np.inf, np.inf
            for ax in (0, 2):
                if abs(d[ax]) < 1e-12:
                    if not (0.0 <= p0[ax] <= W):
                        lo, hi = 1.0, 0.0
                    continue
                s0, s1 = (0.0 - p0[ax]) / d[ax], (W - p0[ax]) / d[ax]
                lo, hi = max(lo, min(s0, s1)), min(hi, max(s0, s1))
            if hi - lo >= 3.0:
                m.add_fibre(np.array([p0 + lo * d, p0 + hi * d]), D, mat, element_length=1.0)
            c += rng.uniform(1.1 * D, 2.0 * D)
    return m


def _best(fn, reps: int) -> float:
    """Best wall time of ``reps`` calls, s."""
    best = np.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def moving_cost(model: Model, v: float, steps: int, flail: float = 0.0,
                v_flail: float = 150.0) -> dict:
    """Contact cost per step (rebuilds included) while the mat is stretched in x with
    its edge moving at ``v`` µm/µs (see the module docstring), and the beam kernel's,
    timed alternately at every step so that a shared machine's noise hits both alike.

    Contact per step = median over the steps without a list update + the mean extra
    time of the update steps (full rebuilds and partial updates) × updates per step
    (medians resist the outliers of a shared VM); beam kernel = median."""
    bc = BeamContact()
    sim = Simulation(model, CentralDifference(), contact=[bc], failure=False,
                     history_every=10**9)
    s = sim.state
    bc.compute(sim)  # set up and build the first list
    x0 = s.x.copy()
    u = np.zeros_like(x0)
    u[:, 0] = v * (x0[:, 0] - x0[:, 0].min()) / np.ptp(x0[:, 0])
    if flail > 0.0:
        # a fraction of the fibres fly off at v_flail, each in its own direction
        rng = np.random.default_rng(1)
        for f in rng.choice(model.n_fibres, max(1, int(flail * model.n_fibres)),
                            replace=False):
            d = rng.normal(size=3)
            u[model.fibre_nodes[f]:model.fibre_nodes[f + 1]] += v_flail * d / np.linalg.norm(d)
    t_con = np.empty(steps)
    t_beam = np.empty(steps)
    rebuilt = np.zeros(steps, dtype=bool)
    partial = 0
    pairs = 0
    for k in range(steps):
        s.x[:] = x0 + (k + 1) * sim.dt * u
        s.step = k + 1
        s.f_con[:] = 0.0
        b0 = bc.nlist.n_builds
        p0 = bc.nlist.n_partial
        t0 = time.perf_counter()
        bc.compute(sim)
        t_con[k] = time.perf_counter() - t0
        rebuilt[k] = bc.nlist.n_builds > b0 or bc.nlist.n_partial > p0
        partial += bc.nlist.n_partial > p0
        t0 = time.perf_counter()
        sim.beams.compute(s.x, s.R, s.es, s.f_int)
        t_beam[k] = time.perf_counter() - t0
        pairs += bc.nlist.n_pairs
    base = float(np.median(t_con[~rebuilt])) if (~rebuilt).any() else 0.0
    extra = float(np.mean(t_con[rebuilt]) - base) if rebuilt.any() else 0.0
    updates = int(rebuilt.sum())
    return {"per_step": base + extra * updates / steps, "builds": updates - partial,
            "partial": partial, "mean": float(np.mean(t_con)),
            "skin": bc.nlist.skin, "pairs": pairs / steps, "dt": sim.dt,
            "beam": float(np.median(t_beam))}


#: (label, edge speed µm/µs, fraction of fibres flying at 150 µm/µs)
MOVING = (("still", 0.0, 0.0), ("tensile", 10.0, 0.0), ("after breaks", 10.0, 0.02))


def bench_one(n: int, steps: int, reps: int, layers: int) -> dict:
    model = layered_mat(n, layers)
    E = model.n_elements
    bc = BeamContact()
    sim = Simulation(model, CentralDifference(), contact=[bc], failure=False,
                     history_every=10**9)
    sim.run(n_steps=1)  # set up, compile, first neighbour list
    s = sim.state
    active = s.es["active"]
    nl = bc.nlist

    def rebuild():
        nl.invalidate()
        nl.update(s.x, bc.conn, bc.radius, active, bc.fibre, bc.arc0, bc.arc1)

    t_build = _best(rebuild, reps)

    def check():
        nl.update(s.x, bc.conn, bc.radius, active, bc.fibre, bc.arc0, bc.arc1)

    t_check = _best(check, max(reps, 20))
    pairs = nl.pairs
    n_pairs = pairs.shape[0]
    f_con = np.zeros_like(s.f_con)

    gap_all = np.full(n_pairs, -np.inf)  # every candidate tested: the worst case
    # the provider's record, its buffers grown for n_pairs (KERNEL_ARRAYS / KERNEL_PARAMS)
    (conn, radius, fibre, m_el, keys, springs, new_keys, new_springs, info, rows, cnod,
     cdat, work), law, _ = bc.kernel_inputs(n_pairs)

    def kernel():
        f_con[:] = 0.0
        beam_contact_forces(s.x, s.v, s.w, conn, radius, active, fibre, m_el,
                            pairs, n_pairs, sim.dt, law, MODE_FRICTIONAL, keys, springs,
                            bc.n_keys, new_keys, new_springs, info, rows, cnod, cdat, work,
                            gap_all, 1.0, 0.0,
                            np.inf, np.full(E, np.inf),
                            numba.get_num_threads(), f_con)

    t_kernel = _best(kernel, max(reps, 10))

    def compute():
        s.f_con[:] = 0.0
        bc.compute(sim)

    t_compute = _best(compute, max(reps, 10))
    n_contacts = bc.n_active

    def beams():
        sim.beams.compute(s.x, s.R, s.es, s.f_int)

    t_beam = _best(beams, max(reps, 10))
    # the same mesh in PAN (Table 1), every section point flowing plastically: the
    # element cost of the paper's tensile test once the fibres yield
    plastic = layered_mat(n, layers, material=pan_table1())
    t_beam_plastic = plastic.n_elements / kernel_rate(plastic, True, numba.get_num_threads(),
                                                      max(reps, 10))

    # short runs, contact on and off (same model, fresh simulations)
    # both on the thread count in effect: an automatic choice would time 1 and 2 threads
    # in turn, and the second run would take over the first's winner untimed
    n_thr = numba.get_num_threads()
    sim_on = Simulation(model, CentralDifference(), contact=[BeamContact()], failure=False,
                        history_every=10**9, threads=n_thr)
    sim_on.run(n_steps=5)
    b0 = sim_on.contact[0].nlist.n_builds
    t0 = time.perf_counter()
    sim_on.run(n_steps=steps)
    t_on = (time.perf_counter() - t0) / steps
    builds = sim_on.contact[0].nlist.n_builds - b0
    sim_off = Simulation(model, CentralDifference(), failure=False, history_every=10**9,
                         threads=n_thr)
    sim_off.run(n_steps=5)
    t0 = time.perf_counter()
    sim_off.run(n_steps=steps)
    t_off = (time.perf_counter() - t0) / steps
    moving = {lab: moving_cost(model, v, steps, fl) for lab, v, fl in MOVING}
    return {"E": E, "fibres": model.n_fibres, "pairs": n_pairs, "contacts": n_contacts,
            "moving": moving,
            "build": t_build, "check": t_check, "kernel": t_kernel, "compute": t_compute,
            "beam": t_beam, "beam_plastic": t_beam_plastic, "step_on": t_on, "step_off": t_off, "builds": builds,
            "steps": steps, "max_pen": sim_on.contact[0].max_penetration_seen}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--layers", type=int, default=5)
    ap.add_argument("--threads", type=int, default=None,
                    help="Numba threads (default: all)")
    a = ap.parse_args(argv)
    if a.threads:
        numba.set_num_threads(a.threads)
    rows = [bench_one(n, a.steps, a.reps, a.layers) for n in a.sizes]
    print(f"## fibredyn contact benchmark — {datetime.datetime.now().isoformat(timespec='seconds')}")
    print()
    print(f"{platform.platform()} | {platform.processor() or platform.machine()} | "
          f"os.cpu_count() = {os.cpu_count()} | Numba threads {numba.get_num_threads()} | "
          f"python {platform.python_version()} | numpy {np.__version__} | numba "
          f"{numba.__version__}"
          + (f" | load average {os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else ""))
    print()
    print(f"Layered mat, {a.layers} layers, 1 µm elements, D = 0.6 µm; times per call, best of "
          f"{a.reps}; runs of {a.steps} steps. µs/el = time per step / elements.")
    print()
    head = ["elements", "fibres", "cand. pairs", "contacts", "(a) list rebuild ms",
            "(a) list check ms", "(b) contact kernel ms", "(b) BeamContact.compute ms",
            "(c) beam kernel ms", "step, contact off ms", "step, contact on ms", "slowdown",
            "rebuilds in run"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        cells = [f"{r['E']}", f"{r['fibres']}", f"{r['pairs']}", f"{r['contacts']}",
                 f"{1e3 * r['build']:.2f}", f"{1e3 * r['check']:.3f}",
                 f"{1e3 * r['kernel']:.2f}", f"{1e3 * r['compute']:.2f}",
                 f"{1e3 * r['beam']:.2f}", f"{1e3 * r['step_off']:.2f}",
                 f"{1e3 * r['step_on']:.2f}", f"{r['step_on'] / r['step_off']:.2f}x",
                 f"{r['builds']}/{r['steps']}"]
        print("| " + " | ".join(cells) + " |")
    print()
    print("Per element (µs/el), linear growth ⇔ equal rows:")
    print()
    head = ["elements", "list rebuild", "list check", "contact kernel", "BeamContact.compute",
            "beam kernel", "step off", "step on", "contact per step / beam kernel"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        per = lambda t, r=r: f"{1e6 * t / r['E']:.3f}"  # noqa: E731
        amort = r["compute"] + r["build"] * r["builds"] / r["steps"]
        cells = [f"{r['E']}", per(r["build"]), per(r["check"]), per(r["kernel"]),
                 per(r["compute"]), per(r["beam"]), per(r["step_off"]), per(r["step_on"]),
                 f"{amort / r['beam']:.2f}"]
        print("| " + " | ".join(cells) + " |")
    print()
    print("'contact per step' = BeamContact.compute + rebuild × (rebuilds per step in the run); "
          "max penetration seen in the runs: "
          + ", ".join(f"{r['max_pen']:.2%} of r_i + r_j" for r in rows) + ".")
    print()
    print(f"(e) Mat still, or stretched in x for {a.steps} steps (edge at 10 µm/µs), or "
          "stretched with 2 % of its fibres flying off at 150 µm/µs (after breaks); automatic "
          "skin; contact per step = median BeamContact.compute + list updates (full and "
          "partial) amortized, (mean) = plain mean over the steps; beam kernel = median, "
          "timed alternately:")
    print()
    head = ["elements", "motion", "edge motion per step µm", "full rebuilds",
            "partial updates", "final skin µm", "mean cand. pairs", "contact per step ms",
            "(mean) ms", "beam kernel ms", "contact / beam kernel",
            "contact / elasto-plastic beam kernel"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        for lab, v, _ in MOVING:
            mv = r["moving"][lab]
            cells = [f"{r['E']}", lab, f"{v * mv['dt']:.2g}", f"{mv['builds']}",
                     f"{mv['partial']}", f"{mv['skin']:.3g}",
                     f"{mv['pairs']:.0f}", f"{1e3 * mv['per_step']:.3f}",
                     f"{1e3 * mv['mean']:.3f}",
                     f"{1e3 * mv['beam']:.3f}", f"{mv['per_step'] / mv['beam']:.2f}",
                     f"{mv['per_step'] / r['beam_plastic']:.2f}"]
            print("| " + " | ".join(cells) + " |")
    print()
    met_static = all(r["compute"] + r["build"] * r["builds"] / r["steps"] < r["beam"]
                     for r in rows)
    met_moving = {lab: all(r["moving"][lab]["per_step"] < r["moving"][lab]["beam"]
                           for r in rows) for lab, _, _ in MOVING}
    met_plastic = {lab: all(r["moving"][lab]["per_step"] < r["beam_plastic"] for r in rows)
                   for lab, _, _ in MOVING}
    print("Elasto-plastic beam kernel (PAN, all points flowing): "
          + ", ".join(f"{1e3 * r['beam_plastic']:.2f} ms at {r['E']}" for r in rows) + ".")
    print(f"Issue 3 target 'contact costs less per step than the element forces' "
          f"(threads: {numba.get_num_threads()}; elastic beam kernel): static mat "
          f"{'met' if met_static else 'NOT met'}; "
          + "; ".join(f"(e) {lab} {'met' if ok else 'NOT met'}"
                      for lab, ok in met_moving.items()) + "; against the elasto-plastic "
          "beam kernel (fibres break only through plastic strain, so the 'after breaks' "
          "mat has yielded elements): "
          + "; ".join(f"(e) {lab} {'met' if ok else 'NOT met'}"
                      for lab, ok in met_plastic.items()) + ".")


if __name__ == "__main__":
    main()
