"""Run `fibredyn verify` (every case, full settings) and write its results into
docs/verification.md and the README's verification table, so that no number there is
typed by hand.

    python docs/make_verification.py           # run and write both files
    python docs/make_verification.py --check   # run; exit 1 if a case fails

Both files hold the generated part between the markers ``<!-- verification:begin -->``
and ``<!-- verification:end -->``; the prose around it (what each case sets up) is kept.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import re
import sys
from pathlib import Path

from fibredyn import verify
from fibredyn.verify import harness

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- verification:begin -->", "<!-- verification:end -->"


def _label(fn) -> str:
    """The first sentence of a case's docstring, on one line."""
    doc = " ".join((fn.__doc__ or "").split())
    m = re.match(r"(.+?[.:])(\s|$)", doc)
    text = m.group(1) if m else doc
    text = re.sub(r":func:`[^`]*`", "the case above", text).replace("``", "`")
    return text.rstrip(":.")


def _num(v: float) -> str:
    return f"{v:.6g}"


def _machine() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{os.cpu_count()}-core {platform.machine()} {platform.system()}, Python "
            f"{platform.python_version()}, {_dt.date.today().isoformat()}, load average "
            f"{load:.1f} at the start, one Numba thread per case")


def _status(r) -> str:
    """:func:`fibredyn.verify.harness.status`, bold where it is a failure."""
    word = harness.status(r)
    return word if r.passed else f"**{word}**"


def readme_table(results, labels) -> str:
    n_solver = len(verify.CASES)
    n_contact = len(results) - n_solver
    lines = [BEGIN,
             f"`fibredyn verify` runs {len(results)} cases ({n_solver} solver, {n_contact} "
             "contact), every one with the settings the pipeline uses unless its row says "
             "otherwise (its full conditions: `fibredyn verify --notes`); FAIL (open) marks "
             "an open finding, a known shortcoming of the model (docs/verification.md, "
             "\"Open findings\"); this table is written by `docs/make_verification.py` "
             f"({_machine()}).", "",
             "| case | what is checked | reference | computed | unit | rel. error | tolerance | |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| `{r.name}` | {labels[r.name]} | {_num(r.reference)} | "
                     f"{_num(r.computed)} | {r.unit or '-'} | {r.rel_error:.2g} | "
                     f"{r.tolerance:.2g} | "
                     f"{_status(r)} |")
    lines.append(END)
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="run only, write nothing")
    args = ap.parse_args(argv)
    reg = verify.all_cases()
    labels = {name: _label(fn) for name, fn in reg}
    results = verify.run_all(cases=reg, progress=lambda r: print(
        f"{r.name:30s} {_status(r).strip('*')} {r.runtime_s:6.1f} s", flush=True))
    ok = not any(r.counts_as_failure for r in results)
    if args.check:
        return 0 if ok else 1
    table = "\n".join([BEGIN, f"Output of `fibredyn verify` ({_machine()}), written by "
                       "`docs/make_verification.py`; `fibredyn verify --notes` explains "
                       "each case. Exit code 1 if any case fails (an open finding's "
                       "expected failure aside).", "", "```",
                       verify.format_table(results), "```", END])
    for path, block in ((ROOT / "docs" / "verification.md", table),
                        (ROOT / "README.md", readme_table(results, labels))):
        text = path.read_text(encoding="utf-8")
        i, j = text.find(BEGIN), text.find(END)
        if i < 0 or j < 0:
            print(f"{path.name}: the verification markers are missing", file=sys.stderr)
            return 2
        path.write_text(text[:i] + block + text[j + len(END):], encoding="utf-8")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
