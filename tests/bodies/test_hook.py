"""Guide-hook geometry: mesh quality, geometric definitions, spec validation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from yarn_env.piecing.hook import MESH_TOLERANCE, HookSpec, HookSpecError, build_hook

TOL = MESH_TOLERANCE  # polygon deviation from the true tube, fraction of the wire radius

SPEC = HookSpec()  # defaults: d = 1.8 mm, eye 8 mm, gap 3 mm at 180 deg, arm 40 mm
R_WIRE = 0.5 * SPEC.wire_diameter
R_CENTRE = 0.5 * (SPEC.eye_diameter + SPEC.wire_diameter)  # wire centreline circle
# angle between the two wire-end centres (gap definition in yarn_env.piecing.hook)
ALPHA = 2.0 * math.asin((SPEC.gap + SPEC.wire_diameter) / (2.0 * R_CENTRE))


def _tilted_spec(**kw: object) -> HookSpec:
    n = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    return HookSpec(position=(0.1, -0.2, 0.3), normal=tuple(n), arm_direction=(1.0, 0.0, 0.0), **kw)


@pytest.fixture(scope="module")
def hook():
    return build_hook(SPEC)


@pytest.fixture(scope="module")
def tilted():
    return build_hook(_tilted_spec())


# --------------------------------------------------------------------------
# meshes
# --------------------------------------------------------------------------


def test_parts_are_exactly_eye_and_arm_and_watertight(hook, tilted):
    for h in (hook, tilted):
        assert set(h.parts) == {"eye", "arm"}
        for mesh in h.parts.values():
            assert mesh.is_watertight
            assert mesh.is_winding_consistent
            assert mesh.volume > 0.0  # outward normals


def test_mesh_volumes_match_tube_volume(hook):
    # true solids: tube (pi r^2 * centreline length) plus two hemispherical caps
    caps = 4.0 / 3.0 * math.pi * R_WIRE**3
    v_eye = math.pi * R_WIRE**2 * R_CENTRE * (2.0 * math.pi - ALPHA) + caps
    v_arm = math.pi * R_WIRE**2 * SPEC.arm_length + caps
    # All vertices lie on the true surface; the cross-section polygon and the
    # centreline chords each deviate inward by at most TOL * r, so the mesh lies
    # between the tubes of radius r (1 - 2 TOL) and r:
    # (1 - 2 TOL)^2 <= V_mesh / V_true <= 1.
    for mesh, v_true in ((hook.parts["eye"], v_eye), (hook.parts["arm"], v_arm)):
        ratio = mesh.volume / v_true
        assert (1.0 - 2.0 * TOL) ** 2 <= ratio <= 1.0


def test_eye_inner_radius_from_vertices(hook, tilted):
    for h in (hook, tilted):
        v = h.parts["eye"].vertices - h.eye.centre
        axial = v @ h.eye.normal
        radial = np.linalg.norm(v - np.outer(axial, h.eye.normal), axis=1)
        # the cross-section polygon has a vertex pointing exactly at the centre,
        # so the innermost vertices sit at R - r = eye_diameter / 2 (to rounding)
        assert radial.min() == pytest.approx(0.5 * SPEC.eye_diameter, abs=1e-12)
        assert h.eye.inner_radius == 0.5 * SPEC.eye_diameter
        # the eye stays within one wire radius of its plane
        assert np.abs(axial).max() <= R_WIRE * (1 + 1e-12)


def test_gap_is_open_and_centred(hook):
    e = hook.eye
    phi_gap = math.radians(SPEC.gap_angle_deg)
    # wire covers [start, end]; the gap is centred on gap_angle_deg
    start, end = e.wire_span
    assert end - start == pytest.approx(2.0 * math.pi - ALPHA)
    gap_centre = 0.5 * (start + end) + math.pi
    assert math.remainder(gap_centre - phi_gap, 2.0 * math.pi) == pytest.approx(0.0, abs=1e-12)
    # the gap centre on the centreline circle is outside both meshes: its
    # distance to the wire is the chord to the end-cap centres minus r,
    # 2 R sin(alpha / 4) - r, which is >= gap / 2; vertices lie on the true
    # surface so none can be closer
    y_axis = np.cross(e.normal, e.arm_direction)
    g = e.centre + R_CENTRE * (math.cos(phi_gap) * e.arm_direction + math.sin(phi_gap) * y_axis)
    expected = 2.0 * R_CENTRE * math.sin(ALPHA / 4.0) - R_WIRE
    assert expected >= 0.5 * SPEC.gap
    d_eye = np.linalg.norm(hook.parts["eye"].vertices - g, axis=1).min()
    assert d_eye >= expected - 1e-12
    assert d_eye == pytest.approx(expected, rel=TOL)  # the end-cap pole is a vertex near it
    d_arm = np.linalg.norm(hook.parts["arm"].vertices - g, axis=1).min()
    assert d_arm > 0.5 * SPEC.gap


def test_centrelines_and_arm_attachment(hook):
    eye_line = hook.centrelines["eye"]
    arm_line = hook.centrelines["arm"]
    assert np.allclose(np.linalg.norm(eye_line, axis=1), R_CENTRE)
    # chord sagitta R (1 - cos(theta / 2)) <= TOL * r
    theta = (2.0 * math.pi - ALPHA) / (len(eye_line) - 1)
    assert R_CENTRE * (1.0 - math.cos(theta / 2.0)) <= TOL * R_WIRE
    # the arm runs radially from the wire centreline along arm_direction
    assert np.allclose(arm_line, [[R_CENTRE, 0, 0], [R_CENTRE + SPEC.arm_length, 0, 0]])
    lo, hi = hook.parts["arm"].bounds
    assert hi[0] == pytest.approx(R_CENTRE + SPEC.arm_length + R_WIRE)
    assert hook.wire_radius == R_WIRE


def test_pose_is_applied(tilted):
    spec = tilted.spec
    assert np.allclose(tilted.eye.centre, spec.position)
    root = np.asarray(spec.position) + R_CENTRE * np.array([1.0, 0, 0])
    assert np.allclose(tilted.centrelines["arm"][0], root)
    # eye centreline lies in the plane through position perpendicular to normal
    rel = tilted.centrelines["eye"] - spec.position
    assert np.abs(rel @ np.asarray(spec.normal)).max() < 1e-15


def test_gap_angle_moves_the_gap():
    h = build_hook(HookSpec(gap_angle_deg=90.0))
    start, end = h.eye.wire_span
    gap_centre = 0.5 * (start + end) + math.pi
    assert math.remainder(gap_centre - math.pi / 2, 2 * math.pi) == pytest.approx(0, abs=1e-12)


# --------------------------------------------------------------------------
# spec validation
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"wire_diameter": 0.0}, "wire_diameter"),
        ({"wire_diameter": -1e-3}, "wire_diameter"),
        ({"wire_diameter": float("nan")}, "wire_diameter"),
        ({"wire_diameter": "1mm"}, "wire_diameter"),
        ({"eye_diameter": 0.001}, "eye_diameter"),  # smaller than the 1.8 mm wire
        ({"eye_diameter": float("inf")}, "eye_diameter"),
        ({"gap": 0.0}, "gap"),
        ({"gap": 0.008}, "gap"),  # not below the eye diameter
        ({"arm_length": 0.0}, "arm_length"),
        ({"gap_angle_deg": 20.0}, "gap_angle_deg"),  # gap would reach the arm
        ({"gap_angle_deg": True}, "gap_angle_deg"),
        ({"normal": (0.0, 0.0, 0.0)}, "normal"),
        ({"normal": (0.0, 0.0)}, "normal"),
        ({"position": (0.0, float("nan"), 0.0)}, "position"),
        ({"arm_direction": (1.0, 0.0, 0.01)}, "arm_direction"),
        ({"mesh_eye": "eye.stl"}, "mesh_arm"),
    ],
)
def test_bad_spec_names_the_field(kwargs, field):
    with pytest.raises(HookSpecError) as info:
        HookSpec(**kwargs)
    assert info.value.field == field
    assert field in str(info.value)
    assert isinstance(info.value, ValueError)


def test_arm_direction_nearly_perpendicular_is_cleaned():
    s = HookSpec(arm_direction=(1.0, 0.0, 5e-7))
    assert s.arm_direction == pytest.approx((1.0, 0.0, 0.0), abs=1e-15)
    assert np.dot(s.arm_direction, s.normal) == 0.0


def test_gap_arm_limit_is_the_documented_one():
    # the arm must be at least one wire diameter (chord) from each wire end
    limit = math.degrees(ALPHA / 2 + 2 * math.asin(SPEC.wire_diameter / (2 * R_CENTRE)))
    assert SPEC.min_gap_arm_separation_deg == pytest.approx(limit)
    HookSpec(gap_angle_deg=limit + 1e-6)
    HookSpec(gap_angle_deg=-(limit + 1e-6))
    with pytest.raises(HookSpecError, match="gap_angle_deg"):
        HookSpec(gap_angle_deg=360.0 - (limit - 1e-3))


# --------------------------------------------------------------------------
# scene tables
# --------------------------------------------------------------------------


def test_from_dict_pigtail():
    s = HookSpec.from_dict(
        {
            "type": "pigtail",
            "wire_diameter": 0.002,
            "eye_diameter": 0.01,
            "gap": 0.004,
            "gap_angle_deg": 180,
            "arm_length": 0.05,
            "position": [0.0, 0.1, 0.2],
            "normal": [0, 0, 2],
            "arm_direction": [0, 1, 0],
        }
    )
    assert s.wire_diameter == 0.002 and s.gap_angle_deg == 180.0
    assert s.normal == (0.0, 0.0, 1.0)
    assert s.arm_direction == (0.0, 1.0, 0.0)
    assert HookSpec.from_dict({}) == HookSpec()


def test_from_dict_unknown_key_suggests():
    with pytest.raises(HookSpecError) as info:
        HookSpec.from_dict({"type": "pigtail", "wire_diamter": 0.002})
    msg = str(info.value)
    assert info.value.field == "wire_diamter"
    assert "did you mean 'wire_diameter'" in msg
    assert "arm_length" in msg  # lists the allowed keys


def test_from_dict_key_of_other_type():
    with pytest.raises(HookSpecError, match="only used by type='mesh'"):
        HookSpec.from_dict({"eye": "eye.stl"})
    with pytest.raises(HookSpecError, match="type"):
        HookSpec.from_dict({"type": "spiral"})


@pytest.mark.parametrize(
    ("table", "field"),
    [
        ({"gap": "3mm"}, "gap"),
        ({"position": [0, 0]}, "position"),
        ({"position": "origin"}, "position"),
        ({"normal": [0, 0, "z"]}, "normal"),
        ({"arm_length": -0.01}, "arm_length"),
    ],
)
def test_from_dict_bad_values(table, field):
    with pytest.raises(HookSpecError) as info:
        HookSpec.from_dict(table)
    assert info.value.field == field


def _write_meshes(directory: Path) -> None:
    local = build_hook(HookSpec())
    local.parts["eye"].export(directory / "eye.stl")
    local.parts["arm"].export(directory / "arm.stl")


def test_from_dict_mesh_resolves_relative_paths(tmp_path):
    _write_meshes(tmp_path)
    table = {"type": "mesh", "eye": "eye.stl", "arm": "arm.stl", "position": [1.0, 0.0, 0.0]}
    spec = HookSpec.from_dict(table, base_dir=tmp_path)
    assert spec.is_mesh and spec.mesh_eye == tmp_path / "eye.stl"
    h = build_hook(spec)
    assert set(h.parts) == {"eye", "arm"}
    assert h.centrelines is None and h.wire_radius is None
    assert h.parts["eye"].is_watertight
    # translated into the world frame
    assert h.parts["eye"].bounds.mean(axis=0)[0] == pytest.approx(1.0, abs=1e-3)
    assert h.eye.inner_radius == 0.5 * spec.eye_diameter


def test_from_dict_mesh_missing_file(tmp_path):
    _write_meshes(tmp_path)
    with pytest.raises(HookSpecError) as info:
        HookSpec.from_dict({"type": "mesh", "eye": "eye.stl", "arm": "nope.stl"}, base_dir=tmp_path)
    assert info.value.field == "arm"  # the table key
    assert "nope.stl" in str(info.value)
    with pytest.raises(HookSpecError, match="'arm'"):
        HookSpec.from_dict({"type": "mesh", "eye": "eye.stl"}, base_dir=tmp_path)
    with pytest.raises(HookSpecError, match="wire_diameter"):
        table = {"type": "mesh", "eye": "eye.stl", "arm": "arm.stl", "wire_diameter": 0.001}
        HookSpec.from_dict(table, base_dir=tmp_path)


def test_open_mesh_warns(tmp_path, caplog):
    _write_meshes(tmp_path)
    mesh = trimesh.load(tmp_path / "arm.stl")
    holed = trimesh.Trimesh(mesh.vertices, mesh.faces[1:], process=False)
    holed.export(tmp_path / "arm_open.stl")
    spec = HookSpec(mesh_eye=tmp_path / "eye.stl", mesh_arm=tmp_path / "arm_open.stl")
    with caplog.at_level("WARNING", logger="yarn_env.piecing.hook"):
        build_hook(spec)
    assert "not watertight" in caplog.text


# ----------------------------------------------------------------------------
# the hook pose bounded like the yarn start
# ----------------------------------------------------------------------------

def test_hook_position_is_bounded_like_the_yarn_start():
    import gymnasium as gym

    import yarn_env  # noqa: F401  (registers the env)
    from yarn_env.errors import SceneError
    with pytest.raises(SceneError, match=r"hook\.position.*100"):
        gym.make("yarn_env/YarnPiecing-v0", overrides=["hook.position=[1e160,0,0]"])
