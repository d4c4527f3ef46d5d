"""Table 3 replays in the bundled Case 2 scene (Li et al. 2019, Section 4).

The hook pose in ``scenes/paper_piecing.toml`` was chosen from the simulated
Table 3 motion (see the comment above its ``[hook]`` table): the paper's
schedule threads the yarn through the pigtail's gap into the eye (design
clearance 1.3 mm to the wire ends, 3.4 mm to the arm); holding phase 1 until
0.11 s sweeps the lifted yarn through the support arm at t = 0.19 s.
"""
from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from agents import SCHEDULES
from yarn_env.tools.cli import main
from yarn_env.tools.replay import replay

from tests.helpers import one_error_line

SCENES = Path(__file__).resolve().parents[2] / "scenes"
PIECING = SCENES / "paper_piecing.toml"
LATE = SCENES / "paper_piecing_late.toml"
YARN_RADIUS = 0.33e-3  # Table 2: 0.66 mm diameter
INNER_RADIUS = 4.0e-3  # the hook's eye_diameter / 2


def test_table3_threads_the_yarn_through_the_eye(capsys):
    """The bundled scene as is, through the CLI: exit code 0 and a JSON result."""
    code = main(["replay", str(PIECING), "--agent", "table3", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0
    assert result["success"] is True and result["reason"] == "success"
    assert result["contact"] is None
    assert result["steps"] == 18 and result["t_end_s"] == pytest.approx(0.18)
    # robust, not grazing: the design gives 1.3 mm (eye) and 3.4 mm (arm); the
    # bounds leave room for sub-millimetre changes of the simulated motion
    assert result["min_clearance_m"]["eye"] > 0.8e-3
    assert result["min_clearance_m"]["arm"] > 2.0e-3
    assert result["eye_radial_distance_m"] < INNER_RADIUS - YARN_RADIUS
    assert result["wall_time_s"] > 0


def test_late_schedule_misses_the_eye():
    """Phase 1 held to 0.11 s lifts the yarn past the eye: no success, no touch, the episode
    runs to its time limit (22 mm from the eye's wire, 12 mm from the arm at its closest)."""
    result = replay(LATE, "scene")
    assert result["success"] is False
    assert result["contact"] is None and result["reason"] == "time_limit"
    assert result["min_clearance_m"]["eye"] > 0.01 and result["min_clearance_m"]["arm"] > 0.005


def test_cli_exit_code_on_failure(monkeypatch, capsys):
    import yarn_env.tools.replay as rp
    fake = {"success": False, "contact": {"part": "arm", "t": 0.19}}
    monkeypatch.setattr(rp, "replay", lambda *a, **k: fake)
    assert main(["replay", str(LATE), "--agent", "table3_late", "--json"]) == 1
    assert json.loads(capsys.readouterr().out) == fake


def test_late_scene_is_the_piecing_scene_with_the_late_schedule():
    with PIECING.open("rb") as fh:
        base = tomllib.load(fh)
    with LATE.open("rb") as fh:
        late = tomllib.load(fh)
    assert late["hook"] == base["hook"]
    for section in ("yarn", "model", "effects", "ends", "solver"):
        assert late.get(section) == base.get(section), section
    assert {k: v for k, v in late["gripper"].items() if k != "schedule"} == \
        {k: v for k, v in base["gripper"].items() if k != "schedule"}

    def phases(table):
        return tuple((tuple(float(x) for x in p["velocity"]), p["duration"]) for p in table["schedule"])

    assert phases(base["gripper"]) == SCHEDULES["table3"]
    assert phases(late["gripper"]) == SCHEDULES["table3_late"]


# ----------------------------------------------------------------------------
# replay: agent and schedule mistakes
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    (["--agent", "nosuch"],
     "unknown agent 'nosuch': expected one of ['table3', 'table3_late', 'table3_pullback', 'scene', 'scripted', 'trained']"),
    (["--agent", "table3", "--set", "gripper.v_max=2"], "exceeds v_max = 2 m/s"),
    (["--agent", "table3", "--set", "env.control_dt=0.03"],
     "is not a whole number of control steps of 0.03 s"),
])
def test_replay_agent_errors_are_one_line(capsys, args, message):
    assert main(["replay", str(PIECING)] + args) == 2
    line = one_error_line(capsys)
    assert line.startswith("--agent ") and message in line
