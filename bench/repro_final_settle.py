"""The open finding of docs/verification.md: a mat that does not come to rest in its
final settle with the torsion-only friction moments.

Deposits the 100-fibre mat at the default density (seed 0, a 316 µm cell, every
setting at its default) with a checkpoint after every stage, keeps the checkpoint
written before the last stage, and replays that last stage (the final settle of the
whole mat) from it with each friction-moment mode given, the same mat for all (the
checkpoint's fingerprint, which names the friction moments, is not checked here).
Prints, at the rest checks of the final settle, the kinetic and strain energy, the
friction work (nJ) and the fastest nodes (µm/µs = m/s) with their spin (rad/µs).

    python bench/repro_final_settle.py --moments torsion full      # ≈ 4 + 2 × 1.5 min
    python bench/repro_final_settle.py --moments torsion --safety 0.7 --work DIR

A diagnostic, not a benchmark: it wraps private functions of
``fibredyn.procedures.active_set`` (the rest test, the sub-model build, the checkpoint
reader) to look inside a stage.
"""

from __future__ import annotations

import argparse
import math
import shutil
from pathlib import Path

import numpy as np

import fibredyn.procedures.active_set as aset
from fibredyn.config import CaseConfig, apply_overrides
from fibredyn.procedures.deposit import deposit


def _config(n_fibres: int, seed: int, moments: str) -> CaseConfig:
    side = math.sqrt(n_fibres / 10) * 100.0  # the default density: 10 fibres per 100 µm square
    return apply_overrides(CaseConfig.paper_case(2), {
        "network.n_fibres": n_fibres, "network.seed": seed, "network.cell": [side, side],
        "contact.friction_moments": moments})


def make_checkpoint(cfg: CaseConfig, work: Path) -> Path:
    """Deposit with a checkpoint after every stage; return the one before the last."""
    ck, before = work / "deposit.npz", work / "before_last.npz"
    run_stage = aset.ActiveSetDeposition.stage

    def stage(self, group, last):
        if last and ck.is_file():
            shutil.copy(ck, before)
        return run_stage(self, group, last)

    aset.ActiveSetDeposition.stage = stage  # type: ignore[method-assign]
    try:
        deposit(cfg.generate_network(), cfg.to_materials(), cfg.to_deposition_options(),
                checkpoint_path=ck, checkpoint_every_s=0.0)
    finally:
        aset.ActiveSetDeposition.stage = run_stage  # type: ignore[method-assign]
    return before


def replay(cfg: CaseConfig, before: Path, work: Path) -> list[tuple]:
    """The final settle again from ``before``; one row per rest check of the whole mat."""
    n_nodes = cfg.generate_network().n_points
    copy = work / f"replay_{cfg.contact.friction_moments}.npz"
    shutil.copy(before, copy)
    cur: dict = {}
    rows: list[tuple] = []
    build, rest, load, fp = aset.ActiveSetDeposition._build, aset.at_rest, \
        aset.load_checkpoint, aset._fingerprint

    def spy_build(self, active):
        b = build(self, active)
        cur["sim"] = b["sim"]
        return b

    def spy_rest(ke, u, t, t_min, tol):
        s = cur["sim"]
        if s.model.n_nodes == n_nodes:
            sp = np.linalg.norm(s.state.v, axis=1)
            top = np.argsort(sp)[-4:][::-1]
            rows.append((t, ke, u, s.state.energy["friction_work"], top, sp[top],
                         np.linalg.norm(s.state.w[top], axis=1)))
        return rest(ke, u, t, t_min, tol)

    def same_fingerprint(path):
        arrays, meta = load(path)
        meta["fingerprint"] = "replay"
        return arrays, meta

    aset.ActiveSetDeposition._build = spy_build  # type: ignore[method-assign]
    aset.at_rest = spy_rest
    aset.load_checkpoint = same_fingerprint
    aset._fingerprint = lambda *a, **k: "replay"
    try:
        dep = deposit(cfg.generate_network(), cfg.to_materials(), cfg.to_deposition_options(),
                      checkpoint_path=copy, resume=True, checkpoint_every_s=1e9)
    finally:
        aset.ActiveSetDeposition._build = build  # type: ignore[method-assign]
        aset.at_rest, aset.load_checkpoint, aset._fingerprint = rest, load, fp
    print(f"\n{cfg.contact.friction_moments}: {len(rows)} rest checks; "
          + (dep.rest_warning() or "at rest"))
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moments", nargs="+", default=["torsion", "full"])
    ap.add_argument("--fibres", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--safety", type=float, default=None,
                    help="the replays' deposition.safety (default: the deposition's own)")
    ap.add_argument("--work", default=None,
                    help="folder of the checkpoints (default: a new temporary folder)")
    a = ap.parse_args(argv)
    import tempfile

    work = Path(a.work) if a.work else Path(tempfile.mkdtemp(prefix="repro_final_settle_"))
    work.mkdir(exist_ok=True)
    # the mat is named by its size, seed and the mode it is deposited with: a folder
    # reused with other arguments makes its own checkpoint (the replay does not check)
    before = work / f"before_last_{a.fibres}_s{a.seed}_{a.moments[0]}.npz"
    if not before.is_file():  # the checkpoint is made with the first mode's mat
        shutil.copy(make_checkpoint(_config(a.fibres, a.seed, a.moments[0]), work), before)
    for m in a.moments:
        cfg = _config(a.fibres, a.seed, m)
        if a.safety is not None:  # the checkpoint's state is valid at any step
            cfg = apply_overrides(cfg, {"deposition.safety": a.safety})
        rows = replay(cfg, before, work)
        print("t µs | kinetic nJ | strain nJ | friction work nJ | fastest nodes | speed m/s "
              "| spin rad/µs")
        for r in rows[:: max(1, len(rows) // 12)]:
            print(f"{r[0]:.3f} | {r[1]:.3e} | {r[2]:.4f} | {r[3]:.3e} | {r[4].tolist()} | "
                  f"{np.round(r[5], 2).tolist()} | {np.round(r[6], 2).tolist()}")


if __name__ == "__main__":
    main()
