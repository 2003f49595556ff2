"""Pydantic building blocks of the configs, and pydantic's errors in the project's words.

Scalars are strict: ``true`` is not a number and ``"5"`` not an integer, but an integral
float is an integer (YAML reads ``1e6`` as a float). Ranges are checked by
``exoped_env.core.checks.check_number``, so they read as everywhere else in the project.
``validated`` turns a pydantic ``ValidationError`` into one ``ConfigError`` that names the
dotted key, what was expected and what came::

    hyperparams.gamma must be in (0, 1], got 1.5
    train.eval_frq: unknown key (did you mean 'eval_freq'?); allowed: checkpoint_freq, ...
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Annotated, Any, TypeVar, Union, get_args

from pydantic import (
    AfterValidator,
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Strict,
    StrictBool,
    StrictStr,
    Tag,
    ValidationError,
    model_validator,
)
from pydantic_core import PydanticCustomError

from exoped_env.core.checks import check_number

Model = TypeVar("Model", bound=BaseModel)


class ConfigError(ValueError):
    """A bad configuration: the message names the key (or file) and what was expected."""


class Section(BaseModel):
    """A config section: unknown keys are errors, the values are frozen, and an empty
    section (``env:`` with nothing under it, read as null) takes the defaults."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _empty_is_default(cls, data: Any) -> Any:
        return {} if data is None else data


# ---------------------------------------------------------------------------------- scalars
def _integral(value: Any) -> Any:
    """An integral float (``1e6``) as an int; anything else as it is."""
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        return int(value)
    return value


Int = Annotated[int, BeforeValidator(_integral), Strict()]
Float = Annotated[float, Strict(), AllowInfNan(False)]
Bool = StrictBool
Str = StrictStr


def _custom(kind: str, message: str) -> PydanticCustomError:
    """An error whose message is final but for the key in front."""
    return PydanticCustomError(kind, "{message}", {"message": message})


def interval(
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> AfterValidator:
    """Annotation: a number in the interval from ``low`` to ``high`` (closed unless open)."""

    def check(value: float) -> float:
        try:
            check_number("value", value, low, high, low_open=low_open, high_open=high_open)
        except ValueError as e:
            raise _custom("range", str(e).removeprefix("value ")) from None
        return value

    return AfterValidator(check)


def satisfies(test: Callable[[Any], bool], expected: str) -> AfterValidator:
    """Annotation: a value for which ``test`` holds, else ``must be <expected>, got ...``."""

    def check(value: Any) -> Any:
        if not test(value):
            raise _custom("range", f"must be {expected}, got {value!r}")
        return value

    return AfterValidator(check)


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int | float | str):
        return type(value).__name__
    if isinstance(value, list | tuple):
        return "list"
    return "mapping" if isinstance(value, Mapping) else type(value).__name__


def by_kind(expected: str, **members: Any) -> Any:
    """A union whose member is chosen by the kind of the value: ``int``, ``float``, ``str``,
    ``list`` or ``mapping`` (a number goes to ``int`` or ``float``, whichever there is).

    An error then comes from that member alone; a value of no member's kind fails with
    ``must be <expected>``.
    """

    def pick(value: Any) -> str | None:
        kind = _kind(value)
        if kind in ("int", "float") and kind not in members:
            kind = "float" if kind == "int" else "int"
        return f"<{kind}>" if kind in members else None

    union = Union[tuple(Annotated[hint, Tag(f"<{kind}>")] for kind, hint in members.items())]  # noqa: UP007
    return Annotated[
        union,
        Discriminator(pick, custom_error_type="kind", custom_error_message=f"must be {expected}"),
    ]


# ---------------------------------------------------------------------------------- errors
_EXPECTED = {
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "float_type": "a number",
    "float_parsing": "a number",
    "finite_number": "finite",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "string_type": "a string",
    "dict_type": "a mapping",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
    "dataclass_type": "a mapping",
    "tuple_type": "a list",
    "list_type": "a list",
    "too_short": "a non-empty list",
    "none_required": "null",
}


def _dotted(prefix: str, loc: Sequence[Any]) -> str:
    key = prefix
    for item in loc:
        key += f"[{item}]" if isinstance(item, int) else f".{item}" if key else str(item)
    return key or "config"


def unknown_key(key: str, name: str, allowed: Sequence[str]) -> ConfigError:
    """``<key>: unknown key (did you mean ...?); allowed: ...``."""
    close = difflib.get_close_matches(name, allowed, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return ConfigError(f"{key}: unknown key{hint}; allowed: {', '.join(allowed)}")


def _section_at(model: type[BaseModel], loc: Sequence[Any]) -> type[BaseModel] | None:
    """The section model that the path ``loc`` (field names) leads to from ``model``."""
    for name in loc:
        field = model.model_fields.get(name) if isinstance(name, str) else None
        if field is None:
            return None
        found = [m for m in _flatten(field.annotation) if issubclass(m, BaseModel)]
        if not found:
            return None
        model = found[0]
    return model


def _nullable(model: type[BaseModel], loc: Sequence[Any]) -> bool:
    """Whether the field at ``loc`` may be null."""
    section = _section_at(model, loc[:-1]) if loc else None
    field = section.model_fields.get(loc[-1]) if section is not None else None
    return field is not None and type(None) in _flatten(field.annotation)


def _flatten(hint: Any) -> list[type]:
    """The classes a type hint is made of (through unions, ``Annotated``, containers)."""
    args = get_args(hint)
    if not args:
        return [hint] if isinstance(hint, type) else []
    return [c for arg in args for c in _flatten(arg)]


def config_error(error: ValidationError, model: type[BaseModel], prefix: str = "") -> ConfigError:
    """The first of pydantic's errors (unknown keys first) as a ``ConfigError``."""
    first = sorted(error.errors(), key=lambda e: e["type"] != "extra_forbidden")[0]
    kind, value = first["type"], first.get("input")
    # drop the tags of by_kind unions: they are not keys
    loc = [i for i in first["loc"] if not (isinstance(i, str) and i.startswith("<"))]
    key = _dotted(prefix, loc)
    if kind == "value_error":
        cause = first["ctx"]["error"]
        return cause if isinstance(cause, ConfigError) else ConfigError(f"{key}: {cause}")
    if kind == "missing":
        return ConfigError(f"{key} is required")
    if kind == "extra_forbidden":
        section = _section_at(model, loc[:-1])
        allowed = list(section.model_fields) if section is not None else []
        return unknown_key(key, str(loc[-1]), allowed)
    if loc and loc[-1] == "[key]":
        return ConfigError(f"{_dotted(prefix, loc[:-2])} keys must be strings, got {loc[-2]!r}")
    if kind == "literal_error":
        choices = ", ".join(first["ctx"]["expected"].rsplit(" or ", 1))
        choices += " or null" if _nullable(model, loc) else ""
        return ConfigError(f"{key} must be one of {choices}, got {value!r}")
    if kind in _EXPECTED:
        expected = _EXPECTED[kind] + (" or null" if _nullable(model, loc) else "")
        return ConfigError(f"{key} must be {expected}, got {value!r}")
    if kind == "range":
        return ConfigError(f"{key} {first['msg']}")
    if kind == "kind":
        return ConfigError(f"{key} {first['msg']}, got {value!r}")
    return ConfigError(f"{key}: {first['msg']}, got {value!r}")  # pydantic's own words


def validated(model: type[Model], data: Any, prefix: str = "") -> Model:
    """``data`` validated into ``model``; errors as ``ConfigError`` with keys below ``prefix``."""
    try:
        return model.model_validate(data)
    except ValidationError as e:
        raise config_error(e, model, prefix) from None
