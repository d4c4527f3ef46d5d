"""A schedule planner: the cross-entropy method over few-phase velocity schedules.

For the scene an episode is about to play (after ``env.reset``), the planner
searches three constant-velocity phases ``(v_y, v_z, duration)`` of the gripper
(``v_x = 0``), scoring each candidate by simulating it in a copy of the
environment, and keeps the schedule that hooks the yarn with the largest
clearance. The search starts from the paper's Table 3.

Score of a candidate (higher is better)::

    hooked:      10 + 1000 * min_clearance [m]
    not hooked:  -100 * (closest approach of the yarn to the eye centre [m]) - 2 * touched
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .schedules import SCHEDULES, ScheduleAgent


@dataclass(frozen=True)
class PlannerSettings:
    """CEM settings: ``population`` candidates per iteration, ``elites`` kept,
    ``iterations``, initial spreads ``sigma_v`` [m/s] and ``sigma_steps``
    [control steps], ``seed`` of the planner's own RNG."""

    population: int = 12
    elites: int = 3
    iterations: int = 5
    sigma_v: float = 1.0
    sigma_steps: float = 1.5
    seed: int = 0
    good_clearance: float = 1e-3


def schedule_params(name: str = "table3", control_dt: float = 0.01) -> np.ndarray:
    """Flat parameters ``[vy, vz, steps] * 3`` of a named schedule."""
    out = []
    for vel, dur in SCHEDULES[name]:
        out += [vel[1], vel[2], dur / control_dt]
    return np.array(out, dtype=float)


def params_to_phases(p: np.ndarray, control_dt: float, v_max: float):
    phases = []
    for i in range(3):
        vy, vz, n = p[3 * i: 3 * i + 3]
        vy, vz = float(np.clip(vy, -v_max, v_max)), float(np.clip(vz, -v_max, v_max))
        n = int(np.clip(round(n), 1, 30))
        phases.append(((0.0, vy, vz), n * control_dt))
    return tuple(phases)


def score_schedule(env, phases) -> tuple[float, dict]:
    """Simulate ``phases`` in ``env`` (reset without a seed: the env's scene as is)."""
    base = env.unwrapped
    agent = ScheduleAgent(phases, base.control_dt, base.v_max)
    obs, info = env.reset()
    done = False
    closest = np.inf
    while not done:
        action, _ = agent.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        closest = min(closest, float(info.get("eye_distance", np.inf)))
        done = terminated or truncated
    clear = min((info.get("min_clearance") or {"none": 0.0}).values())
    if info.get("is_success"):
        return 10.0 + 1000.0 * clear, info
    return -100.0 * closest - 2.0 * (info.get("contact") is not None), info


class PlannerAgent:
    """Plans a schedule per episode (:meth:`plan`), then plays it with ``predict``."""

    def __init__(self, settings: PlannerSettings = PlannerSettings()):
        self.settings = settings
        self.agent: ScheduleAgent | None = None
        self.best_score = -np.inf
        self.evaluations = 0

    def reset(self):
        if self.agent is not None:
            self.agent.reset()

    def plan(self, env) -> tuple:
        """Search a schedule for ``env``'s current scene; returns the best phases."""
        from yarn_env.piecing.env import YarnPiecingEnv
        base = env.unwrapped
        sim = YarnPiecingEnv(scene=base.scene)         # the drawn scene, without randomization
        s = self.settings
        rng = np.random.default_rng(s.seed)
        mean = schedule_params("table3", base.control_dt)
        sigma = np.tile([s.sigma_v, s.sigma_v, s.sigma_steps], 3)
        best_p, best = mean.copy(), score_schedule(sim, params_to_phases(mean, base.control_dt, base.v_max))[0]
        self.evaluations = 1
        for it in range(s.iterations):
            if best >= 10.0 + 1000.0 * s.good_clearance:
                break
            cand = mean + sigma * rng.standard_normal((s.population, mean.size))
            scores = np.array([score_schedule(sim, params_to_phases(c, base.control_dt, base.v_max))[0]
                               for c in cand])
            self.evaluations += s.population
            order = np.argsort(scores)[::-1]
            if scores[order[0]] > best:
                best, best_p = scores[order[0]], cand[order[0]].copy()
            elite = cand[order[: s.elites]]
            mean = elite.mean(axis=0)
            sigma = np.maximum(elite.std(axis=0), 0.1 * np.tile([s.sigma_v, s.sigma_v, s.sigma_steps], 3))
        phases = params_to_phases(best_p, base.control_dt, base.v_max)
        self.best_score = best
        self.agent = ScheduleAgent(phases, base.control_dt, base.v_max)
        sim.close()
        return phases

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if self.agent is None:
            raise RuntimeError("PlannerAgent.plan(env) must run before predict")
        return self.agent.predict(observation, state, episode_start, deterministic)
