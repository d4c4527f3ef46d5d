"""Adding a force term is one module and its registry entries: a term written here, in the
test, joins the scene parser, the model and the compiled generalized-alpha step.

The toy term is an elastic foundation that pulls the centre line towards a rest line
shifted by ``shift`` [m]: a force density ``-rho_l omega^2 (r(x) - r_rest(x))``, whose
generalized force is ``Q = -omega^2 M (q - q_rest)`` with the consistent mass ``M``. A
rigid translation feels no elastic force, so a free yarn released at rest from the
straight line swings as a whole, ``r(t) = r_0 - shift + shift cos(omega t)``, on any mesh.
"""
from __future__ import annotations

from dataclasses import dataclass
import sys
from typing import NamedTuple

import numpy as np
import pytest
from numba import njit
from numba.core.caching import NullCache
from numba.core.registry import CPUDispatcher

from tests.conftest import make_scene
import yarn_env.solvers  # noqa: F401  (the compiled step: its dispatchers are loaded)
from yarn_env.physics import effects, fused
from yarn_env.physics.kernels import _scatter_elements
from yarn_env.physics.model import build_model, section_frame
from yarn_env.physics.terms.base import ForceTerm
from yarn_env.scene_fields import _check_keys, _float, _vec3
from yarn_env.runtime.simulate import simulate


class FoundationData(NamedTuple):
    me: np.ndarray        # (n_e, n_e) omega^2 times the element's consistent mass [N/m]
    q_rest: np.ndarray    # (n_dof,) the rest line [m, -]


@njit
def _foundation_force(q, v, n_el, d, out):
    ne = d.me.shape[0]
    s = ne // 2
    for e in range(n_el):
        for i in range(ne):
            acc = 0.0
            for j in range(ne):
                acc += d.me[i, j] * (q[s * e + j] - d.q_rest[s * e + j])
            out[s * e + i] -= acc


@njit
def _foundation_matrix(q, v, n_el, d, cq, cv, free_index, ab, off, ke_all, ke):
    for e in range(n_el):
        ke_all[e] = d.me
    _scatter_elements(ke_all, free_index, ke.shape[0] // 2, cq, ab, off)


class FoundationTerm(ForceTerm):
    name = "foundation"
    fused_slot = "test_foundation"

    def __init__(self, n_el, me, q_rest):
        self.n_el, self.me, self.q_rest = n_el, me, q_rest

    def fused_data(self):
        return FoundationData(self.me, self.q_rest)

    def add_force(self, q, v, t, out):
        _foundation_force(q, v, self.n_el, self.fused_data(), out)


@dataclass(frozen=True)
class FoundationSpec:
    omega: float
    shift: tuple

    @classmethod
    def parse(cls, t):
        s = "effects.foundation"
        _check_keys(s, t, ("omega", "shift"))
        return cls(_float(s, t, "omega", lo=0, hi=1e4, unit="rad/s"),
                   _vec3(s, t, "shift", default=(0.0, 0.0, 0.0), unit="m", bound=1.0))


def build_foundation(spec, scene, n_el, l, element):
    me = spec.omega ** 2 * np.kron(element.mass(l, scene.yarn.linear_density,
                                                scene.yarn.diameter), np.eye(3))
    s = element.node_dof
    frame = section_frame(scene.yarn.direction)
    q_rest = np.zeros(s * (n_el + 1))
    for n in range(n_el + 1):      # the straight reference line, shifted
        q_rest[s * n: s * n + 3] = (np.asarray(scene.yarn.start) + n * l * frame[:, 0]
                                    - np.asarray(spec.shift))
        q_rest[s * n + 3: s * n + s] = element.reference_gradients(frame)
    return FoundationTerm(n_el, np.ascontiguousarray(me), q_rest)


@pytest.fixture
def foundation(monkeypatch):
    """The toy effect registered for one test. The compiled step is specialized for its
    data class, which lives in this test module: that code is kept in memory only, out
    of numba's on-disk cache (whose index every later process reads)."""
    compiled = [m for name, m in list(sys.modules.items())
                if name.startswith("yarn_env.") and m is not None]
    for module in compiled:
        for obj in vars(module).values():
            if isinstance(obj, CPUDispatcher):
                monkeypatch.setattr(obj, "_cache", NullCache())
    fused.register_slot("test_foundation", FoundationData, _foundation_force, _foundation_matrix)
    effects.register_effect("foundation", FoundationSpec, build_foundation)
    yield
    effects.unregister_effect("foundation")
    fused.unregister_slot("test_foundation")


def _scene(dt, omega=2 * np.pi * 5.0, shift=(0.0, 0.0, 2e-3)):
    period = 2 * np.pi / omega
    return make_scene(model={"elements": 4, "element": "cable"},
                      effects={"foundation": {"omega": omega, "shift": list(shift)}},
                      solver={"dt": dt, "rho_inf": 1.0},
                      run={"t_end": period, "report_times": [period / 4, period / 2, period]})


def test_a_registered_term_is_parsed_built_and_fused(foundation, rng):
    sc = _scene(1e-3)
    assert sc.effects.names() == ("foundation",) and sc.effects.foundation.omega > 0
    m = build_model(sc)
    assert [t.name for t in m.terms] == ["elastic", "foundation"]
    assert m.fused is not None and [type(p) for p in m.fused.data()[1]][-1] is FoundationData
    # the fused sum is the sum of the terms (same kernels, same order: bit for bit)
    q = m.q0 + 1e-4 * rng.standard_normal(m.n_dof)
    v = 1e-2 * rng.standard_normal(m.n_dof)
    want = np.zeros(m.n_dof)
    for term in m.terms:
        term.add_force(q, v, 0.0, want)
    np.testing.assert_array_equal(m.force(q, v, 0.0), want)


def test_an_unregistered_effect_is_refused():
    from yarn_env.errors import SceneError
    with pytest.raises(SceneError, match="effects"):
        _scene(1e-3)


def test_a_registered_term_runs_in_the_compiled_step(foundation):
    """Released at rest, the yarn swings rigidly as ``shift cos(omega t)``; the step's error
    is second order in ``omega dt``."""
    omega, shift = 2 * np.pi * 5.0, np.array([0.0, 0.0, 2e-3])
    errors = []
    for dt in (2e-3, 1e-3):
        sc = _scene(dt, omega, shift)
        tr = simulate(sc, record=False)
        m = build_model(sc)
        r0 = m.positions(m.q0)
        err = 0.0
        for t, snap in zip(tr.report_times, tr.snapshots):
            exact = r0 - shift + shift * np.cos(omega * t)
            err = max(err, float(np.max(np.abs(snap - exact))))
        errors.append(err)
    # rho_inf = 1: the trapezoidal rule, whose relative period error is (omega dt)^2 / 12; at
    # t = T / 4 (the largest report error) the phase lag omega t (omega dt)^2 / 12 moves the
    # yarn by |shift| pi / 2 (omega dt)^2 / 12 = 1.03e-6 m at dt = 2e-3 s
    predicted = np.linalg.norm(shift) * np.pi / 2 * (omega * 2e-3) ** 2 / 12
    assert errors[0] < 1.2 * predicted
    assert 3.5 < errors[0] / errors[1] < 4.5
