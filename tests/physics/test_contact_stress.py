"""Hard contact cases: each ends finite with a bounded penetration, or as a typed error
where the model's validity ends (never a NaN, never a hang).

- a yarn wrapped 1.5 turns on a cylinder and pulled at 5 m/s;
- a yarn pinched between two cylinders whose gap is half its diameter, pulled through;
- mu = 1.5 over a cylinder;
- a mesh wire of 0.5 mm (triangles, a shell) struck at 3 m/s.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from yarn_env.errors import SimulationError
from yarn_env.physics.model import build_model
from yarn_env.scene import parse_scene
from yarn_env.runtime.simulate import simulate

R_YARN = 0.00033
YARN = {"diameter": 2 * R_YARN, "linear_density": 3.242e-4, "E_L": 2.43e8}


def run(data):
    """``(trajectory or None, error or None)`` of a scene dict."""
    scene = parse_scene(data)
    model = build_model(scene)
    try:
        traj = simulate(scene, model=model)
    except SimulationError as exc:
        assert np.all(np.isfinite(exc.q)) and np.all(np.isfinite(exc.v)), "a typed error " \
            "carries the last accepted, finite state"
        assert exc.t >= 0.0
        return None, exc
    assert np.all(np.isfinite(traj.q)) and np.all(np.isfinite(traj.v))
    return traj, None


def helix(radius, turns, pitch, lead, n=400):
    """A polyline: ``lead`` [m] straight along -x into a helix of ``turns`` about z."""
    a = np.linspace(0.0, 2 * math.pi * turns, n)
    pts = np.column_stack([radius * np.sin(a), radius * np.cos(a), pitch * a / (2 * math.pi)])
    start = pts[0] + np.array([-lead, 0.0, 0.0])
    return np.vstack([start, pts]).tolist(), lead + turns * math.hypot(2 * math.pi * radius,
                                                                       pitch)


def test_wrapped_one_and_a_half_turns_and_pulled_at_5_m_s():
    path, length = helix(0.005 + 1.2 * R_YARN, 1.5, 0.002, 0.02)
    # the polyline's length is the yarn's (a polygon of 400 sides is 1e-4 short of the helix)
    seg = np.linalg.norm(np.diff(np.asarray(path), axis=0), axis=1).sum()
    data = {"name": "wrap", "yarn": {**YARN, "length": float(seg), "path": path},
            "model": {"element": "cable", "elements": 16},
            "effects": {"contact": {"friction": 0.3}},
            "bodies": [{"name": "post", "shape": "cylinder", "radius": 0.005, "length": 0.05,
                        "center": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0]}],
            "ends": {"start": "gripper", "end": "free"},
            "gripper": {"schedule": [{"velocity": [-5.0, 0.0, 0.0], "duration": 0.01}]},
            "run": {"t_end": 0.01, "report_times": [0.01]}, "solver": {"dt": 1e-3}}
    traj, err = run(data)
    if traj is not None:
        assert traj.contact["max_penetration"] < R_YARN
        assert traj.contact["bodies_touched"] == ["post"]


def test_pinched_between_two_cylinders_and_pulled_through():
    gap = R_YARN            # half the yarn's diameter
    rr = 0.005
    data = {"name": "pinch", "yarn": {**YARN, "length": 0.06, "start": [-0.03, 0.0, 0.0],
                                      "direction": [1.0, 0.0, 0.0]},
            "model": {"element": "cable", "elements": 12},
            "effects": {"contact": {"friction": 0.3}},
            "bodies": [{"name": "upper", "shape": "cylinder", "radius": rr, "length": 0.02,
                        "center": [0.0, 0.0, rr + 0.5 * gap], "axis": [0.0, 1.0, 0.0]},
                       {"name": "lower", "shape": "cylinder", "radius": rr, "length": 0.02,
                        "center": [0.0, 0.0, -rr - 0.5 * gap], "axis": [0.0, 1.0, 0.0]}],
            "ends": {"start": "free", "end": "gripper"},
            "gripper": {"schedule": [{"velocity": [1.0, 0.0, 0.0], "duration": 0.02}]},
            "run": {"t_end": 0.02, "report_times": [0.02]}, "solver": {"dt": 1e-3}}
    traj, err = run(data)
    if traj is not None:
        # squeezed by (d - gap) / 2 a side at most, with the contact spring's give
        assert traj.contact["max_penetration"] < 0.75 * R_YARN
        assert set(traj.contact["bodies_touched"]) == {"upper", "lower"}


def test_friction_coefficient_1_5():
    data = {"name": "mu15", "yarn": {**YARN, "length": 0.1, "start": [-0.05, 0.0, 0.0054],
                                     "direction": [1.0, 0.0, 0.0]},
            "model": {"element": "cable", "elements": 16},
            "effects": {"contact": {"friction": 1.5}, "gravity": {"g": [0.0, 0.0, -9.81]}},
            "bodies": [{"name": "bar", "shape": "cylinder", "radius": 0.005, "length": 0.05,
                        "center": [0.0, 0.0, 0.0], "axis": [0.0, 1.0, 0.0]}],
            "ends": {"start": "free", "end": "gripper"},
            "gripper": {"schedule": [{"velocity": [0.0, 0.0, -1.0], "duration": 0.05}]},
            "run": {"t_end": 0.05, "report_times": [0.05]}, "solver": {"dt": 1e-3}}
    traj, err = run(data)
    if traj is not None:
        assert traj.contact["max_penetration"] < 0.25 * R_YARN


def test_a_mesh_wire_of_half_a_millimetre(tmp_path):
    mesh = trimesh.creation.capsule(height=0.02, radius=0.00025, count=[12, 12])
    path = tmp_path / "wire.stl"
    mesh.export(path)
    data = {"name": "mesh", "yarn": {**YARN, "length": 0.04, "start": [-0.004, -0.02, 0.0],
                                     "direction": [0.0, 1.0, 0.0]},
            "model": {"element": "cable", "elements": 8},
            "effects": {"contact": {"friction": 0.3}},
            "bodies": [{"name": "wire", "shape": "mesh", "file": str(path)}],
            "ends": {"start": "free", "end": "free"},
            "initial": {"velocity": [3.0, 0.0, 0.0]},
            "run": {"t_end": 0.01, "report_times": [0.01]}, "solver": {"dt": 1e-3}}
    traj, err = run(data)
    if traj is not None:
        x = traj.snapshots[-1][:, 0]
        # the shell stops the yarn: its middle stays on the near side of the wire
        assert x[len(x) // 2] < 0.0
        assert traj.contact["max_penetration"] < R_YARN
        assert traj.contact["bodies_touched"] == ["wire"]
