"""Fidelity presets: ``solver.preset = "fast" | "balanced" | "accurate"``.

A preset fills in discretization and solver values that the scene does not
set itself; values written in the scene (or given with ``--set``) win.
"""
from __future__ import annotations

import copy
from typing import Any, Mapping

from .errors import SceneError

PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "fast": {"model": {"elements": 4}, "solver": {"dt": 5e-3, "rho_inf": 0.6}},
    "balanced": {"model": {"elements": 8}, "solver": {"dt": 2e-3, "rho_inf": 0.7}},
    "accurate": {"model": {"elements": 16}, "solver": {"dt": 5e-4, "rho_inf": 0.9}},
}


def apply_preset(data: Mapping[str, Any]) -> Mapping[str, Any]:
    """Return ``data`` with the preset's values filled in where the scene is silent."""
    solver = data.get("solver", {})
    if not isinstance(solver, Mapping) or "preset" not in solver:
        return data
    name = solver["preset"]
    if name not in PRESETS:
        raise SceneError("solver.preset", name, "one of " + ", ".join(repr(p) for p in PRESETS))
    out = copy.deepcopy(dict(data))
    for section, values in PRESETS[name].items():
        table = out.setdefault(section, {})
        for key, value in values.items():
            table.setdefault(key, value)
    return out
