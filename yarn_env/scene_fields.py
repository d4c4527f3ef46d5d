"""Typed readers of scene tables: each returns a checked value or raises
:class:`~yarn_env.errors.SceneError` naming ``section.key``, the value and what is
allowed (:mod:`yarn_env.scene` builds its dataclasses with them)."""
from __future__ import annotations

import math
from typing import Any, Mapping

from .errors import SceneError, unknown_key_error


def _check_keys(section: str, table: Mapping[str, Any], allowed) -> None:
    if not isinstance(table, Mapping):
        raise SceneError(section, table, "a table (e.g. [" + section + "])")
    for key in table:
        if key not in allowed:
            raise unknown_key_error(section, str(key), allowed)


def _float(section, table, key, default=None, lo=None, hi=None, lo_open=False,
           hi_open=False, unit="", hint_big="", hint_scale=None) -> float:
    """A number from ``table[key]`` in the given range. ``hint_big`` is added to the
    message of a value above ``hi``; with ``hint_scale`` only when ``value *
    hint_scale`` is within the range (a value the hint's unit mix-up explains)."""
    name = f"{section}.{key}"
    if key not in table:
        if default is None:
            raise SceneError(name, "<missing>", f"a number{' [' + unit + ']' if unit else ''}")
        return float(default)
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(name, value, f"a number{' [' + unit + ']' if unit else ''}")
    rng = _range_text(lo, hi, lo_open, hi_open, unit)
    number = _finite_float(value)
    if number is None:
        raise SceneError(name, value, "a finite number, " + rng)
    value = number
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise SceneError(name, value, rng)
    if hi is not None and (value > hi or (hi_open and value == hi)):
        explained = hint_scale is None or value * hint_scale <= hi
        raise SceneError(name, value, rng, hint_big if explained else "")
    return value


def _finite_float(x) -> float | None:
    """``float(x)`` if it is finite, else ``None`` (NaN, inf, or an int beyond float range)."""
    try:
        value = float(x)
    except OverflowError:
        return None
    return value if math.isfinite(value) else None


def _range_text(lo, hi, lo_open, hi_open, unit) -> str:
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f"a value in {left}{lo_s}, {hi_s}{right}" + (f" {unit}" if unit else "")


def _int(section, table, key, default=None, lo=None, hi=None) -> int:
    name = f"{section}.{key}"
    if key not in table:
        if default is None:
            raise SceneError(name, "<missing>", "an integer")
        return int(default)
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise SceneError(name, value, f"an integer in [{lo}, {hi}]")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise SceneError(name, value, f"an integer in [{lo}, {hi}]")
    return int(value)


def _bool(section, table, key, default) -> bool:
    if key not in table:
        return bool(default)
    value = table[key]
    if not isinstance(value, bool):
        raise SceneError(f"{section}.{key}", value, "true or false")
    return value


def _choice(section, table, key, choices, default=None) -> str:
    name = f"{section}.{key}"
    if key not in table:
        if default is None:
            raise SceneError(name, "<missing>", "one of " + ", ".join(repr(c) for c in choices))
        return default
    value = table[key]
    if value not in choices:
        import difflib
        close = difflib.get_close_matches(str(value), choices, n=1)
        raise SceneError(name, value, "one of " + ", ".join(repr(c) for c in choices),
                         f"did you mean {close[0]!r}?" if close else "")
    return value


def _vec3(section, table, key, default=None, unit="", bound=None) -> tuple[float, float, float]:
    name = f"{section}.{key}"
    if key not in table:
        if default is None:
            raise SceneError(name, "<missing>", f"a list of 3 numbers{' [' + unit + ']' if unit else ''}")
        return tuple(float(x) for x in default)
    value = table[key]
    ok = (isinstance(value, (list, tuple)) and len(value) == 3
          and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value))
    if not ok or not all(_finite_float(x) is not None for x in value):
        raise SceneError(name, value, f"a list of 3 finite numbers{' [' + unit + ']' if unit else ''}")
    vec = tuple(float(x) for x in value)
    if bound is not None and max(abs(x) for x in vec) > bound:
        raise SceneError(name, value, f"components of magnitude <= {bound:g} {unit}".rstrip())
    return vec


def _unit(section, vec, key) -> tuple[float, float, float]:
    n = math.sqrt(sum(x * x for x in vec))
    if n < 1e-12:
        raise SceneError(f"{section}.{key}", list(vec), "a non-zero vector")
    return tuple(x / n for x in vec)


# ----------------------------------------------------------------------------
# sections
# ----------------------------------------------------------------------------
