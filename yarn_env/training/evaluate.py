"""One evaluation loop for every agent (anything with ``predict``).

    yarn-env evaluate --agent table3|planner|planner_gradient|trained|DIR --scene SCENE --episodes N [--json]
        [--set SECTION.KEY=VALUE ...] [--workers W [--ray-address ADDR]]
    (or python -m agents.evaluate, the same options)

``DIR`` is a folder written by :mod:`yarn_env.training.train` (``model.zip`` and, when
trained with it, ``vecnormalize.pkl``), or its ``DIR/best`` (the best model
of its evaluations, ``best_model.zip``). Prints the success rate, the contact
rate and the mean minimum clearance over seeded episodes.

``trained`` is the policy shipped with the package (``yarn_env/policies/trained``:
``policy.npz`` and ``config.json``, :mod:`yarn_env.policies.policy`, written by
:mod:`agents.export`), run in NumPy; an installation without one gives a clear error.

A folder with a ``config.json`` (written by :mod:`yarn_env.training.train`) is evaluated
in the environment it was trained in: the same environment options
(``observe_hook``, ``observe_time``, scene overrides) and, for a residual
policy, the same :class:`~yarn_env.training.residual.ResidualWrapper` around it (the
policy's actions are corrections to the schedule; the wrapper adds the
schedule, exactly as in training). Without ``--scene`` the training scene is
used. Folders without ``config.json`` (older runs) are plain policies on the
default environment.

``--workers W`` (> 1) spreads the episodes over ``W`` Ray workers
(:mod:`yarn_env.training.parallel`; a local Ray instance, or the cluster at
``--ray-address``); the per-episode records are those of the serial run.
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict

from .episodes import (SEED_MAX, EvalResult, check_env_matches, check_seed,  # noqa: F401
                       check_seeds, evaluate, agent_folder, load_agent, make_env, run_episode,
                       scene_name, summarize)


#: the one-line description of the command (its ``--help``)
DESCRIPTION = __doc__.split("\n\n")[0]


def add_arguments(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of ``yarn-env evaluate`` / ``python -m agents.evaluate`` to ``ap``
    (one definition for both commands); returns ``ap``."""
    from yarn_env.parallel import add_worker_args
    ap.add_argument("--agent", required=True,
                    help="table3, table3_late (schedules), planner (CEM per episode), "
                    "planner_gradient (the gradient search per episode), trained (the policy "
                    "shipped with yarn_env), or a folder written by yarn-env train (model.zip) or "
                    "agents.export (policy.npz)")
    ap.add_argument("--scene", default=None, help="scene file or bundled scene name (default: a "
                    "training folder's scene from its config.json, else the bundled paper_piecing)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    dest="overrides",
                    help="override a scene value (TOML syntax, repeatable; after a training "
                    "folder's own overrides), e.g. --set model.elements=16")
    ap.add_argument("--episodes", type=int, default=10, help="number of episodes (default 10)")
    ap.add_argument("--seed", type=int, default=0,
                    help="seed of the first episode; episode i uses seed + i (default 0)")
    ap.add_argument("--json", action="store_true",
                    help="print one JSON object (the summary and every episode)")
    ap.add_argument("--batch", type=int, default=1, metavar="N",
                    help="planner: play N candidate schedules at once in a vector env, its threads "
                    "advancing them side by side (default 1; the plans do not depend on it)")
    add_worker_args(ap)
    return ap


def main(argv=None, prog: str = "python -m agents.evaluate") -> int:
    """The command line (``argv``: its arguments, None: ``sys.argv[1:]``); returns the exit
    status: 0 evaluated, 2 a bad option or agent (one line on stderr)."""
    ap = add_arguments(argparse.ArgumentParser(prog=prog, description=DESCRIPTION))
    return run_args(ap, ap.parse_args(argv))


def run_args(ap: argparse.ArgumentParser, args: argparse.Namespace, name: str = "evaluate") -> int:
    """Evaluate with the parsed options ``args`` of ``ap`` (built by :func:`add_arguments`);
    errors of the options go through ``ap.error``, errors met later (an unknown agent, a
    missing extra) are one line ``{name}: error: ...`` on stderr and status 2. Prints the
    summary, or with ``--json`` one JSON object (:class:`EvalResult`'s fields)."""
    if args.batch < 1:
        ap.error(f"--batch {args.batch}: expected an integer >= 1")
    if args.batch > 1 and (args.workers > 1 or args.ray_address is not None):
        ap.error("--batch with --workers / --ray-address: expected one of them (each worker "
                 "plays its own episodes)")
    if args.episodes < 1:
        ap.error(f"--episodes {args.episodes}: expected a positive integer")
    if not 0 <= args.seed <= SEED_MAX - args.episodes + 1:
        ap.error(f"--seed {args.seed}: expected an integer in [0, {SEED_MAX - args.episodes + 1}]")
    from yarn_env.errors import YarnEnvError
    from yarn_env.scene import parse_override
    try:
        for text in args.overrides:
            parse_override(text)      # a malformed --set fails before anything is built
        if args.workers > 1 or args.ray_address is not None:
            from .parallel import AgentSpec, evaluate_parallel
            res = evaluate_parallel(AgentSpec(args.agent, args.scene, overrides=tuple(args.overrides)),
                                    args.episodes, args.seed,
                                    args.workers, args.ray_address, progress=not args.json)
        else:
            # a training folder's config.json: its env, then --set
            env = make_env(args.scene, agent=args.agent, more_overrides=args.overrides)
            agent = load_agent(args.agent, args.scene, env, args.batch)
            res = evaluate(agent, env, args.episodes, args.seed, progress=not args.json, name=args.agent)
    except (YarnEnvError, ValueError) as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(asdict(res)))
    else:
        print(f"{res.agent} on {res.scene}: {res.episodes} episodes, success {res.success_rate:.0%}, "
              f"contact {res.contact_rate:.0%} (arm {res.arm_contact_rate:.0%}), mean min clearance {1e3 * res.mean_min_clearance_m:.2f} mm, "
              f"{res.wall_time_s:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
