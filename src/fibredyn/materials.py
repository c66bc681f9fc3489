"""Fibre material records (the data side; the return-mapping kernel lives elsewhere).

Stress and strain measures
--------------------------
A fibre material is defined by the **nominal (engineering) stress vs engineering
strain** curve in uniaxial tension, exactly the quantities a single-fibre tensile
test measures (force / initial area, elongation / gauge length). The beam element's
axial strain is the engineering (Biot) strain ``ε = l/L0 − 1`` and its work-conjugate
stress is the nominal stress, so a measured curve is used as is: **no conversion**
between the test's measures and the solver's measures is needed or applied.
For information only, :func:`true_stress_strain` reports the true (Cauchy) stress
``σ_true = σ_eng (1 + ε)`` (incompressible estimate) and the true (logarithmic)
strain ``ε_true = ln(1 + ε)``.

Plasticity model
----------------
1D, rate-independent, isotropic hardening. The yield stress is a piecewise-linear
function of the equivalent plastic strain ``α`` given by a table of points
``(α_k, σ_k)``, ``α_0 = 0``, ``σ_0`` = initial yield stress, ``α`` strictly
increasing and ``σ`` non-decreasing. Between points the yield stress is linear;
**beyond the last point the last segment's slope continues**; a table with a single
point is perfectly plastic. A bilinear material (E, σ_y, E_t) is the table
``[(0, σ_y), (1e3, σ_y + H·1e3)]`` with plastic modulus ``H = E·E_t/(E − E_t)``.

Failure: an integration point fails when its equivalent plastic strain reaches
``α_f = ε_f − σ(ε_f)/E``, where ``ε_f`` is the engineering failure strain of the
uniaxial curve and ``σ(ε_f)`` the model's nominal stress there (i.e. ``α_f`` is the
plastic strain a uniaxial test has accumulated when it reaches ``ε_f``).

Units: stress and moduli in GPa, density in µg/µm³ (1180 kg/m³ = 1.18e-6 µg/µm³),
strains dimensionless.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Annotated, Any

import numpy as np
from pydantic import ConfigDict, Field, model_validator

from .schema import Section, apply_rules

#: plastic strain of the second point of a bilinear table (any large value works:
#: the last segment's slope is extrapolated beyond it)
BILINEAR_ALPHA_END = 1.0e3

#: column order of :func:`material_arrays`' ``props``
PROPS_COLUMNS = ("youngs_modulus", "poisson", "density", "shear_modulus", "failure_plastic_strain")


class MaterialError(ValueError):
    """An invalid material value: ``field``, ``value`` and what is ``allowed`` (the
    configuration's ``[material]`` reports the same three)."""

    def __init__(self, field: str, value: Any, allowed: str) -> None:
        super().__init__(f"material {field} = {value!r} is invalid; allowed: {allowed}")
        self.field, self.value, self.allowed = field, value, allowed


def _bad(field: str, value: Any, allowed: str) -> MaterialError:
    return MaterialError(field, value, allowed)


def _as_float(field: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise _bad(field, value, "a real number") from None
    if math.isnan(v):
        raise _bad(field, value, "a real number (not NaN)")
    return v


class ElastoPlastic(Section):
    """Elasto-plastic fibre material (nominal stress vs engineering strain).

    Attributes
    ----------
    name : str
        Label.
    youngs_modulus : float, GPa
        E > 0.
    poisson : float
        0 <= ν < 0.5 (only used for the shear modulus G = E / (2(1+ν))).
    density : float, µg/µm³
        > 0 (default 1.18e-6 = 1180 kg/m³).
    yield_stress : float, GPa
        Initial yield stress σ_y > 0; ``inf`` (default) means linear elastic, in which
        case no hardening and no failure may be given.
    tangent_modulus : float or None, GPa
        Bilinear hardening: post-yield slope E_t of the uniaxial curve, 0 <= E_t < E.
    hardening_table : tuple of (α, σ) pairs or None
        Piecewise-linear yield stress (GPa) vs equivalent plastic strain α (-):
        α strictly increasing from 0, σ non-decreasing, first σ equal to
        ``yield_stress``. Accepts any (K, 2) array-like; stored as a tuple of tuples.
        Give at most one of ``tangent_modulus`` / ``hardening_table``; with neither
        (and finite yield) the material is perfectly plastic.
    failure_strain : float or None
        Engineering strain at failure ε_f of the uniaxial curve, finite and larger
        than the yield strain σ_y/E; ``None`` = no failure.
    """

    table = "material"

    name: str = Field(max_length=200, description="label")
    youngs_modulus: float = Field(description="E, GPa")
    poisson: float = Field(default=0.3, description="Poisson's ratio (torsion only; assumed)")
    density: float = Field(default=1.18e-6,
                           description="µg/µm³ (1180 kg/m³ = 1.18e-6; assumed)")
    yield_stress: Annotated[float, Field(allow_inf_nan=True)] = Field(
        default=math.inf, description="initial yield stress σ_y, GPa (inf = elastic)")
    tangent_modulus: float | None = Field(
        default=None,
        description="bilinear post-yield slope E_t, GPa, < E (or give hardening_table)")
    hardening_table: Any | None = Field(
        default=None,
        description="[[α, σ], ...]: yield stress GPa vs equivalent plastic strain, "
                    "α from 0, σ from yield_stress (instead of tangent_modulus)",
        json_schema_extra={"example": [[0.0, 0.46307], [0.5, 0.56]]})
    failure_strain: float | None = Field(
        default=None, description="engineering strain at failure (\"none\" = no failure)")

    model_config = ConfigDict(strict=False)  # NumPy numbers and arrays of the Python API

    @model_validator(mode="after")
    def _rules(self) -> ElastoPlastic:
        apply_rules(self._validate, MaterialError)
        return self

    def _validate(self) -> None:
        """Every rule of a material; values are normalised in place (floats, the
        table as a tuple of tuples)."""
        set_ = object.__setattr__
        if not isinstance(self.name, str) or not self.name.strip():
            raise _bad("name", self.name, "a non-empty string")
        E = _as_float("youngs_modulus", self.youngs_modulus)
        if not (0.0 < E < math.inf):
            raise _bad("youngs_modulus", self.youngs_modulus, "must be > 0 (GPa, finite)")
        nu = _as_float("poisson", self.poisson)
        if not (0.0 <= nu < 0.5):
            raise _bad("poisson", self.poisson, "must be >= 0 and < 0.5")
        rho = _as_float("density", self.density)
        if not (0.0 < rho < math.inf):
            raise _bad("density", self.density, "0 < density < inf (µg/µm³; 1180 kg/m³ = 1.18e-6)")
        sy = _as_float("yield_stress", self.yield_stress)
        if not sy > 0.0:
            raise _bad(
                "yield_stress", self.yield_stress, "yield_stress > 0 (GPa), or inf for elastic"
            )
        set_(self, "youngs_modulus", E)
        set_(self, "poisson", nu)
        set_(self, "density", rho)
        set_(self, "yield_stress", sy)

        if self.tangent_modulus is not None and self.hardening_table is not None:
            raise _bad("tangent_modulus", self.tangent_modulus,
                       "give either tangent_modulus or hardening_table, not both")
        elastic = math.isinf(sy)
        if elastic:
            for fld in ("tangent_modulus", "hardening_table", "failure_strain"):
                if getattr(self, fld) is not None:
                    raise _bad(
                        fld,
                        getattr(self, fld),
                        "None for an elastic material (yield_stress = inf); failure is "
                        "defined by plastic strain, which an elastic material never accumulates",
                    )
        if self.tangent_modulus is not None:
            et = _as_float("tangent_modulus", self.tangent_modulus)
            if not (0.0 <= et < E):
                raise _bad("tangent_modulus", self.tangent_modulus,
                           f"must be >= 0 and < youngs_modulus = {E:g} GPa")
            set_(self, "tangent_modulus", et)
        if self.hardening_table is not None:
            set_(self, "hardening_table", _check_table(self.hardening_table, sy))
        if self.failure_strain is not None:
            ef = _as_float("failure_strain", self.failure_strain)
            ey = sy / E
            if not (ey < ef < math.inf):
                raise _bad(
                    "failure_strain",
                    self.failure_strain,
                    f"must be > the yield strain yield_stress/youngs_modulus = {ey:.6g} "
                    "(engineering strain, finite)",
                )
            set_(self, "failure_strain", ef)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def elastic(
        cls,
        youngs_modulus: float,
        *,
        name: str = "elastic",
        poisson: float = 0.3,
        density: float = 1.18e-6,
    ) -> ElastoPlastic:
        """Linear elastic material (``yield_stress = inf``, no hardening, no failure)."""
        return cls(name=name, youngs_modulus=youngs_modulus, poisson=poisson, density=density)

    @classmethod
    def bilinear(
        cls,
        youngs_modulus: float,
        yield_stress: float,
        tangent_modulus: float,
        *,
        failure_strain: float | None = None,
        name: str = "bilinear",
        poisson: float = 0.3,
        density: float = 1.18e-6,
    ) -> ElastoPlastic:
        """Bilinear material from (E, σ_y, E_t) in GPa."""
        return cls(
            name=name,
            youngs_modulus=youngs_modulus,
            poisson=poisson,
            density=density,
            yield_stress=yield_stress,
            tangent_modulus=tangent_modulus,
            failure_strain=failure_strain,
        )

    @classmethod
    def pan_table1(cls) -> ElastoPlastic:
        """Electrospun PAN nanofibre (D = 600 nm) of the seed paper's Table 1.

        E = 20.77 GPa, σ_y = 463.07 MPa, E_t = 185.30 MPa, ε_f = 0.726 (from the paper).
        ν = 0.3 and ρ = 1180 kg/m³ are **not given by the paper** (assumed typical
        values for PAN; ν only enters the torsional stiffness, ρ the mass).
        """
        return cls(
            name="PAN (seed paper Table 1)",
            youngs_modulus=20.77,
            poisson=0.3,
            density=1.18e-6,  # 1180 kg/m³ (1 kg/m³ = 1e-9 µg/µm³)
            yield_stress=0.46307,
            tangent_modulus=0.18530,
            failure_strain=0.726,
        )

    # ------------------------------------------------------------------ derived data
    @property
    def is_elastic(self) -> bool:
        """True when the material never yields (``yield_stress = inf``)."""
        return math.isinf(self.yield_stress)

    @property
    def shear_modulus(self) -> float:
        """G = E / (2(1+ν)), GPa."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson))

    @property
    def yield_strain(self) -> float:
        """Engineering strain at first yield σ_y/E (inf for elastic)."""
        return self.yield_stress / self.youngs_modulus

    def plastic_modulus(self, alpha: Any = 0.0) -> Any:
        """Plastic modulus H = dσ_y/dα (GPa) at plastic strain ``alpha`` (scalar or array).

        Bilinear: constant ``E·E_t/(E − E_t)``. Table: slope of the segment containing
        ``alpha`` (the last slope beyond the last point; 0 for a single-point table).
        Elastic: ``inf`` (consistent with E_t = E·H/(E+H) → E).
        """
        a = np.asarray(alpha, dtype=np.float64)
        if self.is_elastic:
            h = np.full(a.shape, math.inf)
        else:
            tab = self.yield_table()
            slopes = _segment_slopes(tab)
            k = np.clip(np.searchsorted(tab[:, 0], a, side="right") - 1, 0, len(tab) - 1)
            h = slopes[k]
        return float(h) if h.ndim == 0 else h

    def yield_table(self, n_max: int | None = None) -> np.ndarray:
        """(K, 2) float64 table ``[α_k, σ_k]`` (plastic strain -, yield stress GPa) for the kernel.

        Bilinear → 2 points ``[(0, σ_y), (1e3, σ_y + H·1e3)]``; perfectly plastic or
        elastic → 1 point ``[(0, σ_y)]`` (``σ_y = inf`` for elastic). Beyond the last
        point the last segment's slope continues (perfectly plastic for one point).
        Raises ValueError if the table has more than ``n_max`` points.
        """
        sy = self.yield_stress
        if self.hardening_table is not None:
            tab = np.array(self.hardening_table, dtype=np.float64).reshape(-1, 2)
        elif self.tangent_modulus is not None and self.tangent_modulus > 0.0:
            h = (
                self.youngs_modulus
                * self.tangent_modulus
                / (self.youngs_modulus - self.tangent_modulus)
            )
            tab = np.array([[0.0, sy], [BILINEAR_ALPHA_END, sy + h * BILINEAR_ALPHA_END]])
        else:
            tab = np.array([[0.0, sy]])
        if n_max is not None and tab.shape[0] > n_max:
            raise ValueError(
                f"material {self.name!r}: hardening table has {tab.shape[0]} points; allowed: at most n_max = {n_max}"
            )
        return tab

    def failure_plastic_strain(self) -> float:
        """α_f = ε_f − σ(ε_f)/E (inf when ``failure_strain`` is None)."""
        if self.failure_strain is None:
            return math.inf
        ef = self.failure_strain
        return float(ef - self.engineering_stress(ef) / self.youngs_modulus)

    def engineering_stress(self, strain: Any, include_failure: bool = False) -> Any:
        """Nominal stress (GPa) of the monotonic uniaxial response at engineering ``strain``.

        Vectorised over any array shape. Compression is the odd extension
        ``σ(−ε) = −σ(ε)`` (monotonic). With ``include_failure`` the stress is 0 beyond
        ``failure_strain``.
        """
        eps = np.asarray(strain, dtype=np.float64)
        E = self.youngs_modulus
        a = np.abs(eps)
        if self.is_elastic:
            sig = E * a
        else:
            tab = self.yield_table()
            h = _segment_slopes(tab)
            eps_k = tab[:, 0] + tab[:, 1] / E  # total strain at which α reaches α_k
            k = np.clip(np.searchsorted(eps_k, a, side="right") - 1, 0, len(tab) - 1)
            dalpha = (E * a - tab[k, 1] - E * tab[k, 0]) / (E + h[k])
            sig = np.where(a <= eps_k[0], E * a, tab[k, 1] + h[k] * dalpha)
        if include_failure and self.failure_strain is not None:
            sig = np.where(a > self.failure_strain, 0.0, sig)
        sig = np.sign(eps) * sig
        return float(sig) if sig.ndim == 0 else sig

    # ------------------------------------------------------------------ variants / IO
    def with_failure(self, failure: bool | float | None) -> ElastoPlastic:
        """Copy with failure switched off (``False``/``None``) or set to ``failure`` (ε_f).

        ``True`` returns ``self`` if it already has a failure strain (ValueError otherwise).
        The seed paper's first case ("fibre breaks not taken into account") is
        ``pan_table1().with_failure(False)``.
        """
        if failure is None or failure is False:
            return self.model_copy(update={"failure_strain": None})
        if failure is True:
            if self.failure_strain is None:
                raise ValueError(f"material {self.name!r} has no failure_strain to switch on")
            return self
        return type(self).model_validate(dict(self) | {"failure_strain": failure})

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for TOML/JSON (keys as the config's ``[material]`` table).

        ``None`` entries and an infinite ``yield_stress`` (elastic) are left out;
        ``hardening_table`` becomes a list of ``[α, σ]`` lists.
        """
        d: dict[str, Any] = {
            "name": self.name,
            "youngs_modulus": self.youngs_modulus,
            "poisson": self.poisson,
            "density": self.density,
        }
        if not self.is_elastic:
            d["yield_stress"] = self.yield_stress
        if self.tangent_modulus is not None:
            d["tangent_modulus"] = self.tangent_modulus
        if self.hardening_table is not None:
            d["hardening_table"] = [[a, s] for a, s in self.hardening_table]
        if self.failure_strain is not None:
            d["failure_strain"] = self.failure_strain
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ElastoPlastic:
        """Inverse of :meth:`to_dict`; unknown keys raise ValueError."""
        allowed = {
            "name",
            "youngs_modulus",
            "poisson",
            "density",
            "yield_stress",
            "tangent_modulus",
            "hardening_table",
            "failure_strain",
        }
        unknown = sorted(set(d) - allowed)
        if unknown:
            raise ValueError(f"material keys {unknown} are not known; allowed: {sorted(allowed)}")
        for key in ("name", "youngs_modulus"):
            if key not in d:
                raise ValueError(f"material key {key!r} is missing")
        return cls(**d)


def _check_table(table: Any, yield_stress: float) -> tuple[tuple[float, float], ...]:
    try:
        t = np.array(table, dtype=np.float64)
    except (TypeError, ValueError):
        raise _bad(
            "hardening_table", table, "a (K, 2) array of (plastic strain, yield stress GPa)"
        ) from None
    if t.ndim != 2 or t.shape[0] < 1 or t.shape[1] != 2:
        raise _bad(
            "hardening_table",
            table,
            "a (K, 2) array with K >= 1 rows (plastic strain, yield stress GPa)",
        )
    if not np.all(np.isfinite(t)):
        raise _bad("hardening_table", table, "finite values only")
    if t[0, 0] != 0.0:
        raise _bad("hardening_table", table, "first plastic strain α_0 = 0")
    if not np.isclose(t[0, 1], yield_stress, rtol=1e-9, atol=0.0):
        raise _bad(
            "hardening_table",
            table,
            f"first yield stress σ_0 equal to yield_stress = {yield_stress!r} GPa",
        )
    if np.any(np.diff(t[:, 0]) <= 0.0):
        raise _bad(
            "hardening_table",
            table,
            "plastic strain column strictly increasing (a repeated α would be a vertical jump)",
        )
    if np.any(np.diff(t[:, 1]) < 0.0):
        raise _bad("hardening_table", table, "yield stress column non-decreasing (no softening)")
    t[0, 1] = yield_stress
    return tuple((float(a), float(s)) for a, s in t)


def _segment_slopes(tab: np.ndarray) -> np.ndarray:
    """(K,) plastic modulus of the segment starting at each point (last slope repeated)."""
    if tab.shape[0] == 1:
        return np.zeros(1)
    s = np.diff(tab[:, 1]) / np.diff(tab[:, 0])
    return np.append(s, s[-1])


def pan_table1() -> ElastoPlastic:
    """The seed paper's Table 1 PAN material (see :meth:`ElastoPlastic.pan_table1`)."""
    return ElastoPlastic.pan_table1()


def true_stress_strain(strain: Any, stress: Any) -> tuple[np.ndarray, np.ndarray]:
    """(true log strain ln(1+ε), true stress σ_eng·(1+ε) GPa), for information only.

    The solver works with engineering strain and nominal stress throughout; the true
    stress assumes incompressible (volume-preserving) plastic flow.
    """
    e = np.asarray(strain, dtype=np.float64)
    s = np.asarray(stress, dtype=np.float64)
    return np.log1p(e), s * (1.0 + e)


def material_arrays(
    materials: Sequence[ElastoPlastic],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat arrays for the kernels.

    Returns
    -------
    props : (M, 5) float64
        ``[E (GPa), ν, density (µg/µm³), G (GPa), α_f]`` per material (``α_f = inf``
        without failure).
    table : (M, Kmax, 2) float64
        Yield tables ``[α, σ_y]`` (see :meth:`ElastoPlastic.yield_table`); rows past
        ``n_table[m]`` repeat the last point and must not be read. Elastic materials
        hold the single point ``(0, inf)``: test ``|σ_trial| − σ_y > 0`` before using σ_y.
    n_table : (M,) int64
        Number of valid points of each table (the last slope is extrapolated beyond
        the last valid point; one point = perfectly plastic).
    """
    mats = list(materials)
    if not mats:
        raise ValueError("material_arrays needs at least one material")
    tables = [m.yield_table() for m in mats]
    kmax = max(t.shape[0] for t in tables)
    props = np.empty((len(mats), 5), dtype=np.float64)
    table = np.empty((len(mats), kmax, 2), dtype=np.float64)
    n_table = np.empty(len(mats), dtype=np.int64)
    for i, (m, t) in enumerate(zip(mats, tables, strict=True)):
        props[i] = (
            m.youngs_modulus,
            m.poisson,
            m.density,
            m.shear_modulus,
            m.failure_plastic_strain(),
        )
        k = t.shape[0]
        table[i, :k] = t
        table[i, k:] = t[-1]
        n_table[i] = k
    return props, table, n_table
