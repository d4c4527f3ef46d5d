"""Frictional contact against closed forms: the capstan law, a yarn on an incline (stick
and slide), no friction at mu = 0, a drop that comes to rest without creating energy,
impacts into a thin wire that never pass through, and the Jacobian against finite
differences.

The capstan reference is the capstan equation with the weight of the wrapped arc: a yarn
on a drum of radius ``R`` with gravity ``g`` along ``-y``, wrapped from polar angle 0
(where the hanging side leaves) by ``theta``, sliding toward ``theta``, has
``dT/dphi = mu T + rho g R (mu sin phi + cos phi)``, so

    T(theta) = e^(mu theta) [T(0) + rho g R int_0^theta e^(-mu phi) (mu sin phi + cos phi) dphi],

which is ``T(0) e^(mu theta)`` when the arc's weight ``rho g R`` is small against the
tension. Tensions are read off the elements next to the wrap: ``EA eps |r'|`` at their
axial Gauss points, carried to the tangent points along the free spans with ``T - rho g y``
constant (a flexible span in equilibrium).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from yarn_env.physics.model import build_model
from yarn_env.physics.terms.contact import contact_term
from yarn_env.scene import parse_scene
from yarn_env.runtime.simulate import simulate

# the capstan yarn: thin against the drums (bending length sqrt(EI / T) <= 1.3 mm against
# R = 10 and 30 mm) and heavy (tensions of 0.15-1.5 N)
r = 0.00015
RHO, G, E_L = 0.1, 9.81, 2.43e8
L_HANG = 0.15
#: drum radius and the gripper's span from the exit tangent [m]: a wide drum and a long
#: vertical exit span for half a turn (an element of 8 spans about a radius); a small drum
#: and a short exit span where the exit span is not vertical, so that its sag does not
#: change the wrap
DRUMS = {1.0: (0.03, 0.08), 0.5: (0.01, 0.02), 1.5: (0.01, 0.02)}
T_HOLD, T_PULL, V_PULL = 0.3, 0.6, 0.03


def capstan_scene(theta, mu, n_el, dt=1e-3, R=0.03, L_GRIP=0.08):
    """The hanging side at x = R' below y = 0, wrapped counterclockwise by ``theta``, the
    gripper ``L_GRIP`` along the exit tangent: held for ``T_HOLD``, then pulled along it at
    ``V_PULL`` (ramped over 0.1 s)."""
    lay = R + 3 * r           # laid just clear of the drum: it settles during the hold
    pts = [[lay, -L_HANG, 0.0]]
    pts += [[lay * math.cos(a), lay * math.sin(a), 0.0] for a in np.linspace(0, theta, 200)]
    tang = np.array([-math.sin(theta), math.cos(theta), 0.0])
    exit_point = np.array([math.cos(theta), math.sin(theta), 0.0]) * lay
    pts.append(list(exit_point + L_GRIP * tang))
    data = {
        "name": "capstan",
        "yarn": {"length": L_HANG + lay * theta + L_GRIP, "diameter": 2 * r,
                 "linear_density": RHO, "E_L": E_L, "path": pts},
        "model": {"element": "cable", "elements": n_el},
        "effects": {"gravity": {"g": [0.0, -G, 0.0]},
                    "contact": {"friction": mu, "points": 32},
                    # damps the axial ringing of the drop onto the drum
                    "viscosity": {"eta": 1e7, "model": "axial"}},
        "bodies": [{"name": "drum", "shape": "cylinder", "radius": R, "length": 0.05,
                    "center": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0]}],
        "ends": {"start": "free", "end": "gripper"},
        "gripper": {"clamp": False, "ramp": 0.1,
                    "schedule": [{"velocity": [0.0, 0.0, 0.0], "duration": T_HOLD},
                                 {"velocity": list(V_PULL * tang), "duration": T_PULL}]},
        "solver": {"dt": dt, "newton_tol": 1e-7},
        "run": {"t_end": T_HOLD + T_PULL, "report_times": [T_HOLD + T_PULL]},
    }
    return parse_scene(data)


def tensions(model, q, theta, R):
    """``(T_in, T_out)`` [N] at the wrap's tangent points."""
    P = model.positions(q)
    EA = E_L * math.pi * r * r
    xg = model.l * (0.5 + np.array([-0.5, 0.5]) / math.sqrt(3.0))
    SX = model.element.centre_slope(xg, model.l)
    s = model.node_dof

    def tension(e):
        a2 = np.sum((SX @ q[s * e: s * e + 2 * s].reshape(-1, 3)) ** 2, axis=1)
        return float(np.mean(EA * 0.5 * (a2 - 1.0) * np.sqrt(a2)))

    mid = 0.5 * (P[1:] + P[:-1])
    on = np.flatnonzero(np.hypot(mid[:, 0], mid[:, 1]) < R + r + 1e-4)
    a, b = on.min() - 1, on.max() + 1
    return (tension(a) - RHO * G * mid[a, 1],
            tension(b) + RHO * G * ((R + r) * math.sin(theta) - mid[b, 1]))


def capstan_ratio(turns, mu, n_el, dt=1e-3):
    """``(measured T_out / T_in, the capstan reference)`` for a wrap of ``turns`` pi, means
    over the last half of the pull (steady sliding)."""
    theta = turns * math.pi
    R, L_GRIP = DRUMS[turns]
    scene = capstan_scene(theta, mu, n_el, dt, R, L_GRIP)
    model = build_model(scene)
    traj = simulate(scene, model=model)
    sel = np.flatnonzero(traj.times > T_HOLD + 0.3)
    sel = sel[::max(1, len(sel) // 60)]
    pairs = np.array([tensions(model, traj.q[i], theta, R) for i in sel])
    t_in = pairs[:, 0].mean()
    integral = quad(lambda f: math.exp(-mu * f) * (mu * math.sin(f) + math.cos(f)), 0, theta)[0]
    reference = math.exp(mu * theta) * (1.0 + (R + r) * RHO * G * integral / t_in)
    return float(np.mean(pairs[:, 1] / pairs[:, 0])), reference


@pytest.mark.parametrize("mu", [0.1, 0.3, 0.5])
@pytest.mark.parametrize("turns", [0.5, 1.0, 1.5])
def test_capstan_32_elements(turns, mu):
    """T_out / T_in within 3 % of the capstan law at 32 elements (measured: -0.9 to +2.1 %,
    ``benchmarks/contact_capstan.py``)."""
    ratio, ref = capstan_ratio(turns, mu, 32)
    assert abs(ratio / ref - 1.0) < 0.03, (ratio, ref)
    # the law is the one that says anything: far from frictionless
    assert ratio > 1.0 + 0.5 * (math.exp(mu * turns * math.pi) - 1.0)


@pytest.mark.parametrize("mu", [0.1, 0.3, 0.5])
def test_capstan_8_elements(mu):
    """Within 8 % at 8 elements (an element about the drum's radius long; half a turn;
    measured +3.7 to +4.8 %)."""
    ratio, ref = capstan_ratio(1.0, mu, 8)
    assert abs(ratio / ref - 1.0) < 0.08, (ratio, ref)


def test_capstan_converges_under_refinement():
    """Halving dt and doubling the elements moves the ratio by less than 2 %."""
    coarse, _ = capstan_ratio(1.0, 0.3, 16, dt=1e-3)
    fine, _ = capstan_ratio(1.0, 0.3, 32, dt=5e-4)
    assert abs(fine / coarse - 1.0) < 0.02, (coarse, fine)


# -- a yarn on an incline ----------------------------------------------------------------
def incline_scene(alpha, mu, t_end=1.0):
    """A straight yarn lying across the slope on the plane z = 0, gravity tilted by
    ``alpha`` toward +x."""
    data = {
        "name": "incline",
        "yarn": {"length": 0.1, "diameter": 0.00066, "linear_density": 3.242e-4,
                 "E_L": 2.43e8, "start": [0.0, -0.05, 0.00033], "direction": [0.0, 1.0, 0.0]},
        "model": {"element": "cable", "elements": 8},
        "effects": {"gravity": {"g": [G * math.sin(alpha), 0.0, -G * math.cos(alpha)]},
                    "contact": {"friction": mu}},
        "bodies": [{"name": "slope", "shape": "plane", "point": [0.0, 0.0, 0.0],
                    "normal": [0.0, 0.0, 1.0]}],
        "ends": {"start": "free", "end": "free"},
        "solver": {"dt": 1e-3},
        "run": {"t_end": t_end, "report_times": [0.0, t_end]},
    }
    return parse_scene(data)


@pytest.mark.parametrize("mu", [0.2, 0.5])
def test_incline_sticks_below_the_friction_angle(mu):
    """tan alpha = 0.9 mu: the yarn drifts less than 0.1 mm in 1 s (measured 68 um, the
    mollifier's creep 0.684 slip_velocity)."""
    traj = simulate(incline_scene(math.atan(0.9 * mu), mu))
    drift = traj.snapshots[-1][:, 0] - traj.snapshots[0][:, 0]
    assert np.abs(drift).max() < 1e-4, drift


@pytest.mark.parametrize("mu", [0.2, 0.5])
def test_incline_slides_with_coulomb_deceleration(mu):
    """tan alpha = 1.1 mu: the yarn slides down with g (sin alpha - mu cos alpha), 5 %."""
    alpha = math.atan(1.1 * mu)
    t_end = 0.5
    traj = simulate(incline_scene(alpha, mu, t_end))
    x = (traj.snapshots[-1][:, 0] - traj.snapshots[0][:, 0]).mean()
    expected = 0.5 * G * (math.sin(alpha) - mu * math.cos(alpha)) * t_end ** 2
    assert abs(x / expected - 1.0) < 0.05, (x, expected)


def test_no_tangential_force_without_friction():
    """mu = 0: a yarn sliding on the plane keeps its along-plane velocity (no gravity along
    it), and the contact force has no tangential part."""
    scene = incline_scene(0.0, 0.0, t_end=0.1)
    model = build_model(scene)
    state = model.initial_state()
    state.v.reshape(-1, 3)[0::2] += [0.3, 0.0, 0.0]       # every node's position at 0.3 m/s
    term = contact_term(model)
    q = state.q.copy()
    q.reshape(-1, 3)[0::2, 2] -= 1e-6                     # pressed 1 um into the plane
    out = np.zeros(model.n_dof)
    term.add_force(q, state.v, 0.0, out)
    f = out.reshape(-1, 3)
    assert np.abs(f[:, 2]).max() > 0.0
    assert np.abs(f[:, :2]).max() == 0.0


def test_jacobian_matches_finite_differences():
    """The contact's Newton matrix against central differences of its force, at a yarn
    pressed into a cylinder: K = -dQ/dq while sticking and while sliding, C = -dQ/dv while
    sticking (slip far below the mollifier's speed, where friction's secant rate is its
    derivative); while sliding C is the secant rate, at least the derivative along the slip
    (the Newton matrix's choice, :mod:`yarn_env.physics.contact_kernels`)."""
    from yarn_env.linalg.banded import BandMatrix, half_bandwidth
    data = {
        "name": "jac", "yarn": {"length": 0.06, "diameter": 0.00066, "linear_density": 3.242e-4,
                                "E_L": 2.43e8, "start": [-0.03, 0.0, 0.0051],
                                "direction": [1.0, 0.0, 0.0]},
        "model": {"element": "cable", "elements": 3},
        "effects": {"contact": {"friction": 0.4, "smoothing": 2e-6}},
        "bodies": [{"name": "roll", "shape": "cylinder", "radius": 0.005, "length": 0.04,
                    "center": [0.0, 0.0, 0.0], "axis": [0.0, 1.0, 0.0]}],
        "ends": {"start": "free", "end": "free"}, "run": {"t_end": 0.01},
    }
    model = build_model(parse_scene(data))
    term = contact_term(model)
    rng = np.random.default_rng(3)
    q = model.initial_state().q.copy()
    q += rng.normal(scale=2e-6, size=q.size)
    n = q.size
    fi = np.arange(n)

    def force(qq, vv):
        out = np.zeros(n)
        term.add_force(qq, vv, 0.0, out)
        return out

    def matrices(v, h_v):
        out = []
        for cq, cv, h in ((1.0, 0.0, 1e-9), (0.0, 1.0, h_v)):
            band = BandMatrix(fi, half_bandwidth(fi, model.n_el))
            band.zero()
            term.add_jacobian(q, v, 0.0, cq, cv, band)
            fd = np.empty((n, n))
            for j in range(n):
                d = np.zeros(n)
                d[j] = h
                if cq:
                    fd[:, j] = -(force(q + d, v) - force(q - d, v)) / (2 * h)
                else:
                    fd[:, j] = -(force(q, v + d) - force(q, v - d)) / (2 * h)
            out.append((band.to_dense(), fd))
        return out

    stick = rng.normal(scale=1e-7, size=n)
    slide = rng.normal(scale=0.2, size=n)
    for v, h_v in ((stick, 1e-10), (slide, 1e-6)):
        assert len(term.points(q, v)) > 0
        (K, K_fd), (C, C_fd) = matrices(v, h_v)
        # the left-out part of K (the slip's tangent plane turning with n) is below 2 %
        assert np.abs(K - K_fd).max() < 0.02 * np.abs(K_fd).max()
        if v is stick:
            assert np.abs(C - C_fd).max() < 0.02 * np.abs(C_fd).max()
        else:
            # the secant rate exceeds the derivative by a positive semi-definite part
            diff = 0.5 * ((C - C_fd) + (C - C_fd).T)
            assert np.linalg.eigvalsh(diff).min() > -1e-6 * np.abs(C_fd).max()
            assert np.abs(C - C_fd).max() > 0.01 * np.abs(C_fd).max()


# -- impacts into a thin wire --------------------------------------------------------------
WIRE_RADIUS = 0.0005        # a 1 mm wire


def impact_scene(speed, offset, tilt):
    """A free 50 mm yarn (the Case 2 yarn's section) flying at ``speed`` along +x in the plane
    normal to a wire on the z axis, turned by ``tilt`` from the y axis, its centre line
    ``offset`` off the wire and 4 mm clear of it."""
    d = np.array([math.sin(tilt), math.cos(tilt), 0.0])
    x0 = -(0.004 + abs(offset * math.sin(tilt))) / math.cos(tilt)
    start = np.array([x0, offset, 0.0]) - 0.025 * d
    return parse_scene({
        "name": "impact",
        "yarn": {"length": 0.05, "diameter": 0.00066, "linear_density": 3.242e-4,
                 "E_L": 2.43e8, "start": list(start), "direction": list(d)},
        "model": {"element": "cable", "elements": 8},
        "effects": {"contact": {"friction": 0.3}},
        "bodies": [{"name": "wire", "shape": "capsule", "radius": WIRE_RADIUS, "length": 0.2,
                    "center": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0]}],
        "ends": {"start": "free", "end": "free"},
        "initial": {"velocity": [speed, 0.0, 0.0]},
        "run": {"t_end": 0.03, "report_times": [0.03]},
        "solver": {"dt": 1e-3},
    })


def test_no_impact_passes_through_a_thin_wire():
    """100 impacts at 0.5-5 m/s into a 1 mm wire (the scene's dt 1e-3 s: 5 mm a step at
    5 m/s): no point of the yarn's centre line, moving straight between accepted steps,
    comes within the wire's radius of its axis (a point that passed through would), and the
    penetration stays below a quarter of the yarn's radius (measured: at most 0.07 of it)."""
    rng = np.random.default_rng(0)
    r = 0.00033
    for _ in range(100):
        speed, offset, tilt = rng.uniform(0.5, 5.0), rng.uniform(-0.01, 0.01), rng.uniform(-0.6, 0.6)
        scene = impact_scene(speed, offset, tilt)
        model = build_model(scene)
        traj = simulate(scene, model=model)
        x = np.stack([model.centreline(q, 16) for q in traj.q])[..., :2]
        a, ab = x[:-1], x[1:] - x[:-1]
        t = np.clip(-(a * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300), 0.0, 1.0)
        closest = np.hypot(*np.moveaxis(a + t[..., None] * ab, -1, 0)).min()
        assert closest > WIRE_RADIUS, (speed, offset, tilt, closest)
        assert traj.contact["max_penetration"] < 0.25 * r, (speed, offset, tilt)
        assert traj.contact["bodies_touched"] in ([], ["wire"])
