"""How long numba spent compiling: the run's time and the kernels' compile time apart.

With an empty kernel cache the first run of a scene compiles its kernels (tens of seconds on
two cores; later runs load them from the cache, :mod:`yarn_env.kernel_cache`).
:class:`CompileClock` adds up the outermost ``numba:compile`` events while it is open (a
kernel compiled inside another's compilation counts once), so a caller reports the run's
own time (its wall time less the compile time) and the compile time beside it.
"""
from __future__ import annotations

import threading
import time

from numba.core import event

__all__ = ["CompileClock"]


class _Outermost(event.Listener):
    """Sums the durations [s] of the outermost compile events, per thread."""

    def __init__(self):
        self.total = 0.0
        self._local = threading.local()
        self._lock = threading.Lock()

    def on_start(self, ev):
        depth = getattr(self._local, "depth", 0)
        if depth == 0:
            self._local.t0 = time.perf_counter()
        self._local.depth = depth + 1

    def on_end(self, ev):
        depth = getattr(self._local, "depth", 1) - 1
        self._local.depth = depth
        if depth == 0:
            with self._lock:
                self.total += time.perf_counter() - self._local.t0


class CompileClock:
    """A context manager: ``seconds`` [s] numba compiled while it was open.

    Example::

        with CompileClock() as clock:
            run()
        print(clock.seconds)
    """

    def __init__(self):
        self._listener = _Outermost()

    @property
    def seconds(self) -> float:
        return self._listener.total

    def __enter__(self) -> "CompileClock":
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc) -> None:
        event.unregister("numba:compile", self._listener)
