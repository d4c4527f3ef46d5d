"""What the contact check of one physics sub-step costs: python-fcl against the compiled kernels.

Usage::

    python benchmarks/contact_cost.py [--control-steps 20] [--seed 3] [--repeat 5]

Records the yarn centre-line samples after every physics sub-step of the bundled piecing
scene (``scenes/paper_piecing.toml``, its hook and yarn) under two motions: uniform random
gripper commands (a new one every 10 ms control step, as the environment under random
actions; the yarn stays centimetres from the hook) and Table 3 (the pass through the eye,
1.48 mm from the wire). Then times, per sub-step, the contact check of
:class:`yarn_env.piecing.contact.ContactChecker` with each engine: ``check`` on each
consecutive pair, and ``check_frames`` on the sub-steps of each control step in one call
(what ``PiecingTask.observe_substeps`` does). Each time is the best of ``--repeat`` passes
over the frames. The last columns count the sub-steps whose report touched a part and
the largest difference of the clearances of the two engines, relative to the fcl one
(both are within ``clearance_rtol`` = 1 % below the true distance).
"""
import argparse
import sys
import time

import numpy as np

from yarn_env.tools.bench import format_table
from yarn_env.piecing.contact import ContactChecker
from yarn_env.piecing.env import load_hook
from yarn_env.piecing.frames import substep_frames
from yarn_env.policies.schedules import SCHEDULES
from yarn_env.scene import load_scene

CONTROL_DT = 0.01  # s, the environment's default control step


def control_chunks(times, control_dt=CONTROL_DT):
    """Index ranges ``[a, b]`` of the frames of each control step (frame a = its start)."""
    step = np.floor(np.asarray(times) / control_dt + 1e-9).astype(int)
    ends = np.flatnonzero(np.diff(step)) + 1  # first frame of each new control step
    bounds = np.concatenate([[0], ends, [len(times) - 1]])
    return [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def best_us(fn, n_checks, repeat):
    """Best of ``repeat`` runs of ``fn()``, in microseconds per check."""
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return 1e6 * best / n_checks


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--control-steps", type=int, default=20, help="random commands (10 ms each)")
    ap.add_argument("--seed", type=int, default=3, help="seed of the random commands")
    ap.add_argument("--repeat", type=int, default=5, help="passes timed, the best is kept")
    args = ap.parse_args(argv)
    scene = load_scene("paper_piecing")
    hook = load_hook(scene)
    radius = 0.5 * scene.yarn.diameter
    rng = np.random.default_rng(args.seed)
    table3 = [v for v, duration in SCHEDULES["table3"] for _ in range(round(duration / CONTROL_DT))]
    motions = {
        "random commands": scene.gripper.v_max * rng.uniform(-1.0, 1.0, (args.control_steps, 3)),
        "Table 3": np.array(table3),
    }
    checkers = {e: ContactChecker(hook, radius, engine=e) for e in ("fcl", "compiled")}
    rows = []
    for name, velocities in motions.items():
        frames, times = substep_frames(scene, velocities, CONTROL_DT)
        pairs = len(frames) - 1
        chunks = control_chunks(times)
        us, touched = {}, 0
        for engine, checker in checkers.items():
            checker.check_frames(frames[:3])  # warm-up (numba cache load)

            def by_pair(c=checker):
                for k in range(pairs):
                    c.check(frames[k], frames[k + 1])

            def by_step(c=checker):
                for a, b in chunks:
                    c.check_frames(frames[a:b + 1], stop_at_contact=False)

            us[engine, "check"] = best_us(by_pair, pairs, args.repeat)
            us[engine, "frames"] = best_us(by_step, pairs, args.repeat)
        reports = {e: [c.check(frames[k], frames[k + 1]) for k in range(pairs)]
                   for e, c in checkers.items()}
        touched = sum(r.any_contact for r in reports["compiled"])
        same = all(dict(a.contact) == dict(b.contact)
                   for a, b in zip(reports["fcl"], reports["compiled"]))
        rel = max(abs(b.min_clearance[p] - a.min_clearance[p]) / a.min_clearance[p]
                  for a, b in zip(reports["fcl"], reports["compiled"]) for p in a.min_clearance
                  if a.min_clearance[p] > 0.0)
        rows.append((name, pairs, f"{us['fcl', 'check']:.1f}", f"{us['fcl', 'frames']:.1f}",
                     f"{us['compiled', 'check']:.1f}", f"{us['compiled', 'frames']:.1f}",
                     f"{us['fcl', 'check'] / us['compiled', 'frames']:.0f}",
                     touched, "yes" if same else "NO", f"{100 * rel:.2f}"))
    print(format_table(("motion", "sub-steps", "fcl check [us]", "fcl frames [us]",
                        "compiled check [us]", "compiled frames [us]", "speed-up",
                        "touching", "same contacts", "clearance diff [%]"), rows))
    print(f"us per sub-step check, best of {args.repeat}; frames: check_frames over the sub-steps "
          f"of each {CONTROL_DT:g} s control step; speed-up: fcl check / compiled frames; "
          f"{args.control_steps} random commands, seed {args.seed}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
