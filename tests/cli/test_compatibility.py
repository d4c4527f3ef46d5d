"""Promises kept (issue 31 item 5): every command, flag, scene section and key, env id, JSON
field and import path that users have keeps working.

Each list below is literal data, written down once from what the package offers today, so
that removing or renaming an item fails here; additions are allowed (every test asserts
listed <= actual). When an item has to go, remove it here on purpose and say so in the
changelog; when one is added, add it here. Internals are not listed: underscored names and
the compiled kernels (``*kernels``, ``physics.fused``, ``scene_fields``). The wheel's own
``yarn_env.scenes`` package (``python -m yarn_env.scenes.place_hook``) exists only in an
installed wheel, where ``.ci/check_wheel.py`` runs it.
"""
from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import sys
import tempfile
import tomllib
from pathlib import Path

import pytest

from yarn_env.cli import build_parser, main

from tests.helpers import PIECING, ROOT, one_error_line

# ----------------------------------------------------------------------------
# the command line
# ----------------------------------------------------------------------------

#: console scripts of pyproject.toml and their entry points
SCRIPTS = {"yarn-env": "yarn_env.cli:main"}
#: ``python -m MODULE`` entry points named in the README and the docs
MODULES_RUN = ("yarn_env", "yarn_env.warmup", "agents.train", "agents.evaluate", "agents.export",
               "agents.curve", "agents.demos", "agents.schedule_demos")
#: flags of ``yarn-env`` itself
TOP_FLAGS = ("-v", "--verbose", "--version")
#: every ``yarn-env`` sub-command and its flags (``-h`` left out)
COMMANDS = {
    "simulate": ("--set", "--json", "--out", "--force"),
    "static": ("--set", "--json"),
    "plot": ("--set", "--out", "--force"),
    "replay": ("--set", "--agent", "--json", "--gif", "--gif-slowdown", "--force"),
    "plan": ("--set", "--start", "--iterations", "--population", "--elites", "--seed",
             "--stop-clearance", "--robust", "--draws", "--check-draws", "--batch", "--json", "--out",
             "--force"),
    "bench": ("--quick", "--out", "--workers", "--ray-address", "--ray-timeout", "--resume"),
    "warmup": ("--json",),
    "train": ("--scene", "--algo", "--hyperparams", "--hp", "--steps", "--out", "--n-envs", "--seed",
              "--eval-freq", "--eval-episodes", "--checkpoint-freq", "--verbose", "--tensorboard",
              "--force", "--resume", "--observe-hook", "--observe-time", "--residual", "--schedule",
              "--decisions", "--miss-below", "--demos", "--demo-episodes", "--demo-seed",
              "--demo-iterations", "--bc-epochs", "--bc-weight-decay", "--bc-gate-folds", "--bc-rounds",
              "--sil-rounds", "--sil-episodes", "--sil-noise", "--sil-iterations", "--gate-episodes",
              "--gate-steps", "--gate-contact", "--residual-translate", "--residual-scale", "--set",
              "--n-steps", "--torch-threads", "--max-minutes", "--baseline"),
    "evaluate": ("--agent", "--scene", "--episodes", "--seed", "--json", "--batch", "--workers",
                 "--ray-address", "--ray-timeout"),
}
#: the values that a flag or positional argument offers: (command, dest) -> choices
CHOICES = {
    ("bench", "what"): ("accuracy", "speed", "effects"),
    ("train", "algo"): ("ppo", "sac"),
    ("train", "decisions"): (1, 2),
}
#: ``replay --agent`` names
REPLAY_AGENTS = ("table3", "table3_late", "table3_pullback", "scene", "trained")
#: scenes that commands accept by name
BUNDLED_SCENES = ("cantilever", "paper_drop", "paper_piecing", "paper_piecing_late", "piecing_contact",
                  "piecing_random", "piecing_soft", "piecing_stiff", "piecing_wide")


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


def _flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings}


def test_every_command_and_flag_is_still_there():
    parser = build_parser()
    assert set(TOP_FLAGS) <= _flags(parser)
    commands = _subcommands(parser)
    assert set(COMMANDS) <= set(commands)
    missing = {name: sorted(set(flags) - _flags(commands[name])) for name, flags in COMMANDS.items()}
    assert not any(missing.values()), missing


def test_every_choice_is_still_offered():
    commands = _subcommands(build_parser())
    for (command, dest), listed in CHOICES.items():
        action = next(a for a in commands[command]._actions if a.dest == dest)
        assert set(listed) <= set(action.choices), (command, dest)


def test_the_console_script_and_the_python_m_entry_points():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert SCRIPTS.items() <= scripts.items()
    for module in MODULES_RUN:
        spec = importlib.util.find_spec(module)
        assert spec is not None, module
        if spec.submodule_search_locations is not None:      # a package: its __main__
            assert importlib.util.find_spec(module + ".__main__") is not None, module
        else:
            assert hasattr(importlib.import_module(module), "main"), module


def test_every_replay_agent_name_is_still_accepted(capsys):
    assert main(["replay", PIECING, "--agent", "nosuch"]) == 2
    line = one_error_line(capsys)
    offered = line.split("expected one of ", 1)[1]
    assert all(f"'{name}'" in offered for name in REPLAY_AGENTS), line


def test_every_bundled_scene_is_still_bundled():
    from yarn_env.bundled import bundled_scenes
    assert set(BUNDLED_SCENES) <= set(bundled_scenes())


# ----------------------------------------------------------------------------
# the environment's ids
# ----------------------------------------------------------------------------

#: Gymnasium ids that ``import yarn_env`` registers (each with a vector entry point)
ENV_IDS = ("yarn_env/YarnPiecing-v0",)


def test_every_env_id_is_registered_with_its_vector_entry_point():
    import gymnasium as gym

    import yarn_env  # noqa: F401  (registers the environments)
    for env_id in ENV_IDS:
        assert env_id in gym.registry, env_id
        assert gym.registry[env_id].vector_entry_point, env_id


def test_the_module_prefixed_id_makes_the_env():
    """``gymnasium.make("yarn_env:yarn_env/YarnPiecing-v0")`` imports the package itself."""
    import gymnasium as gym
    env = gym.make("yarn_env:" + ENV_IDS[0])
    try:
        obs, info = env.reset(seed=0)
        assert env.observation_space.contains(obs)
    finally:
        env.close()


# ----------------------------------------------------------------------------
# scene sections and keys
# ----------------------------------------------------------------------------

#: the top-level tables and strings of a scene file
SCENE_SECTIONS = ("name", "description", "yarn", "model", "effects", "ends", "gripper", "solver", "run",
                  "static", "initial", "hook", "bodies", "env", "task", "random")
#: ``[random]``'s allowed sections
RANDOM_SECTIONS = ("yarn", "hook")
#: ``[solver] preset`` names
SOLVER_PRESETS = ("fast", "balanced", "accurate")
#: every table's keys, as the parsers list them (the titles of docs/reference/scene_keys.md)
SCENE_KEYS = {
    "[yarn]": ("E_L", "E_T", "G_LT", "G_TT", "diameter", "direction", "length", "linear_density",
               "nu_LT", "nu_TT", "path", "start"),
    "[model]": ("axial_points", "element", "elements", "formulation"),
    "[effects.gravity]": ("g",),
    "[effects.viscosity]": ("bending", "eta", "model"),
    "[effects.drag]": ("C_r", "C_t", "air_density", "air_viscosity", "model", "wind"),
    "[effects.contact]": ("damping", "friction", "newton_rtol", "points", "slip_velocity", "smoothing",
                          "stiffness", "travel"),
    "[ends]": ("end", "start"),
    "[gripper]": ("clamp", "ramp", "schedule", "v_max"),
    "[gripper] schedule = [{...}, ...]": ("duration", "velocity"),
    "[solver]": ("atol", "dt", "integrator", "jacobian_reuse", "newton_max_iter", "newton_tol", "preset",
                 "rho_inf", "rtol"),
    "[run]": ("report_times", "t_end"),
    "[static]": ("load_steps", "max_cuts", "max_iter", "tol"),
    "[initial]": ("angular_velocity", "velocity"),
    '[[bodies]] shape = "cylinder"': ("angular_velocity", "axis", "center", "friction", "length", "name",
                                      "radius", "shape"),
    '[[bodies]] shape = "capsule"': ("angular_velocity", "axis", "center", "friction", "length", "name",
                                     "radius", "shape"),
    '[[bodies]] shape = "box"': ("axis", "center", "friction", "name", "shape", "size", "x_axis"),
    '[[bodies]] shape = "plane"': ("friction", "name", "normal", "point", "shape"),
    '[[bodies]] shape = "mesh"': ("center", "file", "friction", "name", "shape"),
    '[hook] type = "pigtail"': ("type", "wire_diameter", "eye_diameter", "gap", "gap_angle_deg",
                                "arm_length", "position", "normal", "arm_direction"),
    '[hook] type = "mesh"': ("type", "eye", "arm", "eye_diameter", "position", "normal", "arm_direction"),
    "[env]": ("control_dt", "max_episode_time", "observation_points", "reward", "success_min_time"),
    "[env.reward]": ("clearance", "clearance_scale", "contact", "control", "progress", "success"),
    "[task]": ("settle_time", "success"),
}


def _generator():
    """docs/gen_scene_keys.py, which reads each table's keys from its parser."""
    path = ROOT / "docs" / "gen_scene_keys.py"
    spec = importlib.util.spec_from_file_location("gen_scene_keys", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(spec.name, module)     # its dataclasses look their module up
    spec.loader.exec_module(sys.modules[spec.name])
    return sys.modules[spec.name]


def test_every_scene_section_is_still_read():
    from yarn_env.piecing.randomize import ALLOWED_SECTIONS
    from yarn_env.presets import PRESETS
    from yarn_env.scene import SECTIONS
    assert set(SCENE_SECTIONS) <= set(SECTIONS)
    assert set(RANDOM_SECTIONS) <= set(ALLOWED_SECTIONS)
    assert set(SOLVER_PRESETS) <= set(PRESETS)


def test_every_scene_key_is_still_accepted():
    gen = _generator()
    samples = gen._samples()
    found = {}
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        (base / gen.PROBE_FILE).write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
        for prefix, section in gen.sections(base):
            table, _ = gen._minimal(section.parse, samples.get(prefix, {}))
            found[section.title] = set(gen._keys(section.parse, table))
    assert set(SCENE_KEYS) <= set(found)
    missing = {title: sorted(set(keys) - found[title]) for title, keys in SCENE_KEYS.items()}
    assert not any(missing.values()), missing


# ----------------------------------------------------------------------------
# JSON fields of --json
# ----------------------------------------------------------------------------

SIMULATE_JSON = ("scene", "elements", "integrator", "dt", "steps", "rejected_steps", "wall_time_s",
                 "compile_time_s", "effects", "warnings", "validity", "snapshots")
SNAPSHOT_JSON = ("t", "positions", "energy", "momentum", "gripper_force", "contacts")
ENERGY_JSON = ("kinetic", "strain", "gravity", "work", "dissipated")
MOMENTUM_JSON = ("linear", "angular")
VALIDITY_JSON = ("max_strain", "max_step_turn")
STATIC_JSON = ("scene", "elements", "positions", "iterations", "load_steps", "residual_N")
REPLAY_JSON = ("success", "contact", "min_clearance_m", "steps", "t_end_s", "reason", "episode_return",
               "eye_radial_distance_m", "wall_time_s")
CLEARANCE_JSON = ("eye", "arm")
EVALUATE_JSON = ("agent", "scene", "episodes", "success_rate", "contact_rate", "mean_min_clearance_m",
                 "wall_time_s", "per_episode")
EVALUATE_EPISODE_JSON = ("seed", "success", "contact", "min_clearance_m", "steps", "reason")
PLAN_JSON = ("scene", "start", "robust", "schedule", "success", "contact", "min_clearance_m", "score",
             "evaluations", "history", "search_draws", "search_success_rate", "success_rate",
             "check_draws", "baseline", "settings", "toml", "wall_time_s", "partial")
PLAN_PHASE_JSON = ("velocity", "duration")
PLAN_BASELINE_JSON = ("name", "success", "contact", "min_clearance_m", "success_rate", "check_draws")
PLAN_SETTINGS_JSON = ("population", "elites", "iterations", "seed", "sigma_v", "sigma_steps",
                      "max_phase_steps", "velocity_decimals", "good_clearance")


def _json_of(capsys, argv, codes=(0,)) -> dict:
    assert main(argv) in codes
    return json.loads(capsys.readouterr().out)


def _has(obj: dict, fields: tuple, what: str):
    assert isinstance(obj, dict), what
    missing = sorted(set(fields) - set(obj))
    assert not missing, f"{what} lost {missing}"


def test_simulate_json_fields(capsys):
    result = _json_of(capsys, ["simulate", "paper_drop", "--set", "run.t_end=0.01",
                               "--set", "run.report_times=[0.0]", "--json"])
    _has(result, SIMULATE_JSON, "simulate --json")
    _has(result["validity"], VALIDITY_JSON, "simulate --json: validity")
    snapshot = result["snapshots"][0]
    _has(snapshot, SNAPSHOT_JSON, "simulate --json: a snapshot")
    _has(snapshot["energy"], ENERGY_JSON, "simulate --json: a snapshot's energy")
    _has(snapshot["momentum"], MOMENTUM_JSON, "simulate --json: a snapshot's momentum")


def test_static_json_fields(capsys):
    _has(_json_of(capsys, ["static", "cantilever", "--json"]), STATIC_JSON, "static --json")


def test_replay_json_fields(capsys):
    # two control steps: not hooked, exit status 1 (0 is a success)
    result = _json_of(capsys, ["replay", "paper_piecing", "--agent", "table3", "--json",
                               "--set", "env.max_episode_time=0.02"], codes=(1,))
    _has(result, REPLAY_JSON, "replay --json")
    _has(result["min_clearance_m"], CLEARANCE_JSON, "replay --json: min_clearance_m")


def test_evaluate_json_fields(capsys):
    result = _json_of(capsys, ["evaluate", "--agent", "table3", "--episodes", "1", "--scene",
                               "paper_piecing", "--json"])
    _has(result, EVALUATE_JSON, "evaluate --json")
    _has(result["per_episode"][0], EVALUATE_EPISODE_JSON, "evaluate --json: an episode")


def test_plan_json_fields(capsys):
    result = _json_of(capsys, ["plan", "paper_piecing", "--iterations", "0", "--check-draws", "0",
                               "--json"])
    _has(result, PLAN_JSON, "plan --json")
    _has(result["schedule"][0], PLAN_PHASE_JSON, "plan --json: a phase")
    _has(result["min_clearance_m"], CLEARANCE_JSON, "plan --json: min_clearance_m")
    _has(result["baseline"], PLAN_BASELINE_JSON, "plan --json: baseline")
    _has(result["settings"], PLAN_SETTINGS_JSON, "plan --json: settings")


# ----------------------------------------------------------------------------
# import paths
# ----------------------------------------------------------------------------

#: module -> the names imported from it in the README, the docs and the tests (a module with
#: no names: ``import module`` itself). ``agents.X`` are the names of ``yarn_env.training.X``
#: kept from before the move; ``yarn_env.piecing.hook`` and ``.env_settings`` re-export the
#: bodies' and the specs' modules.
PUBLIC_NAMES = {
    "agents": ("SCHEDULES", "ScheduleAgent", "get_agent"),
    "agents.bc": ("retarget", "targets"),
    "agents.checkpoints": ("checkpoints", "resume_point"),
    "agents.curve": ("curve_figure", "main", "marks_for", "parse_baseline", "run_wall"),
    "agents.demos": ("DEMO_KEYS", "collect_demos", "main"),
    "agents.episodes": ("evaluate", "load_agent", "make_env"),
    "agents.evaluate": ("evaluate", "load_agent", "main", "make_env"),
    "agents.export": ("export_run", "main", "policy_arrays"),
    "agents.hyperparams": ("default_file", "load_hyperparams", "parse_kwargs_text"),
    "agents.parallel": ("AgentSpec", "evaluate_parallel"),
    "agents.planner": ("PlannerAgent", "PlannerSettings"),
    "agents.residual": ("ResidualWrapper", "check_residual", "find_residual", "scene_action"),
    "agents.runs": ("load_trained",),
    "agents.schedule_demos": ("main",),
    "agents.schedule_env": ("episode_score", "schedule_vec_env"),
    "agents.schedules": ("SCHEDULES", "ScheduleAgent", "get_agent"),
    "agents.sil": (),
    "agents.train": ("ENV_ID", "load_trained", "main", "train"),
    "agents.vec": ("PiecingVecEnv", "ResidualVecEnv", "piecing_vec_env"),
    "yarn_env": ("__version__",),
    "yarn_env.bench": ("BenchRun", "RESUME_FILE", "accuracy_jobs", "bench_accuracy", "bench_effects",
                       "bench_speed", "variant"),
    "yarn_env.bench.accuracy": (),
    "yarn_env.bench.core": ("PARTIAL_COLUMN", "Report", "output_ids", "write_csv"),
    "yarn_env.bench.effects": ("CONTINUUM_NU03", "EFFECT_VARIANTS", "bench_effects"),
    "yarn_env.bodies": (),
    "yarn_env.bodies.geometry": ("Geometry", "pack"),
    "yarn_env.bodies.hook_spec": ("HookSpec",),
    "yarn_env.bodies.load": ("scene_geometry",),
    "yarn_env.bodies.spec": ("BodySpec", "parse_bodies"),
    "yarn_env.bundled": ("bundled_scene", "bundled_scenes", "resolve_scene", "scenes_dir"),
    "yarn_env.cli": ("build_parser", "main"),
    "yarn_env.compile_clock": ("CompileClock",),
    "yarn_env.envs_registration": ("DEFAULT_SCENE_NAME", "ENV_ID", "default_max_episode_steps",
                                   "episode_steps", "register_envs"),
    "yarn_env.errors": ("BlowUpError", "ConvergenceError", "MissingDependencyError", "SceneError",
                        "SimulationError", "UsageError", "ValidityError", "YarnEnvError"),
    "yarn_env.extras": ("require",),
    "yarn_env.interrupt": ("Interrupted",),
    "yarn_env.kernel_cache": (),
    "yarn_env.linalg.banded": ("BandMatrix", "half_bandwidth"),
    "yarn_env.linalg.block_lu": ("FIXED_BLOCK", "FIXED_LAYOUT", "Factors", "block_lu_factor",
                                 "block_lu_solve", "factor", "node_blocks", "solve"),
    "yarn_env.parallel": ("RAY_CONNECT_TIMEOUT", "check_reachable", "check_workers", "parallel_map",
                          "set_connect_timeout"),
    "yarn_env.physics": (),
    "yarn_env.physics.budget": (),
    "yarn_env.physics.cable": (),
    "yarn_env.physics.effects": ("EFFECTS",),
    "yarn_env.physics.element": ("QuadratureSet", "disk_rule", "gauss_lobatto_01", "gravity_shape_integral",
                                 "mass_matrix_8", "shape_derivatives", "shape_functions"),
    "yarn_env.physics.model": ("Model", "State", "build_model", "section_frame"),
    "yarn_env.physics.terms.base": ("ForceTerm",),
    "yarn_env.physics.terms.contact": ("contact_term",),
    "yarn_env.physics.terms.drag": ("DragTerm", "build_drag"),
    "yarn_env.physics.terms.rod": ("RodBendingDampingTerm", "RodFrameTerm"),
    "yarn_env.piecing": (),
    "yarn_env.piecing.abort_gate": ("AbortGate", "GATE_FILE", "load_gate"),
    "yarn_env.piecing.advance_pool": ("AdvancePool", "check_threads", "default_threads"),
    "yarn_env.piecing.contact": ("ContactChecker", "ContactInputError", "ContactReport", "crosses_eye",
                                 "eye_crossing"),
    "yarn_env.piecing.env": ("DEFAULT_SCENE", "EnvSettings", "YarnPiecingEnv", "load_hook"),
    "yarn_env.piecing.env_settings": ("EnvSettings", "TaskSettings"),
    "yarn_env.piecing.eye": ("eye_crossing",),
    "yarn_env.piecing.frames": ("substep_frames",),
    "yarn_env.piecing.hook": ("HookSpec", "HookSpecError", "MESH_TOLERANCE", "build_hook"),
    "yarn_env.piecing.randomize": ("ALLOWED_SECTIONS", "draw_scene", "nominal_scene", "parse_ranges"),
    "yarn_env.piecing.render": ("Renderer", "gif_timing", "rollout_frames", "speed_label", "write_gif"),
    "yarn_env.piecing.replay": ("make_agent", "replay", "shipped_rollout"),
    "yarn_env.piecing.residual_base": ("ResidualBase",),
    "yarn_env.piecing.schedule_action": ("ScheduleAction",),
    "yarn_env.piecing.schedules": ("SCHEDULES", "ScheduleAgent", "get_agent"),
    "yarn_env.piecing.task": ("CentrelineSampler", "PiecingTask", "RewardWeights", "TERM_NAMES",
                              "nearest_surface_point", "point_polyline_distance"),
    "yarn_env.piecing.vector_env": ("YarnPiecingVectorEnv",),
    "yarn_env.planning": ("CEMSettings", "Outcome", "PlanSettingError", "ROBUST_WEIGHT", "Scorer",
                          "SearchSpace", "cem", "phases_from_actions", "plan_schedule", "robust_score",
                          "schedule_toml", "start_phases"),
    "yarn_env.plots": ("motion_kind", "plot_scene", "plot_viscosity_comparison"),
    "yarn_env.policy": ("CONFIG_FILE", "NumpyPolicy", "POLICY_FILE", "PolicyAgent", "load_policy",
                        "shipped_dir"),
    "yarn_env.presets": ("PRESETS",),
    "yarn_env.safe_write": ("atomic_path", "file_id", "folder_lock", "temp_path"),
    "yarn_env.scene": ("SECTIONS", "SolverSpec", "YarnSpec", "apply_overrides", "load_scene",
                       "parse_override", "parse_scene"),
    "yarn_env.simulate": ("drive_to", "run_commands", "simulate"),
    "yarn_env.solvers": ("GeneralizedAlpha", "RK45", "check_finite", "make_integrator"),
    "yarn_env.solvers.base": ("MAX_SPEED", "StepRecord"),
    "yarn_env.solvers.ga_advance": ("ga_advance",),
    "yarn_env.solvers.generalized_alpha": ("GeneralizedAlpha",),
    "yarn_env.solvers.rk45": ("explicit_step_estimate",),
    "yarn_env.solvers.static": ("solve_static",),
    "yarn_env.task_spec": ("EnvSettings", "Range", "RewardWeights", "TaskSettings"),
    "yarn_env.training": (),
    "yarn_env.training.config": ("MODES", "TrainConfig"),
    "yarn_env.training.episodes": (),
    "yarn_env.training.modes": ("mode_of",),
    "yarn_env.training.runs": (),
    "yarn_env.training.sil": ("SelfImitation",),
    "yarn_env.training.train": ("run", "train"),
    "yarn_env.validity": ("STRAIN_LIMIT", "STRAIN_WARN", "TURN_WARN"),
    "yarn_env.warmup": ("main",),
}
#: third-party packages of the extras: a module that needs a missing one is skipped, not failed
OPTIONAL = {"stable_baselines3", "torch", "ray", "tensorboard", "moviepy", "imageio", "trimesh", "fcl",
            "matplotlib", "rl_zoo3", "pyinstrument"}


@pytest.mark.parametrize("module", sorted(PUBLIC_NAMES))
def test_every_import_path_still_resolves(module):
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.split(".")[0] in OPTIONAL:
            pytest.skip(f"{module} needs {exc.name} (an extra)")
        raise
    missing = [name for name in PUBLIC_NAMES[module] if not hasattr(mod, name)]
    assert not missing, f"{module} lost {missing}"
