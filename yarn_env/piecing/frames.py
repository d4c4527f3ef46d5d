"""Yarn centre-line samples at every physics sub-step of a commanded gripper motion.

The motions the contact check sees in the environment, without the environment:
the scene's model and integrator, one gripper velocity per control step (as
:class:`~yarn_env.piecing.env.YarnPiecingEnv` sets it), and the samples of
:class:`~yarn_env.piecing.task.CentrelineSampler` after every sub-step. Used to
test :meth:`~yarn_env.piecing.contact.ContactChecker.check_frames` on recorded
motions and by ``benchmarks/contact_cost.py``.
"""
from __future__ import annotations

import numpy as np

from ..physics.model import build_model
from ..runtime.simulate import run_commands
from ..solvers import make_integrator
from .task import CentrelineSampler

__all__ = ["substep_frames"]


def substep_frames(scene, velocities, control_dt: float = 0.01,
                   per_element: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Samples of the yarn at the start and after every sub-step of a commanded motion.

    Parameters
    ----------
    scene : yarn_env.scene.Scene
        Its model, solver and ``gripper.ramp`` are used.
    velocities : (c, 3) float
        Gripper velocity of each control step [m/s].
    control_dt : float
        Control step [s], > 0.
    per_element : int
        Samples per element.

    Returns
    -------
    frames : (K + 1, n_samples, 3) float
        Samples [m] at t = 0 and after each of the K sub-steps.
    times : (K + 1,) float
        Their times [s].
    """
    v = np.asarray(velocities, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or not np.isfinite(v).all():
        raise ValueError(f"velocities: got an array of shape {v.shape}; expected finite (c, 3) [m/s]")
    if not control_dt > 0.0:
        raise ValueError(f"control_dt: got {control_dt!r}; expected a number > 0 [s]")
    model = build_model(scene)
    integrator = make_integrator(scene.solver)
    state = model.initial_state()
    integrator.prepare(model, state)
    sampler = CentrelineSampler(model, per_element)
    frames, times = [sampler(state.q)], [state.t]

    def record(s) -> None:
        frames.append(sampler(s.q))
        times.append(s.t)

    commands = [(k * control_dt, vel, scene.gripper.ramp) for k, vel in enumerate(v)]
    run_commands(model, integrator, state, commands, len(v) * control_dt, record)
    return np.array(frames), np.array(times)
