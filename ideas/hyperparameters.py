"""Typed hyperparameter declarations and their validation.

A plugin declares its hyperparameters as a frozen dataclass whose fields are made with
:func:`hyper`: each field carries a type, a default, an allowed range or set of choices and a
one-line help text. :func:`parse` turns the mapping Hydra composed (``algorithm=<name>``, the declared defaults
plus command-line overrides) into an instance of that dataclass, or raises :class:`ConfigError`
with one line naming the key and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any


class ConfigError(ValueError):
    """Bad user input; the message is one line naming the key and the fix."""


def hyper(
    default: Any,
    help: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    choices: Sequence[Any] | None = None,
) -> Any:
    """Declare one hyperparameter field.

    Args:
        default: value used when neither the YAML file nor the command line sets it.
        help: one-line description, shown in error messages and docs.
        low, high: inclusive bounds (exclusive with ``low_open`` / ``high_open``); ``None`` is
            unbounded. For sequences the bounds apply to every element.
        choices: the allowed values, for categorical hyperparameters.
    """
    meta = {
        "help": help,
        "low": low,
        "high": high,
        "low_open": low_open,
        "high_open": high_open,
        "choices": tuple(choices) if choices is not None else None,
    }
    if isinstance(default, list | tuple):
        return dataclasses.field(default_factory=lambda: tuple(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def declared_types(cls: type) -> dict[str, Any]:
    """Field name -> resolved type annotation of a hyperparameter dataclass."""
    return typing.get_type_hints(cls)


def allowed_text(field: dataclasses.Field, tp: Any) -> str:
    """Human-readable description of the values a field of type ``tp`` accepts, e.g. ``a float in [0, 1]``."""
    meta = field.metadata
    if meta.get("choices"):
        return "one of " + " | ".join(str(c) for c in meta["choices"])
    kind = _type_name(tp)
    low, high = meta.get("low"), meta.get("high")
    if low is None and high is None:
        return kind
    # An unbounded side is open: the checks refuse inf and nan (:func:`_in_range`), so the text says so too.
    left = "(" if meta.get("low_open") or low is None else "["
    right = ")" if meta.get("high_open") or high is None else "]"
    lo = "-inf" if low is None else _bound(low)
    hi = "inf" if high is None else _bound(high)
    return f"{kind} in {left}{lo}, {hi}{right}"


def parse(cls: type, values: Mapping[str, Any], prefix: str) -> Any:
    """Build ``cls`` (a hyperparameter dataclass) from ``values``, validating every key.

    Args:
        cls: dataclass whose fields were declared with :func:`hyper`.
        values: key -> value, as composed by Hydra (unknown keys are an error).
        prefix: dotted prefix for messages, e.g. ``"algorithm"``.

    A dataclass may define ``check_together(prefix)`` for conditions between its fields; it raises
    :class:`ConfigError` naming the key as ``<prefix>.<field>``.

    Raises:
        ConfigError: unknown key, wrong type, value outside its allowed range, or fields that do not fit together.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = declared_types(cls)
    for key in values:
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(f"unknown key '{dotted(prefix, key)}'; known keys: {known}")
    kwargs = {}
    for name, field in fields.items():
        if name not in values:
            continue
        key = dotted(prefix, name)
        if dataclasses.is_dataclass(hints[name]):
            if not isinstance(values[name], Mapping):
                raise ConfigError(f"{key} must be a group of keys, not {typed_text(values[name])}")
            kwargs[name] = parse(hints[name], values[name], key)
        else:
            kwargs[name] = _check(field, hints[name], values[name], key)
    instance = cls(**kwargs)
    check_together = getattr(instance, "check_together", None)
    if check_together is not None:
        check_together(prefix)
    return instance


def flatten(instance: Any, prefix: str = "") -> dict[str, Any]:
    """A (nested) hyperparameter dataclass as ``{dotted key: value}``, keys as typed on the command line."""
    out: dict[str, Any] = {}
    for field in dataclasses.fields(instance):
        value = getattr(instance, field.name)
        key = dotted(prefix, field.name)
        if dataclasses.is_dataclass(value):
            out |= flatten(value, key)
        else:
            out[key] = value
    return out


def dotted(prefix: str, name: str) -> str:
    """``prefix.name``, or ``name`` without a prefix: a key as typed on the command line."""
    return f"{prefix}.{name}" if prefix else name


def _check(field: dataclasses.Field, tp: Any, value: Any, key: str) -> Any:
    value = _coerce(tp, value, key, field, tp)
    meta = field.metadata
    if meta.get("choices") and value not in meta["choices"]:
        raise ConfigError(f"{key}={value} is not allowed: expected {allowed_text(field, tp)} ({meta['help']})")
    if isinstance(value, tuple) and not value:
        raise ConfigError(f"{key}=[] is empty: expected {allowed_text(field, tp)} with at least one ({meta['help']})")
    items = value if isinstance(value, tuple) else (value,)
    for item in items:
        if isinstance(item, int | float) and not isinstance(item, bool) and not _in_range(item, meta):
            raise ConfigError(
                f"{key}={typed_text(value)} is out of range: expected {allowed_text(field, tp)} ({meta['help']})"
            )
    return value


def _in_range(x: float, meta: Mapping[str, Any]) -> bool:
    if isinstance(x, float) and not math.isfinite(x):
        return False
    low, high = meta.get("low"), meta.get("high")
    if low is not None and (x < low or (meta.get("low_open") and x == low)):
        return False
    return not (high is not None and (x > high or (meta.get("high_open") and x == high)))


def _coerce(tp: Any, value: Any, key: str, field: dataclasses.Field, declared: Any) -> Any:
    """Check ``value`` against the annotation ``tp``; ints are accepted where floats are."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _coerce(inner[0], value, key, field, declared)
    if origin is tuple:
        if isinstance(value, str) or not isinstance(value, Sequence):
            raise _type_error(key, value, field, declared)
        return tuple(_coerce(args[0], v, key, field, declared) for v in value)
    if tp is float and isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    if tp in (int, str, bool) and type(value) is tp:
        return value
    raise _type_error(key, value, field, declared)


def _type_error(key: str, value: Any, field: dataclasses.Field, declared: Any) -> ConfigError:
    return ConfigError(
        f"{key}={typed_text(value)} has the wrong type: expected {allowed_text(field, declared)} "
        f"({field.metadata['help']})"
    )


def _bound(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def typed_text(value: Any) -> str:
    """A setting as typed on the command line: ``[256,256]`` for a sequence, else ``str``; error messages and
    the run's logged params show it so."""
    if isinstance(value, list | tuple):
        return "[" + ",".join(str(v) for v in value) + "]"
    return str(value)


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        inner = [_type_name(a) for a in args if a is not type(None)]
        return " or ".join(inner) + (" or null" if type(None) in args else "")
    if origin is tuple:
        plural = {int: "integers", float: "floats", str: "strings", bool: "booleans"}
        return f"a list of {plural.get(args[0], str(args[0]))}"
    return {int: "an integer", float: "a float", str: "a string", bool: "a boolean (true|false)"}.get(tp, str(tp))
