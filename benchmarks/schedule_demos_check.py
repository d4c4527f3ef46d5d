"""The planner's second-decision demonstrations, checked: replayed (at the env's step or a
finer one) and how predictable their actions are from the observation.

Usage::

    python benchmarks/schedule_demos_check.py DEMOS.npz [DEMOS.npz ...] [--replay N]
        [--set SECTION.KEY=VALUE ...] [--folds 5] [--ridge 10]

``--replay N`` plays the first ``N`` demonstrated schedules (Table 3 translated for phase 0,
then the planner's second action: :meth:`ScheduleAction.revise`) from their seeded resets,
with the ``--set`` overrides (e.g. ``solver.dt=5e-4``), and prints the hooked and touched
fractions against those recorded. Then a ``--folds``-fold ridge regression (penalty
``--ridge`` on standardized observations) of the hooked demonstrations' second actions
``(v_y, v_z, steps)`` of phases 1-2 on their observation at the end of phase 0 prints the
held-out R^2 of each entry (0: no better than the mean action). The rows of
docs/agents.md's "A second decision".
"""
import argparse

import numpy as np


def replay(demos: dict, n: int, overrides=()) -> dict:
    """The first ``n`` demonstrations replayed: fractions hooked / touched, mean clearance of
    the hooked [m]."""
    from yarn_env.policies.episodes import play
    from yarn_env.piecing.env import YarnPiecingEnv
    from yarn_env.policies.schedule_action import ScheduleAction

    env = YarnPiecingEnv("piecing_random", observe_hook=True, overrides=tuple(overrides))
    dec = ScheduleAction.for_env(env, decisions=2)
    out = []
    for i in range(n):
        seed = int(demos["seeds"][i])
        obs0, _ = env.reset(seed=seed)
        first = dec.phases(np.zeros(dec.dim), obs0, env.control_dt, env.v_max)
        out.append(play(env, dec.revise(first, demos["action_second"][i], obs0, env.control_dt,
                                        env.v_max), seed=seed))
    env.close()
    hooked = [o.clearance for o in out if o.success]
    return {"hooked": np.mean([o.success for o in out]), "touched": np.mean([o.contact is not None for o in out]),
            "clearance_m": float(np.mean(hooked)) if hooked else float("nan")}


def ridge_r2(demos: dict, folds: int, penalty: float) -> np.ndarray:
    """Held-out R^2 ``(6,)`` of the hooked second actions' ``(v_y, v_z, steps)`` of phases 1-2."""
    ok = demos["success"] & (demos["evaluations"] > 0)
    x = demos["obs_second"][ok].astype(float)
    x = (x - x.mean(0)) / (x.std(0) + 1e-12)
    x = np.c_[x, np.ones(len(x))]
    y = demos["action_second"][ok][:, [5, 6, 7, 9, 10, 11]].astype(float)
    fold = np.arange(len(x)) % folds
    err = np.zeros_like(y)
    for f in range(folds):
        tr = fold != f
        w = np.linalg.solve(x[tr].T @ x[tr] + penalty * np.eye(x.shape[1]), x[tr].T @ y[tr])
        err[~tr] = x[~tr] @ w - y[~tr]
    return 1.0 - err.var(0) / y.var(0)


def main(argv=None) -> int:
    from agents.schedule_demos import load_demos
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("demos", nargs="+")
    ap.add_argument("--replay", type=int, default=0)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--folds", type=int, default=5)
    ap.add_argument("--ridge", type=float, default=10.0)
    args = ap.parse_args(argv)
    demos = load_demos(*args.demos)
    n = len(demos["seeds"])
    print(f"{n} demonstrations (seeds {demos['seeds'].min()}-{demos['seeds'].max()}): planner hooked "
          f"{demos['success'].mean():.1%}, touched {demos['contact'].mean():.1%}; zero second action "
          f"hooked {demos['base_success'].mean():.1%}, touched {demos['base_contact'].mean():.1%}")
    if args.replay:
        m = min(args.replay, n)
        r = replay(demos, m, args.overrides)
        print(f"replayed {m} {args.overrides or ['as recorded']}: hooked {r['hooked']:.0%} (recorded "
              f"{demos['success'][:m].mean():.0%}), touched {r['touched']:.0%} (recorded "
              f"{demos['contact'][:m].mean():.0%}), mean clearance of the hooked {1e3 * r['clearance_m']:.3f} mm")
    r2 = ridge_r2(demos, args.folds, args.ridge)
    print("held-out R^2 of (v_y, v_z, steps) of phase 1, then phase 2:", " ".join(f"{v:.2f}" for v in r2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
