"""The base of every parameter record: one typed, validated definition per concept.

Each concept of a run (the friction law, the contact settings, the deposition, the
test, ...) is one :class:`Section`: its fields carry the default, the unit and the
rule once, and the same class is the ``[section]`` table of a configuration file, the
target of ``--set`` overrides, a study's grid axis and the Python API's options
record. Kernel-level constructors (``BeamContact``, ``RigidPlane``, ...) check a keyword
argument with :func:`check_field` against the record's field, so a value has one
default and one rule wherever it enters.

Rules of every section: unknown keys are rejected, types are strict (an integer is
accepted for a real number), numbers are finite unless a field allows ``inf``, records
are frozen, and the string ``"none"`` switches an optional value off (TOML has no
null). Tuples and NumPy arrays are accepted where a list is expected and NumPy scalars
where a number is (Python callers).

Units in errors: a number that breaks its field's rule (a bound, not a number, not
finite) is reported with the field's unit, ``network.diameter = -0.6: must be > 0 µm``
(:func:`field_unit`: a ``json_schema_extra={"unit": ...}`` of the field, else a unit
suffix of its name such as ``_us`` or ``_J_per_m2``, else the unit its description
states, as in ``"target beam element length, µm"``); :func:`fields_without_unit`
lists the real-valued fields that state none (dimensionless ones, or ones to fix).
"""

from __future__ import annotations

import re
import types
import typing
from collections.abc import Callable, Mapping
from functools import cache
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Union

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    TypeAdapter,
    ValidationError,
    ValidatorFunctionWrapHandler,
    model_validator,
)
from pydantic.fields import FieldInfo
from pydantic_core import InitErrorDetails, PydanticCustomError

from .errors import ConfigError

__all__ = ["Section", "PosFloat", "NonNegFloat", "UnitFloat", "Fraction", "field_error",
           "show", "check", "check_field", "field_unit", "fields_without_unit", "quantity",
           "unit_in_text",
           "NONE_STRINGS"]

#: strings that switch an optional value off
NONE_STRINGS = ("none",)

PosFloat = Annotated[float, Field(gt=0)]
NonNegFloat = Annotated[float, Field(ge=0)]
#: a number in [0, 1]
UnitFloat = Annotated[float, Field(ge=0, le=1)]
#: a number in (0, 1] (a safety factor)
Fraction = Annotated[float, Field(gt=0, le=1)]


def show(v: Any) -> str:
    """A value as the user wrote it (TOML-ish)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return repr(v) if len(v) <= 60 else repr(v[:57] + "...")
    if isinstance(v, Mapping):
        inner = ", ".join(f"{k} = {show(x)}" for k, x in list(v.items())[:8])
        return "{" + inner + (", ..." if len(v) > 8 else "") + "}"
    if isinstance(v, (list, tuple)):
        inner = ", ".join(show(x) for x in list(v)[:8])
        return "[" + inner + (", ..." if len(v) > 8 else "") + "]"
    if isinstance(v, BaseModel):
        return show(v.model_dump())
    if v is None:
        return "none"
    if isinstance(v, float):
        return f"{v:.12g}"
    return str(v)


def field_error(field: str, value: Any, allowed: str) -> PydanticCustomError:
    """A physical-consistency error of a section's validator; the configuration's
    formatter prefixes the section path (``test.ramp_strain = ...: must be ...``)."""
    return PydanticCustomError("fibredyn", "{field} = {value}: {allowed}",
                               {"field": field, "value": show(value), "allowed": allowed})


def apply_rules(check: Callable[[], None], error: type[Exception]) -> None:
    """Run a record's rules between fields (``check``); an ``error`` it raises (with
    ``field``, ``value`` and ``allowed``) becomes the configuration's field error."""
    try:
        check()
    except error as exc:
        raise field_error(exc.field, exc.value, exc.allowed) from None  # type: ignore[attr-defined]


# ============================================================================ units
#: units of fibredyn's system (docs/units.md) that a field's description may state
#: (matched longest first, so that "µs/µm" is not read as "µs")
UNITS = ("µg/µm³", "kg/m³", "µm/µs", "µs/µm", "mN/µm", "mN·µm", "1/µs", "1/µm", "J/m²",
         "g/m²", "m/s", "s/m", "µm²", "µm", "µs", "µg", "mN", "GPa", "MPa", "nJ", "MHz", "rad")
_U = "|".join(re.escape(u) for u in sorted(UNITS, key=len, reverse=True))
#: where a description states its unit, in this order: at its start ("µm, or {...}"),
#: after a comma and before the end, a punctuation mark or a parenthesis ("target
#: beam element length, µm", "E, GPa", "frame speed, m/s (= µm/µs); ...") or first in
#: parentheses ("(mN, see end_block)")
_UNIT_IN_TEXT = (re.compile(rf"^({_U})(?=$|[,;:]|\s*\()"),
                 re.compile(rf",\s*({_U})(?=$|[,;:]|\s*\()"),
                 re.compile(rf"\(({_U})(?=[,)])"))
#: unit suffixes of field names (``checkpoint_every_us``, ``work_of_adhesion_J_per_m2``)
_NAME_UNITS = (("_J_per_m2", "J/m²"), ("_m_per_s", "m/s"), ("_um", "µm"), ("_us", "µs"),
               ("_mN", "mN"), ("_GPa", "GPa"), ("_nJ", "nJ"), ("_deg", "°"), ("_rad", "rad"))


def unit_in_text(text: str | None) -> str:
    """The unit a field description states (see :data:`_UNIT_IN_TEXT`), or ""."""
    if not text:
        return ""
    for pattern in _UNIT_IN_TEXT:
        m = pattern.search(text)
        if m:
            return m.group(1)
    return ""


def _unit_of(name: str, info: FieldInfo) -> str:
    extra = info.json_schema_extra
    if isinstance(extra, dict) and isinstance(extra.get("unit"), str):
        return str(extra["unit"])
    for suffix, unit in _NAME_UNITS:
        if name.endswith(suffix):
            return unit
    return unit_in_text(info.description)


def field_unit(record: type[BaseModel], name: str) -> str:
    """The unit of field ``name`` of ``record`` ("" if it states none): its
    ``json_schema_extra={"unit": ...}``, else a unit suffix of its name (``_us``: µs,
    ``_J_per_m2``: J/m², ``_deg``: °), else the unit of its description (``"target beam
    element length, µm"``: µm; see :func:`unit_in_text`)."""
    info = record.model_fields.get(name)
    return "" if info is None else _unit_of(name, info)


def _real_valued(annotation: Any) -> bool:
    """Whether a field's annotation holds a real number (alone, in a list or a union)."""
    if annotation is float:
        return True
    origin = typing.get_origin(annotation)
    if origin is None:
        return False
    if origin is typing.Literal:
        return False
    return any(_real_valued(a) for a in typing.get_args(annotation))


def fields_without_unit(record: type[BaseModel]) -> list[str]:
    """The real-valued fields of ``record`` that state no unit (:func:`field_unit`):
    dimensionless ones (ratios, strains, factors) and any whose unit is still to be
    declared."""
    return [n for n, info in record.model_fields.items()
            if _real_valued(info.annotation) and not _unit_of(n, info)]


def quantity(value: Any, unit: str) -> str:
    """``value`` (as :func:`show` writes it) with ``unit``: ``0 µm``, ``0 /µs`` (for
    1/µs), ``90°``; the value alone without a unit."""
    v = show(value)
    if not unit:
        return v
    if unit == "°":
        return f"{v}°"
    if unit.startswith("1/"):
        return f"{v} {unit[1:]}"
    return f"{v} {unit}"


#: the rules of a number that are reported with the field's unit: error type → what
#: is allowed (``{}``: the bound of the error's context, with the unit)
_NUMBER_RULES = {"greater_than": ("must be > {}", "gt"),
                 "greater_than_equal": ("must be >= {}", "ge"),
                 "less_than": ("must be < {}", "lt"),
                 "less_than_equal": ("must be <= {}", "le"),
                 "finite_number": ("must be a finite number (in {})", ""),
                 "float_type": ("must be a number (in {})", ""),
                 "float_parsing": ("must be a number (in {})", "")}


def _rule_with_unit(err: Mapping[str, Any], unit: str) -> str | None:
    """What is allowed, with ``unit``, for a number-rule error ``err`` of pydantic; None
    for any other error."""
    rule = _NUMBER_RULES.get(err.get("type", ""))
    if rule is None or not unit:
        return None
    template, bound = rule
    if bound:
        ctx = err.get("ctx") or {}
        if bound not in ctx:
            return None
        return template.format(quantity(ctx[bound], unit))
    return template.format(unit)


def _field_path(loc: tuple) -> str:
    """``cell[0]`` of the location ``("cell", 0)``; union tags (``"<number>"``) left out."""
    out = ""
    for p in loc:
        if isinstance(p, int):
            out += f"[{p}]"
        elif not (isinstance(p, str) and p.startswith("<") and p.endswith(">")):
            out += f".{p}" if out else str(p)
    return out


def _units_in_errors(record: type[BaseModel], exc: ValidationError) -> ValidationError | None:
    """``exc`` with the unit of its field in every number-rule error on a field of
    ``record`` itself (nested records add theirs); None when no error changes."""
    errors = exc.errors(include_url=False)
    out: list[InitErrorDetails] = []
    changed = False
    for err in errors:
        loc = tuple(err.get("loc", ()))
        rest = loc[1:]
        scalar = bool(loc) and all(isinstance(p, int) or (isinstance(p, str) and p[:1] == "<")
                                   for p in rest)
        allowed = None
        if scalar and isinstance(loc[0], str) and loc[0] in record.model_fields:
            allowed = _rule_with_unit(err, field_unit(record, loc[0]))
        if allowed is not None:
            changed = True
            out.append({"type": field_error(_field_path(loc), err.get("input"), allowed),
                        "loc": (), "input": err.get("input")})
            continue
        typ = err["type"]
        ctx = err.get("ctx")
        line: InitErrorDetails = {"loc": loc, "input": err.get("input"), "type": typ}
        try:
            ValidationError.from_exception_data("check", [line | ({"ctx": ctx} if ctx else {})])
        except KeyError:  # not one of pydantic's own: a custom error
            line["type"] = PydanticCustomError(typ, err.get("msg", typ), ctx)
        else:
            if ctx:
                line["ctx"] = ctx
        out.append(line)
    if not changed:
        return None
    return ValidationError.from_exception_data(exc.title, out)


def _nullable(annotation: Any) -> bool:
    """True if ``None`` is an allowed value of the annotation."""
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        return _nullable(typing.get_args(annotation)[0])
    if origin is Union or origin is types.UnionType:
        return any(a is type(None) or _nullable(a) for a in typing.get_args(annotation))
    return annotation is type(None)


class _RecordMeta(type(BaseModel)):  # type: ignore[misc]
    """Direct construction (``TensileOptions(velocity=0)``) reports errors as
    :class:`~fibredyn.errors.ConfigError` lines naming the table; validation inside a
    larger record (a configuration file) does not pass here and is reported whole by
    the file's loader."""

    def __call__(cls, *args: Any, **kwargs: Any) -> Any:
        # positional arguments fill the fields in order (``Friction(1.0, 0.7, 100.0)``)
        names = list(cls.model_fields)  # type: ignore[attr-defined]
        if len(args) > len(names):
            raise ConfigError(f"{cls.table or cls.__name__}: {len(args)} positional values "
                              f"for {len(names)} fields ({', '.join(names)})")
        kwargs.update(zip(names, args, strict=False))
        try:
            return super().__call__(**kwargs)
        except ValidationError as exc:
            from .config import section_problems  # the one formatter of the package

            raise ConfigError("; ".join(section_problems(exc, cls.table))) from None


if TYPE_CHECKING:  # type checkers see a plain model (the metaclass only reformats errors)
    _Record = BaseModel
else:
    class _Record(BaseModel, metaclass=_RecordMeta):
        pass


class Section(_Record):
    """A parameter record: unknown keys rejected, strict types, finite numbers, frozen.

    Built directly (the Python API), a record with bad values raises
    :class:`~fibredyn.errors.ConfigError` with one ``<table>.<field> = <value>: <what
    is allowed>`` line per problem, ``<table>`` being the class's :attr:`table`."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True,
                              validate_default=False)
    #: dotted name of the configuration table the record is (errors name it)
    table: ClassVar[str] = ""

    def replace(self, **changes: Any) -> Any:
        """A copy with ``changes``, validated like a new record (``model_copy`` does not
        validate)."""
        return type(self)(**(dict(self) | changes))

    @model_validator(mode="before")
    @classmethod
    def _none_strings(cls, data: Any) -> Any:
        # "none" (TOML has no null) switches an optional value off; tuples of Python
        # callers stand for lists
        if isinstance(data, Mapping):
            data = dict(data)
            for name, info in cls.model_fields.items():
                v = data.get(name)
                if isinstance(v, str) and v.strip().lower() in NONE_STRINGS \
                        and _nullable(info.annotation):
                    data[name] = None
                elif isinstance(v, tuple):
                    data[name] = list(v)
                elif isinstance(v, (np.generic, np.ndarray)):  # NumPy values of callers
                    data[name] = v.tolist()
        return data

    @model_validator(mode="wrap")
    @classmethod
    def _units(cls, data: Any, handler: ValidatorFunctionWrapHandler) -> Any:
        # a number that breaks its field's rule is reported with the field's unit
        try:
            return handler(data)
        except ValidationError as exc:
            new = _units_in_errors(cls, exc)
            if new is None:
                raise
            raise new from None


@cache
def _adapter(annotation: Any) -> TypeAdapter:
    return TypeAdapter(annotation)


def check(annotation: Any, value: Any, label: str, unit: str = "") -> Any:
    """``value`` checked by the rule of a field type (lax, so NumPy scalars pass);
    raises ``ValueError("<label> = <value>: <rule>")``, the rule of a number with
    ``unit`` (``must be > 0 µm``)."""
    try:
        return _adapter(annotation).validate_python(value)
    except ValidationError as exc:
        err = exc.errors()[0]
        msg = _rule_with_unit(err, unit)
        if msg is None:
            msg = err["msg"][0].lower() + err["msg"][1:]
        raise ValueError(f"{label} = {show(value)}: {msg}") from None


def check_field(record: type[BaseModel], name: str, value: Any, label: str | None = None) -> Any:
    """``value`` checked by the rule of field ``name`` of ``record`` (see :func:`check`),
    a number's rule reported with the field's unit (:func:`field_unit`)."""
    info = record.model_fields[name]
    ann = Annotated[info.annotation, *info.metadata] if info.metadata else info.annotation  # type: ignore[misc]
    return check(ann, value, label or name, field_unit(record, name))
