"""The capstan at the paper's friction with the pipeline's fibre, with every friction
moment and with the default torsion-only moments (docs/verification.md, "Friction
moments": ``contact_capstan_paper_180`` and its ``_short_dt`` twin).

Runs the set-up of :data:`fibredyn.verify.friction.PIPELINE` (D = 0.6 µm, 2 µm
elements, FS/FD/DC = 1.0/0.7/100, no mass scaling, wrapped by π over a fixed fibre,
pulled 5 µm at 0.1 m/s) over drums of R = 10 and 30 µm, at the fibre's own time step
and at half of it (the drum in 1 µm elements,
:data:`~fibredyn.verify.friction.PIPELINE_SHORT_DT`), and with elements as long as the
diameter, each with ``contact.friction_moments`` = "full" and "torsion", one run each,
and prints a table: T_pull/T_hold against the capstan law of the run's moments
(:func:`~fibredyn.verify.friction.capstan_reference`), its standard deviation over the
second half of the slide, the middle node's mean speed along the wrap over that half
(the pull's V in steady sliding), and the state of the wrap at the end (the spin of the
nodes on the drum against the kinematic V/ρ, the contacts' median ft/(μ fn)). 20–100 s per run on one core.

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

P10 = dataclasses.replace(vf.PIPELINE, R=10.0)
S10 = dataclasses.replace(vf.PIPELINE_SHORT_DT, R=10.0)
#: (name, setup, wrap angle / π, friction moments)
VARIANTS = [
    (f"{name}, {mom}", setup, 1.0, mom)
    for name, setup in (
        ("R = 10 µm, own Δt", P10), ("R = 10 µm, half Δt", S10),
        ("R = 30 µm, own Δt (contact_capstan_paper_180)", vf.PIPELINE),
        ("R = 30 µm, half Δt (contact_capstan_paper_180_short_dt)", vf.PIPELINE_SHORT_DT),
        ("R = 30 µm, 0.6 µm elements (ℓ = D)", dataclasses.replace(vf.PIPELINE, element=0.6)))
    for mom in ("full", "torsion")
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
    print("| set-up, friction moments | wrap | Δt µs | T_pull/T_hold vs reference | sd / "
          "reference | middle node's mean speed along the pull, m/s | spin at the end, "
          "rad/µs (kinematic) | "
          "ft/(μ fn), median |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for name, setup, turns, mom in VARIANTS:
        if a.only and not any(name.startswith(o) for o in a.only):
            continue
        theta = turns * math.pi
        with single_thread():
            r = vf._capstan_run(theta, "fibre", a.quick, setup=setup,
                                contact_kw={"friction_moments": mom})
        ref = vf.capstan_reference(theta, "fibre", setup=setup, moments=mom)
        print(f"| {name} | {turns:g}π | {r['dt']:.2g} | {r['ratio'] / ref - 1:+.1%} | "
              f"{r['ratio_sd'] / ref:.1%} | {r['wrap_speed']:+.3f} (pull {setup.V:g}) | "
              f"{r['wrap_spin']:.3g} ({r['spin_kinematic']:.3g}) | "
              f"{r['slip_fraction']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
