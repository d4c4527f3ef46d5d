"""Where the model stops being valid (:mod:`yarn_env.runtime.validity`): a typed error beyond the
limit, a warning in the JSON and in the environment's info near it, none for the paper's
scene."""
from __future__ import annotations

import pytest

from yarn_env.tools.cli import main

from tests.helpers import DROP, PIECING, one_error_line


# ----------------------------------------------------------------------------
# where the model stops being valid (yarn_env.runtime.validity)
# ----------------------------------------------------------------------------

PULL = ["--set", 'ends.start="pinned"', "--set", "gripper.schedule=[{velocity=[50,0,0],duration=0.01}]"]
BEAM = ["--set", 'model.element="beam"']   # the paper's element (the cable's Newton fails on the whip)
WHIP = BEAM + ["--set", "gripper.schedule=[{velocity=[0,50,0],duration=0.01},{velocity=[0,-50,0],duration=0.01}]",
        "--set", "run.t_end=0.05", "--set", "run.report_times=[0.05]"]


def test_a_pull_to_twice_the_length_is_a_typed_error(capsys):
    """A pinned far end pulled at 50 m/s for 10 ms: 0.5 m on a 0.32 m yarn."""
    from yarn_env.runtime.validity import STRAIN_LIMIT
    assert main(["simulate", PIECING] + PULL) == 2
    line = one_error_line(capsys)
    assert line.startswith("outside the yarn model's validity: axial strain")
    assert f"(limit {STRAIN_LIMIT:g})" in line


def test_an_unresolved_whip_is_reported_in_the_json(capsys):
    import json
    assert main(["simulate", PIECING, "--json"] + WHIP) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert any("does not resolve" in w for w in result["warnings"])
    assert result["validity"]["max_step_turn"] > 0.5       # measured 1.49 at dt 1e-3
    assert captured.err.count("yarn-env: warning: ") == len(result["warnings"])


@pytest.mark.parametrize("element", ["cable", "beam"])
def test_the_paper_scene_is_within_the_bounds(capsys, element):
    import json

    from yarn_env.runtime.validity import STRAIN_WARN, TURN_WARN
    assert main(["simulate", PIECING, "--json", "--set", f'model.element="{element}"']) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["warnings"] == []
    # Case 2: the chords stretch by 1e-4 (cable) / 1.8e-4 (beam), the nodes' slopes turn by
    # 0.033 / 0.043 rad per 1 ms step at most
    assert result["validity"]["max_strain"] < 0.1 * STRAIN_WARN
    assert result["validity"]["max_step_turn"] < 0.2 * TURN_WARN


def test_the_env_reports_validity_in_info_and_stops_beyond_the_limit():
    import numpy as np

    from yarn_env.piecing.env import YarnPiecingEnv
    env = YarnPiecingEnv(overrides=["gripper.v_max=50", 'model.element="beam"'])
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, 1.0, 0.0]))
    _, _, _, _, info = env.step(np.array([0.0, -1.0, 0.0]))
    assert any("does not resolve" in w for w in info["warnings"])

    env = YarnPiecingEnv(overrides=["gripper.v_max=50", 'ends.start="pinned"'])
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0, 0.0]))
    assert truncated and not terminated and reward == 0.0
    assert info["reason"].startswith("model_invalid: outside the yarn model's validity")

    env = YarnPiecingEnv()
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, 0.3, 0.3]))
    assert info["warnings"] == []


def test_the_out_of_plane_case_is_stopped_as_outside_the_model():
    """The issue's planar case (E_L = 1e4 Pa, g = 1000 m/s^2, no viscosity): the
    weight is 30 EA, the element at the gripper stretches by more than 100 % by
    13 ms (beam; cable 12 ms), and the out-of-plane section mode of the beam that grows
    from there (at a rate that does not depend on dt: docs/robustness.md) is past the
    model's validity."""
    from yarn_env.errors import ValidityError
    from yarn_env.scene import load_scene
    from yarn_env.runtime.simulate import simulate
    scene = load_scene(DROP, ['model.element="beam"', "yarn.E_L=1e4", "effects.gravity.g=[0,0,-1000]",
                              "effects.viscosity.eta=0", "run.t_end=0.05", "run.report_times=[0.05]"])
    with pytest.raises(ValidityError) as info:
        simulate(scene, record=False)
    assert 0.01 < info.value.t < 0.02 and info.value.value > 1.0
