"""``yarn-env bench accuracy``: the work-precision sweep and its plot (:mod:`yarn_env.tools.bench`)."""
from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ...errors import SimulationError, UsageError, YarnEnvError
from ...interrupt import Interrupted
from ...safe_write import atomic_path, publish, temp_path
from ...scene import Scene

from .core import (ACCURACY_COLUMNS, BenchRun, CASES, Case, NU03, REF_RHO, Report, Settings,
                   _effects_text, _progress, describe, extrapolate_wall, format_table, ga,
                   horizon, output_ids, pareto, reference_path, repeats_for, rk45, save_reference,
                   settings, time_at_error, timed, trajectory_error, variant, warm_up,
                   write_csv)


# ----------------------------------------------------------------------------
# bench accuracy
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class _Job:
    """One run of the accuracy sweep.

    ``label`` is unique within its case (the progress bar shows it); ``cap``:
    subject to the per-run cap and the sweep budget; ``repeats``: how often it
    is timed (None: :func:`repeats_for` its length); ``params``: the sweep
    values the tables are built from.
    """

    case: Case
    study: str
    label: str
    scene: Scene
    cap: bool = True
    repeats: int | None = None
    params: dict = field(default_factory=dict)

    @property
    def cost_key(self) -> tuple:
        """Runs with the same key estimate each other's cost (:meth:`_Sweep.estimate`)."""
        s = self.scene
        return (self.case.key, s.solver.integrator, s.model.element, s.model.elements,
                _effects_text(s))


class _Sweep:
    """Runs jobs under the per-run cap and the sweep's time budget (a deadline on
    the wall clock, ``time.time()``, so that workers in other processes share it)."""

    def __init__(self, st: Settings, deadline: float):
        self.st = st
        self.deadline = deadline
        self.cost: dict[tuple, float] = {}   # Job.cost_key -> wall per step

    def estimate(self, job: _Job) -> float | None:
        per = self.cost.get(job.cost_key)
        scene = job.scene
        if per is None or scene.solver.integrator == "rk45":
            return None
        return per * scene.run.t_end / scene.solver.dt

    def run(self, job: _Job) -> tuple[BenchRun | None, str]:
        """A timed run, or ``None`` and the reason it was skipped."""
        est = self.estimate(job)
        left = self.deadline - time.time()
        if job.cap and est is not None and est > self.st.cap_s:
            return None, f"skipped: estimated {est:.0f} s > per-run cap {self.st.cap_s:.0f} s"
        if job.cap and left < (est or 0.0) + 1.0:
            return None, f"skipped: sweep budget ({self.st.budget_s / 60:.0f} min) spent"
        run = timed(job.scene, job.repeats or (lambda w: repeats_for(w, self.st.quick)),
                    self.st.cap_s if job.cap else None)
        self.learn(job, run)
        return run, ""

    def learn(self, job: _Job, run: BenchRun | None) -> None:
        """Keep the wall time per step of ``job``'s run for the estimates of later runs."""
        if run is not None and run.ok and run.steps:
            per = run.wall_s / run.steps
            self.cost[job.cost_key] = max(self.cost.get(job.cost_key, 0.0), per)


def _chains(jobs: Sequence[_Job]) -> list[list[int]]:
    """Indices of ``jobs`` in groups that must run in order in one place: the
    generalized-alpha runs of one cost key (a run's skip decision uses the cost
    of the ones before it); every RK45 run alone (no estimate)."""
    groups: dict[tuple, list[int]] = {}
    for i, job in enumerate(jobs):
        key = job.cost_key if job.scene.solver.integrator != "rk45" else ("rk45", i)
        groups.setdefault(key, []).append(i)
    return list(groups.values())


def _run_chain(task: tuple) -> list[tuple[BenchRun | None, str]]:
    """Worker task ``(settings, deadline, jobs[, costs])``: warm up this process's kernels,
    then run the jobs in order (``costs``: :attr:`_Sweep.cost` of runs done before)."""
    st, deadline, jobs, *costs = task
    warm_up(j.scene for j in jobs)
    sw = _Sweep(st, deadline)
    sw.cost.update(costs[0] if costs else {})
    return [sw.run(j) for j in jobs]


def run_jobs(jobs: Sequence[_Job], st: Settings, bar=None, workers: int = 1,
             address: str | None = None, done: Sequence | None = None,
             spent_s: float = 0.0) -> list[tuple[BenchRun | None, str]]:
    """``(run, skip reason)`` of each job, in order. ``workers > 1`` or an
    ``address``: the chains of :func:`_chains` over Ray workers
    (:func:`yarn_env.parallel.parallel_map`); each run is timed in its worker
    alone, so wall times are those of runs side by side on the machine. ``bar``: a tqdm
    progress bar (optional). ``done``: the results of an earlier, interrupted sweep (None
    for a job it did not run; those are run now), which spent ``spent_s`` of the budget.

    A ``KeyboardInterrupt`` (Ctrl-C) becomes :class:`~yarn_env.interrupt.Interrupted`
    whose ``partial`` is the list of results with None for the jobs not finished."""
    deadline = time.time() + st.budget_s - spent_s
    if bar is None:
        from tqdm import tqdm
        bar = tqdm(total=len(jobs), disable=True)
    results: list = list(done) if done is not None else [None] * len(jobs)
    todo = [i for i, r in enumerate(results) if r is None]
    sw = _Sweep(st, deadline)
    for job, res in zip(jobs, results):
        if res is not None:
            sw.learn(job, res[0])
    bar.update(len(jobs) - len(todo))
    try:
        if workers == 1 and address is None:
            for i in todo:
                bar.set_postfix_str(f"{jobs[i].case.key} {jobs[i].label}", refresh=True)
                results[i] = sw.run(jobs[i])
                bar.update(1)
        else:
            _run_on_ray([jobs[i] for i in todo], todo, results, st, deadline, sw.cost, bar,
                        workers, address)
    except KeyboardInterrupt:
        n = sum(r is not None for r in results)
        raise Interrupted(f"interrupted after {n} of {len(jobs)} runs", partial=results) from None
    return results


def _run_on_ray(jobs: Sequence[_Job], where: Sequence[int], results: list, st: Settings,
                deadline: float, costs: dict, bar, workers: int, address: str | None) -> None:
    """Run ``jobs`` in the chains of :func:`_chains` over Ray workers, each result stored
    in ``results[where[k]]`` as its chain finishes (so an interrupt keeps the chains done)."""
    from ...parallel import parallel_map
    chains = _chains(jobs)
    bar.set_postfix_str(f"{len(chains)} chains on {workers} workers", refresh=True)

    def finished(k: int, chain_results) -> None:   # kept at once: an interrupt keeps it
        for i, res in zip(chains[k], chain_results):
            results[where[i]] = res
        bar.update(len(chains[k]))

    done = parallel_map(_run_chain, [(st, deadline, [jobs[i] for i in c], dict(costs))
                                     for c in chains], workers, address, on_result=finished)
    for chain, chain_results in zip(chains, done):
        for i, res in zip(chain, chain_results):
            results[where[i]] = res


def _row(study: str, case: Case, method: str, run: BenchRun | None, error: float,
         status: str, note: str = "", scene: Scene | None = None, horizon_s=None,
         whole=None) -> dict:
    row = {"study": study, "case": case.key, "method": method, "error_m": error,
           "status": status, "note": note, "horizon_s": horizon_s}
    if run is not None:
        row.update(describe(run))
        row["wall_whole_run_s"] = run.wall_s if whole is None else whole
    elif scene is not None:
        s = scene
        row.update({"integrator": s.solver.integrator, "elements": s.model.elements,
                    "dt": s.solver.dt, "rho_inf": s.solver.rho_inf,
                    "formulation": s.model.formulation, "element": s.model.element,
                    "nu": s.yarn.nu_LT,
                    "effects": _effects_text(s), "t_end_s": s.run.t_end})
    return row


def _status(run: BenchRun | None, skip: str, cap_s: float) -> str:
    if run is None:
        return skip
    if run.status == "capped":
        return f"capped at {cap_s:.0f} s (reached t = {run.t_reached:.4g} s)"
    return run.status


def accuracy_plan(case: Case, st: Settings) -> list[_Job]:
    """The runs of one case's sweep, in the order the serial sweep runs them."""
    jobs: list[_Job] = []

    def add(study, label, scene, cap=True, repeats=None, **params):
        jobs.append(_Job(case, study, label, scene, cap, repeats, params))

    (rn, rdt), (nn, ndt) = st.ref, st.ref_next
    for elem in st.element_axis:
        el = [f'model.element="{elem}"']
        add("reference", f"{elem} reference", variant(case, el + ga(rn, rdt, REF_RHO)), False, 1,
            n=rn, dt=rdt, element=elem)
        add("reference", f"{elem} next-coarser reference",
            variant(case, el + ga(nn, ndt, REF_RHO)), False, 1, n=nn, dt=ndt, element=elem)
        for n in st.elements:
            for rho in st.rhos:
                for dt in st.dts:
                    add("mesh-time", f"{elem} {n} el dt {dt:g} rho {rho:g}",
                        variant(case, el + ga(n, dt, rho)), n=n, rho=rho, dt=dt, element=elem)
    (fn, fdt), (gn, gdt) = st.form_ref, st.form_ref_next
    add("formulation-reference", "nu=0.3 reference", variant(case, ga(fn, fdt, REF_RHO) + NU03),
        False, 1, n=fn, dt=fdt)
    add("formulation-reference", "nu=0.3 next-coarser reference",
        variant(case, ga(gn, gdt, REF_RHO) + NU03), False, 1, n=gn, dt=gdt)
    for form in ("ecm", "continuum"):
        for n in st.form_elements:
            sc = variant(case, ga(n, st.form_dt, 0.5) + NU03 + [f'model.formulation="{form}"'])
            add("formulation", f"{form} nu 0.3 {n} el", sc, form=form, n=n)
    H, ne = st.rk_horizon, st.rk_elements
    drop = ("viscosity",)
    for label, rtol in (("RK45 reference", st.rk_ref_rtol[0]),
                        ("RK45 next-coarser reference", st.rk_ref_rtol[1])):
        add("rk45-reference", label, horizon(variant(case, rk45(ne, rtol), drop), H), False, 1,
            rtol=rtol)
    for rho in st.rhos:
        for dt in st.rk_ga_dts:
            add("rk45-horizon-ga", f"horizon GA dt {dt:g} rho {rho:g}",
                horizon(variant(case, ga(ne, dt, rho), drop), H), rho=rho, dt=dt)
    for rtol in st.rk_rtols:
        add("rk45-horizon-rk", f"horizon RK45 rtol {rtol:g}",
            horizon(variant(case, rk45(ne, rtol), drop), H), rtol=rtol)
    add("rk45-probe", "RK45 probe", horizon(variant(case, rk45(ne, 1e-6)), st.probe_horizon),
        repeats=1)
    return jobs


def accuracy_jobs(st: Settings) -> int:
    return sum(len(accuracy_plan(case, st)) for case in CASES)


def bench_accuracy(quick: bool, out: Path, workers: int = 1, address: str | None = None,
                   resume: bool = False) -> list[dict]:
    """The accuracy sweep; ``workers > 1`` (or a Ray ``address``) spreads its runs over
    Ray workers (:func:`run_jobs`): the same rows and tables, each run timed where it ran.

    A ``KeyboardInterrupt`` (Ctrl-C; SIGTERM under ``yarn-env``) writes the rows of the
    runs done to ``accuracy.csv`` and the text so far to ``accuracy.txt``, both marked
    partial, and the runs themselves to :data:`RESUME_FILE`, then raises
    :class:`~yarn_env.interrupt.Interrupted` (``saved``) naming them; ``resume`` runs only
    the jobs that file does not hold."""
    st = settings(quick)
    refs = {(case.key, elem): reference_path(out, case, st.tag, elem)
            for case in CASES for elem in st.element_axis}
    seen = output_ids([*refs.values()] + [out / name for name in ("accuracy.csv", "accuracy.txt",
                                                                  "accuracy.png", RESUME_FILE)])
    plans = {case.key: accuracy_plan(case, st) for case in CASES}
    jobs = [job for case in CASES for job in plans[case.key]]
    done, spent = _load_resume(out / RESUME_FILE, st, jobs) if resume else (None, 0.0)
    if not resume and seen[out / RESUME_FILE] is not None:
        print(f"yarn-env bench: {out / RESUME_FILE} holds the runs of an interrupted sweep; this "
              "sweep starts afresh and replaces it (--resume continues that one)", file=sys.stderr)
    rep = Report()
    rows: list[dict] = []
    summary: dict[str, dict] = {}
    rep(f"yarn-env bench accuracy ({st.tag}): work-precision of Case 1 and Case 2")
    rep(f"error = max over report times of the max distance [m] at 17 material points s = jL/16 "
        f"against a reference the tool computes; wall = median of repeats after warm-up; "
        f"per-run cap {st.cap_s:.0f} s, sweep budget {st.budget_s / 60:.1f} min")
    if workers > 1 or address is not None:
        rep(f"runs spread over {workers} Ray workers" + (f" at {address}" if address else " (local)")
            + ": each wall time is that of a run beside the others")
    t0 = time.perf_counter()
    warm = []
    for case in CASES:
        base = variant(case)
        warm += [variant(case, [f'model.element="{e}"']) for e in st.element_axis]
        warm += [base, variant(case, rk45(2, 1e-6)), variant(case, NU03),
                 variant(case, NU03 + ['model.formulation="continuum"']),
                 variant(case, rk45(2, 1e-6), drop=("viscosity",))]
    rep(f"warm-up (numba compilation or cache load): {warm_up(warm):.1f} s")
    if done is not None:
        n = sum(r is not None for r in done)
        rep(f"resumed from {out / RESUME_FILE}: {n} of {len(jobs)} runs done before "
            f"({spent:.0f} s of the budget), {len(jobs) - n} to run")
    bar = _progress(len(jobs), "bench accuracy")
    started = time.perf_counter()
    try:
        results = run_jobs(jobs, st, bar, workers, address, done, spent)
    except Interrupted as exc:
        bar.close()
        raise _accuracy_interrupted(exc.partial, out, st, plans, rep, seen,
                                    spent + time.perf_counter() - started) from None
    finally:
        bar.close()
    k = 0
    for case in CASES:
        n = len(plans[case.key])
        summary[case.key] = _accuracy_case(case, st, plans[case.key], results[k:k + n], rows, rep)
        k += n
    total = time.perf_counter() - t0

    # ---- the tables -------------------------------------------------------
    for case in CASES:
        s = summary[case.key]
        rep()
        rep(f"== {case.title}: element x elements x generalized-alpha dt x rho_inf (whole "
            f"run, scene effects {s['effects']}; each element against its own reference) ==")
        for elem in st.element_axis:
            e = s["by_element"][elem]
            rep(f"{elem} reference: {e['ref_label']}, {e['ref_wall']:.1f} s; next-coarser "
                f"{e['next_label']}: difference {e['ref_diff']:.2e} m (smallest error in the "
                f"table: {e['min_err']:.2e} m)")
        if len(st.element_axis) > 1:
            rep(f"the references of the elements differ by {s['element_ref_diff']:.2e} m")
        sub = [r for r in rows if r["case"] == case.key and r["study"] == "mesh-time"]
        rep(format_table(("element", "elements", "dt", "rho_inf", "wall_s", "rep", "steps", "rej",
                          "error_m", "status"),
                         [(r.get("element"), r.get("elements"), r.get("dt"), r.get("rho_inf"),
                           r.get("wall_s"), r.get("repeats"), r.get("steps"), r.get("rejected"),
                           r["error_m"], r["status"]) for r in sub]))
        for elem in st.element_axis:
            front = sorted((r for r in sub if r.get("pareto") and r.get("element") == elem),
                           key=lambda r: r["wall_s"])
            rep(f"{elem} frontier (no run of it both faster and more accurate): " + "; ".join(
                f"{r['elements']} el dt {r['dt']:g} rho {r['rho_inf']:g}: {r['error_m']:.2e} m "
                f"in {r['wall_s']:.2f} s" for r in front))
        rep()
        rep(f"-- formulation at nu_LT = nu_TT = 0.3 (with the default nu = 0 'ecm' and "
            f"'continuum' are the same law: not swept), dt {st.form_dt:g}, rho 0.5 --")
        rep(f"reference: ecm {s['form_ref_label']}; next-coarser {s['form_next_label']}: "
            f"difference {s['form_ref_diff']:.2e} m")
        sub = [r for r in rows if r["case"] == case.key and r["study"] == "formulation"]
        rep(format_table(("formulation", "elements", "wall_s", "rep", "steps", "rej", "error_m",
                          "status"),
                         [(r.get("formulation"), r.get("elements"), r.get("wall_s"),
                           r.get("repeats"), r.get("steps"), r.get("rejected"), r["error_m"],
                           r["status"]) for r in sub]))
        rep()
        rep(f"-- RK45 (ODE45) vs generalized-alpha: first {st.rk_horizon * 1e3:g} ms, "
            f"{st.rk_elements} elements, {s['rk_effects']} (viscosity dropped: see the probe) --")
        rep(f"reference: RK45 rtol {st.rk_ref_rtol[0]:g}; vs rtol {st.rk_ref_rtol[1]:g}: "
            f"{s['rk_ref_diff']:.2e} m; vs generalized-alpha dt {min(st.rk_ga_dts):g}: "
            f"{s['rk_ref_ga_diff']:.2e} m")
        sub = [r for r in rows if r["case"] == case.key and r["study"] == "rk45-horizon"]
        rep(format_table(("method", "wall_s", "whole_run_s", "rep", "steps", "error_m",
                          "ga_at_equal_err_s", "rk45/ga", "status"),
                         [(r["method"], r.get("wall_s"), r.get("wall_whole_run_s"),
                           r.get("repeats"), r.get("steps"), r["error_m"], r.get("ga_equal_s"),
                           r.get("cost_ratio"), r["status"]) for r in sub]))
        pr = [r for r in rows if r["case"] == case.key and r["study"] == "rk45-probe"]
        for r in pr:
            rep(f"probe with the scene's effects ({r.get('effects')}), RK45 rtol 1e-6, "
                f"{r.get('elements')} el, first {r['horizon_s'] * 1e6:g} us: {r['status']} "
                f"{r.get('note', '')}")
        if s.get("rk_ratio_text"):
            rep(s["rk_ratio_text"])
    total += spent
    rep()
    rep(f"total {total:.0f} s ({total / 60:.1f} min)" + (" with the runs before the resume"
                                                          if done is not None else ""))

    out.mkdir(parents=True, exist_ok=True)
    for (key, elem), path in refs.items():
        save_reference(path, summary[key]["by_element"][elem]["ref"], seen[path])
    write_csv(out / "accuracy.csv", ACCURACY_COLUMNS, rows, seen[out / "accuracy.csv"])
    rep.save(out / "accuracy.txt", seen[out / "accuracy.txt"])
    png = out / "accuracy.png"
    tmp = temp_path(png)
    try:
        plot_work_precision(rows, summary, tmp, st)
    except Exception as exc:  # pragma: no cover - plotting is a convenience
        tmp.unlink(missing_ok=True)
        print(f"wrote {out / 'accuracy.csv'}, {out / 'accuracy.txt'} (plot failed: {exc})")
    else:
        publish(tmp, png, seen[png])
        print(f"wrote {out / 'accuracy.csv'}, {out / 'accuracy.txt'}, {png}")
    (out / RESUME_FILE).unlink(missing_ok=True)   # the sweep it held is whole now
    return rows


# ----------------------------------------------------------------------------
# an interrupted sweep: its rows so far, and the runs for --resume
# ----------------------------------------------------------------------------

#: the runs of an interrupted ``bench accuracy``, in its ``--out`` folder, that
#: ``bench accuracy --resume`` does not run again (removed once a sweep is whole)
RESUME_FILE = "accuracy.partial.npz"

#: the study whose first run of the same element is a job's reference (:func:`_partial_rows`)
_REFERENCE_STUDY = {"reference": "reference", "mesh-time": "reference",
                    "formulation-reference": "formulation-reference",
                    "formulation": "formulation-reference", "rk45-reference": "rk45-reference",
                    "rk45-horizon-ga": "rk45-reference", "rk45-horizon-rk": "rk45-reference"}
#: the study names of the rows (the two halves of the RK45 comparison share one)
_ROW_STUDY = {"rk45-horizon-ga": "rk45-horizon", "rk45-horizon-rk": "rk45-horizon"}


def _reference_of(job: _Job, jobs: Sequence[_Job], results: Sequence) -> BenchRun | None:
    """The finished reference run ``job``'s error is measured against (None: not run yet,
    or the job has none)."""
    study = _REFERENCE_STUDY.get(job.study)
    for j, res in zip(jobs, results):
        if study is not None and j.study == study and j.params.get("element") == job.params.get("element"):
            return None if res is None else res[0]
    return None


def _partial_rows(plans: dict, results: Sequence, st: Settings) -> list[dict]:
    """The rows (:data:`ACCURACY_COLUMNS`) of the finished runs of an interrupted sweep, in
    the sweep's order: ``method`` the run's label, ``error_m`` against its reference where
    that has run (else NaN)."""
    rows, k = [], 0
    for case in CASES:
        jobs, mine = plans[case.key], results[k:k + len(plans[case.key])]
        k += len(jobs)
        whole_run = variant(case).run.t_end
        for job, res in zip(jobs, mine):
            if res is None:
                continue
            run, skip = res
            ok = run is not None and run.ok
            ref = _reference_of(job, jobs, mine)
            err, note = math.nan, ""
            if ok and ref is not None and ref.ok:
                try:
                    err = trajectory_error(run, ref)
                except ValueError as exc:   # the rows are kept even where the metric fails
                    note = f"error not measured: {exc}"
            h = job.scene.run.t_end if job.study.startswith("rk45") else None
            rows.append(_row(_ROW_STUDY.get(job.study, job.study), case, job.label, run, err,
                             _status(run, skip, st.cap_s), note, scene=job.scene, horizon_s=h,
                             whole=extrapolate_wall(run.wall_s, h, whole_run) if ok and h else None))
    return rows


def _accuracy_interrupted(results: Sequence, out: Path, st: Settings, plans: dict, rep,
                          seen: dict, spent_s: float) -> Interrupted:
    """Write what an interrupted sweep finished: the rows of its runs (``accuracy.csv``,
    :data:`~yarn_env.tools.bench.core.PARTIAL_COLUMN` on each), the text so far with a table of
    them (``accuracy.txt``) and the runs for ``--resume`` (:data:`RESUME_FILE`). Returns the
    :class:`~yarn_env.interrupt.Interrupted` (``saved``) whose line names the files."""
    jobs = [job for case in CASES for job in plans[case.key]]
    n = sum(r is not None for r in results)
    if n == 0:
        return Interrupted(f"interrupted before the first of {len(jobs)} runs finished")
    mark = f"{n} of {len(jobs)} runs"
    rows = _partial_rows(plans, results, st)
    csv_path, txt, state = out / "accuracy.csv", out / "accuracy.txt", out / RESUME_FILE
    again = f"yarn-env bench accuracy{' --quick' if st.quick else ''} --out {out} --resume"
    rep()
    rep(f"interrupted after {mark} ({spent_s:.0f} s): partial; the tables need the whole "
        f"sweep ({again} runs the other {len(jobs) - n})")
    rep(format_table(("study", "case", "method", "wall_s", "steps", "error_m", "status"),
                     [(r["study"], r["case"], r["method"], r.get("wall_s"), r.get("steps"),
                       r["error_m"], r["status"]) for r in rows]))
    _save_resume(state, seen[state], st, jobs, results, spent_s)
    write_csv(csv_path, ACCURACY_COLUMNS, rows, seen[csv_path], partial=mark)
    rep.save(txt, seen[txt])
    return Interrupted(f"interrupted after {mark}; wrote the rows done to {csv_path} and {txt} "
                       f"(partial) and the runs to {state} ({again} continues)", saved=True)


def _save_resume(path: Path, replaces, st: Settings, jobs: Sequence[_Job], results: Sequence,
                 spent_s: float) -> None:
    """The finished results of an interrupted sweep as :data:`RESUME_FILE` (npz, written
    whole): ``meta`` (JSON: the sweep's ``tag``, every job's ``label``, ``spent_s`` and per
    job its run's numbers or null) and ``q_I``, the report-time coordinates of job I."""
    runs, arrays = [], {}
    for i, res in enumerate(results):
        if res is None:
            runs.append(None)
            continue
        run, skip = res
        entry = {"skip": skip, "run": None}
        if run is not None:
            entry["run"] = {"status": run.status, "walls": [float(w) for w in run.walls],
                            "wall_s": float(run.wall_s), "steps": int(run.steps),
                            "rejected": int(run.rejected),
                            "newton_iterations": int(run.newton_iterations),
                            "t_reached": float(run.t_reached)}
            if run.q is not None:
                arrays[f"q_{i}"] = run.q
        runs.append(entry)
    meta = {"tag": st.tag, "labels": _labels(jobs), "spent_s": float(spent_s), "runs": runs}
    with atomic_path(path, replaces, "--out") as tmp:
        np.savez_compressed(tmp, meta=np.array(json.dumps(meta)), **arrays)


def _labels(jobs: Sequence[_Job]) -> list[str]:
    return [f"{job.case.key}: {job.label}" for job in jobs]


def _load_resume(path: Path, st: Settings, jobs: Sequence[_Job]) -> tuple[list, float]:
    """The results :func:`_save_resume` kept (None for the jobs to run) and the budget they
    spent [s]; a :class:`~yarn_env.errors.YarnEnvError` naming ``path`` when there is none,
    it cannot be read, or it holds another sweep."""
    if not path.is_file():
        raise UsageError(f"--resume: {path}: no such file (an interrupted bench accuracy into "
                         f"{path.parent} writes it; without --resume the sweep starts afresh)")
    try:
        with np.load(path) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {k: data[k] for k in data.files if k.startswith("q_")}
        tag, labels, runs, spent = meta["tag"], meta["labels"], meta["runs"], float(meta["spent_s"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise YarnEnvError(f"--resume: {path}: cannot read it ({type(exc).__name__}: {exc}); "
                           "run without --resume to start afresh") from None
    if tag != st.tag:
        raise UsageError(f"--resume: {path} holds a {tag} sweep: run "
                         + ("with" if tag == "quick" else "without") + " --quick to continue it")
    if labels != _labels(jobs) or len(runs) != len(jobs):
        raise YarnEnvError(f"--resume: {path} holds the runs of another version of the sweep "
                           f"({len(labels)} runs, this one has {len(jobs)}); run without --resume")
    return [None if entry is None else _restored(job, entry, arrays.get(f"q_{i}"))
            for i, (job, entry) in enumerate(zip(jobs, runs))], spent


def _restored(job: _Job, entry: dict, q) -> tuple[BenchRun | None, str]:
    """A ``(run, skip)`` result of ``job`` from its :data:`RESUME_FILE` entry."""
    r = entry["run"]
    if r is None:
        return None, entry["skip"]
    scene = job.scene
    report = np.array([t for t in scene.run.report_times if t <= scene.run.t_end])
    run = BenchRun(scene, scene.model.elements, scene.yarn.length, report, q, r["wall_s"],
                   r["steps"], r["rejected"], r["newton_iterations"], r["status"], r["t_reached"],
                   list(r["walls"]))
    return run, entry["skip"]


def _mesh_time(case: Case, st: Settings, elem: str, of, rows: list) -> dict:
    """The reference rows and the elements x dt x rho rows of one element kind, each run's
    error against that element's own reference; returns its part of the case summary."""
    out = {}
    of_elem = lambda study: [x for x in of(study) if x[0].params.get("element") == elem]
    (rj, ref, _), (nj, nxt, _) = of_elem("reference")
    rn, rdt, nn, ndt = rj.params["n"], rj.params["dt"], nj.params["n"], nj.params["dt"]
    if not ref.ok:
        raise SimulationError(f"{case.key}: the {elem} reference run failed ({ref.status})",
                              0.0, 0)
    out["ref"] = ref
    out["ref_label"] = f"{rn} el, dt {rdt:g}, rho {REF_RHO:g}"
    out["next_label"] = f"{nn} el, dt {ndt:g}"
    out["ref_wall"] = ref.wall_s
    out["ref_diff"] = trajectory_error(nxt, ref)
    rows.append(_row("reference", case, f"GA {rn} el dt {rdt:g}, {elem}", ref, 0.0, "reference"))
    rows.append(_row("reference", case, f"GA {nn} el dt {ndt:g}, {elem}", nxt, out["ref_diff"],
                     "next-coarser reference", "difference to the reference"))
    pts = []
    for job, run, skip in of_elem("mesh-time"):
        n, rho = job.params["n"], job.params["rho"]
        err = trajectory_error(run, ref) if run is not None and run.ok else math.nan
        r = _row("mesh-time", case, f"GA rho {rho:g}, {n} el, {elem}", run, err,
                 _status(run, skip, st.cap_s), scene=job.scene)
        rows.append(r)
        if math.isfinite(err):
            pts.append((run.wall_s, err, r))
    front = pareto([(t, e) for t, e, _ in pts])
    for t, e, r in pts:
        r["pareto"] = (t, e) in front
    out["min_err"] = min((e for _, e, _ in pts), default=math.nan)
    out["front"] = front
    return out


def _accuracy_case(case: Case, st: Settings, jobs: Sequence[_Job], results: Sequence,
                   rows: list, rep) -> dict:
    """The rows and summary of one case from its jobs (:func:`accuracy_plan`) and their
    ``(run, skip)`` results."""
    out = {}
    base = variant(case)
    out["effects"] = _effects_text(base)
    done = list(zip(jobs, results))

    def of(study):
        return [(j, run, skip) for j, (run, skip) in done if j.study == study]

    # ---- per element: reference, its convergence, elements x dt x rho ---------
    out["by_element"] = {}
    for elem in st.element_axis:
        out["by_element"][elem] = _mesh_time(case, st, elem, of, rows)
    out.update(out["by_element"][st.element_axis[0]])     # the default element's, as before
    refs = [out["by_element"][e]["ref"] for e in st.element_axis]
    out["element_ref_diff"] = max((trajectory_error(a, refs[0]) for a in refs[1:]),
                                  default=0.0)

    # ---- formulation at nu = 0.3 -------------------------------------------
    (fj, fref, _), (gj, fnext, _) = of("formulation-reference")
    fn, fdt, gn, gdt = fj.params["n"], fj.params["dt"], gj.params["n"], gj.params["dt"]
    out["form_ref_label"] = f"{fn} el, dt {fdt:g}, nu 0.3"
    out["form_next_label"] = f"{gn} el, dt {gdt:g}"
    out["form_ref_diff"] = trajectory_error(fnext, fref) if fref.ok else math.nan
    rows.append(_row("formulation-reference", case, f"ecm nu 0.3 {fn} el dt {fdt:g}", fref, 0.0,
                     fref.status if not fref.ok else "reference"))
    rows.append(_row("formulation-reference", case, f"ecm nu 0.3 {gn} el dt {gdt:g}", fnext,
                     out["form_ref_diff"], "next-coarser reference"))
    for job, run, skip in of("formulation"):
        form, n = job.params["form"], job.params["n"]
        err = trajectory_error(run, fref) if run is not None and run.ok and fref.ok else math.nan
        rows.append(_row("formulation", case, f"{form} nu 0.3, {n} el", run, err,
                         _status(run, skip, st.cap_s), scene=job.scene))

    # ---- RK45 against generalized-alpha on a short horizon ------------------
    H, ne = st.rk_horizon, st.rk_elements
    T = base.run.t_end
    out["rk_effects"] = _effects_text(variant(case, drop=("viscosity",)))
    (_, rref, _), (_, rnext, _) = of("rk45-reference")
    out["rk_ref_diff"] = trajectory_error(rnext, rref)
    rows.append(_row("rk45-reference", case, f"RK45 rtol {st.rk_ref_rtol[0]:g}", rref, 0.0,
                     "reference", horizon_s=H))
    rows.append(_row("rk45-reference", case, f"RK45 rtol {st.rk_ref_rtol[1]:g}", rnext,
                     out["rk_ref_diff"], "next-coarser reference", horizon_s=H))
    ga_pts, ga_rows = [], []
    for job, run, skip in of("rk45-horizon-ga"):
        rho, dt = job.params["rho"], job.params["dt"]
        err = trajectory_error(run, rref) if run is not None and run.ok else math.nan
        whole = extrapolate_wall(run.wall_s, H, T) if run is not None and run.ok else None
        r = _row("rk45-horizon", case, f"GA rho {rho:g} dt {dt:g}", run, err,
                 _status(run, skip, st.cap_s) if run is None or not run.ok else "extrapolated",
                 scene=job.scene, horizon_s=H, whole=whole)
        rows.append(r)
        ga_rows.append(r)
        if math.isfinite(err):
            ga_pts.append((run.wall_s, err))
    finest = [r for r in ga_rows if r.get("dt") == min(st.rk_ga_dts)]
    out["rk_ref_ga_diff"] = min((r["error_m"] for r in finest), default=math.nan)
    ratios = []
    front = pareto(ga_pts)
    for job, run, skip in of("rk45-horizon-rk"):
        rtol = job.params["rtol"]
        err = trajectory_error(run, rref) if run is not None and run.ok else math.nan
        whole = extrapolate_wall(run.wall_s, H, T) if run is not None and run.ok else None
        r = _row("rk45-horizon", case, f"RK45 rtol {rtol:g}", run, err,
                 _status(run, skip, st.cap_s) if run is None or not run.ok else "extrapolated",
                 scene=job.scene, horizon_s=H, whole=whole)
        if math.isfinite(err) and front:
            t_ga, how = time_at_error(ga_pts, max(err, 1e-300))
            r["ga_equal_s"] = t_ga
            r["cost_ratio"] = run.wall_s / t_ga
            r["note"] = ("GA time at equal error " + how if how != "below floor" else
                         f"error below every GA run's (min {front[-1][1]:.2g} m): ratio to GA's "
                         "most accurate run, a lower bound at any error GA reaches")
            ratios.append((r["cost_ratio"], err, how, run))
        rows.append(r)
    if ratios and front:
        lo = min(x[0] for x in ratios)
        hows = {x[2] for x in ratios}
        h_mean = [x[3].scene.run.t_end / max(1, x[3].steps) for x in ratios]
        cheap = front[0]
        rk_min = min(x[3].wall_s for x in ratios)
        if hows == {"below floor"}:
            best = front[-1]
            best_dt = [r.get("dt") for r in ga_rows if r.get("wall_s") == best[0]
                       and r["error_m"] == best[1]]
            out["rk_ratio_text"] = (
                f"=> {case.key}: RK45's mean step {min(h_mean):.2g} to {max(h_mean):.2g} s over "
                f"rtol {min(st.rk_rtols):g} to {max(st.rk_rtols):g} ("
                + ("held by stability: the cost hardly changes with rtol"
                   if max(h_mean) < 1.3 * min(h_mean) else "stability and accuracy")
                + f"); its errors ({max(x[1] for x in ratios):.2g} m or less) are below every "
                f"generalized-alpha run's (most accurate {best[1]:.2g} m at dt "
                f"{(best_dt or [math.nan])[0]:g}): no equal-error point; at any error GA reaches, "
                f"RK45 costs at least {lo:.2g}x GA (vs GA's most accurate run), and "
                f"{rk_min / cheap[0]:.0f}x GA's cheapest run ({cheap[1]:.2g} m, far below the "
                f"mesh error). Whole run, extrapolated: RK45 {extrapolate_wall(rk_min, H, T):.0f} s.")
        else:
            out["rk_ratio_text"] = (
                f"=> {case.key}: at equal error RK45 costs {lo:.0f}x to "
                f"{max(x[0] for x in ratios):.0f}x the generalized-alpha time "
                f"({ne} el, first {H * 1e3:g} ms, viscosity off; GA time {', '.join(sorted(hows))})")

    # ---- RK45 probe with the scene's own effects -----------------------------
    ph = st.probe_horizon
    ((job, run, skip),) = of("rk45-probe")
    sc = job.scene
    if run is not None and run.ok:
        whole = extrapolate_wall(run.wall_s, ph, T)
        ga_whole = [r["wall_s"] for r in rows if r["case"] == case.key and r["study"] == "mesh-time"
                    and r.get("element") == sc.model.element and r.get("elements") == ne and r.get("dt") == 1e-3 and r.get("rho_inf") == 0.5
                    and r.get("wall_s")]
        ratio = f", {whole / ga_whole[0]:.2g}x the GA dt 1e-3 whole run" if ga_whole else ""
        note = (f"{run.steps} steps (mean h = {ph / max(run.steps, 1):.2g} s) in {run.wall_s:.2f} s"
                f" -> whole run {whole:.3g} s = {whole / 86400:.3g} days (extrapolated{ratio}; "
                "no error: the horizon is too short)")
        rows.append(_row("rk45-probe", case, "RK45 rtol 1e-06 (scene effects)", run, math.nan,
                         "extrapolated", note, horizon_s=ph, whole=whole))
    else:
        rows.append(_row("rk45-probe", case, "RK45 rtol 1e-06 (scene effects)", run, math.nan,
                         _status(run, skip, st.cap_s), scene=sc, horizon_s=ph))
    return out


# ----------------------------------------------------------------------------
# plot
# ----------------------------------------------------------------------------

#: line style, colour map and frontier colour of each element kind in the plot
_ELEMENT_STYLE = {"cable": ("-", "viridis", "k"), "beam": ("--", "autumn", "C3")}


def plot_work_precision(rows: list[dict], summary: dict, path: Path, st: Settings) -> Path:
    """Log-log error vs wall time: one line per method (element x elements x rho_inf over
    dt on the whole run, each element against its own reference; generalized-alpha and
    RK45 on the short horizon, time extrapolated)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(CASES), figsize=(6.2 * len(CASES), 9.5), squeeze=False)
    for c, case in enumerate(CASES):
        ax = axes[0, c]
        sub = [r for r in rows if r["case"] == case.key and r["study"] == "mesh-time"
               and isinstance(r.get("error_m"), float) and math.isfinite(r["error_m"])]
        els = sorted({r["elements"] for r in sub})
        by_element = summary.get(case.key, {}).get("by_element", {})
        for elem in st.element_axis:
            ls, cmap_name, front_col = _ELEMENT_STYLE.get(elem, ("-.", "cividis", "C1"))
            cmap = plt.get_cmap(cmap_name)
            for i, n in enumerate(els):
                for rho, mk, alpha in ((0.5, "o", 1.0), (0.9, "s", 0.45)):
                    pts = sorted((r["wall_s"], r["error_m"]) for r in sub
                                 if r.get("element") == elem and r["elements"] == n
                                 and r["rho_inf"] == rho)
                    if pts:
                        ax.plot(*zip(*pts), ls, marker=mk, ms=4, alpha=alpha,
                                color=cmap(i / max(1, len(els) - 1) * 0.8),
                                label=f"{elem} {n} el, rho {rho:g}")
            part = by_element.get(elem, {})
            front = part.get("front", [])
            if front:
                ax.plot(*zip(*front), "-", color=front_col, lw=3, alpha=0.25,
                        label=f"{elem} frontier")
            diff = part.get("ref_diff")
            if diff and math.isfinite(diff):
                ax.axhline(diff, color=front_col, ls=":", lw=1,
                           label=f"{elem} reference vs next-coarser")
        ax.set(xscale="log", yscale="log", xlabel="wall time [s] (whole run)",
               ylabel="max position error [m] (against the element's own reference)",
               title=f"{case.title}: dt swept along each line")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6.5, ncol=2)

        ax = axes[1, c]
        sub = [r for r in rows if r["case"] == case.key and r["study"] == "rk45-horizon"
               and isinstance(r.get("error_m"), float) and math.isfinite(r["error_m"])
               and r["error_m"] > 0]
        for rho, col in ((0.5, "C0"), (0.9, "C2")):
            pts = sorted((r["wall_whole_run_s"], r["error_m"]) for r in sub
                         if r["integrator"] == "generalized-alpha" and r["rho_inf"] == rho)
            if pts:
                ax.plot(*zip(*pts), "-o", ms=4, color=col, label=f"GA rho {rho:g} (dt swept)")
        pts = sorted((r["wall_whole_run_s"], r["error_m"]) for r in sub if r["integrator"] == "rk45")
        if pts:
            ax.plot(*zip(*pts), "-^", ms=5, color="C3", label="RK45 (rtol swept)")
        ax.set(xscale="log", yscale="log",
               xlabel=f"wall time [s], extrapolated from the first {st.rk_horizon * 1e3:g} ms to "
                      "the whole run",
               ylabel=f"max position error at t = {st.rk_horizon * 1e3:g} ms [m]",
               title=f"{case.key}: RK45 vs GA, {st.rk_elements} {st.element_axis[0]} el, "
                     "viscosity off")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"yarn-env bench accuracy ({st.tag})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
