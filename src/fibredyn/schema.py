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
"""

from __future__ import annotations

import types
import typing
from collections.abc import Callable, Mapping
from functools import cache
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, model_validator
from pydantic_core import PydanticCustomError

from .errors import ConfigError

__all__ = ["Section", "PosFloat", "NonNegFloat", "UnitFloat", "Fraction", "field_error",
           "show", "check", "check_field", "NONE_STRINGS"]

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


@cache
def _adapter(annotation: Any) -> TypeAdapter:
    return TypeAdapter(annotation)


def check(annotation: Any, value: Any, label: str) -> Any:
    """``value`` checked by the rule of a field type (lax, so NumPy scalars pass);
    raises ``ValueError("<label> = <value>: <rule>")``."""
    try:
        return _adapter(annotation).validate_python(value)
    except ValidationError as exc:
        msg = exc.errors()[0]["msg"]
        raise ValueError(f"{label} = {show(value)}: {msg[0].lower() + msg[1:]}") from None


def check_field(record: type[BaseModel], name: str, value: Any, label: str | None = None) -> Any:
    """``value`` checked by the rule of field ``name`` of ``record`` (see :func:`check`)."""
    info = record.model_fields[name]
    ann = Annotated[info.annotation, *info.metadata] if info.metadata else info.annotation  # type: ignore[misc]
    return check(ann, value, label or name)
