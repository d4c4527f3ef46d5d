"""Soak test of the environment: RSS, non-finite values and exceptions over many steps.

Usage::

    python benchmarks/soak.py [--steps 200000] [--scene FILE] [--seed 0]

Prints a table of resident memory at checkpoints; exit status 1 if any
observation or reward was non-finite or any exception was raised.
See :mod:`yarn_env.tools.soak`.
"""
import sys

from yarn_env.tools.soak import main

if __name__ == "__main__":
    sys.exit(main())
