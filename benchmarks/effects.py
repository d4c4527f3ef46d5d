"""Cost and effect of each physics option on Case 1: `yarn-env bench effects`.

Usage::

    python benchmarks/effects.py [--quick] [--out DIR]

Writes its table and CSV (and plot) to DIR (default ``bench_out``); see
``docs/bench/README.md``.
"""
import sys

from yarn_env.tools.bench import script_main

if __name__ == "__main__":
    sys.exit(script_main("effects", description=__doc__.split("\n\n")[0]))
