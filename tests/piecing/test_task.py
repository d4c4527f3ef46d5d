"""The hooking task on synthetic yarn motions (no physics): contact, success, reward terms."""
from __future__ import annotations

import math

import numpy as np
import pytest

from yarn_env.errors import SceneError
from yarn_env.piecing.hook import HookSpec, build_hook
from yarn_env.physics.model import build_model
from yarn_env.piecing.task import (TERM_NAMES, CentrelineSampler, PiecingTask, RewardWeights,
                           nearest_surface_point, point_polyline_distance)
from yarn_env.piecing.eye import eye_crossing
from tests.conftest import make_scene

# default pigtail at the origin, normal +z: 1.8 mm wire, 8 mm eye, 3 mm gap at 180 deg
# (toward -x), 40 mm arm along +x
SPEC = HookSpec()
R_IN = 0.5 * SPEC.eye_diameter
R_WIRE = 0.5 * SPEC.wire_diameter
R_YARN = 0.33e-3


@pytest.fixture(scope="module")
def hook():
    return build_hook(SPEC)


def vertical_yarn(x, y, n=9, half=0.02):
    """A straight yarn along z through (x, y, 0): (n, 3) samples [m]."""
    z = np.linspace(-half, half, n)
    return np.column_stack([np.full(n, x), np.full(n, y), z])


def test_sampler_equals_model_centreline(rng):
    model = build_model(make_scene(model={"elements": 5}))
    sampler = CentrelineSampler(model, per_element=4)
    q = model.q0 + 0.01 * rng.standard_normal(model.n_dof)
    expected = model.centreline(q, per_element=4)
    out = np.empty_like(expected)
    got = sampler(q, out=out)
    assert got is out and got.shape == (5 * 4 + 1, 3)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)


def test_point_polyline_distance_against_dense_sampling(rng):
    pts = rng.standard_normal((7, 3))
    c = rng.standard_normal(3)
    s = np.linspace(0, 1, 2001)[:, None]
    dense = np.concatenate([a + s * (b - a) for a, b in zip(pts[:-1], pts[1:])])
    brute = np.linalg.norm(dense - c, axis=1).min()
    d = point_polyline_distance(c, pts)
    assert d <= brute + 1e-12
    assert d >= brute - 1e-3 * np.abs(pts).max()  # dense sampling step


def test_eye_kernels_equal_their_numpy_forms(hook, rng):
    """The compiled crossing and distance are the numpy expressions they stand for
    (``yarn_env.piecing.eye``), on random polylines around the eye, some through it."""
    crossings = 0
    for k in range(300):
        n = (2, 3, 9, 33, 65)[k % 5]
        pts = rng.standard_normal((n, 3)).cumsum(axis=0) * 10.0 ** rng.uniform(-3.5, -2) \
            - 0.003 * rng.standard_normal(3)
        h = pts @ hook.eye.normal   # the eye centre is the origin
        seg = np.flatnonzero((h[:-1] > 0) != (h[1:] > 0))
        x = pts[seg] + (h[seg] / (h[seg] - h[seg + 1]))[:, None] * (pts[seg + 1] - pts[seg])
        rad = np.linalg.norm(x, axis=1)
        inside = np.flatnonzero(rad < R_IN - R_YARN)
        got = eye_crossing(hook, pts, R_YARN)
        assert (got is None) == (inside.size == 0)
        if got is not None:
            crossings += 1
            j = inside[0]
            assert got.segment == seg[j] and got.radial_distance == pytest.approx(rad[j], rel=1e-14)
            np.testing.assert_allclose(got.point, x[j], rtol=0, atol=1e-17)
        c = 0.002 * rng.standard_normal(3)
        d, w = np.diff(pts, axis=0), c - pts[:-1]
        s = np.clip(np.einsum("ij,ij->i", w, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        ref = np.linalg.norm(w - s[:, None] * d, axis=1).min()
        assert point_polyline_distance(c, pts) == pytest.approx(ref, rel=1e-14)
    assert crossings > 20
    assert math.isnan(point_polyline_distance([np.nan, 0, 0], pts))
    with pytest.raises(ValueError, match=r"\(n, 3\) with n >= 2"):
        point_polyline_distance(c, pts[:1])


def test_yarn_through_the_centre_is_hooked(hook):
    task = PiecingTask(hook, R_YARN)
    yarn = vertical_yarn(0.0, 0.0)
    task.reset_episode(yarn)
    assert not task.observe_substep(yarn, 0.01)
    status = task.evaluate(yarn, 0.01)
    assert status.in_eye and status.success and task.succeeded
    assert status.eye_distance == pytest.approx(0.0, abs=1e-15)
    # clearance to the rim: inner radius less the yarn radius (capsule chain exact to 1 %)
    assert task.min_clearance["eye"] == pytest.approx(R_IN - R_YARN, rel=0.011)
    assert task.contact is None


def test_entering_through_the_gap_is_hooked(hook):
    """A yarn slid from outside through the gap (at -x) to the centre never touches."""
    task = PiecingTask(hook, R_YARN)
    r_c = R_IN + R_WIRE  # wire centre-line radius
    alpha = SPEC.gap_span_rad
    x_gap = -r_c * math.cos(0.5 * alpha)  # on the chord between the wire-end centres
    xs = np.sort(np.append(np.linspace(-0.012, 0.0, 25), x_gap))
    task.reset_episode(vertical_yarn(xs[0], 0.0))
    for i, x in enumerate(xs[1:]):
        assert not task.observe_substep(vertical_yarn(x, 0.0), 0.001 * (i + 1))
    status = task.evaluate(vertical_yarn(0.0, 0.0), 0.025)
    assert status.success
    # in the middle of the gap the yarn is (gap - 2 r_yarn) / 2 from each wire end
    # (the checker's clearance is exact to 1 % and never too large)
    expected = 0.5 * SPEC.gap - R_YARN
    assert expected * 0.99 <= task.min_clearance["eye"] <= expected + 1e-12


def test_touching_the_wire_is_a_contact_and_spoils_success(hook):
    task = PiecingTask(hook, R_YARN)
    start = vertical_yarn(0.0, 0.03)
    task.reset_episode(start)
    # one sub-step straight across the wire at +y into the eye: caught by the sweep
    assert task.observe_substep(vertical_yarn(0.0, 0.0), 0.002)
    assert task.contact["part"] == "eye" and task.contact["t"] == 0.002
    # the contact point is on the eye wire's surface, on the inner rim nearest the yarn
    # (now on the eye's axis): R_WIRE from the wire's centre-line, R_IN from the axis
    point = np.asarray(task.contact["point"])
    assert point_polyline_distance(point, hook.centrelines["eye"]) == pytest.approx(R_WIRE, rel=0.02)
    assert math.hypot(point[0], point[1]) == pytest.approx(R_IN, rel=0.01)
    assert task.min_clearance["eye"] == 0.0
    status = task.evaluate(vertical_yarn(0.0, 0.0), 0.01)
    assert status.in_eye and not status.success and status.new_contact
    # the contact is reported once
    task.observe_substep(vertical_yarn(0.0, 0.0), 0.011)
    assert not task.evaluate(vertical_yarn(0.0, 0.0), 0.02).new_contact


def test_arm_contact_is_named(hook):
    task = PiecingTask(hook, R_YARN)
    task.reset_episode(vertical_yarn(0.02, 0.01))
    assert task.observe_substep(vertical_yarn(0.02, -0.01), 0.001)
    assert task.contact["part"] == "arm"
    # the arm (along +x at y = z = 0) nearest the yarn now at x = 0.02, y = -0.01: its
    # surface point toward -y at z = 0 (a vertex row of the tube mesh lies there)
    np.testing.assert_allclose(task.contact["point"], [0.02, -R_WIRE, 0.0], atol=1e-9)


def test_nearest_surface_point_of_a_box():
    """A unit cube and a segment above its top face, tilted: the nearest point of the
    face is below the segment's lower end."""
    import trimesh
    cube = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    p = nearest_surface_point(cube, np.array([0.1, 0.2, 0.7]), np.array([0.3, -0.1, 1.5]))
    np.testing.assert_allclose(p, [0.1, 0.2, 0.5], atol=1e-12)


def test_nearest_surface_point_equals_the_search_over_all_triangles(hook, rng):
    """The pairs it leaves out cannot hold the nearest point: the same point as every
    sample against every triangle, on segments near and across both parts."""
    from trimesh.triangles import closest_point

    for k in range(40):
        mesh, line = hook.parts[("eye", "arm")[k % 2]], hook.centrelines[("eye", "arm")[k % 2]]
        a = line[rng.integers(len(line))] + rng.standard_normal(3) * 10.0 ** rng.uniform(-4, -2)
        b = a + rng.standard_normal(3) * 10.0 ** rng.uniform(-4, -1.8)
        pts = a + np.linspace(0.0, 1.0, 17)[:, None] * (b - a)
        queries = np.repeat(pts, len(mesh.triangles), axis=0)
        near = closest_point(np.tile(mesh.triangles, (17, 1, 1)), queries)
        best = near[np.argmin(((near - queries) ** 2).sum(axis=1))]
        np.testing.assert_allclose(nearest_surface_point(mesh, a, b), best, rtol=0, atol=1e-15)


def test_yarn_near_the_rim_is_not_in_the_eye(hook):
    """Inside the rim but closer to it than one yarn radius: not hooked (margin)."""
    task = PiecingTask(hook, R_YARN)
    yarn = vertical_yarn(0.0, R_IN - 0.5 * R_YARN)
    task.reset_episode(yarn)
    status = task.evaluate(yarn, 0.01)
    assert not status.in_eye and not status.success


def test_success_waits_for_the_minimum_time(hook):
    task = PiecingTask(hook, R_YARN, success_min_time=0.05)
    yarn = vertical_yarn(0.0, 0.0)
    task.reset_episode(yarn)
    assert not task.evaluate(yarn, 0.04).success
    assert task.evaluate(yarn, 0.05).success


def test_reward_terms_follow_their_formulas(hook):
    w = RewardWeights(progress=100.0, clearance=0.5, clearance_scale=0.002, contact=7.0,
                      success=3.0, control=0.2)
    task = PiecingTask(hook, R_YARN, w)
    far = vertical_yarn(0.0, 0.03)
    task.reset_episode(far)
    near = vertical_yarn(0.0, 0.0)
    task.observe_substep(vertical_yarn(0.0, 0.02), 0.005)
    task.observe_substep(near, 0.01)  # across the wire: contact
    status = task.evaluate(near, 0.01)
    a = np.array([0.1, -0.2, 0.3])
    terms = task.reward_terms(status, a)
    assert tuple(terms) == TERM_NAMES
    assert terms["progress"] == pytest.approx(100.0 * 0.03, rel=1e-9)
    assert terms["clearance"] == pytest.approx(-0.5)  # clearance 0 in this step
    assert terms["contact"] == -7.0
    assert terms["success"] == 0.0
    assert terms["control"] == pytest.approx(-0.2 * 0.14)
    # next step: no motion, no progress, no new contact
    task.observe_substep(near, 0.02)
    terms = task.reward_terms(task.evaluate(near, 0.02), np.zeros(3))
    assert terms["progress"] == 0.0 and terms["contact"] == 0.0


def test_success_and_clearance_terms(hook):
    task = PiecingTask(hook, R_YARN, RewardWeights(clearance_scale=0.01))
    yarn = vertical_yarn(0.0, 0.0)
    task.reset_episode(yarn)
    task.observe_substep(yarn, 0.01)
    terms = task.reward_terms(task.evaluate(yarn, 0.01), np.zeros(3))
    assert terms["success"] == RewardWeights().success
    c = R_IN - R_YARN  # clearance to the rim
    assert terms["clearance"] == pytest.approx(-0.1 * (1 - c / 0.01), rel=0.02)


def test_reward_weights_validation():
    assert RewardWeights.from_table(None) == RewardWeights()
    assert RewardWeights.from_table({"success": 5}).success == 5.0
    with pytest.raises(SceneError, match="env.reward.sucess.*did you mean 'success'"):
        RewardWeights.from_table({"sucess": 5})
    with pytest.raises(SceneError, match="env.reward.contact"):
        RewardWeights.from_table({"contact": -1.0})
    with pytest.raises(SceneError, match="clearance_scale"):
        RewardWeights.from_table({"clearance_scale": 0.0})
    with pytest.raises(SceneError, match="env.reward.progress"):
        RewardWeights.from_table({"progress": math.nan})
