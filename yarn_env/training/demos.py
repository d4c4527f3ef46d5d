"""Planner demonstrations for behaviour cloning: (observation, action) pairs.

    python -m agents.demos --scene SCENE --episodes N [--seed S] [--workers W [--ray-address ADDR]]
        --out demos.npz [--force] [--population P --elites E --iterations I]

Episode ``i`` is reset with seed ``S + i``; the CEM planner
(:mod:`yarn_env.training.planner`) plans a schedule for the drawn scene and plays it,
and every control step's observation and action are recorded. Episodes run
serially, or spread over Ray workers with ``--workers`` (the same arrays
either way).

The ``.npz`` file holds (``T`` control steps over all episodes, ``N``
episodes)::

    observations    (T, obs_dim) float32   what the planner's action was chosen from
    actions         (T, 3) float32         the normalized gripper velocity in [-1, 1]
    episode         (T,) int64             the episode index (0 .. N-1) of each step
    episode_starts  (T,) bool              True at each episode's first step
    seeds           (N,) int64             the reset seed of each episode
    success         (N,) bool              the played schedule hooked the yarn
    min_clearance_m (N,) float64           least clearance to the hook [m] (0 on a touch)
    steps           (N,) int64             control steps of each episode
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from yarn_env.parallel import add_worker_args

from .parallel import AgentSpec, build, run_episodes
from .planner import PlannerSettings


DEMO_KEYS = ("observations", "actions", "episode", "episode_starts", "seeds", "success",
             "min_clearance_m", "steps")


def collect_demos(scene: str | None, episodes: int, seed: int = 0,
                  settings: PlannerSettings = PlannerSettings(), workers: int = 1,
                  address: str | None = None) -> dict[str, np.ndarray]:
    """Plan and play ``episodes`` seeded episodes; the arrays of the module docstring."""
    from .episodes import check_seeds
    check_seeds(seed, episodes)
    spec = AgentSpec("planner", scene, settings)
    build(spec)                      # a bad scene fails here, before any worker starts
    out = run_episodes(spec, range(seed, seed + episodes), workers, address, record=True)
    rows = [row for row, _ in out]
    trajs = [traj for _, traj in out]
    lengths = [len(t["actions"]) for t in trajs]
    starts = np.zeros(sum(lengths), dtype=bool)
    starts[np.cumsum([0] + lengths[:-1])] = True
    return {
        "observations": np.concatenate([t["observations"] for t in trajs]),
        "actions": np.concatenate([t["actions"] for t in trajs]),
        "episode": np.repeat(np.arange(episodes, dtype=np.int64), lengths),
        "episode_starts": starts,
        "seeds": np.array([r["seed"] for r in rows], dtype=np.int64),
        "success": np.array([r["success"] for r in rows], dtype=bool),
        "min_clearance_m": np.array([r["min_clearance_m"] for r in rows], dtype=float),
        "steps": np.array([r["steps"] for r in rows], dtype=np.int64),
    }


def demos_out(ap: argparse.ArgumentParser, value: str, force: bool) -> Path:
    """The ``--out`` path of a demonstrations command: an ``.npz`` file, not overwritten
    unless ``force`` (``ap.error`` otherwise)."""
    out = Path(value)
    if out.suffix != ".npz":
        ap.error(f"--out {value!r}: expected a file name ending in .npz")
    if out.exists() and not force:
        ap.error(f"--out {value!r} exists: pass --force to overwrite it")
    return out


def collect_and_save(prog: str, out: Path, collect, summary) -> int:
    """Run ``collect()`` (the demonstrations' arrays), write them to ``out`` (whole, and
    never over a file another run wrote meanwhile: :mod:`yarn_env.safe_write`) and print
    ``summary(demos)`` with the wall time; 0, or 2 with the error on a bad scene or setting
    or a taken ``out``."""
    from yarn_env.errors import YarnEnvError
    from yarn_env.safe_write import atomic_path, file_id
    start = time.perf_counter()
    replaces = file_id(out)  # there now only with --force (demos_out): that file may be replaced
    try:
        demos = collect()
        out.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(out, replaces, "--out") as tmp:  # never over a file another run wrote meanwhile
            np.savez_compressed(tmp, **demos)
    except (YarnEnvError, ValueError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out}: {summary(demos)}, {time.perf_counter() - start:.1f} s")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.demos", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default=None, help="scene file (default: the bundled piecing scene)")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    ap.add_argument("--out", required=True, help="the .npz file to write (refused if it exists)")
    ap.add_argument("--force", action="store_true", help="overwrite --out")
    add_worker_args(ap)
    d = PlannerSettings()
    ap.add_argument("--population", type=int, default=d.population, help="CEM candidates per iteration")
    ap.add_argument("--elites", type=int, default=d.elites, help="CEM candidates kept")
    ap.add_argument("--iterations", type=int, default=d.iterations, help="CEM iterations (at most)")
    args = ap.parse_args(argv)
    for name in ("episodes", "population", "elites"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} {getattr(args, name)}: expected a positive integer")
    if args.iterations < 0:
        ap.error(f"--iterations {args.iterations}: expected an integer >= 0")
    if args.elites > args.population:
        ap.error(f"--elites {args.elites}: expected at most --population ({args.population})")
    out = demos_out(ap, args.out, args.force)
    settings = PlannerSettings(population=args.population, elites=args.elites,
                               iterations=args.iterations)
    return collect_and_save(
        "demos", out,
        lambda: collect_demos(args.scene, args.episodes, args.seed, settings, args.workers,
                              args.ray_address),
        lambda demos: f"{args.episodes} episodes, {len(demos['actions'])} (observation, action) "
                      f"pairs, {demos['success'].mean():.0%} hooked")


if __name__ == "__main__":
    sys.exit(main())
