"""A trained policy without torch: the deterministic action of a stable-baselines3 MLP
policy, in NumPy.

A policy folder holds ``policy.npz`` (written by ``python -m agents.export``) and the
training run's ``config.json``. ``policy.npz``:

==================  ==========================  ===========================================
key                 shape, dtype                meaning
==================  ==========================  ===========================================
``format``          () int                      1
``n_layers``        () int                      dense layers ``L``
``W<i>``, ``b<i>``  (out, in), (out,) float32   layer ``i``: ``y = act_i(W x + b)``
``activations``     (L,) str                    ``act_i``: identity, tanh, relu, elu,
                                                leaky_relu (slope 0.01), silu
``squash``          () bool                     tanh on the output, then rescaled from
                                                [-1, 1] to [low, high] (SAC); else clipped to
                                                [low, high] (PPO)
``action_low/high`` (action_dim,) float32       the action space's bounds
``normalize``       () bool                     the observation is normalized first
``obs_mean/var``    (obs_dim,) float64          VecNormalize's running statistics
``obs_epsilon``     () float                    ``obs = clip((obs - mean) / sqrt(var + eps),
``obs_clip``        () float                    -clip, clip)``
==================  ==========================  ===========================================

This is what SB3's ``model.predict(obs, deterministic=True)`` computes for PPO (the
action net's mean, clipped) and SAC (``tanh`` of the actor's mean, rescaled), after
``VecNormalize.normalize_obs``. A decision costs a few microseconds (``python
benchmarks/policy_decision.py``).

``trained`` names the agent shipped in this package, :func:`shipped_dir`; where none is
shipped :func:`load_policy` raises :class:`~yarn_env.errors.YarnEnvError`.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import YarnEnvError

__all__ = ["ACTIVATIONS", "POLICY_FILE", "NumpyPolicy", "PolicyAgent", "load_policy", "shipped_dir"]

POLICY_FILE = "policy.npz"
CONFIG_FILE = "config.json"

ACTIVATIONS = {
    "identity": lambda x: x,
    "tanh": np.tanh,
    "relu": lambda x: np.maximum(x, 0.0),
    "elu": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
    "leaky_relu": lambda x: np.where(x > 0, x, 0.01 * x),
    "silu": lambda x: x / (1.0 + np.exp(-x)),
}


def shipped_dir() -> Path:
    """The folder of the agent shipped with the package (``yarn_env/policies/trained``)."""
    return Path(__file__).resolve().parent / "trained"


class NumpyPolicy:
    """The deterministic action of an exported MLP policy.

    Attributes
    ----------
    layers : list of (W (out, in), b (out,), activation name)
    config : dict
        The training run's ``config.json`` (empty when the folder has none).
    obs_dim, action_dim : int
    gate : AbortGate or None
        The folder's go / no-go gate (:mod:`yarn_env.policies.abort_gate`), set by
        :func:`load_policy`; None by default.
    """

    def __init__(self, arrays, config: dict | None = None):
        n = int(arrays["n_layers"])
        acts = [str(a) for a in arrays["activations"]]
        unknown = sorted(set(acts) - set(ACTIVATIONS))
        if unknown or len(acts) != n:
            raise YarnEnvError(f"policy activations {acts}: expected {n} names from {sorted(ACTIVATIONS)}")
        self.layers = [(np.asarray(arrays[f"W{i}"], dtype=np.float64),
                        np.asarray(arrays[f"b{i}"], dtype=np.float64), acts[i]) for i in range(n)]
        self._acts = [ACTIVATIONS[a] for a in acts]
        self.squash = bool(arrays["squash"])
        self.low = np.asarray(arrays["action_low"], dtype=np.float64)
        self.high = np.asarray(arrays["action_high"], dtype=np.float64)
        self.normalize = bool(arrays["normalize"])
        if self.normalize:
            self.mean = np.asarray(arrays["obs_mean"], dtype=np.float64)
            self.scale = 1.0 / np.sqrt(np.asarray(arrays["obs_var"], dtype=np.float64)
                                       + float(arrays["obs_epsilon"]))
            self.clip = float(arrays["obs_clip"])
        self.obs_dim = self.layers[0][0].shape[1]
        self.action_dim = self.layers[-1][0].shape[0]
        self.config = dict(config or {})
        self.gate = None

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        """VecNormalize's observation normalization, ``(..., obs_dim)`` float64."""
        obs = np.asarray(obs, dtype=np.float64)
        if not self.normalize:
            return obs
        return np.clip((obs - self.mean) * self.scale, -self.clip, self.clip)

    def act_normalized(self, obs: np.ndarray) -> np.ndarray:
        """The action ``(..., action_dim)`` float32 of an already normalized observation."""
        x = np.asarray(obs, dtype=np.float64)
        if x.shape[-1] != self.obs_dim:
            raise ValueError(f"observation of shape {x.shape}: expected (..., {self.obs_dim})")
        for (w, b, _), act in zip(self.layers, self._acts):
            x = act(x @ w.T + b)
        if self.squash:
            x = self.low + 0.5 * (np.tanh(x) + 1.0) * (self.high - self.low)
        else:
            x = np.clip(x, self.low, self.high)
        return x.astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's ``predict``: ``(action, state)`` for a raw observation ``(obs_dim,)`` or a
        batch ``(n, obs_dim)``; always the deterministic action. Raises ValueError for a
        non-finite observation (its action would be NaN)."""
        obs = np.asarray(observation, dtype=np.float64)
        if not np.all(np.isfinite(obs)):
            bad = np.argwhere(~np.isfinite(obs))[:3].tolist()
            raise ValueError(f"observation with non-finite entries (at {bad}): expected finite "
                             "numbers (the environment's observation)")
        return self.act_normalized(self.normalize_obs(obs)), state

    def reset(self) -> None:
        """Nothing to reset (the policy has no memory)."""


class PolicyActions:
    """The bottom of an agent's stack: the policy's own deterministic action at every step."""

    def __init__(self, policy):
        self.policy = policy

    def reset(self) -> None:
        """A new episode (nothing to forget)."""

    def action(self, step: int, observation):
        """The action (3,) at control step ``step`` of the episode, for ``observation``."""
        return self.policy.predict(observation, deterministic=True)[0]


class ResidualActions:
    """The actions of ``inner`` as corrections to a schedule's: the base schedule is
    :meth:`~yarn_env.policies.residual_base.ResidualBase.agent` of the episode's first
    observation, and the action sent :func:`~yarn_env.policies.schedules.residual_action`
    of its action at the step and ``inner``'s (``residual.scale``)."""

    def __init__(self, inner, residual, control_dt: float, v_max: float):
        self.inner, self.residual = inner, residual
        self.control_dt, self.v_max = control_dt, v_max
        self.base = None    # this episode's base schedule (a ScheduleAgent)

    def reset(self) -> None:
        self.inner.reset()
        self.base = None

    def action(self, step: int, observation):
        from .schedules import residual_action
        correction = self.inner.action(step, observation)
        if step == 0:
            self.base = self.residual.agent(observation, self.control_dt, self.v_max)
        return residual_action(self.base.action_at(step), correction, self.residual.scale)


class GatedActions:
    """The actions of ``inner``, and the gripper stopped for the rest of the episode where
    the go / no-go ``gate`` (an :class:`~yarn_env.policies.abort_gate.AbortGate`) says no go."""

    def __init__(self, inner, gate):
        self.inner, self.gate = inner, gate
        self.watch = None   # this episode's gate

    def reset(self) -> None:
        self.inner.reset()
        self.watch = None

    def action(self, step: int, observation):
        action = self.inner.action(step, observation)
        if step == 0:
            self.watch = self.gate.watch()
        return self.watch.apply(step, observation, action)


class ScheduledActions:
    """A schedule policy's episode (:class:`~yarn_env.policies.schedule_action.ScheduleAction`
    ``decider``): the policy acts on the episode's first observation and its action decides
    the schedule that the episode plays; with ``decisions = 2`` it acts again at the end of
    phase 0, whose action decides the later phases. ``phases``: the schedule decided."""

    def __init__(self, policy, decider, control_dt: float, v_max: float):
        self.policy, self.decider = policy, decider
        self.control_dt, self.v_max = control_dt, v_max
        self.reset()

    def reset(self) -> None:
        self.phases = self._played = self._first = None
        self._second: int | None = None

    def action(self, step: int, observation):
        from .schedules import ScheduleAgent
        if step == 0:
            decided, _ = self.policy.predict(observation, deterministic=True)
            self._played = self.decider.agent(decided, observation, self.control_dt, self.v_max)
            self.phases = self._played.phases
            self._first = np.array(observation, copy=True)
            self._second = self.decider.decision_step(self.phases, self.control_dt)
        elif step == self._second:
            decided, _ = self.policy.predict(observation, deterministic=True)
            self.phases = self.decider.revise(self.phases, decided, self._first, self.control_dt,
                                              self.v_max)
            self._played = ScheduleAgent(self.phases, self.control_dt, self.v_max)
        return self._played.action_at(step)


class PolicyAgent:
    """A policy (a :class:`NumpyPolicy`, or anything with ``predict`` and ``config``) that
    commands the environment itself, as its ``config`` says, by a stack of action layers:

    * ``config["schedule"]`` (a schedule policy): :class:`ScheduledActions`;
    * else :class:`PolicyActions` (the policy's action), inside :class:`ResidualActions`
      where ``config["residual"]`` names a schedule and a scale (and, ``"translate"``, that
      the schedule is moved to the drawn scene), inside :class:`GatedActions` where the
      residual policy has a gate (``policy.gate``: :func:`load_policy` reads the folder's
      ``gate.npz``).

    Counts steps like a :class:`~yarn_env.policies.schedules.ScheduleAgent` (``reset``
    each episode, or ``episode_start``). Attributes ``phases`` (the schedule decided in
    this episode: schedule policies; None before the first step), ``base`` (the residual's
    schedule of the episode) and ``watch`` (the gate's episode) come from the layers."""

    def __init__(self, policy, control_dt: float, v_max: float):
        from .residual_base import ResidualBase
        from .schedule_action import ScheduleAction
        self.policy = policy
        self.config = dict(getattr(policy, "config", None) or {})
        res = self.config.get("residual")
        self.residual = ResidualBase.from_config(res) if res else None
        sched = self.config.get("schedule")
        self.decider = ScheduleAction.from_dict(sched) if sched else None
        self.control_dt, self.v_max = float(control_dt), float(v_max)
        self.obs_dim = getattr(policy, "obs_dim", None)
        self.gate = getattr(policy, "gate", None)
        if self.decider is not None:
            self.layers = ScheduledActions(policy, self.decider, self.control_dt, self.v_max)
        else:
            self.layers = PolicyActions(policy)
            if self.residual is not None:
                self.layers = ResidualActions(self.layers, self.residual, self.control_dt,
                                              self.v_max)
                if self.gate is not None:
                    self.layers = GatedActions(self.layers, self.gate)
        self.steps = 0

    def _layer(self, kind):
        layer = self.layers
        while layer is not None and not isinstance(layer, kind):
            layer = getattr(layer, "inner", None)
        return layer

    @property
    def phases(self):
        layer = self._layer(ScheduledActions)
        return None if layer is None else layer.phases

    @property
    def base(self):
        layer = self._layer(ResidualActions)
        return None if layer is None else layer.base

    @property
    def watch(self):
        layer = self._layer(GatedActions)
        return None if layer is None else layer.watch

    def reset(self) -> None:
        self.steps = 0
        self.layers.reset()

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        if episode_start is not None and np.any(episode_start):
            self.reset()
        action = self.layers.action(self.steps, observation)
        if self.residual is not None and self.decider is None:
            action = action.astype(np.float32)
        self.steps += 1
        return action, state


def _missing_arrays(arrays) -> list[str]:
    """The arrays of the table above that ``arrays`` lacks."""
    need = ["n_layers", "activations", "squash", "action_low", "action_high", "normalize"]
    missing = [k for k in need if k not in arrays]
    if "n_layers" in arrays:
        try:
            n = int(arrays["n_layers"])
        except (TypeError, ValueError):
            return ["an integer n_layers"]
        missing += [f"{k}{i}" for i in range(n) for k in ("W", "b") if f"{k}{i}" not in arrays]
    if bool(arrays.get("normalize", False)):
        missing += [k for k in ("obs_mean", "obs_var", "obs_epsilon", "obs_clip") if k not in arrays]
    return missing


def load_policy(folder: str | Path | None = None) -> NumpyPolicy:
    """The policy of ``folder`` (``policy.npz`` and ``config.json``); None or ``"trained"``:
    the shipped one (:func:`shipped_dir`). Raises :class:`~yarn_env.errors.YarnEnvError`
    where there is none."""
    shipped = folder is None or str(folder) == "trained"
    path = shipped_dir() if shipped else Path(folder)
    if not (path / POLICY_FILE).is_file():
        if shipped:
            raise YarnEnvError(f"no shipped trained agent in this installation ({path / POLICY_FILE} "
                               "is missing; python -m agents.export RUN_DIR --out that folder writes one)")
        raise YarnEnvError(f"{path}: no {POLICY_FILE} (python -m agents.export RUN_DIR --out {path} "
                           "writes one from a training run)")
    try:
        with np.load(path / POLICY_FILE, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        cfg_path = path / CONFIG_FILE
        config = json.loads(cfg_path.read_text()) if cfg_path.is_file() else {}
    except (OSError, ValueError) as exc:
        raise YarnEnvError(f"{path / POLICY_FILE}: not a readable policy ({exc})") from None
    if not isinstance(config, dict):
        raise YarnEnvError(f"{path / CONFIG_FILE}: a JSON {type(config).__name__}: expected an "
                           "object (the training run's settings)")
    if int(arrays.get("format", -1)) != 1:
        raise YarnEnvError(f"{path / POLICY_FILE}: format {arrays.get('format')!r}: expected 1")
    missing = _missing_arrays(arrays)
    if missing:
        raise YarnEnvError(f"{path / POLICY_FILE}: no {', '.join(missing)} (the arrays "
                           "python -m agents.export writes: yarn_env/policies/policy.py's table)")
    from .abort_gate import load_gate
    try:
        policy = NumpyPolicy(arrays, config)
    except (ValueError, IndexError, TypeError) as exc:
        raise YarnEnvError(f"{path / POLICY_FILE}: not a readable policy ({exc})") from None
    policy.gate = load_gate(path, config)
    if policy.gate is not None and policy.gate.obs_dim != policy.obs_dim:
        raise YarnEnvError(f"{path}: the gate reads observations of {policy.gate.obs_dim} values, the policy "
                           f"{policy.obs_dim}: not the same training run's")
    return policy
