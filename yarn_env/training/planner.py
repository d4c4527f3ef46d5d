"""A schedule planner as an agent: per episode, the cross-entropy method of
:mod:`yarn_env.policies.planning` over three ``(v_y, v_z, duration)`` phases from Table 3
(``planner``), or its gradient search (``planner_gradient``,
:func:`yarn_env.policies.planning.gradient_search`: the eye margin's gradient through the
implicit step, on the drawn scene).

For the scene an episode is about to play (after ``env.reset``), :meth:`PlannerAgent.plan`
searches a schedule for that drawn scene (:func:`yarn_env.policies.planning.cem`, scored by
:class:`yarn_env.policies.planning.Scorer`: hooked ``10 + 1000 * min_clearance [m]``, else
``-100 * closest approach to the eye centre [m] - 2 * touched``), then ``predict`` plays
it. ``yarn-env plan SCENE`` is the same search on a scene file.
"""
from __future__ import annotations

import numpy as np

from yarn_env.policies.planning import CEMSettings, Scorer, SearchSpace, cem, gradient_search

from yarn_env.policies.schedules import SCHEDULES, ScheduleAgent

__all__ = ["PLANNERS", "PlannerAgent", "PlannerSettings"]

#: the planner agents by name: the search each runs per episode
PLANNERS = {"planner": "cem", "planner_gradient": "gradient"}

#: the planner's settings (the library's; the name ``agents.*`` uses)
PlannerSettings = CEMSettings


class PlannerAgent:
    """Plans a schedule per episode (:meth:`plan`), then plays it with ``predict``.

    ``batch`` > 1: each iteration's candidates play at once in a vector env of that many
    envs (:class:`yarn_env.policies.planning.Scorer`); the plan does not depend on it.
    """

    def __init__(self, settings: PlannerSettings = PlannerSettings(), batch: int = 1,
                 method: str = "cem"):
        if method not in PLANNERS.values():
            raise ValueError(f"method = {method!r}: expected one of {sorted(PLANNERS.values())}")
        self.settings = settings
        self.batch = batch
        self.method = method
        self.agent: ScheduleAgent | None = None
        self.best_score = -np.inf
        self.evaluations = 0

    def reset(self):
        if self.agent is not None:
            self.agent.reset()

    def plan(self, env) -> tuple:
        """Search a schedule for ``env``'s current scene; returns the best phases."""
        base = env.unwrapped
        s = self.settings
        scorer = Scorer(base.scene, batch=self.batch)  # the drawn scene, without randomization
        try:
            space = SearchSpace(SCHEDULES["table3"], base.control_dt, base.v_max, s.max_phase_steps,
                                s.velocity_decimals)
            if self.method == "gradient":
                res = gradient_search(lambda x: scorer.score(space.phases(x)), space, base.scene,
                                      s, scorer.target(s.good_clearance))
            else:
                res = cem(lambda x: scorer.score(space.phases(x)), space.initial(), space.sigma(s),
                          s, scorer.target(s.good_clearance),
                          score_many=lambda xs: scorer.score_many([space.phases(x) for x in xs]))
        finally:
            scorer.close()
        phases = space.phases(res.x)
        self.best_score, self.evaluations = res.score, res.evaluations
        self.agent = ScheduleAgent(phases, base.control_dt, base.v_max)
        return phases

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if self.agent is None:
            raise RuntimeError("PlannerAgent.plan(env) must run before predict")
        return self.agent.predict(observation, state, episode_start, deterministic)
