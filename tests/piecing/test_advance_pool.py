"""The thread pool of the vector env (yarn_env.runtime.advance_pool): results in job
order, serial jobs on the calling thread, failures raised after every job ran."""
from __future__ import annotations

import threading

import numpy as np
import pytest

from yarn_env.runtime.advance_pool import AdvancePool, check_threads, default_threads
from yarn_env.piecing.contact_kernels import check_intervals
from yarn_env.solvers.ga_advance import ga_advance


def test_the_compiled_step_control_and_contact_check_release_the_gil():
    assert ga_advance.targetoptions["nogil"] and check_intervals.targetoptions["nogil"]


def test_results_come_in_job_order_from_several_threads():
    pool = AdvancePool(3)
    names = []
    barrier = threading.Barrier(3, timeout=10)

    def job(i):
        def run():
            if i < 3:
                barrier.wait()  # the first three jobs can only pass together: three threads
            names.append(threading.current_thread().name)
            return np.sqrt(float(i))
        return run

    out = pool.run([job(i) for i in range(9)])
    assert out == [np.sqrt(float(i)) for i in range(9)]
    assert len(set(names)) == 3
    pool.close()
    assert pool.run([job(5)]) == [np.sqrt(5.0)]  # closed: the caller runs it


def test_serial_jobs_run_on_the_calling_thread():
    pool = AdvancePool(2)
    caller = threading.current_thread()
    out = pool.run([lambda: threading.current_thread()] * 4, serial=[True, False, True, False])
    assert out[0] is caller and out[2] is caller
    with pytest.raises(ValueError, match="serial of length 1"):
        pool.run([lambda: 1, lambda: 2], serial=[True])
    pool.close()


def test_the_first_failure_in_job_order_is_raised_after_every_job_ran():
    pool = AdvancePool(2)
    done = []

    def job(i):
        def run():
            done.append(i)
            if i in (2, 4):
                raise ArithmeticError(f"job {i}")
        return run

    with pytest.raises(ArithmeticError, match="job 2"):
        pool.run([job(i) for i in range(6)])
    assert sorted(done) == list(range(6))
    pool.close()


def test_thread_counts():
    assert default_threads(1) == 1
    assert 1 <= default_threads(64) <= 64
    assert check_threads(None, 16) == default_threads(16)
    assert check_threads(3, 1) == 3
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(ValueError, match="threads = "):
            check_threads(bad, 4)
