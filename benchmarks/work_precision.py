"""Work-precision sweep (error vs wall time) for Case 1 and Case 2: `yarn-env bench accuracy`.

Usage::

    python benchmarks/work_precision.py [--quick] [--out DIR]

Writes its table and CSV (and plot) to DIR (default ``bench_out``); see
``docs/bench/README.md``.
"""
import sys

from yarn_env.tools.bench import script_main

if __name__ == "__main__":
    sys.exit(script_main("accuracy", description=__doc__.split("\n\n")[0]))
