"""Random networks of straight (optionally wavy) continuous fibres in the cell.

This is step one of the seed paper's procedure: planar (x–z) positions of fibres
randomly distributed in the cell, each fibre in its own horizontal plane (y).

Geometry of one fibre
---------------------
A point ``p`` is drawn uniformly in the cell ``[0, Lx] × [0, Lz]`` and an in-plane
angle ``θ ∈ [0, π)`` from the orientation distribution (``θ`` is measured in the
x–z plane from +x towards +z). The infinite line through ``p`` with direction
``(cos θ, sin θ)`` is clipped to the cell boundary, which gives a straight chord
spanning the cell from boundary to boundary; its end coordinates lying on the
boundary are set exactly (``0`` or ``Lx``/``Lz``). Chords shorter than
``min_length`` (default: 2 element lengths; they occur near the corners) are
rejected and the fibre is drawn again from scratch (new point, new angle); the
number of rejections is recorded in ``meta["n_rejected"]``. Note that placing
lines through uniform points samples chords with probability proportional to
their length (the usual "random line through a random point" construction); the
angle distribution of the accepted fibres is the requested one up to the tiny
bias of the rejections.

Optional in-plane waviness: the centre line is displaced perpendicular to the
chord (in the x–z plane) by ``± A sin(π m s / L)``, ``s ∈ [0, L]`` along the chord,
with ``m = max(1, round(2 L / λ))`` half-waves, so both ends stay exactly on the
boundary and the realised wavelength ``2L/m`` is the nearest to ``λ`` that fits.
The sign is random per fibre. Interior points of a wavy fibre meeting the
boundary at a shallow angle may lie up to ``A`` outside the cell.

Discretisation: ``n = ceil(length / element_length)`` segments of equal length
(straight: exactly equal; wavy: equal arc-length steps along a fine polyline of the
sine, so the segment chords are equal to within their chord-vs-arc difference,
~1e-3 relative for A/λ ~ 0.05 at 20 elements per wavelength). The points are the FE nodes.

Vertical stacking: fibre ``k`` (generation order) has its centre line at
``y = y0 + k * plane_spacing + r_k`` (``r_k`` its radius), i.e. fibre 0 rests on the
plane ``y = y0`` (the substrate) and every fibre lies in its own plane. With
``plane_spacing >= max diameter`` (enforced) no two fibres touch; the default is
1.5 × the largest sampled diameter.

Amount of fibre
---------------
Exactly one of ``n_fibres``, ``length_density`` (µm of fibre per µm² of cell,
target length ``λ Lx Lz``) or ``basis_weight`` (g/m², target mass
``bw · 1e-6 · Lx Lz`` µg since 1 µg/µm² = 1e6 g/m², fibre mass ``ρ π d²/4 · length``).
For a target, fibres are added one at a time until the running total reaches the
target; the last fibre (the one that crosses the target) is kept if the total with
it is at least as close to the target as the total without it, otherwise dropped
(its random draws are still consumed). So the realised total is within half a
fibre (length or mass) of the target, except that at least one fibre is always
kept even when the target is below half of it. ``meta["dropped_last"]`` records
whether the crossing fibre was dropped.

Reproducibility
---------------
``numpy.random.Generator(PCG64(seed))``; per attempt the draws are, in order:
uniform x, uniform z, the angle; per accepted fibre then: diameter, waviness sign
(always drawn, so switching waviness on does not move the fibres), material (only
for a :class:`MaterialMixture`). Geometry uses scalar ``math`` functions and plain
IEEE arithmetic (no SIMD-dispatched ufuncs, sums with ``math.fsum``), so a seed
gives bit-identical arrays for the same NumPy version on IEEE-754 platforms (the
distribution samplers' own ``log``/``exp``/``cos`` calls come from the C library).

Units: µm, µg/µm³, rad.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from fibredyn.network.distributions import (
    Diameter,
    Fixed,
    FixedAngle,
    Isotropic,
    Lognormal,
    MaterialMixture,
    Normal,
    Orientation,
    TableOrientation,
    VonMises,
    _bad,
    _nonneg,
    _positive,
    _real,
    parse_material,
    wrap_pi,
)
from fibredyn.network.spec import MAX_FIBRES, GenerationOptions, NetworkConfig
from fibredyn.network.types import Network

__all__ = [
    "Fixed",
    "Lognormal",
    "Normal",
    "Isotropic",
    "VonMises",
    "TableOrientation",
    "FixedAngle",
    "MaterialMixture",
    "parse_diameter",
    "parse_orientation",
    "parse_material",
    "clip_line_to_cell",
    "generate_network",
]

GENERATOR_VERSION = 1
_MAX_POINTS = 20_000_000
_MAX_CONSECUTIVE_REJECTIONS = 10_000


_wrap_pi = wrap_pi
_DIAMETERS = {"fixed": Fixed, "lognormal": Lognormal, "normal": Normal}
_ORIENTATIONS = {"isotropic": Isotropic, "von_mises": VonMises, "table": TableOrientation,
                 "fixed": FixedAngle}


def _record(kinds: Mapping[str, Any], field: str, spec: Mapping) -> Any:
    """A record from its configuration form ``{"dist": ..., fields}``."""
    cls = kinds.get(spec.get("dist"))  # type: ignore[arg-type]
    if cls is None:
        raise _bad(f"{field}.dist", spec.get("dist"), " or ".join(repr(k) for k in kinds))
    try:
        return cls(**dict(spec))
    except ValueError as exc:
        raise ValueError(str(exc)) from None


def parse_diameter(spec: Any) -> Diameter:
    """Diameter distribution (:mod:`.distributions`) from a simple form.

    Accepted: a positive number (fixed); an instance of :class:`Fixed`,
    :class:`Lognormal`, :class:`Normal`; a tuple/list ``("fixed", d)``,
    ``("lognormal", mean, std)``, ``("normal", mean, std)``; a dict with ``kind`` and
    the same fields (``{"kind": "lognormal", "mean": 0.6, "std": 0.1}``) or the
    configuration's form ``{"dist": "lognormal", "mean": 0.6, "std": 0.1}``.
    """
    if isinstance(spec, (Fixed, Lognormal, Normal)):
        return spec
    if isinstance(spec, (int, float, np.integer, np.floating)) and not isinstance(spec, bool):
        return Fixed(value=_positive("diameter.value", spec, "µm"))
    allowed = (
        "a positive number, ('fixed', d), ('lognormal', mean, std), ('normal', mean, std), "
        "or a dict {'kind': ..., 'mean': ..., 'std': ...} / {'kind': 'fixed', 'value': ...}"
    )
    if isinstance(spec, Mapping) and "dist" in spec:
        return _record(_DIAMETERS, "diameter", spec)
    if isinstance(spec, Mapping):
        kind = spec.get("kind")
        fields = {"fixed": ("value",), "lognormal": ("mean", "std"), "normal": ("mean", "std")}
        if kind not in fields:
            raise _bad("diameter.kind", kind, "'fixed', 'lognormal' or 'normal'")
        extra = sorted(set(spec) - {"kind", *fields[kind]})
        missing = [f for f in fields[kind] if f not in spec]
        if extra or missing:
            raise _bad("diameter", dict(spec), f"keys kind + {list(fields[kind])} for kind {kind!r}")
        args = [spec[f] for f in fields[kind]]
    elif isinstance(spec, (tuple, list)) and spec and isinstance(spec[0], str):
        kind, args = spec[0], list(spec[1:])
    else:
        raise _bad("diameter", spec, allowed)
    kind = str(kind).lower()
    n_args = {"fixed": 1, "lognormal": 2, "normal": 2}
    if kind not in n_args:
        raise _bad("diameter.kind", kind, "'fixed', 'lognormal' or 'normal'")
    if len(args) != n_args[kind]:
        raise _bad("diameter", spec, allowed)
    if kind == "fixed":
        return Fixed(value=_positive("diameter.value", args[0], "µm"))
    mean = _positive("diameter.mean", args[0], "µm")
    std = _nonneg("diameter.std", args[1], "µm")
    return Lognormal(mean=mean, std=std) if kind == "lognormal" else Normal(mean=mean, std=std)


def parse_orientation(spec: Any) -> Orientation:
    """Orientation distribution (:mod:`.distributions`) from a simple form.

    Accepted: ``"isotropic"``; an instance; the configuration's dicts (``{"dist":
    "von_mises", "angle_deg": ..., "kappa": ...}``, degrees); and the radian forms
    ``("von_mises", mean_angle, kappa)``, ``("table", angles, weights)`` or ``("table",
    angles, weights, mode)``, ``("fixed", angle)``, dicts ``{"kind": "isotropic"}``,
    ``{"kind": "von_mises", "mean_angle": ..., "kappa": ...}``, ``{"kind": "table",
    "angles": [...], "weights": [...], "mode": "discrete"}``, ``{"kind": "fixed",
    "angle": ...}`` (angles in rad).
    """
    if isinstance(spec, (Isotropic, VonMises, TableOrientation, FixedAngle)):
        return spec
    allowed = (
        "'isotropic', ('von_mises', mean_angle, kappa), ('table', angles, weights[, mode]), "
        "('fixed', angle), or the equivalent dict with 'kind'"
    )
    if isinstance(spec, str):
        if spec.lower() == "isotropic":
            return Isotropic()
        raise _bad("orientation", spec, allowed)
    if isinstance(spec, Mapping) and "dist" in spec:
        return _record(_ORIENTATIONS, "orientation", spec)
    if isinstance(spec, Mapping):
        kind = spec.get("kind")
        fields = {
            "isotropic": ((), ()),
            "von_mises": (("mean_angle", "kappa"), ()),
            "table": (("angles", "weights"), ("mode",)),
            "fixed": (("angle",), ()),
        }
        if kind not in fields:
            raise _bad("orientation.kind", kind, "'isotropic', 'von_mises', 'table' or 'fixed'")
        req, opt = fields[kind]
        extra = sorted(set(spec) - {"kind", *req, *opt})
        missing = [f for f in req if f not in spec]
        if extra or missing:
            raise _bad("orientation", dict(spec), f"keys kind + {list(req)} (+ {list(opt)})")
        args = [spec[f] for f in req] + [spec[f] for f in opt if f in spec]
    elif isinstance(spec, (tuple, list)) and spec and isinstance(spec[0], str):
        kind, args = spec[0].lower(), list(spec[1:])
    else:
        raise _bad("orientation", spec, allowed)
    deg = math.degrees
    if kind == "isotropic" and not args:
        return Isotropic()
    if kind == "von_mises" and len(args) == 2:
        kappa = _nonneg("orientation.kappa", args[1])
        return VonMises(angle_deg=deg(_real("orientation.mean_angle", args[0])), kappa=kappa)
    if kind == "fixed" and len(args) == 1:
        return FixedAngle(angle_deg=deg(_real("orientation.angle", args[0])))
    if kind == "table" and len(args) in (2, 3):
        try:
            angles, weights = tuple(args[0]), tuple(args[1])
        except TypeError:
            raise _bad("orientation", spec, allowed) from None
        a = [deg(_real("orientation.angles[]", x)) for x in angles]
        w = [_nonneg("orientation.weights[]", x) for x in weights]
        mode = args[2] if len(args) == 3 else "discrete"
        if mode not in ("discrete", "histogram"):
            raise _bad("orientation.mode", mode, "'discrete' or 'histogram'")
        return TableOrientation(angles_deg=a, weights=w, mode=mode)  # type: ignore[arg-type]
    raise _bad("orientation", spec, allowed)


# ----------------------------------------------------------------------------- geometry
def clip_line_to_cell(
    px: float, pz: float, theta: float, lx: float, lz: float
) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """Clip the infinite line through ``(px, pz)`` at angle ``theta`` to ``[0,lx]×[0,lz]``.

    Returns the two end points ``((x0, z0), (x1, z1))`` ordered along
    ``(cos θ, sin θ)``, with the coordinate of the boundary each lies on set exactly,
    or ``None`` if the clipped chord is degenerate. Liang–Barsky on the x and z slabs.
    """
    dx, dz = math.cos(theta), math.sin(theta)
    t_lo, t_hi = -math.inf, math.inf
    lo_side = hi_side = None  # (axis, value) that bounds each end
    for axis, p, d, length in ((0, px, dx, lx), (1, pz, dz, lz)):
        if abs(d) < 1e-300:
            if p < 0.0 or p > length:
                return None
            continue
        ta, tb = (0.0 - p) / d, (length - p) / d
        va, vb = 0.0, length
        if ta > tb:
            ta, tb, va, vb = tb, ta, vb, va
        if ta > t_lo:
            t_lo, lo_side = ta, (axis, va)
        if tb < t_hi:
            t_hi, hi_side = tb, (axis, vb)
    if not t_hi > t_lo:
        return None
    a = [px + t_lo * dx, pz + t_lo * dz]
    b = [px + t_hi * dx, pz + t_hi * dz]
    for pt, side in ((a, lo_side), (b, hi_side)):
        assert side is not None
        pt[side[0]] = side[1]
        other = 1 - side[0]
        pt[other] = min(max(pt[other], 0.0), (lx, lz)[other])
    return (a[0], a[1]), (b[0], b[1])


def _fsum_seg_lengths(xz: np.ndarray) -> float:
    d = np.diff(xz, axis=0)
    return math.fsum(np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]).tolist())


def _straight_points(a, b, element_length: float) -> np.ndarray:
    """(n+1, 2) x–z points of a straight chord from a to b in equal segments."""
    ax, az = a
    bx, bz = b
    length = math.sqrt((bx - ax) ** 2 + (bz - az) ** 2)
    n = max(1, math.ceil(length / element_length - 1e-9))
    t = np.arange(n + 1, dtype=np.float64) / n
    xz = np.empty((n + 1, 2))
    xz[:, 0] = ax + t * (bx - ax)
    xz[:, 1] = az + t * (bz - az)
    xz[-1] = (bx, bz)
    return xz


def _wavy_points(a, b, amplitude: float, wavelength: float, sign: float,
                 element_length: float) -> np.ndarray:
    """(n+1, 2) x–z points of a sinusoidally wavy fibre between a and b (see module doc)."""
    ax, az = a
    bx, bz = b
    length = math.sqrt((bx - ax) ** 2 + (bz - az) ** 2)
    ux, uz = (bx - ax) / length, (bz - az) / length
    nx, nz = -uz, ux
    m = max(1, round(2.0 * length / wavelength))
    k = math.pi * m / length

    def curve(s: np.ndarray) -> np.ndarray:
        w = np.array([sign * amplitude * math.sin(k * si) for si in s.tolist()])
        out = np.empty((s.shape[0], 2))
        out[:, 0] = ax + s * ux + w * nx
        out[:, 1] = az + s * uz + w * nz
        return out

    n_fine = max(64, 32 * m, 16 * math.ceil(length / element_length))
    s_fine = length * (np.arange(n_fine + 1, dtype=np.float64) / n_fine)
    fine = curve(s_fine)
    d = np.diff(fine, axis=0)
    seg = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    arc = float(cum[-1])
    n = max(1, math.ceil(arc / element_length - 1e-9))
    s = np.interp(arc * (np.arange(n + 1, dtype=np.float64) / n), cum, s_fine)
    s[0], s[-1] = 0.0, length
    xz = curve(s)
    xz[0], xz[-1] = (ax, az), (bx, bz)
    return xz


# ----------------------------------------------------------------------------- generator
def _streams(seed: int, position_seed: int | None, orientation_seed: int | None,
             diameter_seed: int | None) -> tuple[np.random.Generator, ...]:
    """(positions, orientations, diameters) random generators. With no sub-seed, one
    ``PCG64(seed)`` stream serves all three (the historical draw order); otherwise three
    independent streams, stream k seeded by ``SeedSequence(its seed, spawn_key=(k,))`` so
    that equal seeds still give unrelated numbers."""
    if position_seed is None and orientation_seed is None and diameter_seed is None:
        rng = np.random.Generator(np.random.PCG64(seed))
        return rng, rng, rng
    return tuple(
        np.random.Generator(np.random.PCG64(np.random.SeedSequence(
            seed if s is None else s, spawn_key=(k,))))
        for k, s in enumerate((position_seed, orientation_seed, diameter_seed)))


def _api_form(kw: dict[str, Any]) -> dict[str, Any]:
    """The Python API's extra forms made records: legacy diameter/orientation tuples,
    ``kind`` dicts and radian forms (:func:`parse_diameter`, :func:`parse_orientation`),
    a :class:`Fixed` diameter as its number."""
    out = dict(kw)
    d = out.get("diameter")
    if d is not None and not isinstance(d, (Lognormal, Normal)) and not (
            isinstance(d, (int, float, np.integer, np.floating)) and not isinstance(d, bool)):
        d = parse_diameter(d)
        out["diameter"] = d.value if isinstance(d, Fixed) else d
    o = out.get("orientation")
    if o is not None and not isinstance(o, str):
        out["orientation"] = parse_orientation(o)
    return out


def generate_network(options: NetworkConfig | None = None, /, **kwargs: Any) -> Network:
    """Generate a random fibre network (see the module docstring for all rules).

    ``options`` is a :class:`~fibredyn.network.spec.NetworkConfig` (the ``[network]``
    table) or :class:`~fibredyn.network.spec.GenerationOptions`; keyword arguments
    give or replace its fields, with their defaults, units and rules defined there:

    cell : (Lx, Lz), µm
        The cell ``[0, Lx] × [0, Lz]`` in the x–z plane.
    n_fibres, length_density, basis_weight
        Exactly one: number of fibres (default 10); µm of fibre per µm² of cell; g/m²
        (giving one of the last two drops the default ``n_fibres``).
    fibre_density : µg/µm³
        Fibre material density, used only to convert ``basis_weight``
        (1180 kg/m³ = 1.18e-6 µg/µm³).
    diameter : number or distribution, µm
        See :func:`parse_diameter`.
    orientation : distribution
        See :func:`parse_orientation`.
    waviness_amplitude, waviness_wavelength : µm
        In-plane sinusoidal waviness (0 = straight). The wavelength must be
        ``>= 4 element_length`` when the amplitude is positive.
    element_length : µm
        Target segment length (default 2 µm); each fibre gets
        ``ceil(length/element_length)`` segments; below half the smaller cell side.
    plane_spacing : µm or None
        Vertical distance between consecutive fibre planes, ``>= max diameter``;
        default 1.5 × the largest sampled diameter.
    y0 : µm
        Height of the lowest plane (bottom of fibre 0).
    material : int, per-fibre int array, or mixture
        See :func:`parse_material`; a per-fibre array needs ``n_fibres`` of the same length.
    seed : int >= 0
        Seed of ``PCG64``.
    position_seed, orientation_seed, diameter_seed : int >= 0 or None
        Common random numbers: when any of them is given, fibre positions, orientations
        and diameters (with the waviness sign and the material draw) come from three
        independent streams, each seeded by its own seed or, where that is None, by
        ``seed``. Fixing ``position_seed`` and ``diameter_seed`` while ``seed`` varies
        gives realizations that differ only in the fibre orientations (the seed paper's
        Fig. 8 study). All None (default): one stream, as in earlier versions.
    min_length : µm or None
        Shortest accepted chord (default ``2 * element_length``); must be below
        ``min(Lx, Lz)``.

    Bad values raise :class:`~fibredyn.errors.ConfigError` (a ``ValueError``) naming
    ``network.<field>``.

    Returns
    -------
    Network
        ``points`` (P, 3), ``fibre_ptr`` (F+1,), ``diameter`` (F,), ``material`` (F,),
        ``cell`` (2,), ``angle`` (F,) the sampled chord angles, and ``meta`` with the
        generation parameters, seed, realised totals and rejection count.
    """
    base = {} if options is None else dict(options)
    opt = GenerationOptions(**_api_form(base | kwargs))
    lx, lz = (float(c) for c in opt.cell)
    n_fibres, length_density, basis_weight = opt.n_fibres, opt.length_density, opt.basis_weight
    rho = opt.fibre_density
    target_length = None if length_density is None else length_density * lx * lz
    target_mass = None if basis_weight is None else basis_weight * 1e-6 * lx * lz
    diam: Diameter = opt.diameter if isinstance(opt.diameter, (Lognormal, Normal)) \
        else Fixed(value=opt.diameter)
    orient = Isotropic() if isinstance(opt.orientation, str) else opt.orientation
    mat = opt.materials
    amp, wl, h = opt.waviness_amplitude, opt.waviness_wavelength, opt.element_length
    lmin = 2.0 * h if opt.min_length is None else opt.min_length
    plane_spacing, y0f, seed = opt.plane_spacing, opt.y0, opt.seed
    sub = {"position_seed": opt.position_seed, "orientation_seed": opt.orientation_seed,
           "diameter_seed": opt.diameter_seed}

    # ---- draw
    rng_pos, rng_ori, rng_dia = _streams(seed, sub["position_seed"], sub["orientation_seed"],
                                         sub["diameter_seed"])
    fibres_xz: list[np.ndarray] = []
    diams: list[float] = []
    angles: list[float] = []
    mats: list[int] = []
    lengths: list[float] = []
    n_rejected = 0
    total_len = 0.0
    total_mass = 0.0
    n_points = 0
    dropped_last = False
    while True:
        if n_fibres is not None and len(fibres_xz) == n_fibres:
            break
        consecutive = 0
        while True:
            px = lx * float(rng_pos.random())
            pz = lz * float(rng_pos.random())
            theta = orient.sample(rng_ori)
            ends = clip_line_to_cell(px, pz, theta, lx, lz)
            if ends is not None:
                a, b = ends
                if math.sqrt((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2) >= lmin:
                    break
            n_rejected += 1
            consecutive += 1
            if consecutive > _MAX_CONSECUTIVE_REJECTIONS:
                raise ValueError(
                    f"min_length = {lmin} µm: {consecutive} consecutive chords were shorter; "
                    "allowed: a min_length well below the cell size for this orientation"
                )
        d = diam.sample(rng_dia)
        sign = 1.0 if float(rng_dia.random()) < 0.5 else -1.0
        m_id = mat.sample(rng_dia) if isinstance(mat, MaterialMixture) else (
            int(mat[len(fibres_xz)]) if isinstance(mat, np.ndarray) else mat)
        if amp > 0.0:
            xz = _wavy_points(a, b, amp, wl, sign, h)
        else:
            xz = _straight_points(a, b, h)
        length = _fsum_seg_lengths(xz)
        mass = rho * math.pi * 0.25 * d * d * length

        stop, keep = False, True
        target = target_length if target_length is not None else target_mass
        if target is not None:
            before, add = ((total_len, length) if target_length is not None
                           else (total_mass, mass))
            if before + add >= target:
                stop = True
                if fibres_xz and abs(before + add - target) > abs(before - target):
                    keep = False
                    dropped_last = True
        if keep:
            fibres_xz.append(xz)
            diams.append(d)
            angles.append(theta)
            mats.append(m_id)
            lengths.append(length)
            total_len += length
            total_mass += mass
            n_points += xz.shape[0]
        if stop:
            break
        if (n_fibres is None and len(fibres_xz) >= MAX_FIBRES) or n_points > _MAX_POINTS:
            raise ValueError(
                f"the requested amount of fibre needs more than {MAX_FIBRES} fibres or "
                f"{_MAX_POINTS} points; allowed: a smaller target or a larger element_length"
            )

    # ---- assemble
    F = len(fibres_xz)
    diam_arr = np.asarray(diams, dtype=np.float64)
    dmax = float(diam_arr.max())
    spacing = 1.5 * dmax if plane_spacing is None else plane_spacing
    if spacing < dmax:
        raise _bad("plane_spacing", plane_spacing,
                   f">= the largest fibre diameter {dmax} µm (otherwise fibres interpenetrate)")
    counts = np.array([x.shape[0] for x in fibres_xz], dtype=np.int64)
    ptr = np.zeros(F + 1, dtype=np.int64)
    ptr[1:] = np.cumsum(counts)
    points = np.empty((int(ptr[-1]), 3), dtype=np.float64)
    for f, xz in enumerate(fibres_xz):
        sl = slice(int(ptr[f]), int(ptr[f + 1]))
        points[sl, 0] = xz[:, 0]
        points[sl, 1] = y0f + f * spacing + 0.5 * diams[f]
        points[sl, 2] = xz[:, 1]

    amount: dict[str, Any] = {"n_fibres": n_fibres, "length_density": length_density,
                              "basis_weight": basis_weight}
    meta: dict[str, Any] = {
        "stage": "generated",
        "generator": "fibredyn.network.generate",
        "generator_version": GENERATOR_VERSION,
        "seed": seed,
        **{k: v for k, v in sub.items() if v is not None},
        "params": {
            "cell": [lx, lz],
            **{k: (None if v is None else (int(v) if k == "n_fibres" else float(v)))
               for k, v in amount.items()},
            "fibre_density": rho,
            "diameter": diam.to_dict(),
            "orientation": orient.to_dict(),
            "waviness_amplitude": amp,
            "waviness_wavelength": wl,
            "element_length": h,
            "min_length": lmin,
            "plane_spacing": float(spacing),
            "plane_spacing_default": plane_spacing is None,
            "y0": y0f,
            "material": (mat.to_dict() if isinstance(mat, MaterialMixture)
                         else ("per-fibre array" if isinstance(mat, np.ndarray) else mat)),
        },
        "n_rejected": int(n_rejected),
        "dropped_last": bool(dropped_last),
        "total_length": float(math.fsum(lengths)),
        "total_mass": float(math.fsum(rho * math.pi * 0.25 * d * d * L
                                      for d, L in zip(diams, lengths, strict=True))),
        "target_length": None if target_length is None else float(target_length),
        "target_mass": None if target_mass is None else float(target_mass),
    }
    return Network(
        points=points,
        fibre_ptr=ptr,
        diameter=diam_arr,
        material=np.asarray(mats, dtype=np.int64),
        cell=np.array([lx, lz], dtype=np.float64),
        angle=np.asarray(angles, dtype=np.float64),
        meta=meta,
    )
