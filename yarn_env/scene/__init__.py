"""Scene files: TOML loaded once into frozen, validated dataclasses.

A scene describes one simulation: the yarn, its discretization, the physical
effects switched on, the end conditions, the gripper's motion, the solver and
the run. Every value is checked at load time; a wrong one raises
:class:`~yarn_env.errors.SceneError` naming the field, the value and what is
allowed. Units are SI throughout (m, kg, s, Pa).

Example::

    scene = load_scene("scenes/paper_drop.toml", overrides=["model.elements=16"])

The package holds the scene's other specs and sources too: :mod:`yarn_env.scene.task_spec`
(``[env]``, ``[task]``, ``[random]``), :mod:`yarn_env.scene.presets` (the solver presets) and
:mod:`yarn_env.scene.bundled` (the scenes that ship). Their old paths (``yarn_env.task_spec``,
``yarn_env.presets``, ``yarn_env.bundled``) are aliases of these modules.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..bodies.hook_spec import HookSpec, hook_spec_of
from ..bodies.spec import parse_bodies
from .bundled import resolve_scene
from ..errors import SceneError, unknown_key_error
from ..physics.effects import EFFECTS
from ..physics.elements import ELEMENTS
# importing the terms registers the built-in effects; their specs and choices stay public here
from ..physics.terms import (BENDING_RATES, DRAG_MODELS, VISCOSITY_MODELS,  # noqa: F401
                            DragSpec, GravitySpec, ViscositySpec)
from .task_spec import EnvSettings, TaskSettings, WindingSpec, parse_ranges
from ..scene_fields import _check_keys, _float, _finite_float, _int, _bool, _choice, _vec3, _unit

END_KINDS = ("free", "pinned", "clamped", "gripper")
FORMULATIONS = ("nodal", "tied", "lobatto", "ecm", "continuum")
#: the beam element's elastic form for a scene that names none (docs/model.md, "Locking")
DEFAULT_FORMULATION = "tied"
#: the element of a scene that does not name one
DEFAULT_ELEMENT = "cable"
INTEGRATORS = ("generalized-alpha", "rk45")
SECTIONS = ("name", "description", "yarn", "model", "effects", "ends", "gripper",
            "solver", "run", "static", "initial", "hook", "bodies", "env", "task", "random",
            "winding")
#: sections kept as raw tables for other modules (checked here only to be tables)
RAW_SECTIONS = ("hook", "env", "task", "random", "winding")


#: relative tolerance of ``[yarn] path``'s length against ``yarn.length``
PATH_LENGTH_TOL = 1e-3


def _path(t, length: float) -> tuple:
    """``[yarn] path``: at least two points, no zero-length segment, of length ``length``."""
    raw = t["path"]
    name = "yarn.path"
    if not isinstance(raw, list) or len(raw) < 2:
        raise SceneError(name, raw, "a list of at least 2 points [[x, y, z], ...] [m]")
    pts = []
    for i, p in enumerate(raw):
        ok = (isinstance(p, list) and len(p) == 3
              and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                      and _finite_float(x) is not None and abs(x) <= 100.0 for x in p))
        if not ok:
            raise SceneError(f"{name}[{i}]", p, "a point [x, y, z] of finite numbers within "
                             "100 m")
        pts.append(tuple(float(x) for x in p))
    seg = [math.dist(a, b) for a, b in zip(pts, pts[1:])]
    if min(seg) <= 1e-12:
        i = seg.index(min(seg))
        raise SceneError(f"{name}[{i + 1}]", list(pts[i + 1]), "a point apart from the one "
                         "before it (no zero-length segment)")
    total = sum(seg)
    if abs(total - length) > PATH_LENGTH_TOL * length:
        raise SceneError(name, f"a polyline of length {total:.6g} m",
                         f"a length equal to yarn.length = {length:g} m within "
                         f"{PATH_LENGTH_TOL:g} relative")
    return tuple(pts)


@dataclass(frozen=True)
class InitialSpec:
    """``[initial]``: a rigid initial velocity field, ``velocity`` (3,) [m/s] and
    ``angular_velocity`` (3,) [rad/s] about the yarn's centre of mass (right-hand rule);
    both zero by default (the yarn at rest). Only for a yarn whose ends are both free."""

    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angular_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def parse(cls, t):
        s = "initial"
        _check_keys(s, t, ("velocity", "angular_velocity"))
        return cls(_vec3(s, t, "velocity", default=(0.0, 0.0, 0.0), unit="m/s", bound=100.0),
                   _vec3(s, t, "angular_velocity", default=(0.0, 0.0, 0.0), unit="rad/s",
                         bound=1e4))

    @property
    def at_rest(self) -> bool:
        return not any(self.velocity) and not any(self.angular_velocity)


@dataclass(frozen=True)
class YarnSpec:
    """The yarn: geometry, mass and elastic constants.

    Attributes
    ----------
    length : float [m]
    diameter : float [m] (equivalent circular section)
    linear_density : float [kg/m] (1 tex = 1e-6 kg/m)
    E_L, E_T : float [Pa]; nu_LT, nu_TT : float [-]; G_LT, G_TT : float or None [Pa]
        Transversely isotropic law; ``None`` shear moduli follow the paper's relations.
    start : (3,) [m]; direction : (3,) unit vector of the straight initial yarn.
    path : None, or the initial centre line as a polyline of points ``(k, 3)`` [m]
        (``[yarn] path``, exclusive with ``start``/``direction``): the yarn starts at rest
        laid along it at arc length, its natural state still straight; the polyline's
        length equals ``length`` to :data:`PATH_LENGTH_TOL`.
    breaking_force : float [N] or None
        The tension at which the yarn breaks (a task's limit: winding fails above it);
        None: not given. Cotton ring yarns hold 15-20 cN/tex: 52 N for the paper's Case 2
        yarn (324.2 tex) and 98 N for its Case 1 yarn (614.2 tex) at 16 cN/tex.
    """

    length: float
    diameter: float
    linear_density: float
    E_L: float
    E_T: float
    nu_LT: float
    nu_TT: float
    G_LT: float | None
    G_TT: float | None
    start: tuple[float, float, float]
    direction: tuple[float, float, float]
    path: tuple[tuple[float, float, float], ...] | None = None
    breaking_force: float | None = None

    KEYS = ("length", "diameter", "linear_density", "E_L", "E_T", "nu_LT", "nu_TT",
            "G_LT", "G_TT", "start", "direction", "path", "breaking_force")

    @classmethod
    def parse(cls, t: Mapping[str, Any]) -> "YarnSpec":
        s = "yarn"
        _check_keys(s, t, cls.KEYS)
        mm = "the value looks like millimetres: lengths are in metres"
        length = _float(s, t, "length", lo=0, hi=20.0, lo_open=True, unit="m", hint_big=mm,
                        hint_scale=1e-3)
        diameter = _float(s, t, "diameter", lo=0, hi=0.02, lo_open=True, unit="m", hint_big=mm,
                          hint_scale=1e-3)
        lam = _float(s, t, "linear_density", lo=0, hi=0.1, lo_open=True, unit="kg/m",
                     hint_big="the value looks like tex (g/km): 1 tex = 1e-6 kg/m", hint_scale=1e-6)
        E_L = _float(s, t, "E_L", lo=1e3, hi=1e13, unit="Pa",
                     hint_big="the value is beyond any fibre; moduli are in Pa")
        E_T = _float(s, t, "E_T", default=E_L, lo=1e3, hi=1e13, unit="Pa")
        nu_LT = _float(s, t, "nu_LT", default=0.0, lo=-0.99, hi=0.99)
        nu_TT = _float(s, t, "nu_TT", default=0.0, lo=-0.99, hi=0.99)
        G_LT = _float(s, t, "G_LT", lo=1e2, hi=1e13, unit="Pa") if "G_LT" in t else None
        G_TT = _float(s, t, "G_TT", lo=1e2, hi=1e13, unit="Pa") if "G_TT" in t else None
        path = _path(t, length) if "path" in t else None
        if path is not None:
            both = [k for k in ("start", "direction") if k in t]
            if both:
                raise SceneError(f"yarn.{both[0]}", t[both[0]],
                                 "no start or direction beside yarn.path (the path sets both)")
            start = path[0]
            direction = _unit(s, tuple(b - a for a, b in zip(path[0], path[1])), "path")
        else:
            start = _vec3(s, t, "start", default=(0.0, 0.0, 0.0), unit="m", bound=100.0)
            direction = _unit(s, _vec3(s, t, "direction", default=(1.0, 0.0, 0.0)), "direction")
        breaking = (_float(s, t, "breaking_force", lo=0.0, hi=1e6, lo_open=True, unit="N")
                    if "breaking_force" in t else None)
        spec = cls(length, diameter, lam, E_L, E_T, nu_LT, nu_TT, G_LT, G_TT, start, direction,
                   path, breaking)
        if not spec.material().is_positive_definite():
            raise SceneError("yarn.nu_LT", nu_LT,
                             "Poisson ratios that give a positive definite compliance "
                             f"(with nu_TT = {nu_TT}, E_T/E_L = {E_T / E_L:g})")
        return spec

    def material(self):
        from ..physics.material import TransverselyIsotropic
        return TransverselyIsotropic.from_paper(self.E_L, self.E_T, self.nu_LT, self.nu_TT,
                                                self.G_LT, self.G_TT)

    @property
    def area(self) -> float:
        """Section area [m^2]."""
        return math.pi * self.diameter**2 / 4


@dataclass(frozen=True)
class ModelSpec:
    """Discretization: ``elements`` equal elements of kind ``element``.

    ``element`` is one of :data:`yarn_env.physics.elements.ELEMENTS` (``"beam"``:
    the paper's 24-coordinate element, ``"cable"``: the ANCF cable element);
    ``formulation`` the beam element's elastic form: ``"tied"`` (default: the ECM
    law with the section strains at the nodes and the transverse shear at the
    nodes and the midpoint, which removes the element's curvature-thickness and
    shear locking in large deflection), ``"nodal"`` (the section strains at the
    nodes only), ``"lobatto"`` (the shear and the fibre strain at the nodes and
    the midpoint), ``"ecm"`` or ``"continuum"`` (see
    :class:`yarn_env.physics.terms.elastic.ElasticTerm`); ``axial_points`` points
    per element along the axis (None: the element's default; for the beam 3 Gauss
    points, the reduced rule of Chrono's ANCF 3243 beam, 5 integrates the axial
    strain energy exactly; Gauss-Lobatto points for ``"lobatto"``, at least 3: the
    nodes alone would leave the transverse shear unsampled between them; for
    ``"tied"`` the points of its fibre strain, 5 by default (exact), at least 3).
    """

    elements: int
    formulation: str
    axial_points: int | None
    element: str = DEFAULT_ELEMENT

    KEYS = ("elements", "formulation", "axial_points", "element")

    @classmethod
    def parse(cls, t):
        _check_keys("model", t, cls.KEYS)
        formulation = _choice("model", t, "formulation", FORMULATIONS, default=DEFAULT_FORMULATION)
        points = _int("model", t, "axial_points", lo=2, hi=6) if "axial_points" in t else None
        if formulation == "lobatto" and points is not None and points < 3:
            raise SceneError("model.axial_points", points, "an integer in [3, 6]",
                             "formulation 'lobatto' needs the midpoint: use 3, or 'nodal' for 2")
        if formulation == "tied" and points is not None and points < 3:
            raise SceneError("model.axial_points", points, "an integer in [3, 6]",
                             "formulation 'tied' with 2 fibre points leaves a free element a "
                             "zero-energy mode: use 3 or more, or 'nodal' for 2")
        return cls(_int("model", t, "elements", default=8, lo=1, hi=512), formulation, points,
                   _choice("model", t, "element", tuple(ELEMENTS), default=DEFAULT_ELEMENT))


@dataclass(frozen=True)
class EffectsSpec:
    """The effects a scene switches on, each its spec or ``None`` when absent (an absent
    effect has no term and costs nothing).

    The effects are those of the registry (:data:`yarn_env.physics.effects.EFFECTS`):
    ``scene.effects.<key>`` is the spec of ``[effects.<key>]``, or None.

    Attributes
    ----------
    specs : tuple of (key, spec), the effects switched on in registry order
    """

    specs: tuple = ()

    def __getattr__(self, key):
        if key in EFFECTS:
            return dict(self.specs).get(key)
        raise AttributeError(f"{type(self).__name__!r} has no attribute {key!r} "
                             f"(effects: {', '.join(EFFECTS)})")

    @classmethod
    def parse(cls, t):
        _check_keys("effects", t, tuple(EFFECTS))
        specs = []
        for key, effect in EFFECTS.items():
            if key in t:
                sub = t[key]
                if sub is True:
                    sub = {}
                if not isinstance(sub, Mapping):
                    raise SceneError(f"effects.{key}", sub, "an inline table, e.g. "
                                     f"{key} = {{ ... }} (or {key} = true for defaults)")
                specs.append((key, effect.spec.parse(sub)))
        return cls(tuple(specs))

    def names(self) -> tuple[str, ...]:
        """The keys of the effects switched on, in registry order."""
        return tuple(key for key, _ in self.specs)

    def tags(self) -> tuple[str, ...]:
        """Their short labels (``"gravity"``, ``"viscosity:axial"``, ``"drag:paper"``)."""
        return tuple(EFFECTS[key].tag_of(spec) for key, spec in self.specs)

    def titles(self) -> tuple[str, ...]:
        """Their labels for plot titles."""
        return tuple(EFFECTS[key].title_of(spec) for key, spec in self.specs)


@dataclass(frozen=True)
class BodyHold:
    """An end held by a rigid body of ``[[bodies]]``: ``{ body = "NAME", clamp = true }``.

    The end moves with the body (its translation ``velocity`` and, for a cylinder or a
    capsule, its spin ``angular_velocity`` about its axis): its position, and with
    ``clamp`` its tangent (and the rod's director), are carried as the body carries the
    point it is fixed to at t = 0.
    """

    body: str
    clamp: bool = True

    @classmethod
    def parse(cls, side: str, t) -> "BodyHold":
        s = f"ends.{side}"
        _check_keys(s, t, ("body", "clamp"))
        body = t.get("body")
        if not isinstance(body, str) or not body.strip():
            raise SceneError(f"{s}.body", body if "body" in t else "<missing>",
                             "the name of a body of [[bodies]]")
        return cls(body, _bool(s, t, "clamp", True))


@dataclass(frozen=True)
class EndsSpec:
    """End conditions: ``start`` and ``end`` each ``"free"``, ``"pinned"``, ``"clamped"``,
    ``"gripper"``, or a table ``{ body = "NAME", clamp = true }``: the end held by that body
    of ``[[bodies]]``, moving with it (its position, and with ``clamp`` its tangent; kind
    ``"body"``, the table in ``start_hold`` / ``end_hold``, :class:`BodyHold`)."""

    start: str
    end: str
    start_hold: BodyHold | None = None
    end_hold: BodyHold | None = None

    @classmethod
    def parse(cls, t):
        _check_keys("ends", t, ("start", "end"))
        kinds, holds = {}, {}
        for side in ("start", "end"):
            if isinstance(t.get(side), Mapping):
                kinds[side], holds[side] = "body", BodyHold.parse(side, t[side])
            else:
                if side in t and not isinstance(t[side], str):
                    raise SceneError(f"ends.{side}", t[side], f"one of {list(END_KINDS)}, or "
                                     "{ body = \"NAME\", clamp = true }")
                kinds[side] = _choice("ends", t, side, END_KINDS, default="free")
        spec = cls(kinds["start"], kinds["end"], holds.get("start"), holds.get("end"))
        if spec.start == "gripper" and spec.end == "gripper":
            raise SceneError("ends.start", "gripper", "at most one gripper end")
        return spec

    @property
    def gripper_end(self) -> str | None:
        """``"start"``, ``"end"`` or ``None``."""
        if self.start == "gripper":
            return "start"
        if self.end == "gripper":
            return "end"
        return None

    def holds(self):
        """``(side, BodyHold)`` of each end held by a body."""
        return tuple((side, h) for side, h in (("start", self.start_hold), ("end", self.end_hold))
                     if h is not None)


@dataclass(frozen=True)
class Phase:
    """One constant-velocity phase of the gripper: ``velocity`` (3,) [m/s] for ``duration`` [s]."""

    velocity: tuple[float, float, float]
    duration: float


@dataclass(frozen=True)
class GripperSpec:
    """The gripper: ``clamp`` holds the end's gradients; ``schedule`` of phases.

    After the last phase the gripper stands still.
    ``v_max`` [m/s] bounds the velocity an environment may command.
    ``ramp`` [s]: each change of velocity is spread linearly over this time,
    centred on the scheduled change so that the positions reached at the end of
    each phase are those of the sharp schedule (a change at ``t = 0`` starts
    there). ``0`` gives sharp changes.
    """

    clamp: bool
    schedule: tuple[Phase, ...]
    v_max: float
    ramp: float = 0.0

    @classmethod
    def parse(cls, t):
        s = "gripper"
        _check_keys(s, t, ("clamp", "schedule", "v_max", "ramp"))
        raw = t.get("schedule", [])
        if not isinstance(raw, list):
            raise SceneError("gripper.schedule", raw,
                             "a list of tables { velocity = [vx, vy, vz], duration = s }")
        phases = []
        for i, ph in enumerate(raw):
            name = f"gripper.schedule[{i}]"
            _check_keys(name, ph, ("velocity", "duration"))
            phases.append(Phase(_vec3(name, ph, "velocity", unit="m/s", bound=100.0),
                                _float(name, ph, "duration", lo=0, hi=1e4, lo_open=True, unit="s")))
        ramp = _float(s, t, "ramp", default=0.0, lo=0.0, hi=1.0, unit="s")
        shortest = min((ph.duration for ph in phases), default=math.inf)
        if ramp > shortest:
            raise SceneError("gripper.ramp", ramp, f"a ramp no longer than the shortest phase ({shortest:g} s)")
        return cls(_bool(s, t, "clamp", True), tuple(phases),
                   _float(s, t, "v_max", default=5.0, lo=0, hi=100, lo_open=True, unit="m/s"), ramp)

    def velocity_at(self, t: float) -> np.ndarray:
        """Scheduled velocity (3,) [m/s] in force on ``[t, next phase change)``."""
        t0 = 0.0
        for ph in self.schedule:
            if t0 <= t < t0 + ph.duration:
                return np.array(ph.velocity)
            t0 += ph.duration
        return np.zeros(3)

    def commands(self) -> list[tuple[float, np.ndarray, float]]:
        """``(time, velocity, ramp)`` commands that realise the schedule.

        Sharp (``ramp = 0``): one command per change, ``ramp = 0``. With a ramp,
        each change ``dv_i`` at ``t_i`` is spread over ``[s_i, s_i + ramp]``,
        ``s_i = t_i - ramp / 2`` (``s_0 = 0`` for the first phase); ramps that
        overlap add, so the velocity is ``sum_i dv_i clip((t - s_i) / ramp, 0, 1)``
        and the gripper ends each phase where the sharp schedule is, less
        ``v_1 ramp / 2``. The commands are the pieces of constant acceleration:
        at each piece's start, the velocity at its end and its duration (the
        ``ramp`` argument of :meth:`~yarn_env.physics.model.Model.set_drive_velocity`).
        """
        times = self.change_times()
        targets = [np.array(ph.velocity) for ph in self.schedule] + [np.zeros(3)]
        if self.ramp <= 0.0:
            return [(t, v, 0.0) for t, v in zip(times, targets)]
        starts, dvs, prev = [], [], np.zeros(3)
        for i, (t, v) in enumerate(zip(times, targets)):
            starts.append(0.0 if i == 0 else max(t - 0.5 * self.ramp, 0.0))
            dvs.append(v - prev)
            prev = v
        knots = sorted({round(s + k * self.ramp, 12) for s in starts for k in (0, 1)})

        def velocity(t):
            return sum(dv * min(max((t - s) / self.ramp, 0.0), 1.0) for s, dv in zip(starts, dvs))

        return [(a, velocity(b), b - a) for a, b in zip(knots, knots[1:])]

    def change_times(self) -> list[float]:
        """Times [s] at which the scheduled velocity changes (including 0)."""
        times, t0 = [0.0], 0.0
        for ph in self.schedule:
            t0 += ph.duration
            times.append(t0)
        return times


@dataclass(frozen=True)
class SolverSpec:
    """Time integration.

    ``integrator``: ``"generalized-alpha"`` (implicit, default) or ``"rk45"``
    (scipy's Dormand-Prince, the paper's ODE45). ``dt`` [s] the implicit step
    (the largest for ``rk45``, which adapts), ``rho_inf`` the spectral radius
    at infinite frequency (1: no numerical damping), Newton's ``newton_tol``
    (on the correction) and ``newton_max_iter`` (default 25; a step that fails
    is halved, which also keeps violent steps short), ``jacobian_reuse``:
    how many steps a factorized Newton matrix may serve while Newton converges
    fast (1: a fresh Jacobian every step), ``rtol``/``atol`` for ``rk45``.
    """

    integrator: str
    dt: float
    rho_inf: float
    newton_tol: float
    newton_max_iter: int
    jacobian_reuse: int
    rtol: float
    atol: float
    preset: str | None = None

    KEYS = ("integrator", "dt", "rho_inf", "newton_tol", "newton_max_iter", "jacobian_reuse",
            "rtol", "atol", "preset")

    @classmethod
    def parse(cls, t):
        s = "solver"
        _check_keys(s, t, cls.KEYS)
        return cls(_choice(s, t, "integrator", INTEGRATORS, default="generalized-alpha"),
                   _float(s, t, "dt", default=1e-3, lo=0, hi=0.1, lo_open=True, unit="s",
                          hint_big="steps are in seconds"),
                   _float(s, t, "rho_inf", default=0.5, lo=0.0, hi=1.0),
                   _float(s, t, "newton_tol", default=1e-8, lo=1e-15, hi=1e-2),
                   _int(s, t, "newton_max_iter", default=25, lo=1, hi=500),
                   _int(s, t, "jacobian_reuse", default=1, lo=1, hi=100000),
                   _float(s, t, "rtol", default=1e-6, lo=1e-13, hi=1e-1),
                   _float(s, t, "atol", default=1e-9, lo=1e-16, hi=1.0),
                   t.get("preset"))


@dataclass(frozen=True)
class StaticSpec:
    """Static equilibrium by Newton with load stepping.

    ``load_steps`` initial load increments (halved on failure down to
    ``1 / 2^max_cuts`` of the initial increment), ``tol`` on the scaled Newton
    correction, ``max_iter`` per increment.
    """

    load_steps: int
    tol: float
    max_iter: int
    max_cuts: int

    @classmethod
    def parse(cls, t):
        s = "static"
        _check_keys(s, t, ("load_steps", "tol", "max_iter", "max_cuts"))
        return cls(_int(s, t, "load_steps", default=4, lo=1, hi=10000),
                   _float(s, t, "tol", default=1e-10, lo=1e-15, hi=1e-2),
                   _int(s, t, "max_iter", default=30, lo=1, hi=500),
                   _int(s, t, "max_cuts", default=12, lo=0, hi=40))


@dataclass(frozen=True)
class RunSpec:
    """Run length ``t_end`` [s] and the ``report_times`` [s] at which positions are reported."""

    t_end: float
    report_times: tuple[float, ...]

    @classmethod
    def parse(cls, t):
        s = "run"
        _check_keys(s, t, ("t_end", "report_times"))
        t_end = _float(s, t, "t_end", default=1.0, lo=0, hi=1e5, lo_open=True, unit="s")
        raw = t.get("report_times", [t_end])
        if (not isinstance(raw, list) or not raw
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                           and _finite_float(x) is not None for x in raw)):
            raise SceneError("run.report_times", raw, "a non-empty list of finite times [s]")
        times = tuple(float(x) for x in raw)
        if any(not (0.0 <= x <= t_end) for x in times):
            raise SceneError("run.report_times", raw, f"times within [0, t_end = {t_end:g}] s")
        if any(b <= a for a, b in zip(times, times[1:])):
            raise SceneError("run.report_times", raw, "strictly increasing times")
        return cls(t_end, times)


@dataclass(frozen=True)
class Scene:
    """A whole validated scene: every section as a frozen spec. ``raw`` keeps the TOML
    tables as written (the base of overrides and of the scenes ``[random]`` draws)."""

    name: str
    yarn: YarnSpec
    model: ModelSpec
    effects: EffectsSpec
    ends: EndsSpec
    gripper: GripperSpec
    solver: SolverSpec
    run: RunSpec
    static: StaticSpec
    source: str | None = None
    initial: InitialSpec = field(default_factory=InitialSpec)
    #: the rigid bodies of ``[[bodies]]`` (:class:`~yarn_env.bodies.spec.BodySpec`)
    bodies: tuple = ()
    #: the guide hook of ``[hook]`` (:class:`~yarn_env.bodies.hook_spec.HookSpec`), None without
    hook: HookSpec | None = None
    #: ``[env]`` (:class:`~yarn_env.scene.task_spec.EnvSettings`)
    env: EnvSettings = field(default_factory=EnvSettings)
    #: ``[task]`` (:class:`~yarn_env.scene.task_spec.TaskSettings`)
    task: TaskSettings = field(default_factory=TaskSettings)
    #: the ranges of ``[random]`` (:class:`~yarn_env.scene.task_spec.Range`), empty without
    random: tuple = ()
    #: ``[winding]`` (:class:`~yarn_env.scene.task_spec.WindingSpec`): the winding task, None
    #: without
    winding: WindingSpec | None = None
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def element_length(self) -> float:
        return self.yarn.length / self.model.elements


def _table(data, key):
    t = data.get(key, {})
    if not isinstance(t, Mapping):
        raise SceneError(key, t, f"a table (e.g. [{key}])")
    return t


def _check_bending(scene: Scene) -> None:
    """``effects.viscosity.bending`` must be a rate the scene's element has."""
    visc = scene.effects.viscosity
    if visc is None or visc.bending is None:
        return
    element = scene.model.element
    allowed = {"rod": ("material",), "cable": ("vector", "objective")}
    ok = allowed.get(element, BENDING_RATES)
    if visc.bending not in ok:
        raise SceneError("effects.viscosity.bending", visc.bending,
                         f"{' or '.join(repr(b) for b in ok)} with model.element = {element!r}",
                         "the rod damps bending in its material frame; 'vector' and "
                         "'objective' are the cable element's rates (neither is objective in 3D)")


def _check_contact(scene: Scene) -> None:
    """Contact needs a body to touch and the implicit integrator (its penalty is stiff)."""
    if scene.effects.contact is None:
        return
    if not scene.bodies and scene.hook is None:
        raise SceneError("effects.contact", scene.raw["effects"]["contact"],
                         "a scene with bodies to touch ([[bodies]] or [hook])")
    if scene.solver.integrator != "generalized-alpha":
        raise SceneError("solver.integrator", scene.solver.integrator,
                         "'generalized-alpha' with effects.contact",
                         "the contact law is too stiff for an explicit integrator")


def _check_holds(scene: Scene) -> None:
    """An end held by a body names a body of ``[[bodies]]`` and is stepped by the implicit
    integrator (the one that carries prescribed motion with an acceleration)."""
    names = {b.name: b for b in scene.bodies}
    for side, hold in scene.ends.holds():
        if hold.body not in names:
            raise SceneError(f"ends.{side}.body", hold.body,
                             f"one of the bodies of [[bodies]]: {sorted(names) or 'none'}")
        if scene.solver.integrator != "generalized-alpha":
            raise SceneError("solver.integrator", scene.solver.integrator,
                             f"'generalized-alpha' with an end held by a body (ends.{side})")


def _check_winding(scene: Scene) -> None:
    """The winding task's bobbin is a cylinder of ``[[bodies]]`` that holds an end, and
    the other end is the gripper's; the yarn's breaking force is given."""
    w = scene.winding
    if w is None:
        return
    bodies = {b.name: b for b in scene.bodies}
    if w.bobbin not in bodies or bodies[w.bobbin].shape != "cylinder":
        raise SceneError("winding.bobbin", w.bobbin, "the name of a cylinder of [[bodies]]: "
                         f"{sorted(b for b in bodies if bodies[b].shape == 'cylinder') or 'none'}")
    if w.bobbin not in [hold.body for _, hold in scene.ends.holds()]:
        raise SceneError("ends", f"{scene.ends.start}/{scene.ends.end}",
                         f'an end held by the bobbin, {{ body = "{w.bobbin}" }}, for [winding]')
    if scene.ends.gripper_end is None:
        raise SceneError("ends", f"{scene.ends.start}/{scene.ends.end}",
                         "the other end of kind 'gripper' for [winding]")
    if scene.yarn.breaking_force is None:
        raise SceneError("yarn.breaking_force", "<missing>",
                         "the yarn's breaking force [N] for [winding] (its tension limit)")


def parse_scene(data: Mapping[str, Any], name: str = "scene", source: str | None = None) -> Scene:
    """Validate a scene given as nested dicts (e.g. from :func:`tomllib.load`)."""
    if not isinstance(data, Mapping):
        raise SceneError("<scene>", data, "a table of sections")
    _check_keys("", data, SECTIONS)
    if "yarn" not in data:
        raise SceneError("yarn", "<missing>", "a [yarn] table with length, diameter, linear_density, E_L")
    for section in RAW_SECTIONS:
        if section in data and not isinstance(data[section], Mapping):
            raise SceneError(section, data[section], f"a table (e.g. [{section}])")
    solver = data.get("solver", {})
    if isinstance(solver, Mapping) and "preset" in solver and not isinstance(solver["preset"], str):
        from .presets import PRESETS
        raise SceneError("solver.preset", solver["preset"], "one of " + ", ".join(repr(p) for p in PRESETS))
    from .presets import apply_preset
    data = apply_preset(data)
    yarn = YarnSpec.parse(data["yarn"])
    model = ModelSpec.parse(data.get("model", {}))
    l_el = yarn.length / model.elements
    if yarn.diameter >= l_el:
        raise SceneError("yarn.diameter", yarn.diameter,
                         f"a diameter smaller than the element length L / elements = {l_el:g} m",
                         "use fewer elements or check the units")
    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            raise SceneError(key, data[key], "a string")
    effects = EffectsSpec.parse(data.get("effects", {}))
    contact = effects.contact is not None
    scene = Scene(
        name=str(data.get("name", name)),
        yarn=yarn,
        model=model,
        effects=effects,
        ends=EndsSpec.parse(data.get("ends", {})),
        gripper=GripperSpec.parse(data.get("gripper", {})),
        solver=SolverSpec.parse(data.get("solver", {})),
        run=RunSpec.parse(data.get("run", {})),
        static=StaticSpec.parse(data.get("static", {})),
        source=source,
        initial=InitialSpec.parse(_table(data, "initial")),
        bodies=parse_bodies(data.get("bodies"),
                            Path(source).resolve().parent if source else None),
        hook=None if "hook" not in data else hook_spec_of(data["hook"], source),
        env=EnvSettings.from_table(data.get("env")),
        task=TaskSettings.from_table(data.get("task"), contact=contact),
        random=parse_ranges(data.get("random")),
        winding=None if "winding" not in data else WindingSpec.from_table(data["winding"]),
        raw=data,
    )
    _check_bending(scene)
    _check_contact(scene)
    _check_holds(scene)
    _check_winding(scene)
    if not scene.initial.at_rest and (scene.ends.start != "free" or scene.ends.end != "free"):
        raise SceneError("initial", data.get("initial"),
                         "a rigid initial velocity for a yarn with both ends free "
                         f"(ends are {scene.ends.start!r} / {scene.ends.end!r})")
    moving = [ph for ph in scene.gripper.schedule if any(c != 0.0 for c in ph.velocity)]
    if moving and scene.ends.gripper_end is None:
        raise SceneError("gripper.schedule", [list(ph.velocity) for ph in moving],
                         "an end of kind 'gripper' to move (ends.start or ends.end = \"gripper\")",
                         "or remove the schedule")
    return scene


def parse_override(text: str) -> tuple[list[str], Any]:
    """Parse ``section.key=value`` (value in TOML syntax) into a key path and a value."""
    if "=" not in text:
        raise SceneError("--set", text, "section.key=value, e.g. model.elements=16")
    path, value_text = text.split("=", 1)
    keys = [k.strip() for k in path.strip().split(".")]
    if len(keys) < 2 or not all(keys):
        raise SceneError("--set", text, "section.key=value, e.g. model.elements=16")
    allowed = "a TOML value: a number, true/false, a \"quoted string\" or a [list]"
    try:
        doc = tomllib.loads(f"v = {value_text.strip()}")
    except tomllib.TOMLDecodeError as exc:
        raise SceneError("--set " + path.strip(), value_text, allowed, str(exc)) from None
    if list(doc) != ["v"]:
        raise SceneError("--set " + path.strip(), value_text, allowed, "one value only")
    return keys, doc["v"]


def apply_overrides(data: Mapping[str, Any], overrides) -> dict:
    """Copy of ``data`` with each ``section.key=value`` override applied (``overrides``: a
    sequence of them, or one string)."""
    import copy
    out = copy.deepcopy(dict(data))
    if isinstance(overrides, str):   # one override, not its characters
        overrides = [overrides]
    for text in overrides or ():
        keys, value = parse_override(text)
        if keys[0] not in SECTIONS:
            raise unknown_key_error("", keys[0], SECTIONS)
        node = out
        for i, k in enumerate(keys[:-1]):
            if k not in node:
                node[k] = {}
            elif not isinstance(node[k], dict):
                field = ".".join(keys[:i + 1])
                raise SceneError(field, node[k], f"a table for --set {text}",
                                 f"{field} is a value, not a table; set it with --set {field}=VALUE")
            node = node[k]
        node[keys[-1]] = value
    return out


def load_scene(path, overrides=()) -> Scene:
    """Load and validate a TOML scene file, applying ``--set`` style overrides.

    ``path`` is a file or the name of a bundled scene (``"paper_drop"``; an
    existing file wins: :func:`yarn_env.scene.bundled.resolve_scene`)."""
    path = resolve_scene(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError("scene", str(path), "a valid TOML file", str(exc)) from None
    except UnicodeDecodeError as exc:
        raise SceneError("scene", str(path), "a valid TOML file (UTF-8 text)", str(exc)) from None
    except OSError as exc:
        raise SceneError("scene", str(path), "a readable TOML scene file",
                         exc.strerror or type(exc).__name__) from None
    data = apply_overrides(data, overrides)
    return parse_scene(data, name=path.stem, source=str(path))


def with_changes(scene: Scene, overrides) -> Scene:
    """The scene re-validated with extra ``section.key=value`` overrides."""
    data = apply_overrides(scene.raw, overrides)
    return parse_scene(data, name=scene.name, source=scene.source)
