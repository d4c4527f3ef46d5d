"""A go / no-go gate for a residual policy: hook, or stand still before the yarn nears the hook.

A step-level residual policy (``agents/residual.py``) that hooks many scenes also touches
the hook in many of the others, and a touch ends the episode as a failure. Where the
gripper stops early enough (zero velocity from a control step before the yarn swings
towards the hook), the yarn hangs clear of it: a clean miss. :class:`AbortGate` decides,
at one control step of the episode, whether the policy goes on or the gripper stops for
the rest of it:

* it records the observations ``o_k`` at its ``steps`` ``(k_1 < ... < k_m)`` (each the
  observation the step's action is chosen from);
* at ``k_m`` it evaluates a small MLP classifier on ``z = (concat(o_k1, ..., o_km) -
  mean) / std``: ``p = sigmoid(f(z))``, the probability that the policy hooks this scene;
* ``p > threshold``: go on (the policy's actions are sent as they are); else every action
  from ``k_m`` on is zero (the gripper stands still).

:class:`GateWatch` is one episode of it, the one rule that ``agents.residual.ResidualWrapper``
(a training folder's evaluation) and :class:`~yarn_env.policies.policy.PolicyAgent` (an exported
policy) both apply. ``agents/sil.py`` fits it to the policy's own outcomes.

A folder holds it as ``gate.npz`` (:data:`GATE_FILE`; the arrays of :meth:`AbortGate.arrays`)
beside ``config.json``, whose ``"gate"`` entry names the file with the fit's record.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import YarnEnvError

__all__ = ["GATE_FILE", "AbortGate", "GateWatch", "load_gate", "steps_ok"]

#: the gate's arrays in a policy or training folder
GATE_FILE = "gate.npz"


def steps_ok(steps) -> bool:
    """The rule for a gate's ``steps``: a non-empty increasing sequence of integers >= 0."""
    s = tuple(steps)
    return (bool(s) and all(isinstance(k, (int, np.integer)) and not isinstance(k, bool) for k in s)
            and s[0] >= 0 and all(b > a for a, b in zip(s, s[1:])))


@dataclass(frozen=True, eq=False)
class AbortGate:
    """The gate (module docstring).

    Attributes
    ----------
    steps : tuple of int
        The control steps whose observations are the features, increasing; the decision is
        taken at the last.
    threshold : float in [0, 1)
        Go on where the hooking probability exceeds it.
    mean, std : (F,) float64
        The features' normalization, ``F = len(steps) * obs_dim``.
    layers : tuple of ((out, in), (out,)) float64 pairs
        The classifier: ``tanh`` after every layer but the last, whose one output is the logit.
    """

    steps: tuple
    threshold: float
    mean: np.ndarray
    std: np.ndarray
    layers: tuple

    def __post_init__(self):
        if not steps_ok(self.steps):
            raise YarnEnvError(f"gate steps {list(self.steps)}: expected increasing control steps >= 0")
        steps = tuple(int(k) for k in self.steps)
        if not 0.0 <= float(self.threshold) < 1.0:
            raise YarnEnvError(f"gate threshold {self.threshold}: expected a probability in [0, 1)")
        if not self.layers or np.shape(self.layers[-1][0])[0] != 1:
            raise YarnEnvError("gate layers: expected dense layers ending in one output (the logit)")
        width = np.shape(self.layers[0][0])[1]
        if np.shape(self.mean) != (width,) or np.shape(self.std) != (width,) or width % len(steps):
            raise YarnEnvError(f"gate normalization of shape {np.shape(self.mean)}: expected ({width},), "
                               f"a multiple of its {len(steps)} steps")
        object.__setattr__(self, "steps", steps)

    @property
    def obs_dim(self) -> int:
        """The observation width the gate was fitted on."""
        return self.mean.shape[0] // len(self.steps)

    def probability(self, observations) -> float:
        """The hooking probability of an episode whose observations at :attr:`steps` are
        ``observations`` ``(len(steps), obs_dim)``."""
        return float(self.probabilities(np.asarray(observations, dtype=np.float64).reshape(1, -1))[0])

    def probabilities(self, features: np.ndarray) -> np.ndarray:
        """:meth:`probability` of a batch of flattened features ``(n, F)``: ``(n,)``."""
        x = (np.asarray(features, dtype=np.float64) - self.mean) / self.std
        for i, (w, b) in enumerate(self.layers):
            x = x @ np.asarray(w).T + b
            if i < len(self.layers) - 1:
                x = np.tanh(x)
        return 1.0 / (1.0 + np.exp(-x[:, 0]))

    def arrays(self) -> dict:
        """The contents of ``gate.npz``: ``steps``, ``threshold``, ``mean``, ``std``,
        ``n_layers``, ``W<i>`` and ``b<i>``."""
        out = {"steps": np.array(self.steps), "threshold": np.array(float(self.threshold)),
               "mean": np.asarray(self.mean, dtype=np.float64), "std": np.asarray(self.std, dtype=np.float64),
               "n_layers": np.array(len(self.layers))}
        for i, (w, b) in enumerate(self.layers):
            out[f"W{i}"], out[f"b{i}"] = np.asarray(w, dtype=np.float64), np.asarray(b, dtype=np.float64)
        return out

    @classmethod
    def from_arrays(cls, arrays) -> "AbortGate":
        """The inverse of :meth:`arrays`."""
        n = int(arrays["n_layers"])
        return cls(tuple(int(k) for k in arrays["steps"]), float(arrays["threshold"]),
                   np.asarray(arrays["mean"], dtype=np.float64), np.asarray(arrays["std"], dtype=np.float64),
                   tuple((np.asarray(arrays[f"W{i}"], dtype=np.float64),
                          np.asarray(arrays[f"b{i}"], dtype=np.float64)) for i in range(n)))

    def save(self, folder) -> Path:
        """Write ``folder/gate.npz``; returns its path."""
        path = Path(folder) / GATE_FILE
        np.savez_compressed(path, **self.arrays())
        return path

    def watch(self) -> "GateWatch":
        """A new episode of the gate."""
        return GateWatch(self)


class GateWatch:
    """One episode of an :class:`AbortGate`. Attributes: ``stopped`` (bool: the gripper
    stands still from the decision on), ``probability`` (None before the decision)."""

    def __init__(self, gate: AbortGate):
        self.gate = gate
        self.seen: list[np.ndarray] = []
        self.stopped = False
        self.probability: float | None = None

    def apply(self, k: int, observation, env_action: np.ndarray) -> np.ndarray:
        """The action to send at control step ``k`` whose observation is ``observation``:
        ``env_action`` ``(3,)`` while going on, zeros once stopped (module docstring)."""
        gate = self.gate
        if k in gate.steps and not self.stopped and self.probability is None:
            self.seen.append(np.array(observation, dtype=np.float64).reshape(-1))
            if k == gate.steps[-1]:
                if len(self.seen) == len(gate.steps):
                    self.probability = gate.probability(np.stack(self.seen))
                    self.stopped = self.probability <= gate.threshold
        if self.stopped:
            return np.zeros_like(np.asarray(env_action, dtype=np.float64))
        return env_action


def load_gate(folder, config: dict | None) -> AbortGate | None:
    """The gate of a policy or training ``folder`` whose ``config.json`` is ``config``: None
    where the config names none; :class:`~yarn_env.errors.YarnEnvError` where it names one
    that is missing or unreadable."""
    entry = (config or {}).get("gate")
    if not entry:
        return None
    path = Path(folder) / str(entry.get("file", GATE_FILE))
    try:
        with np.load(path, allow_pickle=False) as data:
            return AbortGate.from_arrays({k: data[k] for k in data.files})
    except (OSError, KeyError, ValueError) as exc:
        raise YarnEnvError(f"{path}: the gate that config.json names is not readable ({exc})") from None
