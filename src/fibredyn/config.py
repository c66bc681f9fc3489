"""Case configuration: one typed, validated parameter set for a whole run.

A case is generation → deposition → mechanical test → outputs. Its parameters live in
one TOML file with the sections ``[network]``, ``[material]``, ``[section]``,
``[contact]``, ``[junctions]``, ``[deposition]``, ``[test]`` and ``[output]`` (see
:func:`default_config_text` for a commented template; ``fibredyn init`` writes it).

Units everywhere: µm, µs, µg, so force in mN, stress in GPa, energy in nJ and
velocity in µm/µs (= m/s); densities in µg/µm³ (1180 kg/m³ = 1.18e-6); the friction
decay DC in µs/µm (= s/m, the same number as in an SI LS-DYNA deck). Angles in the
configuration are in degrees.

Rules
-----
* Unknown keys are rejected (a typo never silently falls back to a default).
* Types are strict: a number where a string is expected (or ``true`` where a number is
  expected) is an error; an integer is accepted where a real number is expected.
* TOML has no null: an optional value is switched off with the string ``"none"``
  (``failure_strain = "none"`` is the paper's case 1 material, ``plane_spacing =
  "none"`` means automatic). Leaving a key out means its default.
* Exactly one of ``network.n_fibres`` / ``length_density`` / ``basis_weight``: giving
  one of the last two in a file (or as an override) drops the default ``n_fibres``.
  Likewise a ``material.hardening_table`` drops the default ``tangent_modulus``. Two
  of one group in the same overrides (``--set``) are the file's error; ``--set`` wins
  over ``--smoke`` (:func:`combine_overrides`).
* Every error names the dotted field, the value given and what is allowed; a file
  with several problems reports all of them, one line each (:class:`ConfigError`).

Defaults reproduce the seed paper's case 2 (Table 1 PAN material with failure, the
frictional contact of eq. 1, a 100 µm × 100 µm cell, the tensile test through
failure). Each table is the record of the part that uses it (``[deposition]`` is
:class:`~fibredyn.procedures.deposit.DepositionConfig`, ``[test]``
:class:`~fibredyn.procedures.tensile.TestConfig`, ``[contact]``
:class:`~fibredyn.contact.settings.ContactConfig`, ``[network]``
:class:`~fibredyn.network.spec.NetworkConfig`, ...), so no default or rule is written
twice. Choices the paper leaves open (the number of fibres, the element length, the
plane spacing) are documented on the fields.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Union

import numpy as np
import tomli_w
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)
from pydantic_core import PydanticCustomError

from fibredyn.contact.bonds import BondLaw
from fibredyn.contact.settings import ContactConfig
from fibredyn.elements.section import CircularSection
from fibredyn.errors import ConfigError
from fibredyn.materials import ElastoPlastic
from fibredyn.network.distributions import Isotropic, Lognormal, Normal, TableOrientation, VonMises
from fibredyn.network.spec import (
    DEFAULT_ELEMENT_LENGTH,
    DEFAULT_N_FIBRES,
    TAG_MODELS,
    UNION_TAGS,
    NetworkConfig,
)
from fibredyn.procedures.deposit import DepositionConfig, DepositionOptions
from fibredyn.procedures.tensile import TensileOptions, TestConfig
from fibredyn.schema import NONE_STRINGS, PosFloat, Section, field_error, show

__all__ = [
    "CaseConfig",
    "NetworkConfig",
    "DiameterDistribution",
    "VonMisesOrientation",
    "TableOrientationConfig",
    "IsotropicOrientation",
    "MaterialConfig",
    "SectionConfig",
    "ContactConfig",
    "JunctionsConfig",
    "DepositionConfig",
    "TestConfig",
    "OutputConfig",
    "ConfigError",
    "load_config",
    "loads_config",
    "config_from_dict",
    "dump_config",
    "dumps_config",
    "default_config_text",
    "apply_overrides",
    "combine_overrides",
    "parse_override",
    "format_validation_error",
    "validation_problems",
    "did_you_mean",
    "section_model",
    "check_field_key",
    "get_field",
    "SMOKE_OVERRIDES",
    "PAPER_N_FIBRES",
]

#: Number of fibres of the default case (:data:`fibredyn.network.spec.DEFAULT_N_FIBRES`)
PAPER_N_FIBRES = DEFAULT_N_FIBRES
#: Element length of the default case, µm (the paper gives none)
PAPER_ELEMENT_LENGTH = DEFAULT_ELEMENT_LENGTH
#: Number of ParaView frames of the default case.
DEFAULT_VTK_FRAMES = 25
#: Checkpoint interval of the test, µs of simulated time (the paper's case runs ~16 µs).
DEFAULT_CHECKPOINT_US = 2.0



_PAN_FIELDS = dict(ElastoPlastic.pan_table1())


# ============================================================================ base model
_Section = Section
_custom = field_error
_show = show


# ============================================================================ network
# the ``[network]`` table and its distribution records live with the generator
# (:mod:`fibredyn.network.spec`, :mod:`fibredyn.network.distributions`); their former
# names here:
DiameterDistribution = Lognormal | Normal
IsotropicOrientation = Isotropic
VonMisesOrientation = VonMises
TableOrientationConfig = TableOrientation


def _is_none_str(v: Any) -> bool:
    return isinstance(v, str) and v.strip().lower() in NONE_STRINGS


# ============================================================================ material
class MaterialConfig(ElastoPlastic):
    """Elasto-plastic fibre material, the ``[material]`` table: the
    :class:`~fibredyn.materials.ElastoPlastic` record (its fields, units and rules),
    with the seed paper's Table 1 (PAN, D = 600 nm) for every key left out, and strict
    types as in every table. Giving a ``hardening_table`` drops the default
    ``tangent_modulus``; an elastic material (``yield_stress = inf``) drops the default
    ``tangent_modulus`` and ``failure_strain``."""

    model_config = ConfigDict(strict=True)

    @model_validator(mode="before")
    @classmethod
    def _table1_defaults(cls, data: Any) -> Any:
        if not isinstance(data, Mapping):
            return data
        data = dict(data)
        table = data.get("hardening_table")
        if table is not None and not _is_none_str(table) and "tangent_modulus" not in data:
            data["tangent_modulus"] = None
        ys = data.get("yield_stress")
        if isinstance(ys, float) and math.isinf(ys) and ys > 0:  # elastic
            for k in ("tangent_modulus", "failure_strain"):
                data.setdefault(k, None)
        for k, v in _PAN_FIELDS.items():
            data.setdefault(k, v)
        return data

    def to_material(self) -> ElastoPlastic:
        """The plain :class:`~fibredyn.materials.ElastoPlastic` record of this table."""
        return ElastoPlastic(**dict(self))


# ============================================================================ section, contact
#: the ``[section]`` table is the quadrature record itself
SectionConfig = CircularSection


#: the ``[junctions]`` table is the bond law itself
JunctionsConfig = BondLaw


# ============================================================================ output
class OutputConfig(_Section):
    """What :func:`fibredyn.case.run_case` writes besides the curve and summary."""

    table = "output"

    vtk_frames: Annotated[int, Field(ge=0, le=10_000)] = Field(
        default=DEFAULT_VTK_FRAMES,
        description="ParaView frames (fields.pvd), evenly spaced in strain; 0 = none")
    plots: bool = Field(default=True, description="write the PNG figures")
    lsdyna: bool = Field(default=True, description="write the LS-DYNA deck network.k "
                                                   "(the network only)")
    lsdyna_deck: bool = Field(
        default=True, description="write tensile_test.k, the whole test as a runnable "
                                  "LS-DYNA deck (network, rigid frame halves, motion, "
                                  "contact, control and database cards; docs/lsdyna.md)")
    checkpoint_every_us: PosFloat | None = Field(
        default=DEFAULT_CHECKPOINT_US, description="checkpoint the test (test_checkpoint.npz, for --resume) "
                                  "and flush curve.csv every this many µs of simulated "
                                  "time (\"none\" = off)",
        json_schema_extra={"example": 2.0})


# ============================================================================ the case
class CaseConfig(_Section):
    """All parameters of one case. Build with :func:`load_config`, :meth:`smoke`,
    ``CaseConfig()`` (the paper's case 2) or :func:`apply_overrides`."""

    name: Annotated[str, Field(min_length=1, max_length=200)] = Field(
        default="paper-case-2", description="label of the case")
    network: NetworkConfig = Field(default_factory=NetworkConfig)
    material: MaterialConfig = Field(default_factory=lambda: MaterialConfig.model_validate({}))
    section: SectionConfig = Field(default_factory=SectionConfig)
    contact: ContactConfig = Field(default_factory=ContactConfig)
    junctions: JunctionsConfig = Field(default_factory=JunctionsConfig)
    deposition: DepositionConfig = Field(default_factory=DepositionConfig)
    test: TestConfig = Field(default_factory=TestConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)

    @model_validator(mode="after")
    def _check(self) -> CaseConfig:
        if self.test.failure and self.material.failure_strain is None:
            raise PydanticCustomError(
                "fibredyn", "{field} = {value}: {allowed}",
                {"field": "test.failure", "value": "true",
                 "allowed": "needs material.failure_strain (it is \"none\"); set test.failure "
                            "= false for a run without breaks (the paper's case 1)"})
        return self

    # ---------------------------------------------------------------- presets
    @classmethod
    def smoke(cls) -> CaseConfig:
        """A tiny, fast case for tests (4 fibres in a 40 µm cell, short strain)."""
        return apply_overrides(cls(), SMOKE_OVERRIDES)

    @classmethod
    def paper_case(cls, case: int = 2) -> CaseConfig:
        """The seed paper's case 1 (no fibre breaks, to strain 1.2) or case 2 (breaks)."""
        if case == 2:
            return cls()
        if case == 1:
            return apply_overrides(cls(), {"name": "paper-case-1", "test.failure": False,
                                           "test.max_strain": 1.2,
                                           "test.stop_at_failure": False})
        raise ConfigError(f"case = {case!r}: allowed 1 or 2")

    # ---------------------------------------------------------------- conversion
    def to_materials(self) -> list[ElastoPlastic]:
        """Material list of the case (index 0 is every fibre's material)."""
        return [self.material.to_material()]

    def to_deposition_options(self) -> DepositionOptions:
        """:class:`DepositionOptions`: this case's ``[deposition]`` and ``[contact]``."""
        return DepositionOptions(**dict(self.deposition), contact=self.contact)

    def to_tensile_options(self, extra_snapshot_strains: Any = ()) -> TensileOptions:
        """:class:`TensileOptions` of the test. The snapshot strains are the configured
        ones, plus ``output.vtk_frames`` evenly spaced strains for the ParaView series,
        plus ``extra_snapshot_strains``."""
        snaps = set(round(float(s), 12) for s in self.test.snapshot_strains)
        snaps.update(round(float(s), 12) for s in self.frame_strains())
        snaps.update(round(float(s), 12) for s in extra_snapshot_strains)
        return TensileOptions.model_validate(
            dict(self.test) | {"snapshot_strains": sorted(snaps), "contact": self.contact,
                               "bonds": self.junctions.to_bond_law(),
                               "section": self.section.to_section()})

    def frame_strains(self) -> list[float]:
        """Strains of the ``output.vtk_frames`` ParaView frames: evenly spaced from 0;
        the last one sits 1.5 curve intervals below ``test.max_strain`` so that the run
        (whose last recorded point lies up to one interval below it) reaches it."""
        n = self.output.vtk_frames
        if n <= 0:
            return []
        top = self.test.max_strain * (1.0 - 1.5 / self.test.output_points)
        if n == 1:
            return [0.0]
        return [float(s) for s in np.linspace(0.0, top, n)]

    def generate_network(self):
        """Generate the case's (not yet deposited) network."""
        from fibredyn.network.generate import generate_network

        try:
            return generate_network(self.network, fibre_density=self.material.density)
        except ValueError as exc:
            raise ConfigError(f"network: {exc}") from None

    def to_toml(self) -> str:
        """The resolved configuration as TOML (every value written out)."""
        return dumps_config(self)


# ============================================================================ errors
def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """Model classes an annotation can hold (through Optional/Union/Annotated)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    out: list[type[BaseModel]] = []
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        return _models_in(typing.get_args(annotation)[0])
    if origin in (Union, types.UnionType):
        for a in typing.get_args(annotation):
            out += _models_in(a)
    return out




def did_you_mean(word: str, options: Any) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``options`` to a mistyped ``word``
    (:func:`difflib.get_close_matches`), or ``""`` when none is close."""
    close = difflib.get_close_matches(str(word), [str(o) for o in options], n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _allowed_keys(loc: tuple, root: type[BaseModel] | None = None) -> list[str] | None:
    """Allowed keys of the table at ``loc`` of ``root`` (default :class:`CaseConfig`;
    field names and union tags, as pydantic reports them), or None if it is not a
    table."""
    candidates: list[type[BaseModel]] = [CaseConfig if root is None else root]
    for part in loc:
        if part in TAG_MODELS:
            candidates = [TAG_MODELS[part]]
            continue
        if part in UNION_TAGS or isinstance(part, int):
            continue
        nxt: list[type[BaseModel]] = []
        for m in candidates:
            info = m.model_fields.get(part)
            if info is not None:
                nxt += _models_in(info.annotation)
        candidates = nxt
        if not candidates:
            return None
    if len(candidates) == 1:
        return list(candidates[0].model_fields)
    return None


_MESSAGES = {
    "greater_than": "must be > {gt}",
    "greater_than_equal": "must be >= {ge}",
    "less_than": "must be < {lt}",
    "less_than_equal": "must be <= {le}",
    "finite_number": "must be a finite number",
    "float_type": "must be a number",
    "float_parsing": "must be a number",
    "int_type": "must be an integer",
    "int_parsing": "must be an integer",
    "int_from_float": "must be an integer",
    "bool_type": "must be true or false",
    "bool_parsing": "must be true or false",
    "string_type": "must be a string",
    "list_type": "must be an array",
    "model_type": "must be a table",
    "dict_type": "must be a table",
    "model_attributes_type": "must be a table",
    "missing": "is required",
    "literal_error": "allowed: {expected}",
    "too_short": "must have at least {min_length} item(s)",
    "too_long": "must have at most {max_length} item(s)",
    "string_too_short": "must not be empty",
    "string_too_long": "must have at most {max_length} characters",
}


def _format_one(err: Mapping[str, Any], *, section_prefix: tuple = (),
                root: type[BaseModel] | None = None) -> str:
    loc = tuple(p for p in (section_prefix + tuple(err.get("loc", ()))) if p not in UNION_TAGS)
    typ = err.get("type", "")
    ctx = err.get("ctx") or {}
    if typ == "fibredyn":
        path = ".".join(str(p) for p in loc + (ctx.get("field", ""),) if p != "")
        return f"{path} = {ctx.get('value')}: {ctx.get('allowed')}"
    path = ".".join(f"[{p}]" if isinstance(p, int) else str(p) for p in loc).replace(".[", "[")
    path = path or "<top level>"
    if typ == "extra_forbidden":
        raw = tuple(section_prefix) + tuple(err.get("loc", ()))
        allowed = _allowed_keys(raw[:-1], root)
        hint = did_you_mean(raw[-1], allowed) if allowed else ""
        tail = f"; allowed keys: {', '.join(allowed)}" if allowed else ""
        return f"{path}: unknown key{hint}{tail}"
    if typ == "missing":
        return f"{path}: is required"
    if typ == "fibredyn_union":
        return f"{path} = {_show(err.get('input'))}: {err.get('msg')}"
    template = _MESSAGES.get(typ)
    if template is not None:
        try:
            what = template.format(**{k: _show(v) for k, v in ctx.items()})
        except (KeyError, IndexError, ValueError):
            what = str(err.get("msg", typ))
        if typ == "literal_error":
            what = f"allowed: {ctx.get('expected')}"
    else:
        what = str(err.get("msg", typ))
        if what.startswith("Value error, "):
            what = what[len("Value error, "):]
    return f"{path} = {_show(err.get('input'))}: {what}"


def validation_problems(exc: ValidationError, root: type[BaseModel] | None = None,
                        table: str = "") -> list[str]:
    """One ``dotted.path = value: what is allowed`` per problem of ``exc`` (an unknown
    key gets a "did you mean" and the allowed keys of its table in ``root``, the
    validated model; default :class:`CaseConfig`). Used for case and study files, and
    for one record built directly (``table`` its dotted name, e.g. ``"test"``)."""
    prefix = tuple(table.split(".")) if table else ()
    lines: list[str] = []
    for err in exc.errors(include_url=False):
        line = _format_one(err, section_prefix=prefix, root=root)
        if line not in lines:
            lines.append(line)
    return lines


def section_problems(exc: ValidationError, table: str = "") -> list[str]:
    """:func:`validation_problems` of one record built directly as table ``table``."""
    return validation_problems(exc, table=table)


def format_validation_error(exc: ValidationError, source: str | None = None) -> str:
    """One line per problem: ``dotted.path = value: what is allowed``."""
    lines = validation_problems(exc)
    head = f"invalid configuration{f' {source}' if source else ''} ({len(lines)} problem" \
           f"{'s' if len(lines) != 1 else ''}):"
    return "\n".join([head] + ["  " + ln for ln in lines])


# ============================================================================ dotted keys
_KEY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


def _single_model(annotation: Any) -> type[BaseModel] | None:
    """The model class of a field that holds exactly one table and nothing else but
    None (not a union with other types: a diameter is a number or a distribution;
    the orientation distributions are several), else None."""
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        return _single_model(typing.get_args(annotation)[0])
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return _single_model(args[0]) if len(args) == 1 else None
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    return None


def section_model(parts: Sequence[str]) -> type[BaseModel] | None:
    """The model class of the table at dotted path ``parts`` of :class:`CaseConfig`
    (``[]``: CaseConfig; ``["network"]``: NetworkConfig), or None when the path
    names a value, a union of tables or nothing."""
    model: type[BaseModel] | None = CaseConfig
    for part in parts:
        info = model.model_fields.get(part) if model is not None else None
        if info is None:
            return None
        model = _single_model(info.annotation)
    return model


def check_field_key(key: Any, where: str) -> None:
    """Raise :class:`ConfigError` (with ``where``, a "did you mean" and the fields of
    the table) unless ``key`` is a dotted name of a config value field
    (``network.diameter``); parts below a value field (inside a distribution) are
    left to :func:`apply_overrides`."""
    if not isinstance(key, str) or not _KEY_RE.match(key):
        raise ConfigError(f"{where}: {key!r} is not a dotted config field name "
                          "(e.g. 'network.diameter')")
    parts = key.split(".")
    model: type[BaseModel] = CaseConfig
    for depth, part in enumerate(parts):
        fields = model.model_fields
        if part not in fields:
            scope = ".".join(parts[:depth]) or "the case config"
            close = difflib.get_close_matches(part, list(fields), n=1)
            hint = f" (did you mean {'.'.join(parts[:depth] + close)!r}?)" if close else ""
            raise ConfigError(f"{where}: unknown config field {key!r}{hint}; {scope} has: "
                              f"{', '.join(fields)}")
        sub = _single_model(fields[part].annotation)
        if sub is None:
            return
        model = sub
    raise ConfigError(f"{where}: {key!r} names a whole section; name one of its fields "
                      f"({', '.join(model.model_fields)})")


def get_field(cfg: Any, key: str) -> Any:
    """The value of dotted field ``key`` of a config (or of nested mappings) as plain
    JSON types, None if absent."""
    from fibredyn._files import jsonable

    obj = cfg
    for part in key.split("."):
        obj = obj.get(part) if isinstance(obj, Mapping) else getattr(obj, part, None)
        if obj is None:
            return None
    return jsonable(obj)


# ============================================================================ load / dump
def config_from_dict(data: Any, source: str | None = None) -> CaseConfig:
    """Validate a nested dict (as read from TOML) into a :class:`CaseConfig`.

    Raises :class:`ConfigError` listing every problem."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"configuration{f' {source}' if source else ''}: must be a table, "
                          f"got {type(data).__name__}")
    try:
        return CaseConfig.model_validate(dict(data))
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source)) from None
    except RecursionError:
        raise ConfigError(f"configuration{f' {source}' if source else ''}: nested too "
                          "deeply") from None


def loads_config(text: str, source: str | None = None) -> CaseConfig:
    """Parse TOML text into a :class:`CaseConfig` (ConfigError on any problem)."""
    where = source or "<string>"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"configuration {where}: TOML syntax error: {exc}") from None
    except RecursionError:
        raise ConfigError(f"configuration {where}: nested too deeply") from None
    return config_from_dict(data, source)


def load_config(path: str | Path) -> CaseConfig:
    """Read and validate a case configuration file (TOML).

    Missing or unreadable files, TOML syntax errors and invalid values all raise
    :class:`ConfigError` (the message names the file, each field, value and what is
    allowed)."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"configuration file {str(p)!r} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"configuration file {str(p)!r} is a directory") from None
    except OSError as exc:
        raise ConfigError(f"configuration file {str(p)!r} cannot be read: "
                          f"{exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"configuration file {str(p)!r} is not UTF-8 text "
                          f"(byte {exc.start})") from None
    return loads_config(text, repr(str(p)))


def _to_toml_data(obj: Any) -> Any:
    """JSON-mode dump with ``None`` written as the string "none"."""
    if obj is None:
        return "none"
    if isinstance(obj, Mapping):
        return {k: _to_toml_data(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_to_toml_data(v) for v in obj]
    return obj


def dumps_config(cfg: CaseConfig) -> str:
    """The configuration as TOML text, every value written out (``None`` as "none")."""
    data = _to_toml_data(cfg.model_dump(mode="python"))
    head = ("# fibredyn case configuration (resolved: every value written out).\n"
            "# Units: µm, µs, µg -> mN, GPa, nJ; velocities m/s (= µm/µs); angles degrees.\n")
    return head + tomli_w.dumps(data)


def dump_config(cfg: CaseConfig, path: str | Path) -> None:
    """Write the resolved configuration to ``path`` atomically."""
    from fibredyn.io.network_file import atomic_output

    text = dumps_config(cfg)
    with atomic_output(path, "w") as fh:
        fh.write(text)


# ============================================================================ template
def _toml_value(v: Any) -> str:
    if v is None:
        return '"none"'
    line = tomli_w.dumps({"v": v}).strip()
    if line.startswith("[v]") or "\n" in line:  # a table or a long array: inline it
        return _inline(v)
    return line.split("=", 1)[1].strip()


def _inline(v: Any) -> str:
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {_inline(x)}" for k, x in v.items()) + " }"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    return _toml_value(v)


_SECTION_HEADERS = {
    "network": "Random network of straight continuous fibres in the x–z cell (y vertical).",
    "material": "Fibre material, nominal stress vs engineering strain (paper Table 1: PAN).",
    "section": "Cross-section integration of the solid circular section.",
    "contact": "Interfibre contact; friction mu = FD + (FS - FD) exp(-DC |v_rel|) (eq. 1);\n"
               "# optional adhesion: pull-off 2 pi W sqrt(r_i r_j)/sin(angle) (DMT), decaying\n"
               "# linearly to 0 over adhesion_range (docs/theory.md §5).",
    "junctions": "Breakable bonds of contact.mode = \"bonded\": bilinear cohesive law,\n"
                 "# quadratic onset (F_n/N)^2 + (F_s/S)^2 = 1, B-K energy criterion\n"
                 "# (docs/theory.md §5.2).",
    "deposition": "Fibres pulled down one by one onto the substrate (paper Figs 2-3).",
    "test": "Frame cut at x = Lx/2, left half clamped, right half pulled (paper Fig. 4).",
    "output": "Extra outputs of `fibredyn run`.",
}


def _commented(line: str, desc: str, width: int = 100) -> list[str]:
    """``line  # desc`` if it fits in ``width`` characters, else the comment above."""
    if not desc:
        return [line]
    if len(line) + 4 + len(desc) <= width:
        return [f"{line}    # {desc}"]
    return [f"# {desc}", line]


def default_config_text(cfg: CaseConfig | None = None) -> str:
    """A commented TOML template of ``cfg`` (default: the paper's case 2), for
    ``fibredyn init``. Loading it gives back ``cfg``."""
    cfg = cfg or CaseConfig()
    out = [
        "# fibredyn case configuration",
        "# Defaults reproduce the seed paper's case 2 (Table 1 material with failure).",
        "# Units: length µm, time µs, mass µg -> force mN, stress GPa, energy nJ;",
        "#        velocities m/s (= µm/µs); densities µg/µm³ (1180 kg/m³ = 1.18e-6);",
        "#        angles in degrees. TOML has no null: write \"none\" to switch an",
        "#        optional value off; a key left out takes its default.",
        "",
        f"name = {_toml_value(cfg.name)}",
    ]
    for sec_name in ("network", "material", "section", "contact", "junctions", "deposition",
                     "test", "output"):
        sec = getattr(cfg, sec_name)
        out += ["", f"# {_SECTION_HEADERS[sec_name]}", f"[{sec_name}]"]
        for fname, info in type(sec).model_fields.items():
            v = getattr(sec, fname)
            desc = info.description or ""
            if isinstance(v, BaseModel):
                v = v.model_dump()
            if v is None:
                ex = (info.json_schema_extra or {}).get("example") \
                    if isinstance(info.json_schema_extra, dict) else None
                shown = _toml_value(ex) if ex is not None else '"none"'
                out += _commented(f"# {fname} = {shown}", desc)
                continue
            out += _commented(f"{fname} = {_toml_value(v)}", desc)
    return "\n".join(out) + "\n"


# ============================================================================ overrides
#: Overrides that turn any case into the tiny smoke case (:meth:`CaseConfig.smoke`).
SMOKE_OVERRIDES: dict[str, Any] = {
    "name": "smoke",
    "network.cell": [40.0, 40.0],
    "network.n_fibres": 4,
    "network.element_length": 2.0,
    "network.seed": 1,
    "test.max_strain": 0.25,
    "test.snapshot_strains": [0.0, 0.1, 0.2],
    "test.output_points": 60,
    "output.vtk_frames": 4,
    "output.checkpoint_every_us": 0.5,
}

_EXCLUSIVE = [
    ("network", ("n_fibres", "length_density", "basis_weight")),
    ("material", ("tangent_modulus", "hardening_table")),
]


def _plain(v: Any) -> Any:
    """NumPy scalars/arrays and tuples to plain Python (strict validation wants them)."""
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, BaseModel):
        return v.model_dump()
    return v


def parse_override(text: str) -> tuple[str, Any]:
    """``"key=value"`` → (key, value), the value read as a TOML value (``12``, ``0.5``,
    ``true``, ``[50, 50]``, ``{dist = "lognormal", mean = 0.6, std = 0.1}``), else taken
    as a bare string (``test.load=shear``)."""
    if "=" not in text:
        raise ConfigError(f"override {text!r}: expected key=value (e.g. network.n_fibres=12)")
    key, raw = text.split("=", 1)
    key, raw = key.strip(), raw.strip()
    if not key:
        raise ConfigError(f"override {text!r}: the key is empty")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def _given(value: Any) -> bool:
    """Whether an override value sets a field (not None, not "none")."""
    return value is not None and not _is_none_str(value)


def combine_overrides(first: Mapping[str, Any], then: Mapping[str, Any]) -> dict[str, Any]:
    """The overrides ``first`` (e.g. :data:`SMOKE_OVERRIDES`) followed by ``then`` (the
    user's ``--set``), as one mapping for :func:`apply_overrides`: a key of ``then``
    replaces the same key of ``first``, and a key of ``then`` in an exclusive group
    (``network.n_fibres`` / ``length_density`` / ``basis_weight``;
    ``material.tangent_modulus`` / ``hardening_table``) drops ``first``'s keys of that
    group, so ``--smoke --set network.length_density=0.2`` replaces the smoke case's
    ``n_fibres``, while two amount keys in ``then`` stay an error."""
    dropped = {f"{sec}.{k}" for sec, group in _EXCLUSIVE
               if any(f"{sec}.{k}" in then and _given(_plain(then[f"{sec}.{k}"]))
                      for k in group) for k in group}
    out = {k: v for k, v in first.items() if k not in then and k not in dropped}
    out.update(then)
    return out


def apply_overrides(cfg: CaseConfig, overrides: Mapping[str, Any]) -> CaseConfig:
    """A new, re-validated config with dotted keys replaced
    (``{"network.n_fibres": 12, "test.velocity": 5.0}``).

    Setting one of an exclusive group (``network.n_fibres`` / ``length_density`` /
    ``basis_weight``; ``material.tangent_modulus`` / ``hardening_table``) to a value
    clears the others of ``cfg``; setting two of one group in ``overrides`` is the same
    error as giving both in a case file ("exactly one of them" / "not both"), whatever
    their order. Unknown keys and invalid values raise :class:`ConfigError`."""
    data = cfg.model_dump(mode="python")
    given = {f"{sec}.{k}" for sec, group in _EXCLUSIVE for k in group
             if f"{sec}.{k}" in overrides and _given(_plain(overrides[f"{sec}.{k}"]))}
    for key, value in overrides.items():
        if not isinstance(key, str) or not key or any(not p for p in key.split(".")):
            raise ConfigError(f"override key {key!r}: expected a dotted name like "
                              "network.n_fibres")
        parts = key.split(".")
        node: Any = data
        for i, part in enumerate(parts[:-1]):
            where = ".".join(parts[: i + 1])
            if not isinstance(node, dict) or part not in node:
                allowed = list(node) if isinstance(node, dict) else []
                hint = did_you_mean(part, allowed)
                raise ConfigError(f"override {key}: {where} is not a known table"
                                  + hint
                                  + (f"; allowed: {', '.join(allowed)}" if allowed else ""))
            if not isinstance(node[part], dict):
                raise ConfigError(f"override {key}: {where} = {_show(node[part])} is not a "
                                  f"table; set {where} as a whole (e.g. {where} = "
                                  "{...})")
            node = node[part]
        last = parts[-1]
        if isinstance(node, dict) and last not in node:
            allowed = _allowed_keys(tuple(parts[:-1])) or list(node)
            if last not in allowed:
                hint = did_you_mean(last, allowed)
                raise ConfigError(f"override {key}: unknown key{hint}; allowed keys of "
                                  f"{'.'.join(parts[:-1]) or 'the top level'}: "
                                  f"{', '.join(allowed)}")
        value = _plain(value)
        # "none" stays a string here: the section turns it into None for an optional
        # field and keeps it where "none" is an allowed value (contact.mode = "none")
        node[last] = value
        if len(parts) == 2 and _given(value):
            for sec, group in _EXCLUSIVE:
                if parts[0] == sec and last in group:
                    for other in group:
                        if other != last and f"{sec}.{other}" not in given:
                            node[other] = None
    return config_from_dict(data, "(after overrides)")
