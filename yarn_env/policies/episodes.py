"""Playing gripper schedules as episodes: one in an env, or many at once in a vector env.

An episode plays a schedule (phases ``(velocity (3,) [m/s], duration [s])``, a
:class:`~yarn_env.policies.schedules.ScheduleAgent`) from ``reset(seed=seed)`` until the
env terminates or truncates it, and gives an :class:`Outcome`. :func:`play` runs one in
a single env; :func:`play_batch` runs a list of them in a
:class:`~yarn_env.piecing.vector_env.YarnPiecingVectorEnv`, one vector step advancing
every env that has an episode, each env taking the next episode of the list when its
own ends. Each episode starts from its own seeded reset and is played by the same
env code, so both give the same outcomes, bit for bit (``tests/policies/test_plan.py``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

from .schedules import Phase, ScheduleAgent

__all__ = ["Outcome", "play", "play_batch"]


@dataclass(frozen=True)
class Outcome:
    """One episode of a schedule: the draw's ``seed`` (None: the scene as given),
    ``success``, the touched part (``contact``, None), the least clearance per part over
    the episode ``min_clearance`` [m], and the ``closest`` approach of the yarn to the
    eye centre [m]. ``may_touch``: the parts the task lets the yarn touch (the eye's wire
    under the ``"rested"`` rule, where the yarn slides into the eye on it)."""

    seed: int | None
    success: bool
    contact: str | None
    min_clearance: Mapping[str, float]
    closest: float
    may_touch: tuple[str, ...] = ()

    @property
    def clearance(self) -> float:
        """The least clearance [m] to a part the yarn must not touch (0 without one)."""
        return min((c for part, c in self.min_clearance.items() if part not in self.may_touch),
                   default=0.0)

    @property
    def score(self) -> float:
        """The one-scene score (:mod:`yarn_env.policies.planning`): hooked ``10 + 1000 * clearance``,
        else ``-100 * closest - 2 * touched``."""
        if self.success:
            return 10.0 + 1000.0 * self.clearance
        return -100.0 * self.closest - 2.0 * (self.contact is not None)

    def as_dict(self) -> dict:
        return {"seed": self.seed, "success": self.success, "contact": self.contact,
                "min_clearance_m": {k: float(v) for k, v in self.min_clearance.items()}}


class _Episode:
    """The schedule's agent and the running closest approach of one episode."""

    def __init__(self, phases: Sequence[Phase], seed: int | None, control_dt: float, v_max: float,
                 may_touch: tuple[str, ...] = ()):
        self.agent = ScheduleAgent(phases, control_dt, v_max)
        self.seed = seed
        self.closest = math.inf
        self.may_touch = may_touch

    def observe(self, info: dict) -> None:
        """Track the closest approach; a step whose physics failed has no eye distance
        (``info["eye_distance"]`` None)."""
        d = info.get("eye_distance")
        if d is not None:
            self.closest = min(self.closest, float(d))

    def outcome(self, info: dict) -> Outcome:
        """The outcome, ``info`` the last step's."""
        contact = info.get("contact")
        return Outcome(self.seed, bool(info.get("is_success")),
                       None if contact is None else contact["part"],
                       {k: float(v) for k, v in (info.get("min_clearance") or {}).items()}, self.closest,
                       self.may_touch)


def may_touch(env) -> tuple[str, ...]:
    """The hook parts the task of ``env`` (a piecing env) lets the yarn touch: the eye's wire
    under ``"rested"``."""
    task = getattr(env, "task", None)
    return ("eye",) if getattr(task, "success_rule", None) == "rested" else ()


def play(env, phases: Sequence[Phase], seed: int | None = None) -> Outcome:
    """One episode of ``phases`` in ``env`` from ``env.reset(seed=seed)``."""
    base = env.unwrapped
    episode = _Episode(phases, seed, base.control_dt, base.v_max, may_touch(base))
    obs, info = env.reset(seed=seed)
    done = False
    while not done:
        action, _ = episode.agent.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        episode.observe(info)
        done = terminated or truncated
    return episode.outcome(info)


def play_batch(venv, jobs: Sequence[tuple[Sequence[Phase], int | None]]) -> list[Outcome]:
    """The outcomes of the episodes ``jobs`` (``(phases, seed)`` each, in that order)
    played in the vector env ``venv`` (:class:`~yarn_env.piecing.vector_env.YarnPiecingVectorEnv`,
    built with ``max_episode_steps=None``: the env's own time limit ends an episode, as
    for :func:`play` in a single env), up to ``venv.num_envs`` at a time."""
    first = venv.envs[0]
    queue = list(enumerate(jobs))[::-1]
    results: list = [None] * len(jobs)
    running: dict[int, tuple[int, _Episode]] = {}   # env index -> (job index, episode)
    obs = {}

    def start(i: int) -> None:
        j, (phases, seed) = queue.pop()
        running[i] = (j, _Episode(phases, seed, first.control_dt, first.v_max, may_touch(first)))
        o, _ = venv.reset_each([i], [seed])
        obs[i] = o[0]

    for i in range(min(venv.num_envs, len(jobs))):
        start(i)
    while running:
        indices = sorted(running)
        actions = [running[i][1].agent.predict(obs[i])[0] for i in indices]
        o, _, terminated, truncated, infos = venv.step_each(indices, actions)
        for k, i in enumerate(indices):
            j, episode = running[i]
            obs[i] = o[k]
            episode.observe(infos[k])
            if terminated[k] or truncated[k]:
                results[j] = episode.outcome(infos[k])
                del running[i]
                if queue:
                    start(i)
    return results
