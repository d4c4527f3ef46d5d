"""Yarn-hook contact: exact solids, swept (anti-tunnelling) test, clearance, eye crossing."""

from __future__ import annotations

import math

import fcl
import numpy as np
import pytest

from yarn_env.piecing.contact import (
    ContactChecker,
    ContactInputError,
    ContactReport,
    _segment_distances,
    crosses_eye,
    eye_crossing,
)
from yarn_env.piecing.hook import MESH_TOLERANCE, HookSpec, build_hook

SPEC = HookSpec()  # defaults: wire d = 1.8 mm, eye 8 mm, gap 3 mm opposite the arm, arm 40 mm
R_WIRE = 0.5 * SPEC.wire_diameter
R_EYE = 0.5 * SPEC.eye_diameter  # inner rim radius
R_CENTRE = R_EYE + R_WIRE  # wire centreline circle
# angle between the two wire-end centres (gap definition in yarn_env.piecing.hook)
ALPHA = 2.0 * math.asin((SPEC.gap + SPEC.wire_diameter) / (2.0 * R_CENTRE))
R_YARN = 2e-4
SAG = MESH_TOLERANCE * R_WIRE  # largest chord sagitta of the eye centreline polyline


@pytest.fixture(scope="module")
def hook():
    return build_hook(SPEC)


@pytest.fixture(scope="module", params=["compiled", "fcl"])
def checker(hook, request):
    return ContactChecker(hook, R_YARN, clearance_rtol=0.0, engine=request.param)


@pytest.fixture(scope="module")
def mesh_hook(tmp_path_factory):
    d = tmp_path_factory.mktemp("meshes")
    local = build_hook(SPEC)
    local.parts["eye"].export(d / "eye.stl")
    local.parts["arm"].export(d / "arm.stl")
    table = {"type": "mesh", "eye": "eye.stl", "arm": "arm.stl"}
    return build_hook(HookSpec.from_dict(table, base_dir=d))


def vertical_yarn(x: float, y: float, z0: float = -0.02, z1: float = 0.02, n: int = 17) -> np.ndarray:
    """Yarn samples along the eye normal (+z) through (x, y)."""
    z = np.linspace(z0, z1, n)
    return np.column_stack([np.full(n, x), np.full(n, y), z])


# --------------------------------------------------------------------------
# report shape and static contact
# --------------------------------------------------------------------------


def test_report_has_one_shape(checker):
    yarn = vertical_yarn(0.0, 0.0)
    rep = checker.check(yarn, yarn)
    assert isinstance(rep, ContactReport)
    for field in (rep.contact, rep.min_clearance, rep.first_sample):
        assert set(field) == {"eye", "arm"}
    assert rep.contact == {"eye": False, "arm": False}
    assert rep.first_sample == {"eye": None, "arm": None}
    assert not rep.any_contact
    assert checker.part_names == ("eye", "arm")


def test_yarn_through_eye_centre(checker):
    yarn = vertical_yarn(0.0, 0.0)
    rep = checker.check(yarn, yarn)
    assert not rep.any_contact
    # The capsule chain's chords pull the rim inward by at most the sagitta,
    # so the clearance lies in [R_eye - r_yarn - SAG, R_eye - r_yarn].
    c = rep.min_clearance["eye"]
    assert R_EYE - R_YARN - SAG - 1e-12 <= c <= R_EYE - R_YARN + 1e-12
    # arm starts on the wire centreline at R_centre along +x: nearest is its cap
    assert rep.min_clearance["arm"] == pytest.approx(R_EYE - R_YARN, abs=1e-12)


def test_yarn_touching_the_wire(checker):
    # at polar angle 90 deg (on the wire): the yarn overlaps the rim by r_yarn / 2
    y = R_EYE - 0.5 * R_YARN
    yarn = vertical_yarn(0.0, y)
    rep = checker.check(yarn, yarn)
    assert rep.contact == {"eye": True, "arm": False}
    assert rep.min_clearance["eye"] == 0.0
    # samples at z = -20 ... 20 mm step 2.5 mm: capsule 7 spans z in [-2.5, 0] mm and
    # touches the wire, which extends to |z| = r_wire
    assert rep.first_sample["eye"] == 7
    # just clear: the same yarn moved 2 r_yarn toward the centre
    yarn = vertical_yarn(0.0, R_EYE - 1.5 * R_YARN - SAG)
    assert not checker.check(yarn, yarn).any_contact


def test_yarn_through_arm_touches_arm_only(checker):
    yarn = vertical_yarn(R_CENTRE + 0.5 * SPEC.arm_length, 0.0)
    rep = checker.check(yarn, yarn)
    assert rep.contact == {"eye": False, "arm": True}
    assert rep.min_clearance["arm"] == 0.0
    assert rep.min_clearance["eye"] > 0.01


def test_capsule_inside_the_wire_is_contact(checker, hook, mesh_hook):
    # a thin yarn lying along the wire centreline around polar angle 90 deg,
    # wholly inside the solid wire (r_yarn = r_wire / 20)
    phi = np.linspace(math.radians(80), math.radians(100), 5)
    inside = np.column_stack([R_CENTRE * np.cos(phi), R_CENTRE * np.sin(phi), np.zeros_like(phi)])
    for h in (hook, mesh_hook):
        thin = ContactChecker(h, R_WIRE / 20)
        rep = thin.check(inside, inside)
        assert rep.contact["eye"], h.spec.is_mesh
        assert rep.min_clearance["eye"] == 0.0
        assert rep.first_sample["eye"] == 0
        assert not rep.contact["arm"]


def test_mesh_hook_matches_parametric(mesh_hook):
    mesh_checker = ContactChecker(mesh_hook, R_YARN, clearance_rtol=0.0)
    yarn = vertical_yarn(0.0, 0.0)
    rep = mesh_checker.check(yarn, yarn)
    assert not rep.any_contact
    # the mesh's inner faces dip inward by at most (R_eye)(1 - cos(theta/2)) < SAG
    assert R_EYE - R_YARN - SAG <= rep.min_clearance["eye"] <= R_EYE - R_YARN + 1e-12
    touching = vertical_yarn(0.0, R_EYE - 0.5 * R_YARN)
    rep = mesh_checker.check(touching, touching)
    assert rep.contact == {"eye": True, "arm": False}
    arm = vertical_yarn(R_CENTRE + 0.5 * SPEC.arm_length, 0.0)
    assert mesh_checker.check(arm, arm).contact == {"eye": False, "arm": True}


def test_gap_lets_a_yarn_of_gap_diameter_through(hook):
    # The narrowest point of the gap is the midpoint of the chord between the
    # two wire-end centres, at R cos(alpha / 2) along the gap direction (-x);
    # its distance to either end centre is R sin(alpha / 2) = (gap + d) / 2,
    # so a yarn of radius just below gap / 2 passes and one just above touches.
    x = -R_CENTRE * math.cos(ALPHA / 2)
    yarn = vertical_yarn(x, 0.0)
    small = ContactChecker(hook, 0.5 * SPEC.gap * (1 - 1e-3), clearance_rtol=0.0)
    rep = small.check(yarn, yarn)
    assert not rep.any_contact
    assert rep.min_clearance["eye"] == pytest.approx(0.5 * SPEC.gap * 1e-3, rel=1e-6)
    big = ContactChecker(hook, 0.5 * SPEC.gap * (1 + 1e-3))
    assert big.check(yarn, yarn).contact["eye"]


# --------------------------------------------------------------------------
# swept test
# --------------------------------------------------------------------------

DT = 1e-3  # s between checks
SPEED = 5.0  # m/s across the wire: 5 mm per check, wire diameter 1.8 mm


def _crossing(z0: float) -> tuple[np.ndarray, np.ndarray]:
    """Short yarn along +z at polar angle 90 deg, moving radially across the wire."""
    step = SPEED * DT
    before = vertical_yarn(0.0, R_CENTRE - 0.5 * step, z0, z0 + 0.004, 3)
    after = vertical_yarn(0.0, R_CENTRE + 0.5 * step, z0, z0 + 0.004, 3)
    return before, after


def test_tunnelling_through_the_wire_is_caught(checker):
    before, after = _crossing(-0.002)
    # both end states are clear of the wire (2.5 mm from its centreline)
    for state in (before, after):
        rep = checker.check(state, state)
        assert not rep.any_contact
        assert rep.min_clearance["eye"] > 0.5 * SPEED * DT - R_WIRE - R_YARN - SAG - 1e-12
    rep = checker.check(before, after)
    assert rep.contact["eye"] and not rep.contact["arm"]
    assert rep.first_sample["eye"] == 0  # capsule 0 spans z in [-2, 0] mm
    assert rep.min_clearance["eye"] > 0.0  # clearance is that of the end state


def test_motion_beside_the_wire_is_clear(checker):
    # same motion, yarn lifted so its lowest point passes 0.1 mm above the wire
    before, after = _crossing(R_WIRE + R_YARN + 1e-4)
    rep = checker.check(before, after)
    assert not rep.any_contact
    assert rep.min_clearance["eye"] > 0.0


@pytest.mark.parametrize("engine", ["compiled", "fcl"])
def test_sweep_guarantee_against_dense_sampling(hook, engine):
    """Contact of the shrunk yarn at any sampled instant implies a reported contact."""
    tol = 0.1
    swept = ContactChecker(hook, R_YARN, sweep_tolerance=tol, engine=engine)
    shrunk = ContactChecker(hook, (1 - tol) * R_YARN)
    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(25):
        centre = rng.uniform(-0.006, 0.006, 3) * [1, 1, 0.3]
        a = centre + rng.normal(0, 0.002, 3)
        b = a + rng.normal(0, 0.003, 3)
        prev = np.linspace(a, b, 4)
        now = prev + rng.normal(0, 0.004, 3) + rng.normal(0, 0.0005, (4, 3))
        rep = swept.check(prev, now)
        states = (prev + t * (now - prev) for t in np.linspace(0, 1, 41))
        dense = [shrunk.check(x, x).contact for x in states]
        for part in ("eye", "arm"):
            if any(d[part] for d in dense):
                hits += 1
                assert rep.contact[part]
    assert hits >= 3  # the sample really exercises contacts


# --------------------------------------------------------------------------
# clearance accuracy
# --------------------------------------------------------------------------


def _fcl_capsule(p: np.ndarray, q: np.ndarray, r: float) -> fcl.CollisionObject:
    d = q - p
    length = float(np.linalg.norm(d))
    u = d / length
    quat = np.array([1 + u[2], -u[1], u[0], 0.0])
    quat = quat / np.linalg.norm(quat) if quat[0] > 1e-9 else np.array([0.0, 1.0, 0.0, 0.0])
    return fcl.CollisionObject(fcl.Capsule(r, length), fcl.Transform(quat, 0.5 * (p + q)))


def _brute_clearance(hook, yarn: np.ndarray, part: str) -> float:
    """All-pairs fcl capsule distances, independent of the checker's pruning."""
    line = hook.centrelines[part]
    hook_caps = [_fcl_capsule(p, q, R_WIRE) for p, q in zip(line[:-1], line[1:])]
    best = math.inf
    for p, q in zip(yarn[:-1], yarn[1:]):
        y = _fcl_capsule(p, q, R_YARN)
        for h in hook_caps:
            best = min(best, fcl.distance(y, h, fcl.DistanceRequest(), fcl.DistanceResult()))
    return max(best, 0.0)


@pytest.mark.parametrize("engine", ["compiled", "fcl"])
def test_clearance_matches_brute_force(hook, engine):
    exact = ContactChecker(hook, R_YARN, clearance_rtol=0.0, clearance_horizon=math.inf, engine=engine)
    default = ContactChecker(hook, R_YARN, engine=engine)
    rng = np.random.default_rng(3)
    for _ in range(6):
        a = rng.uniform(-0.008, 0.008, 3)
        yarn = a + np.cumsum(rng.normal(0, 0.002, (12, 3)), axis=0)
        for part in ("eye", "arm"):
            d = _brute_clearance(hook, yarn, part)
            assert exact.check(yarn, yarn).min_clearance[part] == pytest.approx(d, abs=1e-12)
            c = default.check(yarn, yarn).min_clearance[part]
            if d < default.clearance_horizon:
                assert (1 - default.clearance_rtol) * d - 1e-12 <= c <= d + 1e-12
            else:
                assert (1 - default.clearance_rtol) * default.clearance_horizon <= c <= d + 1e-12


def test_far_clearance_is_a_lower_bound(hook):
    default = ContactChecker(hook, R_YARN)
    yarn = vertical_yarn(0.2, 0.1, -0.05, 0.05, 41)
    rep = default.check(yarn, yarn)
    for part in ("eye", "arm"):
        d = _brute_clearance(hook, yarn, part)
        assert default.clearance_horizon <= rep.min_clearance[part] <= d


def test_segment_kernel_matches_fcl():
    rng = np.random.default_rng(11)
    n = 300
    p1, q1, p2, q2 = (rng.normal(0, 0.01, (n, 3)) for _ in range(4))
    q2[:50] = p2[:50] + 0.7 * (q1[:50] - p1[:50])  # parallel
    q2[50:100] = p2[50:100] - 1.3 * (q1[50:100] - p1[50:100])  # anti-parallel
    d = _segment_distances(p1, q1 - p1, p2, q2 - p2)
    for i in range(n):
        c1, c2 = _fcl_capsule(p1[i], q1[i], 1e-4), _fcl_capsule(p2[i], q2[i], 1e-4)
        ref = fcl.distance(c1, c2, fcl.DistanceRequest(), fcl.DistanceResult())
        assert d[i] - 2e-4 == pytest.approx(ref, abs=1e-12)


# --------------------------------------------------------------------------
# eye crossing
# --------------------------------------------------------------------------


def test_crosses_eye(hook):
    through = vertical_yarn(0.001, 0.0)
    assert crosses_eye(hook, through)
    hit = eye_crossing(hook, through)
    assert hit.point == pytest.approx([0.001, 0.0, 0.0], abs=1e-15)
    assert hit.radial_distance == pytest.approx(0.001)
    assert hit.direction == 1
    assert eye_crossing(hook, through[::-1]).direction == -1
    # outside the rim, beyond the wire
    assert not crosses_eye(hook, vertical_yarn(0.0, R_CENTRE + 2 * R_WIRE))
    # through the gap (at -x) on the centreline circle: outside the inner rim
    assert not crosses_eye(hook, vertical_yarn(-R_CENTRE, 0.0))
    # in the gap direction but inside the rim: through the eye
    assert crosses_eye(hook, vertical_yarn(-(R_EYE - 2 * R_YARN), 0.0))
    # the margin shrinks the disc
    edge = vertical_yarn(0.0, R_EYE - 0.5 * R_YARN)
    assert crosses_eye(hook, edge)
    assert not crosses_eye(hook, edge, margin=R_YARN)
    # a yarn in the eye plane never crosses it
    flat = np.array([[-0.001, 0.0, 0.0], [0.001, 0.0, 0.0]])
    assert eye_crossing(hook, flat) is None


def test_crossing_on_a_tilted_hook():
    n = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    h = build_hook(HookSpec(position=(0.1, 0.0, 0.0), normal=tuple(n), arm_direction=(1.0, 0.0, 0.0)))
    line = np.array([0.1, 0.0, 0.0]) + np.outer(np.linspace(-0.01, 0.01, 5), n)
    assert crosses_eye(h, line)
    assert not crosses_eye(h, line + [0.0, 0.0, 0.0] + 2 * R_CENTRE * np.array([1.0, 0.0, 0.0]))


# --------------------------------------------------------------------------
# input validation
# --------------------------------------------------------------------------


def test_bad_inputs_name_the_argument(hook, checker):
    good = vertical_yarn(0.0, 0.0)
    with pytest.raises(ContactInputError, match="p_now"):
        checker.check(good, good[:-1])
    with pytest.raises(ContactInputError, match="p_prev"):
        checker.check(good[:, :2], good)
    bad = good.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ContactInputError, match="p_now"):
        checker.check(good, bad)
    with pytest.raises(ContactInputError, match="p_prev"):
        checker.check(bad, good)
    with pytest.raises(ContactInputError, match="yarn_radius"):
        ContactChecker(hook, 0.0)
    with pytest.raises(ContactInputError, match="sweep_tolerance"):
        ContactChecker(hook, R_YARN, sweep_tolerance=1.0)
    with pytest.raises(ContactInputError, match="margin"):
        crosses_eye(hook, good, margin=R_EYE)
    with pytest.raises(ContactInputError, match="points"):
        crosses_eye(hook, good[:1])
