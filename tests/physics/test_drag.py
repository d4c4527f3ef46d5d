"""Air drag term: derivatives, dissipation and closed-form forces on a straight yarn."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from yarn_env.physics.model import build_model
from yarn_env.scene import parse_scene
from yarn_env.physics.terms.drag import DragTerm, build_drag

L = 0.32            # yarn length [m]
D = 0.00092         # diameter [m]
RHO = 1.2           # air density (DragSpec default) [kg/m^3]
NU = 1.5e-5         # kinematic viscosity of air (DragSpec default) [m^2/s]
C_R = 0.34          # paper's drag coefficient (DragSpec default)
C_T = 0.01          # skin-friction coefficient (DragSpec default)
WIND = (0.7, -0.4, 0.3)


def make_model(model="paper", wind=None, start="free", end="free", elements=4):
    drag = {"model": model}
    if wind is not None:
        drag["wind"] = list(wind)
    scene = parse_scene({
        "yarn": {"length": L, "diameter": D, "linear_density": 6.142e-4, "E_L": 1.03e8},
        "model": {"elements": elements, "element": "beam"},
        "effects": {"drag": drag},
        "ends": {"start": start, "end": end},
    })
    m = build_model(scene)
    return m, next(t for t in m.terms if t.name == "drag")


def force(term, q, v):
    out = np.zeros(q.size)
    term.add_force(q, v, 0.0, out)
    return out


def random_state(m, rng, speed=1.0):
    """A bent, stretched yarn with random velocities of order ``speed`` [m/s]."""
    q = m.q0.copy()
    for n in range(m.n_nodes):
        q[12 * n: 12 * n + 3] += 0.02 * rng.standard_normal(3)
        q[12 * n + 3: 12 * n + 12] += 0.15 * rng.standard_normal(9)
    v = speed * rng.standard_normal(m.n_dof)
    return q, v


def assemble(m, blocks):
    A = np.zeros((m.n_dof, m.n_dof))
    for e in range(m.n_el):
        A[12 * e: 12 * e + 24, 12 * e: 12 * e + 24] += blocks[e]
    return A


def translation(m, velocity):
    """Velocity vector of a rigid translation (gradients at rest)."""
    v = np.zeros(m.n_dof)
    for n in range(m.n_nodes):
        v[12 * n: 12 * n + 3] = velocity
    return v


def total_force(m, Q):
    """Resultant force [N]: the virtual work of a rigid translation (S1 + S5 = 1 on the axis)."""
    return Q.reshape(m.n_nodes, 12)[:, :3].sum(axis=0)


def relerr(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


# -- derivatives ---------------------------------------------------------------

@pytest.mark.parametrize("model", ["paper", "crossflow"])
@pytest.mark.parametrize("wind", [None, WIND])
def test_jacobians_match_finite_differences(model, wind):
    m, term = make_model(model, wind)
    rng = np.random.default_rng(11)
    for _ in range(3):
        q, v = random_state(m, rng)
        Kq, Kv = term.element_jacobians(q, v)
        Jq, Jv = assemble(m, Kq), assemble(m, Kv)
        h = 1e-6
        Fq = np.zeros_like(Jq)
        Fv = np.zeros_like(Jv)
        for j in range(m.n_dof):
            dq = np.zeros(m.n_dof)
            dq[j] = h
            Fq[:, j] = (force(term, q + dq, v) - force(term, q - dq, v)) / (2 * h)
            Fv[:, j] = (force(term, q, v + dq) - force(term, q, v - dq)) / (2 * h)
        assert relerr(Jq, Fq) < 1e-5
        assert relerr(Jv, Fv) < 1e-5
        assert np.max(np.abs(Jv)) > 0 and np.max(np.abs(Jq)) > 0


@pytest.mark.parametrize("model", ["paper", "crossflow"])
def test_band_jacobian_on_free_coordinates(model):
    """add_jacobian puts -cq dQ/dq - cv dQ/dv of the free coordinates into the band."""
    m, term = make_model(model, WIND, start="clamped", end="free")
    q, v = random_state(m, np.random.default_rng(3))
    Kq, Kv = term.element_jacobians(q, v)
    cq, cv = 0.37, 1.9
    expected = -(cq * assemble(m, Kq) + cv * assemble(m, Kv))[np.ix_(m.free, m.free)]
    band = m.new_band()
    band.zero()
    term.add_jacobian(q, v, 0.0, cq, cv, band)
    assert relerr(band.to_dense(), expected) < 1e-13


@pytest.mark.parametrize("model", ["paper", "crossflow"])
def test_zero_relative_velocity(model):
    """At u = 0 the force vanishes and the regularized Jacobians are finite."""
    m, term = make_model(model)
    q, _ = random_state(m, np.random.default_rng(5))
    v = np.zeros(m.n_dof)
    assert np.max(np.abs(force(term, q, v))) <= 1e-20
    Kq, Kv = term.element_jacobians(q, v)
    assert np.all(np.isfinite(Kq)) and np.all(np.isfinite(Kv))
    assert np.max(np.abs(Kv)) < 1e-12
    # in wind, a yarn moving with the air feels nothing either
    m, term = make_model(model, WIND)
    assert np.max(np.abs(force(term, q, translation(m, WIND)))) <= 1e-20


# -- dissipation -----------------------------------------------------------------

@pytest.mark.parametrize("model", ["paper", "crossflow"])
def test_dissipation_non_negative_in_still_air(model):
    m, term = make_model(model)
    rng = np.random.default_rng(7)
    for i in range(50):
        q, v = random_state(m, rng, speed=10.0 ** rng.uniform(-6, 1))
        p = term.dissipation(q, v, 0.0)
        assert p >= 0.0
        assert p == pytest.approx(-force(term, q, v) @ v, rel=1e-10, abs=1e-300)


@pytest.mark.parametrize("model", ["paper", "crossflow"])
def test_dissipation_is_minus_q_dot_v_in_wind(model):
    m, term = make_model(model, WIND)
    q, v = random_state(m, np.random.default_rng(8))
    assert term.dissipation(q, v, 0.0) == pytest.approx(-force(term, q, v) @ v, rel=1e-10)
    # at rest in wind the air does work on the yarn
    assert term.dissipation(q, translation(m, [0.0, 0.0, 0.0]), 0.0) == 0.0
    assert term.dissipation(m.q0, translation(m, [0.0, 0.0, 0.1]), 0.0) < 0.0


# -- closed forms: the paper model (eq. 22 read with the in-plane normal) --------------

def test_paper_cross_flow_force():
    """Straight yarn along x moving at (0, 0, -U): F = 1/2 C_r rho d U^2 L along +z."""
    m, term = make_model("paper")
    U = 2.0
    F = total_force(m, force(term, m.q0, translation(m, [0.0, 0.0, -U])))
    expected = 0.5 * C_R * RHO * D * U**2 * L
    assert F[2] == pytest.approx(expected, rel=1e-10)
    assert abs(F[0]) + abs(F[1]) < 1e-12 * expected


def test_paper_axial_motion_no_drag():
    m, term = make_model("paper")
    U = 2.0
    F = total_force(m, force(term, m.q0, translation(m, [U, 0.0, 0.0])))
    assert np.max(np.abs(F)) < 1e-12 * (0.5 * C_R * RHO * D * U**2 * L)


def test_paper_oblique_45_degrees():
    """At 45 degrees to the axis: |F| = 1/2 C_r rho d U^2 sin(45) L, along -u."""
    m, term = make_model("paper")
    U = 1.5
    uhat = np.array([np.cos(np.pi / 4), 0.0, -np.sin(np.pi / 4)])
    F = total_force(m, force(term, m.q0, translation(m, U * uhat)))
    expected = -0.5 * C_R * RHO * D * U**2 * np.sin(np.pi / 4) * L * uhat
    assert relerr(F, expected) < 1e-10


def test_paper_force_acts_on_deformed_length():
    """A yarn stretched uniformly by lam feels lam times the force (ds = |r_x| dx)."""
    m, term = make_model("paper")
    lam, U = 1.2, 1.0
    q = m.q0.copy()
    for n in range(m.n_nodes):
        q[12 * n: 12 * n + 3] *= lam
        q[12 * n + 3] = lam
    F = total_force(m, force(term, q, translation(m, [0.0, 0.0, -U])))
    assert F[2] == pytest.approx(lam * 0.5 * C_R * RHO * D * U**2 * L, rel=1e-10)


# -- closed forms: the cross-flow model --------------------------------------------

def white_cn(re):
    """White (2006) eq. 3-225, C_D = 1 + 10 Re^(-2/3), written out independently."""
    return 1.0 + 10.0 / re ** (2.0 / 3.0)


@pytest.mark.parametrize("U", [0.3, 1.0, 4.0])    # Re = U d / nu = 18.4, 61.3, 245
def test_crossflow_normal_force(U):
    m, term = make_model("crossflow")
    re = U * D / NU
    assert 1.0 <= re <= 2e5
    F = total_force(m, force(term, m.q0, translation(m, [0.0, -U, 0.0])))
    expected = 0.5 * RHO * D * white_cn(re) * U**2 * L
    assert F[1] == pytest.approx(expected, rel=1e-10)
    assert abs(F[0]) + abs(F[2]) < 1e-12 * expected


def test_crossflow_coefficient_held_below_re_1():
    """Below Re = 1 the coefficient stays at C_n(1) = 11."""
    m, term = make_model("crossflow")
    U = 0.5 * NU / D                                  # Re = 0.5
    F = total_force(m, force(term, m.q0, translation(m, [0.0, 0.0, U])))
    assert F[2] == pytest.approx(-0.5 * RHO * D * 11.0 * U**2 * L, rel=1e-10)


def test_crossflow_axial_skin_friction():
    """Motion along the axis: F = 1/2 rho pi d C_t U^2 L against the motion."""
    m, term = make_model("crossflow")
    U = 2.0
    F = total_force(m, force(term, m.q0, translation(m, [U, 0.0, 0.0])))
    expected = -0.5 * RHO * np.pi * D * C_T * U**2 * L
    assert F[0] == pytest.approx(expected, rel=1e-10)
    assert abs(F[1]) + abs(F[2]) < 1e-12 * abs(expected)


# -- wind ----------------------------------------------------------------------------

@pytest.mark.parametrize("model", ["paper", "crossflow"])
def test_wind_equals_opposite_motion(model):
    """At rest in wind w: the same force (and Jacobians) as moving at -w in still air."""
    m_still, still = make_model(model)
    m_wind, windy = make_model(model, WIND)
    q, _ = random_state(m_still, np.random.default_rng(9))
    v_rest = np.zeros(m_wind.n_dof)
    v_move = translation(m_still, -np.asarray(WIND))
    Q_wind = force(windy, q, v_rest)
    Q_move = force(still, q, v_move)
    assert np.max(np.abs(Q_move)) > 0
    assert relerr(Q_wind, Q_move) < 1e-12
    for Jw, Jm in zip(windy.element_jacobians(q, v_rest), still.element_jacobians(q, v_move)):
        assert relerr(Jw, Jm) < 1e-12


# -- building ---------------------------------------------------------------------

def test_build_drag_uses_spec():
    m, term = make_model("crossflow", WIND)
    assert isinstance(term, DragTerm) and term.uses_velocity
    assert term.model == "crossflow" and np.allclose(term.wind, WIND)
    spec = dataclasses.replace(m.scene.effects.drag, model="paper", C_r=0.5)
    other = build_drag(spec, m.scene, m.n_el, m.l, m.element)
    assert other.model == "paper" and other.C_r == 0.5 and np.allclose(other.wind, WIND)


def test_no_drag_term_without_drag():
    scene = parse_scene({
        "yarn": {"length": L, "diameter": D, "linear_density": 6.142e-4, "E_L": 1.03e8},
        "model": {"elements": 4},
        "ends": {"start": "free", "end": "free"},
    })
    assert not any(t.name == "drag" for t in build_model(scene).terms)


@pytest.mark.parametrize("model", ["paper", "crossflow"])
def test_tangent_ratio_bounds_the_damping_against_the_mass(model):
    """The velocity part of ``tangent_ratio`` bounds ``cv dQ/dv`` against the mass: the
    largest singular value of ``L^-1 (cv C) L^-T`` (``M = L L^T`` on the free coordinates)
    is at most the ratio (a Rayleigh quotient: the beam's mass is the centre line's plus its
    section inertia), and within a factor 10 of it (the bound is not vacuous)."""
    m, term = make_model(model, WIND, start="clamped", end="free")
    M = m.mass.to_dense()
    L = np.linalg.cholesky(M)
    for seed in range(4):
        q, v = random_state(m, np.random.default_rng(seed), speed=3.0)
        _, Kv = term.element_jacobians(q, v)
        cv = 1.3e-3
        C = cv * assemble(m, Kv)[np.ix_(m.free, m.free)]
        X = np.linalg.solve(L, np.linalg.solve(L, C.T).T)
        sigma = np.linalg.norm(X, 2)
        ratio = term.tangent_ratio(q, v, 0.0, cv)
        assert sigma <= ratio * (1 + 1e-12)
        assert ratio < 10 * sigma


def test_newton_matrix_leaves_a_negligible_drag_tangent_out():
    """Below ``tangent_tol`` a dynamic Newton matrix gets nothing from the drag, above it
    (a 100x faster yarn) the exact Jacobian, the compiled sum as the term; a static matrix
    (``cv = 0``) always gets it."""
    m, term = make_model("paper", None, start="clamped", end="free")
    q, v0 = random_state(m, np.random.default_rng(5), speed=0.5)
    cq, cv = 1e-6, 1e-3
    free = np.ix_(m.free, m.free)
    for v, keep in ((v0, False), (100.0 * v0, True)):
        assert (term.tangent_ratio(q, v, cq, cv) > term.tangent_tol) == keep
        band = m.new_band()
        band.zero()
        term.add_jacobian(q, v, 0.0, cq, cv, band)
        Kq, Kv = term.element_jacobians(q, v)
        full = -(cq * assemble(m, Kq) + cv * assemble(m, Kv))[free]
        if keep:
            assert relerr(band.to_dense(), full) < 1e-13
        else:
            assert np.abs(full).max() > 0 and not band.to_dense().any()
        fused, by_term = m.new_band(), m.new_band()
        m.newton_matrix(fused, q, v, 0.0, 1.0, cq, cv)
        by_term.copy_scaled_from(m.mass, 1.0)
        for t in m.terms:
            t.add_jacobian(q, v, 0.0, cq, cv, by_term)
        assert relerr(fused.to_dense(), by_term.to_dense()) < 1e-13
    band.zero()
    term.add_jacobian(q, v0, 0.0, 0.37, 0.0, band)
    Kq, _ = term.element_jacobians(q, v0)
    assert relerr(band.to_dense(), -(0.37 * assemble(m, Kq))[free]) < 1e-13
