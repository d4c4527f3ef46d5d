"""Independent jobs on a few persistent threads: the physics of N envs side by side.

:class:`AdvancePool` runs a list of jobs (callables without arguments) and
returns their results in the order of the list. ``threads - 1`` persistent
worker threads and the calling thread take the jobs one by one from a shared
counter, so a slow job (a hard control step) does not hold up the others. A
job that only the calling thread may run (``serial``) is taken by it alone,
before it joins the others.

The speed-up comes from the jobs' compiled parts that release Python's GIL:
:func:`~yarn_env.solvers.ga_advance.ga_advance` (``nogil``), the swept contact
check :func:`~yarn_env.piecing.contact_kernels.check_intervals` (``nogil``) and
numpy's array loops; their Python parts run one at a time. No job here starts
numba's own threads (no ``parallel=True`` kernel in the step), so the threads
are the only ones and ``threads`` at most the cores (:func:`default_threads`)
does not oversubscribe them.

Every job runs as it would in a loop: jobs that share no mutable state give
the same results, bit for bit, in any order and on any thread. A job that
raises does not stop the others; after all have run, the exception of the
first failed job in list order is raised.
"""
from __future__ import annotations

import itertools
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable, Sequence

__all__ = ["AdvancePool", "default_threads", "check_threads", "usable_cores"]


def usable_cores() -> int:
    """The cores this process may run on (its affinity; the machine's where there is none)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def default_threads(n_jobs: int) -> int:
    """``min(n_jobs, cores this process may run on)`` (at least 1)."""
    return max(1, min(int(n_jobs), usable_cores()))


def check_threads(threads, n_jobs: int) -> int:
    """``threads`` (None: :func:`default_threads`) as a whole number >= 1."""
    if threads is None:
        return default_threads(n_jobs)
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads = {threads!r}: expected a whole number >= 1 (1: no threads), "
                         "or None for min(num_envs, cores)")
    return int(threads)


class AdvancePool:
    """``threads`` threads (the caller's and ``threads - 1`` workers) for :meth:`run`.

    Parameters
    ----------
    threads : int
        >= 1; 1 runs every job in the calling thread (no worker is started).
    """

    def __init__(self, threads: int) -> None:
        self.threads = check_threads(threads, 1)
        self._executor = (ThreadPoolExecutor(self.threads - 1, thread_name_prefix="yarn-advance")
                          if self.threads > 1 else None)

    def run(self, jobs: Sequence[Callable[[], Any]], serial: Sequence[bool] | None = None) -> list:
        """The results of ``jobs`` (in their order); ``serial[i]`` True: job i runs
        in the calling thread (module docstring for threads and exceptions)."""
        n = len(jobs)
        serial = [False] * n if serial is None else list(serial)
        if len(serial) != n:
            raise ValueError(f"serial of length {len(serial)}: expected one flag per job ({n})")
        results: list = [None] * n
        errors: list = [None] * n

        def do(i: int) -> None:
            try:
                results[i] = jobs[i]()
            except BaseException as exc:  # raised after all jobs ran (module docstring)
                errors[i] = exc

        shared = [i for i in range(n) if not serial[i]]
        workers = 0 if self._executor is None else min(self.threads, len(shared)) - 1
        if workers <= 0:
            for i in range(n):
                do(i)
        else:
            counter = itertools.count()   # next() on it is atomic under the GIL

            def take() -> None:
                while (k := next(counter)) < len(shared):
                    do(shared[k])

            futures = [self._executor.submit(take) for _ in range(workers)]
            for i in range(n):
                if serial[i]:
                    do(i)
            take()
            for future in futures:
                future.result()
        for exc in errors:
            if exc is not None:
                raise exc
        return results

    def close(self) -> None:
        """Stop the worker threads (a later :meth:`run` runs everything in the caller)."""
        if self._executor is not None:
            self._executor.shutdown(wait=True)
            self._executor = None
