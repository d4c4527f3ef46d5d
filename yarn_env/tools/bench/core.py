"""The benchmarks' shared pieces: cases and scene variants, timed runs, the error metric, work-precision helpers, output and references (:mod:`yarn_env.tools.bench`)."""
from __future__ import annotations

import copy
import csv
import io
import math
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from ...scene.bundled import scenes_dir
from ...physics.elements import ELEMENTS
from ...errors import SimulationError
from ...solvers import make_integrator
from ...physics.model import build_model
from ...safe_write import FileId, atomic_path, file_id
from ...scene import DEFAULT_ELEMENT, Scene, load_scene, parse_scene, with_changes
from ...runtime.simulate import drive_to



SCENES_DIR = scenes_dir()

#: columns of ``accuracy.csv`` (in this order)
ACCURACY_COLUMNS = ("study", "case", "method", "integrator", "elements", "dt", "rho_inf", "rtol",
                    "formulation", "nu", "effects", "horizon_s", "t_end_s", "wall_s",
                    "wall_whole_run_s", "repeats", "steps", "rejected", "newton_iterations",
                    "error_m", "status", "note", "element")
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


#: the beam element at a Poisson ratio of 0.3 (the formulation studies: the cable element has
#: no section law and no formulation)
NU03 = ['model.element="beam"', "yarn.nu_LT=0.3", "yarn.nu_TT=0.3"]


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


def run_once(scene: Scene, cap_s: float | None = None) -> BenchRun:
    """Run ``scene`` as :func:`~yarn_env.runtime.simulate.simulate` does, keeping the
    coordinates at its report times; stop (``status = "capped"``) once the
    wall time passes ``cap_s`` (checked after each accepted step)."""
    model = build_model(scene)
    integ = make_integrator(scene.solver)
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


def timed(scene: Scene, repeats: int | Callable[[float], int] = 1,
          cap_s: float | None = None) -> BenchRun:
    """Run ``scene``, then repeat it; ``wall_s`` is the median of the repeats."""
    run = run_once(scene, cap_s)
    if not run.ok:
        return run
    n = repeats(run.wall_s) if callable(repeats) else int(repeats)
    for _ in range(max(0, n - 1)):
        again = run_once(scene, cap_s)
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
        key = (scene.source, scene.solver.integrator, scene.model.element, scene.model.formulation,
               scene.yarn.nu_LT != 0.0 or scene.yarn.nu_TT != 0.0,
               scene.effects.tags())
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
    ``element`` (a name of :data:`~yarn_env.physics.elements.ELEMENTS`; the coordinates
    after the centre line's, the rod's directors, are not used)."""
    kind = ELEMENTS[element]
    l = length / n_el
    s = np.linspace(0.0, length, n_points)
    e = np.minimum((s / l + 1e-9).astype(int), n_el - 1)
    x = np.clip(s - e * l, 0.0, l)
    S = kind.centre_shape(x, l)                                       # (p, n_shape)
    d = kind.node_dof
    centre = np.asarray(q)[:d * (n_el + 1)]      # the centre line (the rod's directors follow)
    E = np.lib.stride_tricks.sliding_window_view(centre, 2 * d)[::d].reshape(n_el, kind.n_shape, 3)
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


def output_ids(paths) -> dict:
    """``{path: file_id}`` of a benchmark's output files when it starts
    (:func:`~yarn_env.safe_write.file_id`, None where there is none): a rerun replaces its
    own earlier files, never one that another run wrote meanwhile."""
    return {Path(p): file_id(p) for p in paths}


#: the last column of the CSV of a benchmark an interrupt stopped: on every row, how much of
#: it was done (``"58 of 276 runs"``); a whole benchmark's CSV has no such column
PARTIAL_COLUMN = "partial"


def write_csv(path: Path, columns: Sequence[str], rows: Sequence[dict],
              replaces: FileId | None = None, partial: str | None = None) -> None:
    """``rows`` as CSV with the header ``columns``, written whole to ``path``
    (:func:`~yarn_env.safe_write.atomic_path`; ``replaces``: the file there at the start).
    ``partial`` (an interrupted benchmark): a last column :data:`PARTIAL_COLUMN` holding
    it on every row."""
    columns = list(columns) + ([PARTIAL_COLUMN] if partial else [])
    with atomic_path(path, replaces, "--out") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            r = {**r, PARTIAL_COLUMN: partial} if partial else r
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in columns})


class Report:
    """Prints and keeps the text of a benchmark (written to ``NAME.txt``)."""

    def __init__(self):
        self.buf = io.StringIO()

    def __call__(self, text: str = "") -> None:
        print(text, flush=True)
        self.buf.write(text + "\n")

    def save(self, path: Path, replaces: FileId | None = None) -> None:
        """The text so far, written whole to ``path`` (``replaces``: see :func:`write_csv`)."""
        with atomic_path(path, replaces, "--out") as tmp:
            tmp.write_text(self.buf.getvalue())


def _progress(total: int, desc: str):
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="run", leave=False, file=sys.stderr,
                mininterval=0.5, dynamic_ncols=True)


def _effects_text(scene: Scene) -> str:
    return "+".join(scene.effects.tags()) or "none"


def describe(run: BenchRun) -> dict:
    """The scene-derived columns of a result row."""
    s = run.scene
    is_rk = s.solver.integrator == "rk45"
    return {"integrator": s.solver.integrator, "elements": s.model.elements,
            "dt": None if is_rk else s.solver.dt, "rho_inf": None if is_rk else s.solver.rho_inf,
            "rtol": s.solver.rtol if is_rk else None, "formulation": s.model.formulation,
            "element": s.model.element,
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
    #: the element kinds of the mesh-time sweep, each against its own reference (the
    #: default element first: its reference is the one ``speed`` and ``effects`` reuse)
    element_axis: tuple[str, ...] = (DEFAULT_ELEMENT, "beam")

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
                probe_horizon=3e-6, cap_s=40.0, budget_s=40 * 60.0)
QUICK = Settings(quick=True, ref=(32, 2.5e-4), ref_next=(16, 5e-4),
                 elements=(4, 8), dts=(4e-3, 2e-3, 1e-3), rhos=(0.5,),
                 form_elements=(4,), form_dt=1e-3, form_ref=(16, 5e-4), form_ref_next=(8, 1e-3),
                 rk_horizon=1e-3, rk_elements=8, rk_rtols=(1e-3, 1e-6), rk_ref_rtol=(1e-9, 1e-8),
                 rk_ga_dts=(2.5e-4, 1.25e-4, 6.25e-5, 3.90625e-6),
                 probe_horizon=5e-7, cap_s=10.0, budget_s=105.0)


def settings(quick: bool) -> Settings:
    return QUICK if quick else FULL


REF_RHO = 0.5  # robust Newton at the references; at dt 1.25e-4 rho 0.9 differs by < 4e-4 m (Case 2)


def reference_path(out: Path, case: Case, tag: str, element: str = DEFAULT_ELEMENT) -> Path:
    """Where ``bench accuracy`` keeps a case's reference for ``element`` (the default
    element's under the name ``speed`` and ``effects`` look for)."""
    tail = "" if element == DEFAULT_ELEMENT else f"_{element}"
    return out / f"reference_{case.key}_{tag}{tail}.npz"


def save_reference(path: Path, run: BenchRun, replaces: FileId | None = None) -> None:
    """``run`` as a reference ``.npz``, written whole to ``path`` (``replaces``: see
    :func:`write_csv`)."""
    with atomic_path(path, replaces, "--out") as tmp:
        _save_reference(tmp, run)


def _save_reference(path: Path, run: BenchRun) -> None:
    np.savez_compressed(path, q=run.q, report_times=run.report_times, n_el=run.n_el,
                        length=run.length, dt=run.scene.solver.dt, wall_s=run.wall_s,
                        effects=_effects_text(run.scene), element=run.scene.model.element)


def load_reference(path: Path, scene: Scene) -> BenchRun | None:
    """A reference saved by ``bench accuracy`` (``None`` if absent, for other effects or
    for another element; a file without an element is of the beam, written before the
    element became a scene key)."""
    if not path.is_file():
        return None
    d = np.load(path)
    element = str(d["element"]) if "element" in d else "beam"
    if str(d["effects"]) != _effects_text(scene) or element != scene.model.element:
        return None
    n_el = int(d["n_el"])
    ref_scene = with_changes(scene, [f"model.elements={n_el}", f"solver.dt={float(d['dt'])!r}"])
    return BenchRun(ref_scene, n_el, float(d["length"]), d["report_times"], d["q"],
                    float(d["wall_s"]), 0, 0, 0, "ok", float(d["report_times"][-1]),
                    [float(d["wall_s"])])
