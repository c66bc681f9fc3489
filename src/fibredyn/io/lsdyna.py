"""LS-DYNA keyword decks of a network (write and read back).

Unit system
-----------
The deck is written in fibredyn's own units: length µm, time µs, mass µg, hence
force mN, stress GPa, energy nJ, density µg/µm³ and velocity µm/µs (= m/s). This is
a consistent system (1 µg · 1 µm / 1 µs² = 1e-9 kg · 1e-6 m / 1e-12 s² = 1e-3 N),
so LS-DYNA, which has no units of its own, can run it directly. A ``$`` comment at
the top of the deck says so. Friction decay ``DC`` multiplies a velocity, and since
1 µm/µs = 1 m/s its value is the same as in an SI deck.

What is written (fixed format: 10-column fields, 8-column ids in *NODE/*ELEMENT)
----------------------------------------------------------------------------------
``*KEYWORD``, ``*TITLE``; ``*NODE`` (NID i8, X/Y/Z e16, TC i8, RC i8): node ``i``
of the network gets NID ``i+1``; ``*MAT_PIECEWISE_LINEAR_PLASTICITY`` (MAT_024) per
entry of ``materials`` (MID = index+1; RO, E, PR, SIGY, ETAN, FAIL = effective
plastic strain at failure or 1e21 for none, TDEL = 0; rate/table cards zero);
``*SECTION_BEAM`` one per distinct diameter (ELFORM = 1 Hughes–Liu with
cross-section integration, SHRF, QR, CST = 1 circular, TS1 = TS2 = diameter,
TT1 = TT2 = 0 i.e. solid); ``*PART`` one per fibre (PID = fibre+1, SECID, MID =
material+1); ``*ELEMENT_BEAM`` (EID, PID, N1, N2, N3) one per segment, in
:meth:`Network.segments` order; ``*CONTACT_AUTOMATIC_GENERAL`` with all parts
(SURFA = 0, SURFATYP = 5) and FS, FD, DC on card 2; ``*END``.

Orientation node N3: the LS-DYNA documentation available to us did not settle
whether N3 may be 0 for Hughes–Liu beams, so by default one extra orientation
node per fibre is generated (offset from the fibre's middle node by
``max(10 d, 1 µm)`` along +y, else +z, else +x, whichever is never near-collinear
with any of its elements; a per-element node in the rare case that none is). These
nodes are fully constrained (TC = RC = 7) and numbered after the fibre nodes; for a
circular section the orientation has no mechanical effect. ``orientation_nodes=False``
writes N3 = 0 instead.

Reading
-------
:func:`read_keyword` reads ``*NODE``, ``*ELEMENT_BEAM``, ``*PART`` and
``*SECTION_BEAM`` (also ``_TITLE``), in fixed or comma-separated free format; other
keywords are skipped, ``*INCLUDE`` and long format are refused. Each part owning
beam elements is one fibre (ascending PID), its nodes ordered by following the
connectivity from an end (the end that is an N1, else the lower NID); nodes used
only as N3 are skipped. Diameter = TS1 of the part's section (solid circular,
CST = 1), material = MID − 1, angle from the end-to-end chord in the x–z plane,
cell from the ``$ fibredyn-cell:`` comment if present, else ``(max x, max z)``.
Nothing is ever evaluated; malformed input raises :class:`KeywordError` with the
line number.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fibredyn.io.network_file import atomic_output
from fibredyn.network.types import Network

__all__ = ["KeywordError", "DEFAULT_CONTACT", "write_keyword", "read_keyword"]

DEFAULT_CONTACT: dict[str, float] = {"fs": 1.0, "fd": 0.7, "dc": 100.0}
#: MAT_024 FAIL value meaning "no failure"
NO_FAILURE = 1.0e21
_MAX_ID8 = 9_999_999
_MAX_READ_INT = 9_999_999_999
_CELL_TAG = "$ fibredyn-cell:"


class KeywordError(ValueError):
    """A keyword deck is malformed or uses something :func:`read_keyword` cannot represent."""

    def __init__(self, path: str | os.PathLike, line: int | None, problem: str):
        self.path, self.line, self.problem = str(path), line, problem
        where = f", line {line}" if line is not None else ""
        super().__init__(f"keyword file {self.path!r}{where}: {problem}")


# ----------------------------------------------------------------------------- formatting
def _fmt_real(v: float, width: int) -> str:
    """Right-justified Fortran-readable real in ``width`` columns, as precise as fits.

    At most ``width - 1`` characters are used so neighbouring fields stay separated
    by at least one blank (columns still follow the fixed format exactly).
    """
    x = float(v)
    if not math.isfinite(x):
        raise ValueError(f"value {v!r} is not finite and cannot be written to a keyword deck")
    if x == 0.0:
        return "0.0".rjust(width)
    for prec in range(17, 0, -1):
        g = f"{x:.{prec}g}"
        mant, exp = g.split("e") if "e" in g else (g, None)
        tail = "" if exp is None else f"e{int(exp)}"
        options = [mant + tail] if "." in mant else [mant + ".0" + tail, mant + "." + tail]
        for s in options:
            if len(s) < width:
                return s.rjust(width)
    raise ValueError(f"value {v!r} does not fit in {width} columns")


def _fmt_int(v: int | np.integer, width: int) -> str:
    s = str(int(v))
    if len(s) >= width:
        raise ValueError(f"id {v} does not fit in {width} columns")
    return s.rjust(width)


def _row10(*fields: Any) -> str:
    out = []
    for f in fields:
        if isinstance(f, (int, np.integer)) and not isinstance(f, bool):
            out.append(_fmt_int(f, 10))
        else:
            out.append(_fmt_real(f, 10))
    return "".join(out)


def _ascii(text: str, limit: int) -> str:
    clean = "".join(c if 32 <= ord(c) < 127 else "?" for c in str(text))
    return clean[:limit]


# ----------------------------------------------------------------------------- materials
@dataclass(frozen=True)
class _Mat:
    name: str
    density: float
    youngs_modulus: float
    poisson: float
    yield_stress: float
    tangent_modulus: float
    failure_plastic_strain: float | None


_MAT_KEYS = ("name", "density", "youngs_modulus", "poisson", "yield_stress",
             "tangent_modulus", "failure_plastic_strain")


def _material(m: Any, k: int) -> _Mat:
    if isinstance(m, Mapping):
        unknown = sorted(set(m) - set(_MAT_KEYS))
        if unknown:
            raise ValueError(
                f"materials[{k}]: keys {unknown} are not known; allowed: {list(_MAT_KEYS)} "
                "(failure is given as failure_plastic_strain, the effective plastic strain "
                "at failure that MAT_024's FAIL expects)"
            )
        get = m.get
        missing = [key for key in _MAT_KEYS[:5] if key not in m]
    else:
        if getattr(m, "hardening_table", None) is not None:
            raise ValueError(f"materials[{k}]: hardening tables are not written by this "
                             "exporter; allowed: bilinear (yield_stress, tangent_modulus)")

        def get(key: str, default: Any = None) -> Any:
            val = getattr(m, key, default)
            return val() if callable(val) else val

        missing = [key for key in _MAT_KEYS[:5] if not hasattr(m, key)]
    if missing:
        raise ValueError(f"materials[{k}]: missing {missing}")

    def num(key: str, lo: float, hi: float, what: str, allow_inf: bool = False) -> float:
        v = get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ValueError(f"materials[{k}].{key} = {v!r} is invalid; allowed: {what}")
        x = float(v)
        if math.isnan(x) or (math.isinf(x) and not allow_inf) or not (lo <= x <= hi):
            raise ValueError(f"materials[{k}].{key} = {v!r} is invalid; allowed: {what}")
        return x

    E = num("youngs_modulus", 1e-300, math.inf, "0 < E < inf (GPa)")
    if math.isinf(E):
        raise ValueError(f"materials[{k}].youngs_modulus = inf is invalid; allowed: finite")
    rho = num("density", 1e-300, 1e300, "0 < density (µg/µm³; 1180 kg/m³ = 1.18e-6)")
    nu = num("poisson", 0.0, 0.4999999, "0 <= poisson < 0.5")
    sy = num("yield_stress", 1e-300, math.inf, "yield_stress > 0 (GPa) or inf", allow_inf=True)
    et_raw = get("tangent_modulus")
    et = 0.0 if et_raw is None else num("tangent_modulus", 0.0, E, "0 <= tangent_modulus < E")
    if et >= E:
        raise ValueError(f"materials[{k}].tangent_modulus = {et!r} is invalid; allowed: < E = {E}")
    fp_raw = get("failure_plastic_strain")
    fp = None
    if fp_raw is not None:
        fp = num("failure_plastic_strain", 1e-300, math.inf,
                 "None or > 0 (effective plastic strain at failure)", allow_inf=True)
        if math.isinf(fp):
            fp = None
    name = get("name")
    return _Mat(str(name), rho, E, nu, sy, et, fp)


# ----------------------------------------------------------------------------- orientation
def _orientation_nodes(network: Network) -> tuple[np.ndarray, np.ndarray]:
    """(M, 3) extra node coordinates and (E,) 0-based index into them of each element's N3."""
    pts, ptr = network.points, network.fibre_ptr
    extra: list[np.ndarray] = []
    n3: list[np.ndarray] = []
    axes = (np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    for f in range(network.n_fibres):
        fp = pts[ptr[f]:ptr[f + 1]]
        e = np.diff(fp, axis=0)
        el = np.linalg.norm(e, axis=1)
        h = max(10.0 * float(network.diameter[f]), 1.0)
        mid = fp[fp.shape[0] // 2]
        for ax in axes:
            cand = mid + h * ax
            v3 = cand - fp[:-1]
            sin = np.linalg.norm(np.cross(e, v3), axis=1) / np.maximum(
                el * np.linalg.norm(v3, axis=1), 1e-300)
            if (sin > 0.05).all():
                n3.append(np.full(e.shape[0], len(extra), dtype=np.int64))
                extra.append(cand)
                break
        else:  # per-element nodes
            idx = np.empty(e.shape[0], dtype=np.int64)
            for i in range(e.shape[0]):
                u = e[i] / max(el[i], 1e-300)
                ax = axes[int(np.argmin([abs(u @ a) for a in axes]))]
                perp = np.cross(u, ax)
                perp /= np.linalg.norm(perp)
                idx[i] = len(extra)
                extra.append(fp[i] + h * perp)
            n3.append(idx)
    coords = np.array(extra, dtype=np.float64).reshape(-1, 3)
    return coords, (np.concatenate(n3) if n3 else np.zeros(0, dtype=np.int64))


# ----------------------------------------------------------------------------- write
def write_keyword(path: str | os.PathLike, network: Network, materials: Sequence[Any],
                  contact: Mapping[str, float] | None = None,
                  title: str = "fibredyn nanofibre network", *,
                  shrf: float = 1.0, qr: int = 2, orientation_nodes: bool = True) -> None:
    """Write ``network`` as an LS-DYNA keyword deck (see the module doc), atomically.

    Parameters
    ----------
    materials : list of dict (or objects with the same attributes)
        ``{name, density (µg/µm³), youngs_modulus (GPa), poisson, yield_stress (GPa;
        inf = elastic, written as 1e20), tangent_modulus (GPa, None = 0),
        failure_plastic_strain (effective plastic strain at failure, None = off)}``;
        fibre ``f`` uses ``materials[network.material[f]]``.
    contact : dict
        ``{"fs", "fd", "dc"}`` (any subset; defaults 1.0, 0.7, 100.0 as in the seed
        paper); DC in µs/µm (= s/m).
    title : str
        *TITLE line (ASCII, ≤ 80 characters).
    shrf, qr : *SECTION_BEAM shear factor (LS-DYNA default 1.0) and quadrature rule
        (1…5, default 2 = 2×2 Gauss).
    orientation_nodes : generate N3 orientation nodes (default) or write N3 = 0.
    """
    mats = [_material(m, k) for k, m in enumerate(materials)]
    if not mats:
        raise ValueError("materials: at least one material is required")
    F = network.n_fibres
    if F == 0:
        raise ValueError("network: has no fibres")
    if network.material.min() < 0 or network.material.max() >= len(mats):
        raise ValueError(
            f"network.material: indices {int(network.material.min())}…"
            f"{int(network.material.max())} do not all lie in [0, {len(mats)}) (len(materials))"
        )
    c = dict(DEFAULT_CONTACT)
    if contact is not None:
        unknown = sorted(set(contact) - set(DEFAULT_CONTACT))
        if unknown:
            raise ValueError(f"contact: keys {unknown} are not known; allowed: fs, fd, dc")
        c.update(contact)
    for key in ("fs", "fd", "dc"):
        v = c[key]
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not math.isfinite(float(v)) or float(v) < 0.0:
            raise ValueError(f"contact.{key} = {v!r} is invalid; allowed: a finite number >= 0")
    shrf_f = float(shrf)
    if not (math.isfinite(shrf_f) and shrf_f > 0.0):
        raise ValueError(f"shrf = {shrf!r} is invalid; allowed: > 0")
    if isinstance(qr, bool) or not isinstance(qr, (int, np.integer)) or not 1 <= qr <= 5:
        raise ValueError(f"qr = {qr!r} is invalid; allowed: 1, 2, 3, 4 or 5")

    pts = network.points
    P = pts.shape[0]
    seg = network.segments()
    sfib = network.segment_fibre()
    E = seg.shape[0]
    if orientation_nodes:
        o_pts, o_idx = _orientation_nodes(network)
    else:
        o_pts, o_idx = np.zeros((0, 3)), None
    if P + o_pts.shape[0] > _MAX_ID8 or E > _MAX_ID8:
        raise ValueError("network: too many nodes/elements for 8-column ids")
    diam_u, sec_of_fibre = np.unique(network.diameter, return_inverse=True)

    L: list[str] = ["*KEYWORD", "*TITLE", _ascii(title, 80) or "fibredyn"]
    L += [
        "$ Written by fibredyn (fibredyn.io.lsdyna).",
        "$ Units: length um, time us, mass ug => force mN, stress GPa, energy nJ,",
        "$        density ug/um^3, velocity um/us (= m/s). This unit system is consistent.",
        f"{_CELL_TAG} {float(network.cell[0])!r} {float(network.cell[1])!r}",
        f"$ fibres: {F}  fibre nodes: {P}  orientation nodes: {o_pts.shape[0]}  beams: {E}",
    ]
    # nodes
    L += ["*NODE", "$#   nid               x               y               z      tc      rc"]
    for i in range(P):
        x, y, z = pts[i]
        L.append(f"{i + 1:>8d}{_fmt_real(x, 16)}{_fmt_real(y, 16)}{_fmt_real(z, 16)}"
                 f"{0:>8d}{0:>8d}")
    for k in range(o_pts.shape[0]):
        x, y, z = o_pts[k]
        L.append(f"{P + k + 1:>8d}{_fmt_real(x, 16)}{_fmt_real(y, 16)}{_fmt_real(z, 16)}"
                 f"{7:>8d}{7:>8d}")
    # materials
    for k, m in enumerate(mats):
        sigy = m.yield_stress if math.isfinite(m.yield_stress) else 1.0e20
        fail = NO_FAILURE if m.failure_plastic_strain is None else m.failure_plastic_strain
        L += [
            "*MAT_PIECEWISE_LINEAR_PLASTICITY",
            f"$ fibredyn material {k}: {_ascii(m.name, 60)}"
            + ("  (elastic: SIGY = 1e20)" if not math.isfinite(m.yield_stress) else ""),
            "$#     mid        ro         e        pr      sigy      etan      fail      tdel",
            _row10(k + 1, m.density, m.youngs_modulus, m.poisson, sigy, m.tangent_modulus,
                   fail, 0.0),
            "$#       c         p      lcss      lcsr        vp",
            _row10(0.0, 0.0, 0, 0, 0.0),
            "$#    eps1      eps2      eps3      eps4      eps5      eps6      eps7      eps8",
            _row10(*([0.0] * 8)),
            "$#     es1       es2       es3       es4       es5       es6       es7       es8",
            _row10(*([0.0] * 8)),
        ]
    # sections
    for s, d in enumerate(diam_u):
        L += [
            "*SECTION_BEAM",
            "$#   secid    elform      shrf   qr/irid       cst     scoor       nsm",
            _row10(s + 1, 1, shrf_f, int(qr), 1, 0.0, 0.0),
            "$#     ts1       ts2       tt1       tt2     nsloc     ntloc",
            _row10(float(d), float(d), 0.0, 0.0, 0.0, 0.0),
        ]
    # parts
    L.append("*PART")
    for f in range(F):
        L += [
            f"fibre {f}",
            "$#     pid     secid       mid     eosid      hgid      grav    adpopt      tmid",
            _row10(f + 1, int(sec_of_fibre[f]) + 1, int(network.material[f]) + 1, 0, 0, 0, 0, 0),
        ]
    # elements
    L += ["*ELEMENT_BEAM", "$#   eid     pid      n1      n2      n3"]
    for e in range(E):
        n3 = 0 if o_idx is None else P + int(o_idx[e]) + 1
        L.append(f"{e + 1:>8d}{int(sfib[e]) + 1:>8d}{int(seg[e, 0]) + 1:>8d}"
                 f"{int(seg[e, 1]) + 1:>8d}{n3:>8d}")
    # contact
    L += [
        "*CONTACT_AUTOMATIC_GENERAL",
        "$#   surfa     surfb  surfatyp  surfbtyp   saboxid   sbboxid      sapr      sbpr",
        _row10(0, 0, 5, 0, 0, 0, 0, 0),
        "$#      fs        fd        dc        vc       vdc    penchk        bt        dt",
        _row10(float(c["fs"]), float(c["fd"]), float(c["dc"]), 0.0, 0.0, 0, 0.0, 1.0e20),
        "$#    sfsa      sfsb      sast      sbst     sfsat     sfsbt       fsf       vsf",
        _row10(1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0),
        "*END",
    ]
    with atomic_output(path, "w") as fh:
        fh.write("\n".join(L) + "\n")


# ----------------------------------------------------------------------------- read
_INT_RE = re.compile(r"^[+-]?\d+$")
_REAL_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?$")


class _Parser:
    def __init__(self, path: str | os.PathLike):
        self.path = path

    def err(self, line: int | None, problem: str) -> KeywordError:
        return KeywordError(self.path, line, problem)

    def fields(self, text: str, widths: Sequence[int], ln: int) -> list[str]:
        if "," in text:
            parts = [p.strip() for p in text.split(",")]
            if len(parts) > len(widths):
                extra = parts[len(widths):]
                if any(extra):
                    raise self.err(ln, f"{len(parts)} comma-separated fields; at most "
                                   f"{len(widths)} expected")
                parts = parts[:len(widths)]
            return parts + [""] * (len(widths) - len(parts))
        out, pos = [], 0
        for w in widths:
            out.append(text[pos:pos + w].strip())
            pos += w
        return out

    def int_(self, s: str, ln: int, name: str, default: int | None = 0) -> int:
        if s == "":
            if default is None:
                raise self.err(ln, f"{name} is missing")
            return default
        if not _INT_RE.match(s):
            raise self.err(ln, f"{name} = {s!r} is not an integer")
        v = int(s)
        if abs(v) > _MAX_READ_INT:
            raise self.err(ln, f"{name} = {s!r} is out of range")
        return v

    def real(self, s: str, ln: int, name: str, default: float | None = 0.0) -> float:
        if s == "":
            if default is None:
                raise self.err(ln, f"{name} is missing")
            return default
        if len(s) > 40 or not _REAL_RE.match(s):
            raise self.err(ln, f"{name} = {s!r} is not a real number")
        v = float(s.replace("d", "e").replace("D", "e"))
        if not math.isfinite(v):
            raise self.err(ln, f"{name} = {s!r} is not finite")
        return v


def _split_blocks(path: str | os.PathLike, p: _Parser):
    """[(keyword, keyword line no, [(line no, text), ...]), ...] and the cell comment."""
    blocks: list[tuple[str, int, list[tuple[int, str]]]] = []
    cell = None
    current: list[tuple[int, str]] | None = None
    try:
        fh = open(path, encoding="latin-1", newline=None)
    except OSError as exc:
        raise p.err(None, f"cannot be opened ({exc})") from None
    with fh:
        for ln, raw in enumerate(fh, start=1):
            if len(raw) > 10_000:
                raise p.err(ln, "line longer than 10000 characters")
            text = raw.rstrip("\r\n")
            if text.startswith("$"):
                if text.startswith(_CELL_TAG):
                    vals = text[len(_CELL_TAG):].split()
                    if len(vals) != 2:
                        raise p.err(ln, "fibredyn-cell comment needs two numbers")
                    cell = (p.real(vals[0], ln, "cell Lx", None),
                            p.real(vals[1], ln, "cell Lz", None), ln)
                continue
            if text.startswith("*"):
                tokens = text.split()
                kw = tokens[0].upper()
                flags = tokens[1:]
                if kw == "*END":
                    break
                if any(t in ("+", "%", "-") for t in flags) or \
                        (kw == "*KEYWORD" and any(t.upper().startswith("LONG") for t in flags)):
                    raise p.err(ln, f"{text.strip()!r}: long/alternative field format is not "
                                "supported; write the deck in standard fixed or free format")
                if kw.startswith("*INCLUDE"):
                    raise p.err(ln, f"{kw} is not supported; merge included files first")
                current = []
                blocks.append((kw, ln, current))
                continue
            if current is None:
                if text.strip():
                    raise p.err(ln, "data before the first keyword")
                continue
            current.append((ln, text))
    return blocks, cell


def read_keyword(path: str | os.PathLike) -> Network:
    """Read a beam network back from an LS-DYNA keyword deck (see the module doc).

    Returns a :class:`Network` with ``meta`` = ``{"stage": "read_keyword", "source",
    "title", "lsdyna": {"pid", "secid", "mid"} per fibre, "n_skipped_nodes"}``.
    Raises :class:`KeywordError` for anything malformed or not representable
    (missing nodes/parts/sections, duplicate ids, non-numeric fields, a part that
    is not one simple chain of beams, nodes shared by two fibres, non-circular,
    hollow or tapered sections, no beams at all).
    """
    p = _Parser(path)
    if not Path(path).is_file():
        raise p.err(None, "does not exist or is not a regular file")
    blocks, cell_comment = _split_blocks(path, p)

    nodes: dict[int, tuple[float, float, float]] = {}
    node_line: dict[int, int] = {}
    elems: list[tuple[int, int, int, int, int]] = []  # eid, pid, n1, n2, line
    eids: set[int] = set()
    parts: dict[int, tuple[int, int, int]] = {}  # pid -> secid, mid, line
    sections: dict[int, tuple[float, int]] = {}  # secid -> diameter, line
    title = ""
    for kw, kln, lines in blocks:
        data = lines
        if kw == "*TITLE":
            title = data[0][1].strip() if data else ""
        elif kw == "*NODE":
            for ln, t in data:
                f = p.fields(t, (8, 16, 16, 16, 8, 8), ln)
                nid = p.int_(f[0], ln, "NID", None)
                if nid <= 0:
                    raise p.err(ln, f"NID = {nid} must be > 0")
                if nid in nodes:
                    raise p.err(ln, f"node {nid} defined twice (first at line {node_line[nid]})")
                nodes[nid] = (p.real(f[1], ln, "X"), p.real(f[2], ln, "Y"), p.real(f[3], ln, "Z"))
                node_line[nid] = ln
        elif kw == "*ELEMENT_BEAM":
            for ln, t in data:
                f = p.fields(t, (8, 8, 8, 8, 8, 8, 8, 8, 8, 8), ln)
                eid = p.int_(f[0], ln, "EID", None)
                pid = p.int_(f[1], ln, "PID", None)
                n1 = p.int_(f[2], ln, "N1", None)
                n2 = p.int_(f[3], ln, "N2", None)
                p.int_(f[4], ln, "N3")
                if eid in eids:
                    raise p.err(ln, f"beam element {eid} defined twice")
                if n1 == n2:
                    raise p.err(ln, f"beam element {eid} has N1 = N2 = {n1}")
                eids.add(eid)
                elems.append((eid, pid, n1, n2, ln))
        elif kw.startswith("*ELEMENT_BEAM"):
            raise p.err(kln, f"{kw} is not supported (only plain *ELEMENT_BEAM)")
        elif kw == "*PART":
            if len(data) % 2:
                raise p.err(data[-1][0] if data else kln,
                            "*PART needs pairs of lines (heading, PID/SECID/MID card)")
            for k in range(0, len(data), 2):
                ln, t = data[k + 1]
                f = p.fields(t, (10,) * 8, ln)
                pid = p.int_(f[0], ln, "PID", None)
                if pid in parts:
                    raise p.err(ln, f"part {pid} defined twice")
                parts[pid] = (p.int_(f[1], ln, "SECID", None), p.int_(f[2], ln, "MID", None), ln)
        elif kw.startswith("*PART_"):
            raise p.err(kln, f"{kw} is not supported (only plain *PART)")
        elif kw in ("*SECTION_BEAM", "*SECTION_BEAM_TITLE"):
            per = 3 if kw.endswith("_TITLE") else 2
            if len(data) % per:
                raise p.err(data[-1][0] if data else kln,
                            f"{kw} needs {per} lines per section")
            for k in range(0, len(data), per):
                (l1, t1), (l2, t2) = data[k + per - 2], data[k + per - 1]
                f1 = p.fields(t1, (10,) * 8, l1)
                secid = p.int_(f1[0], l1, "SECID", None)
                elform = p.int_(f1[1], l1, "ELFORM", 1)
                cst = p.int_(f1[4], l1, "CST", 0)
                if secid in sections:
                    raise p.err(l1, f"section {secid} defined twice")
                if elform not in (1, 4, 5, 11):
                    raise p.err(l1, f"section {secid}: ELFORM = {elform} is not supported; "
                                "allowed: 1, 4, 5, 11 (integrated beams)")
                if cst != 1:
                    raise p.err(l1, f"section {secid}: CST = {cst} is not supported; "
                                "allowed: 1 (circular)")
                f2 = p.fields(t2, (10,) * 6, l2)
                ts1 = p.real(f2[0], l2, "TS1", None)
                ts2 = p.real(f2[1], l2, "TS2", 0.0) or ts1
                tt1, tt2 = p.real(f2[2], l2, "TT1"), p.real(f2[3], l2, "TT2")
                if not ts1 > 0.0:
                    raise p.err(l2, f"section {secid}: TS1 = {ts1} must be > 0")
                if abs(ts2 - ts1) > 1e-12 * ts1:
                    raise p.err(l2, f"section {secid}: tapered (TS1 = {ts1}, TS2 = {ts2}) "
                                "is not supported")
                if tt1 != 0.0 or tt2 != 0.0:
                    raise p.err(l2, f"section {secid}: hollow (TT1/TT2 != 0) is not supported")
                sections[secid] = (ts1, l1)
    if not elems:
        raise p.err(None, "no *ELEMENT_BEAM elements found")

    # group elements by part
    by_part: dict[int, list[tuple[int, int, int, int, int]]] = {}
    for el in elems:
        eid, pid, n1, n2, ln = el
        for n in (n1, n2):
            if n not in nodes:
                raise p.err(ln, f"beam element {eid} references undefined node {n}")
        if pid not in parts:
            raise p.err(ln, f"beam element {eid} references undefined part {pid}")
        by_part.setdefault(pid, []).append(el)

    owner: dict[int, int] = {}
    fibres_nodes: list[list[int]] = []
    pids, secids, mids = [], [], []
    for pid in sorted(by_part):
        secid, mid, pln = parts[pid]
        if secid not in sections:
            raise p.err(pln, f"part {pid} references undefined section {secid}")
        if mid < 1:
            raise p.err(pln, f"part {pid}: MID = {mid} must be >= 1")
        chain = _chain(by_part[pid], pid, p)
        for n in chain:
            if n in owner:
                raise p.err(node_line[n], f"node {n} is shared by parts {owner[n]} and {pid}; "
                            "fibres cannot share nodes")
            owner[n] = pid
        fibres_nodes.append(chain)
        pids.append(pid)
        secids.append(secid)
        mids.append(mid)

    counts = np.array([len(c) for c in fibres_nodes], dtype=np.int64)
    ptr = np.zeros(len(fibres_nodes) + 1, dtype=np.int64)
    ptr[1:] = np.cumsum(counts)
    points = np.array([nodes[n] for c in fibres_nodes for n in c], dtype=np.float64)
    diameter = np.array([sections[s][0] for s in secids], dtype=np.float64)
    angle = np.empty(len(fibres_nodes))
    for fi in range(len(fibres_nodes)):
        a, b = points[ptr[fi]], points[ptr[fi + 1] - 1]
        th = math.atan2(b[2] - a[2], b[0] - a[0]) % math.pi
        angle[fi] = 0.0 if th >= math.pi else th
    if cell_comment is not None:
        lx, lz, cln = cell_comment
        if not (lx > 0.0 and lz > 0.0):
            raise p.err(cln, f"cell ({lx}, {lz}) must be > 0")
        cell = np.array([lx, lz])
    else:
        cell = np.array([points[:, 0].max(), points[:, 2].max()])
        if not (cell > 0).all():
            raise p.err(None, "no fibredyn-cell comment and the nodes do not span x, z > 0")
    return Network(
        points=points,
        fibre_ptr=ptr,
        diameter=diameter,
        material=np.array(mids, dtype=np.int64) - 1,
        cell=cell,
        angle=angle,
        meta={
            "stage": "read_keyword",
            "source": str(path),
            "title": title,
            "lsdyna": {"pid": pids, "secid": secids, "mid": mids},
            "n_skipped_nodes": int(len(nodes) - points.shape[0]),
        },
    )


def _chain(elems: list[tuple[int, int, int, int, int]], pid: int, p: _Parser) -> list[int]:
    """Node ids of a part's beams ordered along the (single, open) chain."""
    adj: dict[int, list[int]] = {}
    starts: set[int] = set()
    for _eid, _pid, n1, n2, ln in elems:
        adj.setdefault(n1, []).append(n2)
        adj.setdefault(n2, []).append(n1)
        starts.add(n1)
        if len(adj[n1]) > 2 or len(adj[n2]) > 2:
            raise p.err(ln, f"part {pid} branches at node {n1 if len(adj[n1]) > 2 else n2}; "
                        "a fibre must be a single chain of beams")
    ends = sorted(n for n, nb in adj.items() if len(nb) == 1)
    if len(ends) != 2:
        raise p.err(elems[0][4], f"part {pid} is a closed loop or has repeated elements; "
                    "a fibre must be an open chain")
    first = next((n for n in ends if n in starts), ends[0])
    chain, prev, cur = [first], None, first
    while True:
        nxt = [n for n in adj[cur] if n != prev]
        if not nxt:
            break
        prev, cur = cur, nxt[0]
        chain.append(cur)
    if len(chain) != len(adj):
        raise p.err(elems[0][4], f"part {pid} is not connected (its beams form "
                    f"{'several' if len(chain) < len(adj) else 'an invalid'} chains)")
    return chain
