"""Hard cases for the model, each short enough for CI (marker ``stress``), and
blow-ups as typed errors.

Every case runs a scene through :func:`yarn_env.runtime.simulate.simulate` and checks:

* the run completes and every recorded coordinate and velocity is finite;
* the yarn's length ``model.arc_length(q)`` stays within a tolerance of ``L`` at
  every accepted step. The length change is the mean axial strain, so the
  tolerance is an upper bound of the strain the case can physically produce:

  - released from rest under gravity: the tension stays below ``3 W``
    (``W = lambda g L`` the weight; a rigid rod pinned at one end and released
    horizontally pulls ``2.5 W`` at the bottom of its swing: ``omega^2 = 3 g / L``,
    ``T = W + (W / g) omega^2 L / 2``), so ``|l / L - 1| <= 3 W / (E_L A)``;
  - an end whose velocity jumps by ``dv`` sends a strain front of at most the
    axial-impact strain ``dv / c``, ``c = sqrt(E_L / rho)`` the bar wave speed
    (a transverse jump gives less: Smith's ``(dv / (sqrt(2) c))^(4/3)``);

* undamped (no viscosity, no drag, ``rho_inf = 1``) and without a moving
  gripper: the energy ``model.energy(state)`` (kinetic + elastic + gravity) never
  exceeds its initial value by more than what Newton's tolerance allows: each
  step may leave a position error up to ``newton_tol`` [m] against forces of
  order ``W``, so ``E - E_0 <= n_steps * W * newton_tol``;
* with a gripper: its node follows the integral of the commanded velocity
  profile (sharp changes, or linear ramps centred on each change) to round-off.

Each case runs once (:func:`measure`, cached); the extra physics of a case
(settling, beam theory at tiny load, folding, dissipation) reuses that run.
``python -m tests.physics.test_stress`` prints the measured table (docs/robustness.md,
"The stress suite"). Horizons were chosen from measured cost so that the
file runs in about 40 s on two cores.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pytest

from yarn_env.physics.model import State, build_model
from yarn_env.runtime.simulate import simulate
from yarn_env.solvers.static import solve_static

from tests.conftest import POLYESTER, make_scene

stress = pytest.mark.stress

G = 9.81
GRAVITY = {"gravity": {"g": [0.0, 0.0, -G]}}
#: Table 1 bundle density [kg/m^3] (linear density over the section area)
RHO = POLYESTER["linear_density"] / (math.pi * POLYESTER["diameter"] ** 2 / 4)
#: round-off allowance for the gripper's position [m]: 1e3 steps of 1e-16 relative error on
#: 0.3 m accumulate to 3e-14 m; a margin of 30
ROUND_OFF = 1e-12


# ----------------------------------------------------------------------------
# measurements
# ----------------------------------------------------------------------------

def weight(scene) -> float:
    """``W = lambda g L`` [N] with the scene's gravity magnitude."""
    g = np.linalg.norm(scene.effects.gravity.g) if scene.effects.gravity else 0.0
    return scene.yarn.linear_density * g * scene.yarn.length


def axial_stiffness(scene) -> float:
    """``E_L A`` [N]."""
    return scene.yarn.E_L * scene.yarn.area


def wave_speed(scene) -> float:
    """Bar wave speed ``c = sqrt(E_L / rho)`` [m/s]."""
    return math.sqrt(scene.yarn.E_L * scene.yarn.area / scene.yarn.linear_density)


def length_strain(model, traj, max_samples: int = 2000) -> np.ndarray:
    """``l(t) / L - 1`` at every accepted step (every k-th one, and the last, on
    runs of more than ``max_samples`` steps: the 18 s run, whose length varies
    over the ~0.1 s of a swing, not from step to step)."""
    L = model.scene.yarn.length
    stride = max(1, -(-len(traj.q) // max_samples))
    qs = list(traj.q[::stride]) + [traj.q[-1]]
    return np.array([model.arc_length(q) for q in qs]) / L - 1.0


def energies(model, traj) -> np.ndarray:
    """``model.energy(state)`` [J] at every accepted step."""
    return np.array([model.energy(State(t, q, v)) for t, q, v in zip(traj.times, traj.q, traj.v)])


def energy_bound(scene, traj) -> float:
    """Largest energy growth [J] Newton's tolerance allows (module docstring)."""
    return traj.steps * weight(scene) * scene.solver.newton_tol


def commanded_position(scene, start, times) -> np.ndarray:
    """Exact integral ``(n, 3)`` [m] of the gripper's commanded velocity profile:
    at each command ``(t_c, v, ramp)`` the velocity goes linearly from its value
    at ``t_c`` to ``v`` over ``ramp`` (at once for ``ramp = 0``), then stays."""
    cmds = scene.gripper.commands()
    out = np.empty((len(times), 3))
    for k, t in enumerate(times):
        pos = np.array(start, dtype=float)
        v_from = np.zeros(3)
        for i, (t_c, v, ramp) in enumerate(cmds):
            t_next = cmds[i + 1][0] if i + 1 < len(cmds) else math.inf
            if t <= t_c:
                break
            tau = min(t, t_next) - t_c
            if ramp > 0.0 and tau < ramp:
                pos += v_from * tau + (v - v_from) * tau**2 / (2 * ramp)
                v_from = v_from + (v - v_from) * tau / ramp
            else:
                r = ramp if ramp > 0.0 else 0.0
                pos += v_from * r + 0.5 * (v - v_from) * r + v * (tau - r)
                v_from = np.array(v, dtype=float)
        out[k] = pos
    return out


def gripper_error(model, traj) -> float:
    """Largest distance [m] of the driven node from the commanded path."""
    scene = model.scene
    start = model.q0[model.drive]
    expect = commanded_position(scene, start, traj.times)
    return float(np.max(np.abs(traj.q[:, model.drive] - expect)))


def undamped(**sections):
    """A scene with the Table 1 yarn, gravity, no dissipation and ``rho_inf = 1``."""
    solver = {"rho_inf": 1.0, **sections.pop("solver", {})}
    return make_scene(effects=sections.pop("effects", GRAVITY), solver=solver, **sections)


def alternating(n: int, speed: float, duration: float, axis: int = 1) -> list[dict]:
    """``n`` phases of ``+speed, -speed, ...`` [m/s] along ``axis``, ``duration`` [s] each."""
    phases = []
    for i in range(n):
        v = [0.0, 0.0, 0.0]
        v[axis] = speed if i % 2 == 0 else -speed
        phases.append({"velocity": v, "duration": duration})
    return phases


def test_commanded_position_integrates_the_schedule():
    """The reference path itself. A sharp schedule is piecewise linear. A ramped one
    lags it by ``v1 ramp / 2`` once each centred ramp is over (the first ramp starts
    at 0; docs/model.md, "Gripper velocity changes"), and at a scheduled change itself,
    mid-ramp, is off by a further ``dv ramp / 8``."""
    def scene(ramp):
        return make_scene(ends={"start": "free", "end": "gripper"},
                          gripper={"schedule": alternating(3, 10.0, 0.01), "ramp": ramp,
                                   "v_max": 10.0}, run={"t_end": 0.03})
    start = [0.32, 0.0, 0.0]
    changes = np.array([0.01, 0.02, 0.03])
    sharp = commanded_position(scene(0.0), start, changes)[:, 1]
    np.testing.assert_allclose(sharp, [0.1, 0.0, 0.1], atol=1e-15)
    ramp, lag = 1e-3, 10.0 * 1e-3 / 2
    after = commanded_position(scene(ramp), start, changes + ramp / 2)[:, 1]
    np.testing.assert_allclose(after, commanded_position(scene(0.0), start, changes + ramp / 2)[:, 1]
                               - lag, atol=1e-15)
    mid = commanded_position(scene(ramp), start, changes)[:, 1]
    dv = np.array([-20.0, 20.0, -10.0])
    np.testing.assert_allclose(mid, sharp - lag + dv * ramp / 8, atol=1e-15)


# ----------------------------------------------------------------------------
# the cases: a scene, its strain tolerance, and which checks apply
# ----------------------------------------------------------------------------

def gravity_strain(scene) -> float:
    """Strain bound of a yarn released under gravity: ``3 W / (E_L A)``."""
    return 3 * weight(scene) / axial_stiffness(scene)


def impact_strain(dv: float):
    """Strain bound ``dv / c`` of a velocity jump ``dv`` [m/s] at an end (plus gravity's)."""
    return lambda scene: dv / wave_speed(scene) + gravity_strain(scene)


@dataclass(frozen=True)
class Case:
    """A hard scene. ``undamped``: check the energy bound; ``gripper``: check the
    driven node's path; ``strain``: the length tolerance as a function of the scene."""

    scene: Callable[[], object]
    strain: Callable[[object], float]
    what: str
    undamped: bool = False
    gripper: bool = False


def _stiff():
    return undamped(yarn={"E_L": 1e10}, model={"elements": 8},
                    ends={"start": "pinned", "end": "free"}, run={"t_end": 0.4})


def _thin(t_end):
    d = 1e-4   # 0.1 mm at L = 0.32 m; 8 elements of 40 mm: l / d = 400
    # the material density of Table 1's bundle: lambda = rho pi d^2 / 4
    return lambda: undamped(yarn={"diameter": d, "linear_density": RHO * math.pi * d**2 / 4},
                            model={"elements": 8}, ends={"start": "pinned", "end": "free"},
                            run={"t_end": t_end})


def _fast(ramp):
    return lambda: make_scene(
        model={"elements": 4}, effects=GRAVITY, ends={"start": "free", "end": "gripper"},
        gripper={"schedule": alternating(3, 10.0, 0.01), "ramp": ramp, "v_max": 10.0},
        run={"t_end": 0.03, "report_times": [0.01, 0.02, 0.03]})


def _viscous():
    return make_scene(model={"elements": 8},
                      effects={**GRAVITY, "viscosity": {"eta": 1e9, "model": "continuum"}},
                      ends={"start": "clamped", "end": "free"}, solver={"rho_inf": 1.0},
                      run={"t_end": 0.5})


def _viscous_pulled():
    return make_scene(model={"elements": 8},
                      effects={**GRAVITY, "viscosity": {"eta": 1e9, "model": "continuum"},
                               "drag": {"model": "paper"}},
                      ends={"start": "free", "end": "gripper"},
                      gripper={"schedule": [{"velocity": [0.1, 0.0, 0.0], "duration": 0.3}]},
                      run={"t_end": 0.3})


def _many():
    return undamped(model={"elements": 64}, ends={"start": "pinned", "end": "free"},
                    run={"t_end": 0.1})


#: Table 1's viscosity [Pa s] and the bending creep time ``eta / E_L`` [s] it gives (3.6 s)
LONG_ETA = 3.7e8
CREEP_TIME = LONG_ETA / POLYESTER["E_L"]
#: the long case's horizon: 5 creep times [s] (18 s), and its step [s] (docs/robustness.md)
LONG_T_END = round(5 * CREEP_TIME)
LONG_DT = 4e-3


def _long():
    return make_scene(model={"elements": 8},
                      effects={**GRAVITY, "viscosity": {"eta": LONG_ETA, "model": "continuum"}},
                      ends={"start": "clamped", "end": "free"}, solver={"dt": LONG_DT},
                      run={"t_end": LONG_T_END, "report_times": [LONG_T_END]})


def _fold():
    return make_scene(model={"elements": 8}, effects=GRAVITY, ends={"start": "free", "end": "gripper"},
                      gripper={"schedule": [{"velocity": [-1.0, 0.0, 0.0], "duration": 0.25}]},
                      run={"t_end": 0.25})


ZERO_G = 1e-6


def _zero_g():
    return undamped(effects={"gravity": {"g": [0.0, 0.0, -ZERO_G]}}, model={"elements": 8},
                    ends={"start": "clamped", "end": "free"}, run={"t_end": 1.25})


CASES = {
    "stiff": Case(_stiff, gravity_strain, undamped=True,
                  what="E_L = 1e10 Pa (100x Table 1; first axial mode 1.6e4 rad/s = 16/dt), "
                       "pinned-free released horizontally, 0.4 s: past the bottom of the swing"),
    "thin": Case(_thin(0.04), gravity_strain, undamped=True,
                 what="d = 0.1 mm (EA L^2 / EI = 1.6e8), pinned-free released, 0.04 s"),
    "thin-long": Case(_thin(0.1), gravity_strain, undamped=True,
                      what="the same over 0.1 s: past 0.044 s, where a Newton started from the "
                           "extrapolated section accelerations collapsed the step"),
    "fast-sharp": Case(_fast(0.0), impact_strain(20.0), gripper=True,
                       what="gripper +10, -10, +10 m/s in y, 10 ms each, sharp reversals, 4 elements"),
    "fast-ramp": Case(_fast(1e-3), impact_strain(20.0), gripper=True,
                      what="the same with 1 ms ramps (about the bar-wave transit L / c)"),
    "viscous": Case(_viscous, gravity_strain,
                    what="eta = 1e9 Pa s continuum (creep time 10 s), clamped-free released, 0.5 s"),
    "viscous-pulled": Case(_viscous_pulled, impact_strain(0.1), gripper=True,
                           what="eta = 1e9 Pa s in Case 1 (gripper 0.1 m/s, drag), 0.3 s"),
    "many": Case(_many, gravity_strain, undamped=True,
                 what="64 elements (l = 5 mm, 780 coordinates), pinned-free released, 0.1 s"),
    "long": Case(_long, gravity_strain,
                 what="18 s (5 creep times eta / E_L), dt 4e-3, clamped-free with Table 1's "
                      "continuum viscosity: settles"),
    "fold": Case(_fold, impact_strain(1.0), gripper=True,
                 what="gripper back along the yarn at 1 m/s for 0.25 s (78 % of L): folds"),
    "zero-g": Case(_zero_g, gravity_strain, undamped=True,
                   what="g = 1e-6 m/s^2 (deflections of 0.2 um), clamped-free released, 1.25 s"),
}


@functools.lru_cache(maxsize=None)
def measure(name: str) -> dict:
    """Run case ``name`` once (cached) and measure everything the tests check."""
    case = CASES[name]
    sc = case.scene()
    model = build_model(sc)
    traj = simulate(sc, model=model)
    out = {"scene": sc, "model": model, "traj": traj, "wall_s": traj.wall_time_s,
           "steps": traj.steps, "rejected": traj.rejected,
           "finite": bool(np.all(np.isfinite(traj.q)) and np.all(np.isfinite(traj.v))),
           "strain": float(np.max(np.abs(length_strain(model, traj)))), "strain_tol": case.strain(sc)}
    if case.undamped:
        E = energies(model, traj)
        out["energy_growth"] = float(E.max() - E[0])
        out["energy_bound"] = energy_bound(sc, traj)
        out["energy_scale"] = weight(sc) * sc.yarn.length
    if case.gripper:
        out["gripper_error"] = gripper_error(model, traj)
    return out


CASE_PARAMS = [pytest.param(n, id=n) for n in CASES]


@stress
@pytest.mark.parametrize("name", CASE_PARAMS)
def test_hard_case(name):
    """The run completes without NaN/Inf; the length stays within the case's strain
    bound of L; undamped: the energy stays within the Newton bound; with a gripper:
    its node is on the commanded path to round-off."""
    m = measure(name)
    sc, traj = m["scene"], m["traj"]
    assert traj.times[-1] == pytest.approx(sc.run.t_end, abs=1e-12)
    assert m["finite"] and np.all(np.isfinite(traj.snapshots))
    assert m["strain"] <= m["strain_tol"], (m["strain"], m["strain_tol"])
    if "energy_growth" in m:
        assert m["energy_growth"] <= m["energy_bound"], (m["energy_growth"], m["energy_bound"])
    if "gripper_error" in m:
        assert m["gripper_error"] <= ROUND_OFF


@stress
def test_fast_gripper_reaches_the_sharp_positions():
    """Sharp reversals: at the phase ends the gripper is at y = 0.1, 0, 0.1 m exactly."""
    traj = measure("fast-sharp")["traj"]
    np.testing.assert_allclose(traj.snapshots[:, -1, 1], [0.1, 0.0, 0.1], atol=ROUND_OFF)


@stress
def test_high_viscosity_only_dissipates():
    """eta = 1e9 Pa s with rho_inf = 1: the energy falls at every step (to what
    Newton's tolerance allows, ``W newton_tol`` per step)."""
    m = measure("viscous")
    E = energies(m["model"], m["traj"])
    assert np.max(np.diff(E)) <= weight(m["scene"]) * m["scene"].solver.newton_tol
    assert E[-1] < E[0]


@stress
def test_long_horizon_settles_to_static_equilibrium():
    """After 5 creep times the motion has died out (kinetic energy below 1e-9 of
    lambda g L^2) and the shape is the static equilibrium of the same scene
    (``solve_static``) to 0.1 mm, a ninth of the diameter. The deflection is large
    (q L^3 / EI = 54.5: the tip hangs 0.2 m down), so the check is not trivial.

    The horizon is set by the Kelvin-Voigt bending creep time ``eta / E_L = 3.6 s``:
    a yarn that is not locked creeps to its static shape over a few of them.
    ``5 eta / E_L = 18 s``; measured (kinetic energy / bound, distance from the static
    shape) with the beam's default "tied": 3.0x / 0.52 mm at 10 s, 0.12x / 0.115 mm at
    15 s, 0.020x / 0.049 mm at 18 s; with "nodal", whose residual locking adds elastic
    stiffness that the viscosity (on ``e11``) does not damp and so shortens the creep:
    0.018x / 0.041 mm at 10 s, 3.3e-5x / 0.0023 mm at 18 s. The
    motion is slow (the first bending period 2.4 s), so the step is 4e-3 s: at 1e-3,
    2e-3, 4e-3 and 1e-2 s these numbers agree to the digits given."""
    m = measure("long")
    sc, model, traj = m["scene"], m["model"], m["traj"]
    assert model.kinetic_energy(traj.v[-1]) <= 1e-9 * weight(sc) * sc.yarn.length
    static = solve_static(sc, model=model)
    assert np.max(np.linalg.norm(traj.snapshots[-1] - static.positions, axis=1)) <= 1e-4
    assert static.positions[-1, 2] < -0.2


@stress
def test_yarn_folds_back_on_itself():
    """The gripper ends at x = 0.32 - 0.25 m; the free end is behind it: folded."""
    p = measure("fold")["traj"].snapshots[-1]
    assert p[-1, 0] == pytest.approx(0.07, abs=ROUND_OFF)
    assert p[0, 0] < p[-1, 0]


@stress
def test_nearly_zero_gravity_is_linear_beam_theory():
    """g = 1e-6 m/s^2, deflections twenty times Newton's tolerance: the static tip
    deflection is Euler-Bernoulli's q L^4 / (8 E I) (8 elements: within 1 %), and
    released at rest the tip swings to twice it (a step load on an undamped linear
    system; measured 2.02) near half the first period, 2 pi / (1.875^2
    sqrt(EI / (lambda L^4))) / 2 = 1.2 s."""
    m = measure("zero-g")
    sc, model, traj = m["scene"], m["model"], m["traj"]
    EI = sc.yarn.E_L * math.pi * sc.yarn.diameter**4 / 64
    w_beam = sc.yarn.linear_density * ZERO_G * sc.yarn.length**4 / (8 * EI)
    w_static = -solve_static(sc, model=model).positions[-1, 2]
    assert w_static == pytest.approx(w_beam, rel=1e-2)
    peak = -np.min(traj.q[:, -10])              # z of the far end
    assert peak / w_static == pytest.approx(2.0, rel=0.05)


@stress
@pytest.mark.parametrize("fibre_points, tight", [(None, True), (3, False)])
def test_tied_keeps_the_whip_tight_with_its_exact_fibre_rule(fibre_points, tight):
    """The beam's "tied" form in the 4-element whip (1 ms ramps): with its fibre strain
    integrated exactly (5 Gauss points, the default) the length stays within the
    bar-wave bound (measured 1.9 %, bound 6 %); with 3 points, the reduced rule of the
    other forms, the shear tied at the nodes lets the centre line stretch between the
    fibre points (measured 17 %)."""
    model = {"elements": 4, "formulation": "tied"}
    if fibre_points is not None:
        model["axial_points"] = fibre_points
    sc = make_scene(
        model=model, effects=GRAVITY, ends={"start": "free", "end": "gripper"},
        gripper={"schedule": alternating(3, 10.0, 0.01), "ramp": 1e-3, "v_max": 10.0},
        run={"t_end": 0.03, "report_times": [0.01, 0.02, 0.03]})
    m = build_model(sc)
    strain = float(np.max(np.abs(length_strain(m, simulate(sc, model=m)))))
    assert (strain <= impact_strain(20.0)(sc)) == tight, strain


# ----------------------------------------------------------------------------
# blow-ups are typed errors
# ----------------------------------------------------------------------------

def kicked(model, vz: float):
    """The model with every node starting at ``vz`` [m/s] along z (a velocity
    initial condition; ``simulate`` starts from ``model.initial_state()``)."""
    from dataclasses import fields

    from yarn_env.physics.model import Model

    class Kicked(Model):
        def initial_state(self):
            s = super().initial_state()
            s.v.reshape(-1, 12)[:, 2] = vz
            return s

    return Kicked(**{f.name: getattr(model, f.name) for f in fields(model)})


def _free_yarn(g=-G):
    return make_scene(model={"elements": 2}, effects={"gravity": {"g": [0.0, 0.0, g]}},
                      run={"t_end": 0.01})


def test_blow_up_is_a_typed_error():
    """1e6 m/s, a hundred times the blow-up speed: ``simulate`` raises
    :class:`BlowUpError` with the time, the step, the quantity and finite
    coordinates, and returns nothing."""
    from yarn_env.errors import BlowUpError, SimulationError
    from yarn_env.solvers.base import MAX_SPEED
    sc = _free_yarn()
    with pytest.raises(BlowUpError) as info:
        simulate(sc, model=kicked(build_model(sc), 1e6))
    err = info.value
    assert isinstance(err, SimulationError)
    assert "speed" in err.quantity and err.value > MAX_SPEED
    assert 0.0 <= err.t <= sc.run.t_end and isinstance(err.step, int) and err.step >= 0
    assert f"step {err.step}" in str(err) and "t = " in str(err)
    assert err.q is not None and np.all(np.isfinite(err.q))
    assert err.v is not None and np.all(np.isfinite(err.v))


def test_blow_up_carries_the_last_accepted_state():
    """Starting at 9997 m/s, gravity of 1000 m/s^2 adds 1 m/s per 1 ms step: the
    fourth step crosses MAX_SPEED = 1e4 m/s. The error must describe the last
    good state: t = 3 ms, 3 accepted steps, speeds within MAX_SPEED."""
    from yarn_env.errors import BlowUpError
    from yarn_env.solvers.base import MAX_SPEED
    sc = _free_yarn(g=-1000.0)
    with pytest.raises(BlowUpError) as info:
        simulate(sc, model=kicked(build_model(sc), -(MAX_SPEED - 3.0)))
    err = info.value
    assert err.step == 3 and err.t == pytest.approx(0.003, abs=1e-12)
    assert np.max(np.abs(err.v.reshape(-1, 12)[:, :3])) <= MAX_SPEED


def test_nan_state_is_a_typed_error_never_nan_positions():
    """A NaN velocity cannot be stepped: Newton fails at every step size and a
    :class:`SimulationError` (here ConvergenceError) is raised with the finite
    positions of the last accepted state; no trajectory with NaN is returned."""
    from yarn_env.errors import SimulationError
    sc = _free_yarn()
    with pytest.raises(SimulationError) as info:
        simulate(sc, model=kicked(build_model(sc), float("nan")))
    assert info.value.step == 0 and info.value.t == 0.0
    assert np.all(np.isfinite(info.value.q))


def robustness_table() -> str:
    """The measured table, in Markdown (docs/robustness.md, "The stress suite")."""
    rows = ["| case | scene | steps (rejected) | length: max abs(l/L - 1) (tol) "
            "| energy growth (bound) [J] | gripper error [m] | wall [s] |",
            "|---|---|---|---|---|---|---|"]
    for name, case in CASES.items():
        m = measure(name)
        energy = (f"{m['energy_growth']:.1e} ({m['energy_bound']:.1e})" if "energy_growth" in m else "-")
        grip = f"{m['gripper_error']:.0e}" if "gripper_error" in m else "-"
        rows.append(f"| {name} | {case.what} | {m['steps']} ({m['rejected']}) "
                    f"| {m['strain']:.1e} ({m['strain_tol']:.1e}) | {energy} | {grip} | {m['wall_s']:.1f} |")
    return "\n".join(rows)


if __name__ == "__main__":   # pragma: no cover
    print(robustness_table())
