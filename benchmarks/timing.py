"""The timing rule of the kernel benchmarks: the best of 7 rounds of ``repeat`` calls."""
import time


def best_of_rounds(fn, repeat: int, rounds: int = 7) -> float:
    """Microseconds per call of ``fn()``: the fastest of ``rounds`` rounds of ``repeat``
    calls, after one call that compiles or loads it."""
    fn()
    best = float("inf")
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(repeat):
            fn()
        best = min(best, (time.perf_counter() - t0) / repeat)
    return 1e6 * best
