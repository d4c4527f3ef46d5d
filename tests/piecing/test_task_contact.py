"""Piecing judged by the paper's rule under contact (``[task] success = "rested"``): the yarn
slides on the eye's wire, rests inside the eye for the settle time, and a touch of the
support arm ends the episode; ``"threaded"`` keeps the no-touch rule."""
from __future__ import annotations

import pytest

from yarn_env.errors import SceneError
from yarn_env.piecing.env import YarnPiecingEnv
from yarn_env.piecing.env_settings import TaskSettings
from yarn_env.policies.schedules import get_agent
from yarn_env.scene import load_scene

CONTACT = ['effects.contact={friction=0.3}']


def play(env, agent_name="table3", seed=0):
    agent = get_agent(agent_name, env.control_dt, env.v_max)
    obs, info = env.reset(seed=seed)
    infos = [info]
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(agent.predict(obs)[0])
        infos.append(info)
        done = term or trunc
    return infos


def test_table3_rests_in_the_eye_sliding_on_its_wire():
    """piecing_contact: Table 3 touches the eye's wire (allowed) and succeeds once the yarn has
    stayed threaded for 30 ms; the no-touch rule ends the same run at its first crossing
    inside the rim less a yarn radius, before the yarn reaches the wire."""
    infos = play(YarnPiecingEnv("piecing_contact"))
    last = infos[-1]
    assert last["is_success"] and last["reason"] == "success"
    assert last["contact"] is None and last["eye_contact"] is not None
    assert "hook.eye" in last["contact_summary"]["bodies_touched"]
    assert last["contact_summary"]["max_penetration"] < 0.25 * 0.00033
    first_in = min(i["t"] for i in infos if i["in_eye"])
    assert last["t"] >= first_in + 0.03 - 1e-9
    threaded = play(YarnPiecingEnv("piecing_contact", overrides=['task.success="threaded"']))
    assert threaded[-1]["is_success"] and threaded[-1]["contact"] is None
    assert threaded[-1]["t"] < last["t"]
    assert "eye_contact" in threaded[-1]


def test_a_touch_of_the_support_arm_ends_the_episode():
    """A randomized cell where Table 3 sweeps the yarn into the arm (seed 8 of piecing_random)."""
    infos = play(YarnPiecingEnv("piecing_random", overrides=CONTACT), seed=8)
    last = infos[-1]
    assert last["reason"] == "contact: arm" and not last["is_success"]
    assert last["contact"]["part"] == "arm"
    assert "hook.arm" in last["contact_summary"]["bodies_touched"]
    assert last["t"] < 0.4


@pytest.mark.parametrize("task, field", [
    ({"success": "glued"}, "task.success"),
    ({"settle_time": -1.0}, "task.settle_time"),
    ({"settle": 0.1}, "task.settle"),
])
def test_bad_task_table_names_the_field(task, field):
    """At load (the scene's ``task`` spec) and from the table itself."""
    from yarn_env.scene import parse_scene
    scene = load_scene("piecing_contact")
    with pytest.raises(SceneError) as err:
        parse_scene({**scene.raw, "task": task})
    assert err.value.field == field
    with pytest.raises(SceneError) as err:
        TaskSettings.from_table(task, contact=True)
    assert err.value.field == field


def test_rested_needs_contact_and_is_its_default():
    assert TaskSettings.from_scene(load_scene("paper_piecing")).success == "threaded"
    assert TaskSettings.from_scene(load_scene("paper_piecing", CONTACT)).success == "rested"
    with pytest.raises(SceneError) as err:
        TaskSettings.from_scene(load_scene("paper_piecing", ['task.success="rested"']))
    assert err.value.field == "task.success"
