"""A second process that compiles the scene-independent kernels into numba's on-disk cache.

With an empty cache (a first run, a new version, or a fresh ``NUMBA_CACHE_DIR``) the first
``simulate`` or env step spends most of its time compiling. Some kernels take the same
argument types in every scene: the block LU of the Newton matrices, the blow-up check, the
validity bounds and the piecing task's contact scan (:func:`kernels`). :func:`start` compiles
them in a child process (``python -m yarn_env.runtime.warmup``) while the first process compiles the
scene's fused terms and the step control; the cache is shared through the file system, so
the first process loads those kernels when it reaches them instead of compiling them (on two
cores the two compile side by side). Results do not change: the kernels are the same, only
who compiles them.

:func:`start` is called by :func:`~yarn_env.runtime.simulate.simulate` and by the env's constructor;
it starts the child at most once per process, only when caching is on, the cache holds no
block LU (a cold cache), a CPU is spare (:func:`_spare_cpus`: the CPUs busy in the last
0.1 s, from ``/proc/stat``, at least half a CPU below the CPUs less this process's own),
and no other warm-up holds the lock file in the cache directory. ``YARN_ENV_WARMUP=0``
turns it off, ``YARN_ENV_WARMUP=1`` starts it without a spare CPU.
"""
from __future__ import annotations

import logging
import os
import subprocess
import sys
import time
from types import SimpleNamespace

import numpy as np

from .advance_pool import usable_cores

log = logging.getLogger(__name__)

#: the environment variable that turns the warm-up off (``0``) or on without a spare CPU (``1``)
ENV_VAR = "YARN_ENV_WARMUP"
#: a lock file older than this [s] is taken for one left by a killed warm-up
STALE_LOCK_S = 900.0
_LOCK_NAME = "yarn_env_warmup.lock"
_child: subprocess.Popen | None = None
_started = False


def kernels() -> dict:
    """``{name: dispatcher}`` of the kernels :func:`compile_all` compiles (the block LU's
    ``solve`` within ``_correction``, which a run loads from the cache without it)."""
    from . import validity_kernels
    from ..linalg import block_lu
    from ..physics import kernels as kn
    from ..piecing import contact_kernels
    from ..solvers import ga_kernel
    return {"block_lu.factor": block_lu.factor,
            "ga_kernel._correction": ga_kernel._correction,   # with block_lu.solve
            "kernels.state_extremes": kn.state_extremes,
            "validity_kernels.frame_bounds": validity_kernels.frame_bounds,
            "contact_kernels.check_intervals": contact_kernels.check_intervals}


def signatures() -> dict[str, set]:
    """``{name: the argument types compiled so far}`` of the :func:`kernels`."""
    return {name: set(d.signatures) for name, d in kernels().items()}


def compile_all() -> dict[str, set]:
    """Compile (or load) the :func:`kernels` for the argument types a run passes them, through
    the same Python paths as a run where there is one; returns :func:`signatures`."""
    from ..linalg.block_lu import Factors, factor
    from ..physics.kernels import state_extremes
    from ..piecing.contact_kernels import CompiledChains
    from ..solvers.ga_kernel import _correction
    from .validity import ValidityMonitor
    # block LU of 3-node bands of the cable's 6-coordinate blocks (Case 1) and of the rod's 9
    # (the piecing scenes), with the generalized-alpha struct's types
    n_nodes = 3
    for dpn in (6, 9):
        n = n_nodes * dpn
        kl = ku = 2 * dpn - 1
        fac = Factors(np.arange(n, dtype=np.int64), n_nodes).arrays
        ab = np.zeros((2 * kl + ku + 1, n))
        ab[kl + ku] = 1.0
        factor(ab, kl, ku, fac)
        r, dx = np.ones(n), np.empty(n)
        _correction(fac, r, dx, 1.0)
    state_extremes(np.zeros(n), np.zeros(n), 6)
    monitor = ValidityMonitor(n_nodes, 0.01, True, 6)
    q = np.zeros((2, n))
    q[:, 3:6 * n_nodes:6] = 1.0
    monitor.reset(q[0])
    monitor.bounds(q)
    # the contact scan of one capsule chain against a yarn far away
    part = SimpleNamespace(starts=np.zeros((1, 3)), dirs=np.array([[0.0, 0.0, 1e-3]]),
                           centres=np.array([[0.0, 0.0, 5e-4]]), radii=np.array([5e-4]),
                           radius=1e-4, group_centres=np.array([[0.0, 0.0, 5e-4]]),
                           group_radii=np.array([6e-4]))
    chains = CompiledChains([part], 1e-4, 0.5, 1e-2)
    frames = np.zeros((2, 3, 3))
    frames[:, :, 0] = 1.0 + np.arange(3)[None, :] * 1e-3
    chains.run(frames, True)
    return signatures()


def _cache_dir() -> str | None:
    """The directory of the block LU's cache index, or None where it holds one (a warm cache)
    or caching is off or numba's cache layout is not the one known here."""
    from ..linalg.block_lu import factor
    from ..physics.kernels import CACHE
    if not CACHE:
        return None
    try:
        cache_file = factor._cache._cache_file   # numba's IndexDataCacheFile (private)
        if cache_file._load_index():             # {} when absent or stale
            return None
        return factor._cache._cache_path
    except (AttributeError, OSError, ValueError, EOFError):
        return None


#: how long :func:`_spare_cpus` watches the machine's CPU counters [s]
SAMPLE_S = 0.1


def _busy_cpus(sample_s: float = SAMPLE_S) -> float | None:
    """CPUs busy now, in other processes: the non-idle share of the machine's CPU time in
    ``/proc/stat`` over ``sample_s`` (this process sleeps meanwhile) times the CPUs; None
    where there is no ``/proc/stat``."""
    def ticks():
        with open("/proc/stat") as f:
            fields = [float(x) for x in f.readline().split()[1:]]
        return sum(fields[:8]), fields[3] + fields[4]   # all but guest time; idle + iowait
    try:
        total0, idle0 = ticks()
        time.sleep(sample_s)
        total1, idle1 = ticks()
    except (OSError, ValueError, IndexError):
        return None
    if total1 <= total0:
        return None
    cpus = os.cpu_count() or 1
    return cpus * (1.0 - (idle1 - idle0) / (total1 - total0))


def _spare_cpus() -> float:
    """CPUs this process may use less the one it runs on and those busy now: on a machine
    without a spare CPU the two compilations would only take turns. Measured over
    :data:`SAMPLE_S` from the CPU counters (:func:`_busy_cpus`); where there are none, the
    one-minute load average stands for the busy CPUs (and lags: right after other work it
    still counts it)."""
    busy = _busy_cpus()
    if busy is None:
        try:
            busy = os.getloadavg()[0]
        except OSError:
            busy = 1.0
    return usable_cores() - 1.0 - busy


def start() -> subprocess.Popen | None:
    """Start the warm-up child unless it is off, started already, no CPU is spare, the cache
    is warm or another warm-up is running (see the module docstring); returns it, or None."""
    global _child, _started
    mode = os.environ.get(ENV_VAR, "")
    if _started or mode == "0":
        return None
    _started = True
    where = _cache_dir()
    if where is None:
        return None
    if mode != "1" and _spare_cpus() < 0.5:
        return None
    lock = os.path.join(where, _LOCK_NAME)
    try:
        os.makedirs(where, exist_ok=True)
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            if time.time() - os.path.getmtime(lock) < STALE_LOCK_S:
                return None
            os.remove(lock)
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        os.close(fd)
    except OSError:
        return None
    env = dict(os.environ)
    env[ENV_VAR] = "0"
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in env.get("PYTHONPATH", "").split(
        os.pathsep) if p])
    try:
        _child = subprocess.Popen([sys.executable, "-m", "yarn_env.runtime.warmup", lock], env=env,
                                  stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, start_new_session=True)
    except OSError as exc:
        log.debug("no numba warm-up process: %s", exc)
        os.remove(lock)
        return None
    return _child


def main(argv=None) -> int:
    """The child: compile the :func:`kernels`, then remove the lock file ``argv[0]``."""
    argv = sys.argv[1:] if argv is None else argv
    try:
        compile_all()
    finally:
        if argv:
            try:
                os.remove(argv[0])
            except OSError:
                pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
