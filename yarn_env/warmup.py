"""Moved to :mod:`yarn_env.runtime.warmup` (the simulation runtime); ``yarn_env.warmup`` stays an
alias of that module (``sys.modules`` holds one object under both names, so its functions,
constants and monkeypatches are shared)."""
import sys

from .runtime import warmup as _moved

if __name__ == "__main__":  # pragma: no cover  (python -m yarn_env.warmup)
    raise SystemExit(_moved.main())
sys.modules[__name__] = _moved
