"""Shared fixtures: small scenes built from dicts."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from yarn_env.physics.model import build_model
from yarn_env.scene import parse_scene

#: Table 1 polyester bundle (Li et al. 2019)
POLYESTER = {"length": 0.32, "diameter": 0.00092, "linear_density": 6.142e-4, "E_L": 1.03e8}


def make_scene(**sections):
    """A scene dict with the Table 1 yarn, updated section by section."""
    data = {"yarn": dict(POLYESTER), "model": {"elements": 4, "element": "beam"},
            "ends": {"start": "free", "end": "free"}}
    for key, value in sections.items():
        if isinstance(value, dict) and key in data:
            data[key] = {**data[key], **copy.deepcopy(value)}
        else:
            data[key] = copy.deepcopy(value)
    return parse_scene(data)


@pytest.fixture
def scene_factory():
    return make_scene


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def model_of(**sections):
    return build_model(make_scene(**sections))
