"""The capstan at the paper's friction with the pipeline's fibre, and what moves it
(docs/verification.md, "Open findings": ``contact_capstan_paper_180`` and its
``_short_dt`` twin).

Runs the set-up of :data:`fibredyn.verify.friction.PIPELINE` (D = 0.6 µm, 2 µm
elements, FS/FD/DC = 1.0/0.7/100, no mass scaling, wrapped over a fixed fibre of
R = 10 µm, pulled 5 µm at 0.1 m/s), the same at half the time step
(:data:`~fibredyn.verify.friction.PIPELINE_SHORT_DT`) and variants of that, one run each,
and prints a table: T_pull/T_hold against the capstan law e^{μθR/(R+r)}, its standard
deviation over the second half of the slide, and the state of the wrap at the end
(speed along the pull of the nodes on the drum, their spin against the kinematic V/ρ,
the contacts' median ft/(μ fn)). About 25 s per variant on one core.

Run: ``python bench/bench_capstan.py [--quick] [--only NAME ...]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import math
import os
import platform

from fibredyn.verify import friction as vf
from fibredyn.verify.harness import single_thread

P = vf.PIPELINE_SHORT_DT
#: (name, setup, wrap angle / π, _capstan_run keywords); the variants change the
#: short-time-step set-up of the open finding
VARIANTS = [
    ("the case at the fibre's own time step (contact_capstan_paper_180)", vf.PIPELINE, 1.0,
     {}),
    ("at half the time step (contact_capstan_paper_180_short_dt)", P, 1.0, {}),
    ("short Δt, μ = 0.3 (FS/FD/DC = 0.4/0.3/1e3)",
     dataclasses.replace(P, friction=(0.4, 0.3, 1e3)), 1.0, {}),
    ("short Δt, FS = FD = 0.7", dataclasses.replace(P, friction=(0.7, 0.7, 0.0)), 1.0, {}),
    ("short Δt, normal damping ξ = 0.7", P, 1.0, {"contact_kw": {"damping_ratio": 0.7}}),
    ("short Δt, normal damping ξ = 1.0", P, 1.0, {"contact_kw": {"damping_ratio": 1.0}}),
    ("short Δt, k_t/k_n = 4", P, 1.0, {"contact_kw": {"tangential_ratio": 4.0}}),
    ("short Δt, pulled at 0.3 m/s", dataclasses.replace(P, V=0.3), 1.0, {}),
    ("short Δt, mass damping α = 10 /µs", P, 1.0, {"damping": 10.0}),
    ("short Δt, rotary inertia × 3", P, 1.0, {"rotary_scale": 3.0}),
    ("short Δt, rotary inertia × 30", P, 1.0, {"rotary_scale": 30.0}),
    ("short Δt, rotary inertia × 300", P, 1.0, {"rotary_scale": 300.0}),
    ("the case's set-up, wrap of π/2", vf.PIPELINE, 0.5, {}),
]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the cases' quick mode")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="variants whose name "
                    "starts with one of these")
    a = ap.parse_args(argv)
    print(f"# fibredyn capstan study — {datetime.datetime.now().isoformat(timespec='seconds')}"
          f" — {platform.platform()}, {os.cpu_count()} CPUs, load "
          f"{os.getloadavg()[0]:.2f}, one thread")
    print()
    print("| set-up | wrap | T_pull/T_hold vs reference | sd / reference | wrap speed along "
          "the pull, m/s | spin rad/µs (kinematic) | ft/(μ fn), median |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for name, setup, turns, kw in VARIANTS:
        if a.only and not any(name.startswith(o) for o in a.only):
            continue
        theta = turns * math.pi
        with single_thread():
            r = vf._capstan_run(theta, "fibre", a.quick, setup=setup, **kw)
        ref = vf.capstan_reference(theta, "fibre", setup=setup)
        print(f"| {name} | {turns:g}π | {r['ratio'] / ref - 1:+.1%} | "
              f"{r['ratio_sd'] / ref:.1%} | {r['wrap_speed']:+.3f} (pull {setup.V:g}) | "
              f"{r['wrap_spin']:.3g} ({r['spin_kinematic']:.3g}) | "
              f"{r['slip_fraction']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
