"""Fidelity presets: ``solver.preset = "fast" | "balanced" | "accurate"``.

A preset is a fidelity choice: it sets ``model.elements``, ``solver.dt`` and
``solver.rho_inf`` (replacing the scene's values), e.g.
``yarn-env simulate scenes/paper_piecing.toml --set 'solver.preset="balanced"'``.
To choose those values one by one, set them without a preset.
"""
from __future__ import annotations

import copy
from typing import Any, Mapping

from ..errors import SceneError

#: chosen from the measured work-precision frontier of the beam element (``yarn-env bench
#: accuracy``, docs/bench/): there the mesh sets the error, so each preset takes the largest
#: step that does not add to it (Case 1 / Case 2 error against the converged reference:
#: fast 0.061 m / 0.18 m, balanced 7.0e-3 m / 0.075 m, accurate 6.2e-4 m / 0.031 m). With the
#: default cable element Case 1 is 6.2e-4 / 3.3e-4 / 1.6e-4 m off (``yarn-env bench speed``).
PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "fast": {"model": {"elements": 8}, "solver": {"dt": 4e-3, "rho_inf": 0.5}},
    "balanced": {"model": {"elements": 16}, "solver": {"dt": 2e-3, "rho_inf": 0.5}},
    "accurate": {"model": {"elements": 32}, "solver": {"dt": 1e-3, "rho_inf": 0.5}},
}


def apply_preset(data: Mapping[str, Any]) -> Mapping[str, Any]:
    """Return ``data`` with the preset's values in place of the scene's."""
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
            table[key] = value
    return out
