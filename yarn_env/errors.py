"""Typed errors of yarn_env.

Every error a user can cause or meet derives from :class:`YarnEnvError`, so the
command line turns them into a one-line message and a non-zero exit code
instead of a traceback.
"""
from __future__ import annotations

import difflib
from typing import Any, Iterable

import numpy as np


class YarnEnvError(Exception):
    """Base class of all errors raised on purpose by yarn_env."""


class SceneError(YarnEnvError, ValueError):
    """A scene value is missing, of the wrong type, or out of range.

    Attributes
    ----------
    field : str
        Dotted name of the offending entry, e.g. ``"yarn.diameter"``.
    value : Any
        The value that was given.
    allowed : str
        What would have been accepted.
    """

    def __init__(self, field: str, value: Any, allowed: str, hint: str = ""):
        self.field = field
        self.value = value
        self.allowed = allowed
        msg = f"{field} = {value!r}: expected {allowed}"
        if hint:
            msg += f" ({hint})"
        super().__init__(msg)


class UsageError(YarnEnvError, ValueError):
    """An argument out of range (a worker count, a flag that does not apply)."""


def unknown_key_error(section: str, key: str, allowed: Iterable[str]) -> SceneError:
    """A :class:`SceneError` for a key that is not part of the schema."""
    allowed = sorted(allowed)
    close = difflib.get_close_matches(key, allowed, n=1)
    hint = f"did you mean {close[0]!r}?" if close else ""
    field = f"{section}.{key}" if section else key
    return SceneError(field, "<unknown key>", "one of " + ", ".join(allowed), hint)


class SimulationError(YarnEnvError, RuntimeError):
    """The time integration could not continue.

    Attributes
    ----------
    t : float
        Simulation time [s] of the last accepted state.
    step : int
        Number of accepted steps before the failure.
    q, v : ndarray or None
        The last accepted state (generalized coordinates and velocities).
    """

    def __init__(self, message: str, t: float, step: int, q=None, v=None, where: str | None = None):
        self.t = float(t)
        self.step = int(step)
        self.q = None if q is None else np.array(q, copy=True)
        self.v = None if v is None else np.array(v, copy=True)
        where = f"t = {self.t:.6g} s, step {self.step}" if where is None else where
        super().__init__(f"{message} ({where})")


class ConvergenceError(SimulationError):
    """Newton's method did not converge even at the smallest allowed step.

    ``where`` replaces the message's ``t = ..., step ...`` (a static solve has no time)."""

    def __init__(self, message: str, t: float, step: int, residual: float, q=None, v=None,
                 where: str | None = None):
        self.residual = float(residual)
        super().__init__(f"{message}; last correction norm {residual:.3e}", t, step, q, v, where)


class BlowUpError(SimulationError):
    """The state became non-finite or unphysically large.

    Attributes
    ----------
    quantity : str
        Which quantity failed the check (e.g. ``"velocity"``).
    value : float
        Its largest magnitude (``nan`` or ``inf`` for a non-finite value).
    """

    def __init__(self, quantity: str, value: float, t: float, step: int, q=None, v=None):
        self.quantity = quantity
        self.value = float(value)
        super().__init__(f"numerical blow-up: {quantity} reached {value:.3e}", t, step, q, v)


class ValidityError(SimulationError):
    """The state left the range where the yarn model means anything (e.g. a strain
    far beyond any yarn's breaking strain); see :mod:`yarn_env.runtime.validity`.

    Attributes
    ----------
    quantity : str
        The bound that failed (e.g. ``"axial strain at node 8"``).
    value, limit : float
        Its value and the bound.
    """

    def __init__(self, quantity: str, value: float, limit: float, t: float, step: int, q=None, v=None):
        self.quantity = quantity
        self.value = float(value)
        self.limit = float(limit)
        super().__init__(f"outside the yarn model's validity: {quantity} reached {value:.3g} "
                         f"(limit {limit:g})", t, step, q, v)


class MissingDependencyError(YarnEnvError, ImportError):
    """An optional package that a feature needs is not installed; the message names
    the extra of yarn_env that installs it (``pip install 'yarn_env[viz]'``)."""
