"""Benchmarks: what accuracy costs in time, the speed of the core, what the physics options cost.

``yarn-env bench accuracy|speed|effects [--quick] [--out DIR]`` (also the thin
scripts in ``benchmarks/``); ``accuracy --workers N [--ray-address ADDR]``
spreads the sweep's runs over Ray workers (:func:`run_jobs`):

accuracy
    Work-precision sweep for Case 1 (``paper_drop``, 0.6 s) and Case 2
    (``paper_piecing``, 0.18 s): elements x generalized-alpha step x spectral
    radius on the whole run, the elastic formulation at ``nu = 0.3``, and RK45
    (the paper's ODE45) against generalized-alpha on a short horizon with its
    time extrapolated linearly to the whole run. Errors are measured against a
    reference the tool computes itself, whose convergence it prints (the
    difference to the next-coarser reference). Writes ``accuracy.csv``,
    ``accuracy.txt``, ``accuracy.png`` and the references (``reference_*.npz``,
    reused by ``speed``).
speed
    Case 1 wall time (median of 5 after warm-up) with gravity only and with the
    scene's effects, each run's error against the reference, the presets, the
    numba warm-up in a fresh process with a cold and a warm on-disk cache, and
    the Gymnasium environment's steps per second.
effects
    Case 1 with each physics option switched: the trajectory difference to the
    bundled scene [m] beside the wall time and the time per step.

Error metric (:func:`trajectory_error`): the largest distance [m], over the
report times both runs share, between the positions of the two yarns at
``n_points`` (17) equally spaced material points ``s = j L / 16``, each
interpolated with its own mesh's shape functions (for 16 or more elements in
powers of two they are nodes). Wall times are those of
:func:`yarn_env.simulate.simulate` (integrator preparation and the time loop;
the model build excluded), measured after a warm-up run that pays the numba
compilation (or cache load).
"""
from __future__ import annotations

import copy
import csv
import io
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from .bundled import scenes_dir
from .physics.elements import ELEMENTS
from .errors import SimulationError, UsageError, YarnEnvError
from .parallel import add_worker_args, check_workers
from .solvers import make_integrator
from .physics.model import build_model
from .scene import Scene, load_scene, parse_scene, with_changes
from .simulate import drive_to

SCENES_DIR = scenes_dir()

#: columns of ``accuracy.csv`` (in this order)
ACCURACY_COLUMNS = ("study", "case", "method", "integrator", "elements", "dt", "rho_inf", "rtol",
                    "formulation", "nu", "effects", "horizon_s", "t_end_s", "wall_s",
                    "wall_whole_run_s", "repeats", "steps", "rejected", "newton_iterations",
                    "error_m", "status", "note")
EFFECTS_COLUMNS = ("variant", "viscosity", "drag", "formulation", "nu", "wall_s", "repeats",
                   "steps", "ms_per_step", "newton_per_step", "ms_per_newton", "step_cost_vs_gravity_only",
                   "diff_to_bundled_m", "status", "note")
SPEED_COLUMNS = ("run", "elements", "dt", "rho_inf", "effects", "wall_s", "wall_min_s", "repeats",
                 "steps", "ms_per_step", "ratio_to_baseline", "error_m", "note")


# ----------------------------------------------------------------------------
# cases and scene variants
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    key: str
    title: str
    scene_file: str

    @property
    def path(self) -> Path:
        return SCENES_DIR / self.scene_file


CASES = (Case("case1", "Case 1 (paper_drop, 0.6 s)", "paper_drop.toml"),
         Case("case2", "Case 2 (paper_piecing, 0.18 s)", "paper_piecing.toml"))
CASE = {c.key: c for c in CASES}


def variant(case: Case | Scene, overrides: Sequence[str] = (), drop: Iterable[str] = ()) -> Scene:
    """The case's scene with ``--set``-style ``overrides`` and the effects in ``drop`` removed."""
    if isinstance(case, Scene):
        scene = with_changes(case, overrides) if overrides else case
    else:
        scene = load_scene(case.path, list(overrides))
    drop = tuple(drop)
    if not drop:
        return scene
    data = copy.deepcopy(dict(scene.raw))
    effects = dict(data.get("effects", {}))
    for name in drop:
        effects.pop(name, None)
    data["effects"] = effects
    return parse_scene(data, name=scene.name, source=scene.source)


def horizon(scene: Scene, t_end: float) -> Scene:
    """``scene`` run to ``t_end`` only, reported there."""
    return with_changes(scene, [f"run.t_end={t_end!r}", f"run.report_times=[{t_end!r}]"])


def ga(elements: int, dt: float, rho: float) -> list[str]:
    return [f"model.elements={elements}", 'solver.integrator="generalized-alpha"',
            f"solver.dt={dt!r}", f"solver.rho_inf={rho!r}"]


def rk45(elements: int, rtol: float, max_step: float = 1e-3) -> list[str]:
    return [f"model.elements={elements}", 'solver.integrator="rk45"', f"solver.rtol={rtol!r}",
            f"solver.atol={rtol * 1e-3!r}", f"solver.dt={max_step!r}"]


NU03 = ["yarn.nu_LT=0.3", "yarn.nu_TT=0.3"]


# ----------------------------------------------------------------------------
# running and timing
# ----------------------------------------------------------------------------

class _Capped(Exception):
    pass


@dataclass
class BenchRun:
    """One run: coordinates at the report times and what it cost.

    ``q`` is ``(n_reports, n_dof)`` (``None`` unless ``status == "ok"``);
    ``wall_s`` the median over ``walls`` (one per repeat).
    """

    scene: Scene
    n_el: int
    length: float
    report_times: np.ndarray
    q: np.ndarray | None
    wall_s: float
    steps: int
    rejected: int
    newton_iterations: int
    status: str = "ok"
    t_reached: float = 0.0
    walls: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def t_end(self) -> float:
        return self.scene.run.t_end


def run_once(scene: Scene, cap_s: float | None = None, compiled: bool = True) -> BenchRun:
    """Run ``scene`` as :func:`~yarn_env.simulate.simulate` does, keeping the
    coordinates at its report times; stop (``status = "capped"``) once the
    wall time passes ``cap_s`` (checked after each accepted step).
    ``compiled=False``: generalized-alpha's Newton loop in Python (its
    ``compiled`` attribute), for comparison."""
    model = build_model(scene)
    integ = make_integrator(scene.solver)
    if hasattr(integ, "compiled"):
        integ.compiled = compiled
    integ.reset()
    t_end = scene.run.t_end
    report = [t for t in scene.run.report_times if t <= t_end]
    state = model.initial_state()
    qs: dict[float, np.ndarray] = {}
    start = time.perf_counter()
    deadline = None if cap_s is None else start + cap_s

    def on_step(s):
        if time.perf_counter() > deadline:
            raise _Capped()

    def on_event(s):
        if s.t in report:
            qs[s.t] = s.q.copy()

    status = "ok"
    integ.prepare(model, state)
    if 0.0 in report:
        qs[0.0] = state.q.copy()
    try:
        drive_to(model, integ, scene, state, t_end, on_step if deadline else None, on_event)
    except _Capped:
        status = "capped"
    except SimulationError as exc:
        status = "failed: " + str(exc).split("\n")[0][:120]
    wall = time.perf_counter() - start
    q = np.array([qs[t] for t in report]) if status == "ok" else None
    return BenchRun(scene, model.n_el, scene.yarn.length, np.array(report), q, wall,
                    integ.steps, integ.rejected, int(getattr(integ, "newton_iterations", 0)),
                    status, float(state.t), [wall])


def repeats_for(wall_s: float, quick: bool) -> int:
    """How many times a run that took ``wall_s`` is timed in all (the median is kept)."""
    if quick:
        return 3 if wall_s < 0.3 else (2 if wall_s < 1.0 else 1)
    if wall_s < 0.5:
        return 5
    if wall_s < 2.0:
        return 3
    return 2 if wall_s < 8.0 else 1


def timed(scene: Scene, repeats: int | Callable[[float], int] = 1, cap_s: float | None = None,
          compiled: bool = True) -> BenchRun:
    """Run ``scene``, then repeat it; ``wall_s`` is the median of the repeats."""
    run = run_once(scene, cap_s, compiled)
    if not run.ok:
        return run
    n = repeats(run.wall_s) if callable(repeats) else int(repeats)
    for _ in range(max(0, n - 1)):
        again = run_once(scene, cap_s, compiled)
        if not again.ok:
            break
        run.walls.append(again.wall_s)
    run.wall_s = statistics.median(run.walls)
    return run


def warm_up(scenes: Iterable[Scene]) -> float:
    """Pay numba's compilation (or cache load) for each scene's terms and integrator
    with a few steps on 2 elements. Returns the seconds spent."""
    start = time.perf_counter()
    seen = set()
    for scene in scenes:
        key = (scene.source, scene.solver.integrator, scene.model.formulation,
               scene.yarn.nu_LT != 0.0 or scene.yarn.nu_TT != 0.0,
               tuple(scene.effects.names()),
               scene.effects.viscosity.model if scene.effects.viscosity else None,
               scene.effects.drag.model if scene.effects.drag else None)
        if key in seen:
            continue
        seen.add(key)
        t = 1e-6 if scene.solver.integrator == "rk45" else 3 * scene.solver.dt
        small = horizon(with_changes(scene, ["model.elements=2"]), t)
        run_once(small)
    return time.perf_counter() - start


def extrapolate_wall(wall_s: float, horizon_s: float, t_end_s: float) -> float:
    """Whole-run wall time from a run over the first ``horizon_s`` of ``t_end_s``:
    linear in simulated time (the step of an explicit method held by stability
    does not change over the run)."""
    return wall_s * (t_end_s / horizon_s)


# ----------------------------------------------------------------------------
# error metric
# ----------------------------------------------------------------------------

def points_along(q: np.ndarray, n_el: int, length: float, n_points: int = 17,
                 element: str = "beam") -> np.ndarray:
    """Positions ``(n_points, 3)`` [m] of the material points ``s = j L / (n_points - 1)``
    of the yarn with coordinates ``q``, interpolated with the shape functions of
    ``element`` (a name of :data:`~yarn_env.physics.elements.ELEMENTS`)."""
    kind = ELEMENTS[element]
    l = length / n_el
    s = np.linspace(0.0, length, n_points)
    e = np.minimum((s / l + 1e-9).astype(int), n_el - 1)
    x = np.clip(s - e * l, 0.0, l)
    S = kind.centre_shape(x, l)                                       # (p, n_shape)
    d = kind.node_dof
    E = np.lib.stride_tricks.sliding_window_view(q, 2 * d)[::d].reshape(n_el, kind.n_shape, 3)
    return np.einsum("pk,pkc->pc", S, E[e])


def _common_times(a: BenchRun, b: BenchRun):
    pairs = []
    for i, t in enumerate(a.report_times):
        j = np.flatnonzero(np.abs(b.report_times - t) <= 1e-12 * max(1.0, abs(t)))
        if j.size:
            pairs.append((i, int(j[0])))
    if not pairs:
        raise ValueError("the two runs share no report time")
    return pairs


def trajectory_error(a: BenchRun, b: BenchRun, n_points: int = 17) -> float:
    """Max over the shared report times of the max distance [m] between the two
    yarns at ``n_points`` common material points."""
    if a.q is None or b.q is None:
        return math.nan
    ea, eb = a.scene.model.element, b.scene.model.element
    return max(float(np.max(np.linalg.norm(points_along(a.q[i], a.n_el, a.length, n_points, ea)
                                           - points_along(b.q[j], b.n_el, b.length, n_points, eb),
                                           axis=1)))
               for i, j in _common_times(a, b))


def node_difference(a: BenchRun, b: BenchRun) -> float:
    """Max over the shared report times of the max node-position distance [m] (same mesh)."""
    if a.q is None or b.q is None:
        return math.nan
    if a.n_el != b.n_el:
        raise ValueError("node_difference needs the same mesh; use trajectory_error")
    n = a.n_el + 1
    return max(float(np.max(np.linalg.norm(a.q[i].reshape(n, -1)[:, :3]
                                           - b.q[j].reshape(n, -1)[:, :3], axis=1)))
               for i, j in _common_times(a, b))


# ----------------------------------------------------------------------------
# work-precision helpers
# ----------------------------------------------------------------------------

def pareto(points: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """The ``(time, error)`` points no other point beats in both (sorted by time)."""
    out, best = [], math.inf
    for t, e in sorted(p for p in points if math.isfinite(p[0]) and math.isfinite(p[1]) and p[1] > 0):
        if e < best:
            out.append((t, e))
            best = e
    return out


def time_at_error(points: Sequence[tuple[float, float]], error: float,
                  extrapolate: bool = False) -> tuple[float, str]:
    """Wall time at which the ``(time, error)`` work-precision line reaches ``error``:
    log-log interpolation on its Pareto front (``"interpolated"``). Above its largest
    error: the cheapest point (``"at most"``). Below its smallest error: with
    ``extrapolate`` the last segment's slope is continued (``"extrapolated"``),
    else the most accurate point is returned (``"below floor"``: the line cannot
    reach ``error``, and that time is a lower bound)."""
    front = pareto(points)
    if not front:
        return math.nan, "no points"
    if error >= front[0][1]:
        return front[0][0], "at most"
    lt = np.log([p[0] for p in front])
    le = np.log([p[1] for p in front])
    x = math.log(error)
    for k in range(len(front) - 1):
        if le[k + 1] <= x <= le[k]:
            w = (x - le[k]) / (le[k + 1] - le[k])
            return float(math.exp(lt[k] + w * (lt[k + 1] - lt[k]))), "interpolated"
    if not extrapolate or len(front) < 2:
        return front[-1][0], "below floor"
    slope = (lt[-1] - lt[-2]) / (le[-1] - le[-2])
    return float(math.exp(lt[-1] + slope * (x - le[-1]))), "extrapolated"


# ----------------------------------------------------------------------------
# output helpers
# ----------------------------------------------------------------------------

def _fmt(v, spec="") -> str:
    if v is None or v == "":
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        return format(v, spec or ".3g")
    return str(v)


def format_table(headers: Sequence[str], rows: Sequence[Sequence]) -> str:
    cells = [[str(h) for h in headers]] + [[_fmt(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = ["  ".join(c.rjust(w) if k else c.ljust(w) for k, (c, w) in enumerate(zip(r, widths)))
             for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def write_csv(path: Path, columns: Sequence[str], rows: Sequence[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in columns})


class Report:
    """Prints and keeps the text of a benchmark (written to ``NAME.txt``)."""

    def __init__(self):
        self.buf = io.StringIO()

    def __call__(self, text: str = "") -> None:
        print(text, flush=True)
        self.buf.write(text + "\n")

    def save(self, path: Path) -> None:
        path.write_text(self.buf.getvalue())


def _progress(total: int, desc: str):
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="run", leave=False, file=sys.stderr,
                mininterval=0.5, dynamic_ncols=True)


def _effects_text(scene: Scene) -> str:
    parts = []
    eff = scene.effects
    if eff.gravity is not None:
        parts.append("gravity")
    if eff.viscosity is not None:
        parts.append(f"viscosity:{eff.viscosity.model}")
    if eff.drag is not None:
        parts.append(f"drag:{eff.drag.model}")
    return "+".join(parts) or "none"


def describe(run: BenchRun) -> dict:
    """The scene-derived columns of a result row."""
    s = run.scene
    is_rk = s.solver.integrator == "rk45"
    return {"integrator": s.solver.integrator, "elements": s.model.elements,
            "dt": None if is_rk else s.solver.dt, "rho_inf": None if is_rk else s.solver.rho_inf,
            "rtol": s.solver.rtol if is_rk else None, "formulation": s.model.formulation,
            "nu": s.yarn.nu_LT, "effects": _effects_text(s), "t_end_s": s.run.t_end,
            "wall_s": run.wall_s, "repeats": len(run.walls), "steps": run.steps,
            "rejected": run.rejected, "newton_iterations": run.newton_iterations}


# ----------------------------------------------------------------------------
# references
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Settings:
    """Everything the sweep sizes depend on (``quick`` or full)."""

    quick: bool
    ref: tuple[int, float]             # elements, dt of the reference (rho 0.9)
    ref_next: tuple[int, float]        # the next-coarser reference
    elements: tuple[int, ...]
    dts: tuple[float, ...]
    rhos: tuple[float, ...]
    form_elements: tuple[int, ...]
    form_dt: float
    form_ref: tuple[int, float]
    form_ref_next: tuple[int, float]
    rk_horizon: float
    rk_elements: int
    rk_rtols: tuple[float, ...]
    rk_ref_rtol: tuple[float, float]   # reference, next-coarser
    rk_ga_dts: tuple[float, ...]
    probe_horizon: float
    cap_s: float
    budget_s: float

    @property
    def tag(self) -> str:
        return "quick" if self.quick else "full"


FULL = Settings(quick=False, ref=(128, 1.25e-4), ref_next=(64, 2.5e-4),
                elements=(2, 4, 8, 16, 32), dts=(4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4), rhos=(0.5, 0.9),
                form_elements=(4, 8, 16), form_dt=1e-3, form_ref=(64, 2.5e-4),
                form_ref_next=(32, 5e-4),
                rk_horizon=2e-3, rk_elements=8, rk_rtols=(1e-3, 1e-4, 1e-5, 1e-6, 1e-7),
                rk_ref_rtol=(1e-9, 1e-8),
                rk_ga_dts=(1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5, 1.5625e-5, 3.90625e-6,
                           9.765625e-7),
                probe_horizon=3e-6, cap_s=40.0, budget_s=18 * 60.0)
QUICK = Settings(quick=True, ref=(32, 2.5e-4), ref_next=(16, 5e-4),
                 elements=(4, 8), dts=(4e-3, 2e-3, 1e-3), rhos=(0.5,),
                 form_elements=(4,), form_dt=1e-3, form_ref=(16, 5e-4), form_ref_next=(8, 1e-3),
                 rk_horizon=1e-3, rk_elements=8, rk_rtols=(1e-3, 1e-6), rk_ref_rtol=(1e-9, 1e-8),
                 rk_ga_dts=(2.5e-4, 1.25e-4, 6.25e-5, 3.90625e-6),
                 probe_horizon=5e-7, cap_s=10.0, budget_s=105.0)


def settings(quick: bool) -> Settings:
    return QUICK if quick else FULL


REF_RHO = 0.5  # robust Newton at the references; at dt 1.25e-4 rho 0.9 differs by < 4e-4 m (Case 2)


def reference_path(out: Path, case: Case, tag: str) -> Path:
    return out / f"reference_{case.key}_{tag}.npz"


def save_reference(path: Path, run: BenchRun) -> None:
    np.savez_compressed(path, q=run.q, report_times=run.report_times, n_el=run.n_el,
                        length=run.length, dt=run.scene.solver.dt, wall_s=run.wall_s,
                        effects=_effects_text(run.scene))


def load_reference(path: Path, scene: Scene) -> BenchRun | None:
    """A reference saved by ``bench accuracy`` (``None`` if absent or for other effects)."""
    if not path.is_file():
        return None
    d = np.load(path)
    if str(d["effects"]) != _effects_text(scene):
        return None
    n_el = int(d["n_el"])
    ref_scene = with_changes(scene, [f"model.elements={n_el}", f"solver.dt={float(d['dt'])!r}"])
    return BenchRun(ref_scene, n_el, float(d["length"]), d["report_times"], d["q"],
                    float(d["wall_s"]), 0, 0, 0, "ok", float(d["report_times"][-1]),
                    [float(d["wall_s"])])


# ----------------------------------------------------------------------------
# bench accuracy
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class _Job:
    """One run of the accuracy sweep.

    ``label`` is unique within its case (the progress bar shows it); ``cap``:
    subject to the per-run cap and the sweep budget; ``repeats``: how often it
    is timed (None: :func:`repeats_for` its length); ``params``: the sweep
    values the tables are built from.
    """

    case: Case
    study: str
    label: str
    scene: Scene
    cap: bool = True
    repeats: int | None = None
    params: dict = field(default_factory=dict)

    @property
    def cost_key(self) -> tuple:
        """Runs with the same key estimate each other's cost (:meth:`_Sweep.estimate`)."""
        s = self.scene
        return (self.case.key, s.solver.integrator, s.model.elements, _effects_text(s))


class _Sweep:
    """Runs jobs under the per-run cap and the sweep's time budget (a deadline on
    the wall clock, ``time.time()``, so that workers in other processes share it)."""

    def __init__(self, st: Settings, deadline: float):
        self.st = st
        self.deadline = deadline
        self.cost: dict[tuple, float] = {}   # Job.cost_key -> wall per step

    def estimate(self, job: _Job) -> float | None:
        per = self.cost.get(job.cost_key)
        scene = job.scene
        if per is None or scene.solver.integrator == "rk45":
            return None
        return per * scene.run.t_end / scene.solver.dt

    def run(self, job: _Job) -> tuple[BenchRun | None, str]:
        """A timed run, or ``None`` and the reason it was skipped."""
        est = self.estimate(job)
        left = self.deadline - time.time()
        if job.cap and est is not None and est > self.st.cap_s:
            return None, f"skipped: estimated {est:.0f} s > per-run cap {self.st.cap_s:.0f} s"
        if job.cap and left < (est or 0.0) + 1.0:
            return None, f"skipped: sweep budget ({self.st.budget_s / 60:.0f} min) spent"
        run = timed(job.scene, job.repeats or (lambda w: repeats_for(w, self.st.quick)),
                    self.st.cap_s if job.cap else None)
        if run.ok and run.steps:
            per = run.wall_s / run.steps
            self.cost[job.cost_key] = max(self.cost.get(job.cost_key, 0.0), per)
        return run, ""


def _chains(jobs: Sequence[_Job]) -> list[list[int]]:
    """Indices of ``jobs`` in groups that must run in order in one place: the
    generalized-alpha runs of one cost key (a run's skip decision uses the cost
    of the ones before it); every RK45 run alone (no estimate)."""
    groups: dict[tuple, list[int]] = {}
    for i, job in enumerate(jobs):
        key = job.cost_key if job.scene.solver.integrator != "rk45" else ("rk45", i)
        groups.setdefault(key, []).append(i)
    return list(groups.values())


def _run_chain(task: tuple[Settings, float, list[_Job]]) -> list[tuple[BenchRun | None, str]]:
    """Worker task: warm up this process's kernels, then run the jobs in order."""
    st, deadline, jobs = task
    warm_up(j.scene for j in jobs)
    sw = _Sweep(st, deadline)
    return [sw.run(j) for j in jobs]


def run_jobs(jobs: Sequence[_Job], st: Settings, bar=None, workers: int = 1,
             address: str | None = None) -> list[tuple[BenchRun | None, str]]:
    """``(run, skip reason)`` of each job, in order. ``workers > 1`` or an
    ``address``: the chains of :func:`_chains` over Ray workers
    (:func:`yarn_env.parallel.parallel_map`); each run is timed in its worker
    alone, so wall times are those of runs side by side on the machine. ``bar``: a tqdm
    progress bar (optional)."""
    deadline = time.time() + st.budget_s
    if bar is None:
        from tqdm import tqdm
        bar = tqdm(total=len(jobs), disable=True)
    if workers == 1 and address is None:
        sw = _Sweep(st, deadline)
        out = []
        for job in jobs:
            bar.set_postfix_str(f"{job.case.key} {job.label}", refresh=True)
            out.append(sw.run(job))
            bar.update(1)
        return out
    from .parallel import parallel_map
    chains = _chains(jobs)
    bar.set_postfix_str(f"{len(chains)} chains on {workers} workers", refresh=True)
    done = parallel_map(_run_chain, [(st, deadline, [jobs[i] for i in c]) for c in chains],
                        workers, address, on_result=lambda k, r: bar.update(len(chains[k])))
    out: list = [None] * len(jobs)
    for chain, results in zip(chains, done):
        for i, res in zip(chain, results):
            out[i] = res
    return out


def _row(study: str, case: Case, method: str, run: BenchRun | None, error: float,
         status: str, note: str = "", scene: Scene | None = None, horizon_s=None,
         whole=None) -> dict:
    row = {"study": study, "case": case.key, "method": method, "error_m": error,
           "status": status, "note": note, "horizon_s": horizon_s}
    if run is not None:
        row.update(describe(run))
        row["wall_whole_run_s"] = run.wall_s if whole is None else whole
    elif scene is not None:
        s = scene
        row.update({"integrator": s.solver.integrator, "elements": s.model.elements,
                    "dt": s.solver.dt, "rho_inf": s.solver.rho_inf,
                    "formulation": s.model.formulation, "nu": s.yarn.nu_LT,
                    "effects": _effects_text(s), "t_end_s": s.run.t_end})
    return row


def _status(run: BenchRun | None, skip: str, cap_s: float) -> str:
    if run is None:
        return skip
    if run.status == "capped":
        return f"capped at {cap_s:.0f} s (reached t = {run.t_reached:.4g} s)"
    return run.status


def accuracy_plan(case: Case, st: Settings) -> list[_Job]:
    """The runs of one case's sweep, in the order the serial sweep runs them."""
    jobs: list[_Job] = []

    def add(study, label, scene, cap=True, repeats=None, **params):
        jobs.append(_Job(case, study, label, scene, cap, repeats, params))

    (rn, rdt), (nn, ndt) = st.ref, st.ref_next
    add("reference", "reference", variant(case, ga(rn, rdt, REF_RHO)), False, 1, n=rn, dt=rdt)
    add("reference", "next-coarser reference", variant(case, ga(nn, ndt, REF_RHO)), False, 1,
        n=nn, dt=ndt)
    for n in st.elements:
        for rho in st.rhos:
            for dt in st.dts:
                add("mesh-time", f"{n} el dt {dt:g} rho {rho:g}", variant(case, ga(n, dt, rho)),
                    n=n, rho=rho, dt=dt)
    (fn, fdt), (gn, gdt) = st.form_ref, st.form_ref_next
    add("formulation-reference", "nu=0.3 reference", variant(case, ga(fn, fdt, REF_RHO) + NU03),
        False, 1, n=fn, dt=fdt)
    add("formulation-reference", "nu=0.3 next-coarser reference",
        variant(case, ga(gn, gdt, REF_RHO) + NU03), False, 1, n=gn, dt=gdt)
    for form in ("ecm", "continuum"):
        for n in st.form_elements:
            sc = variant(case, ga(n, st.form_dt, 0.5) + NU03 + [f'model.formulation="{form}"'])
            add("formulation", f"{form} nu 0.3 {n} el", sc, form=form, n=n)
    H, ne = st.rk_horizon, st.rk_elements
    drop = ("viscosity",)
    for label, rtol in (("RK45 reference", st.rk_ref_rtol[0]),
                        ("RK45 next-coarser reference", st.rk_ref_rtol[1])):
        add("rk45-reference", label, horizon(variant(case, rk45(ne, rtol), drop), H), False, 1,
            rtol=rtol)
    for rho in st.rhos:
        for dt in st.rk_ga_dts:
            add("rk45-horizon-ga", f"horizon GA dt {dt:g} rho {rho:g}",
                horizon(variant(case, ga(ne, dt, rho), drop), H), rho=rho, dt=dt)
    for rtol in st.rk_rtols:
        add("rk45-horizon-rk", f"horizon RK45 rtol {rtol:g}",
            horizon(variant(case, rk45(ne, rtol), drop), H), rtol=rtol)
    add("rk45-probe", "RK45 probe", horizon(variant(case, rk45(ne, 1e-6)), st.probe_horizon),
        repeats=1)
    return jobs


def accuracy_jobs(st: Settings) -> int:
    return sum(len(accuracy_plan(case, st)) for case in CASES)


def bench_accuracy(quick: bool, out: Path, workers: int = 1, address: str | None = None) -> list[dict]:
    """The accuracy sweep; ``workers > 1`` (or a Ray ``address``) spreads its runs over
    Ray workers (:func:`run_jobs`): the same rows and tables, each run timed where it ran."""
    st = settings(quick)
    rep = Report()
    rows: list[dict] = []
    summary: dict[str, dict] = {}
    rep(f"yarn-env bench accuracy ({st.tag}): work-precision of Case 1 and Case 2")
    rep(f"error = max over report times of the max distance [m] at 17 material points s = jL/16 "
        f"against a reference the tool computes; wall = median of repeats after warm-up; "
        f"per-run cap {st.cap_s:.0f} s, sweep budget {st.budget_s / 60:.1f} min")
    if workers > 1 or address is not None:
        rep(f"runs spread over {workers} Ray workers" + (f" at {address}" if address else " (local)")
            + ": each wall time is that of a run beside the others")
    t0 = time.perf_counter()
    warm = []
    for case in CASES:
        base = variant(case)
        warm += [base, variant(case, rk45(2, 1e-6)), variant(case, NU03),
                 variant(case, NU03 + ['model.formulation="continuum"']),
                 variant(case, rk45(2, 1e-6), drop=("viscosity",))]
    rep(f"warm-up (numba compilation or cache load): {warm_up(warm):.1f} s")
    plans = {case.key: accuracy_plan(case, st) for case in CASES}
    jobs = [job for case in CASES for job in plans[case.key]]
    bar = _progress(len(jobs), "bench accuracy")
    try:
        results = run_jobs(jobs, st, bar, workers, address)
    finally:
        bar.close()
    k = 0
    for case in CASES:
        n = len(plans[case.key])
        summary[case.key] = _accuracy_case(case, st, plans[case.key], results[k:k + n], rows, rep)
        k += n
    total = time.perf_counter() - t0

    # ---- the tables -------------------------------------------------------
    for case in CASES:
        s = summary[case.key]
        rep()
        rep(f"== {case.title}: elements x generalized-alpha dt x rho_inf (whole run, "
            f"scene effects {s['effects']}) ==")
        rep(f"reference: {s['ref_label']}, {s['ref_wall']:.1f} s; next-coarser {s['next_label']}: "
            f"difference {s['ref_diff']:.2e} m (smallest error in the table: {s['min_err']:.2e} m)")
        sub = [r for r in rows if r["case"] == case.key and r["study"] == "mesh-time"]
        rep(format_table(("elements", "dt", "rho_inf", "wall_s", "rep", "steps", "rej",
                          "error_m", "status"),
                         [(r.get("elements"), r.get("dt"), r.get("rho_inf"), r.get("wall_s"),
                           r.get("repeats"), r.get("steps"), r.get("rejected"), r["error_m"],
                           r["status"]) for r in sub]))
        front = sorted((r for r in sub if r.get("pareto")), key=lambda r: r["wall_s"])
        rep(f"frontier (no run both faster and more accurate): " + "; ".join(
            f"{r['elements']} el dt {r['dt']:g} rho {r['rho_inf']:g}: {r['error_m']:.2e} m "
            f"in {r['wall_s']:.2f} s" for r in front))
        rep()
        rep(f"-- formulation at nu_LT = nu_TT = 0.3 (with the default nu = 0 'ecm' and "
            f"'continuum' are the same law: not swept), dt {st.form_dt:g}, rho 0.5 --")
        rep(f"reference: ecm {s['form_ref_label']}; next-coarser {s['form_next_label']}: "
            f"difference {s['form_ref_diff']:.2e} m")
        sub = [r for r in rows if r["case"] == case.key and r["study"] == "formulation"]
        rep(format_table(("formulation", "elements", "wall_s", "rep", "steps", "rej", "error_m",
                          "status"),
                         [(r.get("formulation"), r.get("elements"), r.get("wall_s"),
                           r.get("repeats"), r.get("steps"), r.get("rejected"), r["error_m"],
                           r["status"]) for r in sub]))
        rep()
        rep(f"-- RK45 (ODE45) vs generalized-alpha: first {st.rk_horizon * 1e3:g} ms, "
            f"{st.rk_elements} elements, {s['rk_effects']} (viscosity dropped: see the probe) --")
        rep(f"reference: RK45 rtol {st.rk_ref_rtol[0]:g}; vs rtol {st.rk_ref_rtol[1]:g}: "
            f"{s['rk_ref_diff']:.2e} m; vs generalized-alpha dt {min(st.rk_ga_dts):g}: "
            f"{s['rk_ref_ga_diff']:.2e} m")
        sub = [r for r in rows if r["case"] == case.key and r["study"] == "rk45-horizon"]
        rep(format_table(("method", "wall_s", "whole_run_s", "rep", "steps", "error_m",
                          "ga_at_equal_err_s", "rk45/ga", "status"),
                         [(r["method"], r.get("wall_s"), r.get("wall_whole_run_s"),
                           r.get("repeats"), r.get("steps"), r["error_m"], r.get("ga_equal_s"),
                           r.get("cost_ratio"), r["status"]) for r in sub]))
        pr = [r for r in rows if r["case"] == case.key and r["study"] == "rk45-probe"]
        for r in pr:
            rep(f"probe with the scene's effects ({r.get('effects')}), RK45 rtol 1e-6, "
                f"{r.get('elements')} el, first {r['horizon_s'] * 1e6:g} us: {r['status']} "
                f"{r.get('note', '')}")
        if s.get("rk_ratio_text"):
            rep(s["rk_ratio_text"])
    rep()
    rep(f"total {total:.0f} s ({total / 60:.1f} min)")

    out.mkdir(parents=True, exist_ok=True)
    for case in CASES:
        save_reference(reference_path(out, case, st.tag), summary[case.key]["ref"])
    write_csv(out / "accuracy.csv", ACCURACY_COLUMNS, rows)
    rep.save(out / "accuracy.txt")
    try:
        plot_work_precision(rows, summary, out / "accuracy.png", st)
        print(f"wrote {out / 'accuracy.csv'}, {out / 'accuracy.txt'}, {out / 'accuracy.png'}")
    except Exception as exc:  # pragma: no cover - plotting is a convenience
        print(f"wrote {out / 'accuracy.csv'}, {out / 'accuracy.txt'} (plot failed: {exc})")
    return rows


def _accuracy_case(case: Case, st: Settings, jobs: Sequence[_Job], results: Sequence,
                   rows: list, rep) -> dict:
    """The rows and summary of one case from its jobs (:func:`accuracy_plan`) and their
    ``(run, skip)`` results."""
    out = {}
    base = variant(case)
    out["effects"] = _effects_text(base)
    done = list(zip(jobs, results))

    def of(study):
        return [(j, run, skip) for j, (run, skip) in done if j.study == study]

    # ---- reference and its convergence -------------------------------------
    (rj, ref, _), (nj, nxt, _) = of("reference")
    rn, rdt, nn, ndt = rj.params["n"], rj.params["dt"], nj.params["n"], nj.params["dt"]
    if not ref.ok:
        raise SimulationError(f"{case.key}: the reference run failed ({ref.status})", 0.0, 0)
    out["ref"] = ref
    out["ref_label"] = f"{rn} el, dt {rdt:g}, rho {REF_RHO:g}"
    out["next_label"] = f"{nn} el, dt {ndt:g}"
    out["ref_wall"] = ref.wall_s
    out["ref_diff"] = trajectory_error(nxt, ref)
    rows.append(_row("reference", case, f"GA {rn} el dt {rdt:g}", ref, 0.0, "reference"))
    rows.append(_row("reference", case, f"GA {nn} el dt {ndt:g}", nxt, out["ref_diff"],
                     "next-coarser reference", "difference to the reference"))

    # ---- elements x dt x rho ----------------------------------------------
    pts = []
    for job, run, skip in of("mesh-time"):
        n, rho = job.params["n"], job.params["rho"]
        err = trajectory_error(run, ref) if run is not None and run.ok else math.nan
        r = _row("mesh-time", case, f"GA rho {rho:g}, {n} el", run, err,
                 _status(run, skip, st.cap_s), scene=job.scene)
        rows.append(r)
        if math.isfinite(err):
            pts.append((run.wall_s, err, r))
    front = pareto([(t, e) for t, e, _ in pts])
    for t, e, r in pts:
        r["pareto"] = (t, e) in front
    out["min_err"] = min((e for _, e, _ in pts), default=math.nan)
    out["front"] = front

    # ---- formulation at nu = 0.3 -------------------------------------------
    (fj, fref, _), (gj, fnext, _) = of("formulation-reference")
    fn, fdt, gn, gdt = fj.params["n"], fj.params["dt"], gj.params["n"], gj.params["dt"]
    out["form_ref_label"] = f"{fn} el, dt {fdt:g}, nu 0.3"
    out["form_next_label"] = f"{gn} el, dt {gdt:g}"
    out["form_ref_diff"] = trajectory_error(fnext, fref) if fref.ok else math.nan
    rows.append(_row("formulation-reference", case, f"ecm nu 0.3 {fn} el dt {fdt:g}", fref, 0.0,
                     fref.status if not fref.ok else "reference"))
    rows.append(_row("formulation-reference", case, f"ecm nu 0.3 {gn} el dt {gdt:g}", fnext,
                     out["form_ref_diff"], "next-coarser reference"))
    for job, run, skip in of("formulation"):
        form, n = job.params["form"], job.params["n"]
        err = trajectory_error(run, fref) if run is not None and run.ok and fref.ok else math.nan
        rows.append(_row("formulation", case, f"{form} nu 0.3, {n} el", run, err,
                         _status(run, skip, st.cap_s), scene=job.scene))

    # ---- RK45 against generalized-alpha on a short horizon ------------------
    H, ne = st.rk_horizon, st.rk_elements
    T = base.run.t_end
    out["rk_effects"] = _effects_text(variant(case, drop=("viscosity",)))
    (_, rref, _), (_, rnext, _) = of("rk45-reference")
    out["rk_ref_diff"] = trajectory_error(rnext, rref)
    rows.append(_row("rk45-reference", case, f"RK45 rtol {st.rk_ref_rtol[0]:g}", rref, 0.0,
                     "reference", horizon_s=H))
    rows.append(_row("rk45-reference", case, f"RK45 rtol {st.rk_ref_rtol[1]:g}", rnext,
                     out["rk_ref_diff"], "next-coarser reference", horizon_s=H))
    ga_pts, ga_rows = [], []
    for job, run, skip in of("rk45-horizon-ga"):
        rho, dt = job.params["rho"], job.params["dt"]
        err = trajectory_error(run, rref) if run is not None and run.ok else math.nan
        whole = extrapolate_wall(run.wall_s, H, T) if run is not None and run.ok else None
        r = _row("rk45-horizon", case, f"GA rho {rho:g} dt {dt:g}", run, err,
                 _status(run, skip, st.cap_s) if run is None or not run.ok else "extrapolated",
                 scene=job.scene, horizon_s=H, whole=whole)
        rows.append(r)
        ga_rows.append(r)
        if math.isfinite(err):
            ga_pts.append((run.wall_s, err))
    finest = [r for r in ga_rows if r.get("dt") == min(st.rk_ga_dts)]
    out["rk_ref_ga_diff"] = min((r["error_m"] for r in finest), default=math.nan)
    ratios = []
    front = pareto(ga_pts)
    for job, run, skip in of("rk45-horizon-rk"):
        rtol = job.params["rtol"]
        err = trajectory_error(run, rref) if run is not None and run.ok else math.nan
        whole = extrapolate_wall(run.wall_s, H, T) if run is not None and run.ok else None
        r = _row("rk45-horizon", case, f"RK45 rtol {rtol:g}", run, err,
                 _status(run, skip, st.cap_s) if run is None or not run.ok else "extrapolated",
                 scene=job.scene, horizon_s=H, whole=whole)
        if math.isfinite(err) and front:
            t_ga, how = time_at_error(ga_pts, max(err, 1e-300))
            r["ga_equal_s"] = t_ga
            r["cost_ratio"] = run.wall_s / t_ga
            r["note"] = ("GA time at equal error " + how if how != "below floor" else
                         f"error below every GA run's (min {front[-1][1]:.2g} m): ratio to GA's "
                         "most accurate run, a lower bound at any error GA reaches")
            ratios.append((r["cost_ratio"], err, how, run))
        rows.append(r)
    if ratios and front:
        lo = min(x[0] for x in ratios)
        hows = {x[2] for x in ratios}
        h_mean = [x[3].scene.run.t_end / max(1, x[3].steps) for x in ratios]
        cheap = front[0]
        rk_min = min(x[3].wall_s for x in ratios)
        if hows == {"below floor"}:
            best = front[-1]
            best_dt = [r.get("dt") for r in ga_rows if r.get("wall_s") == best[0]
                       and r["error_m"] == best[1]]
            out["rk_ratio_text"] = (
                f"=> {case.key}: RK45's mean step {min(h_mean):.2g} to {max(h_mean):.2g} s over "
                f"rtol {min(st.rk_rtols):g} to {max(st.rk_rtols):g} ("
                + ("held by stability: the cost hardly changes with rtol"
                   if max(h_mean) < 1.3 * min(h_mean) else "stability and accuracy")
                + f"); its errors ({max(x[1] for x in ratios):.2g} m or less) are below every "
                f"generalized-alpha run's (most accurate {best[1]:.2g} m at dt "
                f"{(best_dt or [math.nan])[0]:g}): no equal-error point; at any error GA reaches, "
                f"RK45 costs at least {lo:.2g}x GA (vs GA's most accurate run), and "
                f"{rk_min / cheap[0]:.0f}x GA's cheapest run ({cheap[1]:.2g} m, far below the "
                f"mesh error). Whole run, extrapolated: RK45 {extrapolate_wall(rk_min, H, T):.0f} s.")
        else:
            out["rk_ratio_text"] = (
                f"=> {case.key}: at equal error RK45 costs {lo:.0f}x to "
                f"{max(x[0] for x in ratios):.0f}x the generalized-alpha time "
                f"({ne} el, first {H * 1e3:g} ms, viscosity off; GA time {', '.join(sorted(hows))})")

    # ---- RK45 probe with the scene's own effects -----------------------------
    ph = st.probe_horizon
    ((job, run, skip),) = of("rk45-probe")
    sc = job.scene
    if run is not None and run.ok:
        whole = extrapolate_wall(run.wall_s, ph, T)
        ga_whole = [r["wall_s"] for r in rows if r["case"] == case.key and r["study"] == "mesh-time"
                    and r.get("elements") == ne and r.get("dt") == 1e-3 and r.get("rho_inf") == 0.5
                    and r.get("wall_s")]
        ratio = f", {whole / ga_whole[0]:.2g}x the GA dt 1e-3 whole run" if ga_whole else ""
        note = (f"{run.steps} steps (mean h = {ph / max(run.steps, 1):.2g} s) in {run.wall_s:.2f} s"
                f" -> whole run {whole:.3g} s = {whole / 86400:.3g} days (extrapolated{ratio}; "
                "no error: the horizon is too short)")
        rows.append(_row("rk45-probe", case, "RK45 rtol 1e-06 (scene effects)", run, math.nan,
                         "extrapolated", note, horizon_s=ph, whole=whole))
    else:
        rows.append(_row("rk45-probe", case, "RK45 rtol 1e-06 (scene effects)", run, math.nan,
                         _status(run, skip, st.cap_s), scene=sc, horizon_s=ph))
    return out


# ----------------------------------------------------------------------------
# plot
# ----------------------------------------------------------------------------

def plot_work_precision(rows: list[dict], summary: dict, path: Path, st: Settings) -> Path:
    """Log-log error vs wall time: one line per method (elements x rho_inf over dt on the
    whole run; generalized-alpha and RK45 on the short horizon, time extrapolated)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(CASES), figsize=(6.2 * len(CASES), 9.5), squeeze=False)
    cmap = plt.get_cmap("viridis")
    for c, case in enumerate(CASES):
        ax = axes[0, c]
        sub = [r for r in rows if r["case"] == case.key and r["study"] == "mesh-time"
               and isinstance(r.get("error_m"), float) and math.isfinite(r["error_m"])]
        els = sorted({r["elements"] for r in sub})
        for i, n in enumerate(els):
            for rho, ls, mk in ((0.5, "-", "o"), (0.9, "--", "s")):
                pts = sorted((r["wall_s"], r["error_m"]) for r in sub
                             if r["elements"] == n and r["rho_inf"] == rho)
                if pts:
                    ax.plot(*zip(*pts), ls, marker=mk, ms=4,
                            color=cmap(i / max(1, len(els) - 1) * 0.9),
                            label=f"GA {n} el, rho {rho:g}")
        front = summary.get(case.key, {}).get("front", [])
        if front:
            ax.plot(*zip(*front), "-", color="k", lw=3, alpha=0.25, label="frontier")
        diff = summary.get(case.key, {}).get("ref_diff")
        if diff and math.isfinite(diff):
            ax.axhline(diff, color="grey", ls=":", label="reference vs next-coarser")
        ax.set(xscale="log", yscale="log", xlabel="wall time [s] (whole run)",
               ylabel="max position error [m]", title=f"{case.title}: dt swept along each line")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6.5, ncol=2)

        ax = axes[1, c]
        sub = [r for r in rows if r["case"] == case.key and r["study"] == "rk45-horizon"
               and isinstance(r.get("error_m"), float) and math.isfinite(r["error_m"])
               and r["error_m"] > 0]
        for rho, col in ((0.5, "C0"), (0.9, "C2")):
            pts = sorted((r["wall_whole_run_s"], r["error_m"]) for r in sub
                         if r["integrator"] == "generalized-alpha" and r["rho_inf"] == rho)
            if pts:
                ax.plot(*zip(*pts), "-o", ms=4, color=col, label=f"GA rho {rho:g} (dt swept)")
        pts = sorted((r["wall_whole_run_s"], r["error_m"]) for r in sub if r["integrator"] == "rk45")
        if pts:
            ax.plot(*zip(*pts), "-^", ms=5, color="C3", label="RK45 (rtol swept)")
        ax.set(xscale="log", yscale="log",
               xlabel=f"wall time [s], extrapolated from the first {st.rk_horizon * 1e3:g} ms to "
                      "the whole run",
               ylabel=f"max position error at t = {st.rk_horizon * 1e3:g} ms [m]",
               title=f"{case.key}: RK45 vs GA, {st.rk_elements} el, viscosity off")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"yarn-env bench accuracy ({st.tag})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------
# bench effects
# ----------------------------------------------------------------------------

EFFECT_VARIANTS = (
    # label, overrides, dropped effects
    ("bundled scene", [], ()),
    ("gravity only", [], ("viscosity", "drag")),
    ("viscosity none", [], ("viscosity",)),
    ("viscosity axial", ['effects.viscosity.model="axial"'], ()),
    ("viscosity relaxation", ['effects.viscosity.model="relaxation"'], ()),
    ("drag none", [], ("drag",)),
    ("drag crossflow", ['effects.drag.model="crossflow"'], ()),
    ("formulation continuum, nu 0", ['model.formulation="continuum"'], ()),
    ("formulation ecm, nu 0.3", NU03, ()),
    ("formulation continuum, nu 0.3", NU03 + ['model.formulation="continuum"'], ()),
)


def bench_effects(quick: bool, out: Path) -> list[dict]:
    rep = Report()
    case = CASE["case1"]
    base = variant(case)
    reps = 1 if quick else 3
    rep(f"yarn-env bench effects ({'quick' if quick else 'full'}): {case.title}, "
        f"{base.model.elements} elements, generalized-alpha dt {base.solver.dt:g}, "
        f"rho_inf {base.solver.rho_inf:g}; wall = median of {reps} after warm-up")
    scenes = [(label, variant(case, ov, drop)) for label, ov, drop in EFFECT_VARIANTS]
    rep(f"warm-up: {warm_up(s for _, s in scenes):.1f} s")
    runs = {}
    bar = _progress(len(scenes), "bench effects")
    try:
        for label, sc in scenes:
            bar.set_postfix_str(label, refresh=True)
            runs[label] = timed(sc, reps)
            bar.update(1)
    finally:
        bar.close()
    bundled = runs["bundled scene"]
    g = runs["gravity only"]
    g_step = g.wall_s / g.steps if g.ok and g.steps else math.nan
    rows = []
    for label, sc in scenes:
        r = runs[label]
        eff = sc.effects
        row = {"variant": label, "viscosity": eff.viscosity.model if eff.viscosity else "none",
               "drag": eff.drag.model if eff.drag else "none", "formulation": sc.model.formulation,
               "nu": sc.yarn.nu_LT, "wall_s": r.wall_s, "repeats": len(r.walls), "steps": r.steps,
               "status": r.status}
        if r.ok and r.steps:
            row["ms_per_step"] = 1e3 * r.wall_s / r.steps
            row["newton_per_step"] = r.newton_iterations / r.steps
            row["ms_per_newton"] = 1e3 * r.wall_s / max(1, r.newton_iterations)
            row["step_cost_vs_gravity_only"] = (r.wall_s / r.steps) / g_step
            row["diff_to_bundled_m"] = node_difference(r, bundled)
        rows.append(row)
    ecm3, cont3 = runs["formulation ecm, nu 0.3"], runs["formulation continuum, nu 0.3"]
    if ecm3.ok and cont3.ok:
        d = node_difference(cont3, ecm3)
        for row in rows:
            if row["variant"] == "formulation continuum, nu 0.3":
                row["note"] = f"{d:.3g} m from ecm at nu 0.3"
    rep()
    rep(format_table(("variant", "wall_s", "rep", "steps", "ms/step", "newton/step",
                      "ms/newton", "step cost / gravity-only", "diff to bundled [m]", "status",
                      "note"),
                     [(r["variant"], r["wall_s"], r["repeats"], r["steps"], r.get("ms_per_step"),
                       r.get("newton_per_step"), r.get("ms_per_newton"),
                       r.get("step_cost_vs_gravity_only"),
                       r.get("diff_to_bundled_m"), r["status"], r.get("note", ""))
                      for r in rows]))
    rep("diff to bundled: max over the report times of the max node-position distance to the "
        f"bundled scene ({_effects_text(base)}), same mesh and step")
    for tag in ("full", "quick"):
        ref = load_reference(reference_path(out, case, tag), base)
        if ref is not None and bundled.ok:
            rep(f"for scale: the bundled scene's own discretization error at {bundled.n_el} "
                f"elements is {trajectory_error(bundled, ref):.3g} m (against the {ref.n_el}-element "
                f"reference of bench accuracy, 17 material points)")
            break
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "effects.csv", EFFECTS_COLUMNS, rows)
    rep.save(out / "effects.txt")
    print(f"wrote {out / 'effects.csv'}, {out / 'effects.txt'}")
    return rows


# ----------------------------------------------------------------------------
# bench speed
# ----------------------------------------------------------------------------

WARMUP_SNIPPET = (
    "import time, sys\n"
    "t = time.perf_counter()\n"
    "from yarn_env.scene import load_scene\n"
    "from yarn_env.simulate import simulate\n"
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
    from .presets import PRESETS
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
    rep = Report()
    st = settings(quick)
    case = CASE["case1"]
    base = variant(case, ["model.elements=8", 'solver.integrator="generalized-alpha"',
                          "solver.dt=1e-3"])
    reps = 3 if quick else 5
    rep(f"yarn-env bench speed ({st.tag}): {case.title}, 8 elements, generalized-alpha dt 1e-3, "
        f"rho_inf {base.solver.rho_inf:g}, {base.run.t_end:g} s; wall = median of {reps} after "
        "warm-up")
    from .presets import PRESETS
    runs_spec = [("gravity only (baseline)", variant(base, drop=("viscosity", "drag")), True),
                 (f"scene effects ({_effects_text(base)})", base, True),
                 ("scene effects, Newton loop in Python (LAPACK band LU)", base, False)]
    for name, kv in PRESETS.items():
        ov = [f"{sec}.{k}={v!r}" for sec, kv2 in kv.items() for k, v in kv2.items()]
        desc = ", ".join(f"{k} {v:g}" for sec, kv2 in kv.items() for k, v in kv2.items())
        runs_spec.append((f"preset {name} ({desc})", variant(case, ov), True))
    rep(f"warm-up: {warm_up(s for _, s, _ in runs_spec):.1f} s")

    ref = None
    for tag in (st.tag, "full", "quick"):
        ref = load_reference(reference_path(out, case, tag), base)
        if ref is not None:
            rep(f"reference: {reference_path(out, case, tag)} ({ref.n_el} el, dt "
                f"{ref.scene.solver.dt:g}) from bench accuracy")
            break
    n_jobs = len(runs_spec) + (0 if ref else 1) + 2 + 3
    bar = _progress(n_jobs, "bench speed")
    try:
        if ref is None:
            n, dt = st.ref
            bar.set_postfix_str("reference", refresh=True)
            ref = run_once(variant(case, ga(n, dt, REF_RHO)))
            bar.update(1)
            rep(f"reference: computed here, {n} el, dt {dt:g}, rho {REF_RHO:g} ({ref.wall_s:.1f} s;"
                " run bench accuracy first to reuse its reference)")
        rows, baseline = [], None
        for label, sc, compiled in runs_spec:
            bar.set_postfix_str(label, refresh=True)
            r = timed(sc, reps, compiled=compiled)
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
        warm_rows = []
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
        env_rows = []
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

    for label, tot, imp, first, second in warm_rows:
        rows.append({"run": "numba warm-up: " + label, "wall_s": tot,
                     "note": f"import {imp:.2f} s, first simulate {first:.2f} s, "
                             f"second {second:.3f} s"})
    for mode, steps, wall, sps, note in env_rows:
        rows.append({"run": "env " + mode, "steps": steps, "wall_s": wall,
                     "note": f"{sps:.1f} steps/s; {note}"})
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "speed.csv", SPEED_COLUMNS, rows)
    rep.save(out / "speed.txt")
    print(f"wrote {out / 'speed.csv'}, {out / 'speed.txt'}")
    return rows


# ----------------------------------------------------------------------------
# entry point
# ----------------------------------------------------------------------------

#: the files each benchmark writes into its ``--out`` folder (overwritten on a rerun)
OUTPUT_FILES = {"accuracy": ("accuracy.csv", "accuracy.txt", "accuracy.png"),
                "speed": ("speed.csv", "speed.txt"),
                "effects": ("effects.csv", "effects.txt")}


def check_out_folder(out: Path, what: str) -> None:
    """Make the ``--out`` folder and check every file ``what`` will write there,
    before any work: :class:`YarnEnvError` for a path that is not a folder, a
    folder that cannot be created or written, or an output name taken by a folder.
    (The reference ``.npz`` files of ``accuracy`` are checked the same way.)"""
    if out.exists() and not out.is_dir():
        raise YarnEnvError(f"--out {out}: is not a folder; give a folder for the benchmark's files")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise YarnEnvError(f"--out {out}: cannot create the folder "
                           f"({exc.strerror or type(exc).__name__})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise YarnEnvError(f"--out {out}: the folder is not writable")
    names = list(OUTPUT_FILES.get(what, ()))
    if what == "accuracy":
        names += [p.name for p in out.glob("reference_*.npz")]
    for name in names:
        path = out / name
        if path.exists() and not path.is_file():
            raise YarnEnvError(f"--out {out}: {path}: is a folder or not a regular file")


def run_bench(args) -> int:
    """``yarn-env bench accuracy|speed|effects [--quick] [--out DIR]``."""
    out = Path(getattr(args, "out", None) or "bench_out")
    quick = bool(getattr(args, "quick", False))
    what = args.what
    workers = getattr(args, "workers", 1)
    address = getattr(args, "ray_address", None)
    check_workers(workers, address)
    if what != "accuracy" and (workers > 1 or address is not None):
        raise UsageError(f"--workers {workers}: only 'bench accuracy' runs on several workers "
                         f"(speed and effects time their runs alone)")
    check_out_folder(out, what)
    if what == "accuracy":
        bench_accuracy(quick, out, workers, address)
    elif what == "speed":
        bench_speed(quick, out)
    elif what == "effects":
        bench_effects(quick, out)
    else:  # pragma: no cover - argparse restricts the choices
        raise ValueError(what)
    return 0


def script_main(what: str, argv=None, description: str = "") -> int:
    """Entry point of the thin scripts in ``benchmarks/``: ``[--quick] [--out DIR]``."""
    import argparse
    ap = argparse.ArgumentParser(description=description or f"yarn-env bench {what}")
    ap.add_argument("--quick", action="store_true", help="a small sweep (about 1-2 minutes)")
    ap.add_argument("--out", default="bench_out", help="folder for the CSV, text and plots")
    if what == "accuracy":
        add_worker_args(ap)
    args = ap.parse_args(argv)
    args.what = what
    return run_bench(args)
