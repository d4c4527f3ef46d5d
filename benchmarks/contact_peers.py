"""yarn_env's contact against its peer MuJoCo: steps/s, tunnelling through the hook's wire,
and MuJoCo's capstan ratio (issue 29, item 7).

Usage::

    pip install -e '.[bench]'        # mujoco (benchmark-only extra)
    python benchmarks/contact_peers.py [--steps 300] [--check-steps 200] [--sweeps 25] [--quick] [--capstan]

All in one process, one after the other:

1. **yarn_env.** ``gymnasium.make("yarn_env/YarnPiecing-v0", scene=...)`` with
   ``scenes/piecing_contact.toml`` (contact on, the paper's "rested" rule) and the same scene
   with ``effects.contact`` and ``[task]`` dropped from its raw table (contact off: the
   "threaded" rule, any touch of the wire ends the episode); both at the scene's 8 elements
   and at 16 (``model.elements = 16``, MuJoCo's mesh). 30 warm-up steps, then ``--steps``
   steps of uniform random actions (``numpy.random.default_rng(0)``, the gripper velocity
   ``v_max a`` = up to 5 m/s per axis), resetting at each episode's end, as
   ``benchmarks/env_rate.py``; with the physics sub-steps and Newton corrections per
   sub-step. Crossings are counted after every control step from the centre line the
   environment samples (``env.unwrapped.yarn_points``) against the wire's capsule chains;
   the environment's own ``contact_summary`` gives the deepest penetration over its
   sub-steps.
2. **MuJoCo** (``mujoco`` from PyPI; the version is printed): a 1D ``flexcomp`` of 16
   elements with the scene's yarn (length 0.32 m, diameter 0.66 mm, 3.242e-4 kg/m, Young's
   modulus 2.43e8 Pa: MuJoCo's discrete-elastic-rod bending of 1D flexes, edges held by
   equality constraints), gravity, friction 0.3 (on the yarn and on the hook's geoms:
   MuJoCo takes the larger of the two), dt 1e-3 s. Its far end is driven by a mocap body:
   its last node held at the body by a ``connect`` equality, its last-but-one held one
   element behind it (the gripper's clamp), the mocap body moved at the commanded velocity.
   The hook is ``yarn_env.bodies.hook.build_hook`` of the scene's ``[hook]``: every segment
   of the wire's centre-line chains (eye and arm) is one capsule geom of the wire's radius,
   the same union of capsules yarn_env's contact uses. One control step = 10 MuJoCo steps;
   episodes of 40 control steps (the environment's 0.4 s), then a reset to the straight yarn.
   The timed run calls only ``mj_step``; the crossing run, on the same action stream,
   checks after every MuJoCo step.
   Variants: MuJoCo's defaults; ``margin`` 2 mm on the hook's geoms; the ``speculative``
   enable flag (speculative contacts, MuJoCo >= 4.0); the discrete integrator (MuJoCo 4.2
   refuses ``implicitfast`` for flex elasticity). Besides random actions (which in 0.4 s
   rarely bring the yarn to the hook), both engines play the same aimed sweeps
   (:func:`aimed_sweeps`: the gripper at 2 m/s across the straight yarn into the wire).
3. **MuJoCo's capstan** (``--capstan``, off by default: in MuJoCo 4.2 this model blows up
   within 10 ms under both the Euler and the discrete integrator, and prints NaN; see
   docs/contact.md, "Against MuJoCo"): the same yarn over a fixed horizontal
   cylinder of radius 30 mm (wrap pi), 20 g on its hanging end, the other end pulled down at
   3 cm/s by the mocap drive; ``T_out / T_in`` (the drive's constraint force plus the exit
   span's weight, over the hanging weight) against ``e^(mu theta)``, mean over the last half
   of the pull; at 16 and 32 elements, mu = 0.3 and 0.5.

A *crossing* is the onset (outside at the previous check, inside now) of a yarn segment's
centre-line coming nearer to a wire capsule's axis than the wire's radius: the yarn's
centre line is inside the wire's solid, so the yarn is passing through it (a contact that
holds keeps the centre line a yarn radius outside the wire). Counted per (segment, hook part)
pair.
"""
from __future__ import annotations

import argparse
import copy
import math
import platform
import time

import gymnasium as gym
import numpy as np

import yarn_env  # noqa: F401  (registers the environment)
from yarn_env.bodies.hook import build_hook
from yarn_env.scene import load_scene, parse_scene

CONTROL_DT = 0.01        # s, the environment's control step
EPISODE_STEPS = 40       # control steps per episode (the environment's 0.4 s)


# -- geometry ----------------------------------------------------------------------------
def segment_distances(p0, p1, q0, q1):
    """Least distances [m] between every segment ``p0[i] p1[i]`` and every ``q0[j] q1[j]``:
    an ``(n, m)`` array (clamped closest points, Ericson's method)."""
    d1 = (p1 - p0)[:, None, :]
    d2 = (q1 - q0)[None, :, :]
    r = p0[:, None, :] - q0[None, :, :]
    a = np.sum(d1 * d1, axis=-1)
    e = np.sum(d2 * d2, axis=-1)
    f = np.sum(d2 * r, axis=-1)
    c = np.sum(d1 * r, axis=-1)
    b = np.sum(d1 * d2, axis=-1)
    den = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > 1e-30, np.clip((b * f - c * e) / den, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        s = np.where(t < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    diff = r + d1 * s[..., None] - d2 * t[..., None]
    return np.sqrt(np.sum(diff * diff, axis=-1))


class CrossingCounter:
    """Onsets of a yarn segment's centre line inside the wire (see the module docstring)."""

    def __init__(self, hook):
        self.r = hook.wire_radius
        self.parts = {name: (line[:-1].copy(), line[1:].copy()) for name, line in hook.centrelines.items()}
        self.inside = None
        self.crossings = {name: 0 for name in self.parts}
        self.deepest = -math.inf    # the most the centre line came inside the wire's radius [m]

    def reset(self):
        self.inside = None

    def check(self, pts):
        """``pts (k, 3)``: the yarn's centre-line points in order."""
        now = {}
        for name, (q0, q1) in self.parts.items():
            dist = segment_distances(pts[:-1], pts[1:], q0, q1).min(axis=1)
            now[name] = dist < self.r
            self.deepest = max(self.deepest, float(self.r - dist.min()))
            if self.inside is not None:
                self.crossings[name] += int(np.count_nonzero(now[name] & ~self.inside[name]))
        self.inside = now

    @property
    def total(self):
        return sum(self.crossings.values())


AIM_STEPS = 8            # control steps of an aimed sweep (0.08 s: 0.16 m at 2 m/s)


def aimed_sweeps(hook, count, speed=2.0, v_max=5.0, seed=0, grip0=(0.32, 0.0, 0.0)):
    """``count`` actions ``(3,)`` (the gripper velocity / ``v_max``), one per sweep: the
    gripper moves at ``speed`` [m/s] across the straight yarn, in the plane normal to it,
    toward a random point of the wire (eye or arm, uniform over the capsules, 2 mm of
    random offset), so that the yarn's span strikes the wire broadside; sweeps whose gripper
    path itself passes within 3 mm of the wire are drawn again (the kinematic end would be
    forced through it)."""
    rng = np.random.default_rng(seed)
    segs = np.concatenate([np.stack([c[:-1], c[1:]], axis=1) for c in hook.centrelines.values()])
    lengths = np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1)
    g = np.asarray(grip0, float)
    out = []
    while len(out) < count:
        i = rng.choice(len(segs), p=lengths / lengths.sum())
        w = segs[i, 0] + rng.uniform() * (segs[i, 1] - segs[i, 0]) + rng.uniform(-0.002, 0.002, 3)
        u = np.array([0.0, w[1] - g[1], w[2] - g[2]])
        u /= np.linalg.norm(u)
        end = g + speed * AIM_STEPS * CONTROL_DT * u
        if segment_distances(g[None], end[None], segs[:, 0], segs[:, 1]).min() < 0.003:
            continue
        out.append(speed * u / v_max)
    return out


# -- yarn_env ----------------------------------------------------------------------------
def scene_without_contact(scene):
    """``scene`` with ``effects.contact`` and ``[task]`` removed from its raw table."""
    raw = copy.deepcopy(dict(scene.raw))
    raw["effects"] = {k: v for k, v in raw["effects"].items() if k != "contact"}
    raw.pop("task", None)
    return parse_scene(raw, name=scene.name + "_no_contact", source=scene.source)


def run_env(env, steps, rng, counter=None):
    """``(steps/s, [sub-steps, Newton corrections, Jacobians], episodes, deepest penetration
    [m] from the environment's contact summary)``; ``counter`` checks after each step."""
    u = env.unwrapped
    env.reset(seed=0)

    def counts():
        i = u.integrator
        return np.array([i.steps, i.newton_iterations, i.factorizations])

    total, c0, n, episodes, pen = np.zeros(3), counts(), 0, 1, 0.0
    start = time.perf_counter()
    while n < steps:
        _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, env.action_space.shape)
                                                     .astype(np.float32))
        n += 1
        if counter is not None:
            counter.check(u.yarn_points)
        if terminated or truncated:
            summary = info.get("contact_summary") or {}
            pen = max(pen, float(summary.get("max_penetration") or 0.0))
            total += counts() - c0
            env.reset()
            episodes += 1
            c0 = counts()
            if counter is not None:
                counter.reset()
    total += counts() - c0
    return n / (time.perf_counter() - start), total, episodes, pen


def aimed_env(env, sweeps, counter):
    """Plays each sweep from a reset; ``(sweeps ended on a touch of the arm, deepest
    penetration [m] of the environment's contact summary)``."""
    u = env.unwrapped
    env.reset(seed=0)
    stopped, pen = 0, 0.0
    for a in sweeps:
        env.reset()
        counter.reset()
        for _ in range(AIM_STEPS):
            _, _, terminated, truncated, info = env.step(np.asarray(a, np.float32))
            counter.check(u.yarn_points)
            if terminated or truncated:
                stopped += 1
                break
        summary = info.get("contact_summary") or {}
        pen = max(pen, float(summary.get("max_penetration") or 0.0))
    return stopped, pen


def measure_env(scene, steps, hook, sweeps):
    env = gym.make("yarn_env/YarnPiecing-v0", scene=scene)
    run_env(env, 30, np.random.default_rng(1))            # warm-up (numba)
    sps, (sub, newton, _), episodes, pen = run_env(env, steps, np.random.default_rng(0))
    counter = CrossingCounter(hook)                       # the same actions, checked
    run_env(env, steps, np.random.default_rng(0), counter)
    aimed = CrossingCounter(hook)
    stopped, aimed_pen = aimed_env(env, sweeps, aimed)
    env.close()
    return {"sps": sps, "sub": sub / steps, "newton": newton / max(sub, 1), "episodes": episodes,
            "pen": pen, "crossings": counter.total, "by_part": dict(counter.crossings),
            "aimed": aimed.total, "aimed_by_part": dict(aimed.crossings), "aimed_stopped": stopped,
            "aimed_pen": aimed_pen, "aimed_deepest": aimed.deepest}


# -- MuJoCo ------------------------------------------------------------------------------
YARN = {"length": 0.32, "diameter": 0.00066, "rho": 3.242e-4, "E": 2.43e8}


def yarn_flexcomp(n, length, radius, mass, mu, young, pos, extra=""):
    return f"""
    <flexcomp name="yarn" type="grid" count="{n + 1} 1 1" spacing="{length / n:.10g} 1 1"
              pos="{pos[0]:.10g} {pos[1]:.10g} {pos[2]:.10g}" dim="1" radius="{radius:.10g}" mass="{mass:.10g}" {extra}>
      <elasticity young="{young:.10g}" poisson="0.3"/>
      <edge equality="true"/>
      <contact condim="3" friction="{mu} 0.005 0.0001" selfcollide="none"/>
    </flexcomp>"""


def drive_xml(n, h, solref):
    return f"""
  <equality>
    <connect body1="yarn_{n}" body2="grip" anchor="0 0 0" solref="{solref}"/>
    <connect body1="yarn_{n - 1}" body2="grip" anchor="{-h:.10g} 0 0" solref="{solref}"/>
  </equality>"""


def piecing_xml(hook, n=16, mu=0.3, margin=0.0, integrator="Euler", flags="", drive_solref="0.002 1"):
    L, d = YARN["length"], YARN["diameter"]
    caps = []
    for name, line in hook.centrelines.items():
        for i, (a, b) in enumerate(zip(line[:-1], line[1:])):
            caps.append(f'<geom name="{name}{i}" type="capsule" size="{hook.wire_radius:.10g}" '
                        f'fromto="{" ".join(f"{x:.10g}" for x in (*a, *b))}" friction="{mu} 0.005 0.0001" '
                        f'margin="{margin:.10g}" rgba=".6 .6 .6 1"/>')
    flag = f"<flag {flags}/>" if flags else ""
    return f"""
<mujoco model="yarn_hook">
  <option timestep="1e-3" gravity="0 0 -9.81" integrator="{integrator}">{flag}</option>
  <worldbody>
    <body name="grip" mocap="true" pos="{L:.10g} 0 0"/>
    {"".join(caps)}
    {yarn_flexcomp(n, L, d / 2, YARN['rho'] * L, mu, YARN['E'], (L / 2, 0.0, 0.0))}
  </worldbody>
  {drive_xml(n, L / n, drive_solref)}
</mujoco>"""


class MujocoYarn:
    """A compiled model with the drive and the flex's node positions."""

    def __init__(self, xml, n):
        import mujoco
        self.mj = mujoco
        self.m = mujoco.MjModel.from_xml_string(xml)
        self.d = mujoco.MjData(self.m)
        self.n = n
        self.grip = self.m.body("grip").mocapid[0]
        self.grip0 = self.m.body("grip").pos.copy()
        self.reset()

    def reset(self):
        self.mj.mj_resetData(self.m, self.d)
        self.d.mocap_pos[self.grip] = self.grip0
        self.mj.mj_forward(self.m, self.d)

    def points(self):
        return self.d.flexvert_xpos.copy()

    def control_step(self, v, substeps=10, check=None):
        mj, m, d = self.mj, self.m, self.d
        dt = m.opt.timestep
        for _ in range(substeps):
            d.mocap_pos[self.grip] += v * dt
            mj.mj_step(m, d)
            if check is not None:
                check(d.flexvert_xpos)


def run_mujoco(sim, steps, rng, v_max, counter=None):
    """Control steps/s over ``steps`` random control steps (episodes of 40), and whether the
    state stayed finite."""
    sim.reset()
    check = None if counter is None else counter.check
    finite = True
    start = time.perf_counter()
    for k in range(steps):
        if k and k % EPISODE_STEPS == 0:
            finite &= bool(np.isfinite(sim.d.qpos).all())
            sim.reset()
            if counter is not None:
                counter.reset()
        sim.control_step(v_max * rng.uniform(-1, 1, 3), check=check)
    elapsed = time.perf_counter() - start
    finite &= bool(np.isfinite(sim.d.qpos).all())
    return steps / elapsed, finite


def aimed_mujoco(sim, sweeps, counter, v_max=5.0):
    """Plays each sweep from a reset, checking after every MuJoCo step."""
    for a in sweeps:
        sim.reset()
        counter.reset()
        for _ in range(AIM_STEPS):
            sim.control_step(v_max * np.asarray(a), check=counter.check)
    return bool(np.isfinite(sim.d.qpos).all())


def measure_mujoco(hook, steps, check_steps, variant, sweeps):
    sim = MujocoYarn(piecing_xml(hook, **variant["model"]), variant["model"].get("n", 16))
    run_mujoco(sim, 20, np.random.default_rng(1), 5.0)      # warm-up
    sps, finite = run_mujoco(sim, steps, np.random.default_rng(0), 5.0)
    out = {"sps": sps, "finite": finite, "ncon_geoms": sim.m.ngeom}
    counter = CrossingCounter(hook)
    _, ok = run_mujoco(sim, check_steps, np.random.default_rng(0), 5.0, counter)
    out.update(crossings=counter.total, by_part=dict(counter.crossings), deepest=counter.deepest)
    aimed = CrossingCounter(hook)
    ok &= aimed_mujoco(sim, sweeps, aimed)
    out.update(aimed=aimed.total, aimed_by_part=dict(aimed.crossings), aimed_deepest=aimed.deepest,
               finite=out["finite"] and ok)
    return out


# -- MuJoCo's capstan --------------------------------------------------------------------
def capstan_mujoco(mu, n, R=0.03, M=0.02, v_pull=0.03, t_hold=0.3, t_pull=0.6, integrator="discrete"):
    """``(T_out / T_in, e^(mu pi))`` of the yarn over a drum of radius ``R`` [m] with ``M``
    [kg] on its hanging end, pulled down at ``v_pull`` [m/s] after ``t_hold`` [s] (ramped
    over 0.1 s)."""
    import mujoco
    L, d, rho = YARN["length"], YARN["diameter"], YARN["rho"]
    r = d / 2
    lay = R + r + 1e-5
    arc = math.pi * lay
    L_hang = 0.15
    L_exit = L - L_hang - arc
    xml = f"""
<mujoco model="capstan">
  <option timestep="1e-3" gravity="0 0 -9.81" integrator="{integrator}"/>
  <worldbody>
    <geom name="drum" type="cylinder" size="{R} 0.03" euler="90 0 0" friction="{mu} 0.005 0.0001"/>
    <body name="grip" mocap="true" pos="{-lay:.10g} 0 {-L_exit:.10g}"/>
    <body name="weight" pos="{lay:.10g} 0 {-L_hang:.10g}">
      <joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 1 0"/><joint type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{M}" diaginertia="1e-9 1e-9 1e-9"/>
    </body>
    {yarn_flexcomp(n, L, r, rho * L, mu, YARN['E'], (L / 2, 0.0, 0.5))}
  </worldbody>
  <equality>
    <connect name="end" body1="yarn_{n}" body2="grip" anchor="0 0 0" solref="0.002 1"/>
    <connect body1="yarn_0" body2="weight" anchor="0 0 0" solref="0.002 1"/>
  </equality>
</mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    dd = mujoco.MjData(m)
    # the hanging weight: a body of mass M held at node 0 by a connect equality

    # the wrapped pose along the arc length s from node 0 (the hanging end, at the bottom)
    def pose(s):
        if s <= L_hang:
            return np.array([lay, 0.0, -(L_hang - s)])
        if s <= L_hang + arc:
            a = (s - L_hang) / lay
            return np.array([lay * math.cos(a), 0.0, lay * math.sin(a)])
        return np.array([-lay, 0.0, -(s - L_hang - arc)])

    h = L / n
    mujoco.mj_resetData(m, dd)
    for i in range(n + 1):
        body = m.body(f"yarn_{i}")
        ref = m.body_pos[body.id].copy()
        j = m.body_jntadr[body.id]
        for k in range(3):      # the node's three slide joints (x, y, z)
            assert m.jnt_type[j + k] == mujoco.mjtJoint.mjJNT_SLIDE
            dd.qpos[m.jnt_qposadr[j + k]] = float(m.jnt_axis[j + k] @ (pose(i * h) - ref))
    mujoco.mj_forward(m, dd)
    eq = m.equality("end").id
    steps = int(round((t_hold + t_pull) / m.opt.timestep))
    ratios = []
    pulled = 0.0
    for k in range(steps):
        t = k * m.opt.timestep
        v = v_pull * min(1.0, max(0.0, (t - t_hold) / 0.1))
        dd.mocap_pos[0][2] -= v * m.opt.timestep
        pulled += v * m.opt.timestep
        mujoco.mj_step(m, dd)
        if t > t_hold + 0.5 * t_pull:
            rows = np.flatnonzero((dd.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
                                  & (dd.efc_id == eq))
            f_pull = float(np.linalg.norm(dd.efc_force[rows]))
            t_out = f_pull + rho * 9.81 * (L_exit + pulled)
            t_in = (M * 9.81) + rho * 9.81 * max(L_hang - pulled, 0.0)
            ratios.append(t_out / t_in)
    # the yarn must still lie on the drum (not flung off or blown up)
    p = dd.flexvert_xpos
    if not np.isfinite(dd.qpos).all() or np.abs(p[:, 1]).max() > 0.01 or p[:, 2].max() > R + 0.01:
        return math.nan, math.exp(mu * math.pi)
    return float(np.mean(ratios)), math.exp(mu * math.pi)


# -- the report --------------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=300, help="timed control steps per run (default 300)")
    ap.add_argument("--check-steps", type=int, default=200,
                    help="MuJoCo control steps of the crossing runs (default 200 = 20,000 MuJoCo steps)")
    ap.add_argument("--quick", action="store_true",
                    help="100 steps, 8 elements only for yarn_env, MuJoCo's defaults only, no capstan")
    ap.add_argument("--capstan", action="store_true",
                    help="also run MuJoCo's capstan (unstable in MuJoCo 4.2: see docs/contact.md)")
    ap.add_argument("--sweeps", type=int, default=25, help="aimed 2 m/s sweeps (default 25)")
    args = ap.parse_args(argv)
    if args.quick:
        args.steps, args.check_steps, args.sweeps, args.capstan = 100, 50, 10, False
    import mujoco

    scene = load_scene("piecing_contact")
    hook = build_hook(scene.hook)
    print(f"MuJoCo {mujoco.__version__}; Python {platform.python_version()}; "
          f"{len(sum((list(c[:-1]) for c in hook.centrelines.values()), []))} wire capsules "
          f"(radius {1e3 * hook.wire_radius:.2f} mm)")

    sweeps = aimed_sweeps(hook, args.sweeps)
    rows = []
    meshes = (8,) if args.quick else (8, 16)
    for elements in meshes:
        sc = scene if elements == 8 else parse_scene(
            {**copy.deepcopy(dict(scene.raw)), "model": {**scene.raw["model"], "elements": elements}},
            name=scene.name, source=scene.source)
        for contact in (True, False):
            s = sc if contact else scene_without_contact(sc)
            r = measure_env(s, args.steps, hook, sweeps)
            note = (f"{elements} el., dt 2e-3 adaptive; {r['sub']:.1f} sub-steps/step, "
                    f"{r['newton']:.2f} Newton/sub-step; {r['episodes']} episodes")
            if contact:
                note += (f"; max penetration {1e6 * max(r['pen'], r['aimed_pen']):.1f} um; "
                         f"{r['aimed_stopped']} sweeps ended on the arm")
                cross = (r["crossings"], r["aimed"])
            else:
                note += " (no contact response: ends at the first touch)"
                cross = None
            rows.append(("yarn_env", "on" if contact else "off", r["sps"], None, cross, note))
            print(f"  yarn_env {elements} el. contact {'on' if contact else 'off'}: {r}", flush=True)

    variants = [("defaults", {"model": {}})]
    if not args.quick:
        variants += [("margin 2 mm", {"model": {"margin": 0.002}}),
                     ("speculative", {"model": {"flags": 'speculative="enable"'}}),
                     ("discrete integrator", {"model": {"integrator": "discrete"}})]
    for label, variant in variants:
        try:
            r = measure_mujoco(hook, args.steps, args.check_steps, variant, sweeps)
        except Exception as exc:   # a flag this MuJoCo does not know: say so
            rows.append(("MuJoCo", "on", math.nan, math.nan, None, f"{label}: failed: {exc}"))
            print(f"  MuJoCo {label}: failed: {exc}", flush=True)
            continue
        note = (f"{label}; 16 el., dt 1e-3; centre line up to {1e3 * r['aimed_deepest']:.2f} mm "
                f"inside the wire's {1e3 * hook.wire_radius:.2f} mm radius"
                + ("" if r["finite"] else "; NOT FINITE"))
        rows.append(("MuJoCo", "on", r["sps"], 10 * r["sps"], (r["crossings"], r["aimed"]), note))
        print(f"  MuJoCo {label}: {r}", flush=True)

    print()
    print(f"Uniform random actions (seed 0, up to 5 m/s per axis), {args.steps} timed control "
          f"steps (10 ms) per run after a warm-up; crossings under random actions over "
          f"{args.steps} control steps for yarn_env (checked after each control step) and "
          f"{args.check_steps} for MuJoCo (checked after each 1 ms step); aimed: {args.sweeps} "
          f"sweeps of the gripper at 2 m/s across the yarn into the wire ({AIM_STEPS} control "
          "steps each, the same sweeps for both engines)")
    print()
    print("| engine | contact | control steps/s | engine steps/s | crossings: random / aimed 2 m/s | notes |")
    print("|---|---|---|---|---|---|")
    for eng, con, sps, esps, cross, note in rows:
        c = "-" if cross is None else f"{cross[0]} / {cross[1]} of {args.sweeps}"
        print(f"| {eng} | {con} | {sps:.0f} | {'' if esps is None else f'{esps:.0f}'} | {c} | {note} |")
    env_on = [r for r in rows if r[0] == "yarn_env" and r[1] == "on"]
    mj = [r for r in rows if r[0] == "MuJoCo" and r[4] is not None]
    if env_on and mj:
        print()
        print(f"Summary: yarn_env with contact {env_on[0][2]:.0f} control steps/s at 8 elements "
              f"(target 1000), MuJoCo {mj[0][2]:.0f} with its defaults at 16; under aimed 2 m/s "
              f"sweeps yarn_env's centre line entered the wire {env_on[0][4][1]} times, MuJoCo's "
              + ", ".join(f"{r[4][1]} ({r[5].split(';')[0]})" for r in mj) + ".")

    if args.capstan:
        print()
        print("MuJoCo's capstan (wrap pi, drum R = 30 mm, 20 g hanging, pulled at 3 cm/s, dt 1e-3):")
        print()
        print("| mu | elements | T_out / T_in | e^(mu theta) | error |")
        print("|---|---|---|---|---|")
        for mu in (0.3, 0.5):
            for n in (16, 32):
                ratio, ref = capstan_mujoco(mu, n)
                print(f"| {mu} | {n} | {ratio:.4f} | {ref:.4f} | {ratio / ref - 1:+.1%} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
