"""Test doubles for the agents' tests: a wrapper that records the actions reaching an
environment, and a policy that always answers zero."""
from __future__ import annotations

import gymnasium as gym
import numpy as np


class Recorder(gym.Wrapper):
    """Records the actions that reach the environment (``actions``: a list of ``(3,)``
    float64 arrays, one per ``step``)."""

    def __init__(self, env):
        super().__init__(env)
        self.actions = []

    def step(self, action):
        self.actions.append(np.array(action, dtype=np.float64))
        return self.env.step(action)


class ZeroPolicy:
    """stable-baselines3's ``predict`` returning the zero action ``(3,)`` float32."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros(3, np.float32), state
