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

The whole tensile test
----------------------
:func:`write_tensile_deck` writes the same network cards (with the package's
section rule as a user ``*INTEGRATION_BEAM``, CST = 2) plus the rigid frame halves
as ``*CONSTRAINED_NODAL_RIGID_BODY`` node sets of the tied fibre ends, their motion
(``*BOUNDARY_PRESCRIBED_MOTION_RIGID`` + ``*DEFINE_CURVE``), contact, control and
database cards: a deck that runs as is (``ls-dyna i=tensile_test.k``). See its
docstring and ``docs/lsdyna.md``.

Reading
-------
:func:`read_keyword` reads ``*NODE``, ``*ELEMENT_BEAM``, ``*PART``,
``*SECTION_BEAM`` (also ``_TITLE``) and ``*INTEGRATION_BEAM``, in fixed or
comma-separated free format; other keywords (the frame, motion, control and
database cards of a tensile deck included) are skipped, ``*INCLUDE`` and long
format are refused. Each part owning beam elements is one fibre (ascending PID),
its nodes ordered by following the connectivity from an end (the end that is an N1,
else the lower NID); nodes used only as N3 are skipped. Diameter = TS1 of the part's
section (solid circular: CST = 1, or CST = 2 with TT1 = TS1 and a user rule with
RA = π/4 and weights summing to 1), material = MID − 1, angle from the end-to-end chord in the x–z plane,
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

__all__ = ["KeywordError", "DEFAULT_CONTACT", "FramePart", "LoadPlan", "read_keyword",
           "tensile_plan", "write_keyword", "write_tensile_deck"]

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
        # positional/“g” form and scientific form at this many significant digits:
        # the first that fits keeps the most digits (e.g. -2.857e-4, not -0.000286)
        for g in (f"{x:.{prec}g}", f"{x:.{prec - 1}e}"):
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
def _check_contact(contact: Mapping[str, float] | None) -> dict[str, float]:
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
    return {k: float(v) for k, v in c.items()}


def _check_materials(network: Network, materials: Sequence[Any]) -> list[_Mat]:
    mats = [_material(m, k) for k, m in enumerate(materials)]
    if not mats:
        raise ValueError("materials: at least one material is required")
    if network.n_fibres == 0:
        raise ValueError("network: has no fibres")
    if network.material.min() < 0 or network.material.max() >= len(mats):
        raise ValueError(
            f"network.material: indices {int(network.material.min())}…"
            f"{int(network.material.max())} do not all lie in [0, {len(mats)}) (len(materials))"
        )
    return mats


@dataclass(frozen=True)
class _Rule:
    """A user cross-section integration rule of a solid circle (*INTEGRATION_BEAM, ICST = 0).

    ``s, t`` are the points' coordinates normalised by the half-thicknesses
    TS1/2 = TT1/2 = radius (so they are the unit-radius coordinates), ``wf`` the area
    fractions A_i/A (sum 1); RA = A/(TS1·TT1) = π/4 for a circle in its square.
    """

    s: np.ndarray
    t: np.ndarray
    wf: np.ndarray


#: relative area of a solid circle of diameter d in its d × d square (RA of *INTEGRATION_BEAM)
CIRCLE_RA = math.pi / 4.0


def _network_cards(network: Network, mats: list[_Mat], shrf: np.ndarray, qr: int,
                   rule: _Rule | None, orientation_nodes: bool
                   ) -> tuple[list[str], dict[str, int]]:
    """*NODE, *MAT_024, [*INTEGRATION_BEAM], *SECTION_BEAM, *PART and *ELEMENT_BEAM lines.

    ``shrf``: (F,) shear factor per fibre; one section per distinct (diameter, shrf).
    ``rule`` None: CST = 1 (circular) with quadrature ``qr``; else CST = 2 with the
    user rule (QR/IRID = −SECID, one rule per section). Returns the lines and
    ``{"P", "n_orient", "E", "F"}`` (fibre nodes, orientation nodes, beams, fibres).
    """
    F = network.n_fibres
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
    keys = np.stack([np.asarray(network.diameter, dtype=float), np.asarray(shrf, dtype=float)],
                    axis=1)
    sec_keys, sec_of_fibre = np.unique(keys, axis=0, return_inverse=True)
    sec_of_fibre = np.asarray(sec_of_fibre).ravel()

    L: list[str] = ["*NODE", "$#   nid               x               y               z      tc      rc"]
    for i in range(P):
        x, y, z = pts[i]
        L.append(f"{i + 1:>8d}{_fmt_real(x, 16)}{_fmt_real(y, 16)}{_fmt_real(z, 16)}"
                 f"{0:>8d}{0:>8d}")
    for k in range(o_pts.shape[0]):
        x, y, z = o_pts[k]
        L.append(f"{P + k + 1:>8d}{_fmt_real(x, 16)}{_fmt_real(y, 16)}{_fmt_real(z, 16)}"
                 f"{7:>8d}{7:>8d}")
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
    for s, (d, sh) in enumerate(sec_keys):
        d = float(d)
        if rule is None:
            L += [
                "*SECTION_BEAM",
                "$#   secid    elform      shrf   qr/irid       cst     scoor       nsm",
                _row10(s + 1, 1, float(sh), int(qr), 1, 0.0, 0.0),
                "$#     ts1       ts2       tt1       tt2     nsloc     ntloc",
                _row10(d, d, 0.0, 0.0, 0.0, 0.0),
            ]
            continue
        L += [
            "*INTEGRATION_BEAM",
            f"$ solid circle of diameter TS1 = TT1 = {d!r} um: RA = pi/4, points at the",
            "$ unit-radius coordinates (S, T) of fibredyn's section rule, WF = area fraction",
            "$#    irid       nip        ra      icst",
            _row10(s + 1, int(rule.s.size), CIRCLE_RA, 0),
            "$#       s         t        wf       pid",
        ]
        L += [_row10(float(a), float(b), float(w), 0)
              for a, b, w in zip(rule.s, rule.t, rule.wf, strict=True)]
        L += [
            "*SECTION_BEAM",
            "$#   secid    elform      shrf   qr/irid       cst     scoor       nsm",
            _row10(s + 1, 1, float(sh), -(s + 1), 2, 0.0, 0.0),
            "$#     ts1       ts2       tt1       tt2     nsloc     ntloc",
            _row10(d, d, d, d, 0.0, 0.0),
        ]
    L.append("*PART")
    for f in range(F):
        L += [
            f"fibre {f}",
            "$#     pid     secid       mid     eosid      hgid      grav    adpopt      tmid",
            _row10(f + 1, int(sec_of_fibre[f]) + 1, int(network.material[f]) + 1, 0, 0, 0, 0, 0),
        ]
    L += ["*ELEMENT_BEAM", "$#   eid     pid      n1      n2      n3"]
    for e in range(E):
        n3 = 0 if o_idx is None else P + int(o_idx[e]) + 1
        L.append(f"{e + 1:>8d}{int(sfib[e]) + 1:>8d}{int(seg[e, 0]) + 1:>8d}"
                 f"{int(seg[e, 1]) + 1:>8d}{n3:>8d}")
    return L, {"P": P, "n_orient": int(o_pts.shape[0]), "E": E, "F": F}


def _contact_cards(c: Mapping[str, float], sfs: float = 1.0) -> list[str]:
    """*CONTACT_AUTOMATIC_GENERAL over all parts (beam surfaces), friction FS, FD, DC;
    SFSA = SFSB = ``sfs`` (penalty scale factors)."""
    return [
        "*CONTACT_AUTOMATIC_GENERAL",
        "$#   surfa     surfb  surfatyp  surfbtyp   saboxid   sbboxid      sapr      sbpr",
        _row10(0, 0, 5, 0, 0, 0, 0, 0),
        "$#      fs        fd        dc        vc       vdc    penchk        bt        dt",
        _row10(float(c["fs"]), float(c["fd"]), float(c["dc"]), 0.0, 0.0, 0, 0.0, 1.0e20),
        "$#    sfsa      sfsb      sast      sbst     sfsat     sfsbt       fsf       vsf",
        _row10(float(sfs), float(sfs), 0.0, 0.0, 1.0, 1.0, 1.0, 1.0),
    ]


def _header(title: str, network: Network, n: Mapping[str, int], what: str) -> list[str]:
    return [
        "*KEYWORD", "*TITLE", _ascii(title, 80) or "fibredyn",
        "$ Written by fibredyn (fibredyn.io.lsdyna):",
        f"$ {what}.",
        "$ Units: length um, time us, mass ug => force mN, stress GPa, energy nJ,",
        "$        density ug/um^3, velocity um/us (= m/s). A consistent system.",
        f"{_CELL_TAG} {float(network.cell[0])!r} {float(network.cell[1])!r}",
        f"$ fibres: {n['F']}  fibre nodes: {n['P']}  orientation nodes: {n['n_orient']}"
        f"  beams: {n['E']}",
    ]


def write_keyword(path: str | os.PathLike, network: Network, materials: Sequence[Any],
                  contact: Mapping[str, float] | None = None,
                  title: str = "fibredyn nanofibre network", *,
                  shrf: float = 1.0, qr: int = 2, orientation_nodes: bool = True) -> None:
    """Write ``network`` as an LS-DYNA keyword deck (see the module doc), atomically.

    The deck holds the network only (nodes, beams, material, sections, parts and the
    contact definition); :func:`write_tensile_deck` writes the whole tensile test.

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
    mats = _check_materials(network, materials)
    c = _check_contact(contact)
    shrf_f = float(shrf)
    if not (math.isfinite(shrf_f) and shrf_f > 0.0):
        raise ValueError(f"shrf = {shrf!r} is invalid; allowed: > 0")
    if isinstance(qr, bool) or not isinstance(qr, (int, np.integer)) or not 1 <= qr <= 5:
        raise ValueError(f"qr = {qr!r} is invalid; allowed: 1, 2, 3, 4 or 5")
    body, n = _network_cards(network, mats, np.full(network.n_fibres, shrf_f), int(qr), None,
                             orientation_nodes)
    L = _header(title, network, n, "nanofibre network") + body + _contact_cards(c) + ["*END"]
    with atomic_output(path, "w") as fh:
        fh.write("\n".join(L) + "\n")


# ----------------------------------------------------------------------------- tensile deck
@dataclass(frozen=True)
class FramePart:
    """One rigid part of the cut frame as the tensile test builds it.

    ``nodes``: 0-based fibre end nodes tied to it; ``dof``: the translation it is
    pulled along (0 = x, 2 = z) or None when clamped; ``velocity``: its speed after
    the ramp, µm/µs (= m/s); ``length``: the cell length its strain refers to, µm.
    """

    name: str
    nodes: np.ndarray
    dof: int | None
    velocity: float
    length: float


@dataclass(frozen=True)
class LoadPlan:
    """Frame parts and loading of :func:`~fibredyn.procedures.tensile.tensile_test`:
    ``parts`` (clamped ones first), ``t_ramp`` and ``t_end`` in µs, and
    ``displacement(part, t)`` (µm) of a moving part."""

    parts: tuple[FramePart, ...]
    t_ramp: float
    t_end: float

    def displacement(self, part: FramePart, t: float) -> float:
        from fibredyn.procedures.tensile import _smooth_displacement

        return float(_smooth_displacement(part.velocity, self.t_ramp)(float(t)))


def tensile_plan(network: Network, materials: Sequence[Any], options: Any) -> LoadPlan:
    """The frame parts and the motion of the package's tensile test for ``network``.

    The end nodes of each part come from :mod:`fibredyn.procedures.frame` (the same
    functions :func:`~fibredyn.procedures.tensile.tensile_test` calls); the moving
    parts, speeds and times follow ``tensile_test``: ``tension`` pulls the right half
    in +x, ``shear`` moves it in +z, ``biaxial`` pulls the right side in +x and the
    top side in +z (each at its own length × the strain rate); every other DOF of
    every part is fixed. Speed = ``options.frame_speed(Lx)``, ramp time
    ``ramp_strain`` × Lx / speed, end time ``max_strain`` × Lx / speed + ramp / 2
    (so the displacement at the end is exactly ``max_strain`` × Lx).
    """
    from fibredyn.model import Model
    from fibredyn.procedures.frame import (
        direction_angle,
        network_origin,
        split_halves,
        split_sides,
    )

    direction = getattr(options, "direction", "x")
    if direction_angle(direction) != 0.0:
        raise ValueError(f"test.direction = {direction!r}: the LS-DYNA deck is written for "
                         "the paper's test along x only (use 'x')")
    tie = getattr(options, "tie", "clamped")
    if tie != "clamped":
        raise ValueError(f"test.tie = {tie!r}: the LS-DYNA deck ties the fibre ends to the "
                         "frame as nodal rigid bodies, i.e. 'clamped' only")
    origin = getattr(options, "origin", None)
    origin = network_origin(network) if origin is None else tuple(origin)
    model = Model.from_network(network, list(materials))
    cell = np.asarray(network.cell, dtype=float)
    Lx, Lz = float(cell[0]), float(cell[1])
    vel = options.frame_speed(Lx)
    if options.load == "biaxial":
        sides = split_sides(model, model.x0, cell, origin=origin)
        spec = [("left", None, Lx), ("bottom", None, Lz), ("right", 0, Lx), ("top", 2, Lz)]
    else:
        left, right = split_halves(model, model.x0, cell, origin=origin)
        sides = {"left": left, "right": right}
        spec = [("left", None, Lx), ("right", 0 if options.load == "tension" else 2, Lx)]
    parts = []
    for name, dof, length in spec:
        nodes = np.asarray(sides[name], dtype=np.int64)
        if nodes.size == 0:
            raise ValueError(f"network: no fibre end on the frame part '{name}'; "
                             "the test needs fibres tied to every part of the frame")
        parts.append(FramePart(name, nodes, dof, vel * length / Lx if dof is not None else 0.0,
                               length))
    t_ramp = float(options.ramp_strain) * Lx / vel
    t_end = float(options.max_strain) * Lx / vel + 0.5 * t_ramp
    return LoadPlan(tuple(parts), t_ramp, t_end)


def _curve_cards(lcid: int, points: Sequence[tuple[float, float]], title: str) -> list[str]:
    L = ["*DEFINE_CURVE", f"$ {title}",
         "$#    lcid      sidr       sfa       sfo      offa      offo    dattyp",
         _row10(lcid, 0, 1.0, 1.0, 0.0, 0.0, 0),
         "$#                a1                  o1"]
    L += [f"{_fmt_real(a, 20)}{_fmt_real(o, 20)}" for a, o in points]
    return L


def _node_set_cards(sid: int, nodes: np.ndarray, title: str) -> list[str]:
    L = ["*SET_NODE_LIST", f"$ {title}", "$#     sid       da1       da2       da3       da4",
         _row10(sid, 0.0, 0.0, 0.0, 0.0), "$#    nid1      nid2      nid3      nid4      nid5"
         "      nid6      nid7      nid8"]
    ids = [int(n) + 1 for n in nodes]
    L += [_row10(*ids[k:k + 8]) for k in range(0, len(ids), 8)]
    return L


def write_tensile_deck(path: str | os.PathLike, network: Network, materials: Sequence[Any],
                       options: Any, title: str = "fibredyn tensile test", *,
                       plot_intervals: int = 50, orientation_nodes: bool = True,
                       ramp_points: int = 40) -> LoadPlan:
    """Write the whole mechanical test as a runnable LS-DYNA deck (``ls-dyna i=PATH``).

    ``options`` is the :class:`~fibredyn.procedures.tensile.TensileOptions` of the run
    (``CaseConfig.to_tensile_options()``), ``materials`` the ElastoPlastic list. The
    deck holds, in the package's units (µm, µs, µg, mN, GPa; stated in its header):

    * the network as in :func:`write_keyword` — nodes, orientation nodes,
      *MAT_PIECEWISE_LINEAR_PLASTICITY (FAIL = effective plastic strain at failure,
      or 1e21 when ``options.failure`` is off), *PART per fibre, *ELEMENT_BEAM — with
      Hughes–Liu *SECTION_BEAM (ELFORM 1, CST 2) integrated by the package's own
      section rule written as *INTEGRATION_BEAM (``options.section``; SHRF = its
      shear factor, or Cowper's 6(1+ν)/(7+6ν) of the fibre's material);
    * one *SET_NODE_LIST and *CONSTRAINED_NODAL_RIGID_BODY per frame part, holding
      exactly the fibre end nodes the package ties to it (:func:`tensile_plan`); a
      part of a single end node is that node (no rigid body);
    * *BOUNDARY_PRESCRIBED_MOTION_RIGID (_NODE for a one-node part) on all six DOFs
      of every part (VAD = 2, displacement): a zero curve on the fixed DOFs, and on
      the pulled DOF a
      *DEFINE_CURVE of the package's displacement u(t) (the C¹ ramp sampled at
      ``ramp_points`` times, then linear: ``max_strain`` × length at the end time,
      continued to 1.1 × the end time);
    * *CONTACT_AUTOMATIC_GENERAL (FS, FD, DC of ``options.contact``, zero for
      "frictionless", SFSA = SFSB = ``options.penalty_scale``; none for "none";
      "bonded" is refused);
    * *CONTROL_TERMINATION (ENDTIM = end time), *CONTROL_TIMESTEP (TSSFAC =
      ``options.safety``; DT2MS = −target_dt/safety for mass scaling),
      *CONTROL_ENERGY, *DAMPING_GLOBAL (when ``options.damping`` > 0);
    * *DATABASE_BINARY_D3PLOT (``plot_intervals`` frames), *DATABASE_GLSTAT,
      *DATABASE_BNDOUT (the reaction of the prescribed motion), *DATABASE_RBDOUT,
      *DATABASE_NODFOR with a *DATABASE_NODAL_FORCE_GROUP per frame part, at
      ``options.output_points`` intervals.

    ``options.stop_at_failure`` has no LS-DYNA counterpart (the deck runs to the end
    time). Returns the :class:`LoadPlan` written. Raises ValueError naming the field
    for what cannot be written.
    """
    opt = options
    if opt.contact.mode == "bonded":
        raise ValueError("test.contact = 'bonded' cannot be written to the LS-DYNA deck "
                         "(welded crossings have no *CONTACT_AUTOMATIC_GENERAL form); "
                         "allowed: 'frictional', 'frictionless', 'none'")
    if isinstance(plot_intervals, bool) or not isinstance(plot_intervals, (int, np.integer)) \
            or plot_intervals < 1:
        raise ValueError(f"plot_intervals = {plot_intervals!r} is invalid; allowed: an integer >= 1")
    if isinstance(ramp_points, bool) or not isinstance(ramp_points, (int, np.integer)) \
            or ramp_points < 2:
        raise ValueError(f"ramp_points = {ramp_points!r} is invalid; allowed: an integer >= 2")
    mat_objs = list(materials)
    if not opt.failure:
        mat_objs = [m.with_failure(False) for m in mat_objs]
    mats = _check_materials(network, mat_objs)
    plan = tensile_plan(network, materials, opt)
    from fibredyn.elements.section import cowper_shear_factor

    sec = opt.section
    nu = np.array([mats[int(m)].poisson for m in network.material])
    shrf = np.full(network.n_fibres, float(sec.shear_factor)) if sec.shear_factor is not None \
        else np.array([cowper_shear_factor(float(v)) for v in nu])
    y, z, w = sec.points()
    rule = _Rule(np.asarray(y), np.asarray(z), np.asarray(w) / math.pi)
    body, n = _network_cards(network, mats, shrf, 2, rule, orientation_nodes)

    F = network.n_fibres
    t_end, t_ramp = plan.t_end, plan.t_ramp
    what = f"{opt.load} test of the network, rigid frame cut at its centre"
    L = _header(title, network, n, what)
    L += [
        f"$ Load: {opt.load}; end time {t_end:.9g} us; ramp {t_ramp:.9g} us;",
        f"$ contact: {opt.contact.mode}.",
    ]
    if opt.contact.work_of_adhesion > 0.0:
        L += [f"$ Adhesion (W = {opt.contact.work_of_adhesion:.6g} mN/um) is not "
              "written:", "$ this deck's contact does not adhere."]
    L += [
        "$ Frame parts (nodal rigid bodies of the tied fibre ends):",
    ]
    for k, part in enumerate(plan.parts):
        how = "clamped (all DOFs)" if part.dof is None else \
            f"pulled in +{'xyz'[part.dof]} at {part.velocity!r} um/us, other DOFs fixed"
        who = f"PID {F + k + 1}" if part.nodes.size > 1 else \
            f"node {int(part.nodes[0]) + 1} (one end: prescribed directly)"
        L += [f"$   {who} / node set {k + 1}: {part.name}, {part.nodes.size} fibre end(s),",
              f"$     {how}"]
    L += body
    # frame: node sets and nodal rigid bodies
    for k, part in enumerate(plan.parts):
        L += _node_set_cards(k + 1, part.nodes, f"frame part {part.name}: tied fibre end nodes")
    for k, part in enumerate(plan.parts):
        if part.nodes.size < 2:  # a rigid body of one node is that node
            continue
        L += ["*CONSTRAINED_NODAL_RIGID_BODY", f"$ frame part {part.name}",
              "$#     pid       cid      nsid     pnode      iprt    drflag    rrflag",
              _row10(F + k + 1, 0, k + 1, 0, 0, 0, 0)]
    # curves: 1 = zero, 2.. = displacement of each moving part
    # both curves go on past the end time (to 1.1 × it) so that the last step, which
    # may overshoot ENDTIM, still interpolates
    t_past = 1.1 * t_end
    L += _curve_cards(1, [(0.0, 0.0), (t_past, 0.0)], "zero displacement (fixed DOFs)")
    lcid: dict[int, int] = {}
    for k, part in enumerate(plan.parts):
        if part.dof is None:
            continue
        ts = list(np.linspace(0.0, t_ramp, int(ramp_points))) if t_ramp > 0 else [0.0]
        ts += [t_end, t_past]
        pts = [(float(t), plan.displacement(part, t)) for t in ts]
        lcid[k] = 2 + len(lcid)
        L += _curve_cards(lcid[k], pts, f"displacement of {part.name} (um) vs time (us)")
    # prescribed motion of every DOF of every part (displacement, VAD = 2): the nodal
    # rigid bodies by PID, a part of a single end node by its NID
    dof_codes = (1, 2, 3, 5, 6, 7)  # x, y, z translations; x, y, z rotations
    for kw, single in (("*BOUNDARY_PRESCRIBED_MOTION_RIGID", False),
                       ("*BOUNDARY_PRESCRIBED_MOTION_NODE", True)):
        rows = []
        for k, part in enumerate(plan.parts):
            if (part.nodes.size < 2) != single:
                continue
            ident = int(part.nodes[0]) + 1 if single else F + k + 1
            for d, code in enumerate(dof_codes):
                lc = lcid[k] if (part.dof is not None and d == part.dof) else 1
                rows.append(_row10(ident, code, 2, lc, 1.0, 0, 1.0e28, 0.0))
        if rows:
            L += [kw, f"$#    {'nid' if single else 'pid'}       dof       vad      lcid"
                  "        sf       vid     death     birth"] + rows
    # contact
    if opt.contact.mode != "none":
        fr = opt.contact
        c = _check_contact({"fs": fr.fs, "fd": fr.fd, "dc": fr.dc}
                           if opt.contact.mode == "frictional" else {"fs": 0.0, "fd": 0.0, "dc": 0.0})
        L += _contact_cards(c, float(opt.contact.penalty_scale))
    # control
    dt2ms = -float(opt.target_dt) / float(opt.safety) if opt.target_dt is not None else 0.0
    L += ["*CONTROL_TERMINATION", "$#  endtim    endcyc     dtmin    endeng    endmas",
          _row10(t_end, 0, 0.0, 0.0, 0.0),
          "*CONTROL_TIMESTEP",
          "$#  dtinit    tssfac      isdo    tslimt     dt2ms      lctm     erode     ms1st",
          _row10(0.0, float(opt.safety), 0, 0.0, dt2ms, 0, 0, 0),
          "*CONTROL_ENERGY", "$#    hgen      rwen    slnten     rylen",
          _row10(2, 2, 2, 2)]
    if opt.damping > 0:
        L += ["*DAMPING_GLOBAL", "$ mass-proportional damping alpha (1/us): f = -alpha m v",
              "$#    lcid    valdmp", _row10(0, float(opt.damping))]
    # database
    dt_hist = t_end / max(10, int(opt.output_points))
    L += ["*DATABASE_BINARY_D3PLOT", "$#      dt      lcdt      beam     npltc    psetid",
          _row10(t_end / int(plot_intervals))]
    for kw in ("*DATABASE_GLSTAT", "*DATABASE_BNDOUT", "*DATABASE_RBDOUT", "*DATABASE_NODFOR"):
        L += [kw, "$#      dt    binary", _row10(dt_hist, 1)]
    for k, part in enumerate(plan.parts):
        L += ["*DATABASE_NODAL_FORCE_GROUP", f"$ force on the tied ends of {part.name}",
              "$#    nsid       cid", _row10(k + 1, 0)]
    L.append("*END")
    with atomic_output(path, "w") as fh:
        fh.write("\n".join(L) + "\n")
    return plan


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
    user_sections: dict[int, tuple[int, int]] = {}  # CST = 2 secid -> IRID, line
    rules: dict[int, tuple[float, float, int]] = {}  # IRID -> RA, sum of WF, line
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
                qr = p.int_(f1[3], l1, "QR/IRID", 2)
                cst = p.int_(f1[4], l1, "CST", 0)
                if secid in sections:
                    raise p.err(l1, f"section {secid} defined twice")
                if elform not in (1, 4, 5, 11):
                    raise p.err(l1, f"section {secid}: ELFORM = {elform} is not supported; "
                                "allowed: 1, 4, 5, 11 (integrated beams)")
                if cst not in (1, 2) or (cst == 2 and qr >= 0):
                    raise p.err(l1, f"section {secid}: CST = {cst} (QR/IRID = {qr}) is not "
                                "supported; allowed: 1 (circular), or 2 with a user "
                                "*INTEGRATION_BEAM rule of a solid circle (QR/IRID < 0)")
                f2 = p.fields(t2, (10,) * 6, l2)
                ts1 = p.real(f2[0], l2, "TS1", None)
                ts2 = p.real(f2[1], l2, "TS2", 0.0) or ts1
                tt1, tt2 = p.real(f2[2], l2, "TT1"), p.real(f2[3], l2, "TT2")
                if not ts1 > 0.0:
                    raise p.err(l2, f"section {secid}: TS1 = {ts1} must be > 0")
                if abs(ts2 - ts1) > 1e-12 * ts1:
                    raise p.err(l2, f"section {secid}: tapered (TS1 = {ts1}, TS2 = {ts2}) "
                                "is not supported")
                if cst == 1 and (tt1 != 0.0 or tt2 != 0.0):
                    raise p.err(l2, f"section {secid}: hollow (TT1/TT2 != 0) is not supported")
                if cst == 2 and any(abs(v - ts1) > 1e-12 * ts1 for v in (tt1, tt2 or tt1)):
                    raise p.err(l2, f"section {secid}: CST = 2 needs TT1 = TT2 = TS1 (the "
                                f"square around a circle), got TT1 = {tt1}, TT2 = {tt2}")
                sections[secid] = (ts1, l1)
                if cst == 2:
                    user_sections[secid] = (-qr, l1)
        elif kw == "*INTEGRATION_BEAM":
            k = 0
            while k < len(data):
                ln, t = data[k]
                f = p.fields(t, (10,) * 5, ln)
                irid = p.int_(f[0], ln, "IRID", None)
                nip = p.int_(f[1], ln, "NIP", 0)
                ra = p.real(f[2], ln, "RA", 0.0)
                icst = p.int_(f[3], ln, "ICST", 0)
                if irid in rules:
                    raise p.err(ln, f"*INTEGRATION_BEAM {irid} defined twice")
                if icst != 0 or not 1 <= nip <= 10_000 or k + 1 + nip > len(data):
                    raise p.err(ln, f"*INTEGRATION_BEAM {irid}: ICST = {icst}, NIP = {nip} "
                                "is not supported; allowed: ICST = 0 with NIP point cards")
                wf = 0.0
                for ln2, t2 in data[k + 1:k + 1 + nip]:
                    g = p.fields(t2, (10,) * 4, ln2)
                    for name, v in (("S", g[0]), ("T", g[1])):
                        if abs(p.real(v, ln2, name, None)) > 1.0:
                            raise p.err(ln2, f"*INTEGRATION_BEAM {irid}: |{name}| > 1")
                    wf += p.real(g[2], ln2, "WF", None)
                rules[irid] = (ra, wf, ln)
                k += 1 + nip
    if not elems:
        raise p.err(None, "no *ELEMENT_BEAM elements found")
    for secid, (irid, sln) in user_sections.items():
        if irid not in rules:
            raise p.err(sln, f"section {secid} references undefined *INTEGRATION_BEAM {irid}")
        ra, wf, rln = rules[irid]
        if abs(ra - CIRCLE_RA) > 1e-4 or abs(wf - 1.0) > 1e-4:
            raise p.err(rln, f"*INTEGRATION_BEAM {irid}: RA = {ra}, sum of WF = {wf} is not a "
                        f"solid circle in its square; allowed: RA = pi/4, sum of WF = 1")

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
