"""Place the guide hook of a piecing scene on the simulated Table 3 motion.

    python scenes/place_hook.py scenes/paper_piecing.toml [--arc 0.06] [--gap-angle -100]
        [--set model.elements=32 ...]

The paper gives no hook dimensions or pose. This script derives the pose the
bundled scenes use from the scene's own physics, played as the environment
plays it (control step ``[env] control_dt``, the scene's solver):

* the eye centre is the yarn centre-line point ``--arc`` metres of arc from
  the free end at the end of the schedule, and the eye's normal is the yarn's
  tangent there;
* during the last phase the point where the yarn crosses the eye plane runs
  toward that centre; the pigtail's gap is put on the side it comes from
  (at the moment it is one eye diameter away), so the yarn slides in through
  the middle of the gap;
* the support arm lies in the eye plane at ``-gap-angle`` degrees from the
  gap (``gap_angle_deg`` is the gap's angle from the arm).

It prints the ``position``, ``normal`` and ``arm_direction`` lines of the
``[hook]`` table; nothing is written.
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np


def control_commands(scene, control_dt: float):
    """The scene's schedule as the environment plays it: at every control step of
    ``control_dt`` [s] the velocity of the phase in force, over the scene's ramp
    (``(time [s], velocity (3,) [m/s], ramp [s])`` each); and the schedule's end [s]."""
    commands, t = [], 0.0
    for phase in scene.gripper.schedule:
        for _ in range(round(phase.duration / control_dt)):
            commands.append((t, phase.velocity, scene.gripper.ramp))
            t += control_dt
    return commands, t


def table3_motion(scene):
    """Centre-line samples ``(n_t, n_s, 3)`` [m] at every accepted sub-step and their times."""
    from yarn_env.solvers import make_integrator
    from yarn_env.physics.model import build_model
    from yarn_env.piecing.env import EnvSettings
    from yarn_env.simulate import run_commands
    model = build_model(scene)
    integ = make_integrator(scene.solver)
    state = model.initial_state()
    integ.prepare(model, state)
    control_dt = EnvSettings.from_table(scene.raw.get("env")).control_dt
    commands, t_end = control_commands(scene, control_dt)
    times, lines = [0.0], [model.centreline(state.q, 16)]

    def record(s):
        times.append(s.t)
        lines.append(model.centreline(s.q, 16))

    run_commands(model, integ, state, commands, t_end, record)
    return np.array(times), np.array(lines)


def point_at_arc(line, s_target):
    """Point and unit tangent of a polyline ``(n, 3)`` at arc length ``s_target`` from its start."""
    seg = np.diff(line, axis=0)
    ds = np.linalg.norm(seg, axis=1)
    s = np.concatenate([[0.0], np.cumsum(ds)])
    i = int(np.clip(np.searchsorted(s, s_target) - 1, 0, len(seg) - 1))
    u = (s_target - s[i]) / ds[i]
    return line[i] + u * seg[i], seg[i] / ds[i]


def plane_crossing(line, centre, normal):
    """The crossing of the plane ``(x - centre) . normal = 0`` nearest the centre, or None."""
    h = (line - centre) @ normal
    idx = np.flatnonzero(np.sign(h[:-1]) != np.sign(h[1:]))
    if idx.size == 0:
        return None
    pts = [line[i] + h[i] / (h[i] - h[i + 1]) * (line[i + 1] - line[i]) for i in idx]
    return min(pts, key=lambda p: np.linalg.norm(p - centre))


def place(scene, arc: float, gap_angle_deg: float):
    times, lines = table3_motion(scene)
    centre, normal = point_at_arc(lines[-1], arc)
    eye_d = float(scene.raw["hook"]["eye_diameter"])
    last = float(sum(p.duration for p in scene.gripper.schedule[:-1]))
    approach = None
    for t, line in zip(times, lines):
        if t < last - 1e-12:
            continue
        p = plane_crossing(line, centre, normal)
        if p is not None and np.linalg.norm(p - centre) <= eye_d:
            break
        if p is not None:
            approach = p
    if approach is None:
        raise SystemExit("the yarn does not cross the eye plane in the last phase")
    normal = np.round(normal, 4)          # as printed; the arm is made perpendicular to it
    normal /= np.linalg.norm(normal)
    g = approach - centre
    g -= (g @ normal) * normal
    g /= np.linalg.norm(g)
    th = math.radians(gap_angle_deg)
    arm = math.cos(th) * g - math.sin(th) * np.cross(normal, g)
    return centre, normal, arm / np.linalg.norm(arm)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    # the defaults are the bundled piecing scenes' (their [hook] comments)
    ap.add_argument("--arc", type=float, default=0.06, help="arc from the free end [m]")
    ap.add_argument("--gap-angle", type=float, default=-100.0,
                    help="gap angle from the arm [deg]")
    ap.add_argument("--set", dest="overrides", action="append", default=[],
                    metavar="SECTION.KEY=VALUE",
                    help="override a scene value (e.g. a finer mesh to place the hook on the "
                         "converged motion); repeatable")
    args = ap.parse_args(argv)
    from yarn_env.scene import load_scene
    scene = load_scene(args.scene, args.overrides)
    centre, normal, arm = place(scene, args.arc, args.gap_angle)
    fmt = lambda v, n: "[" + ", ".join(f"{x:.{n}f}" for x in v) + "]"
    print(f"position = {fmt(centre, 4)}")
    print(f"normal = {fmt(normal, 4)}")
    print(f"arm_direction = {fmt(arm, 9)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
