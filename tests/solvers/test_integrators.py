"""Time integrators: measured order, energy behaviour, step control, blow-ups."""
import numpy as np
import pytest
from scipy.linalg import eigh

from yarn_env.tools.cli import main
from yarn_env.errors import BlowUpError
from yarn_env.solvers import RK45, GeneralizedAlpha
from yarn_env.physics.model import build_model

from tests.conftest import make_scene
from tests.helpers import DROP, one_error_line
from tests.reference_newton import ReferenceGeneralizedAlpha


@pytest.fixture(scope="module")
def modal_cantilever():
    """Clamped-free yarn set swinging in its first bending mode (0.2 m/s peak)."""
    sc = make_scene(model={"elements": 4}, ends={"start": "clamped", "end": "free"})
    m = build_model(sc)
    band = m.new_band()
    m.newton_matrix(band, m.q0, 0 * m.q0, 0.0, 0.0, 1.0, 0.0)
    # the first bending frequency is double (circular section): take the mode of the
    # pair that bends in the x-y plane, so that round-off cannot turn the plane
    _, V = eigh(band.to_dense(), m.mass.to_dense(), subset_by_index=[0, 1])
    full = np.zeros((m.n_dof, 2))
    full[m.free] = V
    z_rows = full.reshape(-1, 12, 2)[:, 2, :]
    c = np.linalg.svd(z_rows)[2][-1]
    v0 = full @ c
    v0 *= 0.2 / v0.reshape(-1, 12)[-1, 1]
    return m, v0


def _run(m, v0, integrator, T, on_step=None):
    s = m.initial_state()
    s.v[:] = v0
    integrator.prepare(m, s)
    integrator.advance(m, s, T, on_step)
    return s


@pytest.mark.parametrize("rho", [1.0, 0.8, 0.5])
def test_generalized_alpha_second_order(modal_cantilever, rho):
    """Fit of log error over log step: the declared order 2 (diffrax-style order test)."""
    m, v0 = modal_cantilever
    ref = _run(m, v0, GeneralizedAlpha(dt=1.25e-4, rho_inf=rho, newton_tol=1e-13, jacobian_reuse=1), 0.2)
    dts = np.array([8e-3, 4e-3, 2e-3, 1e-3])
    errs = [np.max(np.abs(m.positions(_run(m, v0, GeneralizedAlpha(dt=dt, rho_inf=rho, newton_tol=1e-13,
                                                                    jacobian_reuse=1), 0.2).q)
                          - m.positions(ref.q))) for dt in dts]
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert abs(order - GeneralizedAlpha.order) < 0.25, (order, errs)


def test_energy_conserved_without_damping(modal_cantilever):
    """rho_inf = 1, no dissipative term: energy does not grow over one period (0.1 %),
    and dips by less than 1 % (the trapezoidal-like scheme conserves a nearby
    discrete energy, not the exact one, in a nonlinear problem)."""
    m, v0 = modal_cantilever
    energies = []
    _run(m, v0, GeneralizedAlpha(dt=2e-3, rho_inf=1.0, newton_tol=1e-11), 2.4,
         lambda s: energies.append(m.energy(s)))
    E0 = 0.5 * v0 @ (m.M @ v0)
    assert max(energies) <= E0 * (1 + 1e-3)
    assert min(energies) >= E0 * (1 - 1e-2)


def test_numerical_damping_never_adds_energy(modal_cantilever):
    """rho_inf = 0.3 damps what the step resolves poorly and adds nothing.

    The first mode (omega dt = 0.011) alone keeps its energy to 1e-4 over 4 s
    (the algorithmic damping vanishes as omega dt -> 0), so the ninth mode
    (omega = 1170 rad/s, omega dt = 4.7) is added to the start with the same
    energy: its energy must go.
    """
    m, v0 = modal_cantilever
    band = m.new_band()
    m.newton_matrix(band, m.q0, 0 * m.q0, 0.0, 0.0, 1.0, 0.0)
    w2, V = eigh(band.to_dense(), m.mass.to_dense(), subset_by_index=[8, 8])
    assert np.sqrt(w2[0]) * 4e-3 > 1.0
    high = np.zeros(m.n_dof)
    high[m.free] = V[:, 0]
    high *= np.sqrt((v0 @ (m.M @ v0)) / (high @ (m.M @ high)))
    v = v0 + high
    energies = []
    _run(m, v, GeneralizedAlpha(dt=4e-3, rho_inf=0.3, newton_tol=1e-12), 4.0,
         lambda s: energies.append(m.energy(s)))
    E0 = 0.5 * v @ (m.M @ v)
    E_high = 0.5 * high @ (m.M @ high)
    assert max(energies) <= E0 * (1 + 1e-6)
    # the high mode's energy is gone (to 10 %), the first mode's kept (to 1 %)
    assert energies[-1] < E0 - 0.9 * E_high
    assert energies[-1] > (E0 - E_high) * (1 - 1e-2)


def test_rk45_agrees_with_generalized_alpha(modal_cantilever):
    """Short horizon: the explicit baseline and the implicit default give the same motion."""
    m, v0 = modal_cantilever
    a = _run(m, v0, GeneralizedAlpha(dt=1e-4, rho_inf=1.0, newton_tol=1e-13, jacobian_reuse=1), 0.002)
    b = _run(m, v0, RK45(rtol=1e-8, atol=1e-11), 0.002)
    assert np.max(np.abs(m.positions(a.q) - m.positions(b.q))) < 1e-8


def test_blow_up_is_a_typed_error(modal_cantilever):
    m, v0 = modal_cantilever
    s = m.initial_state()
    s.v[:] = v0 * 1e6          # 2e5 m/s: beyond any physical yarn speed
    with pytest.raises(BlowUpError) as info:
        GeneralizedAlpha(dt=1e-3).advance(m, s, 0.01)
    assert info.value.t >= 0.0 and info.value.q is not None
    assert np.all(np.isfinite(s.q))      # the caller's state is the last accepted one


def test_gripper_motion_met_to_round_off():
    sc = make_scene(model={"elements": 4}, ends={"start": "free", "end": "gripper"},
                    effects={"gravity": {"g": [0, 0, -9.81]}},
                    gripper={"schedule": [{"velocity": [0.5, 0.2, -0.1], "duration": 0.05},
                                          {"velocity": [-1.0, 0.0, 0.3], "duration": 0.03}]},
                    run={"t_end": 0.1, "report_times": [0.05, 0.08, 0.1]})
    from yarn_env.runtime.simulate import simulate
    tr = simulate(sc)
    p0 = np.array([0.32, 0.0, 0.0])
    expect = [p0 + 0.05 * np.array([0.5, 0.2, -0.1])]
    expect.append(expect[0] + 0.03 * np.array([-1.0, 0.0, 0.3]))
    expect.append(expect[1])
    np.testing.assert_allclose(tr.snapshots[:, -1], expect, atol=1e-14)


class _CheckedGeneralizedAlpha(ReferenceGeneralizedAlpha):
    """Records, after each converged Newton iteration, the correction that a Jacobian
    built at the accepted iterate still asks for [m, -]."""

    def reset(self):
        super().reset()
        self.left = []

    def _newton(self, model, system, x, h):
        x, it = super()._newton(model, system, x, h)
        band = model.new_band()
        q, v = system.at(x)
        model.newton_matrix(band, q, v, system.t, 1.0, system.cq, system.cv)
        assert band.factor()
        self.left.append(system.cq * np.max(np.abs(band.solve(system.residual(x)))))
        system.at(x)
        return x, it


def test_accepted_newton_iterates_pass_a_fresh_check():
    """Case 1 with the axial viscosity (the free end whips at 3 m/s, the Jacobian changes
    along the iteration): every accepted iterate is within 10 newton_tol of the step's
    solution by a fresh Newton correction, and no step is rejected."""
    from yarn_env.scene import load_scene
    from yarn_env.runtime.simulate import simulate
    sc = load_scene("scenes/paper_drop.toml", ['effects.viscosity.model="axial"', "run.t_end=0.08",
                                               "run.report_times=[0.08]"])
    s = sc.solver
    integ = _CheckedGeneralizedAlpha(dt=s.dt, rho_inf=s.rho_inf, newton_tol=s.newton_tol,
                                     max_iter=s.newton_max_iter, jacobian_reuse=s.jacobian_reuse)
    tr = simulate(sc, integrator=integ, record=False)
    assert tr.rejected == 0 and len(integ.left) == tr.steps == 80
    assert max(integ.left) <= 10 * s.newton_tol


@pytest.mark.parametrize("overrides", [
    [],                                                           # continuum viscosity, drag
    ['effects.viscosity.model="relaxation"', "gripper.ramp=0.01",  # internal variables, ramps
     'effects.drag.model="crossflow"'],
    ['effects.viscosity.model="axial"', "solver.jacobian_reuse=5"],  # whipping, modified Newton
])
def test_compiled_step_equals_the_python_loop(overrides):
    """The compiled step (ga_kernel) follows the rules of the Python Newton loop
    (tests/reference_newton.py): the same
    accepted steps, corrections and factorizations, the same states up to round-off
    (its band LU is not LAPACK's)."""
    _assert_compiled_equals_reference("scenes/paper_drop.toml", overrides)


def test_compiled_jump_start_equals_the_python_loop():
    """Table 3's velocity jumps (t = 0 and 0.08 s): the backward Euler start of the
    compiled step control follows the Python loop's (tests/reference_newton.py)."""
    _assert_compiled_equals_reference("paper_piecing", [])


def _assert_compiled_equals_reference(scene, overrides):
    """The compiled step and tests/reference_newton.py over 0.1 s of ``scene``: the same
    accepted and rejected steps, corrections and factorizations within 2, states within 1e-8."""
    from yarn_env.scene import load_scene
    from yarn_env.runtime.simulate import simulate
    sc = load_scene(scene, overrides + ["run.t_end=0.1", "run.report_times=[0.1]"])
    runs = []
    for kind in (GeneralizedAlpha, ReferenceGeneralizedAlpha):
        integ = kind(dt=sc.solver.dt, rho_inf=sc.solver.rho_inf, newton_tol=sc.solver.newton_tol,
                     max_iter=sc.solver.newton_max_iter, jacobian_reuse=sc.solver.jacobian_reuse)
        runs.append(simulate(sc, integrator=integ))
    fast, slow = runs
    assert fast.steps == slow.steps >= 0.1 / sc.solver.dt and fast.rejected == slow.rejected
    assert abs(fast.stats["newton_iterations"] - slow.stats["newton_iterations"]) <= 2
    assert abs(fast.stats["factorizations"] - slow.stats["factorizations"]) <= 2
    assert np.max(np.abs(fast.q - slow.q)) < 1e-8


def _after_jump(start_h, dt, on_step=None):
    """The yarn of Case 2 at rest, its gripper set to 3 m/s along y, 10 ms later."""
    from yarn_env.scene import load_scene
    sc = load_scene("paper_piecing", [f"solver.dt={dt!r}"])
    m = build_model(sc)
    integ = GeneralizedAlpha(dt=dt, rho_inf=sc.solver.rho_inf, newton_tol=1e-8,
                             max_iter=sc.solver.newton_max_iter)
    if start_h is not None:
        integ.start_h = start_h
    s = m.initial_state()
    integ.prepare(m, s)
    m.set_drive_velocity(s, [0.0, 3.0, 0.0])
    integ.advance(m, s, 0.01, on_step)
    return m.positions(s.q)


def test_jump_start_steps_and_accuracy():
    """After a velocity jump the steps are start_h, 2 start_h, ... up to dt, and the
    yarn 10 ms later is closer to fine steps (dt 1e-5 s) than with the halvings
    (measured 0.02-0.1 vs 0.07-0.11 mm after random commands)."""
    times = []
    start = _after_jump(None, 1e-3, lambda st: times.append(st.t))
    h = np.diff([0.0] + times)
    assert np.allclose(h[:7], 1e-5 * 2.0 ** np.arange(7)) and np.allclose(h[7:-1], 1e-3)
    fine = _after_jump(0.0, 1e-5)
    halved = _after_jump(0.0, 1e-3)
    err = lambda p: np.max(np.linalg.norm(p - fine, axis=1))  # noqa: E731
    assert err(start) < 0.5 * err(halved), (err(start), err(halved))


@pytest.mark.parametrize("viscosity, drag", [("axial", "paper"), ("axial", "crossflow"),
                                             ("relaxation", "paper"), ("relaxation", "crossflow")])
def test_paper_piecing_undamped_bending_without_step_failures(viscosity, drag):
    """Case 2 with a viscosity that leaves bending and torsion undamped: the section
    gradients turn by up to 0.3 per step after the velocity jumps and some steps need
    up to about 70 Newton corrections (385 rejected steps before the Newton changes;
    2-10 with the old limit of 25 corrections). At most one is rejected: the hardest
    steps stall near the round-off floor of the correction, and whether one of them
    ends a few 1e-8 above ``newton_tol`` after 100 corrections depends on round-off
    (it happens in one of the four cases with the compiled band LU, in none with
    LAPACK's; the step is then halved and the run goes on)."""
    from yarn_env.scene import load_scene
    from yarn_env.runtime.simulate import simulate
    # on the cable element: with bending undamped the whip folds elements past the rod's
    # twist measure (the parallel transport between a node's tangents), where its Newton
    # iteration fails (docs/model.md, "Objective damping in 3D")
    sc = load_scene("scenes/paper_piecing.toml", ['model.element="cable"',
                                                  f'effects.viscosity.model="{viscosity}"',
                                                  f'effects.drag.model="{drag}"'])
    tr = simulate(sc, record=False)
    assert tr.rejected <= 1 and np.all(np.isfinite(tr.snapshots))


def test_a_term_without_a_compiled_slot_is_refused():
    """One Newton: generalized-alpha steps only models whose terms are all compiled; a
    term that declares no ``fused_slot`` is named in the error (no silent slow path)."""
    from yarn_env.physics.fused import FusedTerms
    from yarn_env.physics.terms.base import ForceTerm

    class Custom(ForceTerm):
        name = "custom"

        def add_force(self, q, v, t, out):
            pass

    m = build_model(make_scene())
    terms = m.terms + (Custom(),)
    object.__setattr__(m, "terms", terms)
    object.__setattr__(m, "fused", FusedTerms.build(m.n_el, m.n_dof, m.node_dof, terms))
    assert m.fused is None
    with pytest.raises(ValueError, match="Custom"):
        GeneralizedAlpha().prepare(m, m.initial_state())


def test_settings_changed_between_advances_take_effect(modal_cantilever):
    """The compiled step control reads the attributes of every advance: a step halved
    after a first advance doubles the steps of the next one, and the state is that of
    an integrator that had the new step for that advance from its start."""
    m, v0 = modal_cantilever
    runs = []
    for switch in (True, False):
        ga = GeneralizedAlpha(dt=1e-3, jacobian_reuse=1)
        s = m.initial_state()
        s.v[:] = v0
        ga.prepare(m, s)
        ga.advance(m, s, 0.004)
        assert ga.steps == 4
        if switch:
            ga.dt = 5e-4
            ga.advance(m, s, 0.008)
            assert ga.steps == 4 + 8
            ga.dt = 1e-3
            ga.advance(m, s, 0.010)
            assert ga.steps == 4 + 8 + 2
        else:
            ga.advance(m, s, 0.010)
            assert ga.steps == 4 + 6
        runs.append(s.q.copy())
    # the halved steps changed the motion (by the step's error, not by more)
    assert 0 < np.abs(runs[0] - runs[1]).max() < 1e-4


def test_a_full_record_pauses_the_advance_at_its_last_step(modal_cantilever):
    """An advance stops when its StepRecord is full (returns False) and goes on from there
    when called again: the recorded steps are those that on_step sees, bit for bit."""
    from yarn_env.solvers.base import StepRecord

    m, v0 = modal_cantilever
    seen = []
    _run(m, v0, GeneralizedAlpha(dt=1e-3), 0.008, on_step=lambda s: seen.append((s.t, s.q.copy())))
    ga, rec = GeneralizedAlpha(dt=1e-3), StepRecord(3, m.n_dof)
    s = m.initial_state()
    s.v[:] = v0
    ga.prepare(m, s)
    got, calls = [], []
    while True:
        rec.clear()
        done = ga.advance(m, s, 0.008, record=rec)
        calls.append((done, rec.n, ga.steps, s.t))
        got += [(rec.t[i], rec.q[i].copy()) for i in range(rec.n)]
        if done:
            break
    assert [c[:3] for c in calls] == [(False, 3, 3), (False, 3, 6), (True, 2, 8)]
    assert calls[0][3] == seen[2][0] and calls[1][3] == seen[5][0]
    assert len(got) == len(seen) == 8
    assert all(t == u and q.tobytes() == p.tobytes() for (t, q), (u, p) in zip(got, seen))


# ----------------------------------------------------------------------------
# RK45: the explicit step estimated before the run, memory flat
# ----------------------------------------------------------------------------

def _rk45_case1(extra=()):
    from yarn_env.solvers import make_integrator
    from yarn_env.physics.model import build_model
    from yarn_env.scene import load_scene
    scene = load_scene(DROP, ['solver.integrator="rk45"', "model.elements=2", 'model.element="beam"']
                       + list(extra))
    model = build_model(scene)
    state = model.initial_state()
    integ = make_integrator(scene.solver)
    integ.prepare(model, state)
    return model, state, integ


@pytest.mark.parametrize("extra, horizon", [
    (["effects.viscosity.eta=0"], 5e-4),   # elastic section modes: about 1e-6 s
    (["model.elements=8"], 2e-8),         # Case 1's continuum viscosity: about 1e-10 s
])
def test_rk45_step_estimate_bounds_the_step_it_takes(extra, horizon):
    """The step controller of a stiff explicit run hovers near the stability limit
    ``3.3 / |lambda|_max``: the mean step is within a factor 2.5 below to 1.5 above
    (measured: 0.41 without viscosity, where the tolerance also limits; 1.23 with it)."""
    from yarn_env.solvers.rk45 import explicit_step_estimate
    model, state, integ = _rk45_case1(extra)
    h_est, lam = explicit_step_estimate(model, state)
    integ.advance(model, state, horizon)
    mean = horizon / integ.steps
    assert h_est / 2.5 < mean <= 1.5 * h_est, (mean, h_est)


def test_rk45_refuses_a_run_that_would_take_absurdly_long(capsys):
    """The issue's command: Case 1 (continuum viscosity) for 1 ms."""
    import time
    start = time.perf_counter()
    assert main(["simulate", DROP, "--set", 'solver.integrator="rk45"', "--set", "run.t_end=0.001",
                 "--set", "run.report_times=[0.001]"]) == 2
    assert time.perf_counter() - start < 30
    line = one_error_line(capsys)
    assert line.startswith("rk45: the stiffest mode of this model")
    assert "generalized-alpha" in line and "steps" in line


def test_rk45_keeps_only_the_state_it_reports():
    import tracemalloc
    model, state, integ = _rk45_case1(["effects.viscosity.eta=0"])
    integ.advance(model, state, 1e-5)          # warm-up: imports and first-call caches
    steps0 = integ.steps
    tracemalloc.start()
    integ.advance(model, state, 1e-3)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    steps = integ.steps - steps0
    kept_by_solve_ivp = steps * (2 * model.free.size + 1) * 8   # every step's y and t
    assert steps > 500 and peak < 0.25 * kept_by_solve_ivp, (peak, kept_by_solve_ivp)
