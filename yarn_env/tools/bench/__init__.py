"""Benchmarks: what accuracy costs in time, the speed of the core, what the physics options cost.

``yarn-env bench accuracy|speed|effects [--quick] [--out DIR]`` (also the thin
scripts in ``benchmarks/``); ``accuracy --workers N [--ray-address ADDR]``
spreads the sweep's runs over Ray workers (:func:`run_jobs`):

accuracy
    Work-precision sweep for Case 1 (``paper_drop``, 0.6 s) and Case 2
    (``paper_piecing``, 0.18 s): elements x generalized-alpha step x spectral
    radius on the whole run, the elastic formulation at ``nu = 0.3``, and RK45
    (the paper's ODE45) against generalized-alpha on a short horizon with its
    time extrapolated linearly to the whole run. Errors are measured against a
    reference the tool computes itself, whose convergence it prints (the
    difference to the next-coarser reference). Writes ``accuracy.csv``,
    ``accuracy.txt``, ``accuracy.png`` and the references (``reference_*.npz``,
    reused by ``speed``).
speed
    Case 1 wall time (median of 5 after warm-up) with gravity only and with the
    scene's effects, each run's error against the reference, the presets, the
    numba warm-up in a fresh process with a cold and a warm on-disk cache, and
    the Gymnasium environment's steps per second.
effects
    Case 1 with each physics option switched: the trajectory difference to the
    bundled scene [m] beside the wall time and the time per step.

Interrupted (Ctrl-C; SIGTERM under ``yarn-env``), each writes the rows of the runs it
finished to its CSV, with a last column ``partial`` (``"58 of 276 runs"``) on every row,
and its text so far; ``accuracy`` also keeps the runs themselves in
``accuracy.partial.npz``, from which ``bench accuracy --resume`` goes on with the others.

Error metric (:func:`trajectory_error`): the largest distance [m], over the
report times both runs share, between the positions of the two yarns at
``n_points`` (17) equally spaced material points ``s = j L / 16``, each
interpolated with its own mesh's shape functions (for 16 or more elements in
powers of two they are nodes). Wall times are those of
:func:`yarn_env.runtime.simulate.simulate` (integrator preparation and the time loop;
the model build excluded), measured after a warm-up run that pays the numba
compilation (or cache load).
"""
from __future__ import annotations

from .core import (ACCURACY_COLUMNS, BenchRun, CASE, CASES, Case, EFFECTS_COLUMNS, FULL, NU03,
                   PARTIAL_COLUMN, QUICK, REF_RHO, Report, SCENES_DIR, SPEED_COLUMNS, Settings, _Capped,
                   _common_times, _effects_text, _fmt, _progress, describe, extrapolate_wall,
                   format_table, ga, horizon, load_reference, node_difference, pareto,
                   points_along, reference_path, repeats_for, rk45, run_once, save_reference,
                   settings, time_at_error, timed, trajectory_error, variant, warm_up,
                   write_csv)  # noqa: F401
from .accuracy import (RESUME_FILE, _Job, _Sweep, _accuracy_case, _chains, _row, _run_chain,
                       _status, accuracy_jobs, accuracy_plan, bench_accuracy, plot_work_precision,
                       run_jobs)  # noqa: F401
from .effects import (EFFECT_VARIANTS, bench_effects)  # noqa: F401
from .speed import (WARMUP_SNIPPET, _schedule_action, bench_speed, env_speed, numba_warmup)  # noqa: F401

import os
from pathlib import Path

import numpy as np

from ...errors import UsageError, YarnEnvError
from ...interrupt import report as report_interrupt, sigterm_as_interrupt
from ...parallel import add_worker_args, check_workers
from ...safe_write import folder_lock



# ----------------------------------------------------------------------------
# entry point
# ----------------------------------------------------------------------------

#: the files each benchmark writes into its ``--out`` folder: a rerun replaces the files
#: it finds there when it starts; one that another run wrote meanwhile is never replaced
#: (:mod:`yarn_env.safe_write`; a second benchmark into a folder in use is refused at its start)
OUTPUT_FILES = {"accuracy": ("accuracy.csv", "accuracy.txt", "accuracy.png"),
                "speed": ("speed.csv", "speed.txt"),
                "effects": ("effects.csv", "effects.txt")}


def check_out_folder(out: Path, what: str) -> None:
    """Make the ``--out`` folder and check every file ``what`` will write there,
    before any work: :class:`YarnEnvError` for a path that is not a folder, a
    folder that cannot be created or written, or an output name taken by a folder.
    (The reference ``.npz`` files of ``accuracy`` are checked the same way.)"""
    if out.exists() and not out.is_dir():
        raise YarnEnvError(f"--out {out}: is not a folder; give a folder for the benchmark's files")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise YarnEnvError(f"--out {out}: cannot create the folder "
                           f"({exc.strerror or type(exc).__name__})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise YarnEnvError(f"--out {out}: the folder is not writable")
    names = list(OUTPUT_FILES.get(what, ()))
    if what == "accuracy":
        names += [p.name for p in out.glob("reference_*.npz")] + [RESUME_FILE]
    for name in names:
        path = out / name
        if path.exists() and not path.is_file():
            raise YarnEnvError(f"--out {out}: {path}: is a folder or not a regular file")


def run_bench(args) -> int:
    """``yarn-env bench accuracy|speed|effects [--quick] [--out DIR]``."""
    out = Path(getattr(args, "out", None) or "bench_out")
    quick = bool(getattr(args, "quick", False))
    what = args.what
    workers = getattr(args, "workers", 1)
    address = getattr(args, "ray_address", None)
    resume = bool(getattr(args, "resume", False))
    check_workers(workers, address)
    if what != "accuracy" and (workers > 1 or address is not None):
        raise UsageError(f"--workers {workers}: only 'bench accuracy' runs on several workers "
                         f"(speed and effects time their runs alone)")
    if what != "accuracy" and resume:
        raise UsageError(f"--resume: only 'bench accuracy' continues an interrupted run ({what} "
                         "compares runs timed in one process: run it again)")
    check_out_folder(out, what)
    with folder_lock(out, "--out"):  # a second bench into this folder is refused at its start
        if what == "accuracy":
            bench_accuracy(quick, out, workers, address, resume)
        elif what == "speed":
            bench_speed(quick, out)
        elif what == "effects":
            bench_effects(quick, out)
        else:  # pragma: no cover - argparse restricts the choices
            raise ValueError(what)
    return 0


def script_main(what: str, argv=None, description: str = "") -> int:
    """Entry point of the thin scripts in ``benchmarks/``: ``[--quick] [--out DIR]`` (accuracy
    also ``--workers``, ``--ray-address``, ``--resume``); interrupted (Ctrl-C, SIGTERM) as
    ``yarn-env bench``: the rows done written, one line, status 130."""
    import argparse
    ap = argparse.ArgumentParser(description=description or f"yarn-env bench {what}")
    ap.add_argument("--quick", action="store_true", help="a small sweep (about 1-2 minutes)")
    ap.add_argument("--out", default="bench_out", help="folder for the CSV, text and plots")
    if what == "accuracy":
        add_worker_args(ap)
        add_resume_arg(ap)
    args = ap.parse_args(argv)
    args.what = what
    try:
        with sigterm_as_interrupt():
            return run_bench(args)
    except KeyboardInterrupt as exc:   # the rows done are written (bench_accuracy & co.)
        return report_interrupt(exc, ap.prog)


def add_resume_arg(ap) -> None:
    """The ``--resume`` option of ``bench accuracy``."""
    ap.add_argument("--resume", action="store_true",
                    help=f"accuracy: continue the sweep an interrupt (Ctrl-C, SIGTERM) stopped, "
                    f"running only the runs not in --out's {RESUME_FILE}")
