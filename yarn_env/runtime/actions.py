"""The environments' action rule: a gripper velocity as three numbers in ``[-1, 1]``."""
from __future__ import annotations

import numpy as np

__all__ = ["clip_velocity_action"]


def clip_velocity_action(action) -> np.ndarray:
    """``action`` (the gripper velocity / v_max) as a float64 array ``(3,)`` clipped to
    ``[-1, 1]``; a malformed one (complex, object, not 3 numbers, NaN) is a ValueError
    that names it and what is allowed."""
    raw = np.asarray(action)
    if raw.dtype.kind == "c" or raw.dtype == object:
        raise ValueError(f"action {raw.tolist()!r} of dtype {raw.dtype}: expected 3 real numbers "
                         "in [-1, 1] (the gripper velocity / v_max)")
    a = np.asarray(raw, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"action of shape {a.shape}: expected (3,), the gripper velocity / v_max")
    x, y, z = a.tolist()
    if x != x or y != y or z != z:
        raise ValueError(f"action {a.tolist()} contains NaN: expected numbers in [-1, 1] "
                         "(the gripper velocity / v_max)")
    return np.array((min(max(x, -1.0), 1.0), min(max(y, -1.0), 1.0), min(max(z, -1.0), 1.0)))
