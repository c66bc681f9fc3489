"""Benchmark of the contact search: the broad phase (a full build of the neighbour list).

Only the list build is timed. The closest points and forces of the candidates are
computed inside the contact force kernel (``contact._forces.beam_contact_step``, which
skips most candidates by the list's gap bound); they are timed, on the path runs
take, by ``bench_contact.py`` and ``bench_tensile.py``. An earlier version timed the
stand-alone ``contact.narrowphase.narrowphase`` here, which runs do not call.

Random fibre-like networks: straight fibres of ``--fibre-length`` µm made of 1 µm
elements, diameter 0.6 µm, random in-plane (x–z) directions with a small tilt in y,
in a mat of thickness 5 µm whose area scales with the element count so that the fibre
volume fraction stays at ``--phi``. Fibres wrap periodically in x and z; elements that
cross the periodic boundary are marked inactive.

Usage: ``python bench/bench_contact_search.py [--sizes 10000 100000] [--skin 0.2]``
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time

import numpy as np

from fibredyn.contact.broadphase import NeighbourList


def fibre_mat(n_elements, fibre_length=100.0, diameter=0.6, thickness=5.0, phi=0.1, seed=0):
    """``(x, conn, radius, active, fibre, arc0, arc1, box)`` for a random periodic mat."""
    rng = np.random.default_rng(seed)
    n_seg = int(round(fibre_length))
    n_fib = max(1, n_elements // n_seg)
    vol = n_fib * np.pi * (diameter / 2) ** 2 * fibre_length
    box = np.sqrt(vol / (phi * thickness))
    s = np.linspace(0.0, fibre_length, n_seg + 1)
    th = rng.uniform(0, np.pi, n_fib)
    d = np.stack([np.cos(th), rng.uniform(-0.02, 0.02, n_fib), np.sin(th)], 1)
    d /= np.linalg.norm(d, axis=1)[:, None]
    start = np.stack(
        [rng.uniform(0, box, n_fib), rng.uniform(0, thickness, n_fib), rng.uniform(0, box, n_fib)],
        1,
    )
    x = (start[:, None, :] + s[None, :, None] * d[:, None, :]).reshape(-1, 3)
    image = np.floor(x[:, [0, 2]] / box).astype(np.int64)
    x[:, 0] -= image[:, 0] * box
    x[:, 2] -= image[:, 1] * box
    base = (np.arange(n_fib) * (n_seg + 1))[:, None]
    a = (base + np.arange(n_seg)[None, :]).ravel()
    conn = np.stack([a, a + 1], 1).astype(np.int64)
    active = (image[conn[:, 0]] == image[conn[:, 1]]).all(1)
    n_el = conn.shape[0]
    k = np.tile(np.arange(n_seg), n_fib).astype(float)
    return (
        x,
        conn,
        np.full(n_el, diameter / 2),
        active,
        np.repeat(np.arange(n_fib), n_seg).astype(np.int64),
        k,
        k + 1.0,
        box,
    )


def _best_ms(fn, reps):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * min(times), 1e3 * float(np.median(times))


def run(sizes, skin, reps, fibre_length, phi):
    print(
        f"# fibredyn contact search benchmark  {datetime.datetime.now().isoformat(timespec='seconds')}"
    )
    print(
        f"# {platform.platform()} | {platform.processor() or platform.machine()} | "
        f"cpus {os.cpu_count()} | python {platform.python_version()} | numpy {np.__version__}"
    )
    print(
        f"# skin {skin} µm, fibre length {fibre_length} µm, d 0.6 µm, phi {phi}, "
        f"thickness 5 µm; times: best (median) of {reps}"
    )
    print(
        f"{'elements':>9} {'box µm':>7} {'pairs':>9} {'build ms':>16} {'µs/elem':>8}"
    )
    for n in sizes:
        print(_bench_one(n, skin, reps, fibre_length, phi))


def _bench_one(n, skin, reps, fibre_length, phi):
    x, conn, radius, active, fibre, arc0, arc1, box = fibre_mat(n, fibre_length, phi=phi)
    nl = NeighbourList(skin=skin, initial_capacity=16 * n)
    nl.update(x, conn, radius, active, fibre, arc0, arc1)  # compile + warm

    def build():
        nl.invalidate()
        nl.update(x, conn, radius, active, fibre, arc0, arc1)

    tb, tbm = _best_ms(build, reps)
    m = len(nl.pairs)
    n_el = conn.shape[0]
    return f"{n_el:9d} {box:7.1f} {m:9d} {tb:7.2f} ({tbm:6.2f}) {1e3 * tb / n_el:8.3f}"

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--skin", type=float, default=0.2)
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--fibre-length", type=float, default=100.0)
    ap.add_argument("--phi", type=float, default=0.1)
    a = ap.parse_args(argv)
    run(a.sizes, a.skin, a.reps, a.fibre_length, a.phi)


if __name__ == "__main__":
    main()
