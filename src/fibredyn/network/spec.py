"""The ``[network]`` table: what :func:`~fibredyn.network.generate.generate_network`
draws (seed paper §2), defined once for configuration files, ``--set``, studies and the
Python API (:class:`GenerationOptions` adds the API-only values).

Units: µm, g/m², µg/µm³; angles of the distributions in degrees
(:mod:`.distributions`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, Discriminator, Field, Tag, model_validator

from ..schema import NONE_STRINGS, NonNegFloat, PosFloat, Section, field_error
from .distributions import (
    FixedAngle,
    Isotropic,
    Lognormal,
    MaterialMixture,
    Normal,
    TableOrientation,
    VonMises,
    parse_material,
)

__all__ = ["NetworkConfig", "GenerationOptions", "DiameterSpec", "OrientationSpec",
           "DiameterDistribution", "amount_given", "AMOUNT_KEYS", "MAX_FIBRES",
           "DEFAULT_N_FIBRES", "DEFAULT_ELEMENT_LENGTH", "UNION_TAGS", "TAG_MODELS"]

MAX_FIBRES = 1_000_000
#: Number of fibres of the default case. The paper does not state it; its Fig. 6 shows
#: 15 fibre breaks accumulated at strain 1.15 and its Table 2 a peak force of
#: ~0.14 mN (about one fibre's failure load): a dilute network with few fibres bridging
#: the cut. 10 straight fibres in the 100 µm cell is our choice.
DEFAULT_N_FIBRES = 10
#: element length of generated networks, µm (≈ 3.3 diameters of the paper's 600 nm
#: fibres; the paper gives none)
DEFAULT_ELEMENT_LENGTH = 2.0
#: the three ways of giving the amount of fibre, exactly one of which is used
AMOUNT_KEYS = ("n_fibres", "length_density", "basis_weight")


def _is_none(v: Any) -> bool:
    return isinstance(v, str) and v.strip().lower() in NONE_STRINGS


def amount_given(**amounts: object) -> list[str]:
    """The names among :data:`AMOUNT_KEYS` given (not None); raises ``ValueError`` unless
    exactly one is."""
    given = [k for k in AMOUNT_KEYS if amounts.get(k) is not None]
    if len(given) != 1:
        raise ValueError(f"exactly one of n_fibres / length_density / basis_weight must be "
                         f"given; got {given or 'none'}")
    return given


#: a diameter distribution of ``network.diameter``
DiameterDistribution = Lognormal | Normal


def _diameter_tag(v: Any) -> str | None:
    if isinstance(v, BaseModel):
        v = {"dist": getattr(v, "dist", None)}
    if isinstance(v, Mapping):
        dist = v.get("dist")
        return {"lognormal": "<lognormal>", "normal": "<normal>"}.get(dist) \
            if isinstance(dist, str) else None
    return "<number>"


def _orientation_tag(v: Any) -> str | None:
    if isinstance(v, str):
        # only the one name: any other string gets the message listing every form
        return "<name>" if v == "isotropic" else None
    if isinstance(v, BaseModel):
        v = {"dist": getattr(v, "dist", None)}
    if isinstance(v, Mapping):
        dist = v.get("dist")
        if not isinstance(dist, str):
            return None
        return {"isotropic": "<isotropic>", "von_mises": "<von_mises>",
                "table": "<table>", "fixed": "<fixed>"}.get(dist)
    return None


#: the tags of the unions (not part of the user's dotted paths)
UNION_TAGS = {"<lognormal>", "<normal>", "<number>", "<name>", "<isotropic>",
              "<von_mises>", "<table>", "<fixed>"}
#: the record of each tag (for "allowed keys" hints)
TAG_MODELS: dict[str, type[BaseModel]] = {"<lognormal>": Lognormal, "<normal>": Normal, "<isotropic>": Isotropic,
              "<von_mises>": VonMises, "<table>": TableOrientation, "<fixed>": FixedAngle}

DiameterSpec = Annotated[
    Annotated[PosFloat, Tag("<number>")]
    | Annotated[Lognormal, Tag("<lognormal>")]
    | Annotated[Normal, Tag("<normal>")],
    Discriminator(
        _diameter_tag, custom_error_type="fibredyn_union",
        custom_error_message="must be a diameter > 0 in µm or a table "
                             "{dist = 'lognormal'|'normal', mean, std}"),
]
OrientationSpec = Annotated[
    Annotated[Literal["isotropic"], Tag("<name>")]
    | Annotated[Isotropic, Tag("<isotropic>")]
    | Annotated[VonMises, Tag("<von_mises>")]
    | Annotated[TableOrientation, Tag("<table>")]
    | Annotated[FixedAngle, Tag("<fixed>")],
    Discriminator(
        _orientation_tag, custom_error_type="fibredyn_union",
        custom_error_message="must be 'isotropic', {dist = 'von_mises', angle_deg, kappa}, "
                             "{dist = 'table', angles_deg, weights} or {dist = 'fixed', "
                             "angle_deg}"),
]


class NetworkConfig(Section):
    """The random fibre network (seed paper §2; :func:`fibredyn.network.generate.generate_network`)."""

    table = "network"

    cell: list[PosFloat] = Field(
        default_factory=lambda: [100.0, 100.0], min_length=2, max_length=2,
        description="[Lx, Lz], µm: the cell in the x–z plane (paper: 100 × 100)")
    n_fibres: Annotated[int, Field(ge=1, le=MAX_FIBRES)] | None = Field(
        default=DEFAULT_N_FIBRES,
        description="number of fibres (exactly one of n_fibres / length_density / "
                    "basis_weight; the paper does not state it)")
    length_density: PosFloat | None = Field(
        default=None, description="µm of fibre per µm² of cell", json_schema_extra={"example": 0.2})
    basis_weight: PosFloat | None = Field(
        default=None, description="g/m² (uses material.density)", json_schema_extra={"example": 0.05})
    diameter: DiameterSpec = Field(
        default=0.6, description="µm, or {dist = \"lognormal\", mean = 0.6, std = 0.1} "
                         "(paper: 600 nm)")
    orientation: OrientationSpec = Field(
        default="isotropic",
        description="\"isotropic\", {dist = \"von_mises\", angle_deg = 0, kappa = 2}, "
                    "{dist = \"table\", angles_deg = [0, 90], weights = [1, 1]} or "
                    "{dist = \"fixed\", angle_deg = 0} (all fibres parallel)")
    waviness_amplitude: NonNegFloat = Field(
        default=0.0, description="in-plane sinusoidal waviness amplitude, µm (0 = straight)")
    waviness_wavelength: PosFloat = Field(
        default=20.0, description="waviness wavelength, µm (>= 4 element lengths when wavy)")
    element_length: PosFloat = Field(
        default=DEFAULT_ELEMENT_LENGTH, description="target beam element length, µm")
    plane_spacing: PosFloat | None = Field(
        default=None, description="vertical spacing of the initial fibre planes, µm "
                          "(\"none\" = 1.5 × the largest diameter)",
        json_schema_extra={"example": 0.9})
    seed: Annotated[int, Field(ge=0)] = Field(
        default=0, description="random seed (same seed, same network, bit for bit)")
    position_seed: Annotated[int, Field(ge=0)] | None = Field(
        default=None, description="own seed of the fibre positions (\"none\" = from seed); "
        "with any of the three sub-seeds set, positions, orientations and diameters are "
        "drawn from independent streams (common random numbers)",
        json_schema_extra={"example": 0})
    orientation_seed: Annotated[int, Field(ge=0)] | None = Field(
        default=None, description="own seed of the fibre orientations (\"none\" = from seed)",
        json_schema_extra={"example": 0})
    diameter_seed: Annotated[int, Field(ge=0)] | None = Field(
        default=None, description="own seed of the diameters, waviness signs and material "
        "draws (\"none\" = from seed)", json_schema_extra={"example": 0})

    @model_validator(mode="before")
    @classmethod
    def _amount_default(cls, data: Any) -> Any:
        # giving length_density or basis_weight replaces the default n_fibres
        if isinstance(data, Mapping) and "n_fibres" not in data:
            if any(data.get(k) is not None and not _is_none(data.get(k))
                   for k in ("length_density", "basis_weight")):
                data = dict(data)
                data["n_fibres"] = None
        return data

    @model_validator(mode="after")
    def _check(self) -> NetworkConfig:
        try:
            amount_given(**{k: getattr(self, k) for k in AMOUNT_KEYS})
        except ValueError:
            given = {k: getattr(self, k) for k in AMOUNT_KEYS if getattr(self, k) is not None}
            raise field_error("n_fibres / length_density / basis_weight", given or "none",
                          "exactly one of them (the others \"none\" or left out)") from None
        lmin = min(self.cell)
        if not self.element_length < 0.5 * lmin:
            raise field_error("element_length", self.element_length,
                          f"must be < min(cell)/2 = {0.5 * lmin:g} µm (fibres need at least "
                          "two elements)")
        if self.waviness_amplitude > 0 and self.waviness_wavelength < 4 * self.element_length:
            raise field_error("waviness_wavelength", self.waviness_wavelength,
                          f"must be >= 4 × element_length = {4 * self.element_length:g} µm "
                          "when waviness_amplitude > 0")
        if self.plane_spacing is not None:
            d = self.diameter if isinstance(self.diameter, float) else self.diameter.mean
            what = "the fibre diameter" if isinstance(self.diameter, float) else \
                "the mean diameter (the largest sampled one is checked at generation)"
            if self.plane_spacing < d:
                raise field_error("plane_spacing", self.plane_spacing,
                              f"must be >= {what} = {d:g} µm (otherwise fibres "
                              "interpenetrate)")
        return self


class GenerationOptions(NetworkConfig):
    """Everything :func:`~fibredyn.network.generate.generate_network` draws from: the
    ``[network]`` table plus the values the case takes from elsewhere or only the
    Python API sets."""

    fibre_density: PosFloat = Field(
        default=1.18e-6, description="fibre material density, µg/µm³ (converts "
                                     "basis_weight; the case uses material.density)")
    y0: float = Field(default=0.0, description="height of the substrate plane, µm")
    material: Any = Field(
        default=0, description="material index of every fibre, a per-fibre integer array "
                               "or a MaterialMixture / {kind = \"mixture\", ids, weights}")
    min_length: PosFloat | None = Field(
        default=None, description="shortest chord kept, µm (\"none\" = 2 × element_length)")

    @model_validator(mode="after")
    def _api_rules(self) -> GenerationOptions:
        try:
            mat = parse_material(self.material)
        except ValueError as exc:
            msg = str(exc)  # "material.weights = ... is invalid; allowed: ..."
            raise field_error(msg.split(" = ", 1)[0], self.material,
                              msg.split("allowed: ")[-1]) from None
        if isinstance(mat, np.ndarray) and (self.n_fibres is None
                                            or mat.shape[0] != self.n_fibres):
            raise field_error("material", f"array of length {mat.shape[0]}",
                              "a per-fibre array only together with n_fibres of the same "
                              "length (use a mixture for density targets)")
        if self.min_length is not None and not self.min_length < min(self.cell):
            raise field_error("min_length", self.min_length,
                              f"must be < min(cell) = {min(self.cell):g} µm")
        return self

    @property
    def materials(self) -> int | np.ndarray | MaterialMixture:
        """The material spec as the sampler uses it."""
        return parse_material(self.material)
