"""``yarn-env bench speed``: the core's and the environment's speed (:mod:`yarn_env.tools.bench`)."""
from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ...interrupt import Interrupted
from ...scene import Scene

from .core import (CASE, REF_RHO, Report, SPEED_COLUMNS, _effects_text, _progress,
                   format_table, ga, load_reference, output_ids, reference_path, run_once, settings,
                   timed, trajectory_error, variant, warm_up, write_csv)


# ----------------------------------------------------------------------------
# bench speed
# ----------------------------------------------------------------------------

WARMUP_SNIPPET = (
    "import time, sys\n"
    "t = time.perf_counter()\n"
    "from yarn_env.scene import load_scene\n"
    "from yarn_env.runtime.simulate import simulate\n"
    "t_import = time.perf_counter() - t\n"
    "s = load_scene(sys.argv[1], ['run.t_end=0.003', 'run.report_times=[0.003]'])\n"
    "t1 = time.perf_counter(); simulate(s, record=False)\n"
    "t_first = time.perf_counter() - t1\n"
    "t2 = time.perf_counter(); simulate(s, record=False)\n"
    "print(t_import, t_first, time.perf_counter() - t2)\n"
)


def numba_warmup(scene_path: Path, cache_dir: str | None) -> tuple[float, float, float, float]:
    """(total wall, import, first simulate, second simulate) [s] of a fresh Python process
    running 3 steps of ``scene_path``; ``cache_dir`` becomes ``NUMBA_CACHE_DIR``."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    t = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", WARMUP_SNIPPET, str(scene_path)], env=env,
                         capture_output=True, text=True, timeout=900)
    wall = time.perf_counter() - t
    if res.returncode != 0:
        raise RuntimeError(res.stderr.strip().splitlines()[-1] if res.stderr else "failed")
    imp, first, second = (float(x) for x in res.stdout.split()[-3:])
    return wall, imp, first, second


def _schedule_action(scene: Scene, t: float) -> np.ndarray:
    """The scene's gripper schedule at ``t`` as an action (velocity / v_max, clipped)."""
    return np.clip(scene.gripper.velocity_at(t) / scene.gripper.v_max, -1, 1).astype(np.float32)


def env_speed(n_steps: int, policy: str = "schedule", preset: str = "balanced", elements: int = 8,
              control_dt: float = 0.01, n_envs: int = 0) -> dict:
    """Steps per second of ``yarn_env/YarnPiecing-v0``, episode resets included.

    ``policy``: ``"schedule"`` replays the scene's gripper schedule (Table 3 for
    the default scene: the path a solving agent takes), ``"random"`` draws
    uniform actions (seeded; violent velocity changes every control step).
    ``n_envs > 0``: a stable-baselines3 ``SubprocVecEnv`` of that many envs."""
    import gymnasium as gym
    import yarn_env  # noqa: F401  (registers the environment)
    from ...scene.presets import PRESETS
    overrides = [f"{sec}.{k}={v!r}" for sec, kv in PRESETS[preset].items() for k, v in kv.items()
                 if not (sec == "model" and k == "elements")]
    overrides += [f"model.elements={elements}", f"env.control_dt={control_dt!r}"]
    rng = np.random.default_rng(0)

    def act(scene, k):
        if policy == "random":
            return rng.uniform(-1, 1, 3).astype(np.float32)
        return _schedule_action(scene, k * control_dt)

    if n_envs <= 0:
        env = gym.make("yarn_env/YarnPiecing-v0", overrides=overrides)
        scene = env.unwrapped.scene
        env.reset(seed=0)
        env.step(act(scene, 0))  # warm
        env.reset(seed=0)
        episodes, k, t = 0, 0, time.perf_counter()
        for _ in range(n_steps):
            _, _, term, trunc, _ = env.step(act(scene, k))
            k += 1
            if term or trunc:
                env.reset()
                episodes, k = episodes + 1, 0
        wall = time.perf_counter() - t
        env.close()
        return {"steps": n_steps, "wall_s": wall, "steps_per_s": n_steps / wall,
                "episodes": episodes, "overrides": overrides}
    from stable_baselines3.common.vec_env import SubprocVecEnv

    def make():
        import gymnasium as gym
        import yarn_env  # noqa: F401
        return gym.make("yarn_env/YarnPiecing-v0", overrides=overrides)

    scene = variant(CASE["case2"], overrides)
    venv = SubprocVecEnv([make for _ in range(n_envs)])
    try:
        venv.seed(0)
        venv.reset()
        ks = np.zeros(n_envs, dtype=int)
        venv.step(np.stack([act(scene, 0) for _ in range(n_envs)]))
        venv.reset()
        per = max(1, n_steps // n_envs)
        t = time.perf_counter()
        for _ in range(per):
            _, _, dones, _ = venv.step(np.stack([act(scene, k) for k in ks]))
            ks = np.where(dones, 0, ks + 1)
        wall = time.perf_counter() - t
    finally:
        venv.close()
    return {"steps": per * n_envs, "wall_s": wall, "steps_per_s": per * n_envs / wall,
            "overrides": overrides}


def bench_speed(quick: bool, out: Path) -> list[dict]:
    """The speed tables (:mod:`yarn_env.tools.bench`). A ``KeyboardInterrupt`` (Ctrl-C; SIGTERM
    under ``yarn-env``) writes the rows measured by then to ``speed.csv`` and ``speed.txt``,
    marked partial, and raises :class:`~yarn_env.interrupt.Interrupted` (``saved``) naming them."""
    seen = output_ids([out / "speed.csv", out / "speed.txt"])  # a rerun replaces these, nothing newer
    rep = Report()
    st = settings(quick)
    case = CASE["case1"]
    base = variant(case, ["model.elements=8", 'solver.integrator="generalized-alpha"',
                          "solver.dt=1e-3"])
    reps = 3 if quick else 5
    rep(f"yarn-env bench speed ({st.tag}): {case.title}, 8 elements, generalized-alpha dt 1e-3, "
        f"rho_inf {base.solver.rho_inf:g}, {base.run.t_end:g} s; wall = median of {reps} after "
        "warm-up")
    from ...scene.presets import PRESETS
    beam = ['model.element="beam"']
    runs_spec = [("gravity only (baseline)", variant(base, drop=("viscosity", "drag"))),
                 (f"scene effects ({_effects_text(base)})", base),
                 ("scene effects without drag", variant(base, drop=("drag",))),
                 ("scene effects, beam element (tied, its default)", variant(base, beam)),
                 ("scene effects, beam element (nodal)",
                  variant(base, beam + ['model.formulation="nodal"'])),
                 ("scene effects, beam element (ecm: the paper's discretization)",
                  variant(base, beam + ['model.formulation="ecm"']))]
    for name, kv in PRESETS.items():
        ov = [f"{sec}.{k}={v!r}" for sec, kv2 in kv.items() for k, v in kv2.items()]
        desc = ", ".join(f"{k} {v:g}" for sec, kv2 in kv.items() for k, v in kv2.items())
        runs_spec.append((f"preset {name} ({desc})", variant(case, ov)))
    rep(f"warm-up: {warm_up(s for _, s in runs_spec):.1f} s")

    ref = None
    for tag in (st.tag, "full", "quick"):
        ref = load_reference(reference_path(out, case, tag), base)
        if ref is not None:
            rep(f"reference: {reference_path(out, case, tag)} ({ref.n_el} el, dt "
                f"{ref.scene.solver.dt:g}) from bench accuracy")
            break
    n_jobs = len(runs_spec) + (0 if ref else 1) + 2 + 3
    bar = _progress(n_jobs, "bench speed")
    rows, warm_rows, env_rows = [], [], []
    try:
        if ref is None:
            n, dt = st.ref
            bar.set_postfix_str("reference", refresh=True)
            ref = run_once(variant(case, ga(n, dt, REF_RHO)))
            bar.update(1)
            rep(f"reference: computed here, {n} el, dt {dt:g}, rho {REF_RHO:g} ({ref.wall_s:.1f} s;"
                " run bench accuracy first to reuse its reference)")
        baseline = None
        for label, sc in runs_spec:
            bar.set_postfix_str(label, refresh=True)
            r = timed(sc, reps)
            bar.update(1)
            if baseline is None:
                baseline = r.wall_s
            rows.append({"run": label, "elements": sc.model.elements, "dt": sc.solver.dt,
                         "rho_inf": sc.solver.rho_inf, "effects": _effects_text(sc),
                         "wall_s": r.wall_s, "wall_min_s": min(r.walls), "repeats": len(r.walls),
                         "steps": r.steps, "ms_per_step": 1e3 * r.wall_s / max(1, r.steps),
                         "ratio_to_baseline": r.wall_s / baseline,
                         "error_m": trajectory_error(r, ref) if r.ok else math.nan,
                         "note": "" if r.ok else r.status})

        # numba warm-up in fresh processes
        bar.set_postfix_str("numba cold cache", refresh=True)
        with tempfile.TemporaryDirectory(prefix="yarn_env_numba_") as tmp:
            for label in ("cold on-disk cache (fresh NUMBA_CACHE_DIR)", "warm on-disk cache (same dir)"):
                try:
                    w = numba_warmup(case.path, tmp)
                    warm_rows.append((label,) + w)
                except Exception as exc:  # pragma: no cover
                    warm_rows.append((label, math.nan, math.nan, math.nan, math.nan))
                    rep(f"numba warm-up {label}: failed ({exc})")
                bar.update(1)

        # the environment
        n_env_steps = 20 if quick else 120
        try:
            import importlib.util
            if importlib.util.find_spec("yarn_env.piecing.env") is None:
                raise ImportError("yarn_env.piecing.env does not exist")
            import gymnasium as gym
            import yarn_env  # noqa: F401
            gym.spec("yarn_env/YarnPiecing-v0")
            single = {}
            for policy in ("schedule", "random"):
                bar.set_postfix_str(f"env single {policy}", refresh=True)
                e1 = env_speed(n_env_steps if policy == "schedule" else max(10, n_env_steps // 4),
                               policy)
                single[policy] = e1
                env_rows.append((f"single process, {policy} actions", e1["steps"], e1["wall_s"],
                                 e1["steps_per_s"], f"{e1['episodes']} episode resets included"))
                bar.update(1)
            bar.set_postfix_str("env SubprocVecEnv(2)", refresh=True)
            try:
                e2 = env_speed(n_env_steps, "schedule", n_envs=2)
                env_rows.append(("SubprocVecEnv(2), schedule actions", e2["steps"], e2["wall_s"],
                                 e2["steps_per_s"],
                                 f"{e2['steps_per_s'] / single['schedule']['steps_per_s']:.2f}x "
                                 f"single ({os.cpu_count()} cores, shared)"))
            except Exception as exc:
                env_rows.append(("SubprocVecEnv(2)", 0, math.nan, math.nan,
                                 f"skipped: {type(exc).__name__}: {exc}"))
            bar.update(1)
            env_over = ", ".join(single["schedule"]["overrides"])
        except Exception as exc:
            env_over = "not run"
            env_rows.append(("environment", 0, math.nan, math.nan,
                             f"skipped: {type(exc).__name__}: {exc}"))
            bar.update(3)
    except KeyboardInterrupt:
        bar.close()
        raise _speed_interrupted(rows + _tail_rows(warm_rows, env_rows), len(runs_spec) + 2 + 3,
                                 out, rep, seen) from None
    finally:
        bar.close()

    rep()
    rep(format_table(("run", "wall_s", "min_s", "rep", "steps", "ms/step", "ratio", "error_m",
                      "note"),
                     [(r["run"], r["wall_s"], r["wall_min_s"], r["repeats"], r["steps"],
                       r["ms_per_step"], r["ratio_to_baseline"], r["error_m"], r["note"])
                      for r in rows]))
    rep(f"ratio: wall time / the gravity-only run in this process; error_m: against the reference "
        f"({ref.n_el} el, dt {ref.scene.solver.dt:g}), 17 material points, all report times")
    rep()
    rep("numba warm-up in a fresh process (3 steps of Case 1, 8 elements):")
    rep(format_table(("cache", "process_s", "import_s", "first_simulate_s", "second_simulate_s"),
                     warm_rows))
    rep()
    rep(f"environment yarn_env/YarnPiecing-v0 ({env_over}); schedule: the scene's gripper "
        "schedule as actions (Table 3, the path a solving agent takes), random: uniform actions:")
    rep(format_table(("mode", "steps", "wall_s", "steps/s", "note"), env_rows))

    rows += _tail_rows(warm_rows, env_rows)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "speed.csv", SPEED_COLUMNS, rows, seen[out / "speed.csv"])
    rep.save(out / "speed.txt", seen[out / "speed.txt"])
    print(f"wrote {out / 'speed.csv'}, {out / 'speed.txt'}")
    return rows


def _tail_rows(warm_rows, env_rows) -> list[dict]:
    """The CSV rows of the numba warm-up and environment measurements."""
    rows = []
    for label, tot, imp, first, second in warm_rows:
        rows.append({"run": "numba warm-up: " + label, "wall_s": tot,
                     "note": f"import {imp:.2f} s, first simulate {first:.2f} s, "
                             f"second {second:.3f} s"})
    for mode, steps, wall, sps, note in env_rows:
        rows.append({"run": "env " + mode, "steps": steps, "wall_s": wall,
                     "note": f"{sps:.1f} steps/s; {note}"})
    return rows


def _speed_interrupted(rows: list[dict], n_jobs: int, out: Path, rep, seen: dict) -> Interrupted:
    """Write the rows an interrupted ``bench speed`` measured, of the ``n_jobs`` rows of a
    whole one (``speed.csv`` with :data:`~yarn_env.tools.bench.core.PARTIAL_COLUMN`,
    ``speed.txt``); returns the :class:`~yarn_env.interrupt.Interrupted` whose line names them."""
    if not rows:
        return Interrupted(f"interrupted before the first of {n_jobs} measurements finished")
    mark = f"{len(rows)} of {n_jobs} measurements"
    csv_path, txt = out / "speed.csv", out / "speed.txt"
    rep()
    rep(format_table(("run", "wall_s", "steps", "note"),
                     [(r["run"], r.get("wall_s"), r.get("steps"), r.get("note", "")) for r in rows]))
    rep(f"interrupted after {mark}: partial")
    write_csv(csv_path, SPEED_COLUMNS, rows, seen[csv_path], partial=mark)
    rep.save(txt, seen[txt])
    return Interrupted(f"interrupted after {mark}; wrote the rows done to {csv_path} and {txt} "
                       "(partial)", saved=True)
