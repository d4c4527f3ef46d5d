"""Rigid bodies: ``[[bodies]]`` specs and their errors, the packed geometry, and the signed
distance kernel against closed forms and trimesh."""
from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from yarn_env.bodies import distance_kernels as dk
from yarn_env.bodies.geometry import pack
from yarn_env.bodies.spec import BodySpec, parse_bodies
from yarn_env.errors import SceneError
from yarn_env.scene import parse_scene


def _signed(P, i, pts):
    return np.array([dk_signed(P, i, *p) for p in pts])


def dk_signed(P, i, x, y, z):
    """The kernel through a compiled trampoline (it has no Python entry point)."""
    return _TRAMPOLINE(P, i, x, y, z)


def _make_trampoline():
    from numba import njit

    @njit
    def call(P, i, x, y, z):
        return dk.signed_distance(P, i, x, y, z)
    return call


_TRAMPOLINE = _make_trampoline()

RNG = np.random.default_rng(7)
POINTS = RNG.uniform(-0.03, 0.03, size=(300, 3))


def test_capsule_and_cylinder_distances():
    cap = BodySpec(name="c", shape="capsule", radius=0.004, length=0.02, center=(0.0, 0.0, 0.0),
                   axis=(0.0, 0.0, 1.0))
    cyl = BodySpec(name="d", shape="cylinder", radius=0.004, length=0.02, center=(0.0, 0.0, 0.0),
                   axis=(0.0, 0.0, 1.0))
    geo = pack([cap, cyl])
    for p in POINTS:
        phi, *n, kappa, side = dk_signed(geo.P, 0, *p)
        zc = np.clip(p[2], -0.01, 0.01)
        d = np.linalg.norm(p - [0.0, 0.0, zc])
        assert phi == pytest.approx(d - 0.004, abs=1e-14)
        np.testing.assert_allclose(np.asarray(n) * d, p - [0, 0, zc], atol=1e-14)
        # the solid cylinder: the exact signed distance of a capped cylinder
        phi, *n, kappa, side = dk_signed(geo.P, 1, *p)
        dr, dh = math.hypot(p[0], p[1]) - 0.004, abs(p[2]) - 0.01
        exact = (math.hypot(max(dr, 0.0), max(dh, 0.0)) + min(max(dr, dh), 0.0))
        assert phi == pytest.approx(exact, abs=1e-14)
        assert np.linalg.norm(n) == pytest.approx(1.0)


def test_box_plane_and_triangle_distances():
    box = BodySpec(name="b", shape="box", center=(0.001, 0.0, 0.0), size=(0.01, 0.02, 0.03),
                   axis=(0.0, 0.0, 1.0), x_axis=(1.0, 0.0, 0.0))
    plane = BodySpec(name="p", shape="plane", point=(0.0, 0.0, 0.002), normal=(0.0, 0.0, 1.0))
    geo = pack([box, plane])
    half = np.array([0.005, 0.01, 0.015])
    for p in POINTS:
        qq = np.abs(p - [0.001, 0.0, 0.0]) - half        # the box's exact signed distance
        exact = np.linalg.norm(np.maximum(qq, 0.0)) + min(qq.max(), 0.0)
        assert dk_signed(geo.P, 0, *p)[0] == pytest.approx(exact, abs=1e-14)
        assert dk_signed(geo.P, 1, *p)[0] == pytest.approx(p[2] - 0.002, abs=1e-15)
    mesh = trimesh.creation.box(extents=(0.01, 0.02, 0.03))
    mesh.apply_translation((0.001, 0.0, 0.0))
    from trimesh.triangles import closest_point
    tri = np.asarray(mesh.triangles)
    dist = np.array([np.linalg.norm(closest_point(tri, np.repeat(p[None], len(tri), 0)) - p,
                                    axis=1).min() for p in POINTS[:60]])
    # triangles: a shell, the unsigned distance to the surface
    tri_geo = pack([], None)
    from yarn_env.bodies.geometry import Geometry, _triangle_rows
    rows = np.array(_triangle_rows(np.asarray(mesh.triangles), 0, 0.3))
    tri_geo = Geometry(rows, ("m",))
    for p, d in zip(POINTS[:60], dist[:60]):
        phis = [dk_signed(tri_geo.P, i, *p)[0] for i in range(len(rows))]
        assert min(phis) == pytest.approx(d, abs=1e-12)


def test_hook_is_two_capsule_chains():
    from yarn_env.bodies.load import scene_geometry
    from yarn_env.scene import load_scene
    scene = load_scene("paper_piecing")
    geo = scene_geometry(scene, 0.3)
    assert geo.names == ("hook.eye", "hook.arm")
    assert set(np.unique(geo.P[:, 0])) == {dk.CAPSULE}
    assert np.allclose(geo.P[:, 14], 0.0009)          # the 1.8 mm wire's radius


BASE = {"yarn": {"length": 0.1, "diameter": 0.00066, "linear_density": 3.2e-4, "E_L": 2.4e8},
        "effects": {"contact": {}}}


@pytest.mark.parametrize("bodies, field", [
    ([{"name": "a", "shape": "sphere"}], "bodies[0].shape"),
    ([{"shape": "plane"}], "bodies[0].name"),
    ([{"name": "a", "shape": "cylinder", "length": 0.1, "center": [0, 0, 0], "axis": [0, 0, 1]}],
     "bodies.a.radius"),
    ([{"name": "a", "shape": "cylinder", "radius": -1, "length": 0.1, "center": [0, 0, 0],
       "axis": [0, 0, 1]}], "bodies.a.radius"),
    ([{"name": "a", "shape": "plane", "point": [0, 0, 0], "normal": [0, 0, 0]}],
     "bodies.a.normal"),
    ([{"name": "a", "shape": "box", "center": [0, 0, 0], "size": [0.1, 0, 0.1]}],
     "bodies.a.size"),
    ([{"name": "a", "shape": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "radius": 1}],
     "bodies.a.radius"),
    ([{"name": "a", "shape": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]},
      {"name": "a", "shape": "plane", "point": [0, 0, 1], "normal": [0, 0, 1]}], "bodies.a.name"),
    ([{"name": "hook.eye", "shape": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]}],
     "bodies.hook.eye.name"),
    ([{"name": "m", "shape": "mesh", "file": "no_such_file.stl"}], "bodies.m.file"),
    ([{"name": "a", "shape": "plane", "point": [0, 0, 0], "normal": [0, 0, 1],
       "friction": 9.0}], "bodies.a.friction"),
])
def test_bad_bodies_name_the_field(bodies, field):
    with pytest.raises(SceneError) as err:
        parse_scene({**BASE, "bodies": bodies})
    assert err.value.field == field


def test_contact_needs_a_body_and_the_implicit_integrator():
    with pytest.raises(SceneError) as err:
        parse_scene(BASE)
    assert err.value.field == "effects.contact"
    plane = [{"name": "floor", "shape": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]}]
    with pytest.raises(SceneError) as err:
        parse_scene({**BASE, "bodies": plane, "solver": {"integrator": "rk45"}})
    assert err.value.field == "solver.integrator"
    scene = parse_scene({**BASE, "bodies": plane})
    assert [b.name for b in scene.bodies] == ["floor"]


def test_bodies_without_contact_build_nothing():
    """Bodies in a scene without effects.contact: no contact term, nothing compiled for it."""
    from yarn_env.physics.model import build_model
    plane = [{"name": "floor", "shape": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]}]
    model = build_model(parse_scene({"yarn": BASE["yarn"], "bodies": plane}))
    assert "contact" not in [t.name for t in model.terms]


def test_parse_bodies_accepts_none_and_refuses_a_table():
    assert parse_bodies(None) == ()
    with pytest.raises(SceneError):
        parse_bodies({"name": "a"})
