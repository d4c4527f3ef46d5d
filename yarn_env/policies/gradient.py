"""A schedule's outcome and its gradient with respect to the phases' velocities.

:func:`schedule_gradient` plays a schedule of constant-velocity phases on a scene's physics
as the piecing environment does (one command a control step), then holds the gripper still for ``hold`` seconds,
and carries the tangents of :class:`~yarn_env.solvers.sensitivity.TangentRun` along every
accepted step: the final state's derivative with respect to the chosen velocity
components, through the implicit step (the implicit function theorem on each step's
equations, contact included).

The outcome differentiated is :func:`~yarn_env.piecing.eye.eye_margin` of the final yarn:
the eye's clear radius less the yarn's radius less the distance of the eye's centre from
the yarn's centre line [m], positive where the yarn lies inside the eye. It is a smooth
margin of the paper's rule's last part (the yarn rests inside the eye); the rule itself
(the gap passed, the support arm never touched) is checked by playing the schedule in the
environment (:func:`yarn_env.policies.planning.plan_gradient`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import UsageError
from ..physics.model import build_model
from ..solvers import make_integrator
from ..solvers.sensitivity import TangentRun
from .schedules import Phase

__all__ = ["ScheduleGradient", "default_dims", "schedule_gradient"]


@dataclass(frozen=True)
class ScheduleGradient:
    """The outcome of one schedule and its gradient.

    Attributes
    ----------
    margin : float [m], :func:`~yarn_env.piecing.eye.eye_margin` of the final yarn
    grad : (P,) [m per m/s], its derivative with respect to ``dims``
    dims : tuple of (phase, component) pairs, the parameters (velocity components)
    q : (n_dof,) the final coordinates; dq : (n_dof, P) their derivatives
    steps : int, the accepted steps carried; wall_s : float [s]
    """

    margin: float
    grad: np.ndarray
    dims: tuple
    q: np.ndarray
    dq: np.ndarray
    steps: int
    wall_s: float


def default_dims(phases: Sequence[Phase]) -> tuple:
    """``v_y`` and ``v_z`` of every phase (the planner's search space keeps ``v_x``)."""
    return tuple((i, c) for i in range(len(phases)) for c in (1, 2))


def _controls(phases, control_dt: float, v_max: float):
    """The velocity [m/s] of each control step and its phase index (the environment
    rounds its action to float32, 1e-7 relative; here the velocities are exact, so that
    the outcome is a smooth function of them)."""
    out = []
    for i, (velocity, duration) in enumerate(phases):
        n = round(float(duration) / control_dt)
        if n < 1 or abs(n * control_dt - float(duration)) > 1e-9 * max(1.0, float(duration)):
            raise UsageError(f"phase {i}: duration {duration!r} s is not a whole number of "
                             f"control steps of {control_dt:g} s")
        v = np.clip(np.asarray(velocity, dtype=float), -v_max, v_max)
        out += [(v, i)] * n
    return out


def schedule_gradient(scene, phases: Sequence[Phase], dims=None, hold: float | None = None,
                      objective=None) -> ScheduleGradient:
    """Play ``phases`` on ``scene``'s physics and differentiate the outcome.

    Parameters
    ----------
    scene : Scene with a ``[hook]`` (unless ``objective`` is given) and ``gripper.ramp = 0``
    phases : sequence of (velocity (3,) [m/s], duration [s]), durations whole control steps
    dims : (phase, component) pairs to differentiate by (default :func:`default_dims`)
    hold : float [s], the gripper at rest after the schedule (default the task's
        ``settle_time`` for ``success = "rested"``, else 0), whole control steps
    objective : callable ``q (n_dof,) -> float`` in place of the eye margin (its gradient
        in ``q`` taken by central differences)
    """
    import time
    t0 = time.perf_counter()
    if scene.gripper.ramp != 0.0:
        raise UsageError(f"gripper.ramp = {scene.gripper.ramp!r}: gradients are taken with "
                         "velocity jumps (ramp = 0)")
    control_dt = scene.env.control_dt
    v_max = scene.gripper.v_max
    dims = default_dims(phases) if dims is None else tuple((int(i), int(c)) for i, c in dims)
    for i, c in dims:
        if not (0 <= i < len(phases) and 0 <= c < 3):
            raise UsageError(f"dims: ({i}, {c}) is not a (phase, component) of "
                             f"{len(phases)} phases")
    if hold is None:
        task = scene.task
        hold = task.settle_time if getattr(task, "success", None) == "rested" else 0.0
    n_hold = round(hold / control_dt)
    controls = _controls(phases, control_dt, v_max) + [(np.zeros(3), -1)] * n_hold
    model = build_model(scene)
    integrator = make_integrator(scene.solver)
    state = model.initial_state()
    integrator.reset()
    integrator.prepare(model, state)
    run = TangentRun(model, integrator, len(dims))
    run.start(state)
    for k, (v, phase) in enumerate(controls):
        model.set_drive_velocity(state, v, 0.0)
        rate = np.zeros((3, len(dims)))
        for p, (i, c) in enumerate(dims):
            if i == phase and abs(v[c]) < v_max:     # a clipped component does not move
                rate[c, p] = 1.0
        run.set_drive_rate(rate)
        integrator.advance(model, state, (k + 1) * control_dt, on_step=run.step)
    q = state.q.copy()
    if objective is None:
        from ..piecing.eye import eye_margin
        from ..piecing.env_settings import load_hook
        hook = load_hook(scene)
        objective = lambda x: eye_margin(hook, model.centreline(x), scene.yarn.diameter / 2)  # noqa: E731
    value = float(objective(q))
    g_q = np.zeros(model.n_dof)
    eps = 1e-7
    x = q.copy()
    for j in range(model.n_dof):      # the objective's gradient in q (it is cheap)
        x[j] = q[j] + eps
        fp = objective(x)
        x[j] = q[j] - eps
        fm = objective(x)
        x[j] = q[j]
        g_q[j] = (fp - fm) / (2 * eps)
    return ScheduleGradient(value, g_q @ run.dq, dims, q, run.dq.copy(), run.steps,
                            time.perf_counter() - t0)
