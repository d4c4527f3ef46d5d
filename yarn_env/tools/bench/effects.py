"""``yarn-env bench effects``: what each physics option changes and costs (:mod:`yarn_env.tools.bench`)."""
from __future__ import annotations

import math
from pathlib import Path

from ...interrupt import Interrupted
from .core import (CASE, EFFECTS_COLUMNS, NU03, Report, _effects_text, _progress,
                   format_table, load_reference, node_difference, output_ids, reference_path, timed,
                   trajectory_error, variant, warm_up, write_csv)


# ----------------------------------------------------------------------------
# bench effects
# ----------------------------------------------------------------------------

#: the two variants whose distance from each other is the table's note: the paper's
#: discretization (ecm) and the continuum section law, both at the paper's Poisson ratio
ECM_NU03 = "beam element, formulation ecm, nu 0.3"
CONTINUUM_NU03 = "beam element, formulation continuum, nu 0.3"

EFFECT_VARIANTS = (
    # label, overrides, dropped effects
    ("bundled scene", [], ()),
    ("gravity only", [], ("viscosity", "drag")),
    ("viscosity none", [], ("viscosity",)),
    ("viscosity axial", ['effects.viscosity.model="axial"'], ()),
    ("viscosity relaxation", ['effects.viscosity.model="relaxation"'], ()),
    ("drag none", [], ("drag",)),
    ("drag crossflow", ['effects.drag.model="crossflow"'], ()),
    ("viscosity bending rate objective", ['effects.viscosity.bending="objective"'], ()),
    ("beam element (tied, its default)", ['model.element="beam"'], ()),
    ("beam element (nodal)", ['model.element="beam"', 'model.formulation="nodal"'], ()),
    ("beam element, formulation ecm (the paper's)", ['model.element="beam"',
                                                     'model.formulation="ecm"'], ()),
    ("beam element, formulation continuum, nu 0", ['model.element="beam"',
                                                   'model.formulation="continuum"'], ()),
    (ECM_NU03, NU03 + ['model.formulation="ecm"'], ()),
    (CONTINUUM_NU03, NU03 + ['model.formulation="continuum"'], ()),
)


def bench_effects(quick: bool, out: Path) -> list[dict]:
    """The effects table (module docstring). A ``KeyboardInterrupt`` (Ctrl-C; SIGTERM under
    ``yarn-env``) writes the rows of the variants run by then to ``effects.csv`` and
    ``effects.txt``, marked partial, and raises :class:`~yarn_env.interrupt.Interrupted`
    (``saved``) naming them."""
    seen = output_ids([out / "effects.csv", out / "effects.txt"])  # a rerun replaces these, nothing newer
    rep = Report()
    case = CASE["case1"]
    base = variant(case)
    reps = 1 if quick else 3
    rep(f"yarn-env bench effects ({'quick' if quick else 'full'}): {case.title}, "
        f"{base.model.elements} elements, generalized-alpha dt {base.solver.dt:g}, "
        f"rho_inf {base.solver.rho_inf:g}; wall = median of {reps} after warm-up")
    scenes = [(label, variant(case, ov, drop)) for label, ov, drop in EFFECT_VARIANTS]
    rep(f"warm-up: {warm_up(s for _, s in scenes):.1f} s")
    runs = {}
    bar = _progress(len(scenes), "bench effects")
    try:
        for label, sc in scenes:
            bar.set_postfix_str(label, refresh=True)
            runs[label] = timed(sc, reps)
            bar.update(1)
    except KeyboardInterrupt:
        bar.close()
        raise _effects_interrupted(scenes, runs, out, rep, seen) from None
    finally:
        bar.close()
    rows = _effects_rows(scenes, runs)
    rep()
    rep(_effects_table(rows))
    rep("diff to bundled: max over the report times of the max node-position distance to the "
        f"bundled scene ({_effects_text(base)}), same mesh and step")
    bundled = runs["bundled scene"]
    for tag in ("full", "quick"):
        ref = load_reference(reference_path(out, case, tag), base)
        if ref is not None and bundled.ok:
            rep(f"for scale: the bundled scene's own discretization error at {bundled.n_el} "
                f"elements is {trajectory_error(bundled, ref):.3g} m (against the {ref.n_el}-element "
                f"reference of bench accuracy, 17 material points)")
            break
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "effects.csv", EFFECTS_COLUMNS, rows, seen[out / "effects.csv"])
    rep.save(out / "effects.txt", seen[out / "effects.txt"])
    print(f"wrote {out / 'effects.csv'}, {out / 'effects.txt'}")
    return rows


def _effects_rows(scenes, runs: dict) -> list[dict]:
    """The rows (:data:`EFFECTS_COLUMNS`) of the variants in ``runs`` (label -> run), in
    the order of ``scenes``; the columns relative to the gravity-only run and to the
    bundled scene are left empty where those have not run."""
    bundled, g = runs.get("bundled scene"), runs.get("gravity only")
    g_step = g.wall_s / g.steps if g is not None and g.ok and g.steps else math.nan
    rows = []
    for label, sc in scenes:
        if label not in runs:
            continue
        r = runs[label]
        eff = sc.effects
        row = {"variant": label, "viscosity": eff.viscosity.model if eff.viscosity else "none",
               "drag": eff.drag.model if eff.drag else "none", "formulation": sc.model.formulation,
               "nu": sc.yarn.nu_LT, "wall_s": r.wall_s, "repeats": len(r.walls), "steps": r.steps,
               "status": r.status}
        if r.ok and r.steps:
            row["ms_per_step"] = 1e3 * r.wall_s / r.steps
            row["newton_per_step"] = r.newton_iterations / r.steps
            row["ms_per_newton"] = 1e3 * r.wall_s / max(1, r.newton_iterations)
            row["step_cost_vs_gravity_only"] = (r.wall_s / r.steps) / g_step
            if bundled is not None:
                row["diff_to_bundled_m"] = node_difference(r, bundled)
        rows.append(row)
    ecm3, cont3 = runs.get(ECM_NU03), runs.get(CONTINUUM_NU03)
    if ecm3 is not None and cont3 is not None and ecm3.ok and cont3.ok:
        d = node_difference(cont3, ecm3)
        for row in rows:
            if row["variant"] == CONTINUUM_NU03:
                row["note"] = f"{d:.3g} m from ecm at nu 0.3"
    return rows


def _effects_table(rows: list[dict]) -> str:
    return format_table(("variant", "wall_s", "rep", "steps", "ms/step", "newton/step",
                         "ms/newton", "step cost / gravity-only", "diff to bundled [m]", "status",
                         "note"),
                        [(r["variant"], r["wall_s"], r["repeats"], r["steps"], r.get("ms_per_step"),
                          r.get("newton_per_step"), r.get("ms_per_newton"),
                          r.get("step_cost_vs_gravity_only"),
                          r.get("diff_to_bundled_m"), r["status"], r.get("note", ""))
                         for r in rows])


def _effects_interrupted(scenes, runs: dict, out: Path, rep, seen: dict) -> Interrupted:
    """Write the rows of the variants an interrupted ``bench effects`` ran (``effects.csv``
    with :data:`~yarn_env.tools.bench.core.PARTIAL_COLUMN`, ``effects.txt``); returns the
    :class:`~yarn_env.interrupt.Interrupted` whose line names them."""
    if not runs:
        return Interrupted(f"interrupted before the first of {len(scenes)} variants finished")
    mark = f"{len(runs)} of {len(scenes)} runs"
    rows = _effects_rows(scenes, runs)
    csv_path, txt = out / "effects.csv", out / "effects.txt"
    rep()
    rep(_effects_table(rows))
    rep(f"interrupted after {mark}: partial")
    write_csv(csv_path, EFFECTS_COLUMNS, rows, seen[csv_path], partial=mark)
    rep.save(txt, seen[txt])
    return Interrupted(f"interrupted after {mark}; wrote the rows done to {csv_path} and {txt} "
                       "(partial)", saved=True)
