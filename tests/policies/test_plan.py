"""``yarn-env plan`` and :mod:`yarn_env.policies.planning`: the search on a closed-form score, the
search space, the printed ``[gripper]`` block replayed through ``yarn-env replay --agent
scene``, the robust score's draws, and the errors."""
from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from yarn_env.tools.cli import main
from yarn_env.policies.schedules import SCHEDULES, ScheduleAgent
from yarn_env.policies.planning import (ROBUST_WEIGHT, CEMSettings, Outcome, PlanSettingError, SearchSpace, cem,
                               phases_from_actions, robust_score, schedule_toml)
from yarn_env.scene import load_scene, parse_scene

ROOT = Path(__file__).resolve().parents[2]
TINY = ["--population", "1", "--iterations", "1"]   # 2 schedules simulated


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


# --------------------------------------------------------------------------
# the search and its space
# --------------------------------------------------------------------------

def test_cem_finds_the_maximum_of_a_quadratic():
    """score = -|x - c|^2 has its maximum 0 at c; 8 x 30 samples from 3 away get within 0.05."""
    c = np.array([1.0, -2.0, 0.5])
    calls = []

    def score(x):
        calls.append(x)
        return -float(np.sum((x - c) ** 2))

    res = cem(score, np.zeros(3), np.ones(3), CEMSettings(population=8, elites=2, iterations=30))
    assert np.linalg.norm(res.x - c) < 0.05
    assert res.evaluations == len(calls) == 1 + 8 * 30
    assert all(b >= a for a, b in zip(res.history, res.history[1:]))  # the best is kept
    assert res.score == res.history[-1] == score(res.x)


def test_cem_stops_once_the_target_is_reached():
    res = cem(lambda x: 1.0, np.zeros(2), np.ones(2), CEMSettings(iterations=5), target=1.0)
    assert res.evaluations == 1 and res.history == (1.0,)


def test_search_space_round_trips_table3_and_clips():
    space = SearchSpace(SCHEDULES["table3"], 0.01, 5.0, max_phase_steps=30, velocity_decimals=3)
    x = space.initial()
    assert x.tolist() == pytest.approx([1.5, 1.5, 8, -4.0, 1.0, 5, -2.0, -0.4, 5])
    assert space.phases(x) == SCHEDULES["table3"]
    far = space.phases(np.array([9.0, -9.0, 0.2, 1.23456, 0.0, 99.0, 0.0, 0.0, 3.4]))
    assert far[0] == ((0.0, 5.0, -5.0), 0.01)        # velocities to +-v_max, at least one step
    assert far[1] == ((0.0, 1.235, 0.0), 0.3)         # rounded to mm/s, at most 30 steps
    assert far[2][1] == 0.03


def test_phases_from_actions_replay_the_actions():
    rng = np.random.default_rng(0)
    actions = np.repeat(rng.uniform(-1, 1, (4, 3)), [3, 1, 5, 2], axis=0).astype(np.float32)
    phases = phases_from_actions(actions, 0.01, 5.0)
    assert len(phases) == 4 and [round(d / 0.01) for _, d in phases] == [3, 1, 5, 2]
    agent = ScheduleAgent(phases, 0.01, 5.0)
    played = np.array([agent.action_at(k) for k in range(len(actions))])
    np.testing.assert_allclose(played, actions, atol=1e-6)


def test_robust_score_ranks_the_hooked_fraction_first():
    hooked = Outcome(0, True, None, {"eye": 0.0001}, 0.0)        # score 10.1
    wide = Outcome(1, True, None, {"eye": 0.003}, 0.0)           # score 13
    miss = Outcome(2, False, "eye", {"eye": 0.0}, 0.3)           # score -32, the worst miss
    assert robust_score([hooked, hooked]) > robust_score([wide, miss])
    assert robust_score([wide, miss]) > robust_score([hooked, miss])   # a tie broken by clearance
    assert robust_score([wide, miss]) == pytest.approx(ROBUST_WEIGHT / 2 + (13.0 - 32.0) / 2)


def test_settings_errors_name_the_setting():
    with pytest.raises(PlanSettingError, match=r"population = 0: expected an integer >= 1"):
        CEMSettings(population=0)
    with pytest.raises(PlanSettingError, match=r"elites = 4: expected at most population = 2"):
        CEMSettings(population=2, elites=4)
    with pytest.raises(PlanSettingError, match="good_clearance"):
        CEMSettings(good_clearance=float("nan"))


# --------------------------------------------------------------------------
# yarn-env plan
# --------------------------------------------------------------------------

def paste(scene_text: str, block: str) -> str:
    """The scene text with its [gripper] table replaced by ``block`` (what a user does)."""
    return re.sub(r"(?ms)^\[gripper\]\n.*?(?=^\[)", block + "\n", scene_text, count=1)


def test_printed_block_replays_to_the_planned_result(capsys, tmp_path):
    """The TOML block of ``yarn-env plan`` pasted into the scene and replayed by
    ``yarn-env replay --agent scene`` gives the plan's success and clearances exactly."""
    argv = ["plan", "paper_piecing", *TINY, "--population", "2", "--stop-clearance", "0.01"]
    rc, text, _ = run_cli(capsys, *argv)
    block = text[text.index("\n[gripper]\n") + 1:]
    rc_json, out, _ = run_cli(capsys, *argv, "--json")
    plan = json.loads(out)
    assert rc == rc_json == (0 if plan["success"] else 1)
    assert plan["evaluations"] == 3 and plan["settings"]["population"] == 2
    parsed = tomllib.loads(block)["gripper"]
    assert [{"velocity": p["velocity"], "duration": p["duration"]} for p in parsed["schedule"]] \
        == plan["schedule"]
    assert plan["toml"] == block
    scene = load_scene("paper_piecing")
    assert {k: v for k, v in parsed.items() if k != "schedule"} == \
        {k: v for k, v in scene.raw["gripper"].items() if k != "schedule"}
    pasted = parse_scene({**scene.raw, "gripper": parsed}, name="pasted")
    assert [(list(p.velocity), p.duration) for p in pasted.gripper.schedule] == \
        [(p["velocity"], p["duration"]) for p in plan["schedule"]]
    path = tmp_path / "pasted.toml"
    path.write_text(paste((ROOT / "scenes" / "paper_piecing.toml").read_text(), block))
    _, out, _ = run_cli(capsys, "replay", str(path), "--agent", "scene", "--json")
    replayed = json.loads(out)
    assert replayed["success"] == plan["success"]
    assert replayed["min_clearance_m"] == plan["min_clearance_m"]
    # no [random] table: no draws to check
    assert plan["success_rate"] is None and plan["check_draws"] == [] and not plan["robust"]


def test_robust_plan_reports_the_draws_and_the_replay_of_draw_0(capsys, tmp_path):
    """With --robust the score is the robust score of the search draws; the check draw of
    seed 0 is the episode ``yarn-env replay`` plays on the randomized scene."""
    rc, out, _ = run_cli(capsys, "plan", "piecing_random", *TINY, "--robust", "--draws", "1",
                         "--check-draws", "1", "--batch", "2", "--json")  # plan and Table 3 checked at once
    plan = json.loads(out)
    assert plan["robust"] and len(plan["search_draws"]) == 1
    draw = plan["search_draws"][0]
    assert draw["seed"] == 100_000
    assert plan["search_success_rate"] == float(draw["success"])
    assert plan["score"] >= ROBUST_WEIGHT * draw["success"] - 50
    assert plan["success_rate"] in (0.0, 1.0) and plan["baseline"]["success_rate"] in (0.0, 1.0)
    path = tmp_path / "pasted.toml"
    path.write_text(paste((ROOT / "scenes" / "piecing_random.toml").read_text(), plan["toml"]))
    _, out, _ = run_cli(capsys, "replay", str(path), "--agent", "scene", "--json")
    replayed = json.loads(out)
    check = plan["check_draws"][0]
    assert check["seed"] == 0
    assert replayed["success"] == check["success"]
    assert replayed["min_clearance_m"] == check["min_clearance_m"]


@pytest.mark.parametrize("argv, message", [
    (["--population", "0"], "--population 0: expected an integer >= 1"),
    (["--population", "2", "--elites", "3"], "--elites 3: expected at most population = 2"),
    (["--iterations", "-1"], "--iterations -1: expected an integer >= 0"),
    (["--stop-clearance", "-1"], "--stop-clearance -1.0: expected a finite number >= 0"),
    (["--start", "tabel3"], "--start 'tabel3': expected one of ['scene', 'trained', 'table3', 'table3_late', 'table3_pullback']; "
                            "did you mean 'table3'?"),
    (["--robust"], "--robust: the scene paper_piecing has no [random] ranges"),
    (["--batch", "0"], "--batch 0: expected an integer >= 1"),
    (["--out", "plan.txt"], "--out plan.txt: expected a file name ending in .png"),
    (["--method", "adam"], "--method 'adam': expected 'auto' or 'cem' or 'gradient'"),
    (["--gradient-steps", "-1"], "--gradient-steps -1: expected an integer >= 0"),
])
def test_bad_arguments_name_the_flag(capsys, argv, message):
    rc, _, err = run_cli(capsys, "plan", "paper_piecing", *argv)
    assert rc == 2 and message in err and err.count("\n") == 1


def test_robust_draws_out_of_range(capsys):
    rc, _, err = run_cli(capsys, "plan", "piecing_random", "--robust", "--draws", "0")
    assert rc == 2 and "--draws 0: expected an integer in [1, 100]" in err


@pytest.mark.parametrize("scene, seeds", [("paper_piecing", None), ("piecing_random", [3, 4])])
def test_batch_scoring_gives_the_outcomes_of_one_env(scene, seeds):
    """Scorer(batch=3) plays the episodes in a vector env of 3 (the episodes of a
    schedule on different envs, an env playing several in turn): the outcomes and
    scores are those of one env playing them one after the other."""
    from yarn_env.policies.planning import Scorer

    space = SearchSpace(SCHEDULES["table3"], 0.01, 5.0, max_phase_steps=30, velocity_decimals=3)
    rng = np.random.default_rng(2)
    schedules = [SCHEDULES["table3"]] + [space.phases(space.initial() + rng.normal(0, 0.8, 9))
                                         for _ in range(2)]
    schedules.append(schedules[1])  # a repeat: remembered, not played again
    one, batch = Scorer(load_scene(scene), seeds), Scorer(load_scene(scene), seeds, batch=3)
    try:
        expected = [one.outcomes(p) for p in schedules]
        assert batch.outcomes_many(schedules) == expected
        assert batch.score_many(schedules).tolist() == [one.score(p) for p in schedules]
        assert len(batch._cache) == 3
        # distinct episodes: every one of the 3 x len(seeds) approaches differs
        assert len({o.closest for out in expected[:3] for o in out}) == 3 * len(one.seeds)
    finally:
        one.close()
        batch.close()


def test_schedule_toml_keeps_the_other_gripper_keys():
    block = schedule_toml(SCHEDULES["table3"], {"clamp": True, "v_max": 5.0, "ramp": 0.002,
                                                "schedule": []})
    parsed = tomllib.loads(block)["gripper"]
    assert parsed["clamp"] is True and parsed["ramp"] == 0.002
    assert [(tuple(p["velocity"]), p["duration"]) for p in parsed["schedule"]] == list(SCHEDULES["table3"])


def test_a_given_list_of_phases_starts_the_search():
    """The hook for a policy's rollout: phases in, and with 0 iterations the plan is them,
    scored like any schedule (Table 3 as 18 one-step phases hooks the bundled scene as
    Table 3 does: the same actions)."""
    from yarn_env.policies.planning import plan_schedule
    actions = np.array([ScheduleAgent(SCHEDULES["table3"]).action_at(k) for k in range(18)])
    phases = phases_from_actions(actions, 0.01, 5.0)
    assert len(phases) == 3          # equal actions merge back into Table 3's three phases
    res = plan_schedule(load_scene("paper_piecing"), start=phases, settings=CEMSettings(iterations=0))
    assert res.start == "phases" and res.phases == res.start_phases == phases and res.evaluations == 1
    assert res.outcome == res.baseline and res.outcome.success


def test_the_trained_start_is_the_shipped_agents_rollout(capsys):
    """``--start trained``: the shipped agent's actions on the scene as written, as one-step
    phases; played as a schedule they give its episode (the same clearances to float32
    round-off of the actions), and ``--iterations 0`` prints them."""
    from yarn_env.piecing.randomize import nominal_scene
    from yarn_env.tools.replay import shipped_rollout
    from yarn_env.policies.planning import plan_schedule, start_phases
    from yarn_env.policies.policy import shipped_dir
    if not (shipped_dir() / "policy.npz").is_file():
        pytest.skip("no trained agent shipped")
    scene = load_scene("piecing_random")
    phases, info = shipped_rollout(nominal_scene(scene))
    # one phase per step until the episode ends or the agent's gate stops it (the rest of
    # the episode is then the schedule's end: the gripper at rest)
    assert start_phases("trained", scene) == phases and 3 < len(phases) <= info["t"] / 0.01
    res = plan_schedule(scene, "trained", CEMSettings(iterations=0), check_draws=0)
    assert res.start == "trained" and res.outcome.success == bool(info["is_success"])
    for part, c in info["min_clearance"].items():
        assert res.outcome.min_clearance[part] == pytest.approx(c, abs=2e-5)   # velocities to 1 mm/s
    rc, out, _ = run_cli(capsys, "plan", "piecing_random", "--start", "trained", "--iterations", "0",
                         "--check-draws", "0", "--json")
    assert json.loads(out)["schedule"][0]["duration"] == 0.01


def test_batch_beyond_the_episodes_played_at_once_is_capped(capsys, monkeypatch):
    """``--batch 1000`` with a population of 3 builds no vector env of more than the
    episodes a scorer plays at once (3, and 2 x 2 check draws), and says so."""
    import yarn_env.policies.planning as planning
    sizes = []
    real = planning.Scorer.__init__

    def record(self, scene, seeds=None, batch=1):
        sizes.append(batch)
        real(self, scene, seeds, batch)
    monkeypatch.setattr(planning.Scorer, "__init__", record)
    rc = main(["plan", "piecing_random", "--population", "3", "--iterations", "1",
               "--check-draws", "2", "--batch", "1000", "--json"])
    err = capsys.readouterr().err
    assert rc in (0, 1) and sizes == [3, 4]
    assert "--batch 1000 is more than the 4 episodes played at once" in err


def test_gradient_plan_pieces_a_moved_cell_that_table3_misses(capsys, tmp_path):
    """The eye of piecing_contact moved 1 cm along +x (the cell of docs/agents.md, "A moved
    cell under contact", that CEM's default and larger budgets leave unpieced): Table 3
    misses, ``--method gradient`` pieces it by the paper's rule, and its printed block
    replays to the same result."""
    eye = "hook.position=[0.2945, 0.0171, 0.0870]"
    argv = ["plan", "piecing_contact", "--set", eye, "--method", "gradient", "--json"]
    rc, out, _ = run_cli(capsys, *argv)
    plan = json.loads(out)
    assert rc == 0 and plan["success"] and plan["method"] == "gradient"
    assert plan["baseline"]["success"] is False
    assert 2 <= plan["evaluations"] <= 13
    path = tmp_path / "pasted.toml"
    text = (ROOT / "scenes" / "piecing_contact.toml").read_text()
    path.write_text(paste(text, plan["toml"]))
    _, out, _ = run_cli(capsys, "replay", str(path), "--agent", "scene", "--set", eye, "--json")
    replayed = json.loads(out)
    assert replayed["success"] and replayed["min_clearance_m"] == plan["min_clearance_m"]


def test_gradient_plan_is_for_one_scene(capsys):
    rc, _, err = run_cli(capsys, "plan", "piecing_random", "--method", "gradient", "--robust")
    assert rc == 2 and "--method gradient plans for the scene at its written values" in err


def test_an_episode_whose_physics_failed_keeps_its_closest_approach():
    """A failed step's info has no eye distance (None): the running closest approach stays."""
    from yarn_env.policies.episodes import _Episode
    ep = _Episode(SCHEDULES["table3"], None, 0.01, 5.0)
    ep.observe({"eye_distance": 0.02})
    ep.observe({"eye_distance": None})
    assert ep.closest == 0.02


def test_an_interrupted_gradient_search_keeps_the_best_so_far(monkeypatch):
    """Ctrl-C in the gradient search's second simulation: Interrupted, with the start's score."""
    from yarn_env.interrupt import Interrupted
    import yarn_env.policies.gradient as gradient
    from yarn_env.policies.planning import gradient_search
    scene = load_scene("paper_piecing")
    calls = []
    real = gradient.schedule_gradient

    def flaky(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(gradient, "schedule_gradient", flaky)
    space = SearchSpace(tuple(SCHEDULES["table3"]), 0.01, 5.0)
    with pytest.raises(Interrupted) as exc:
        gradient_search(lambda x: -1.0, space, scene, CEMSettings())
    res = exc.value.partial
    assert res.evaluations == 1 and res.score == -1.0
    assert np.array_equal(res.x, space.initial())


def test_under_the_rested_rule_the_score_counts_the_arm_clearance():
    """Under "rested" the yarn slides into the eye on its wire (eye clearance 0): the score's
    clearance is the support arm's, so schedules that piece are ranked by how far they
    stay from it; under "threaded" every part counts."""
    o = Outcome(None, True, None, {"eye": 0.0, "arm": 0.002}, 0.0, may_touch=("eye",))
    assert o.clearance == 0.002 and o.score == pytest.approx(12.0)
    assert Outcome(None, True, None, {"eye": 0.0, "arm": 0.002}, 0.0).score == 10.0
    from yarn_env.piecing.env import YarnPiecingEnv
    from yarn_env.policies.episodes import may_touch
    assert may_touch(YarnPiecingEnv(load_scene("piecing_contact"))) == ("eye",)
    assert may_touch(YarnPiecingEnv(load_scene("paper_piecing"))) == ()


def test_refine_scores_the_plan_at_twice_the_elements_and_half_the_step(capsys):
    """``--refine``: the start (Table 3, which hooks paper_piecing at 8 and at 16 elements)
    is played on the refined scene too, and the JSON says how it did there."""
    from yarn_env.policies.planning import refined_scene
    fine = refined_scene(load_scene("paper_piecing"))
    assert fine.model.elements == 16 and fine.solver.dt == 1e-3
    rc, out, _ = run_cli(capsys, "plan", "paper_piecing", "--method", "cem", "--iterations", "0",
                         "--refine", "--json")
    plan = json.loads(out)
    assert rc == 0 and plan["success"] and plan["refined"]["success"]
    assert plan["refined"]["min_clearance_m"]["eye"] > 1e-3
    rc, _, err = run_cli(capsys, "plan", "piecing_random", "--refine", "--robust")
    assert rc == 2 and "--refine scores the scene as written at two resolutions" in err
