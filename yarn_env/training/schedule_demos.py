"""Planner demonstrations for a two-decision schedule policy: per drawn scene, the
second action that the cross-entropy method finds.

    python -m agents.schedule_demos --scene SCENE --episodes N [--seed 1000] --out demos.npz
        [--force] [--population P --elites E --iterations I] [--batch B]

Episode ``i`` is reset with seed ``S + i`` in the environment a schedule policy sees
(``observe_hook``). Its first decision is the zero action of
:class:`~yarn_env.policies.schedule_action.ScheduleAction` (Table 3 translated to the drawn
eye and yarn start), played to the end of phase 0, where the yarn is observed. The
planner (:func:`yarn_env.policies.planning.cem`, :class:`yarn_env.policies.planning.Scorer` on the drawn
scene) then searches the second action's ``(v_y, v_z, steps)`` of phases 1 .. n - 1 in
the action's own units, clipped to [-1, 1], so that every demonstrated schedule is one
the policy can decide (``v_x`` stays the start's). The ``.npz`` file (``N`` episodes,
``obs_dim`` observation values, ``A = ScheduleAction.dim``)::

    seeds          (N,) int64              reset seed of each episode
    obs_first      (N, obs_dim) float32    the observation at reset (first decision)
    obs_second     (N, obs_dim) float32    the observation at the end of phase 0 (second)
    action_second  (N, A) float32          the planner's second action (zeros in [:4])
    success        (N,) bool               the planned schedule hooks the yarn
    contact        (N,) bool               it touches the hook
    clearance_m    (N,) float64            its least clearance to the hook [m]
    base_success   (N,) bool               the zero second action (Table 3 translated) hooks
    base_contact   (N,) bool               ... touches
    evaluations    (N,) int64              schedules simulated by the search
    schedule       () str                  the ScheduleAction as JSON (its ``to_dict``)
    cand_x         (N, C, 3 (n - 1)) f32   every point the search simulated, in action units
                                           (clipped; NaN rows past ``evaluations``)
    cand_score     (N, C) float64          its score (>= 10: hooked; NaN past the end)

An episode that ends in phase 0 (a touch, or hooked) has no second decision: its
``obs_second`` is its last observation, ``action_second`` zeros, ``evaluations`` 0.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from .demos import collect_and_save, demos_out

DEMO_KEYS = ("seeds", "obs_first", "obs_second", "action_second", "success", "contact",
             "clearance_m", "base_success", "base_contact", "evaluations", "schedule")

#: the search's every candidate (files written before they were recorded lack them)
CANDIDATE_KEYS = ("cand_x", "cand_score")

#: the search's initial spread in action units: 0.3 m/s of velocity, 1.5 control steps
SIGMA_ACTION = (0.6, 0.6, 0.75)


def second_action(decider, x: np.ndarray) -> np.ndarray:
    """The action ``(dim,)`` whose phases 1 .. n - 1 have the ``(v_y, v_z, steps)`` units
    ``x`` ``(3 (n - 1),)`` (clipped to [-1, 1]; ``v_x`` and ``[:4]`` zero)."""
    a = np.zeros((decider.dim // 4, 4))
    a[1:, 1:] = np.clip(np.asarray(x, dtype=float).reshape(-1, 3), -1.0, 1.0)
    return a.ravel()


def demo_episode(env, decider, seed: int, settings, batch: int = 1) -> dict:
    """One demonstration (a row of the module docstring's arrays) in ``env`` (a
    ``YarnPiecingEnv`` with ``observe_hook``)."""
    from yarn_env.policies.planning import Scorer, cem
    from yarn_env.policies.schedules import ScheduleAgent

    base = env.unwrapped
    dt, vmax = base.control_dt, base.v_max
    obs0, _ = env.reset(seed=seed)
    first = decider.phases(np.zeros(decider.dim), obs0, dt, vmax)
    k = decider.decision_step(first, dt)
    agent = ScheduleAgent(first, dt, vmax)
    obs, info, done = obs0, {}, False
    for step in range(k):
        obs, _, terminated, truncated, info = env.step(agent.action_at(step))
        if terminated or truncated:
            done = True
            break
    row = {"seed": seed, "obs_first": obs0, "obs_second": obs, "action_second": np.zeros(decider.dim)}
    if done:
        hooked, touched = bool(info.get("is_success")), info.get("contact") is not None
        clear = min((info.get("min_clearance") or {}).values(), default=0.0)
        return {**row, "success": hooked, "contact": touched, "clearance_m": clear,
                "base_success": hooked, "base_contact": touched, "evaluations": 0}
    scorer = Scorer(base.scene, batch=batch)
    seen_x, seen_score = [], []

    def score_many(xs):
        scores = scorer.score_many([schedule(x) for x in xs])
        seen_x.extend(np.clip(x, -1.0, 1.0) for x in xs)
        seen_score.extend(scores)
        return scores
    try:
        def schedule(x):
            return decider.revise(first, second_action(decider, x), obs0, dt, vmax)
        x0 = np.zeros(3 * (decider.dim // 4 - 1))
        sigma = np.tile(SIGMA_ACTION, decider.dim // 4 - 1)
        res = cem(lambda x: float(score_many([x])[0]), x0, sigma, settings,
                  scorer.target(settings.good_clearance), score_many=score_many)
        best, start = scorer.outcomes(schedule(res.x))[0], scorer.outcomes(schedule(x0))[0]
    finally:
        scorer.close()
    return {**row, "action_second": second_action(decider, res.x), "success": best.success,
            "contact": best.contact is not None, "clearance_m": best.clearance,
            "base_success": start.success, "base_contact": start.contact is not None,
            "evaluations": res.evaluations, "cand_x": np.array(seen_x), "cand_score": np.array(seen_score)}


def collect(scene, episodes: int, seed: int, settings, batch: int = 1, progress: bool = True,
            env_kwargs: dict | None = None) -> dict[str, np.ndarray]:
    """``episodes`` demonstrations from seed ``seed`` on; the arrays of the module docstring."""
    from tqdm import tqdm

    from yarn_env.piecing.env import YarnPiecingEnv
    from yarn_env.policies.schedule_action import ScheduleAction

    env = YarnPiecingEnv(scene, **{"observe_hook": True, **(env_kwargs or {})})
    decider = ScheduleAction.for_env(env, "table3", translate=True, decisions=2)
    rows = []
    try:
        bar = tqdm(range(seed, seed + episodes), desc="demos", unit="episode", disable=not progress)
        for s in bar:
            rows.append(demo_episode(env, decider, s, settings, batch))
            bar.set_postfix(hooked=sum(r["success"] for r in rows))
    finally:
        env.close()
    out = {"seeds": np.array([r["seed"] for r in rows], dtype=np.int64)}
    for key, dtype in (("obs_first", np.float32), ("obs_second", np.float32),
                       ("action_second", np.float32), ("success", bool), ("contact", bool),
                       ("clearance_m", np.float64), ("base_success", bool), ("base_contact", bool),
                       ("evaluations", np.int64)):
        out[key] = np.array([r[key] for r in rows], dtype=dtype)
    out["schedule"] = np.array(json.dumps(decider.to_dict()))
    c = 1 + settings.iterations * settings.population
    out["cand_x"] = np.full((len(rows), c, 3 * (decider.dim // 4 - 1)), np.nan, dtype=np.float32)
    out["cand_score"] = np.full((len(rows), c), np.nan)
    for i, r in enumerate(rows):
        m = len(r.get("cand_score", ()))
        if m:
            out["cand_x"][i, :m], out["cand_score"][i, :m] = r["cand_x"], r["cand_score"]
    return out


def load_demos(*paths) -> dict[str, np.ndarray]:
    """The demonstrations of one or more ``.npz`` files (concatenated; the same schedule)."""
    parts = []
    for p in paths:
        with np.load(p, allow_pickle=False) as data:
            missing = sorted(set(DEMO_KEYS) - set(data.files))
            if missing:
                raise ValueError(f"{p}: not a schedule demonstration file (no {missing})")
            parts.append({k: data[k] for k in DEMO_KEYS + CANDIDATE_KEYS if k in data.files})
    from yarn_env.policies.schedule_action import ScheduleAction

    def recorded(d):   # the decision setup, whatever fields the writer's version had
        cfg = ScheduleAction.from_dict(json.loads(str(d["schedule"]))).to_dict()
        return json.dumps({k: v for k, v in cfg.items() if k != "miss_below"}, sort_keys=True)
    if len({recorded(d) for d in parts}) != 1:
        raise ValueError(f"{list(map(str, paths))}: demonstrations of different schedule actions")
    out = {k: np.concatenate([d[k] for d in parts]) for k in DEMO_KEYS if k != "schedule"}
    if all(k in d for d in parts for k in CANDIDATE_KEYS) and len({d["cand_x"].shape[1:] for d in parts}) == 1:
        out.update({k: np.concatenate([d[k] for d in parts]) for k in CANDIDATE_KEYS})
    out["schedule"] = parts[0]["schedule"]
    return out


def main(argv=None) -> int:
    from yarn_env.policies.planning import CEMSettings
    d = CEMSettings()
    ap = argparse.ArgumentParser(prog="python -m agents.schedule_demos",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="piecing_random", help="scene file or bundled name")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1000, help="seed of the first episode (default 1000: "
                    "off the evaluation seeds 0-99)")
    ap.add_argument("--out", required=True, help="the .npz file to write (refused if it exists)")
    ap.add_argument("--force", action="store_true", help="overwrite --out")
    ap.add_argument("--population", type=int, default=d.population)
    ap.add_argument("--elites", type=int, default=d.elites)
    ap.add_argument("--iterations", type=int, default=d.iterations)
    ap.add_argument("--batch", type=int, default=1, help="candidates played at once (vector env)")
    args = ap.parse_args(argv)
    out = demos_out(ap, args.out, args.force)
    return collect_and_save(
        "schedule_demos", out,
        lambda: collect(args.scene, args.episodes, args.seed,
                        CEMSettings(population=args.population, elites=args.elites,
                                    iterations=args.iterations), args.batch),
        lambda demos: f"{args.episodes} episodes, {demos['success'].mean():.0%} hooked by the "
                      f"plan, {demos['base_success'].mean():.0%} by Table 3 translated")


if __name__ == "__main__":
    sys.exit(main())
