"""The two drivers of the beam kernel on one thread, by model size (docs/performance.md
"One chunk on the chunked kernel").

:func:`fibredyn.elements._beam_kernel.beam_internal_forces` (the chunked driver, Numba's
parallel lowering) and its serial twin run the same element code on the same chunks, so
their outputs are the same bits; this times both, interleaved block after block, on the
first n elements of the paper's case 2 network (deposited here) in one chunk, elastic
and elasto-plastic (the states of ``bench_beam_kernel_ab.py``), one thread, CPU time
per call, and checks the bits. The crossover sets
:data:`~fibredyn.elements._beam_kernel.GUFUNC_MIN_ELEMENTS`.

Run: ``python bench/bench_beam_drivers.py [--sizes 8 16 32 48 96 127] [--network FILE]``
(about a minute after the deposition).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform

import numpy as np
from bench_beam_kernel_ab import interleaved, parse_timing_args, states

from fibredyn.elements._beam_kernel import (
    GUFUNC_MIN_ELEMENTS,
    beam_internal_forces,
    beam_internal_forces_serial,
)
from fibredyn.elements.beam import BeamForces


def call_args(bf: BeamForces, es: dict, x: np.ndarray, R: np.ndarray, n: int) -> tuple:
    """Kernel arguments for the first ``n`` elements as one chunk (fresh state)."""
    (conn, e0, L0, radius, mat, props, table, ntab, shear_k, qy, qz, qw, scratch, sums,
     failure, active) = bf.kernel_arrays(es)
    s = slice(0, n)
    return (x, R, conn[s].copy(), e0[s].copy(), L0[s].copy(), radius[s].copy(),
            mat[s].copy(), props, table, ntab, shear_k, qy, qz, qw, es["eps_p"][s].copy(),
            es["alpha"][s].copy(), es["yielded"][s].copy(), active[s].copy(), failure,
            es["f_el"][s].copy(), es["el_out"][s].copy(), scratch[:1].copy(),
            sums[:1].copy(), np.zeros((int(conn[s].max()) + 1, 6)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[8, 16, 32, 48, 96, 127])
    a, net, bf = parse_timing_args(ap, 4000, 5, "driver, size, state")
    print(f"# {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC, {platform.node()}, "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.2f}; one chunk, one thread, {a.blocks} × {a.calls} calls "
          f"per driver, interleaved; GUFUNC_MIN_ELEMENTS = {GUFUNC_MIN_ELEMENTS}")
    print()
    print("| state | elements | serial µs/call | chunked µs/call | serial / chunked "
          "(block range) | bits |")
    print("|---|---:|---:|---:|---|---|")
    drivers = (beam_internal_forces_serial, beam_internal_forces)
    for label, x, R in states(net, bf):
        for n in a.sizes:
            def call(k, n=n, x=x, R=R):
                args = call_args(bf, bf.init_state(), x, R, n)
                return drivers[k], args, (args[-1], args[19], args[14])

            same, t_us = interleaved(call, 2, a.blocks, a.calls)
            ser, chk = np.array(t_us[0]), np.array(t_us[1])
            ratio = ser / chk
            print(f"| {label} | {n} | {np.median(ser):.1f} | {np.median(chk):.1f} | "
                  f"{np.median(ratio):.2f} ({ratio.min():.2f}–{ratio.max():.2f}) | "
                  f"{'identical' if same else 'DIFFER'} |")


if __name__ == "__main__":
    main()
