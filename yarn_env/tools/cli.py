"""Command line: ``yarn-env`` (also ``python -m yarn_env``).

Sub-commands::

    yarn-env simulate SCENE [--set section.key=value ...] [--json] [--out FILE] [--force]
    yarn-env static   SCENE [--set ...] [--json]
    yarn-env plot     SCENE [--set ...] [--out PNG] [--force]
    yarn-env replay   SCENE --agent NAME [--set ...] [--json] [--gif FILE [--gif-slowdown X]]
                      (a scene with [winding]: the winding environment, --agent scripted)
    yarn-env plan     SCENE [--start NAME] [--iterations N] [--population N] [--seed S]
                      [--robust [--draws K]] [--check-draws N] [--json] [--out PNG|GIF]
    yarn-env bench    accuracy|speed|effects [--quick] [--out DIR]
                      (accuracy: [--workers N [--ray-address ADDR]], over Ray workers;
                      [--resume], the runs an interrupt left)
    yarn-env train    --out DIR [--scene SCENE] [--algo ppo|sac] [--steps N] ...
                      (the options of python -m agents.train; needs the rl extra)
    yarn-env evaluate --agent NAME|DIR [--scene SCENE] [--episodes N] [--json] ...
                      (the options of python -m agents.evaluate)
    yarn-env warmup   [SCENE ...] [--json]
                      (compile the bundled scenes' kernels into the kernel cache, once)
    yarn-env --version

SCENE is a scene file or the name of a bundled scene (``paper_drop``; an
existing file of that name wins).

Errors a user can cause (a bad scene value, a missing file, a numerical
blow-up) print one line on stderr and exit with status 2; no traceback.

Ctrl-C (SIGINT) or SIGTERM keeps the finished work (:mod:`yarn_env.interrupt`):
``simulate --out`` writes the trajectory so far, ``plan`` prints the best schedule so far
(and writes ``--out``), ``bench`` writes the rows of the runs done (``bench accuracy
--resume`` continues the sweep), each marked partial; one line on stderr says what was
written, and the exit status is 130.

Output files (``--out``, ``--gif``, the files of ``bench --out``) are written to a
temporary file beside them and moved into place only if the name is still free
(:mod:`yarn_env.safe_write`): a file that exists when the command starts is refused
without ``--force`` (``bench`` replaces its own files of an earlier run), and one that
another run wrote while this one was going is never overwritten (one line, status 2).
"""
from __future__ import annotations

import argparse
import errno
import json
import logging
import math
import sys
from pathlib import Path

import numpy as np

from ..errors import YarnEnvError
from ..interrupt import Interrupted, report as report_interrupt, sigterm_as_interrupt
from ..parallel import add_worker_args
from ..safe_write import FileId, atomic_path, file_id

log = logging.getLogger("yarn_env")


def _add_scene_args(p: argparse.ArgumentParser) -> None:
    from ..scene.bundled import bundled_scenes
    p.add_argument("scene", help="scene file (TOML), or the name of a bundled scene: "
                   + ", ".join(bundled_scenes()))
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scene value; the value in TOML syntax (repeatable)")


#: the most memory [bytes] a recorded trajectory (``simulate --out``) may take
RECORD_LIMIT = 2 * 1024**3


def _check_record_size(scene) -> None:
    """Refuse, before it runs, a ``simulate --out`` whose recorded trajectory (every accepted
    step's ``q`` and ``v``, at least ``t_end / dt`` steps) would pass :data:`RECORD_LIMIT`."""
    from ..physics.elements import element_of
    n_dof = element_of(scene).n_dof(scene.model.elements)
    steps = math.ceil(scene.run.t_end / scene.solver.dt) + 1
    size = steps * (2 * n_dof + 1) * 8
    if size > RECORD_LIMIT:
        raise YarnEnvError(
            f"--out: run.t_end = {scene.run.t_end:g} s at solver.dt = {scene.solver.dt:g} s "
            f"records at least {steps} steps of {n_dof} coordinates, {size / 1024**3:.1f} GiB: "
            f"expected at most {RECORD_LIMIT / 1024**3:g} GiB (a shorter run.t_end, or no --out: "
            "--json reports the report times)")


def _check_task_sections(scene) -> None:
    """Build the hook of a command that does not use it: a mesh file that does not load is
    an error whichever command reads the scene (the scene's specs, ``[hook]``, ``[env]``,
    ``[task]`` and ``[random]``, are validated when it is loaded)."""
    if scene.hook is not None:
        from ..piecing.env_settings import load_hook
        load_hook(scene)


#: a compile time [s] above which a command says once that the kernels were compiled
COMPILE_NOTE_S = 2.0


def _say_compiled(seconds: float) -> None:
    """One line on stderr when a run spent ``seconds`` compiling kernels: they compile once
    per scene kind and are cached (``yarn-env warmup`` compiles the bundled scenes' ahead)."""
    if seconds < COMPILE_NOTE_S:
        return
    from ..kernel_cache import active_dir
    where = active_dir()
    cached = f"cached in {where}" if where is not None else "not cached (YARN_ENV_KERNEL_CACHE=off)"
    print(f"yarn-env: compiled the kernels in {seconds:.1f} s, once: {cached} "
          "(not counted in wall_time_s)", file=sys.stderr)


def _centre_coords(scene) -> int:
    """The centre-line coordinates of ``scene``'s model (the first part of ``q``)."""
    from ..physics.elements import element_of
    return element_of(scene).node_dof * (scene.model.elements + 1)


def _check_out(path: str | None, force: bool, suffix: str = "", flag: str = "--out") -> Path | None:
    """The output path, refused if it exists (without ``force``), is a folder or has
    no folder to go in. ``suffix`` is appended when missing (``np.savez`` adds ``.npz``,
    so the check must look at the file that will really be written). ``flag`` names the
    option in the messages."""
    if path is None:
        return None
    out = Path(path)
    _check_not_special(out, flag)
    if suffix and not out.name.endswith(suffix):
        out = out.with_name(out.name + suffix)
        _check_not_special(out, flag)
    if out.exists() and not force:
        raise YarnEnvError(f"{flag} {out}: the file exists; pass --force to overwrite it")
    if not out.parent.exists():
        raise YarnEnvError(f"{flag} {out}: the folder {out.parent} does not exist")
    return out


def _start_id(out: Path | None, force: bool) -> FileId | None:
    """The file ``--force`` may replace: the one at ``out`` when the command starts
    (:func:`~yarn_env.safe_write.file_id`); None without ``--force`` or without a file."""
    return file_id(out) if out is not None and force else None


def _writing(out: Path | None, replaces: FileId | None, flag: str = "--out"):
    """:func:`~yarn_env.safe_write.atomic_path` for ``out`` (a temporary path to write
    to), or a context that gives None when there is no ``out``."""
    import contextlib
    return contextlib.nullcontext(None) if out is None else atomic_path(out, replaces, flag)


def _check_not_special(out: Path, flag: str = "--out") -> None:
    """Refuse a folder, a device, a pipe or a socket as an output file."""
    if out.is_dir():
        raise YarnEnvError(f"{flag} {out}: is a folder; give a file name")
    if out.exists() and not out.is_file():
        raise YarnEnvError(f"{flag} {out}: is not a regular file (a device, pipe or socket); "
                           "give a file name")


def _save_trajectory(out: Path, replaces: FileId | None, scene, traj) -> None:
    """``traj`` as the ``simulate --out`` file ``out`` (npz, written whole): ``t``, ``q``,
    ``v``, ``positions``, ``report_times``, ``snapshots``, and ``partial`` (True for an
    interrupted run) with ``t_stopped`` [s], the time of its last step."""
    positions = traj.q[:, :_centre_coords(scene)].reshape(
        traj.q.shape[0], scene.model.elements + 1, -1)[:, :, :3]
    try:
        with atomic_path(out, replaces, "--out") as tmp:
            np.savez_compressed(tmp, t=traj.times, q=traj.q, v=traj.v, positions=positions,
                                report_times=traj.report_times, snapshots=traj.snapshots,
                                partial=np.array(traj.partial), t_stopped=np.array(traj.t_stopped))
    except OSError as exc:
        raise YarnEnvError(f"--out {out}: cannot write it ({exc.strerror or exc})") from None


def _simulate_interrupted(exc: Interrupted, scene, out: Path | None, replaces: FileId | None) -> int:
    """An interrupted ``simulate``: the trajectory so far written to ``out`` (marked
    partial), one line on stderr, :data:`~yarn_env.interrupt.EXIT_STATUS`."""
    if out is None or exc.partial is None:
        return report_interrupt(exc)
    try:
        _save_trajectory(out, replaces, scene, exc.partial)
    except YarnEnvError as err:
        return report_interrupt(Interrupted(f"{exc.message}; the trajectory so far was not "
                                            f"saved: {err}", saved=True))
    return report_interrupt(Interrupted(f"{exc.message}; wrote the trajectory so far to {out} "
                                        "(partial)", saved=True))


def cmd_simulate(args) -> int:
    from ..scene import load_scene
    from ..runtime.simulate import simulate
    out = _check_out(args.out, args.force, suffix=".npz")
    replaces = _start_id(out, args.force)
    scene = load_scene(args.scene, args.overrides)
    _check_task_sections(scene)
    if out is not None:
        _check_record_size(scene)
    try:
        traj = simulate(scene, record=out is not None, progress=not args.json)
    except Interrupted as exc:
        return _simulate_interrupted(exc, scene, out, replaces)
    if out is not None:
        _save_trajectory(out, replaces, scene, traj)
    result = {
        "scene": scene.name,
        "elements": scene.model.elements,
        "integrator": scene.solver.integrator,
        "dt": scene.solver.dt,
        "steps": traj.steps,
        "rejected_steps": traj.rejected,
        "wall_time_s": traj.wall_time_s,
        "compile_time_s": traj.compile_time_s,
        "effects": list(scene.effects.names()),
        "warnings": traj.warnings,
        "validity": traj.validity,
        "snapshots": [{"t": float(t), "positions": p.tolist(), "energy": e, "momentum": mo,
                       "gripper_force": g, "contacts": c}
                      for t, p, e, mo, g, c in zip(traj.report_times, traj.snapshots,
                                                   traj.energies, traj.momenta,
                                                   traj.gripper_forces, traj.contacts)],
    }
    if traj.contact is not None:
        result["contact"] = traj.contact
    for text in traj.warnings:
        print(f"yarn-env: warning: {text}", file=sys.stderr)
    _say_compiled(traj.compile_time_s)
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{scene.name}: {scene.model.elements} elements, {scene.solver.integrator}, "
              f"dt = {scene.solver.dt:g} s, {traj.steps} steps ({traj.rejected} rejected), "
              f"{traj.wall_time_s:.3f} s wall")
        for t, p in zip(traj.report_times, traj.snapshots):
            print(f"  t = {t:7.4f} s  start end {np.array2string(p[0], precision=4)}  "
                  f"far end {np.array2string(p[-1], precision=4)}")
        if out is not None:
            print(f"trajectory written to {out}")
    return 0


def cmd_static(args) -> int:
    from ..scene import load_scene
    from ..solvers.static import solve_static
    scene = load_scene(args.scene, args.overrides)
    _check_task_sections(scene)
    res = solve_static(scene)
    if args.json:
        print(json.dumps({"scene": scene.name, "elements": scene.model.elements,
                          "positions": res.positions.tolist(), "iterations": res.iterations,
                          "load_steps": res.load_steps, "residual_N": res.residual}))
    else:
        print(f"{scene.name}: static equilibrium in {res.iterations} Newton iterations "
              f"({res.load_steps} load steps), residual {res.residual:.2e} N")
        for i, p in enumerate(res.positions):
            print(f"  node {i:3d}  {np.array2string(p, precision=5)}")
    return 0


def cmd_plot(args) -> int:
    from .plots import figure_path, plot_scene
    out = _check_out(figure_path(args.out), args.force) if args.out else None
    path = plot_scene(args.scene, args.overrides, out=out, force=args.force)
    print(f"figure written to {path}")
    return 0


def cmd_replay(args) -> int:
    from .replay import replay
    gif = _check_out(args.gif, args.force, flag="--gif") if args.gif else None
    replaces = _start_id(gif, args.force)
    slowdown = args.gif_slowdown
    if not (math.isfinite(slowdown) and slowdown > 0):
        raise YarnEnvError(f"--gif-slowdown = {slowdown!r}: expected a number > 0 "
                           "(1 plays the GIF at real time, 10 ten times slower)")
    with _writing(gif, replaces, "--gif") as tmp:  # the GIF goes to tmp, then into place
        result = replay(args.scene, args.agent, args.overrides, gif=tmp, gif_slowdown=slowdown)
    if args.json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k}: {v}")
    return 0 if result.get("success") else 1


#: ``yarn-env plan`` flags of the planner's settings (PlanSettingError.field -> flag)
_PLAN_FLAGS = {"population": "--population", "elites": "--elites", "iterations": "--iterations",
               "seed": "--seed", "good_clearance": "--stop-clearance", "draws": "--draws",
               "check_draws": "--check-draws", "batch": "--batch", "method": "--method",
               "gradient_steps": "--gradient-steps"}


def cmd_plan(args) -> int:
    from ..policies.planning import CEMSettings, PlanSettingError, plan_schedule
    from ..scene import load_scene
    out = _check_out(args.out, args.force) if args.out else None
    replaces = _start_id(out, args.force)
    if out is not None and out.suffix.lower() not in (".png", ".gif"):
        raise YarnEnvError(f"--out {out}: expected a file name ending in .png (the last frame) "
                           "or .gif (the whole motion)")
    try:
        cem_given = any(getattr(args, k) is not None
                        for k in ("population", "elites", "iterations", "seed"))
        population = 12 if args.population is None else args.population
        settings = CEMSettings(population=population, elites=(min(3, population) if args.elites is None
                                       else args.elites),
                               iterations=5 if args.iterations is None else args.iterations,
                               seed=0 if args.seed is None else args.seed,
                               good_clearance=args.stop_clearance, velocity_decimals=3,
                               gradient_steps=args.gradient_steps)
        scene = load_scene(args.scene, args.overrides)
        from ..policies.planning import pick_method, useful_batch
        method = pick_method(args.method, scene, args.robust, cem_given)
        most = max(useful_batch(settings, args.robust, args.draws, args.check_draws).values())
        if isinstance(args.batch, int) and args.batch > most:
            print(f"yarn-env plan: --batch {args.batch} is more than the {most} episodes played "
                  f"at once (population {population}"
                  + (f" x {args.draws} draws" if args.robust else "")
                  + f", {args.check_draws} check draws): {most} envs are used", file=sys.stderr)
        res = plan_schedule(scene, args.start, settings, robust=args.robust, draws=args.draws,
                            check_draws=args.check_draws, progress=not args.json, batch=args.batch,
                            method=method, refine=args.refine)
    except PlanSettingError as exc:
        flag = _PLAN_FLAGS.get(exc.field, exc.field)
        raise YarnEnvError(f"{flag} {exc.value!r}: expected {exc.allowed}") from None
    except Interrupted as exc:
        if exc.partial is None:
            raise
        return _plan_interrupted(exc.partial, scene, out, replaces, args.json)
    if out is not None:
        _plan_picture(out, replaces, scene, res)
    _print_plan_result(res, out, args.json)
    return 0 if res.outcome.success or any(o.success for o in res.search_draws) else 1


def _plan_picture(out: Path, replaces: FileId | None, scene, res) -> None:
    """The picture of the plan's motion on the scene as written (``plan --out``: .png or
    .gif), written whole; its caption says so where the plan is partial."""
    from ..piecing.env import YarnPiecingEnv
    from ..piecing.randomize import nominal_scene
    from .replay import record_motion
    from ..policies.schedules import ScheduleAgent
    caption = f"plan for {scene.name}" + (f" (partial: {res.partial})" if res.partial else "")
    env = YarnPiecingEnv(scene=nominal_scene(scene), render_mode="rgb_array")
    try:
        with atomic_path(out, replaces, "--out") as tmp:
            record_motion(env, ScheduleAgent(res.phases, env.control_dt, env.v_max), tmp, caption)
    finally:
        env.close()


def _print_plan_result(res, out: Path | None, as_json: bool) -> None:
    """``plan``'s stdout: the JSON object, or the summary lines and the TOML block."""
    from ..policies.planning import plan_report, schedule_toml
    if as_json:
        print(json.dumps(plan_report(res)))
    else:
        _print_plan(res, out)
        print()
        print(schedule_toml(res.phases, res.gripper_table), end="")


def _plan_interrupted(res, scene, out: Path | None, replaces: FileId | None, as_json: bool) -> int:
    """An interrupted ``plan``: the best schedule so far written (``--out``) and printed as a
    whole plan is, both marked partial; one line on stderr; exit status 130."""
    note = ""
    if out is not None:
        try:
            _plan_picture(out, replaces, scene, res)
            note = f"; wrote {out} (partial)"
        except YarnEnvError as err:
            out, note = None, f"; the picture was not saved: {err}"
        except KeyboardInterrupt:
            out, note = None, f"; interrupted again: {out} was not written"
    _print_plan_result(res, out, as_json)
    return report_interrupt(Interrupted(f"{res.partial}; printed the best schedule so far{note}",
                                        saved=True))


def _mm(clearances) -> str:
    return ", ".join(f"{part} {1e3 * c:.2f} mm" for part, c in clearances.items())


def _print_plan(res, out) -> None:
    """The plan's summary lines (before its TOML block); a partial plan says so in the first
    line, and names the episodes not played before the interrupt."""
    from ..policies.planning import BASELINE, DRAW_SEED_OFFSET
    s = res.settings
    how = (f"robust over {len(res.search_draws)} draws (seeds {DRAW_SEED_OFFSET}..."
           f"{DRAW_SEED_OFFSET + len(res.search_draws) - 1})" if res.robust else "the scene as written")
    partial = f" (partial: {res.partial})" if res.partial else ""
    search = (f"gradient, at most {s.gradient_steps} steps" if res.method == "gradient" else
              f"CEM {s.population} x {s.iterations} (elites {s.elites}, seed {s.seed})")
    print(f"# plan for {res.scene}{partial}: {how}; {search} from {res.start}: "
          f"{res.evaluations} schedules simulated, {res.wall_time_s:.1f} s")
    for name, o in (("plan", res.outcome), (BASELINE, res.baseline)):
        if o is None:
            print(f"# {name:7s} on the scene as written: not played (interrupted)")
            continue
        what = "hooked" if o.success else ("touched " + o.contact if o.contact else "missed")
        print(f"# {name:7s} on the scene as written: {what}; min clearance {_mm(o.min_clearance)}")
    if res.refined is not None:
        o = res.refined
        what = "hooked" if o.success else ("touched " + o.contact if o.contact else "missed")
        print(f"# plan    at twice the elements and half the step: {what}; min clearance "
              f"{_mm(o.min_clearance)}")
    if res.robust:
        print(f"# plan on the search draws: {sum(o.success for o in res.search_draws)} "
              f"of {len(res.search_draws)} hooked")
    if res.check:
        n = len(res.check)
        print(f"# over {n} draws of the scene's [random] ranges (seeds 0...{n - 1}): plan "
              f"{res.success_rate:.0%}, {BASELINE} {res.baseline_success_rate:.0%} hooked")
    if out is not None:
        print(f"# picture of the motion: {out}")
    print("# paste in place of the scene's [gripper] table:")


def cmd_warmup(args) -> int:
    """Compile the kernels of the bundled scenes (or the named ones) into the kernel cache."""
    import time
    from ..scene.bundled import bundled_scenes, resolve_scene
    from ..kernel_cache import active_dir
    from .precompile import warm_scenes
    names = args.scenes or list(bundled_scenes())
    for name in names:
        resolve_scene(name)   # an unknown name fails before anything compiles
    where = active_dir()
    if where is None:
        raise YarnEnvError("warmup: the kernel cache is off (YARN_ENV_KERNEL_CACHE=off): "
                           "nothing would be kept")
    t0 = time.perf_counter()
    rows = warm_scenes(names, progress=None if args.json else
                       (lambda n: print(f"  {n} ...", file=sys.stderr, flush=True)))
    total = time.perf_counter() - t0
    if args.json:
        print(json.dumps({"cache": str(where), "wall_time_s": total,
                          "scenes": [{"scene": n, "simulate_compile_s": a, "env_compile_s": b}
                                     for n, a, b in rows]}))
    else:
        for n, a, b in rows:
            print(f"{n:24s} simulate {a:6.1f} s   env {b:6.1f} s")
        print(f"kernels of {len(rows)} scenes cached in {where} ({total:.1f} s)")
    return 0


def cmd_bench(args) -> int:
    from .bench import run_bench
    return run_bench(args)


def _add_training_commands(sub) -> None:
    """``train`` and ``evaluate``: the options and the runs of :mod:`yarn_env.training.train`
    and :mod:`yarn_env.training.evaluate` (the parsers of ``python -m agents.train`` /
    ``agents.evaluate`` are built by the same functions). Neither imports torch."""
    from ..training import evaluate, train

    for name, module, summary in (
            ("train", train, "train a stable-baselines3 agent (needs the rl extra); the options of "
             "python -m agents.train"),
            ("evaluate", evaluate, "evaluate an agent (a schedule, the planner, the shipped trained "
             "agent or a training folder) on seeded episodes")):
        p = sub.add_parser(name, help=summary, description=module.DESCRIPTION)
        module.add_arguments(p)
        p.set_defaults(func=lambda args, p=p, module=module, name=name:
                       module.run_args(p, args, name=f"yarn-env {name}"))


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__
    ap = argparse.ArgumentParser(prog="yarn-env", description=__doc__.split("\n\n")[0])
    ap.add_argument("-v", "--verbose", action="store_true", help="log progress")
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}",
                    help="print the version of yarn_env and exit")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="integrate a scene in time")
    _add_scene_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", help="write the whole trajectory (npz)")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("static", help="static equilibrium of a scene")
    _add_scene_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_static)

    p = sub.add_parser("plot", help="draw a scene's shapes at its report times (PNG)")
    _add_scene_args(p)
    p.add_argument("--out", help="PNG file (default: SCENE_shapes.png beside the current folder)")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("replay", help="run a scripted agent in the scene's environment "
                       "(piecing, or winding for a scene with [winding])")
    _add_scene_args(p)
    p.add_argument("--agent", required=True, help="table3, table3_late, scene or scripted (the scene "
                   "file's own schedule), or trained (the policy shipped with the package)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--gif", help="write a GIF of the rollout (needs the viz extra)")
    p.add_argument("--gif-slowdown", type=float, default=1.0, metavar="X",
                   help="play the GIF X times slower than real time (default 1: real time)")
    p.add_argument("--force", action="store_true", help="overwrite --gif if it exists")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("plan", help="search a gripper schedule that hooks the yarn (gradient or "
                       "CEM); print it as a [gripper] table")
    _add_scene_args(p)
    p.add_argument("--start", default="table3",
                   help="the schedule the search starts from: table3 (default), table3_late, scene "
                   "(the scene file's own [gripper] schedule), or trained (the shipped agent's rollout "
                   "on the scene)")
    p.add_argument("--iterations", type=int, default=None, help="CEM iterations at most (default 5; 0: "
                   "the start schedule)")
    p.add_argument("--population", type=int, default=None,
                   help="CEM's candidate schedules per iteration (default 12)")
    p.add_argument("--elites", type=int, default=None,
                   help="best candidates that set the next iteration's distribution (default 3, or "
                   "--population where that is smaller)")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of CEM's random numbers (default 0)")
    p.add_argument("--stop-clearance", type=float, default=1e-3, metavar="M",
                   help="stop once a schedule hooks with this least clearance [m] (robust: every "
                   "search draw, mean clearance; default 0.001)")
    p.add_argument("--robust", action="store_true",
                   help="maximize the fraction of hooked draws from the scene's [random] ranges "
                   "(ties: the mean clearance) instead of hooking the scene as written")
    p.add_argument("--draws", type=int, default=8, metavar="K",
                   help="seeded draws each candidate is played on with --robust (default 8)")
    p.add_argument("--check-draws", type=int, default=20, metavar="N",
                   help="where the scene has [random] ranges, play the plan and Table 3 on the "
                   "draws of seeds 0..N-1 and report their success rates (default 20; 0: none)")
    p.add_argument("--batch", type=int, default=1, metavar="N",
                   help="play N candidate episodes at once in a vector env, its threads advancing "
                   "them side by side (default 1; the plan does not depend on it)")
    p.add_argument("--method", default="auto", metavar="NAME",
                   help="the search: 'gradient' (steps along the eye margin's gradient through "
                        "the implicit step), 'cem' (the cross-entropy method) or 'auto' (default: "
                        "gradient for the scene as written, CEM with --robust, with a CEM setting "
                        "given, or where the run cannot be differentiated)")
    p.add_argument("--gradient-steps", type=int, default=12, metavar="N",
                   help="steps of --method gradient at most (default 12)")
    p.add_argument("--refine", action="store_true",
                   help="score every schedule also at twice the elements and half the step, and "
                   "keep the lower score: the plan must piece at both resolutions")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", help="picture of the plan's motion on the scene as written: .png (the "
                   "last frame with the gripper's path) or .gif (the whole motion)")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("bench", help="benchmarks")
    p.add_argument("what", choices=["accuracy", "speed", "effects"],
                   help="accuracy: the work-precision sweep; speed: wall times and environment "
                   "steps/s; effects: what each physics option changes and costs")
    p.add_argument("--quick", action="store_true", help="a smaller sweep (about 1-2 minutes)")
    p.add_argument("--out", default="bench_out", help="folder for CSV and plots")
    add_worker_args(p)
    p.add_argument("--resume", action="store_true",
                   help="accuracy: continue the sweep an interrupt (Ctrl-C, SIGTERM) stopped, running "
                   "only the runs not in --out's accuracy.partial.npz")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("warmup", help="compile the kernels of the bundled scenes into the kernel "
                       "cache (once per installation: for images and CI)")
    p.add_argument("scenes", nargs="*", metavar="SCENE",
                   help="scene files or bundled names (default: every bundled scene)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_warmup)

    _add_training_commands(sub)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        with sigterm_as_interrupt():   # kill PID keeps the finished work as Ctrl-C does
            return args.func(args)
    except YarnEnvError as exc:
        print(f"yarn-env: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # the commands that keep partial work have written it
        return report_interrupt(exc)
    except BrokenPipeError:  # pragma: no cover - output piped into `head` and the like
        sys.stderr.close()
        return 0
    except OSError as exc:
        if exc.errno != errno.ENAMETOOLONG:
            raise
        name = str(exc.filename)
        longest = max((len(part) for part in Path(name).parts), default=len(name))
        print(f"yarn-env: error: {name[:60]}...: the file name is too long ({longest} "
              f"characters in one name of the path; file systems take at most 255)",
              file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
