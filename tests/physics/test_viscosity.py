"""Viscosity models: Jacobians, dissipation, relaxation law, effect selection."""
import numpy as np
import pytest

from yarn_env.physics.model import build_model
from yarn_env.runtime.simulate import simulate

from tests.conftest import make_scene

ETA = 3.7e8   # Table 1, N s/m^2


def _visc_model(model, ends=("free", "free"), elements=2):
    sc = make_scene(model={"elements": elements},
                    effects={"viscosity": {"eta": ETA, "model": model}},
                    ends={"start": ends[0], "end": ends[1]})
    m = build_model(sc)
    return m, next(t for t in m.terms if t.name == "viscosity")


@pytest.mark.parametrize("model", ["continuum", "axial", "relaxation"])
def test_jacobians_against_finite_differences(model, rng):
    m, term = _visc_model(model)
    # the relaxation's part during a step from q0 with some viscous strains
    extra = ((term.part(1e-3 * rng.standard_normal(term.aux_size), m.q0, 1e-3),)
             if model == "relaxation" else ())
    q = m.q0 + 1e-2 * rng.standard_normal(m.n_dof)
    v = rng.standard_normal(m.n_dof)

    def Q(q, v):
        out = np.zeros(m.n_dof)
        term.add_force(q, v, 0.0, out, *extra)
        return out

    h = 1e-6
    Kfd, Cfd = np.zeros((m.n_dof, m.n_dof)), np.zeros((m.n_dof, m.n_dof))
    for i in range(m.n_dof):
        e = np.zeros(m.n_dof)
        e[i] = h
        Kfd[:, i] = -(Q(q + e, v) - Q(q - e, v)) / (2 * h)
        Cfd[:, i] = -(Q(q, v + e) - Q(q, v - e)) / (2 * h)
    band = m.new_band()
    band.zero()
    term.add_jacobian(q, v, 0.0, 1.0, 0.0, band, *extra)
    assert np.max(np.abs(band.to_dense() - Kfd)) < 1e-6 * np.max(np.abs(Kfd))
    band.zero()
    term.add_jacobian(q, v, 0.0, 0.0, 1.0, band, *extra)
    scale = max(np.max(np.abs(Cfd)), 1e-300)
    assert np.max(np.abs(band.to_dense() - Cfd)) <= 1e-6 * scale


@pytest.mark.parametrize("model", ["continuum", "axial"])
def test_kelvin_voigt_dissipation_never_negative(model, rng):
    m, term = _visc_model(model)
    for _ in range(20):
        q = m.q0 + 0.05 * rng.standard_normal(m.n_dof)
        v = rng.standard_normal(m.n_dof)
        assert term.dissipation(q, v, 0.0) >= 0.0


def test_axial_model_does_not_damp_bending():
    """A pure bending rate of a straight yarn has zero centre-line strain rate."""
    m, axial = _visc_model("axial")
    _, cont = _visc_model("continuum")
    v = np.zeros(m.n_dof)
    v[12 * 1 + 3 + 2] = 1.0      # rotate r_x of the middle node about y (bending rate)
    v[12 * 1 + 9 + 0] = -1.0     # with r_z, as a rigid section rotation
    assert axial.dissipation(m.q0, v, 0.0) < 1e-20
    assert cont.dissipation(m.q0, v, 0.0) > 0.0


def test_relaxation_is_a_maxwell_branch():
    """Stretch held constant: the viscous stress relaxes as exp(-t / tau), tau = eta / E_L."""
    m, term = _visc_model("relaxation")
    q = m.q0.copy()
    stretch = 1e-3
    q.reshape(-1, 12)[:, 0] *= 1 + stretch
    q.reshape(-1, 12)[:, 3] *= 1 + stretch
    aux = term.initial_aux(m.q0)
    e = term.strain(q)
    h = 0.05
    tau = ETA / 1.03e8
    aux = term.advance(m.q0, aux, q, h)   # step onto the constant stretch: e_v follows from 0
    sig0 = term.stress(q, aux)
    for _ in range(20):
        aux = term.advance(q, aux, q, h)
    sig = term.stress(q, aux)
    np.testing.assert_allclose(sig / sig0, np.exp(-20 * h / tau), rtol=1e-12)
    assert np.all(sig0 > 0) and np.allclose(e, e[0])


def test_scene_without_an_effect_never_runs_its_code(monkeypatch):
    """No drag or viscosity object is built, and their kernels are never called: the
    fused kernels are compiled with the present terms' parts only, and no term calls them."""
    import numba

    import yarn_env.physics.cable_kernels as ve  # the cable kernels of the viscosity
    import yarn_env.physics.contact_kernels as ck
    import yarn_env.physics.drag_kernels as dk
    import yarn_env.physics.fused as fused
    import yarn_env.physics.kernels as k

    def boom(*a, **kw):
        raise AssertionError("kernel of an absent effect was called")

    for name in ("cable_kv_force", "cable_kv_tangents", "_viscoelastic_force",
                 "_viscoelastic_tangents"):
        monkeypatch.setattr(ve, name, boom)

    for name in ("kv_force", "kv_jacobian", "fibre_force", "fibre_tangent", "_fibre_force",
                 "_fibre_tangent"):
        monkeypatch.setattr(k, name, boom)
    for mod in (dk, ck):
        for name in dir(mod):
            if (callable(getattr(mod, name)) and not name.startswith("__")
                    and getattr(getattr(mod, name), "__module__", None) == mod.__name__):
                monkeypatch.setattr(mod, name, boom)
    sc = make_scene(effects={"gravity": {"g": [0, 0, -9.81]}},
                    ends={"start": "free", "end": "gripper"},
                    gripper={"schedule": [{"velocity": [0.1, 0, 0], "duration": 0.01}]},
                    run={"t_end": 0.01})
    m = build_model(sc)
    assert [t.name for t in m.terms] == ["elastic", "gravity"]
    # the fused evaluation holds a part for each present term only: compiled afresh (the
    # kernels in use may come from the cache), the fused kernels resolve none of the
    # replaced names
    n_el, parts = data = m.fused.data()
    assert [type(p).__name__ for p in parts] == ["ElasticData", "LoadData"]
    q, v, out, band = m.q0.copy(), np.zeros(m.n_dof), np.zeros(m.n_dof), m.new_band()
    numba.njit(fused.terms_force.py_func)(q, v, data, out)
    numba.njit(fused.fused_newton_matrix.py_func)(q, v, data, m.mass.ab, 1.0, 1e-6, 1e-3,
                                                  band.free_index, band.ab, band.off,
                                                  m.fused._ke_all, m.fused._ke)
    tr = simulate(sc, model=m)
    assert tr.steps >= 10
    # the term-by-term path (statics, RK45's loads) calls no kernel of an absent effect either
    object.__setattr__(m, "fused", None)
    m.force(tr_q := m.q0 + 1e-3, v, 0.0, out=out, load_factor=0.5)
    m.newton_matrix(band, tr_q, v, 0.0, 1.0, 1e-6, 1e-3)
    assert np.all(np.isfinite(out))


@pytest.mark.parametrize("drag", ["paper", "crossflow"])
def test_paper_drop_continuum_viscosity_without_step_failures(drag):
    """Table 1 viscosity (the scene's "continuum" model) at dt = 1e-3: no step is cut."""
    from yarn_env.scene import load_scene
    sc = load_scene("scenes/paper_drop.toml", [f'effects.drag.model="{drag}"'])
    tr = simulate(sc, record=False)
    assert tr.steps == 600 and tr.rejected == 0
    assert np.all(np.isfinite(tr.snapshots))


@pytest.mark.parametrize("drag", ["paper", "crossflow"])
@pytest.mark.parametrize("model", ["axial", "relaxation"])
def test_paper_drop_other_viscosity_models_without_step_failures(model, drag):
    """The readings that leave bending undamped let the free end whip (about 3 m/s);
    Newton still converges at dt = 1e-3 (first 0.2 s: the whip and the swing)."""
    from yarn_env.scene import load_scene
    sc = load_scene("scenes/paper_drop.toml", [f'effects.viscosity.model="{model}"',
                                               f'effects.drag.model="{drag}"', "run.t_end=0.2",
                                               "run.report_times=[0.2]"])
    tr = simulate(sc, record=False)
    assert tr.steps == 200 and tr.rejected == 0
    assert np.all(np.isfinite(tr.snapshots))


@pytest.mark.parametrize("drag", ["paper", "crossflow"])
def test_paper_piecing_continuum_without_step_failures(drag):
    """Case 2 with its gripper velocity jumps (t = 0, 0.08, 0.13 s) at dt = 1e-3: no
    step is rejected; after each jump the step starts short and grows back."""
    from yarn_env.scene import load_scene
    sc = load_scene("scenes/paper_piecing.toml", [f'effects.drag.model="{drag}"'])
    tr = simulate(sc)
    assert tr.rejected == 0 and np.all(np.isfinite(tr.snapshots))
    h = np.diff(tr.times)
    for t_jump in (0.0, 0.08, 0.13):
        first = h[np.searchsorted(tr.times, t_jump + 1e-12) - 1]
        assert first < 0.5 * sc.solver.dt
    assert np.isclose(h.max(), sc.solver.dt)


@pytest.mark.parametrize("viscosity", ["continuum", "axial", "relaxation"])
def test_fused_evaluation_equals_the_sum_of_the_terms(viscosity, rng):
    """The one-call force and Newton matrix equal the term-by-term sums: bit for bit where
    every term has its own part, to round-off where the cable's elastic and Kelvin-Voigt
    terms are one joint part (``"continuum"``, ``"axial"``)."""
    from yarn_env.scene import load_scene
    sc = load_scene("scenes/paper_piecing.toml", [f'effects.viscosity.model="{viscosity}"',
                                                  'yarn.nu_LT=0.3', 'yarn.nu_TT=0.3'])
    m = build_model(sc)
    assert m.fused is not None
    q = m.q0 + 1e-3 * rng.standard_normal(m.n_dof)
    v = 0.3 * rng.standard_normal(m.n_dof)
    state = m.initial_state()
    step = dict(aux=state.aux + 1e-4, q_n=q, h=1e-3)   # an implicit step's internal variables
    Qf = m.force(q, v, 0.0, **step)
    bf = m.new_band()
    m.newton_matrix(bf, q, v, 0.0, 1.0, 2e-7, 8e-4, **step)
    object.__setattr__(m, "fused", None)
    Qt = m.force(q, v, 0.0, **step)
    bt = m.new_band()
    m.newton_matrix(bt, q, v, 0.0, 1.0, 2e-7, 8e-4, **step)
    if viscosity == "relaxation":
        np.testing.assert_array_equal(Qf, Qt)
        np.testing.assert_array_equal(bf.ab, bt.ab)
    else:
        assert np.abs(Qf - Qt).max() <= 1e-14 * np.abs(Qt).max()
        assert np.abs(bf.ab - bt.ab).max() <= 1e-14 * np.abs(bt.ab).max()


def test_the_relaxation_term_holds_no_run_data(rng):
    """The model is frozen: a run leaves the relaxation term as it was built (its viscous
    strains are in ``State.aux``), and a force is a function of its arguments alone."""
    from yarn_env.scene import load_scene
    sc = load_scene("scenes/paper_drop.toml", ['effects.viscosity.model="relaxation"',
                                               "run.t_end=0.01", "run.report_times=[0.01]"])
    m = build_model(sc)
    term = next(t for t, _ in m.aux_terms)
    before = {k: np.copy(v) for k, v in vars(term).items() if k != "_ke"}
    tr = simulate(sc, model=m)
    assert tr.steps > 0
    assert before.keys() == {k for k in vars(term) if k != "_ke"}
    for k, v in before.items():
        np.testing.assert_array_equal(np.asarray(getattr(term, k)), v, err_msg=k)
    q = m.q0 + 1e-4 * rng.standard_normal(m.n_dof)
    v = np.zeros(m.n_dof)
    a1, a2 = (1e-4 * rng.standard_normal(m.n_aux) for _ in range(2))
    f1 = m.force(q, v, 0.0, aux=a1)
    f2 = m.force(q, v, 0.0, aux=a2)
    assert np.any(f1 != f2)
    np.testing.assert_array_equal(m.force(q, v, 0.0, aux=a1), f1)
    # nothing stands in for the internal variables: without them an evaluation refuses
    with pytest.raises(ValueError, match="aux="):
        m.force(q, v, 0.0)
    with pytest.raises(ValueError, match="aux="):
        m.newton_matrix(m.new_band(), q, v, 0.0, 1.0, 1e-6, 1e-3)


def test_static_equilibrium_refuses_internal_variables():
    """A static equilibrium of a term with a history is not defined by the loads alone:
    ``solve_static`` names the effect's model instead of guessing the viscous strains."""
    from yarn_env.errors import SceneError
    from yarn_env.scene import load_scene
    from yarn_env.solvers.static import solve_static
    sc = load_scene("scenes/cantilever.toml", ['model.element="beam"', "effects.viscosity.eta=1e6",
                                               'effects.viscosity.model="relaxation"'])
    with pytest.raises(SceneError, match="effects.viscosity.model") as err:
        solve_static(sc)
    assert err.value.value == "relaxation"


@pytest.mark.parametrize("bending", ["vector", "objective"])
@pytest.mark.parametrize("viscosity", ["continuum", "axial"])
def test_joint_viscoelastic_part_equals_the_two_terms(viscosity, bending, rng):
    """The cable's elastic and Kelvin-Voigt terms are one compiled part (one pass over the
    points); its force, its exact Newton matrix and the mixed integration point matrix
    (axial forces linearized along a correction) equal the two terms' to round-off."""
    from yarn_env.physics import cable_kernels as cb
    from yarn_env.physics.kernels import scatter_elements
    from yarn_env.scene import load_scene
    sc = load_scene("scenes/paper_piecing.toml", ['model.element="cable"',
                                                  f'effects.viscosity.model="{viscosity}"',
                                                  f'effects.viscosity.bending="{bending}"'])
    m = build_model(sc)
    names = [type(p).__name__ for p in m.fused.data()[1]]
    assert names == ["CableViscoelasticData", "LoadData", "DragData"]
    el, kv = (next(t for t in m.terms if t.name == n) for n in ("elastic", "viscosity"))
    q = m.q0 + 1e-3 * rng.standard_normal(m.n_dof)
    v = 0.3 * rng.standard_normal(m.n_dof)
    dx = 1e-2 * rng.standard_normal(m.free.size)
    cq, cv = 2e-7, 8e-4
    fi = m.new_band().free_index
    for mode in (0, 1, 2):
        m.newton_iterate(q, v, dx, cq, cv, mode)
        fused = m.new_band()
        m.newton_matrix(fused, q, v, 0.0, 1.0, cq, cv)
        # the two terms with their own axial iterates
        ax = el.quad.ax[0]
        nm_e, nm_v = np.full_like(el._nm, np.nan), np.full_like(kv._nm, np.nan)
        cb.cable_axial_iterate(q, v, dx, fi, cq, cv, m.n_el, ax, el.EA, 0.0, mode, nm_e)
        cb.cable_axial_iterate(q, v, dx, fi, cq, cv, m.n_el, ax, 0.0, kv.etaA, mode, nm_v)
        ref = m.new_band()
        ref.copy_scaled_from(m.mass, 1.0)
        ke = np.zeros((m.n_el, 12, 12))
        cb.cable_elastic_tangents(q, m.n_el, el.quad.ax, el.quad.bd, el.EA, el.EI, ke, nm_e)
        scatter_elements(ke, ref.free_index, 6, cq, ref.ab, ref.off)
        cb.cable_kv_tangents(q, v, m.n_el, kv.quad.ax, kv.quad.bd, kv.etaA, kv.etaI, cq, cv, ke,
                             kv.delta2, nm_v)
        scatter_elements(ke, ref.free_index, 6, 1.0, ref.ab, ref.off)
        for t in m.terms:
            if t not in (el, kv):
                t.add_jacobian(q, v, 0.0, cq, cv, ref)
        assert np.abs(fused.ab - ref.ab).max() <= 1e-14 * np.abs(ref.ab).max(), mode
        if mode == 2:   # the linearized forces are not those at the state
            exact = m.new_band()
            m.newton_iterate(q, v, dx, cq, cv, 0)
            m.newton_matrix(exact, q, v, 0.0, 1.0, cq, cv)
            assert np.abs(exact.ab - fused.ab).max() > 1e-10 * np.abs(ref.ab).max()
    m.newton_iterate(q, v, dx, cq, cv, 0)
