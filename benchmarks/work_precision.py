"""Work-precision sweep (error vs wall time) for Case 1 and Case 2: `yarn-env bench accuracy`.

Usage::

    python benchmarks/work_precision.py [--quick] [--out DIR]

Writes its table and CSV (and plot) to DIR (default ``bench_out``); see
``docs/bench/README.md``.
"""
from __future__ import annotations

import argparse
import sys

from yarn_env.bench import run_bench


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a small sweep (about 1-2 minutes)")
    ap.add_argument("--out", default="bench_out", help="folder for the CSV, text and plots")
    args = ap.parse_args(argv)
    args.what = "accuracy"
    return run_bench(args)


if __name__ == "__main__":
    sys.exit(main())
