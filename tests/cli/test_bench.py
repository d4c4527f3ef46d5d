"""Smoke and logic tests of the benchmark tools (yarn_env.tools.bench): seconds, not minutes."""
from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from yarn_env import bench
from yarn_env.tools.cli import main
from yarn_env.physics.model import build_model

from tests.helpers import one_error_line


def short(elements=4, t_end=0.01, extra=()):
    scene = bench.variant(bench.CASE["case1"], bench.ga(elements, 1e-3, 0.5) + list(extra))
    return bench.horizon(scene, t_end)


@pytest.fixture(scope="module")
def runs():
    return {n: bench.run_once(short(n)) for n in (4, 8)}


def test_points_along_the_straight_yarn():
    scene = short(4)
    model = build_model(scene)
    kind = model.element.name
    pts = bench.points_along(model.q0, model.n_el, scene.yarn.length, 17, kind)
    expect = np.zeros((17, 3))
    expect[:, 0] = np.linspace(0.0, scene.yarn.length, 17)
    assert np.allclose(pts, expect, atol=1e-15)
    # at the nodes the interpolation returns the nodes
    q = model.q0 + np.random.default_rng(0).normal(scale=1e-3, size=model.q0.size)
    nodes = model.positions(q)
    assert np.allclose(bench.points_along(q, model.n_el, scene.yarn.length, 5, kind), nodes)


def test_error_of_a_run_against_itself_is_zero(runs):
    r = runs[4]
    assert r.ok and r.q.shape == (1, 6 * 5)          # 4 cable elements: 5 nodes of 6
    assert bench.trajectory_error(r, r) == 0.0
    assert bench.node_difference(r, r) == 0.0


def test_error_against_another_mesh_is_positive_and_small(runs):
    e = bench.trajectory_error(runs[4], runs[8])
    assert 0.0 < e < 5e-3          # 10 ms of Case 1: the meshes differ by far less than a mm-scale
    assert e == pytest.approx(bench.trajectory_error(runs[8], runs[4]))
    with pytest.raises(ValueError):
        bench.node_difference(runs[4], runs[8])


def test_extrapolation_multiplies_by_the_horizon_ratio():
    assert bench.extrapolate_wall(2.0, 0.005, 0.6) == pytest.approx(2.0 * 120)
    assert bench.extrapolate_wall(1.0, 0.6, 0.6) == 1.0


def test_pareto_and_time_at_error():
    # a second-order line: error = t^-2
    pts = [(t, t ** -2.0) for t in (1.0, 2.0, 4.0, 8.0)] + [(5.0, 1.0)]  # (5, 1) is dominated
    front = bench.pareto(pts)
    assert front == [(1.0, 1.0), (2.0, 0.25), (4.0, 0.0625), (8.0, 1 / 64)]
    t, how = bench.time_at_error(pts, 0.5 ** -2.0 * 0.25 ** 2)   # error 0.25 -> t = 2
    assert how == "interpolated" and t == pytest.approx(2.0)
    t, how = bench.time_at_error(pts, 1 / 9)                     # between 2 and 4 -> t = 3
    assert how == "interpolated" and t == pytest.approx(3.0)
    assert bench.time_at_error(pts, 2.0) == (1.0, "at most")
    assert bench.time_at_error(pts, 1e-4) == (8.0, "below floor")
    t, how = bench.time_at_error(pts, 1 / 256, extrapolate=True)
    assert how == "extrapolated" and t == pytest.approx(16.0)


def test_repeats_fall_with_the_run_time():
    for quick in (False, True):
        n = [bench.repeats_for(w, quick) for w in (0.01, 0.4, 1.5, 5.0, 60.0)]
        assert n == sorted(n, reverse=True) and n[-1] == 1 and n[0] >= 3


def test_timed_keeps_the_median_and_the_cap_stops_a_run():
    r = bench.timed(short(4, 0.005), repeats=3)
    assert r.ok and len(r.walls) == 3 and r.wall_s == pytest.approx(float(np.median(r.walls)))
    capped = bench.run_once(short(4, 0.05), cap_s=0.0)
    assert capped.status == "capped" and capped.q is None and capped.t_reached < 0.05
    assert math.isnan(bench.trajectory_error(capped, r))


def test_csv_has_the_expected_columns(tmp_path, runs):
    case = bench.CASE["case1"]
    row = bench._row("mesh-time", case, "GA rho 0.5, 4 el", runs[4],
                     bench.trajectory_error(runs[4], runs[8]), "ok")
    skipped = bench._row("mesh-time", case, "GA rho 0.5, 2 el", None, math.nan, "skipped: test",
                         scene=short(2))
    path = tmp_path / "accuracy.csv"
    bench.write_csv(path, bench.ACCURACY_COLUMNS, [row, skipped])
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == bench.ACCURACY_COLUMNS
    assert rows[0]["elements"] == "4" and float(rows[0]["error_m"]) > 0
    assert rows[0]["integrator"] == "generalized-alpha" and rows[0]["status"] == "ok"
    assert rows[1]["elements"] == "2" and rows[1]["wall_s"] == "" and rows[1]["status"] == "skipped: test"


def test_reference_round_trip(tmp_path, runs):
    path = tmp_path / "ref.npz"
    bench.save_reference(path, runs[8])
    back = bench.load_reference(path, short(4))
    assert back is not None and back.n_el == 8
    assert bench.trajectory_error(back, runs[8]) == 0.0
    # a reference for other effects is not reused
    other = bench.variant(short(4), drop=("drag",))
    assert bench.load_reference(path, other) is None


def test_variant_drops_effects_and_rk45_overrides():
    s = bench.variant(bench.CASE["case1"], bench.rk45(4, 1e-5), drop=("viscosity", "drag"))
    assert s.effects.names() == ("gravity",)
    assert s.solver.integrator == "rk45" and s.solver.rtol == 1e-5 and s.model.elements == 4
    assert bench.format_table(("a", "b"), [("x", 1.5)]).splitlines()[2].split() == ["x", "1.5"]


def test_the_accuracy_sweep_has_the_element_as_an_axis(tmp_path, runs):
    """Every element of the axis gets its reference, its next-coarser reference and the
    same elements x dt x rho runs; each is saved and reloaded only for its own element
    (the default element's under the name ``speed`` and ``effects`` read)."""
    st = bench.QUICK
    assert st.element_axis == ("cable", "beam")
    plan = bench.accuracy_plan(bench.CASE["case1"], st)
    for elem in st.element_axis:
        mine = [j for j in plan if j.params.get("element") == elem]
        assert all(j.scene.model.element == elem for j in mine)
        assert sum(j.study == "reference" for j in mine) == 2
        assert sum(j.study == "mesh-time" for j in mine) == (len(st.elements) * len(st.dts)
                                                              * len(st.rhos))
    case = bench.CASE["case1"]
    paths = {e: bench.reference_path(tmp_path, case, "quick", e) for e in st.element_axis}
    assert paths["cable"].name == "reference_case1_quick.npz" and len(set(paths.values())) == 2
    bench.save_reference(paths["cable"], runs[8])                 # a cable run (the default)
    assert bench.load_reference(paths["cable"], short(4)) is not None
    assert bench.load_reference(paths["cable"], short(4, extra=['model.element="beam"'])) is None


def test_the_effects_table_runs_every_variant_and_notes_the_two_section_laws(tmp_path):
    """``yarn-env bench effects --quick`` end to end (Case 1, one repeat each, about 5 s): a
    row per variant, the bundled scene 0 m from itself, dropping an effect moves the yarn,
    and the note gives the distance between the two section laws at nu 0.3."""
    from yarn_env.tools.bench.effects import CONTINUUM_NU03, EFFECT_VARIANTS, bench_effects

    rows = bench_effects(True, tmp_path)
    assert [r["variant"] for r in rows] == [label for label, _, _ in EFFECT_VARIANTS]
    assert all(r["status"] == "ok" for r in rows)
    by = {r["variant"]: r for r in rows}
    assert by["bundled scene"]["diff_to_bundled_m"] == 0.0
    assert by["gravity only"]["diff_to_bundled_m"] > 1e-3
    note = by[CONTINUUM_NU03]["note"]
    assert note.endswith("m from ecm at nu 0.3") and float(note.split()[0]) > 0.0
    assert by["beam element (nodal)"]["formulation"] == "nodal"
    with open(tmp_path / "effects.csv") as f:
        assert len(list(csv.DictReader(f))) == len(EFFECT_VARIANTS)


def test_points_along_the_rod_reads_its_centre_line_only():
    """The rod's coordinates hold the directors after the centre line (a full ``bench
    accuracy`` on the rod scenes failed on that layout)."""
    from yarn_env.scene import load_scene
    scene = load_scene("paper_piecing")
    model = build_model(scene)
    q = model.q0 + np.random.default_rng(1).normal(scale=1e-3, size=model.q0.size)
    assert q.size > 6 * (model.n_el + 1)
    pts = bench.points_along(q, model.n_el, scene.yarn.length, 9, "rod")
    assert np.allclose(pts, model.positions(q))


# ----------------------------------------------------------------------------
# bench --out: checked before the sweep
# ----------------------------------------------------------------------------

def _no_bench(monkeypatch):
    from yarn_env import bench

    def boom(*args, **kwargs):
        raise AssertionError("the benchmark ran before its output was checked")

    for name in ("bench_accuracy", "bench_speed", "bench_effects"):
        monkeypatch.setattr(bench, name, boom)


@pytest.mark.parametrize("what", ["accuracy", "speed", "effects"])
def test_bench_out_that_is_a_file_is_refused_first(capsys, tmp_path, monkeypatch, what):
    _no_bench(monkeypatch)
    out = tmp_path / "bench_out"
    out.write_text("precious")
    assert main(["bench", what, "--quick", "--out", str(out)]) == 2
    line = one_error_line(capsys)
    assert str(out) in line and "not a folder" in line
    assert out.read_text() == "precious"


def test_bench_output_file_that_is_a_folder_is_refused_first(capsys, tmp_path, monkeypatch):
    _no_bench(monkeypatch)
    (tmp_path / "speed.csv").mkdir()
    assert main(["bench", "speed", "--quick", "--out", str(tmp_path)]) == 2
    assert f"{tmp_path / 'speed.csv'}: is a folder" in one_error_line(capsys)


def test_bench_out_folder_cannot_be_created(capsys, tmp_path, monkeypatch):
    _no_bench(monkeypatch)
    (tmp_path / "file").write_text("x")
    assert main(["bench", "effects", "--out", str(tmp_path / "file" / "sub")]) == 2
    assert "cannot create the folder" in one_error_line(capsys)
