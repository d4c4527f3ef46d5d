"""Static equilibrium by Newton's method with adaptive load stepping.

Solves ``Q_free(q; lambda) = 0`` for the free coordinates, raising the load
factor ``lambda`` (which scales the load terms, e.g. gravity) from 0 to 1.
An increment whose Newton iteration fails is halved; the converged state of
each increment is the start of the next (a simple continuation that follows
a clamped yarn into large deflection).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConvergenceError, SceneError
from ..physics.model import Model, build_model
from ..scene import Scene


@dataclass
class StaticResult:
    """Equilibrium ``q (n_dof,)``, node ``positions (n_nodes, 3)`` [m],
    total Newton ``iterations``, ``load_steps`` taken, final ``residual`` [N]."""

    q: np.ndarray
    positions: np.ndarray
    iterations: int
    load_steps: int
    residual: float


def support_text(scene: Scene) -> str:
    """Why the ends may not support a static equilibrium ("" when an end is clamped)."""
    kinds = (scene.ends.start, scene.ends.end)
    held = [k for k in kinds if k != "free"]
    if not held:
        return "no support: both ends are free, nothing holds the yarn against its loads"
    if "clamped" in held or ("gripper" in held and scene.gripper.clamp):
        return ""
    if any(hold.clamp for _, hold in scene.ends.holds()):
        return ""
    return (f"the yarn has no clamped support: with ends {kinds[0]}/{kinds[1]} it can turn "
            "rigidly about a held point or axis, which no static stiffness resists; clamp an end "
            "(ends.start or ends.end = \"clamped\")")


def _newton(model: Model, q, lam, tol, max_iter, band):
    f = model.free
    zero_v = np.zeros(model.n_dof)
    Q = np.empty(model.n_dof)
    q = q.copy()
    scale = None
    for it in range(1, max_iter + 1):
        model.force(q, zero_v, 0.0, out=Q, load_factor=lam)
        model.newton_matrix(band, q, zero_v, 0.0, 0.0, 1.0, 0.0)
        if not band.factor():
            return None, it, np.inf
        dq = band.solve(Q[f])   # K dq = Q  (K = -dQ/dq)
        step = float(np.max(np.abs(dq)))
        if not np.isfinite(step):
            return None, it, np.inf
        # damp very large corrections (a tenth of the yarn length at most)
        limit = 0.1 * model.scene.yarn.length
        if step > limit:
            dq *= limit / step
        q[f] += dq
        if step <= tol:
            model.force(q, zero_v, 0.0, out=Q, load_factor=lam)
            return q, it, float(np.max(np.abs(Q[f])))
        if scale is not None and step > 1e3 * scale:
            return None, it, step
        scale = step if scale is None else min(scale, step)
    return None, max_iter, step


def solve_static(scene: Scene, model: Model | None = None) -> StaticResult:
    """Static equilibrium of ``scene`` under its loads (velocity terms vanish)."""
    model = build_model(scene) if model is None else model
    support = support_text(scene)
    if support.startswith("no support"):
        raise SceneError("ends", f"{scene.ends.start}/{scene.ends.end}",
                         "an end that holds the yarn (pinned, clamped or gripper) for a static "
                         "equilibrium", support)
    if model.aux_terms:
        term = model.aux_terms[0][0]
        effect = dict(scene.effects.specs).get(term.name)
        raise SceneError(f"effects.{term.name}.model", getattr(effect, "model", None),
                         "a model without internal variables for a static equilibrium",
                         "the equilibrium of a term with internal variables depends on its "
                         "history: simulate the scene instead")
    spec = scene.static
    band = model.new_band()
    q = model.q0.copy()
    lam = 0.0
    dlam = 1.0 / spec.load_steps
    min_dlam = dlam / 2**spec.max_cuts
    iterations = 0
    steps = 0
    residual = np.inf
    while lam < 1.0 - 1e-14:
        target = min(1.0, lam + dlam)
        q_new, it, residual = _newton(model, q, target, spec.tol, spec.max_iter, band)
        iterations += it
        if q_new is None:
            dlam /= 2
            if dlam < min_dlam:
                raise ConvergenceError(f"static Newton failed at load factor {target:.4g}"
                                       + (f" ({support})" if support else ""),
                                       0.0, steps, residual, q,
                                       where=f"after {steps} accepted load steps")
            continue
        q, lam = q_new, target
        steps += 1
        if it <= 4:
            dlam = min(2 * dlam, 1.0)
    return StaticResult(q=q, positions=model.positions(q), iterations=iterations,
                        load_steps=steps, residual=residual)
