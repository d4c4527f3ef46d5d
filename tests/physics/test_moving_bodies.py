"""Rigid bodies that move (``velocity``) or whose surface moves (``angular_velocity`` of a
cylinder): friction acts on the slip relative to the surface. A belt carries a yarn by
Coulomb's law, a fast wire catches it (the travel check is relative to the body); a spinning bobbin takes up a yarn hung over it at the speed of
its surface, ``omega (R + r)``, and the capstan law holds in the bobbin's frame (the slip's
sign decides the friction's direction, its size nothing); a yarn pinched in a nip narrower
than itself ends in a typed error, never an exception out of compiled code."""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from scipy.integrate import quad

from tests.physics import test_contact_physics as capstan
from yarn_env.errors import SceneError, SimulationError
from yarn_env.physics.model import build_model
from yarn_env.scene import parse_scene
from yarn_env.runtime.simulate import simulate

R_BOBBIN = 0.03


def bobbin_scene(omega, n_el=16, dt=1e-3, t_end=0.5, mu=0.5):
    """The capstan yarn (thin and heavy: bending length below a millimetre) hung over a
    bobbin of radius 30 mm spinning at ``omega`` [rad/s] about +z: both ends free, 0.15 m
    hanging on each side, gravity along -y."""
    r, hang = capstan.r, capstan.L_HANG
    lay = R_BOBBIN + 3 * r
    pts = ([[lay, -hang, 0.0]]
           + [[lay * math.cos(a), lay * math.sin(a), 0.0] for a in np.linspace(0, math.pi, 200)]
           + [[-lay, -hang, 0.0]])
    times = [round(0.1 * k, 10) for k in range(int(round(t_end / 0.1)) + 1)]
    return parse_scene({
        "yarn": {"length": 2 * hang + math.pi * lay, "diameter": 2 * r,
                 "linear_density": capstan.RHO, "E_L": capstan.E_L, "path": pts},
        "model": {"element": "cable", "elements": n_el},
        "effects": {"gravity": {"g": [0.0, -capstan.G, 0.0]},
                    "contact": {"friction": mu, "points": 32},
                    "viscosity": {"eta": 1e7, "model": "axial"}},
        "bodies": [{"name": "bobbin", "shape": "cylinder", "radius": R_BOBBIN, "length": 0.05,
                    "center": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0],
                    "angular_velocity": omega}],
        "ends": {"start": "free", "end": "free"},
        "solver": {"dt": dt, "newton_tol": 1e-7},
        "run": {"t_end": t_end, "report_times": times}})


def take_up(omega, n_el=16, dt=1e-3):
    """The speed [m/s] at which each hanging end moves along the yarn (the rising and the
    falling one) over the last 0.2 s, against ``omega (R + r)``."""
    tr = simulate(bobbin_scene(omega, n_el, dt))
    P = tr.snapshots
    rise = (P[-1][0, 1] - P[-3][0, 1]) / 0.2
    fall = -(P[-1][-1, 1] - P[-3][-1, 1]) / 0.2
    return rise, fall, omega * (R_BOBBIN + capstan.r)


@pytest.mark.parametrize("omega", [2.0, 4.0])
def test_a_spinning_bobbin_takes_the_yarn_up_at_its_surface_speed(omega):
    """Within 1 % of ``omega (R + r)`` (the centre line turns with the surface where it
    sticks; measured: -0.14 / +0.06 % at 2 rad/s and -0.23 / +0.36 % at 4 rad/s, 16
    elements, dt 1e-3 s; -0.06 / +0.54 % at 32 elements and dt 5e-4 s)."""
    rise, fall, surface = take_up(omega)
    assert rise == pytest.approx(surface, rel=0.01)
    assert fall == pytest.approx(surface, rel=0.01)


def test_a_still_bobbin_holds_the_balanced_yarn():
    """The check can fail: without the spin the balanced yarn stays (its ends sway by less
    than 1 % of the take-up speed at 2 rad/s; measured 0.16 mm/s)."""
    rise, fall, _ = take_up(0.0)
    assert abs(rise) < 6e-4 and abs(fall) < 6e-4


def rotating_capstan(surface, turns=1.0, mu=0.3, n_el=16):
    """``(T_out / T_in, the capstan law with the slip's sign)`` for the capstan test's yarn
    pulled over its drum while the drum's surface moves at ``surface`` [m/s] along the pull."""
    theta = turns * math.pi
    R, grip = capstan.DRUMS[turns]
    data = copy.deepcopy(dict(capstan.capstan_scene(theta, mu, n_el, 1e-3, R, grip).raw))
    data["bodies"][0]["angular_velocity"] = surface / R
    scene = parse_scene(data)
    model = build_model(scene)
    traj = simulate(scene, model=model)
    # the last 0.12 s of the pull: a drum that turns along the pull drags the yarn during the
    # hold, and the slack it leaves on the gripper's side is taken in by 0.75 s
    sel = np.flatnonzero(traj.times > capstan.T_HOLD + capstan.T_PULL - 0.12)
    sel = sel[::max(1, len(sel) // 60)]
    pairs = np.array([capstan.tensions(model, traj.q[i], theta, R) for i in sel])
    t_in = pairs[:, 0].mean()
    s = math.copysign(1.0, capstan.V_PULL - surface)        # the slip's direction
    integral = quad(lambda f: math.exp(-s * mu * f) * (s * mu * math.sin(f) + math.cos(f)),
                    0, theta)[0]
    law = math.exp(s * mu * theta) * (1.0 + (R + capstan.r) * capstan.RHO * capstan.G
                                      * integral / t_in)
    return float(np.mean(pairs[:, 1] / pairs[:, 0])), law


@pytest.mark.parametrize("surface", [-capstan.V_PULL, 0.5 * capstan.V_PULL])
def test_the_capstan_law_holds_in_the_spinning_drums_frame(surface):
    """The drum's surface against the pull (slip 6 cm/s) or along it but slower (slip 1.5
    cm/s): the same ratio as on a still drum, within 3 % at 16 elements (measured -0.02 %
    and -0.26 %, the still drum +0.15 %)."""
    ratio, law = rotating_capstan(surface)
    assert ratio == pytest.approx(law, rel=0.03)


def test_a_pinch_narrower_than_the_yarn_is_a_typed_error():
    """Two counter-rotating rollers 5 % of the yarn's diameter closer than it, the yarn
    squeezed between them from the start: a :class:`~yarn_env.errors.SimulationError`
    (Newton fails at the smallest step: the pinch is where the contact model's Newton
    iteration stops), not ``ZeroDivisionError`` out of the compiled step (the rod's frame
    divided by a zero length before the package's kernels took numba's NumPy error model)."""
    r, R = 0.00033, 0.01
    gap = 2 * r * 0.95
    yc = R + gap / 2
    scene = parse_scene({
        "yarn": {"length": 0.1, "diameter": 2 * r, "linear_density": 3.242e-4, "E_L": 2.43e8,
                 "start": [-0.08, 0.0, 0.0], "direction": [1.0, 0.0, 0.0]},
        "model": {"element": "rod", "elements": 16},
        "effects": {"contact": {"friction": 0.5},
                    "viscosity": {"eta": 1.52e8, "model": "continuum"}},
        "bodies": [{"name": "top", "shape": "cylinder", "radius": R, "length": 0.02,
                    "center": [0.0, yc, 0.0], "axis": [0.0, 0.0, 1.0], "angular_velocity": 5.0},
                   {"name": "bottom", "shape": "cylinder", "radius": R, "length": 0.02,
                    "center": [0.0, -yc, 0.0], "axis": [0.0, 0.0, 1.0],
                    "angular_velocity": -5.0}],
        "ends": {"start": "free", "end": "free"},
        "solver": {"dt": 1e-3}, "run": {"t_end": 0.05, "report_times": [0.0, 0.05]}})
    try:
        tr = simulate(scene)
    except SimulationError as exc:
        assert "t = " in str(exc)
    else:   # a clean run is fine too: then it is finite and the yarn moved along the nip
        assert np.all(np.isfinite(tr.snapshots))


# -- translating bodies (``velocity``) --------------------------------------------------
G = 9.81


def belt_scene(velocity, shape="box", mu=0.5, t_end=0.1, n_el=8, dt=1e-3):
    """A straight yarn lying along y on a belt (a box's top face, or a plane, at z = 0 at
    t = 0) that moves at ``velocity`` [m/s]; gravity along -z. The yarn starts with the
    belt's normal velocity, so that the belt does not strike it: only friction sets it
    moving along the belt."""
    body = ({"shape": "box", "center": [0.0, 0.0, -0.05], "size": [1.0, 1.0, 0.1]}
            if shape == "box" else {"shape": "plane", "point": [0.0, 0.0, 0.0],
                                    "normal": [0.0, 0.0, 1.0]})
    body.update(name="belt", velocity=list(velocity))
    times = [round(0.01 * k, 10) for k in range(int(round(t_end / 0.01)) + 1)]
    return parse_scene({
        "yarn": {"length": 0.1, "diameter": 0.00066, "linear_density": 3.242e-4,
                 "E_L": 2.43e8, "start": [0.0, -0.05, 0.00033], "direction": [0.0, 1.0, 0.0]},
        "model": {"element": "cable", "elements": n_el},
        "effects": {"gravity": {"g": [0.0, 0.0, -G]}, "contact": {"friction": mu}},
        "bodies": [body],
        "initial": {"velocity": [0.0, 0.0, velocity[2]]},
        "ends": {"start": "free", "end": "free"},
        "solver": {"dt": dt},
        "run": {"t_end": t_end, "report_times": times}})


@pytest.mark.parametrize("shape, velocity", [("box", (0.1, 0.05, 0.02)), ("plane", (0.1, 0.0, -0.02)),
                                             ("box", (0.1, 0.0, 0.2))])
def test_a_translating_belt_carries_the_yarn_by_coulomb_friction(shape, velocity):
    """The yarn at rest on a belt that moves at ``u``: it slips with acceleration ``mu g``
    along the belt's tangential velocity ``u_t`` until it moves with it at ``t* = |u_t| /
    (mu g)``, so after ``T`` it has moved ``u_t (T - t* / 2)``, and it rides the belt's
    normal motion ``u_n T`` throughout. Measured at 8 elements and dt 1e-3 s: -7.7e-5
    relative along the belt, 1.7e-8 m normal to it (the contact spring's compression under
    the yarn's weight); -1.8e-5 at 16 elements and dt 5e-4 s."""
    mu, T = 0.5, 0.1
    tr = simulate(belt_scene(velocity, shape, mu, T))
    P = tr.snapshots
    moved = P[-1].mean(axis=0) - P[0].mean(axis=0)
    u = np.asarray(velocity)
    u_t = np.array([u[0], u[1], 0.0])
    t_star = np.linalg.norm(u_t) / (mu * G)
    expected = u_t * (T - t_star / 2)
    np.testing.assert_allclose(moved[:2], expected[:2], rtol=1e-3, atol=1e-7)
    assert moved[2] == pytest.approx(u[2] * T, abs=1e-6)
    # it ends moving with the belt
    np.testing.assert_allclose((P[-1].mean(axis=0) - P[-2].mean(axis=0)) / 0.01, u, atol=1e-5)


def test_a_still_belt_holds_the_yarn():
    """The check can fail: on a belt at rest the yarn does not move (less than 0.1 um)."""
    P = simulate(belt_scene((0.0, 0.0, 0.0))).snapshots
    assert np.abs(P[-1] - P[0]).max() < 1e-7


def test_a_fast_wire_does_not_pass_through_the_yarn():
    """A 1 mm wire swept at 3 m/s into a free yarn (3 mm a step of 1 ms, seven times the
    travel limit): the step control measures the travel relative to the moving body and
    cuts the steps, so the wire catches the yarn's middle and carries it (without the
    body's motion in the travel check the wire passes through it)."""
    scene = parse_scene({
        "yarn": {"length": 0.1, "diameter": 0.00066, "linear_density": 3.242e-4,
                 "E_L": 2.43e8, "start": [0.0, -0.05, 0.0], "direction": [0.0, 1.0, 0.0]},
        "model": {"element": "cable", "elements": 8},
        "effects": {"contact": {"friction": 0.3}},
        "bodies": [{"name": "wire", "shape": "capsule", "radius": 0.0005, "length": 0.02,
                    "center": [-0.005, 0.0, 0.0], "axis": [0.0, 0.0, 1.0],
                    "velocity": [3.0, 0.0, 0.0]}],
        "ends": {"start": "free", "end": "free"},
        "solver": {"dt": 1e-3},
        "run": {"t_end": 0.01, "report_times": [0.0, 0.01]}})
    middle = simulate(scene).snapshots[-1][4]          # node 4 of 8: the yarn's middle
    wire_x = -0.005 + 3.0 * 0.01
    assert middle[0] > wire_x + 0.0005                  # in front of the wire, carried


def test_a_body_velocity_is_checked_when_the_scene_is_loaded():
    data = dict(belt_scene((0.1, 0.0, 0.0)).raw)
    data["bodies"] = [dict(data["bodies"][0], velocity=[0.1, 1e3, 0.0])]
    with pytest.raises(SceneError, match=r"bodies\.belt\.velocity"):
        parse_scene(data)


# -- an end held by a body (``[ends] start = { body = "NAME", clamp = true }``) -----------
def held_scene(omega, velocity=(0.0, 0.0, 0.0), contact=True, n_el=16, dt=1e-3, t_end=0.5,
               element="cable"):
    """The capstan test's yarn, 0.15 m, hanging along -y (gravity) from the surface of a
    bobbin of radius 30 mm (axis +z) that holds its start end (clamped, tangent -y) and
    spins at ``omega`` [rad/s] and translates at ``velocity`` [m/s]; the rod (its director
    carried too) with continuum viscosity, the cable with the axial reading."""
    r = capstan.r
    eff = {"gravity": {"g": [0.0, -capstan.G, 0.0]},
           "viscosity": {"eta": 1e7, "model": "axial" if element == "cable" else "continuum"}}
    if contact:
        eff["contact"] = {"friction": 0.5, "points": 32}
    times = [round(0.1 * k, 10) for k in range(int(round(t_end / 0.1)) + 1)]
    return parse_scene({
        "yarn": {"length": capstan.L_HANG, "diameter": 2 * r, "linear_density": capstan.RHO,
                 "E_L": capstan.E_L, "start": [R_BOBBIN + r, 0.0, 0.0],
                 "direction": [0.0, -1.0, 0.0]},
        "model": {"element": element, "elements": n_el},
        "effects": eff,
        "bodies": [{"name": "bobbin", "shape": "cylinder", "radius": R_BOBBIN, "length": 0.05,
                    "center": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0],
                    "angular_velocity": omega, "velocity": list(velocity)}],
        "ends": {"start": {"body": "bobbin", "clamp": True}, "end": "free"},
        "solver": {"dt": dt, "newton_tol": 1e-7},
        "run": {"t_end": t_end, "report_times": times}})


def _carried_start(omega, velocity, t):
    """Where the bobbin has carried the held end by ``t``: ``u t + R(omega t) x_0``."""
    x0 = R_BOBBIN + capstan.r
    return np.array([x0 * math.cos(omega * t), x0 * math.sin(omega * t), 0.0]) + np.asarray(velocity) * t


@pytest.mark.parametrize("omega, element", [(2.0, "cable"), (4.0, "cable"), (2.0, "rod")])
def test_a_bobbin_holding_the_end_winds_the_yarn_at_its_surface_speed(omega, element):
    """The bobbin turns the held end about its axis and winds the hanging yarn onto its
    surface: the free end rises at ``omega (R + r)`` within 1 % (measured -0.065 % at 2
    rad/s and -0.010 % at 4, 16 elements, dt 1e-3 s; -0.010 % at 2 rad/s with 32 elements
    and dt 5e-4 s; the rod, its director carried: -0.030 %), and the held end is where the
    bobbin carried it."""
    P = simulate(held_scene(omega, element=element)).snapshots
    rise = (P[-1][-1, 1] - P[-3][-1, 1]) / 0.2
    assert rise == pytest.approx(omega * (R_BOBBIN + capstan.r), rel=0.01)
    np.testing.assert_allclose(P[-1][0], _carried_start(omega, (0, 0, 0), 0.5), atol=1e-12)


def test_a_translating_body_carries_the_end_it_holds():
    """A bobbin that rises at 5 cm/s and does not spin lifts the hanging yarn: its free end
    rises at the same speed (measured -2.9e-5 relative), its held end is carried exactly."""
    u = (0.0, 0.05, 0.0)
    P = simulate(held_scene(0.0, u, contact=False)).snapshots
    rise = (P[-1][-1, 1] - P[-3][-1, 1]) / 0.2
    assert rise == pytest.approx(0.05, rel=1e-3)
    np.testing.assert_allclose(P[-1][0], _carried_start(0.0, u, 0.5), atol=1e-12)


@pytest.mark.parametrize("omega, velocity", [(2.0, (0.0, 0.0, 0.0)), (3.0, (0.0, 0.05, 0.0))])
def test_the_budget_closes_with_an_end_held_by_a_moving_body(omega, velocity):
    """kinetic + strain + gravity + dissipated - work stays constant from t = 0.1 s on, to
    1e-4 of the work the body does on the yarn over that time (2.9 / 6.1 mJ; measured
    1.3e-7 and 4.3e-5): the work is the held coordinates' reaction on their velocity, with
    the body's centripetal acceleration in the reaction. (Before 0.1 s the start's viscous
    transient, microseconds long, is not resolved by the steps: a constant offset that
    shrinks with dt, as after the gripper's velocity jumps.)"""
    E = simulate(held_scene(omega, velocity, contact=False)).energies
    total = np.array([e["kinetic"] + e["strain"] + e["gravity"] + e["dissipated"] - e["work"]
                      for e in E])
    work = E[-1]["work"] - E[1]["work"]
    assert work > 1e-3
    assert np.abs(total[1:] - total[1]).max() < 1e-4 * work


@pytest.mark.parametrize("ends, field", [
    ({"start": {"body": "spool"}, "end": "free"}, r"ends\.start\.body"),
    ({"start": {"body": "bobbin", "grip": True}, "end": "free"}, r"ends\.start\.grip"),
    ({"start": {"body": "bobbin", "clamp": "yes"}, "end": "free"}, r"ends\.start\.clamp"),
    ({"start": 3, "end": "free"}, r"ends\.start"),
])
def test_a_wrong_held_end_is_an_error_naming_the_field(ends, field):
    data = dict(held_scene(2.0).raw, ends=ends)
    with pytest.raises(SceneError, match=field):
        parse_scene(data)
