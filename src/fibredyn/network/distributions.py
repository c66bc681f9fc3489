"""Fibre diameter and orientation distributions: one record each, used by the
configuration's ``network.diameter`` / ``network.orientation`` and by
:func:`~fibredyn.network.generate.generate_network`.

Each record is a :class:`~fibredyn.schema.Section` whose ``dist`` field names it (the
discriminator of the configuration's union) and that draws one value per fibre from
a NumPy generator (``sample``). Diameters in µm. Angles are given in **degrees**
from +x toward +z (the configuration's unit) and sampled in radians in ``[0, π)``
(axial directions); the radian forms of the Python API (``("von_mises", μ_rad, κ)``,
``{"kind": "table", "angles": [rad, ...]}``) are read by
:func:`~fibredyn.network.generate.parse_orientation`.

The draws per fibre are fixed (one ``standard_normal`` per diameter, one ``random`` per
isotropic, fixed-angle or discrete-table angle, two per histogram angle, one
``vonmises`` per von Mises angle), so a realization's other streams do not depend on
the distribution's parameters.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ..schema import NonNegFloat, PosFloat, Section, field_error

__all__ = ["Fixed", "Lognormal", "Normal", "Isotropic", "VonMises", "TableOrientation",
           "FixedAngle", "Diameter", "Orientation", "MaterialMixture", "parse_material",
           "wrap_pi", "MAX_TRUNCATION_TRIES"]

#: redraws of a truncated normal diameter before giving up
MAX_TRUNCATION_TRIES = 10_000


def wrap_pi(theta: float) -> float:
    """Angle reduced to ``[0, π)`` (axial direction)."""
    t = math.fmod(theta, math.pi)
    if t < 0.0:
        t += math.pi
    if t >= math.pi:  # fmod/rounding edge cases
        t = 0.0
    return t


# ----------------------------------------------------------------------------- checks (the Python API's forms)
def _bad(field: str, value: Any, allowed: str) -> ValueError:
    return ValueError(f"{field} = {value!r} is invalid; allowed: {allowed}")


def _real(field: str, value: Any, allowed: str = "a finite real number") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise _bad(field, value, allowed)
    v = float(value)
    if not math.isfinite(v):
        raise _bad(field, value, allowed)
    return v


def _positive(field: str, value: Any, unit: str = "") -> float:
    allowed = f"a finite real number > 0{(' (' + unit + ')') if unit else ''}"
    v = _real(field, value, allowed)
    if not v > 0.0:
        raise _bad(field, value, allowed)
    return v


def _nonneg(field: str, value: Any, unit: str = "") -> float:
    allowed = f"a finite real number >= 0{(' (' + unit + ')') if unit else ''}"
    v = _real(field, value, allowed)
    if v < 0.0:
        raise _bad(field, value, allowed)
    return v



# ----------------------------------------------------------------------------- diameters
class Fixed(Section):
    """Every fibre has diameter ``value`` (µm); in a configuration file a plain number."""

    table = "network.diameter"

    dist: Literal["fixed"] = "fixed"
    value: PosFloat = Field(description="diameter, µm")

    def sample(self, rng: np.random.Generator) -> float:
        return self.value

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "fixed", "value": self.value}


class Lognormal(Section):
    """Lognormal diameter with the given ``mean`` and ``std`` *of the diameter itself*
    (µm). Internally ``σ² = ln(1 + std²/mean²)``, ``μ = ln(mean) − σ²/2``."""

    table = "network.diameter"

    dist: Literal["lognormal"] = "lognormal"
    mean: PosFloat = Field(description="mean diameter, µm")
    std: NonNegFloat = Field(description="standard deviation of the diameter, µm")

    @property
    def log_params(self) -> tuple[float, float]:
        """``(μ, σ)`` of ln(diameter)."""
        s2 = math.log1p((self.std / self.mean) ** 2)
        return math.log(self.mean) - 0.5 * s2, math.sqrt(s2)

    def sample(self, rng: np.random.Generator) -> float:
        if self.std == 0.0:
            rng.standard_normal()  # keep the stream layout independent of std
            return self.mean
        mu, sigma = self.log_params
        return math.exp(mu + sigma * float(rng.standard_normal()))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "lognormal", "mean": self.mean, "std": self.std}


class Normal(Section):
    """Normal diameter (µm) truncated to ``> 0`` by redrawing. ``mean`` and ``std`` are
    those of the parent normal; the sample mean/std of the truncated distribution differ
    noticeably only when ``std/mean`` ≳ 0.3."""

    table = "network.diameter"

    dist: Literal["normal"] = "normal"
    mean: PosFloat = Field(description="mean diameter, µm")
    std: NonNegFloat = Field(description="standard deviation of the diameter, µm")

    def sample(self, rng: np.random.Generator) -> float:
        for _ in range(MAX_TRUNCATION_TRIES):
            d = self.mean + self.std * float(rng.standard_normal())
            if d > 0.0:
                return d
        raise ValueError(  # unreachable for mean > 0 in practice
            f"diameter = Normal({self.mean}, {self.std}): no positive draw in "
            f"{MAX_TRUNCATION_TRIES} tries")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "normal", "mean": self.mean, "std": self.std}


Diameter = Fixed | Lognormal | Normal


# ----------------------------------------------------------------------------- orientation
class Isotropic(Section):
    """Uniform axial angle in ``[0, π)`` (in a configuration file also the string
    ``"isotropic"``)."""

    table = "network.orientation"

    dist: Literal["isotropic"] = "isotropic"

    def sample(self, rng: np.random.Generator) -> float:
        return wrap_pi(math.pi * float(rng.random()))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "isotropic"}


class FixedAngle(Section):
    """Every fibre at ``angle_deg`` (degrees from +x toward +z)."""

    table = "network.orientation"

    dist: Literal["fixed"] = "fixed"
    angle_deg: float = Field(description="angle, degrees from +x towards +z")

    @property
    def angle(self) -> float:
        """The angle in rad, in ``[0, π)``."""
        return wrap_pi(math.radians(self.angle_deg))

    def sample(self, rng: np.random.Generator) -> float:
        rng.random()  # one draw, like Isotropic, to keep the stream layout
        return self.angle

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "fixed", "angle": self.angle}


class VonMises(Section):
    """Aligned fibres: axial (π-periodic) von Mises distribution around ``angle_deg``
    (from +x towards +z) with concentration ``kappa``.

    Density on ``[0, π)``: ``exp(κ cos 2(θ − μ)) / (π I0(κ))``; sampled as
    ``θ = φ/2 mod π`` with ``φ ~ vonMises(2μ, κ)`` on the full circle. ``κ = 0`` is
    isotropic; for large ``κ`` the angular spread is ≈ ``1/(2√κ)`` rad."""

    table = "network.orientation"

    dist: Literal["von_mises"] = "von_mises"
    angle_deg: float = Field(default=0.0, description="preferred angle, degrees from +x towards +z")
    kappa: Annotated[float, Field(ge=0, le=1e8)] = Field(
        description="concentration (0 = isotropic)")

    @property
    def mean_angle(self) -> float:
        """μ in rad, in ``[0, π)``."""
        return wrap_pi(math.radians(self.angle_deg))

    def sample(self, rng: np.random.Generator) -> float:
        phi = float(rng.vonmises(2.0 * self.mean_angle, self.kappa))
        return wrap_pi(0.5 * phi)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "von_mises", "mean_angle": self.mean_angle, "kappa": self.kappa}


class TableOrientation(Section):
    """User table of angles (degrees from +x toward +z, distinct modulo 180°) with
    non-negative weights (any scale, positive sum).

    ``mode="discrete"`` (default): each fibre gets exactly one of the angles with
    probability ∝ weight (e.g. a 0°/90° mesh). ``mode="histogram"``: the angles are bin
    centres on the axial circle; bin edges lie halfway between neighbouring (sorted,
    π-periodic) angles and the angle is uniform inside the chosen bin (a measured
    orientation histogram). One draw of ``rng.random()`` picks the bin, a second places
    the angle inside it (histogram mode only)."""

    table = "network.orientation"

    dist: Literal["table"] = "table"
    angles_deg: list[float] = Field(min_length=1, max_length=100_000,
                                    description="angles, degrees from +x towards +z")
    weights: list[NonNegFloat] = Field(min_length=1, max_length=100_000,
                                       description="relative weights (any scale)")
    mode: Literal["discrete", "histogram"] = "discrete"

    @model_validator(mode="after")
    def _check(self) -> TableOrientation:
        if len(self.weights) != len(self.angles_deg):
            raise field_error("weights", self.weights,
                              f"as many weights as angles_deg ({len(self.angles_deg)})")
        if not math.fsum(self.weights) > 0:
            raise field_error("weights", self.weights, "non-negative with a positive sum")
        if len(set(self._wrapped())) != len(self.angles_deg):
            raise field_error("angles_deg", self.angles_deg, "distinct angles modulo 180°")
        return self

    def _wrapped(self) -> list[float]:
        return [wrap_pi(math.radians(a)) for a in self.angles_deg]

    def _sorted(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        a = self._wrapped()
        order = sorted(range(len(a)), key=lambda i: a[i])
        return tuple(a[i] for i in order), tuple(float(self.weights[i]) for i in order)

    @property
    def angles(self) -> tuple[float, ...]:
        """The angles in rad, in ``[0, π)``, sorted."""
        return self._sorted()[0]

    @property
    def sorted_weights(self) -> tuple[float, ...]:
        """The weights in the order of :attr:`angles`."""
        return self._sorted()[1]

    def _cdf(self) -> list[float]:
        w = self.sorted_weights
        tot = math.fsum(w)
        c, acc = [], 0.0
        for x in w:
            acc += x
            c.append(acc / tot)
        c[-1] = 1.0
        return c

    def bin_edges(self) -> list[tuple[float, float]]:
        """(lo, hi) of each bin in histogram mode, rad (``hi`` may exceed π: wrap it)."""
        a = self.angles
        n = len(a)
        if n == 1:
            return [(0.0, math.pi)]
        edges = []
        for i in range(n):
            prev = a[i - 1] - (math.pi if i == 0 else 0.0)
            nxt = a[i + 1] if i + 1 < n else a[0] + math.pi
            edges.append((0.5 * (prev + a[i]), 0.5 * (a[i] + nxt)))
        return edges

    def sample(self, rng: np.random.Generator) -> float:
        u = float(rng.random())
        cdf = self._cdf()
        i = 0
        while i < len(cdf) - 1 and u >= cdf[i]:
            i += 1
        if self.mode == "discrete":
            return self.angles[i]
        lo, hi = self.bin_edges()[i]
        return wrap_pi(lo + (hi - lo) * float(rng.random()))

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "table", "angles": list(self.angles),
                "weights": list(self.sorted_weights), "mode": self.mode}


Orientation = Isotropic | VonMises | TableOrientation | FixedAngle


# ----------------------------------------------------------------------------- materials
@dataclass(frozen=True)
class MaterialMixture:
    """Each fibre's material index drawn from ``ids`` with probability ∝ ``weights``."""

    ids: tuple[int, ...]
    weights: tuple[float, ...]

    def __post_init__(self) -> None:
        ids = tuple(self.ids)
        w = tuple(self.weights)
        if not ids or len(ids) != len(w):
            raise _bad("material.weights", self.weights, f"as many weights as ids ({len(ids)})")
        for i in ids:
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or i < 0:
                raise _bad("material.ids[]", i, "integers >= 0")
        ws = [_nonneg("material.weights[]", x) for x in w]
        if not math.fsum(ws) > 0.0:
            raise _bad("material.weights", self.weights, "non-negative with a positive sum")
        object.__setattr__(self, "ids", tuple(int(i) for i in ids))
        object.__setattr__(self, "weights", tuple(ws))

    def sample(self, rng: np.random.Generator) -> int:
        u = float(rng.random()) * math.fsum(self.weights)
        acc = 0.0
        for i, w in zip(self.ids, self.weights, strict=True):
            acc += w
            if u < acc:
                return i
        return self.ids[-1]

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "mixture", "ids": list(self.ids), "weights": list(self.weights)}


def parse_material(spec: Any) -> int | np.ndarray | MaterialMixture:
    """``int`` (all fibres), a per-fibre integer sequence, a :class:`MaterialMixture`
    or ``{"kind": "mixture", "ids": [...], "weights": [...]}``."""
    if isinstance(spec, MaterialMixture):
        return spec
    if isinstance(spec, Mapping):
        if spec.get("kind") != "mixture" or set(spec) != {"kind", "ids", "weights"}:
            raise _bad("material", dict(spec), "{'kind': 'mixture', 'ids': [...], 'weights': [...]}")
        return MaterialMixture(tuple(spec["ids"]), tuple(spec["weights"]))
    if isinstance(spec, (int, np.integer)) and not isinstance(spec, bool):
        if spec < 0:
            raise _bad("material", spec, "an integer >= 0")
        return int(spec)
    try:
        arr = np.asarray(spec)
    except Exception:  # any failure means "not an array"
        raise _bad("material", spec, "an int >= 0, a per-fibre int array, or a mixture") from None
    if arr.ndim != 1 or arr.size == 0 or arr.dtype.kind not in "iu" or (arr < 0).any():
        raise _bad(
            "material", spec, "an int >= 0, a 1-D per-fibre array of ints >= 0, or a mixture"
        )
    return arr.astype(np.int64)


