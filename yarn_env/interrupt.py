"""Interrupted work is kept: Ctrl-C (SIGINT), and SIGTERM during a ``yarn-env`` command.

A long loop of the package (the time loop of :func:`~yarn_env.runtime.simulate.simulate`, the
search of :func:`~yarn_env.policies.planning.cem` and :func:`~yarn_env.policies.planning.plan_schedule`,
the runs of ``yarn-env bench``) that a ``KeyboardInterrupt`` stops raises
:class:`Interrupted` instead: still a ``KeyboardInterrupt``, so code that catches that
goes on working, but carrying what was finished (``partial``: the trajectory so far, the
best schedule so far, the benchmark rows so far) and one line saying where it stopped
(``message``). The command line writes that work to its outputs, each marked partial
(:mod:`yarn_env.tools.cli`), prints one line on stderr and exits with :data:`EXIT_STATUS`.

:func:`sigterm_as_interrupt` turns a SIGTERM (``kill PID``, a batch system's time limit)
into the same ``KeyboardInterrupt`` for the duration of a command, so both keep the
finished work the same way.
"""
from __future__ import annotations

import contextlib
import signal
import sys
import threading
from typing import Any, Iterator

__all__ = ["EXIT_STATUS", "Interrupted", "report", "sigterm_as_interrupt"]

#: the exit status of an interrupted command (128 + SIGINT, what shells report for Ctrl-C)
EXIT_STATUS = 130


class Interrupted(KeyboardInterrupt):
    """A ``KeyboardInterrupt`` that carries the work done before it.

    Attributes
    ----------
    message : str
        Where the work stopped, or (``saved``) what was written: one line, without the
        program's name (``"interrupted at t = 0.412 s"``).
    partial : object or None
        What was finished (None: nothing was).
    saved : bool
        The partial work has been written already; ``message`` says where.
    """

    def __init__(self, message: str = "interrupted", partial: Any = None, saved: bool = False):
        super().__init__(message)
        self.message = message
        self.partial = partial
        self.saved = saved


def report(exc: BaseException, prog: str = "yarn-env") -> int:
    """Print the one line of an interrupted command on stderr (``PROG: MESSAGE``, with
    ``; nothing was saved`` where the work was not written) and return :data:`EXIT_STATUS`."""
    message = getattr(exc, "message", "") or "interrupted"
    if not getattr(exc, "saved", False):
        message += "; nothing was saved"
    sys.stdout.flush()
    print(f"{prog}: {message}", file=sys.stderr, flush=True)
    return EXIT_STATUS


def _raise_interrupt(signum, frame):
    """The SIGTERM handler of :func:`sigterm_as_interrupt`: the same exception as Ctrl-C."""
    raise KeyboardInterrupt(f"signal {signum}")


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Inside the block a SIGTERM raises ``KeyboardInterrupt`` in the main thread, as
    Ctrl-C does; the handler that was there is put back afterwards. Where the system has
    no SIGTERM, or outside the main thread (where Python cannot set handlers), the block
    runs with the signals as they are."""
    sig = getattr(signal, "SIGTERM", None)
    if sig is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(sig, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(sig, previous if previous is not None else signal.SIG_DFL)
