"""Determinism: the same scene gives the same trajectory bit for bit, also after
other runs in between and when a model or an integrator object is reused (no
hidden state in models, force terms, integrators or compiled kernels)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from yarn_env.solvers import make_integrator
from yarn_env.physics.model import build_model
from yarn_env.scene import load_scene
from yarn_env.runtime.simulate import simulate

from tests.conftest import make_scene

SCENES = Path(__file__).resolve().parents[2] / "scenes"


def drop():
    """Case 1, cheap: gravity, continuum viscosity, paper drag, gripper along x."""
    return load_scene(SCENES / "paper_drop.toml",
                      ["model.elements=4", "run.t_end=0.05", "run.report_times=[0.05]"])


def piecing():
    """Case 2 over its first 0.1 s: 3D gripper motion with a sharp change at 0.08 s."""
    return load_scene(SCENES / "paper_piecing.toml", ["run.t_end=0.1", "run.report_times=[0.08, 0.1]"])


def relaxation():
    """Internal-variable viscosity (extra state), crossflow drag with wind, ramps."""
    return make_scene(model={"elements": 3},
                      effects={"gravity": {"g": [0.0, 0.0, -9.81]},
                               "viscosity": {"eta": 3.7e8, "model": "relaxation"},
                               "drag": {"model": "crossflow", "wind": [0.0, 1.0, 0.0]}},
                      ends={"start": "pinned", "end": "gripper"},
                      gripper={"schedule": [{"velocity": [0.0, 0.5, 0.5], "duration": 0.02},
                                            {"velocity": [0.0, -1.0, 0.0], "duration": 0.02}],
                               "ramp": 0.005},
                      run={"t_end": 0.05})


def explicit():
    """RK45 over 0.2 ms (its step is held to microseconds by the section modes)."""
    return make_scene(model={"elements": 2}, effects={"gravity": {"g": [0.0, 0.0, -9.81]}},
                      ends={"start": "clamped", "end": "free"},
                      solver={"integrator": "rk45", "dt": 1e-4}, run={"t_end": 2e-4})


SCENE_MAKERS = {"drop": drop, "piecing": piecing, "relaxation": relaxation, "rk45": explicit}


def assert_identical(a, b):
    assert a.steps == b.steps and a.rejected == b.rejected
    assert np.array_equal(a.times, b.times)
    assert np.array_equal(a.q, b.q)
    assert np.array_equal(a.v, b.v)
    assert np.array_equal(a.snapshots, b.snapshots)


@pytest.fixture(scope="module")
def reference():
    """One fresh run of each scene, each from its own freshly loaded scene."""
    return {name: simulate(make()) for name, make in SCENE_MAKERS.items()}


@pytest.mark.parametrize("name", SCENE_MAKERS)
def test_same_scene_twice_is_bit_identical(reference, name):
    assert_identical(simulate(SCENE_MAKERS[name]()), reference[name])


@pytest.mark.parametrize("name", SCENE_MAKERS)
def test_no_hidden_state_between_runs(reference, name):
    """Run every other scene first, then this one: the same bits."""
    for other, make in SCENE_MAKERS.items():
        if other != name:
            simulate(make())
    assert_identical(simulate(SCENE_MAKERS[name]()), reference[name])


def test_reused_model_and_integrator_objects(reference):
    """A model and an integrator object reused for a second run, with a run of
    another scene (and its own integrator state) in between, give the same bits."""
    scene = relaxation()
    model = build_model(scene)
    integrator = make_integrator(scene.solver)
    first = simulate(scene, model=model, integrator=integrator)
    other = drop()
    simulate(other, integrator=integrator)          # the same integrator object, another model
    second = simulate(scene, model=model, integrator=integrator)
    assert_identical(first, reference["relaxation"])
    assert_identical(second, reference["relaxation"])


def test_recording_does_not_change_the_motion(reference):
    """``record=False`` keeps only the report snapshots; they are the same bits."""
    quiet = simulate(drop(), record=False)
    assert quiet.q.shape[0] == 1
    assert np.array_equal(quiet.snapshots, reference["drop"].snapshots)
    assert quiet.steps == reference["drop"].steps
