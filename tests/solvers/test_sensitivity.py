"""Derivatives through the implicit step (:mod:`yarn_env.solvers.sensitivity`,
:mod:`yarn_env.policies.gradient`): against central finite differences of whole runs, on
Case 2 and through contact with the hook's wire, and the scope's errors."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from yarn_env.errors import UsageError
from yarn_env.physics.model import build_model
from yarn_env.policies.gradient import schedule_gradient
from yarn_env.scene import load_scene
from yarn_env.solvers import make_integrator
from yarn_env.solvers.sensitivity import TangentRun, force_jacobians

ROOT = Path(__file__).resolve().parents[2]
#: Newton converged to rounding: finite differences of whole runs then see the discrete map
TIGHT = ["solver.newton_tol=1e-11"]


def _phases(scene):
    return [(list(p.velocity), p.duration) for p in scene.gripper.schedule]


def _perturbed(phases, i, c, d):
    out = [(list(v), t) for v, t in phases]
    out[i][0][c] += d
    return out


def test_case2_margin_gradient_matches_finite_differences():
    """Case 2 (Table 3 on paper_piecing): the eye margin's derivative in one velocity
    component of each phase within 1e-4 of central differences of whole runs (measured
    2e-7; the differences' step 1e-5 m/s: at 1e-4 their own truncation is 3e-6)."""
    scene = load_scene(ROOT / "scenes/paper_piecing.toml", overrides=TIGHT)
    phases = _phases(scene)
    dims = [(0, 1), (1, 2), (2, 1)]
    g = schedule_gradient(scene, phases, dims=dims, hold=0.0)
    assert g.steps > 50 and np.all(np.isfinite(g.grad))
    eps = 1e-5
    fd = np.array([(schedule_gradient(scene, _perturbed(phases, i, c, eps), dims=[(0, 0)],
                                      hold=0.0).margin
                    - schedule_gradient(scene, _perturbed(phases, i, c, -eps), dims=[(0, 0)],
                                        hold=0.0).margin) / (2 * eps) for i, c in dims])
    assert np.abs(fd).min() > 1e-3          # every component moves the margin
    assert np.abs(g.grad - fd).max() <= 1e-4 * np.abs(fd).max(), (g.grad, fd)


def _contact_run(scene, phases, dim, t_end):
    """The free end's position (3,) at ``t_end`` [s] and, with the tangents, its derivative
    in the velocity component ``dim``; and the steps with a contact force."""
    model = build_model(scene)
    integ = make_integrator(scene.solver)
    state = model.initial_state()
    integ.reset()
    integ.prepare(model, state)
    run = TangentRun(model, integ, 1)
    run.start(state)
    contact = [t for t in model.terms if type(t).__name__ == "ContactTerm"]
    touching = []

    def on_step(s):
        run.step(s)
        f = np.zeros(model.n_dof)
        contact[0].add_force(s.q, s.v, s.t, f)
        touching.append(np.abs(f).max() > 0.0)

    dt = scene.env.control_dt
    t, k = 0.0, 0
    for i, (v, duration) in enumerate(phases + [([0.0, 0.0, 0.0], 1.0)]):
        for _ in range(round(duration / dt)):
            if (k + 1) * dt > t_end + 1e-12:
                return state.q[:3].copy(), run.dq[:3, 0].copy(), sum(touching)
            model.set_drive_velocity(state, v, 0.0)
            rate = np.zeros((3, 1))
            if i == dim[0]:
                rate[dim[1], 0] = 1.0
            run.set_drive_rate(rate)
            integ.advance(model, state, (k + 1) * dt, on_step=on_step)
            k += 1
    raise AssertionError("t_end beyond the schedule")


def test_tangent_through_contact_with_the_wire_matches_finite_differences():
    """piecing_contact: the yarn strikes the hook's wire at t = 0.183 s and bounces; the
    free end's derivative at 0.19 s (grown 100x within the strike) within 1e-4 of central
    differences of whole runs (measured 3e-6; 1e-7 m/s, small enough that the strike's
    steps are the same)."""
    scene = load_scene(ROOT / "scenes/piecing_contact.toml", overrides=TIGHT)
    phases = _phases(scene)
    x, dx, touching = _contact_run(scene, phases, (0, 1), 0.19)
    assert touching >= 2                         # the wire pushed on the yarn
    eps = 1e-7
    xp = _contact_run(scene, _perturbed(phases, 0, 1, eps), (0, 1), 0.19)[0]
    xm = _contact_run(scene, _perturbed(phases, 0, 1, -eps), (0, 1), 0.19)[0]
    fd = (xp - xm) / (2 * eps)
    assert np.abs(fd).max() > 1.0
    assert np.abs(dx - fd).max() <= 1e-4 * np.abs(fd).max(), (dx, fd)


def test_coloured_jacobians_equal_the_dense_differences():
    """Three colours of nodes: the coloured differences equal one coordinate at a time
    (the element couples only its two nodes), also with the yarn pressed on a wire."""
    scene = load_scene(ROOT / "scenes/piecing_contact.toml")
    model = build_model(scene)
    rng = np.random.default_rng(0)
    state = model.initial_state()
    q = state.q + 1e-4 * rng.standard_normal(model.n_dof)
    v = 0.1 * rng.standard_normal(model.n_dof)
    Kq, Kv = force_jacobians(model, q, v, 0.0)
    f = model.free
    for j in rng.choice(model.n_dof, 12, replace=False):
        for base, jac, eps in ((q, Kq, 1e-7), (v, Kv, 1e-6)):
            xp, xm = base.copy(), base.copy()
            xp[j] += eps
            xm[j] -= eps
            if base is q:
                d = (model.force(xp, v, 0.0) - model.force(xm, v, 0.0))[f] / (2 * eps)
            else:
                d = (model.force(q, xp, 0.0) - model.force(q, xm, 0.0))[f] / (2 * eps)
            assert np.allclose(jac[:, j], d, rtol=1e-9, atol=1e-9 * np.abs(d).max() + 1e-12)


def test_out_of_scope_runs_are_refused():
    scene = load_scene(ROOT / "scenes/paper_piecing.toml", overrides=["gripper.ramp=0.002"])
    with pytest.raises(UsageError, match="gripper.ramp"):
        schedule_gradient(scene, _phases(scene))
    scene = load_scene(ROOT / "scenes/paper_piecing.toml", overrides=['solver.integrator="rk45"'])
    with pytest.raises(UsageError, match="generalized-alpha"):
        TangentRun(build_model(scene), make_integrator(scene.solver), 1)
    scene = load_scene(ROOT / "scenes/paper_piecing.toml")
    with pytest.raises(UsageError, match="dims"):
        schedule_gradient(scene, _phases(scene), dims=[(3, 1)])
