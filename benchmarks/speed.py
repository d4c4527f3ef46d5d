"""Speed of the core (Case 1 wall time, numba warm-up, environment steps/s): `yarn-env bench speed`.

Usage::

    python benchmarks/speed.py [--quick] [--out DIR]

Writes its table and CSV (and plot) to DIR (default ``bench_out``); see
``docs/bench/README.md``.
"""
import sys

from yarn_env.tools.bench import script_main

if __name__ == "__main__":
    sys.exit(script_main("speed", description=__doc__.split("\n\n")[0]))
