"""Planning a gripper schedule: the cross-entropy method over few-phase velocity schedules.

A schedule is a tuple of constant-velocity phases ``(velocity (3,) [m/s], duration [s])``
(:data:`yarn_env.policies.schedules.Phase`), played in the piecing environment by a
:class:`~yarn_env.policies.schedules.ScheduleAgent`. The search starts from a given
schedule (Table 3, the scene's own ``[gripper] schedule``, any list of phases, e.g. a
policy's rollout through :func:`phases_from_actions`) and varies, in every phase,
``v_y``, ``v_z`` [m/s] and the duration in whole control steps; ``v_x`` keeps the start's
value (:class:`SearchSpace`). Each candidate is scored by simulating it
(:class:`Scorer`), on one scene::

    hooked:      10 + 1000 * min clearance [m] (to the parts the yarn must not touch:
                 under the "rested" rule the support arm, the eye's wire being where it slides in)
    not hooked:  -100 * closest approach of the yarn to the eye centre [m] - 2 * touched

or, robust, over ``K`` seeded draws from the scene's ``[random]`` ranges::

    ROBUST_WEIGHT * (fraction of the draws hooked) + mean of the K one-scene scores

The one-scene scores of this yarn lie within about -40 .. 15 (a closest approach under
0.4 m, a clearance under the 4 mm eye radius), a spread below ``ROBUST_WEIGHT / K`` for
``K <= MAX_DRAWS``: the hooked fraction decides, and between schedules that hook
equally often the mean (the mean clearance where they all hook) does.

:func:`cem` is the search: ``population`` candidates per iteration drawn from a normal
distribution about the mean, the ``elites`` best set the next mean and spread (floored
at a tenth of the initial spread), the best candidate ever seen is kept, and the
search stops early once that best reaches ``target``. :func:`plan_schedule` runs it
on a scene and checks the plan (and Table 3) over seeded draws; ``yarn-env plan``
prints the result (:func:`schedule_toml`: a ``[gripper]`` table ready to paste into
the scene; :func:`plan_report`: the JSON object).
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from .episodes import Outcome, play, play_batch
from ..errors import UsageError, YarnEnvError
from ..interrupt import Interrupted
from .schedules import SCHEDULES, Phase, ScheduleAgent, phases_from_actions
from ..scene import Scene

__all__ = ["BASELINE", "CEMResult", "CEMSettings", "DRAW_SEED_OFFSET", "MAX_DRAWS", "Outcome",
           "METHODS", "PlanResult", "PlanSettingError", "ROBUST_WEIGHT", "Scorer", "SearchSpace",
           "cem", "gradient_search", "pick_method", "refined_scene",
           "phases_from_actions", "plan_report", "plan_schedule", "play", "schedule_toml",
           "start_phases"]

#: weight of the hooked fraction in the robust score (module docstring)
ROBUST_WEIGHT = 1e4
#: the most draws a robust score takes (``ROBUST_WEIGHT / MAX_DRAWS`` = 100 > the score spread)
MAX_DRAWS = 100
#: the robust search's draws use seeds ``DRAW_SEED_OFFSET + i``; the check of a plan
#: uses seeds ``0 .. n - 1``, the episodes of ``python -m agents.evaluate``
DRAW_SEED_OFFSET = 100_000
#: the schedule every plan is compared with
BASELINE = "table3"
#: the searches of :func:`plan_schedule` (``yarn-env plan --method``; ``"auto"``:
#: :func:`pick_method`)
METHODS = ("auto", "cem", "gradient")


class PlanSettingError(UsageError):
    """A planner setting out of range: ``field`` (the setting's name), ``value``, ``allowed``."""

    def __init__(self, field: str, value, allowed: str):
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(f"{field} = {value!r}: expected {allowed}")


def _is_int(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


@dataclass(frozen=True)
class CEMSettings:
    """Settings of the search.

    Attributes
    ----------
    population : int >= 1
        Candidates per iteration.
    elites : int in [1, population]
        Candidates that set the next mean and spread.
    iterations : int >= 0
        Iterations at most (0: the start schedule is the plan).
    sigma_v : float > 0 [m/s]
        Initial spread of the velocities.
    sigma_steps : float > 0 [control steps]
        Initial spread of the phase durations.
    seed : int >= 0
        Seed of the search's own random numbers.
    good_clearance : float >= 0 [m]
        Stop once the best schedule hooks with this least clearance (robust: hooks
        every draw with this mean clearance).
    max_phase_steps : int >= 1
        The longest phase [control steps].
    velocity_decimals : int in [0, 9] or None
        Round the velocities [m/s] to this many decimals before simulating, so that the
        printed schedule is the simulated one (None: no rounding).
    gradient_steps : int >= 0
        Steps of the gradient search (``method = "gradient"``, :func:`gradient_search`),
        whose steps are at most ``sigma_v`` long.
    """

    population: int = 12
    elites: int = 3
    iterations: int = 5
    sigma_v: float = 1.0
    sigma_steps: float = 1.5
    seed: int = 0
    good_clearance: float = 1e-3
    max_phase_steps: int = 30
    velocity_decimals: int | None = None
    gradient_steps: int = 12

    def __post_init__(self):
        for name, lo in (("population", 1), ("elites", 1), ("iterations", 0), ("max_phase_steps", 1),
                         ("gradient_steps", 0)):
            v = getattr(self, name)
            if not _is_int(v) or v < lo:
                raise PlanSettingError(name, v, f"an integer >= {lo}")
        if self.elites > self.population:
            raise PlanSettingError("elites", self.elites, f"at most population = {self.population}")
        if not _is_int(self.seed) or not 0 <= self.seed < 2**32:
            raise PlanSettingError("seed", self.seed, f"an integer in [0, {2**32 - 1}]")
        for name, lo_open in (("sigma_v", True), ("sigma_steps", True), ("good_clearance", False)):
            v = getattr(self, name)
            ok = (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                  and (v > 0 if lo_open else v >= 0))
            if not ok:
                raise PlanSettingError(name, v, "a finite number " + ("> 0" if lo_open else ">= 0"))
        d = self.velocity_decimals
        if d is not None and (not _is_int(d) or not 0 <= d <= 9):
            raise PlanSettingError("velocity_decimals", d, "None or an integer in [0, 9]")


# --------------------------------------------------------------------------
# the search space and the search
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class SearchSpace:
    """Schedules about a start: per phase ``(v_y [m/s], v_z [m/s], steps)`` free, ``v_x`` fixed.

    A point ``x`` is ``(3 n_phases,)``: ``[v_y, v_z, steps]`` of phase 0, then phase 1, ...
    :meth:`phases` clips the velocities to ``[-v_max, v_max]`` (then rounds them to
    ``velocity_decimals``) and the steps to whole numbers in ``[1, max_phase_steps]``.
    """

    start: tuple[Phase, ...]
    control_dt: float
    v_max: float
    max_phase_steps: int = 30
    velocity_decimals: int | None = None

    def initial(self) -> np.ndarray:
        """The start schedule's point ``(3 n_phases,)``."""
        return np.array([[v[1], v[2], d / self.control_dt] for v, d in self.start], dtype=float).ravel()

    def sigma(self, settings: CEMSettings) -> np.ndarray:
        """The initial spreads ``(3 n_phases,)``."""
        return np.tile([settings.sigma_v, settings.sigma_v, settings.sigma_steps], len(self.start))

    def phases(self, x: np.ndarray) -> tuple[Phase, ...]:
        """The playable schedule of point ``x``."""
        out = []
        for (v0, _), (vy, vz, n) in zip(self.start, np.asarray(x, dtype=float).reshape(-1, 3)):
            v = np.clip([v0[0], vy, vz], -self.v_max, self.v_max)
            if self.velocity_decimals is not None:
                v = np.round(v, self.velocity_decimals)
            steps = int(np.clip(round(n), 1, self.max_phase_steps))
            out.append((tuple(float(c) + 0.0 for c in v), round(steps * self.control_dt, 12)))
        return tuple(out)


@dataclass(frozen=True)
class CEMResult:
    """The search's best point ``x``, its ``score``, the ``evaluations`` made and the best
    score after the start and after each iteration run (``history``)."""

    x: np.ndarray
    score: float
    evaluations: int
    history: tuple[float, ...]


def cem(score: Callable[[np.ndarray], float], x0: np.ndarray, sigma0: np.ndarray,
        settings: CEMSettings, target: float = math.inf, progress: bool = False,
        desc: str = "plan", score_many: Callable[[np.ndarray], np.ndarray] | None = None) -> CEMResult:
    """Maximize ``score(x)`` by the cross-entropy method from mean ``x0`` and spread
    ``sigma0`` (both ``(d,)``); stops early once the best score is ``>= target``. With
    ``progress`` a tqdm bar counts the evaluations. ``score_many`` (the scores ``(m,)``
    of the points ``(m, d)``, the same as ``score`` on each) scores each iteration's
    population in one call (:meth:`Scorer.score_many`).

    A ``KeyboardInterrupt`` (Ctrl-C) becomes :class:`~yarn_env.interrupt.Interrupted`
    whose ``partial`` is the :class:`CEMResult` of the candidates scored by then (None
    before the start was scored); the bar is closed either way."""
    from tqdm import tqdm

    s = settings
    rng = np.random.default_rng(s.seed)
    mean = np.array(x0, dtype=float)
    sigma0 = np.asarray(sigma0, dtype=float)
    sigma = sigma0.copy()
    best_x, best, evaluations, history = mean.copy(), -math.inf, 0, []
    cand, scores = np.empty((0, mean.size)), np.empty(0)   # the iteration under way
    with tqdm(total=1 + s.iterations * s.population, desc=desc, unit="schedule", leave=False,
              disable=None if progress else True) as bar:
        try:
            best_x, best = mean.copy(), float(score(mean))
            bar.update(1)
            evaluations, history = 1, [best]
            for _ in range(s.iterations):
                if best >= target:
                    break
                cand = mean + sigma * rng.standard_normal((s.population, mean.size))
                if score_many is None:
                    scores = np.full(s.population, -math.inf)
                    for i, c in enumerate(cand):
                        scores[i] = score(c)
                        evaluations += 1
                        bar.update(1)
                else:
                    scores = np.full(s.population, -math.inf)   # none scored if interrupted
                    scores = np.asarray(score_many(cand), dtype=float)
                    evaluations += s.population
                    bar.update(s.population)
                order = np.argsort(scores)[::-1]
                if scores[order[0]] > best:
                    best, best_x = float(scores[order[0]]), cand[order[0]].copy()
                elite = cand[order[: s.elites]]
                mean = elite.mean(axis=0)
                sigma = np.maximum(elite.std(axis=0), 0.1 * sigma0)
                history.append(best)
                bar.set_postfix(best=f"{best:.4g}")
        except KeyboardInterrupt:
            done = None
            if evaluations:
                # candidates of the iteration under way scored before the interrupt count too
                k = int(np.argmax(scores)) if scores.size else -1
                if k >= 0 and scores[k] > best:
                    best, best_x = float(scores[k]), cand[k].copy()
                done = CEMResult(best_x, best, evaluations, tuple(history))
            raise Interrupted(f"interrupted after {evaluations} candidates", partial=done) from None
    return CEMResult(best_x, best, evaluations, tuple(history))


def refined_scene(scene: Scene) -> Scene:
    """``scene`` (at its written values) with twice the elements and half the step: the
    resolution at which ``yarn-env plan --refine`` checks every schedule too."""
    from ..piecing.randomize import nominal_scene
    from ..scene import apply_overrides, parse_scene
    base = nominal_scene(scene) if "random" in scene.raw else scene
    data = apply_overrides(dict(base.raw), [f"model.elements={2 * base.model.elements}",
                                            f"solver.dt={base.solver.dt / 2!r}"])
    return parse_scene(data, name=base.name, source=base.source)


def pick_method(method: str, scene: Scene, robust: bool = False, cem_settings: bool = False) -> str:
    """The search that ``method`` names; ``"auto"`` is ``"gradient"`` for one scene whose run
    can be differentiated (generalized-alpha, a gripper whose velocity jumps, no internal
    variables, no end held by a body) and ``"cem"`` with ``robust``, where the user set
    one of CEM's settings (``cem_settings``) or the run cannot be differentiated."""
    if method not in METHODS:
        raise PlanSettingError("method", method, " or ".join(repr(m) for m in METHODS))
    if method != "auto":
        return method
    if robust or cem_settings or scene.gripper.ramp != 0.0:
        return "cem"
    from ..physics.model import build_model
    from ..solvers import make_integrator
    from ..solvers.sensitivity import check_supported
    try:
        check_supported(build_model(scene), make_integrator(scene.solver))
    except UsageError:
        return "cem"
    return "gradient"


def gradient_search(score: Callable[[np.ndarray], float], space: SearchSpace, scene: Scene,
                    settings: CEMSettings, target: float = math.inf,
                    progress: bool = False) -> CEMResult:
    """Maximize ``score(x)`` by steps along the gradient of the eye margin.

    Each step simulates the schedule of ``x`` once with its tangents
    (:func:`~yarn_env.policies.gradient.schedule_gradient`: the margin ``m`` [m] of the
    yarn in the eye at the end of the schedule and its gradient ``g`` in the phases'
    ``v_y, v_z``), scores it by playing it (``score``, the environment's judgement), and
    moves the velocities by the Gauss-Newton step that would bring the yarn's centre line
    through the eye's centre, ``(m_max - m) g / |g|^2`` (``m_max`` the eye's clear radius
    less the yarn's radius), at most ``settings.sigma_v`` [m/s] long. The margin and its
    gradient are those of the scene without ``effects.contact`` (the yarn's free flight to
    the eye): through contact the tangents are right but the margin is rugged (a strike on
    the wire multiplies them by 100 within 7 ms), and steps along them stall
    (docs/agents.md, "Gradients through the implicit step"); the score, and so the plan,
    is the scene's own, contact included. A step that lowers
    the margin is halved and tried again (at most 4 times). Stops after
    ``settings.gradient_steps`` steps, at a local maximum of the margin (no halving of the
    step raises it, or the step is below the velocities' rounding) or once the best score is
    ``>= target``. The best schedule is the best scored, and among those scored alike (under
    contact every schedule that pieces touches the eye's wire: its least clearance is 0)
    the one with the larger margin: the yarn's free flight nearest the eye's centre. The
    phases' durations keep their start values.

    A ``KeyboardInterrupt`` becomes :class:`~yarn_env.interrupt.Interrupted` with the best
    :class:`CEMResult` scored by then (None before the start was scored)."""
    from tqdm import tqdm
    from ..piecing.env_settings import load_hook
    from .gradient import schedule_gradient

    hook = load_hook(scene)
    m_max = hook.eye.inner_radius - scene.yarn.diameter / 2
    if "contact" in (scene.raw.get("effects") or {}):   # the gradient's model: contact-free
        from ..scene import parse_scene
        data = dict(scene.raw)
        data["effects"] = {k: v for k, v in data["effects"].items() if k != "contact"}
        data["task"] = {k: v for k, v in (data.get("task") or {}).items()
                        if k not in ("success", "settle_time")}
        scene = parse_scene(data, name=scene.name, source=scene.source)
    x = space.initial()
    free = np.array([i for i in range(x.size) if i % 3 != 2])     # v_y, v_z of every phase
    best_x, best, evaluations, history = x.copy(), -math.inf, 0, []
    with tqdm(total=settings.gradient_steps + 1, desc="plan (gradient)", unit="step",
              leave=False, disable=None if progress else True) as bar:
        try:
            here = schedule_gradient(scene, space.phases(x), hold=0.0)
            best = float(score(x))
            best_margin = here.margin
            evaluations, history = 1, [best]
            resolution = 0.0 if space.velocity_decimals is None else 10.0 ** -space.velocity_decimals
            bar.update(1)
            for _ in range(settings.gradient_steps):
                if best >= target:
                    break
                g = here.grad
                norm2 = float(g @ g)
                if not norm2 > 0.0:
                    break
                step = (m_max - here.margin) * g / norm2
                length = float(np.linalg.norm(step))
                if length <= resolution:     # at the eye's centre, to the velocities' rounding
                    break
                if length > settings.sigma_v:
                    step *= settings.sigma_v / length
                for _half in range(5):
                    trial = x.copy()
                    trial[free] += step
                    nxt = schedule_gradient(scene, space.phases(trial), hold=0.0)
                    if nxt.margin > here.margin:
                        break
                    step *= 0.5
                else:           # no step along the gradient raises the margin: a local maximum
                    break
                x, here = trial, nxt
                s = float(score(x))
                evaluations += 1
                if (s, here.margin) > (best, best_margin):
                    best, best_margin, best_x = s, here.margin, x.copy()
                history.append(best)
                bar.update(1)
                bar.set_postfix(best=f"{best:.4g}", margin=f"{1e3 * here.margin:.2f} mm")
        except KeyboardInterrupt:
            done = CEMResult(best_x, best, evaluations, tuple(history)) if evaluations else None
            raise Interrupted(f"interrupted after {evaluations} gradient steps",
                              partial=done) from None
    return CEMResult(best_x, best, evaluations, tuple(history))


# --------------------------------------------------------------------------
# playing and scoring schedules
# --------------------------------------------------------------------------

def robust_score(outcomes: Sequence[Outcome]) -> float:
    """``ROBUST_WEIGHT * hooked fraction + mean one-scene score`` (module docstring)."""
    return (ROBUST_WEIGHT * sum(o.success for o in outcomes) / len(outcomes)
            + float(np.mean([o.score for o in outcomes])))


class Scorer:
    """Plays schedules in an environment of ``scene``.

    ``seeds`` None: on the scene at its written values (a ``[random]`` table dropped,
    :func:`~yarn_env.piecing.randomize.nominal_scene`), scored by
    :attr:`Outcome.score`; else on the draws of those seeds from the scene's ``[random]``
    ranges, scored by :func:`robust_score`. Outcomes are remembered per schedule.

    ``batch`` > 1: the episodes of :meth:`outcomes_many` play in a vector env of that
    many envs (:func:`~yarn_env.policies.episodes.play_batch`; its threads advance them side by
    side), with the same outcomes as one env playing them in turn.
    """

    def __init__(self, scene: Scene, seeds: Sequence[int] | None = None, batch: int = 1):
        from ..piecing.env import YarnPiecingEnv
        from ..piecing.randomize import nominal_scene
        from ..piecing.vector_env import YarnPiecingVectorEnv

        if not _is_int(batch) or batch < 1:
            raise PlanSettingError("batch", batch, "an integer >= 1 (envs playing schedules at once)")
        played = nominal_scene(scene) if seeds is None and "random" in scene.raw else scene
        self._venv = YarnPiecingVectorEnv(int(batch), played, max_episode_steps=None) if batch > 1 else None
        self.env = YarnPiecingEnv(scene=played) if self._venv is None else self._venv.envs[0]
        if seeds is None:
            self.seeds: tuple = (None,)
        else:
            if not self.env.ranges:
                raise UsageError(f"scene {scene.name}: no [random] ranges to draw from")
            self.seeds = tuple(int(s) for s in seeds)
            if not self.seeds:
                raise ValueError("Scorer: seeds is empty: expected at least one seed (or None)")
        self.robust = seeds is not None
        self._cache: dict = {}

    def outcomes(self, phases: Sequence[Phase]) -> tuple[Outcome, ...]:
        """The outcomes of ``phases`` on :attr:`seeds`."""
        return self.outcomes_many([phases])[0]

    def outcomes_many(self, schedules: Sequence[Sequence[Phase]]) -> list[tuple[Outcome, ...]]:
        """:meth:`outcomes` of each of ``schedules``; the episodes not remembered yet are
        played together (``batch``)."""
        keys = [tuple(phases) for phases in schedules]
        new = list(dict.fromkeys(k for k in keys if k not in self._cache))
        jobs = [(k, s) for k in new for s in self.seeds]
        if self._venv is None:
            played = [play(self.env, k, s) for k, s in jobs]
        else:
            played = play_batch(self._venv, jobs)
        m = len(self.seeds)
        for i, k in enumerate(new):
            self._cache[k] = tuple(played[i * m:(i + 1) * m])
        return [self._cache[k] for k in keys]

    def known(self, phases: Sequence[Phase]) -> tuple[Outcome, ...] | None:
        """The remembered outcomes of ``phases`` (None where they were not played): what
        an interrupted search reports without playing more."""
        return self._cache.get(tuple(phases))

    def score(self, phases: Sequence[Phase]) -> float:
        return float(self.score_many([phases])[0])

    def score_many(self, schedules: Sequence[Sequence[Phase]]) -> np.ndarray:
        """The scores ``(len(schedules),)`` of ``schedules`` (class docstring)."""
        return np.array([robust_score(out) if self.robust else out[0].score
                         for out in self.outcomes_many(schedules)])

    def target(self, good_clearance: float) -> float:
        """The score of a schedule that hooks (every draw) with ``good_clearance`` [m]."""
        one = 10.0 + 1000.0 * good_clearance
        return ROBUST_WEIGHT + one if self.robust else one

    def close(self) -> None:
        (self.env if self._venv is None else self._venv).close()


# --------------------------------------------------------------------------
# starts
# --------------------------------------------------------------------------

def start_phases(name: str, scene: Scene) -> tuple[Phase, ...]:
    """The start schedule ``name``: ``"scene"`` (the scene's ``[gripper] schedule``),
    ``"trained"`` (the shipped trained agent's rollout on the scene at its written values,
    :func:`~yarn_env.policies.rollout.shipped_rollout`, as phases)
    or a name of :data:`~yarn_env.policies.schedules.SCHEDULES`. Raises
    :class:`~yarn_env.errors.UsageError` naming ``--start``."""
    allowed = ["scene", "trained", *sorted(SCHEDULES)]
    if name == "trained":
        from ..piecing.randomize import nominal_scene
        from .rollout import shipped_rollout
        try:
            return shipped_rollout(nominal_scene(scene) if "random" in scene.raw else scene)[0]
        except YarnEnvError as exc:      # the replay's words name its own flag
            raise UsageError(str(exc).replace("--agent trained", "--start trained", 1)) from None
    if name == "scene":
        phases = tuple((tuple(ph.velocity), ph.duration) for ph in scene.gripper.schedule)
        if not phases:
            raise UsageError(f"--start scene: the scene {scene.name} has no [gripper] schedule; "
                             f"expected one of {allowed[1:]}")
        return phases
    if name not in SCHEDULES:
        import difflib
        close = difflib.get_close_matches(name, allowed, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise UsageError(f"--start {name!r}: expected one of {allowed}{hint}")
    return SCHEDULES[name]


# --------------------------------------------------------------------------
# a plan
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class PlanResult:
    """A planned schedule and how it does.

    ``phases`` the plan; ``outcome`` its episode on the scene at its written values;
    ``score`` the search's best (robust score with ``robust``); ``search_draws`` the
    plan's outcomes on the robust search's draws (else empty); ``check`` the plan's
    outcomes over the check draws (seeds ``0 .. n - 1``; empty where the scene has no
    ``[random]`` ranges); ``baseline`` / ``baseline_check`` the same for Table 3.

    ``partial``: empty for a whole plan; for one an interrupt stopped
    (:class:`~yarn_env.interrupt.Interrupted`), where it stopped (``"interrupted after 37
    candidates"``): the plan is then the best schedule scored by then, and ``outcome`` /
    ``baseline`` are None where they had not been played (nothing is played after the
    interrupt), ``check`` / ``baseline_check`` empty where the check had not run.
    """

    scene: str
    start: str
    start_phases: tuple[Phase, ...]
    phases: tuple[Phase, ...]
    robust: bool
    score: float
    evaluations: int
    history: tuple[float, ...]
    outcome: Outcome | None
    search_draws: tuple[Outcome, ...]
    check: tuple[Outcome, ...]
    baseline: Outcome | None
    baseline_check: tuple[Outcome, ...]
    settings: CEMSettings
    wall_time_s: float
    gripper_table: Mapping = field(default_factory=dict, repr=False)
    partial: str = ""
    method: str = "cem"
    refined: Outcome | None = None

    @property
    def success_rate(self) -> float | None:
        return _rate(self.check)

    @property
    def baseline_success_rate(self) -> float | None:
        return _rate(self.baseline_check)


def _rate(outcomes) -> float | None:
    return sum(o.success for o in outcomes) / len(outcomes) if outcomes else None


def useful_batch(settings, robust: bool, draws: int, check_draws: int) -> dict:
    """The most episodes that each of :func:`plan_schedule`'s scorers plays at once, so the
    most envs a ``batch`` of it can use: ``nominal`` a population, ``search`` a population
    on each of the ``draws`` (with ``robust``), ``check`` the plan and Table 3 on the
    ``check_draws``. More envs only cost their set-up and memory."""
    pop = int(settings.population)
    return {"nominal": pop, "search": pop * int(draws) if robust else pop,
            "check": max(1, 2 * int(check_draws))}


def plan_schedule(scene: Scene, start: str | Sequence[Phase] = "table3",
                  settings: CEMSettings = CEMSettings(), robust: bool = False, draws: int = 8,
                  check_draws: int = 20, progress: bool = False, batch: int = 1,
                  method: str = "cem", refine: bool = False) -> PlanResult:
    """Search a schedule that hooks the yarn of ``scene``.

    Parameters
    ----------
    scene : Scene
        A scene with a ``[hook]`` table.
    start : str or sequence of Phase
        A name for :func:`start_phases`, or the phases themselves (e.g. a rollout's,
        :func:`phases_from_actions`).
    settings : CEMSettings
    robust : bool
        Maximize the hooked fraction over ``draws`` seeded draws (seeds
        ``DRAW_SEED_OFFSET + i``) from the scene's ``[random]`` ranges; else the score on
        the scene at its written values.
    draws : int in [1, MAX_DRAWS]
    check_draws : int >= 0
        Where the scene has ``[random]`` ranges, play the plan and Table 3 on the draws of
        seeds ``0 .. check_draws - 1``.
    progress : bool
        tqdm bars.
    batch : int >= 1
        Envs that play a population's schedules at once (:class:`Scorer`), each scorer's
        capped at the episodes it plays at once (:func:`useful_batch`); the plan does not
        depend on it.
    method : ``"cem"`` (:func:`cem`, the default), ``"gradient"`` (:func:`gradient_search`:
        steps along the gradient of the eye margin through the implicit step; one scene,
        not ``robust``) or ``"auto"`` (:func:`pick_method`; ``yarn-env plan``'s default)
    refine : bool
        Score every schedule also on :func:`refined_scene` (twice the elements, half the
        step) and keep the lower score: a plan must piece at both resolutions (not with
        ``robust``). ``PlanResult.refined`` is the plan's outcome there.

    A ``KeyboardInterrupt`` (Ctrl-C) raises :class:`~yarn_env.interrupt.Interrupted`
    whose ``partial`` is the :class:`PlanResult` of the best schedule scored by then
    (``PlanResult.partial`` says where it stopped; nothing more is played), or None
    before the start schedule was scored.
    """
    t0 = time.perf_counter()
    if not _is_int(check_draws) or check_draws < 0:
        raise PlanSettingError("check_draws", check_draws, "an integer >= 0")
    if robust and (not _is_int(draws) or not 1 <= draws <= MAX_DRAWS):
        raise PlanSettingError("draws", draws, f"an integer in [1, {MAX_DRAWS}]")
    randomized = bool(scene.random)
    method = pick_method(method, scene, robust)
    if method == "gradient" and robust:
        raise UsageError("--method gradient plans for the scene at its written values: "
                         "use --method cem with --robust")
    if refine and robust:
        raise UsageError("--refine scores the scene as written at two resolutions: not with "
                         "--robust")
    if robust and not randomized:
        raise UsageError(f"--robust: the scene {scene.name} has no [random] ranges to draw from "
                         "(scenes/piecing_random.toml has some)")
    name = start if isinstance(start, str) else "phases"
    first = start_phases(start, scene) if isinstance(start, str) else tuple(start)
    if not _is_int(batch) or batch < 1:
        raise PlanSettingError("batch", batch, "an integer >= 1 (envs playing schedules at once)")
    caps = useful_batch(settings, robust, draws, check_draws if randomized else 0)
    nominal = Scorer(scene, batch=min(batch, caps["nominal"]))
    stopped = ""   # where an interrupt stopped the plan (PlanResult.partial)
    try:
        env = nominal.env
        try:
            ScheduleAgent(first, env.control_dt, env.v_max)
        except ValueError as exc:
            raise UsageError(f"--start {name}: {exc}") from None
        space = SearchSpace(first, env.control_dt, env.v_max, settings.max_phase_steps,
                            settings.velocity_decimals)
        search = (Scorer(scene, [DRAW_SEED_OFFSET + i for i in range(draws)],
                         min(batch, caps["search"])) if robust else nominal)
        fine = Scorer(refined_scene(scene), batch=min(batch, caps["nominal"])) if refine else None

        def score_many(xs):
            schedules = [space.phases(x) for x in xs]
            scores = search.score_many(schedules)
            return scores if fine is None else np.minimum(scores, fine.score_many(schedules))

        try:
            try:
                if method == "gradient":
                    from ..piecing.randomize import nominal_scene
                    written = nominal_scene(scene) if "random" in scene.raw else scene
                    res = gradient_search(lambda x: float(score_many([x])[0]), space, written,
                                          settings, search.target(settings.good_clearance),
                                          progress)
                else:
                    res = cem(lambda x: float(score_many([x])[0]), space.initial(),
                              space.sigma(settings), settings,
                              search.target(settings.good_clearance), progress,
                              score_many=score_many)
            except Interrupted as exc:
                if exc.partial is None:
                    raise Interrupted("interrupted before the first schedule was scored") from None
                res, stopped = exc.partial, exc.message
            phases = space.phases(res.x)
            search_draws, stopped = (_played(search, phases, stopped, res) if robust
                                     else ((), stopped))
            search_draws = search_draws or ()
        finally:
            if search is not nominal:
                search.close()
        outcome, stopped = _played(nominal, phases, stopped, res)
        baseline, stopped = _played(nominal, SCHEDULES[BASELINE], stopped, res)
        refined = None
        if fine is not None:
            refined, stopped = _played(fine, phases, stopped, res)
            refined = refined[0] if refined else None
        outcome, baseline = (o[0] if o else None for o in (outcome, baseline))
    finally:
        nominal.close()
        if fine is not None:
            fine.close()
    check = baseline_check = ()
    if randomized and check_draws and not stopped:
        checker = Scorer(scene, range(check_draws), min(batch, caps["check"]))
        try:
            check, baseline_check = checker.outcomes_many([phases, SCHEDULES[BASELINE]])
        except KeyboardInterrupt:
            stopped = (f"interrupted after the search of {res.evaluations} candidates, during "
                       f"the check over {check_draws} draws")
        finally:
            checker.close()
    result = PlanResult(scene.name, name, first, phases, robust, res.score, res.evaluations,
                        res.history, outcome, search_draws, check, baseline, baseline_check,
                        settings, time.perf_counter() - t0, dict(scene.raw.get("gripper") or {}),
                        stopped, method, refined)
    if stopped:
        raise Interrupted(stopped, partial=result)
    return result


def _played(scorer: Scorer, phases, stopped: str, res: CEMResult):
    """``(outcomes of phases, stopped)``: played by ``scorer`` while the plan runs on; once
    an interrupt has stopped it (``stopped``, or one now), only those already played (else
    None), and ``stopped`` says where."""
    if not stopped:
        try:
            return scorer.outcomes(phases), stopped
        except KeyboardInterrupt:
            stopped = f"interrupted after the search of {res.evaluations} candidates"
    return scorer.known(phases), stopped


# --------------------------------------------------------------------------
# output
# --------------------------------------------------------------------------

def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as a TOML value")


def schedule_toml(phases: Sequence[Phase], gripper_table: Mapping | None = None) -> str:
    """A ``[gripper]`` table with ``phases`` as its ``schedule``: the other keys of
    ``gripper_table`` (the scene's ``[gripper]``: ``clamp``, ``v_max``, ...) kept, so the
    block replaces the scene's table. Numbers are written exactly (``repr``)."""
    lines = ["[gripper]"]
    for key, value in (gripper_table or {}).items():
        if key != "schedule":
            lines.append(f"{key} = {_toml_value(value)}")
    lines.append("schedule = [")
    for velocity, duration in phases:
        lines.append(f"  {{ velocity = {_toml_value([float(c) for c in velocity])}, "
                     f"duration = {_toml_value(float(duration))} }},")
    lines.append("]")
    return "\n".join(lines) + "\n"


def plan_report(res: PlanResult) -> dict:
    """The JSON object of ``yarn-env plan --json``; ``partial`` is None for a whole plan,
    else where an interrupt stopped it (an episode not played by then: its ``success``,
    ``contact`` and ``min_clearance_m`` None)."""
    def check(outcomes):
        return [o.as_dict() for o in outcomes]

    def played(o: Outcome | None) -> dict:
        return {"success": None if o is None else o.success,
                "contact": None if o is None else o.contact,
                "min_clearance_m": None if o is None else dict(o.min_clearance)}

    return {
        "scene": res.scene,
        "start": res.start,
        "robust": res.robust,
        "method": res.method,
        "refined": None if res.refined is None else played(res.refined),
        "schedule": [{"velocity": list(v), "duration": d} for v, d in res.phases],
        **played(res.outcome),
        "score": res.score,
        "evaluations": res.evaluations,
        "history": list(res.history),
        "search_draws": check(res.search_draws),
        "search_success_rate": _rate(res.search_draws),
        "success_rate": res.success_rate,
        "check_draws": check(res.check),
        "baseline": {"name": BASELINE, **played(res.baseline),
                     "success_rate": res.baseline_success_rate,
                     "check_draws": check(res.baseline_check)},
        "settings": asdict(res.settings),
        "toml": schedule_toml(res.phases, res.gripper_table),
        "wall_time_s": res.wall_time_s,
        "partial": res.partial or None,
    }
