"""Seeded episodes of any agent (anything with ``predict``) in the piecing environment.

The pieces every evaluation shares: the environment of an agent (:func:`make_env`), the
agent of a name (:func:`load_agent`), one episode (:func:`run_episode`), the seed checks
and the summary (:class:`EvalResult`). :mod:`yarn_env.training.evaluate` (the command, serial) and
:mod:`yarn_env.training.parallel` (Ray workers) both play their episodes with these.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class EvalResult:
    """Summary of an evaluation.

    Attributes
    ----------
    episodes : int
    success_rate, contact_rate : float in [0, 1]
        The episodes that hooked the yarn; that ended on a touch of the hook (any part under
        ``[task] success = "threaded"``, the support arm under ``"rested"``).
    mean_min_clearance_m : float [m], the least clearance to any hook part, averaged
    wall_time_s : float
    per_episode : list of dict (seed, success, contact part, min clearance, steps)
    """

    agent: str
    scene: str
    episodes: int
    success_rate: float
    contact_rate: float
    mean_min_clearance_m: float
    wall_time_s: float
    per_episode: list = field(default_factory=list)
    #: the episodes in which the yarn touched the hook's support arm [0, 1] (the paper's rule
    #: forbids it whatever else happens)
    arm_contact_rate: float = 0.0


def make_env(scene: str | None = None, *, agent=None, residual: str | None = None,
             residual_scale: float | None = None, more_overrides=(), **kwargs):
    """The piecing environment (``gymnasium.make`` with ``kwargs``).

    Parameters
    ----------
    scene : str, optional
        Scene file; default the training scene of ``agent`` if it has one,
        else the bundled piecing scene.
    agent : str or Path, optional
        A training folder: its ``config.json`` supplies the environment
        options (explicit ``kwargs`` win) and the residual wrapper. Schedule
        names, ``"planner"`` and folders without ``config.json`` change nothing.
    residual, residual_scale : optional
        Wrap the environment in :class:`~yarn_env.training.residual.ResidualWrapper` on
        this schedule (scale default 0.3). A training folder's translated residual
        (``config.json["residual"]["translate"]``) is moved to each drawn scene as in training;
        its go / no-go gate (``config.json["gate"]``, ``gate.npz``) stops the gripper where it
        says no go.
    more_overrides : sequence of str
        ``section.key=value`` scene overrides applied after the agent's and ``kwargs``' own
        (``yarn-env evaluate --set``).
    """
    import gymnasium as gym

    import yarn_env  # noqa: F401  (registers the environment)
    from yarn_env.policies.residual_base import ResidualBase

    from .residual import DEFAULT_SCALE, ResidualWrapper
    from .runs import config_scene, read_config
    from yarn_env.policies.abort_gate import load_gate
    cfg = read_config(agent_folder(agent)) if agent is not None else None
    translate = gate = None
    if cfg is not None:
        kwargs = {**(cfg.get("env_kwargs") or {}), **kwargs}
        if scene is None:
            scene = config_scene(cfg)
        if residual is None and cfg.get("residual"):
            residual = cfg["residual"]["schedule"]
            residual_scale = cfg["residual"]["scale"] if residual_scale is None else residual_scale
            translate = ResidualBase.from_config(cfg["residual"]).translate
            gate = load_gate(agent_folder(agent), cfg)
    if "overrides" in kwargs or more_overrides:
        kwargs["overrides"] = tuple(kwargs.get("overrides") or ()) + tuple(more_overrides)
    env = gym.make("yarn_env/YarnPiecing-v0", scene=scene, **kwargs)
    if residual is not None:
        env = ResidualWrapper(env, residual, DEFAULT_SCALE if residual_scale is None else residual_scale,
                              translate, gate)
    return env


def agent_folder(name):
    """The folder an agent name stands for: ``trained`` is the policy shipped with the
    package (:func:`yarn_env.policies.policy.shipped_dir`); other names are themselves."""
    if str(name) == "trained":
        from yarn_env.policies.policy import shipped_dir
        return shipped_dir()
    return name


def load_agent(name: str, scene: str | None = None, env=None, batch: int = 1):
    """``table3`` / ``table3_late`` (schedules), ``planner`` / ``planner_gradient``, ``trained`` (the shipped
    policy), a training folder or an exported one (``policy.npz``, :mod:`agents.export`).
    The planner plays ``batch`` candidate schedules at once (:class:`yarn_env.training.planner.PlannerAgent`).

    For a training folder and a given ``env``, checks that ``env`` is the one
    the policy was trained in (observation shape, residual wrapper): build it
    with ``make_env(scene, agent=folder)``. Raises ``ValueError`` otherwise.
    """
    from yarn_env.policies.schedules import SCHEDULES, get_agent
    if name in SCHEDULES:
        base = env.unwrapped if env is not None else None
        dt = base.control_dt if base is not None else 0.01
        vmax = base.v_max if base is not None else 5.0
        return get_agent(name, dt, vmax)
    from .planner import PLANNERS
    if name in PLANNERS:
        from .planner import PlannerAgent
        return PlannerAgent(batch=batch, method=PLANNERS[name])
    if name == "trained" or (Path(name) / "policy.npz").is_file():
        from yarn_env.policies.policy import load_policy
        agent = load_policy(name)  # a YarnEnvError where none is shipped
        if env is not None:
            check_env_matches(agent, env, agent_folder(name))
        return _deciding(agent, env)
    path = Path(name)
    if path.is_dir() and any((path / f).is_file() for f in ("model.zip", "best_model.zip")):
        from .runs import load_trained
        agent = load_trained(path)
        if env is not None:
            check_env_matches(agent, env, path)
        return _deciding(agent, env)
    raise ValueError(f"--agent {name!r}: expected table3, table3_late, planner, "
                     "trained, or a folder written by yarn-env train (with model.zip, or "
                     "best_model.zip: DIR/best) or agents.export (policy.npz)")


def _deciding(agent, env):
    """A schedule policy (``config["schedule"]``) as a per-step agent
    (:class:`yarn_env.policies.policy.PolicyAgent`: its first action decides the schedule);
    other agents as they are."""
    if not (getattr(agent, "config", None) or {}).get("schedule"):
        return agent
    from yarn_env.policies.policy import PolicyAgent
    base = env.unwrapped if env is not None else None
    return PolicyAgent(agent, base.control_dt if base is not None else 0.01,
                       base.v_max if base is not None else 5.0)


def check_env_matches(agent, env, folder) -> None:
    """``ValueError`` unless ``env`` has the observation shape and the residual
    wrapper that the trained ``agent`` of ``folder`` expects."""
    from yarn_env.policies.residual_base import ResidualBase

    from .residual import find_residual
    cfg = getattr(agent, "config", None) or {}
    want = cfg.get("residual")
    have = find_residual(env)
    fix = f"build it with yarn_env.training.episodes.make_env(scene, agent={str(folder)!r})"
    if want and have is None:
        raise ValueError(f"{folder}: trained as a residual on schedule {want['schedule']!r} "
                         f"(scale {want['scale']:g}) but the environment has no ResidualWrapper; {fix}")
    if want and have.config != ResidualBase.from_config(want).to_config():
        raise ValueError(f"{folder}: trained as a residual {want} but the environment's wrapper is "
                         f"{have.config}; {fix}")
    if not want and have is not None:
        raise ValueError(f"{folder}: a plain policy (no residual) but the environment is wrapped in "
                         f"a residual on {have.schedule!r}; {fix}")
    expected = ((agent.obs_dim,) if hasattr(agent, "obs_dim")
                else getattr(getattr(agent.model, "observation_space", None), "shape", None))
    got = env.observation_space.shape
    if expected is not None and tuple(expected) != tuple(got):
        opts = cfg.get("env_kwargs") or {}
        raise ValueError(f"{folder}: the policy observes {tuple(expected)} values but the environment "
                         f"gives {tuple(got)} (trained with env options {opts or 'the defaults'}); {fix}")


#: the largest seed accepted (gymnasium wants seeds >= 0; numpy's legacy seeding, used
#: by stable-baselines3, < 2**32 with room for the offsets of the evaluation environments)
SEED_MAX = 2**31 - 1


def check_seed(seed, name: str = "seed") -> int:
    """``seed`` as an int in ``[0, SEED_MAX]``, else ``ValueError`` naming it."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= SEED_MAX:
        raise ValueError(f"{name} = {seed!r}: expected an integer in [0, {SEED_MAX}]")
    return int(seed)


def check_seeds(seed, episodes: int) -> None:
    """``ValueError`` unless every seed ``seed .. seed + episodes - 1`` is in ``[0, SEED_MAX]``."""
    check_seed(seed)
    check_seed(seed + max(int(episodes), 1) - 1, "seed + episodes - 1")


def run_episode(agent, env, seed: int, record: bool = False) -> tuple[dict, dict | None]:
    """One episode of ``agent`` in ``env`` from ``env.reset(seed=seed)``.

    A planner (an agent with ``plan``) plans for the drawn scene first.

    Returns
    -------
    row : dict
        ``seed``, ``success``, ``contact`` (the touched part or None),
        ``min_clearance_m`` [m], ``steps``, ``reason``.
    trajectory : dict or None
        With ``record``: ``observations`` (steps, obs_dim) float32, the
        observation each action was chosen from, and ``actions`` (steps, 3)
        float32 in [-1, 1] (the normalized gripper velocity sent).
    """
    obs, info = env.reset(seed=seed)
    if hasattr(agent, "reset"):
        agent.reset()
    if hasattr(agent, "plan"):
        agent.plan(env)
    done, steps = False, 0
    observations, actions = [], []
    while not done:
        action, _ = agent.predict(obs, deterministic=True)
        if record:
            observations.append(np.array(obs, dtype=np.float32))
            actions.append(np.array(action, dtype=np.float32))
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        done = terminated or truncated
    clear = info.get("min_clearance") or {}
    row = {"seed": seed, "success": bool(info.get("is_success")),
           "contact": (info.get("contact") or {}).get("part"),
           "min_clearance_m": float(min(clear.values())) if clear else float("nan"),
           "steps": steps, "reason": info.get("reason")}
    traj = None
    if record:
        traj = {"observations": np.array(observations, dtype=np.float32),
                "actions": np.array(actions, dtype=np.float32)}
    return row, traj


def summarize(rows: list, name: str, scene: str, wall: float) -> EvalResult:
    """The :class:`EvalResult` of per-episode ``rows`` (from :func:`run_episode`)."""
    n = max(len(rows), 1)
    return EvalResult(
        agent=name, scene=scene, episodes=len(rows),
        success_rate=sum(r["success"] for r in rows) / n,
        contact_rate=sum(r["contact"] is not None for r in rows) / n,
        arm_contact_rate=sum(r["contact"] == "arm" for r in rows) / n,
        mean_min_clearance_m=float(np.nanmean([r["min_clearance_m"] for r in rows])) if rows else float("nan"),
        wall_time_s=wall, per_episode=rows)


def scene_name(env) -> str:
    """The name of ``env``'s scene ("" if it has none)."""
    base = env.unwrapped
    return str(base.scene.name) if getattr(base, "scene", None) is not None else ""


def evaluate(agent, env, episodes: int, seed: int = 0, progress: bool = True,
             name: str = "agent") -> EvalResult:
    """Run ``episodes`` seeded episodes (seeds ``seed .. seed + episodes - 1``, in
    ``[0, SEED_MAX]``)."""
    from tqdm import tqdm
    check_seeds(seed, episodes)
    start = time.perf_counter()
    rows = [run_episode(agent, env, seed + i)[0]
            for i in tqdm(range(episodes), desc=f"evaluate {name}", disable=not progress, leave=False)]
    return summarize(rows, name, scene_name(env), time.perf_counter() - start)
