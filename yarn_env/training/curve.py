"""The training curve of a run: ``curve.csv`` and ``curve.png``.

    python -m agents.curve DIR [--baseline NAME=RATE ...]

Reads ``DIR/evaluations.npz`` (stable-baselines3's ``EvalCallback``) and
writes the mean evaluation return and the success rate over timesteps.
``--baseline table3=0.07`` (repeatable; a rate in [0, 1] or a percentage
``7%``) draws a horizontal line at that success rate, e.g. Table 3's and the
planner's; :mod:`yarn_env.training.train` draws the ones it was given (also recorded in
``config.json``, which this command falls back to).
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np


def parse_baseline(item: str) -> tuple[str, float]:
    """``NAME=RATE`` with RATE in [0, 1] or ``P%``: ``("table3", 0.07)``."""
    name, sep, value = item.partition("=")
    name, value = name.strip(), value.strip()
    try:
        rate = float(value[:-1]) / 100.0 if value.endswith("%") else float(value)
    except ValueError:
        rate = float("nan")
    if not sep or not name or not (0.0 <= rate <= 1.0):
        raise ValueError(f"--baseline {item!r}: expected NAME=RATE with RATE a success rate in [0, 1] "
                         "or a percentage, e.g. table3=0.07 or planner=60%")
    return name, rate


def write_curve(out: Path, wall_time_s: float | None = None, baselines: dict | None = None,
                xlabel: str = "timesteps", marks: dict | None = None) -> Path | None:
    """``out/curve.csv`` and ``out/curve.png`` from ``out/evaluations.npz``
    (nothing without it); ``baselines`` ``{name: success rate}`` as horizontal
    lines on the success-rate panel; ``xlabel`` what a timestep is (a schedule
    policy's are episodes); ``marks`` ``{label: success rate}`` as labelled stars (the label
    as given) at the last evaluation on the success-rate panel (:func:`marks_for`). Returns
    the picture's path."""
    out = Path(out)
    path = out / "evaluations.npz"
    if not path.exists():
        return None
    data = np.load(path)
    steps = data["timesteps"]
    ret = data["results"].mean(axis=1)
    succ = (data["successes"].mean(axis=1) if "successes" in data and data["successes"].size
            else np.full_like(ret, np.nan))
    with (out / "curve.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["timesteps", "mean_return", "success_rate"])
        for row in zip(steps, ret, succ):
            w.writerow([int(row[0]), f"{row[1]:.4f}", f"{row[2]:.3f}"])
    curve_figure(steps, ret, succ, wall_time_s, baselines, xlabel, marks).savefig(out / "curve.png", dpi=110)
    return out / "curve.png"


def curve_figure(steps, mean_return, success_rate, wall_time_s: float | None = None,
                 baselines: dict | None = None, xlabel: str = "timesteps", marks: dict | None = None):
    """The two-panel figure: mean evaluation return and success rate over
    timesteps (arrays of one length), ``baselines`` as labelled horizontal
    lines and ``marks`` as labelled stars at the last timestep on the success panel."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(7.5, 3.4))
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(steps, mean_return, marker="o")
    ax1.set_xlabel(xlabel)
    ax1.set_ylabel("mean evaluation return")
    ax2.plot(steps, success_rate, marker="o", color="tab:green",
             label="policy, no gate" if marks else "trained agent")
    styles = ["--", ":", "-.", (0, (5, 1, 1, 1))]
    for i, (name, rate) in enumerate((baselines or {}).items()):
        ax2.axhline(rate, color=f"C{(i + 3) % 10}", linestyle=styles[i % len(styles)], linewidth=1.4,
                    label=f"{name} ({rate:.0%})")
    for i, (name, rate) in enumerate((marks or {}).items() if len(steps) else ()):
        ax2.plot([steps[-1]], [rate], marker="*", markersize=13, linestyle="none", color=f"C{(i + 6) % 10}",
                 label=name)
    if baselines or marks:
        ax2.legend(fontsize=7 if marks else 8, loc="upper left")
    ax2.set_ylim(-0.05, 1.05)
    ax2.set_xlabel(xlabel)
    ax2.set_ylabel("success rate")
    from matplotlib.ticker import EngFormatter
    for ax in (ax1, ax2):     # 200k, 1M: six-digit step counts overlap at this width
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))
    title = "training curve" if wall_time_s is None else f"training curve ({wall_time_s / 60:.1f} min wall)"
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def marks_for(config: dict) -> dict:
    """The stars of a run's curve: a self-imitation run's gated agent (``config["gate"]``:
    its held-out success)."""
    test = ((config or {}).get("gate") or {}).get("test")
    if not test:
        return {}
    label = f"with gate, held out ({test['success']:.0%}; contact {test['contact']:.1%})"
    return {label: float(test["success"])}


def run_wall(config: dict) -> float | None:
    """A run's wall time [s]: training (``wall_time_s``) plus self-imitation and its gate."""
    cfg = config or {}
    parts = [cfg.get("wall_time_s"), (cfg.get("sil") or {}).get("seconds"), (cfg.get("gate") or {}).get("seconds")]
    known = [float(p) for p in parts if p is not None]
    return sum(known) if known else None


def xlabel_for(config: dict) -> str:
    """The curve's x axis for a run's ``config.json``: a schedule policy steps whole episodes."""
    return "episodes (one decision each)" if (config or {}).get("schedule") else "timesteps"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.curve", description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", help="a folder written by yarn-env train (with evaluations.npz)")
    ap.add_argument("--baseline", action="append", default=[], metavar="NAME=RATE",
                    help="a success rate to draw as a horizontal line (repeatable), e.g. table3=0.07")
    args = ap.parse_args(argv)
    try:
        baselines = dict(parse_baseline(b) for b in args.baseline)
    except ValueError as exc:
        ap.error(str(exc))
    folder = Path(args.folder)
    if not (folder / "evaluations.npz").is_file():
        ap.error(f"{folder}: no evaluations.npz (expected a folder written by yarn-env train)")
    cfg = {}
    if (folder / "config.json").is_file():
        cfg = json.loads((folder / "config.json").read_text())
    png = write_curve(folder, run_wall(cfg), baselines or cfg.get("baselines"), xlabel_for(cfg), marks_for(cfg))
    print(f"wrote {folder / 'curve.csv'} and {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
