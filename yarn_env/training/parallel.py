"""Seeded episodes spread over Ray workers (:func:`yarn_env.parallel.parallel_map`).

An episode depends only on its seed: the environment is reset with it and the
agent restarted (a planner plans the drawn scene with its own seeded RNG). So
each worker builds the environment and the agent once (from an
:class:`AgentSpec`, not from live objects) and plays the episodes it is sent;
the per-episode records are the same as a serial run's, bit for bit
(``tests/runtime/test_parallel.py``).

On a cluster, every node needs yarn_env installed (the workers import this module), and the
scene file and a training folder readable at the same path on every node (the paths are made
absolute here).
"""
from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from yarn_env.parallel import parallel_map

from .planner import PlannerSettings


@dataclass(frozen=True)
class AgentSpec:
    """What a worker needs to rebuild an agent and its environment.

    ``agent``: a schedule name, ``"planner"`` or a training folder;
    ``scene``: a scene file (None: the agent's default); ``planner``: the
    planner's settings (None: :class:`~yarn_env.training.planner.PlannerSettings`
    defaults); ``overrides``: ``section.key=value`` scene overrides after the agent's own
    (``--set``).
    """

    agent: str
    scene: str | None = None
    planner: PlannerSettings | None = None
    overrides: tuple = ()

    def absolute(self) -> "AgentSpec":
        """The same spec with the scene file and a training folder made absolute paths."""
        from yarn_env.policies.schedules import SCHEDULES

        def fix(p):
            return str(Path(p).resolve()) if p is not None and Path(p).exists() else p
        from .planner import PLANNERS
        named = self.agent in SCHEDULES or self.agent in PLANNERS
        return AgentSpec(self.agent if named else fix(self.agent), fix(self.scene), self.planner,
                         tuple(self.overrides))


@functools.lru_cache(maxsize=4)
def build(spec: AgentSpec):
    """``(env, agent)`` for ``spec``; built once per worker process."""
    from .episodes import load_agent, make_env
    env = make_env(spec.scene, agent=spec.agent, more_overrides=spec.overrides)
    from .planner import PLANNERS
    if spec.agent in PLANNERS and spec.planner is not None:
        from .planner import PlannerAgent
        agent = PlannerAgent(spec.planner, method=PLANNERS[spec.agent])
    else:
        agent = load_agent(spec.agent, spec.scene, env)
    return env, agent


def episode_job(job: tuple[AgentSpec, int, bool]):
    """Worker task: ``(spec, seed, record)`` -> :func:`yarn_env.training.episodes.run_episode`'s
    ``(row, trajectory)``."""
    from .episodes import run_episode
    spec, seed, record = job
    env, agent = build(spec)
    return run_episode(agent, env, seed, record)


def run_episodes(spec: AgentSpec, seeds: Sequence[int], workers: int = 1,
                 address: str | None = None, record: bool = False,
                 on_result: Callable[[int, object], None] | None = None) -> list:
    """``(row, trajectory)`` of each seed, in the order of ``seeds``.

    ``workers = 1`` and no ``address``: serially in this process (no Ray).
    """
    spec = spec.absolute() if (workers > 1 or address is not None) else spec
    return parallel_map(episode_job, [(spec, int(s), record) for s in seeds], workers, address,
                        on_result)


def evaluate_parallel(spec: AgentSpec, episodes: int, seed: int = 0, workers: int = 1,
                      address: str | None = None, progress: bool = True, name: str | None = None):
    """:func:`yarn_env.training.episodes.evaluate` with the episodes spread over Ray workers.

    Returns an :class:`~yarn_env.training.episodes.EvalResult` whose ``per_episode``
    equals the serial run's for the same seeds (``wall_time_s`` differs).
    """
    from tqdm import tqdm

    from .episodes import check_seeds, scene_name, summarize
    check_seeds(seed, episodes)
    name = spec.agent if name is None else name
    env, _ = build(spec)     # here first: a bad agent or scene fails before any worker starts
    start = time.perf_counter()
    with tqdm(total=episodes, desc=f"evaluate {name} ({workers} workers)", disable=not progress,
              leave=False) as bar:
        out = run_episodes(spec, range(seed, seed + episodes), workers, address,
                           on_result=lambda i, r: bar.update(1))
    rows = [row for row, _ in out]
    return summarize(rows, name, scene_name(env), time.perf_counter() - start)
