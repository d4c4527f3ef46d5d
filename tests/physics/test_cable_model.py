"""The cable element through the whole simulator: statics, dynamics, the environment.

References: the inextensible heavy elastica (a shooting solution,
:func:`tests.physics.test_cable.elastica_tip`), and each scene's own converged answer on a
fine mesh (the targets of the element: 8 elements within 3 mm of Case 1's converged
motion with its viscosity, Case 2 within 5 mm of its 128-element reference, Table 3
hooking at every mesh with the eye clearance moving by less than 0.3 mm).
"""
import numpy as np
import pytest

from yarn_env.tools.bench import variant
from yarn_env.physics.model import build_model
from yarn_env.tools.replay import replay
from yarn_env.scene import load_scene
from yarn_env.runtime.simulate import simulate
from yarn_env.solvers.static import solve_static

from .test_cable import CASE1, CASE2, elastica_tip


def _static_tip(yarn, n_el, theta_deg):
    """Tip of the cantilever scene (the default element) with ``yarn``'s properties,
    clamped ``theta_deg`` below +x, from ``solve_static``."""
    c, s = float(np.cos(np.radians(theta_deg))), float(-np.sin(np.radians(theta_deg)))
    sc = load_scene("scenes/cantilever.toml", [
        f"yarn.length={yarn.L!r}", f"yarn.diameter={yarn.d!r}", f"yarn.E_L={yarn.E!r}",
        f"yarn.linear_density={yarn.rho!r}", f"model.elements={n_el}",
        f"yarn.direction=[{c!r}, 0.0, {s!r}]"])
    m = build_model(sc)
    assert m.element.name == "cable"
    return m.positions(solve_static(sc, m).q)[-1]


@pytest.mark.parametrize("yarn,theta", [(CASE1, 0.0), (CASE1, 30.0), (CASE2, 0.0)],
                         ids=["case1", "case1-inclined", "case2"])
def test_heavy_elastica_through_the_static_solver(yarn, theta):
    """``yarn-env static`` on the default element (the cable): the tip of the heavy
    elastica within 2 mm at 8 elements and 1 mm at 16 (the element's targets;
    measured 0.64 / 0.04 mm for Case 1 horizontal)."""
    x, z = elastica_tip(yarn, theta)
    for n_el, tol in ((8, 2e-3), (16, 1e-3)):
        tip = _static_tip(yarn, n_el, theta)
        assert np.hypot(tip[0] - x, tip[2] - z) < tol, (n_el, tip, (x, z))


def _end(scene, *overrides, drop=()):
    tr = simulate(variant(load_scene(scene), list(overrides), drop), progress=False)
    return tr.snapshots[-1]


def test_case1_with_its_viscosity_is_accurate_at_8_elements():
    """Case 1 (paper_drop.toml, continuum viscosity): the node positions at 0.6 s with
    8 elements within 3 mm of 32 (the 32-element answer moves by < 0.1 mm to 64)."""
    coarse = _end("scenes/paper_drop.toml")
    fine = _end("scenes/paper_drop.toml", "model.elements=32")[::4]
    assert np.max(np.linalg.norm(coarse - fine, axis=1)) < 3e-3


def test_case1_without_viscosity_at_16_elements():
    """Case 1 with no viscosity (the yarn whips): 16 elements within 10 mm of 64."""
    a = _end("scenes/paper_drop.toml", "model.elements=16", drop=["viscosity"])
    b = _end("scenes/paper_drop.toml", "model.elements=64", drop=["viscosity"])[::4]
    assert np.max(np.linalg.norm(a - b, axis=1)) < 10e-3


def test_case2_is_accurate_at_8_elements():
    """Case 2 (paper_piecing.toml) on the cable element: 8 elements within 5 mm of its own
    128-element answer (its vector rate converges early because it damps the whip; the rod
    against the paper's element converged: tests/physics/test_rod.py)."""
    cable = 'model.element="cable"'
    coarse = _end("scenes/paper_piecing.toml", cable)
    fine = _end("scenes/paper_piecing.toml", cable, "model.elements=128")[::16]
    assert np.max(np.linalg.norm(coarse - fine, axis=1)) < 5e-3


def test_table3_hooks_at_every_mesh():
    """The hook was placed on the converged motion (the rod's): Table 3 hooks with 8, 16
    and 32 elements, its eye clearance moving by less than 0.35 mm (1.33 / 1.63 / 1.49 mm),
    and the late schedule misses the eye at each."""
    clear = []
    for n in (8, 16, 32):
        res = replay("scenes/paper_piecing.toml", "table3", [f"model.elements={n}"])
        assert res["success"] and res["contact"] is None, (n, res)
        clear.append(res["min_clearance_m"]["eye"])
        late = replay("scenes/paper_piecing.toml", "table3_late", [f"model.elements={n}"])
        assert not late["success"], (n, late)
    assert max(clear) - min(clear) < 0.35e-3, clear


def test_bending_rate_reading():
    """``effects.viscosity.bending``: the objective rate of |k| and the vector rate agree in
    a planar motion (Case 1, to round-off) and part in 3D (Case 2 whips: its free end moves
    by more than 10 cm between them)."""
    from yarn_env.physics.cable_kernels import VECTOR_FORM
    m = build_model(load_scene("scenes/paper_drop.toml"))
    assert next(t for t in m.terms if t.name == "viscosity").delta2 == VECTOR_FORM
    obj = ['effects.viscosity.bending="objective"']
    a = _end("scenes/paper_drop.toml", "run.t_end=0.2", "run.report_times=[0.2]")
    b = _end("scenes/paper_drop.toml", "run.t_end=0.2", "run.report_times=[0.2]", *obj)
    assert np.max(np.abs(a - b)) < 1e-9
    c = _end("scenes/paper_piecing.toml", 'model.element="cable"')
    d = _end("scenes/paper_piecing.toml", 'model.element="cable"', *obj)
    assert np.linalg.norm(c[0] - d[0]) > 0.1
