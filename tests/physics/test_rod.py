"""The rod element (the cable's centre line with a material director per node): its
derivatives, objectivity, the spin of a free bent yarn, the energy budget, and the 3D
whip of Case 2 against the paper's element converged."""
import math

import numpy as np
import pytest

from yarn_env.errors import SceneError
from yarn_env.physics import budget
from yarn_env.physics.model import build_model
from yarn_env.physics.terms.rod import RodBendingDampingTerm, RodFrameTerm
from yarn_env.scene import load_scene, parse_scene
from yarn_env.runtime.simulate import simulate
from yarn_env.solvers import make_integrator

COTTON = {"length": 0.32, "diameter": 0.00066, "linear_density": 3.242e-4, "E_L": 2.43e8}


def _rod_model(n_el=4, overrides=()):
    scene = load_scene("scenes/paper_piecing.toml",
                       overrides=['model.element="rod"', f"model.elements={n_el}", *overrides])
    return build_model(scene)


def _terms(model, kind):
    return [t for t in model.terms if isinstance(t, kind)][0]


def _perturbed(model, seed=0, size=0.02):
    rng = np.random.default_rng(seed)
    return model.q0 + size * rng.standard_normal(model.n_dof), rng.standard_normal(model.n_dof)


def test_layout_directors_after_the_centre_line():
    m = _rod_model(4)
    assert m.n_dof == 9 * 5 and m.n_centre == 30
    # every director starts along the section's n1 (y for a yarn along x), length 0.1
    np.testing.assert_allclose(m.q0[30:].reshape(5, 3), [[0.0, 0.1, 0.0]] * 5)
    # the gripper clamps the director with the gradient: node 4 has no free coordinate
    assert list(m.block_offsets) == [0, 9, 18, 27, 36]
    assert m.half == 17                       # two nodes' 9 coordinates


def test_twist_force_is_the_gradient_of_its_energy():
    m = _rod_model(4)
    tw = _terms(m, RodFrameTerm)
    q, v = _perturbed(m)
    F = np.zeros(m.n_dof)
    tw.add_force(q, v, 0.0, F)
    h = 1e-7
    fd = np.array([-(tw.potential_energy(q + h * e) - tw.potential_energy(q - h * e)) / (2 * h)
                   for e in np.eye(m.n_dof)])
    np.testing.assert_allclose(F, fd, atol=1e-8 * np.abs(F).max())


def test_penalty_matrix_is_exact_and_twist_matrix_is_its_gauss_newton_part():
    m = _rod_model(4)
    q, v = _perturbed(m, seed=1, size=0.005)
    for GJ, K, tol in ((0.0, 1.0, 1e-8), (1.0, 0.0, 5e-2)):
        term = RodFrameTerm(m.n_el, m.n_centre, m.l, GJ, K, length=0.1)
        band = m.new_band()
        band.zero()
        term.add_jacobian(q, v, 0.0, 1.0, 0.0, band)
        K_band = band.to_dense()
        h = 1e-7
        K_fd = np.zeros_like(K_band)
        for j, jj in enumerate(m.free):
            a, b = np.zeros(m.n_dof), np.zeros(m.n_dof)
            term.add_force(q + h * np.eye(m.n_dof)[jj], v, 0.0, a)
            term.add_force(q - h * np.eye(m.n_dof)[jj], v, 0.0, b)
            K_fd[:, j] = -(a - b)[m.free] / (2 * h)
        assert np.abs(K_band - K_fd).max() <= tol * np.abs(K_fd).max()


def test_damping_force_and_matrix_are_exact_in_the_velocity():
    m = _rod_model(4)
    dm = _terms(m, RodBendingDampingTerm)
    q, v = _perturbed(m, seed=2)
    F = np.zeros(m.n_dof)
    dm.add_force(q, v, 0.0, F)
    # the force is -dD/dv of D = power / 2, and its power is -F . v
    assert dm.dissipation(q, v, 0.0) == pytest.approx(-F @ v, rel=1e-12)
    h = 1e-6
    fd = np.array([-(dm.dissipation(q, v + h * e, 0.0) - dm.dissipation(q, v - h * e, 0.0))
                   / (4 * h) for e in np.eye(m.n_dof)])
    np.testing.assert_allclose(F, fd, atol=1e-7 * np.abs(F).max())
    band = m.new_band()
    band.zero()
    dm.add_jacobian(q, v, 0.0, 0.0, 1.0, band)
    C = band.to_dense()
    C_fd = np.zeros_like(C)
    for j, jj in enumerate(m.free):
        a, b = np.zeros(m.n_dof), np.zeros(m.n_dof)
        dm.add_force(q, v + h * np.eye(m.n_dof)[jj], 0.0, a)
        dm.add_force(q, v - h * np.eye(m.n_dof)[jj], 0.0, b)
        C_fd[:, j] = -(a - b)[m.free] / (2 * h)
    np.testing.assert_allclose(C, C_fd, atol=1e-7 * np.abs(C).max())
    assert np.allclose(C, C.T, atol=1e-12 * np.abs(C).max())


@pytest.mark.parametrize("w", [(3.0, -2.0, 5.0), (0.0, 0.0, 10.0), (10.0, 0.0, 0.0)])
def test_damping_vanishes_for_every_rigid_motion(w):
    """Any bent, stretched, twisted state moved rigidly: no power and no force."""
    m = _rod_model(4)
    dm = _terms(m, RodBendingDampingTerm)
    q, v = _perturbed(m, seed=3)
    rigid = budget.rigid_velocity(m, q, (0.3, -0.2, 0.1), w)
    F = np.zeros(m.n_dof)
    dm.add_force(q, rigid, 0.0, F)
    F_ref = np.zeros(m.n_dof)
    dm.add_force(q, v, 0.0, F_ref)
    assert dm.dissipation(q, rigid, 0.0) <= 1e-20 * dm.dissipation(q, v, 0.0)
    assert np.abs(F).max() <= 1e-12 * np.abs(F_ref).max()


def _arc(radius, points=65):
    """A polyline of length 0.32 m on a circle of ``radius`` in the x-z plane."""
    L = COTTON["length"]
    phi = np.linspace(-L / radius / 2, L / radius / 2, points)
    p = np.column_stack([radius * np.sin(phi), np.zeros(points), radius * (1 - np.cos(phi))])
    p *= L / np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))
    return p.tolist()


def _spin_scene(radius, axis, element="rod", bending=None):
    visc = {"eta": 1.52e8, "model": "continuum"}
    if bending:
        visc["bending"] = bending
    return parse_scene({
        "yarn": {**COTTON, "path": _arc(radius)},
        "model": {"element": element, "elements": 16},
        "effects": {"viscosity": visc},
        "ends": {"start": "free", "end": "free"},
        "initial": {"angular_velocity": [10.0 * a for a in axis]},
        "solver": {"dt": 1e-4}, "run": {"t_end": 0.02}})


def _spin(scene):
    m = build_model(scene)
    state = m.initial_state()
    integrator = make_integrator(scene.solver)
    integrator.prepare(m, state)
    L0 = budget.momentum(m, state.q, state.v)["angular"]
    rate = budget.dissipation_power(m, state.q, state.v) / m.kinetic_energy(state.v)
    integrator.advance(m, state, 0.02)
    L1 = budget.momentum(m, state.q, state.v)["angular"]
    return rate, np.linalg.norm(L1 - L0) / np.linalg.norm(L0)


@pytest.mark.parametrize("radius", [0.15, 4.0])
@pytest.mark.parametrize("axis", [(1, 0, 0), (0, 0, 1), (0, 1, 0)])
def test_free_bent_yarn_spun_keeps_its_angular_momentum(radius, axis):
    """The issue's check: a free arc (16 elements, continuum Kelvin-Voigt, no gravity or
    drag) spun rigidly at 10 rad/s about its chord, its symmetry axis and its normal:
    dissipation at t = 0 below 1e-3 of the kinetic energy per second, angular momentum
    after 20 ms within 1e-4 of its start (measured: below 3e-26 and 3e-6)."""
    rate, drift = _spin(_spin_scene(radius, axis))
    assert rate < 1e-3
    assert drift < 1e-4


def test_the_cable_vector_rate_brakes_the_spin():
    """The defect the rod removes: the cable's default rate damps the rigid spin about the
    chord (it keeps 0.3 % of the angular momentum after 20 ms, dissipating 690 /s)."""
    rate, drift = _spin(_spin_scene(0.15, (1, 0, 0), element="cable"))
    assert rate > 100.0 and drift > 0.9


def _budget_errors(scene):
    tr = simulate(scene)
    out = []
    for e in tr.energies[1:]:
        total = e["kinetic"] + e["strain"] + e["gravity"] + e["dissipated"] - e["work"]
        scale = max(abs(e["work"]), e["dissipated"], e["kinetic"], abs(e["gravity"]))
        out.append(abs(total) / scale)
    return np.array(out)


@pytest.mark.parametrize("case,dt,tol", [("paper_drop", 2.5e-4, 1e-3),
                                         ("paper_piecing", 5e-5, 1e-3)])
def test_energy_budget_closes(case, dt, tol):
    """kinetic + strain + gravity + dissipated - work stays 0 at every report time, to
    ``tol`` of the largest of them, with a gripper of finite acceleration (5 ms ramps; a
    velocity jump's viscous transient, microseconds long, is not resolved by any step and
    its loss shows as a constant offset). Measured: Case 1 7e-4 at dt 2.5e-4 s; Case 2
    1.6e-3 / 8e-4 at dt 1e-4 / 5e-5 s (first order in dt: the ramps' powers)."""
    scene = load_scene(f"scenes/{case}.toml", overrides=[
        'model.element="rod"', "gripper.ramp=5e-3", f"solver.dt={dt}"])
    assert _budget_errors(scene).max() < tol


#: Case 2's free end [mm] at t = 0.02, 0.04, ... of :data:`CASE2_TIMES`: the paper's element
#: converged (``yarn-env simulate scenes/paper_piecing.toml --set 'model.element="beam"'
#: --set model.elements=128 --set solver.dt=1.25e-4``; 128 elements at dt 2.5e-4 s within
#: 0.45 mm of it, 64 elements within 0.6 mm)
CASE2_TIMES = (0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.13, 0.14, 0.16, 0.18)
CASE2_BEAM = np.array([
    [5.34, -8.75, -10.96], [23.62, -16.94, -26.70], [53.12, -17.19, -39.16],
    [90.73, -8.65, -46.43], [95.80, 12.06, -60.50], [145.77, 65.92, -63.96],
    [191.58, 87.59, -36.18], [229.16, 101.29, -0.36], [269.33, 98.42, 62.92],
    [312.10, 68.62, 99.33]])


def _case2_free_end(overrides):
    times = "[" + ",".join(str(t) for t in CASE2_TIMES) + "]"
    scene = load_scene("scenes/paper_piecing.toml",
                       overrides=[*overrides, f"run.report_times={times}"])
    return 1000.0 * simulate(scene).snapshots[:, 0]


@pytest.mark.parametrize("n_el,tol", [(10, 10.0), (16, 6.0), (32, 2.5)])
def test_case2_whip_against_the_paper_element_converged(n_el, tol):
    """The rod at the scene's step (2e-3 s) against the converged beam at every report
    time [mm]. Measured: 12.8 / 9.7 / 7.9 / 5.1 / 1.8 mm at 8 / 10 / 12 / 16 / 32 elements
    (the paper's own 8 beam elements: 19.3 mm; the cable's vector rate 138 mm at any mesh)."""
    rod = _case2_free_end(['model.element="rod"', f"model.elements={n_el}"])
    assert np.linalg.norm(rod - CASE2_BEAM, axis=1).max() < tol


def test_scene_path_laid_at_arc_length():
    path = _arc(0.15)
    scene = parse_scene({"yarn": {**COTTON, "path": path}, "model": {"element": "rod"}})
    m = build_model(scene)
    q = m.initial_state().q
    pos = m.positions(q)
    assert np.allclose(pos[0], path[0]) and np.allclose(pos[-1], path[-1], atol=1e-9)
    # nodes on the circle, equally spaced in arc length, the gradients unit tangents
    centre = np.array([0.0, 0.0, 0.15])
    np.testing.assert_allclose(np.linalg.norm(pos - centre, axis=1), 0.15, rtol=2e-4)
    grads = q[:m.n_centre].reshape(-1, 6)[:, 3:]
    np.testing.assert_allclose(np.linalg.norm(grads, axis=1), 1.0, rtol=1e-12)
    # the directors carried without twist, and the yarn at rest
    tw = _terms(m, RodFrameTerm)
    assert np.abs(tw.twist(q)).max() < 1e-12
    assert not m.initial_state().v.any()


@pytest.mark.parametrize("yarn,field", [
    ({"path": [[0, 0, 0], [0.3, 0, 0]]}, "yarn.path"),
    ({"path": [[0, 0, 0], [0.32, 0, 0]], "start": [0, 0, 0]}, "yarn.start"),
    ({"path": [[0, 0, 0], [0, 0, 0], [0.32, 0, 0]]}, "yarn.path[1]"),
    ({"path": [[0, 0, 0]]}, "yarn.path"),
])
def test_scene_path_errors_name_the_field(yarn, field):
    with pytest.raises(SceneError) as err:
        parse_scene({"yarn": {**COTTON, **yarn}})
    assert err.value.field == field


def test_scene_path_length_error_names_both_lengths():
    with pytest.raises(SceneError, match=r"0\.3 m.*yarn.length = 0\.32 m"):
        parse_scene({"yarn": {**COTTON, "path": [[0, 0, 0], [0.3, 0, 0]]}})


def test_initial_velocity_needs_free_ends_and_is_rigid():
    with pytest.raises(SceneError) as err:
        load_scene("scenes/paper_piecing.toml", overrides=["initial.velocity=[1.0,0.0,0.0]"])
    assert err.value.field == "initial"
    scene = _spin_scene(0.15, (0, 0, 1))
    m = build_model(scene)
    st = m.initial_state()
    mom = budget.momentum(m, st.q, st.v)
    # about the centre of mass at 10 rad/s: no linear momentum, L = I w
    assert np.abs(mom["linear"]).max() < 1e-15
    assert mom["angular"][2] > 0 and abs(mom["angular"][0]) < 1e-15


@pytest.mark.parametrize("element,bending", [("rod", "vector"), ("cable", "material")])
def test_bending_rate_must_belong_to_the_element(element, bending):
    with pytest.raises(SceneError) as err:
        load_scene("scenes/paper_piecing.toml", overrides=[
            f'model.element="{element}"', f'effects.viscosity.bending="{bending}"'])
    assert err.value.field == "effects.viscosity.bending"


def test_simulate_json_snapshots_carry_energy_and_momentum(capsys):
    from yarn_env.tools.cli import main
    assert main(["simulate", "scenes/paper_piecing.toml", "--set", 'model.element="rod"',
                 "--json"]) == 0
    import json
    out = json.loads(capsys.readouterr().out)
    snap = out["snapshots"][-1]
    assert set(snap["energy"]) == {"kinetic", "strain", "gravity", "dissipated", "work"}
    assert snap["energy"]["dissipated"] > 0 and snap["energy"]["work"] > 0
    assert len(snap["momentum"]["linear"]) == 3 and len(snap["momentum"]["angular"]) == 3
    assert math.isfinite(snap["momentum"]["angular"][0])


def _arc_modes(element, viscosity, n_el=16, radius=0.15, count=6):
    """The lowest ``count`` modes of a clamped-clamped arc (the spin test's arc, in the x-z
    plane; no gravity or drag), linearized about the arc (a static equilibrium: end moments
    only): ``(omega [rad/s], zeta, out-of-plane share of the centre line's motion)`` from the
    eigenvalues of ``M x'' + C x' + K x = 0``, ``K`` and ``C`` by central differences of the
    model's force (not its Newton matrices)."""
    scene = parse_scene({"yarn": {**COTTON, "path": _arc(radius)},
                         "model": {"element": element, "elements": n_el},
                         "effects": {"viscosity": viscosity},
                         "ends": {"start": "clamped", "end": "clamped"}})
    m = build_model(scene)
    q, v = m.q0.copy(), np.zeros(m.n_dof)
    fi = np.arange(m.n_dof)[m.free_sel]
    assert np.abs(m.force(q, v, 0.0)[fi]).max() < 1e-9          # the arc is an equilibrium
    band = m.new_band()
    m.newton_matrix(band, q, v, 0.0, 1.0, 0.0, 0.0)
    M = band.to_dense()
    n = fi.size
    K, C = np.zeros((n, n)), np.zeros((n, n))
    for a, j in enumerate(fi):
        dq = np.zeros(m.n_dof)
        dq[j] = 1e-7
        K[:, a] = -(m.force(q + dq, v, 0.0) - m.force(q - dq, v, 0.0))[fi] / 2e-7
        C[:, a] = -(m.force(q, v + dq, 0.0) - m.force(q, v - dq, 0.0))[fi] / 2e-7
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam, V = np.linalg.eig(A)
    keep = lam.imag > 1e-6
    lam, V = lam[keep], V[:n, keep]
    order = list(np.argsort(np.abs(lam))[:count])
    centre = (fi < m.n_centre) & (fi % m.node_dof < 3)      # the nodes' positions
    y = centre & (fi % 3 == 1)
    out = []
    while order:
        # a pair of equal frequencies (the circular section) spans an in-plane and an
        # out-of-plane mode: the combinations of least and most out-of-plane motion
        group = [k for k in order if abs(abs(lam[k]) / abs(lam[order[0]]) - 1) < 1e-3]
        order = [k for k in order if k not in group]
        Vg = V[:, group]
        combos = np.linalg.svd(Vg[y])[2].conj() if len(group) > 1 else np.ones((1, 1))
        for c in combos:
            shape = Vg @ c
            out.append((abs(lam[group[0]]), -lam[group[0]].real / abs(lam[group[0]]),
                        np.linalg.norm(shape[y]) / np.linalg.norm(shape[centre])))
    return out, scene.yarn.E_L


ARC_ETA = 2.5e5   # Pa s: the clamped-clamped arc


@pytest.mark.parametrize("element", ["rod", "beam"])
def test_arc_modes_are_damped_by_the_kelvin_voigt_law_in_and_out_of_plane(element):
    """In-plane and out-of-plane bending modes of a clamped-clamped arc (radius 0.15 m, 16
    elements, eta = 2.5e5 Pa s): zeta within 10 % of the Kelvin-Voigt law eta omega / (2 E)
    (measured: within 0.01 % for the six lowest modes of both elements; the rod's first
    in-plane and out-of-plane modes both at 18.3 rad/s, near the straight clamped-clamped
    beam's 22.37 sqrt(EI / (rho A L^4)) = 18.2: a naturally straight rod bent into an arc by
    its end moments keeps the straight rod's bending stiffness)."""
    modes, E = _arc_modes(element, {"eta": ARC_ETA, "model": "continuum"})
    out_of_plane = [mode for mode in modes if mode[2] > 0.9]
    in_plane = [mode for mode in modes if mode[2] < 0.1]
    assert out_of_plane and in_plane
    for omega, zeta, _ in out_of_plane[:1] + in_plane[:1]:
        law = ARC_ETA * omega / (2 * E)
        assert abs(zeta / law - 1) < 0.1, (omega, zeta, law)
    assert 17.0 < modes[0][0] < 20.0


def test_arc_modes_without_bending_damping_fail_the_law():
    """The check can fail: the axial-only reading of eq. 28 leaves the bending modes
    undamped (zeta far below the law)."""
    modes, E = _arc_modes("rod", {"eta": ARC_ETA, "model": "axial"})
    omega, zeta, _ = modes[0]
    assert zeta < 0.1 * ARC_ETA * omega / (2 * E)
