"""Elastic force and tangent: invariants, finite differences, locking, beam theory."""
import numpy as np
import pytest
from scipy.linalg import eigh
from scipy.spatial.transform import Rotation

from yarn_env.physics.model import build_model
from yarn_env.solvers.static import solve_static

from tests.conftest import make_scene

FORMULATIONS = ["tied", "nodal", "lobatto", "ecm", "continuum"]


def _elastic(model):
    return next(t for t in model.terms if t.name == "elastic")


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_rigid_motion_gives_zero_force(formulation):
    scene = make_scene(model={"elements": 3, "formulation": formulation},
                       yarn={"nu_LT": 0.3, "nu_TT": 0.3})
    m = build_model(scene)
    el = _elastic(m)
    for rotvec in ([0, 0, 0], [0.3, 1.0, -0.5], [np.pi / 2, 0, 0], [2.0, -2.5, 1.0]):
        R = Rotation.from_rotvec(rotvec).as_matrix()
        q = (m.q0.reshape(-1, 4, 3) @ R.T).reshape(-1)
        q.reshape(-1, 4, 3)[:, 0, :] += [1.0, -2.0, 0.5]
        Q = np.zeros(m.n_dof)
        el.add_force(q, q * 0, 0.0, Q)
        # a strain of 1e-12 would give |Q| ~ E A 1e-12 ~ 7e-11 N: demand round-off only
        assert np.max(np.abs(Q)) < 1e-9
        assert abs(el.potential_energy(q)) < 1e-15


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_force_and_tangent_against_finite_differences(formulation, rng):
    scene = make_scene(model={"elements": 2, "formulation": formulation},
                       yarn={"nu_LT": 0.3, "nu_TT": 0.25, "E_T": 5e7})
    m = build_model(scene)
    el = _elastic(m)
    q = m.q0 + 1e-2 * rng.standard_normal(m.n_dof)
    Q = np.zeros(m.n_dof)
    el.add_force(q, 0 * q, 0, Q)
    h = 1e-7
    grad = np.zeros(m.n_dof)
    Kfd = np.zeros((m.n_dof, m.n_dof))
    for i in range(m.n_dof):
        e = np.zeros(m.n_dof)
        e[i] = h
        grad[i] = -(el.potential_energy(q + e) - el.potential_energy(q - e)) / (2 * h)
        Qp, Qm = np.zeros(m.n_dof), np.zeros(m.n_dof)
        el.add_force(q + e, 0 * q, 0, Qp)
        el.add_force(q - e, 0 * q, 0, Qm)
        Kfd[:, i] = -(Qp - Qm) / (2 * h)
    assert np.max(np.abs(grad - Q)) < 1e-6 * np.max(np.abs(Q))
    K = np.zeros_like(Kfd)
    for e_, ke in enumerate(el.element_tangents(q)):
        K[12 * e_:12 * e_ + 24, 12 * e_:12 * e_ + 24] += ke
    assert np.max(np.abs(K - Kfd)) < 1e-6 * np.max(np.abs(K))
    np.testing.assert_allclose(K, K.T, atol=1e-9 * np.max(np.abs(K)))



@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_invariant_kernels_match_the_point_by_point_sums(formulation, rng):
    """The element-invariant tangent is the same integral as the sum over points, also
    for a yarn 10 m from the origin (positions are taken relative to each element)."""
    scene = make_scene(model={"elements": 3, "formulation": formulation},
                       yarn={"nu_LT": 0.3, "nu_TT": 0.25, "E_T": 5e7})
    m = build_model(scene)
    el = _elastic(m)
    q = m.q0 + 1e-2 * rng.standard_normal(m.n_dof)
    q.reshape(-1, 4, 3)[:, 0, :] += [10.0, -6.0, 3.0]
    K, Kp = el.element_tangents(q), el.pointwise_tangents(q)
    assert np.max(np.abs(K - Kp)) < 1e-12 * np.max(np.abs(Kp))
    # the soft gradient-gradient blocks to the same relative precision
    g = np.r_[3:12, 15:24]
    assert np.max(np.abs(K - Kp)[:, g][:, :, g]) < 1e-11 * np.max(np.abs(Kp[:, g][:, :, g]))


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_free_element_has_only_rigid_zero_energy_modes(formulation):
    """A free element has exactly 6 zero-stiffness modes (3 translations, 3 rotations):
    sampling strains at fewer or other points must not open an hourglass mode."""
    m = build_model(make_scene(model={"elements": 1, "formulation": formulation},
                               yarn={"nu_LT": 0.3, "nu_TT": 0.3}))
    ev = np.linalg.eigvalsh(_elastic(m).element_tangents(m.q0)[0])
    # the softest deformation mode (section shear) is ~2e-8 of the stiffest (axial)
    assert np.sum(np.abs(ev) < 1e-12 * ev.max()) == 6


def _cantilever(elements, formulation="nodal", E=1e11, nu=0.0, **extra):
    return make_scene(yarn={"E_L": E, "nu_LT": nu, "nu_TT": nu, **extra.get("yarn", {})},
                      model={"elements": elements, "formulation": formulation},
                      effects={"gravity": {"g": [0, 0, -9.81]}},
                      ends={"start": "clamped", "end": "free"}, static={"load_steps": 1})


def _beam_tip(scene):
    y = scene.yarn
    EI = y.E_L * np.pi * y.diameter**4 / 64
    return y.linear_density * 9.81 * y.length**4 / (8 * EI)   # Euler-Bernoulli, uniform load


@pytest.mark.parametrize("formulation", ["tied", "nodal", "lobatto", "ecm"])
def test_cantilever_tip_deflection_converges_to_beam_theory(formulation):
    """Small deflection (E = 1e11 Pa: w/L = 1.4e-2) under self-weight: w = q L^4 / (8 E I)."""
    errors = []
    for n in (2, 4, 8, 16):
        sc = _cantilever(n, formulation)
        w = -solve_static(sc).positions[-1, 2]
        errors.append(abs(w / _beam_tip(sc) - 1))
    # monotone convergence, and within 0.5 % at 16 elements
    assert all(b < a for a, b in zip(errors, errors[1:]))
    assert errors[-1] < 5e-3


def test_poisson_locking_of_continuum_and_ecm_cure():
    """nu = 0.3: the continuum law bends stiffer by (1-nu)/((1+nu)(1-2nu)) = 1.346; ECM
    and its forms with nodal section strains ("tied", "nodal", "lobatto") do not."""
    nu = 0.3
    factor = (1 - nu) / ((1 + nu) * (1 - 2 * nu))
    w_cont = -solve_static(_cantilever(16, "continuum", nu=nu)).positions[-1, 2]
    w_ecm = -solve_static(_cantilever(16, "ecm", nu=nu)).positions[-1, 2]
    w_beam = _beam_tip(_cantilever(16, nu=nu))
    assert abs(w_ecm / w_beam - 1) < 5e-3
    for form in ("tied", "nodal", "lobatto"):
        w = -solve_static(_cantilever(16, form, nu=nu)).positions[-1, 2]
        assert abs(w / w_beam - 1) < 5e-3, form
    # 16-element discretization error (see above) is < 0.5 %: the locking factor stands out
    assert abs(w_beam / w_cont - factor) < 0.01


@pytest.mark.parametrize("formulation", ["tied", "nodal", "lobatto", "ecm"])
def test_first_clamped_free_frequency(formulation):
    """omega_1 = 1.8751^2 sqrt(E I / (lambda L^4)) (Euler-Bernoulli), with mesh convergence.

    The bending strain of this element comes from the derivative of the
    linearly interpolated section vectors r_y, r_z, so the frequency converges
    at second order (the error quarters with each mesh doubling: 5.1 %, 1.2 %,
    0.30 % at 2, 4, 8 elements).
    """
    errs = []
    for n in (2, 4, 8):
        sc = _cantilever(n, formulation, E=1.03e8)
        m = build_model(sc)
        band = m.new_band()
        m.newton_matrix(band, m.q0, 0 * m.q0, 0.0, 0.0, 1.0, 0.0)
        K = band.to_dense()
        M = m.mass.to_dense()
        w2 = eigh(K, M, eigvals_only=True, subset_by_index=[0, 0])[0]
        y = sc.yarn
        EI = y.E_L * np.pi * y.diameter**4 / 64
        w_beam = 1.875104068711961**2 * np.sqrt(EI / (y.linear_density * y.length**4))
        errs.append(abs(np.sqrt(w2) / w_beam - 1))
    rates = [np.log2(a / b) for a, b in zip(errs, errs[1:])]
    assert all(1.8 < r < 2.3 for r in rates), rates
    assert errs[-1] < 5e-3


#: tip (x, z) [m] of the heavy elastica, q L^3 / EI = 54.5: scipy's solve_bvp on
#: EI theta'' = -q (L - s) cos(theta), theta(0) = 0, theta'(L) = 0 (benchmarks/locking.py)
ELASTICA_TIP = np.array([0.074152, -0.291981])


def _elastica_error(n, formulation, nu=0.0):
    sc = _cantilever(n, formulation, E=1.03e8, nu=nu)
    sc = type(sc)(**{**sc.__dict__, "static": type(sc.static)(20, 1e-10, 30, 12)})
    return np.linalg.norm(solve_static(sc).positions[-1, [0, 2]] - ELASTICA_TIP)


def test_large_deflection_ecm_locks():
    """Floppy yarn (E = 1.03e8 Pa, q L^3 / EI = 54.5): the plain ECM element converges
    slowly in large deflection (the section strains lock between the nodes): 168 mm
    off at 8 elements, 53 mm at 16, the error falling 3-5x per mesh doubling."""
    err = [_elastica_error(n, "ecm") for n in (8, 16)]
    assert err[1] < 0.6 * err[0]
    assert err[1] > 0.04      # locked: far from the 16-element discretization error below


@pytest.mark.parametrize("nu", [0.0, 0.3])
def test_heavy_elastica_with_nodal_section_strains(nu):
    """The "nodal" form (section strains at the nodes only): 16 elements at least 10x
    closer to the elastica than ECM (ECM at nu = 0.3 / 0: 56 / 53 mm; measured here 1.0 /
    1.75 mm), 8 elements at least 5x (173 / 168 mm; here 25.7 / 29 mm); then 2-4.5x per
    mesh doubling (0.4 mm at 32, benchmarks/locking.py)."""
    err = {n: _elastica_error(n, "nodal", nu) for n in (8, 16)}
    ecm = {n: _elastica_error(n, "ecm", nu) for n in (8, 16)}
    assert 10 * err[16] < ecm[16] and 5 * err[8] < ecm[8]
    assert err[16] < 0.0056
    assert err[16] < 0.1 * err[8]


@pytest.mark.parametrize("nu", [0.0, 0.3])
def test_heavy_elastica_with_the_shear_at_the_nodes_too(nu):
    """"lobatto" (shear at Gauss-Lobatto points as well): at least 10x closer than ECM at
    8 and 16 elements (ECM at nu = 0.3: 173 and 56 mm; measured here 7.4-8.2 and 1.9-2.1 mm)."""
    err = {n: _elastica_error(n, "lobatto", nu) for n in (8, 16)}
    assert err[8] < 0.0173 and err[16] < 0.0056
    assert 10 * err[8] < _elastica_error(8, "ecm", nu)
    assert err[16] < 0.4 * err[8]


@pytest.mark.parametrize("nu", [0.0, 0.3])
def test_heavy_elastica_with_tied_shear(nu):
    """"tied", the beam's default (section strains at the nodes, shear at the nodes and
    the midpoint, fibre strain exact): at least 10x closer to the elastica than ECM at 8
    and 16 elements (ECM at nu = 0.3: 173 and 56 mm; measured here 4.8 / 2.0 mm at
    nu = 0.3, then 0.50 / 0.13 mm at 32 / 64: benchmarks/locking.py)."""
    err = {n: _elastica_error(n, "tied", nu) for n in (8, 16)}
    assert err[8] < 0.0173 and err[16] < 0.0056
    ecm = {n: _elastica_error(n, "ecm", nu) for n in (8, 16)}
    assert 10 * err[8] < ecm[8] and 10 * err[16] < ecm[16]
    assert err[16] < err[8]

