"""Fan-out of independent jobs: serially, or over Ray workers (local or a cluster).

:func:`parallel_map` applies a function to a list of items and returns the
results in the order of the items, whichever way it runs them:

- ``workers = 1`` (the default everywhere): a plain loop in this process; Ray
  is not imported.
- ``workers > 1`` and no address: a local Ray instance with ``workers`` CPUs
  (no dashboard, logs in a temporary folder), shut down afterwards.
- ``address`` given (``"auto"``, ``"ray://host:10001"`` or ``"host:6379"``):
  the jobs go to that Ray cluster (``ray start --head`` on one machine,
  ``ray start --address=HOST:6379`` on the others), at most ``workers`` at a
  time. Every node needs this package installed (``pip install
  'yarn_env[ray]'``) at the same version as the caller.

A job must depend only on its item (e.g. an episode on its seed): then the
results are the same however the jobs are spread. ``fn`` and the items are
sent to the workers with Ray's pickling, so ``fn`` must be a module-level
function of an importable module.
"""
from __future__ import annotations

import argparse
import logging
import tempfile
from typing import Callable, Iterable, Sequence, TypeVar

from .errors import UsageError
from .extras import require

__all__ = ["parallel_map", "check_workers", "add_worker_args", "set_connect_timeout",
           "RAY_INSTALL_HINT"]

log = logging.getLogger(__name__)

T = TypeVar("T")
R = TypeVar("R")

RAY_INSTALL_HINT = "pip install 'yarn_env[ray]'"


def check_workers(workers, address: str | None = None) -> int:
    """``workers`` as an int >= 1; :class:`~yarn_env.errors.UsageError` naming the
    value otherwise (also for an empty ``address``, or one where no cluster answers:
    :func:`check_reachable`, so that a command fails before its work, not after)."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise UsageError(f"workers = {workers!r}: expected an integer >= 1")
    if address is not None and (not isinstance(address, str) or not address.strip()):
        raise UsageError(f"ray address = {address!r}: expected 'auto', 'HOST:PORT' or "
                         "'ray://HOST:PORT'")
    if address is not None:
        check_reachable(address)
    return workers


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer >= 1")
    return value


#: how long [s] a cluster address may take to accept a connection before it is given up, by
#: default (``--ray-timeout``, :func:`set_connect_timeout`)
RAY_CONNECT_TIMEOUT = 30.0
#: the largest ``--ray-timeout`` [s]
MAX_CONNECT_TIMEOUT = 3600.0
_connect_timeout = RAY_CONNECT_TIMEOUT


def set_connect_timeout(seconds: float) -> None:
    """The connection timeout [s] of :func:`check_reachable` from now on in this process (the
    ``--ray-timeout`` option of every command that fans out sets it)."""
    global _connect_timeout
    if (isinstance(seconds, bool) or not isinstance(seconds, (int, float))
            or not 0 < seconds <= MAX_CONNECT_TIMEOUT):
        raise UsageError(f"ray connection timeout = {seconds!r}: expected a number of seconds in "
                         f"(0, {MAX_CONNECT_TIMEOUT:g}]")
    _connect_timeout = float(seconds)


def check_reachable(address: str, timeout: float | None = None) -> None:
    """Raise :class:`~yarn_env.errors.UsageError` when nothing accepts a TCP connection at a
    ``HOST:PORT`` or ``ray://HOST:PORT`` cluster address within ``timeout`` [s] (default the
    process's, :func:`set_connect_timeout`: Ray's own connection retries for minutes);
    ``"auto"`` and other forms are left to Ray."""
    import socket
    timeout = _connect_timeout if timeout is None else timeout
    text = address.strip()
    if text.startswith("ray://"):
        text = text[len("ray://"):]
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit():
        return
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except OSError as exc:
        reason = "no answer" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise UsageError(f"--ray-address {address}: no Ray cluster answers there within "
                         f"{timeout:g} s ({reason}); start one with `ray start --head` or "
                         "leave the option out for a local instance") from None


def add_worker_args(parser: argparse.ArgumentParser) -> None:
    """The ``--workers N`` and ``--ray-address ADDR`` options of every command that fans out."""
    parser.add_argument("--workers", type=_positive_int, default=1,
                        help="Ray workers to spread the independent runs over (default 1: "
                        f"serially, without Ray; more needs {RAY_INSTALL_HINT})")
    parser.add_argument("--ray-address", default=None, metavar="ADDR",
                        help="a running Ray cluster ('auto', HOST:6379 or ray://HOST:10001; "
                        "started with `ray start --head`); default a local Ray instance")
    parser.add_argument("--ray-timeout", type=_connect_seconds, default=RAY_CONNECT_TIMEOUT,
                        action=_SetTimeout, metavar="S",
                        help=f"seconds the --ray-address may take to accept a connection before "
                        f"the command fails (default {RAY_CONNECT_TIMEOUT:g})")


def _connect_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is None or not 0 < value <= MAX_CONNECT_TIMEOUT:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number of seconds in "
                                         f"(0, {MAX_CONNECT_TIMEOUT:g}]")
    return value


class _SetTimeout(argparse.Action):
    """``--ray-timeout S``: stored, and the process's connection timeout from then on."""

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, values)
        set_connect_timeout(values)


def _import_ray():
    return require("ray", "ray", "running on more than one worker (--workers, --ray-address)")


def parallel_map(fn: Callable[[T], R], items: Iterable[T], workers: int = 1,
                 address: str | None = None,
                 on_result: Callable[[int, R], None] | None = None) -> list[R]:
    """``[fn(item) for item in items]``, spread over ``workers`` Ray workers.

    Parameters
    ----------
    fn : callable
        A module-level function of one argument.
    items : iterable
        The jobs' arguments (picklable).
    workers : int
        ``1``: run serially here, without Ray. More: at most that many jobs
        run at once (a local Ray instance of that many CPUs, or a cluster).
    address : str, optional
        A running Ray cluster (``"auto"``, ``"HOST:6379"``,
        ``"ray://HOST:10001"``); default a local instance. With an address,
        ``workers = 1`` also runs on the cluster.
    on_result : callable(index, result), optional
        Called as each job finishes (in completion order), e.g. for a
        progress bar.

    Returns
    -------
    list
        The results in the order of ``items``. An exception raised by a job
        is raised here (Ray re-raises it as an instance of the same class).
    """
    items = list(items)
    check_workers(workers, address)
    if workers == 1 and address is None:
        out = []
        for i, item in enumerate(items):
            out.append(fn(item))
            if on_result is not None:
                on_result(i, out[-1])
        return out
    ray = _import_ray()
    started = False
    if not ray.is_initialized():
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, logging_level=logging.WARNING,
                     _temp_dir=tempfile.mkdtemp(prefix="yarn_env_ray_"), log_to_driver=False)
        else:   # check_workers has found it reachable
            ray.init(address=address, logging_level=logging.WARNING, log_to_driver=False)
        started = True
    try:
        return _ray_map(ray, fn, items, workers, on_result)
    finally:
        if started:
            ray.shutdown()


def _ray_map(ray, fn, items: Sequence, workers: int, on_result) -> list:
    """Submit ``items`` with at most ``workers`` in flight; results in item order."""
    remote = ray.remote(num_cpus=1, max_retries=0)(fn)
    results: list = [None] * len(items)
    pending: dict = {}
    nxt = 0
    while nxt < len(items) or pending:
        while nxt < len(items) and len(pending) < workers:
            pending[remote.remote(items[nxt])] = nxt
            nxt += 1
        done, _ = ray.wait(list(pending), num_returns=1)
        for ref in done:
            i = pending.pop(ref)
            results[i] = ray.get(ref)
            if on_result is not None:
                on_result(i, results[i])
    log.info("ran %d jobs on %d Ray workers", len(items), workers)
    return results
