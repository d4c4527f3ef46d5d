"""Integrator interface and the blow-up check shared by all integrators."""
from __future__ import annotations

from typing import Callable

import numpy as np

from ..physics import kernels
from ..errors import BlowUpError

#: the largest speed [m/s] any yarn point may reach before the run counts as blown up
MAX_SPEED = 1.0e4


class Integrator:
    """Advances a model's state in time.

    Attributes
    ----------
    name : str
    order : int
        Declared order of accuracy (tested against the measured order).
    steps : int
        Accepted steps so far (a counter the caller may reset).
    reports_every_step : bool
        Whether ``on_step`` is called after every accepted step.
    """

    name = "integrator"
    order = 0
    #: whether ``on_step`` sees every accepted step (RK45: only the end of an advance)
    reports_every_step = True

    def __init__(self):
        self.steps = 0
        self.rejected = 0

    def advance(self, model, state, t_target: float,
                on_step: Callable | None = None) -> None:
        """Advance ``state`` in place to ``t_target`` [s]; call ``on_step(state)``
        after each accepted step."""
        raise NotImplementedError

    def prepare(self, model, state) -> None:
        """Initialize integrator history (e.g. accelerations) from ``state``.

        Call it before the first gripper velocity is applied, so that the
        history describes the state the yarn is actually in."""

    def check_horizon(self, model, state, t_end: float) -> None:
        """Refuse (a :class:`~yarn_env.errors.SimulationError`) a run from ``state`` to
        ``t_end`` [s] that this integrator cannot finish in reasonable time; the
        implicit integrators accept any."""

    def reset(self) -> None:
        """Forget cached factorizations and counters (a new run)."""
        self.steps = 0
        self.rejected = 0


def check_finite(model, state, step: int) -> None:
    """Raise :class:`BlowUpError` if the state is non-finite or unphysically fast or far."""
    q, v = state.q, state.v
    finite, vmax, gmax = kernels.state_extremes(q, v, model.node_dof)
    if finite and vmax <= MAX_SPEED and gmax <= 1.0e3:
        return
    if not np.all(np.isfinite(q)):
        raise BlowUpError("coordinates", float("nan"), state.t, step, q, v)
    if not np.all(np.isfinite(v)):
        raise BlowUpError("velocity", float("nan"), state.t, step, q, v)
    if vmax > MAX_SPEED:
        raise BlowUpError("node speed [m/s]", vmax, state.t, step, q, v)
    if gmax > 1.0e3:
        raise BlowUpError("position gradient (stretch) [-]", gmax, state.t, step, q, v)
