"""Residual reinforcement learning on a scripted schedule (Johannink et al. 2019).

Johannink, Bahl, Nair, Luo, Kumar, Loskyll, Aparicio Ojea, Solowjow & Levine
(2019), "Residual Reinforcement Learning for Robot Control", ICRA: the
policy does not command the robot on its own; it learns a correction that is
added to a hand-designed controller, here a named gripper schedule of
:mod:`yarn_env.policies.schedules` (Table 3 by default). At control step ``k`` of an
episode the environment receives ::

    env_action = clip(base(k) + scale * a, -1, 1)

where ``base(k)`` is the schedule's normalized action (``ScheduleAgent.
action_at(k)``: the velocity of the phase in force divided by ``v_max``; zero
after the last phase) and ``a`` in ``[-1, 1]^3`` the policy's action. With
``translate`` (``--residual-translate``) the schedule is first moved to the
episode's drawn eye and yarn start, as the schedule policy's zero action
(:mod:`yarn_env.policies.residual_base`, decided from the reset observation). A zero
policy therefore plays the schedule exactly, and ``scale`` bounds how far the
policy can move the gripper velocity away from it (``scale * v_max`` per
component: 1.5 m/s at ``scale = 0.3``).

:class:`ResidualWrapper` is the one implementation, used for training
(:mod:`yarn_env.training.train`, including its evaluation callback) and for evaluation
(:func:`yarn_env.training.evaluate.make_env` wraps the environment whenever a training
folder's ``config.json`` names a residual), so the two cannot diverge. It
keeps time by counting its own ``step`` calls since the last ``reset``.
"""
from __future__ import annotations


import gymnasium as gym
import numpy as np

from yarn_env.policies.abort_gate import AbortGate, GateWatch
from yarn_env.policies.residual_base import MAX_SCALE, ResidualBase, scale_ok
from yarn_env.policies.schedule_action import ScheduleAction
from yarn_env.policies.schedules import residual_action

from yarn_env.policies.schedules import SCHEDULES, ScheduleAgent, get_agent

__all__ = ["DEFAULT_SCALE", "MAX_SCALE", "ResidualWrapper", "check_residual", "check_translate",
           "find_residual", "scene_action"]

#: the residual scale when none is given
DEFAULT_SCALE = 0.3


def check_residual(schedule: str | None, scale: float | None) -> None:
    """Validate a residual setting; raises ``ValueError`` naming the CLI flag.

    ``schedule`` must be a name of :data:`yarn_env.policies.schedules.SCHEDULES` (or None:
    no residual, and then ``scale`` must be None too); ``scale`` a finite
    number in ``(0, MAX_SCALE]``.
    """
    if schedule is None:
        if scale is not None:
            raise ValueError(f"--residual-scale {scale!r}: needs --residual NAME (one of "
                             f"{sorted(SCHEDULES)}); without it the policy acts on its own")
        return
    if not isinstance(schedule, str) or schedule not in SCHEDULES:
        import difflib
        close = difflib.get_close_matches(str(schedule), SCHEDULES, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"--residual {schedule!r}: expected a schedule name, one of "
                         f"{sorted(SCHEDULES)}{hint}")
    if scale is None:
        return
    if not scale_ok(scale):
        raise ValueError(f"--residual-scale {scale!r}: expected a finite number in (0, {MAX_SCALE:g}] "
                         "(the policy's action is multiplied by it before it is added to the schedule)")


def check_translate(translate: bool, schedule: str | None, observe_hook: bool) -> None:
    """Validate ``--residual-translate``: it moves a residual's schedule to the observed eye, so
    it needs a ``schedule`` (``--residual``) and ``observe_hook``; raises ``ValueError``."""
    if translate and (schedule is None or not observe_hook):
        missing = " and ".join(f for f, ok in (("--residual NAME", schedule is not None),
                                                ("--observe-hook", observe_hook)) if not ok)
        raise ValueError(f"--residual-translate: needs {missing} (the schedule is moved to the "
                         "eye and yarn start the policy observes)")


class ResidualWrapper(gym.Wrapper):
    """The policy's action is a correction to a named schedule.

    Parameters
    ----------
    env : gymnasium.Env
        A piecing environment (``env.unwrapped`` has ``control_dt`` and
        ``v_max``), possibly wrapped.
    schedule : str
        A name of :data:`yarn_env.policies.schedules.SCHEDULES`, e.g. ``"table3"``.
    scale : float
        Residual scale in ``(0, MAX_SCALE]``.
    translate : ScheduleAction or None
        Move the schedule to the drawn scene at each reset
        (:class:`~yarn_env.policies.residual_base.ResidualBase`; ``ScheduleAction.for_env(env,
        schedule)``); None: the schedule as written.
    gate : AbortGate or None
        A go / no-go gate (:mod:`yarn_env.policies.abort_gate`): at its decision step the
        gripper stops for the rest of the episode unless the gate says go.

    The action and observation spaces are the environment's; ``step(a)``
    sends ``clip(base(k) + scale * a, -1, 1)`` and adds ``info["base_action"]``
    and ``info["env_action"]`` (both (3,) float64; with a ``gate``, zeros once it stopped the
    gripper, ``info["gate_stopped"]``). Components of ``a``
    outside ``[-1, 1]`` (``+-inf`` included) are clipped to it first; an
    action of the wrong shape or with a NaN raises ``ValueError``.
    """

    def __init__(self, env: gym.Env, schedule: str = "table3", scale: float = DEFAULT_SCALE,
                 translate: ScheduleAction | None = None, gate: AbortGate | None = None):
        check_residual(schedule, scale)
        super().__init__(env)
        base = env.unwrapped
        self.residual_base = ResidualBase(schedule, float(scale), translate)
        self.base_agent: ScheduleAgent = get_agent(schedule, base.control_dt, base.v_max)
        self.gate = gate
        self.watch: GateWatch | None = None
        self.last_obs = None
        self.steps = 0

    @property
    def schedule(self) -> str:
        """The base schedule's name."""
        return self.residual_base.schedule

    @property
    def scale(self) -> float:
        """The residual scale ``S``."""
        return self.residual_base.scale

    @property
    def translate(self) -> ScheduleAction | None:
        """The action that moves the schedule to each drawn scene, or None."""
        return self.residual_base.translate

    def start(self, observation) -> None:
        """A new episode whose first observation is ``observation`` ``(obs_dim,)``: step 0, and
        the base schedule of that scene (:meth:`~yarn_env.policies.residual_base.ResidualBase.agent`)."""
        self.steps = 0
        self.last_obs = observation
        self.watch = None if self.gate is None else self.gate.watch()
        u = self.env.unwrapped
        self.base_agent = self.residual_base.agent(observation, u.control_dt, u.v_max)

    @property
    def config(self) -> dict:
        """``config.json["residual"]`` of this wrapper."""
        return self.residual_base.to_config()

    def base_action(self, k: int | None = None) -> np.ndarray:
        """The schedule's normalized action (3,) float32 at step ``k`` (default: the next step)."""
        return self.base_agent.action_at(self.steps if k is None else k)

    def residual_to_env(self, action) -> np.ndarray:
        """The environment action (3,) float64 of the residual ``action`` at the next step."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (3,):
            raise ValueError(f"residual action of shape {a.shape}: expected (3,), the correction to "
                             f"schedule {self.schedule!r} in units of {self.scale:g} v_max")
        if np.isnan(a).any():
            raise ValueError(f"residual action {a.tolist()} contains NaN: expected numbers in [-1, 1]")
        return residual_action(self.base_action(), a, self.scale)

    def env_action(self, action) -> np.ndarray:
        """The action (3,) float64 sent at the next step: :meth:`residual_to_env`, passed
        through the gate where there is one (the observation it sees: :attr:`last_obs`)."""
        sent = self.residual_to_env(action)
        if self.watch is not None:
            sent = self.watch.apply(self.steps, self.last_obs, sent)
        return sent

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.start(obs)
        return obs, info

    def step(self, action):
        env_action = self.env_action(action)
        base = self.base_action().astype(np.float64)
        obs, reward, terminated, truncated, info = self.env.step(env_action)
        self.steps += 1
        self.last_obs = obs
        info = dict(info)
        info["base_action"] = base
        info["env_action"] = env_action
        if self.watch is not None:
            info["gate_stopped"] = self.watch.stopped
        return obs, reward, terminated, truncated, info

    def __str__(self) -> str:
        moved = ", translated" if self.translate is not None else ""
        return f"<ResidualWrapper[{self.schedule}, scale={self.scale:g}{moved}]{self.env}>"


def find_residual(env) -> ResidualWrapper | None:
    """The :class:`ResidualWrapper` in ``env``'s wrapper chain, or None."""
    while isinstance(env, gym.Wrapper):
        if isinstance(env, ResidualWrapper):
            return env
        env = env.env
    return None


def scene_action(scene, overrides, env_kwargs: dict, start: str, translate: bool = True,
                 **kw) -> ScheduleAction:
    """:meth:`ScheduleAction.for_env` of the environment of ``scene`` (with the scene
    ``overrides`` and ``env_kwargs``): its observation layout, and its eye and yarn start as
    the references. ``translate`` needs ``env_kwargs["observe_hook"]``; else, and for bad
    ``kw``, a :class:`~yarn_env.errors.SceneError` naming the field."""
    from yarn_env.piecing.env import YarnPiecingEnv
    probe = YarnPiecingEnv(scene, overrides=tuple(overrides), **env_kwargs)
    try:
        return ScheduleAction.for_env(probe, start, translate=translate, **kw)
    finally:
        probe.close()
