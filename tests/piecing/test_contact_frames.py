"""Contact over many sub-steps in one call, and the compiled engine against python-fcl.

``ContactChecker.check_frames`` must equal ``check`` on each consecutive pair;
``PiecingTask.observe_substeps`` must leave the task as ``observe_substep`` on each
frame does; the compiled capsule-chain engine must take the contact decisions of the
fcl engine and keep the clearance guarantees (never above the true distance; inside
the horizon exact, where the fcl engine is exact to ``clearance_rtol``).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from yarn_env.piecing.contact import ContactChecker, ContactInputError
from yarn_env.piecing.env import load_hook
from yarn_env.piecing.frames import substep_frames
from yarn_env.piecing.hook import HookSpec, build_hook
from yarn_env.policies.schedules import SCHEDULES
from yarn_env.piecing.task import PiecingTask
from yarn_env.scene import load_scene

SPEC = HookSpec()  # pigtail at the origin, normal +z: 1.8 mm wire, 8 mm eye, 40 mm arm along +x
R_WIRE = 0.5 * SPEC.wire_diameter
R_EYE = 0.5 * SPEC.eye_diameter
R_CENTRE = R_EYE + R_WIRE  # wire centreline circle
R_YARN = 0.33e-3  # the bundled scene's yarn (0.66 mm)
ENGINES = ("compiled", "fcl")


@pytest.fixture(scope="module")
def hook():
    return build_hook(SPEC)


@pytest.fixture(scope="module")
def checkers(hook):
    return {e: ContactChecker(hook, R_YARN, engine=e) for e in ENGINES}


@pytest.fixture(scope="module")
def exact(hook):
    """The reference clearance: fcl, no relative tolerance, no horizon."""
    return ContactChecker(hook, R_YARN, engine="fcl", clearance_rtol=0.0, clearance_horizon=math.inf)


def pair_loop(checker, frames, stop_at_contact=True):
    """``check`` on each consecutive pair: (first contact, intervals checked, reports)."""
    reports = []
    first = None
    for k in range(len(frames) - 1):
        reports.append(checker.check(frames[k], frames[k + 1]))
        if reports[-1].any_contact and first is None:
            first = k
            if stop_at_contact:
                break
    return first, reports


def assert_frames_equal_loop(checker, frames, stop_at_contact=True):
    first, reports = pair_loop(checker, frames, stop_at_contact)
    got = checker.check_frames(frames, stop_at_contact)
    assert got.first_contact == first
    assert got.checked == len(reports)
    expect = reports[-1] if first is None else reports[first]
    assert dict(got.report.contact) == dict(expect.contact)
    assert dict(got.report.first_sample) == dict(expect.first_sample)
    assert dict(got.report.min_clearance) == dict(expect.min_clearance)  # bit for bit
    for p in checker.part_names:
        assert got.min_clearance[p] == min(r.min_clearance[p] for r in reports)
    return got


def assert_same_decisions(reference, exact, compiled, x0, x1):
    """Contact flags and first samples equal; clearances within the guarantees."""
    ref, got = reference.check(x0, x1), compiled.check(x0, x1)
    assert dict(got.contact) == dict(ref.contact)
    assert dict(got.first_sample) == dict(ref.first_sample)
    true = exact.check(x1, x1).min_clearance
    keep = 1.0 - compiled.clearance_rtol
    for p in compiled.part_names:
        c, d = got.min_clearance[p], true[p]
        assert c <= d + 1e-12  # never overestimated
        assert c >= keep * min(d, compiled.clearance_horizon) - 1e-12
        if d < compiled.clearance_horizon:  # exact, where fcl is exact to clearance_rtol
            assert c == pytest.approx(d, abs=1e-12)
            assert abs(c - ref.min_clearance[p]) <= compiled.clearance_rtol * d + 1e-12
    return got


# --------------------------------------------------------------------------
# synthetic motions: touch, graze, tunnel, far
# --------------------------------------------------------------------------


def short_yarn(x, y, z0, n=5, length=0.004):
    """A yarn along +z through (x, y), from z0: (n, 3) samples [m]."""
    z = np.linspace(z0, z0 + length, n)
    return np.column_stack([np.full(n, x), np.full(n, y), z])


@st.composite
def motions(draw):
    """(kind, frames (K + 1, n, 3), jump interval) with random jitter and frame counts."""
    kind = draw(st.sampled_from(["touch", "graze", "tunnel", "far"]))
    before = draw(st.integers(1, 4))
    after = draw(st.integers(0, 4))
    n = draw(st.integers(3, 9))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    step = 0.005  # m per sub-step across the wire in a tunnel (wire 1.8 mm thick)
    jitter = 1e-5  # m, well inside every margin below
    z0 = {"touch": -0.002, "tunnel": -0.002, "graze": R_WIRE + R_YARN + 2e-4, "far": 0.15}[kind]
    # radial positions of the yarn at polar angle 90 deg: approach, the key frame, leave
    if kind == "touch":
        key = [R_EYE - 0.5 * R_YARN]  # overlaps the rim by r_yarn / 2
    else:
        key = [R_CENTRE - 0.5 * step, R_CENTRE + 0.5 * step]  # both 2.5 mm from the wire
    ys = [key[0] - 0.003 - 0.0005 * i for i in range(before, 0, -1)] + key
    ys += [key[-1] + 0.003 + 0.0005 * i for i in range(1, after + 1)]
    frames = np.array([short_yarn(0.0, y, z0, n) for y in ys])
    frames += rng.uniform(-jitter, jitter, frames.shape)
    return kind, frames, before - (kind == "touch")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(motion=motions(), stop=st.booleans())
def test_check_frames_equals_the_pair_loop(checkers, motion, stop):
    kind, frames, jump = motion
    for checker in checkers.values():
        got = assert_frames_equal_loop(checker, frames, stop)
        if kind in ("touch", "tunnel"):
            # the tunnel's end states are clear: only the swept test sees it
            assert got.first_contact == jump
            assert got.report.contact == {"eye": True, "arm": False}
        else:
            assert got.first_contact is None
        if kind == "far":
            assert min(got.min_clearance.values()) >= checker.clearance_horizon
    if kind == "tunnel":
        for checker in checkers.values():
            assert not checker.check(frames[jump], frames[jump]).any_contact
            assert not checker.check(frames[jump + 1], frames[jump + 1]).any_contact


def test_compiled_matches_fcl_on_random_configurations(checkers, exact):
    rng = np.random.default_rng(1)
    touched = swept = 0
    for _ in range(500):
        n = int(rng.integers(2, 12))
        a = rng.uniform(-0.01, 0.01, 3) * [1.0, 1.0, 0.5]
        x0 = a + np.cumsum(rng.normal(0.0, 0.003, (n, 3)), axis=0)
        x1 = x0 + rng.normal(0.0, rng.choice([1e-4, 1e-3, 5e-3]), 3) + rng.normal(0.0, 2e-4, (n, 3))
        got = assert_same_decisions(checkers["fcl"], exact, checkers["compiled"], x0, x1)
        touched += got.any_contact
        swept += got.any_contact and not checkers["compiled"].check(x1, x1).any_contact
    assert touched >= 50 and swept >= 10  # the sample exercises contacts, swept ones too


def test_engines_and_bad_frames(hook, tmp_path):
    assert ContactChecker(hook, R_YARN).engine == "compiled"
    with pytest.raises(ContactInputError, match="engine"):
        ContactChecker(hook, R_YARN, engine="gpu")
    hook.parts["eye"].export(tmp_path / "eye.stl")
    hook.parts["arm"].export(tmp_path / "arm.stl")
    mesh = build_hook(HookSpec.from_dict({"type": "mesh", "eye": "eye.stl", "arm": "arm.stl"},
                                         base_dir=tmp_path))
    assert ContactChecker(mesh, R_YARN).engine == "fcl"
    with pytest.raises(ContactInputError, match="engine"):
        ContactChecker(mesh, R_YARN, engine="compiled")
    frames = np.array([short_yarn(0.0, y, -0.002) for y in (0.0, 0.001, 0.002)])
    for engine in ENGINES:
        checker = ContactChecker(hook, R_YARN, engine=engine)
        with pytest.raises(ContactInputError, match="frames"):
            checker.check_frames(frames[:1])
        bad = frames.copy()
        bad[2, 1, 0] = np.nan
        with pytest.raises(ContactInputError, match="frame 2"):
            checker.check_frames(bad)
        with pytest.raises(ContactInputError, match="p_now"):
            checker.check(frames[0], bad[2])


# --------------------------------------------------------------------------
# recorded motions of the bundled piecing scene
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def scene():
    return load_scene("paper_piecing")


@pytest.fixture(scope="module")
def table3(scene):
    """Sub-step samples of Table 3 (through the eye, 1.48 mm from the wire at 8 elements)."""
    velocities = [v for v, duration in SCHEDULES["table3"] for _ in range(round(duration / 0.01))]
    return substep_frames(scene, velocities)


@pytest.fixture(scope="module")
def random_motion(scene):
    """Sub-step samples under uniform random gripper commands (far from the hook)."""
    rng = np.random.default_rng(5)
    return substep_frames(scene, scene.gripper.v_max * rng.uniform(-1.0, 1.0, (3, 3)))


def test_substep_frames_follow_the_gripper(scene):
    v = np.array([0.0, 1.5, 1.5])  # m/s, Table 3 phase 1
    frames, times = substep_frames(scene, [v, 2.0 * v])
    assert frames.shape[1:] == (4 * scene.model.elements + 1, 3) and frames.shape[0] == len(times)
    assert times[0] == 0.0 and times[-1] == pytest.approx(0.02, abs=1e-15)
    assert (np.diff(times) > 0).all()
    # the clamped gripper end (the last sample, no ramp) moves exactly as commanded
    k = int(np.argmin(np.abs(times - 0.01)))
    np.testing.assert_allclose(frames[k, -1] - frames[0, -1], 0.01 * v, atol=1e-12)
    np.testing.assert_allclose(frames[-1, -1] - frames[k, -1], 0.02 * v, atol=1e-12)
    with pytest.raises(ValueError, match="velocities"):
        substep_frames(scene, [1.0, 2.0])


def shifted(frames, hook, d):
    """The recorded frames moved by ``d`` [m] along the eye's arm direction."""
    return frames + d * np.asarray(hook.spec.arm_direction) / np.linalg.norm(hook.spec.arm_direction)


def test_recorded_motions_compiled_against_fcl(scene, table3, random_motion):
    hook = load_hook(scene)
    r = 0.5 * scene.yarn.diameter
    compiled = ContactChecker(hook, r, engine="compiled")
    reference = ContactChecker(hook, r, engine="fcl")
    exact = ContactChecker(hook, r, engine="fcl", clearance_rtol=0.0, clearance_horizon=math.inf)
    frames, _ = table3
    runs = {"table3": frames, "random": random_motion[0]}
    runs.update({f"shift {d}": shifted(frames, hook, d) for d in (-0.004, -0.002, 0.002, 0.004)})
    touched = 0
    for name, xs in runs.items():
        for k in range(0, len(xs) - 1, 3):
            assert_same_decisions(reference, exact, compiled, xs[k], xs[k + 1])
        for checker in (compiled, reference):
            got = assert_frames_equal_loop(checker, xs, stop_at_contact=False)
        touched += got.first_contact is not None
        if name == "table3":  # scenes/paper_piecing.toml hooks 1.335 mm from the wire
            # (yarn-env replay --agent table3 at the scene's dt 2e-3 s; 1.445 mm at 1e-3 s)
            assert got.first_contact is None
            assert got.min_clearance["eye"] == pytest.approx(1.335e-3, abs=0.01e-3)
        if name == "random":
            assert got.first_contact is None
    assert touched >= 2  # shifted by 2-4 mm the pass through the 8 mm eye touches the wire


def task_state(task):
    return (task.contact, dict(task.min_clearance), dict(task._step_clear), task._new_contact,
            task._prev.copy())


def assert_same_state(a, b):
    for x, y in zip(a[:4], b[:4]):
        assert x == y
    np.testing.assert_array_equal(a[4], b[4])


@pytest.mark.parametrize("engine", ENGINES)
def test_observe_substeps_equals_observe_substep(scene, table3, engine):
    hook = load_hook(scene)
    frames, times = table3
    contacts = 0
    for d in (0.0, -0.004, 0.004):
        xs = shifted(frames, hook, d)
        tasks = [PiecingTask(hook, 0.5 * scene.yarn.diameter) for _ in range(2)]
        for task in tasks:
            task.checker = ContactChecker(hook, task.yarn_radius, engine=engine)
            task.reset_episode(xs[0])
        one, batch = tasks
        for start in range(1, len(xs), 20):  # control steps of about 20 sub-steps
            chunk = slice(start, min(start + 20, len(xs)))
            hit = None
            for k, (x, t) in enumerate(zip(xs[chunk], times[chunk])):
                if one.observe_substep(x, t):
                    hit = k
                    break
            assert batch.observe_substeps(xs[chunk], times[chunk]) == hit
            assert_same_state(task_state(one), task_state(batch))
            if hit is not None:
                assert batch.contact["t"] == times[chunk][hit]
                break
            a, b = (task.evaluate(xs[chunk][-1], times[chunk][-1]) for task in tasks)
            assert (a.step_clearance, a.new_contact, a.success) == (
                b.step_clearance, b.new_contact, b.success)
        # frames after a first contact are observed too (no new contact): one call, all frames
        rest = slice(start + (hit or 0) + 1, len(xs))
        if batch.contact is not None and len(xs[rest]):
            for x, t in zip(xs[rest], times[rest]):
                assert not one.observe_substep(x, t)
            assert batch.observe_substeps(xs[rest], times[rest]) is None
            assert_same_state(task_state(one), task_state(batch))
        contacts += batch.contact is not None
    assert contacts >= 1  # a shifted pass touches the wire


def test_observe_substeps_bad_input(hook):
    task = PiecingTask(hook, R_YARN)
    with pytest.raises(RuntimeError, match="reset_episode"):
        task.observe_substeps(np.zeros((1, 5, 3)), np.zeros(1))
    task.reset_episode(short_yarn(0.0, 0.0, -0.002))
    with pytest.raises(ValueError, match="frames"):
        task.observe_substeps(np.zeros((2, 4, 3)), np.zeros(2))
    with pytest.raises(ValueError, match="frames"):
        task.observe_substeps(np.zeros((0, 5, 3)), np.zeros(0))
