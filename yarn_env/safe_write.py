"""Output files written whole, and never over a file another run wrote meanwhile.

Every file a command writes at the end of its work (``simulate --out``, ``plot --out``,
``replay --gif``, ``plan --out``, the files of ``bench --out``, the demonstrations of
``agents.train``, ``agents.demos`` and ``agents.schedule_demos``) goes through
:func:`atomic_path`: the writer writes a temporary file in the destination's folder
(``.NAME.XXXXXXXX.tmp.SUFFIX``, with the destination's suffix, from which numpy,
matplotlib and PIL take the format), and the temporary file is moved into place only if
the destination does not exist at that moment. The move is an exclusive create: a hard
link of the temporary file under the final name, which fails when the name is taken
(where the file system has no hard links: an ``O_CREAT | O_EXCL`` claim of the name, then
a rename of the temporary file over the claim). A run that finds the name taken gets a
:class:`~yarn_env.errors.YarnEnvError` naming the file, and its temporary file is
removed: two runs writing one file give one result and one clean error, never a silent
overwrite, and a reader never sees a file cut short.

A file that was there when the run started is replaced only where the caller allows it
(``replaces``: the :func:`file_id` taken at the start, e.g. with ``--force``), and only
if it is still that file (same device, inode, size and modification time [ns]); a file
another run wrote meanwhile is never replaced. (That check and the rename are two system
calls: a writer finishing in the microseconds between them is not seen.)

:func:`folder_lock` holds an advisory lock (``flock``) on a folder for a run that writes
many files there over its course (``agents.train``, ``yarn-env bench``), so a second run
into the same folder is refused when it starts, not when it ends. The lock goes with the
process: a killed run leaves none behind.
"""
from __future__ import annotations

import contextlib
import errno
import os
import secrets
from pathlib import Path
from typing import Iterator

from .errors import YarnEnvError

__all__ = ["FileId", "atomic_path", "file_id", "folder_lock", "publish", "temp_path"]

#: what identifies one version of a file: ``(st_dev, st_ino, st_size, st_mtime_ns)``
FileId = tuple

#: errors of ``os.link`` that mean "this file system has no hard links" (not "the name is taken")
_NO_LINKS = {errno.EPERM, errno.EACCES, errno.ENOSYS, errno.EXDEV, errno.EMLINK,
             getattr(errno, "ENOTSUP", errno.EOPNOTSUPP), errno.EOPNOTSUPP}


def file_id(path) -> FileId | None:
    """The identity of the file now at ``path`` (device, inode, size [bytes],
    modification time [ns]), or None when nothing is there."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)


def temp_path(path) -> Path:
    """A fresh temporary name beside ``path``: hidden, unique, with ``path``'s suffix
    (``out/run.npz`` -> ``out/.run.1a2b3c4d.tmp.npz``)."""
    path = Path(path)
    return path.with_name(f".{path.stem}.{secrets.token_hex(4)}.tmp{path.suffix}")


def _taken(path: Path, what: str) -> YarnEnvError:
    return YarnEnvError(
        f"{what} {path}: another run wrote this file while this one was going; it was not "
        f"overwritten and this run's result was not saved (give each run its own {what}, "
        "or run them one after the other)")


def _link_exclusive(tmp: Path, path: Path, what: str) -> None:
    """Put ``tmp`` in place as ``path`` only if ``path`` does not exist (``YarnEnvError``
    otherwise); ``tmp`` is gone afterwards."""
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise _taken(path, what) from None
    except OSError as exc:
        if exc.errno not in _NO_LINKS:
            raise
        try:  # no hard links here: claim the name, then rename over the claim
            os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
        except FileExistsError:
            raise _taken(path, what) from None
        os.replace(tmp, path)
        return
    os.unlink(tmp)


def publish(tmp, path, replaces: FileId | None = None, what: str = "--out") -> Path:
    """Move the finished temporary file ``tmp`` to ``path``.

    ``path`` must not exist, or (with ``replaces``, the :func:`file_id` of the file
    that was there when the run started) must still be that file; otherwise a
    :class:`YarnEnvError` naming ``path`` and the option ``what`` (``"--out"``,
    ``"--gif"``), and ``tmp`` is removed. Returns ``path``.
    """
    tmp, path = Path(tmp), Path(path)
    try:
        if replaces is not None:
            now = file_id(path)
            if now is not None:
                if now != replaces:
                    raise YarnEnvError(
                        f"{what} {path}: the file changed while this run was going (another run "
                        "wrote it); it was not overwritten and this run's result was not saved")
                os.replace(tmp, path)
                return path
        _link_exclusive(tmp, path, what)
        return path
    finally:
        if tmp.exists():
            tmp.unlink()


@contextlib.contextmanager
def atomic_path(path, replaces: FileId | None = None, what: str = "--out") -> Iterator[Path]:
    """A temporary path to write ``path``'s content to; on leaving the block the file
    written there is moved into place by :func:`publish` (the same rules: ``path`` must
    not exist, or still be the file ``replaces``). A block that raises, or writes
    nothing, leaves no file behind and publishes nothing.

    Example::

        with atomic_path(out, what="--out") as tmp:
            np.savez_compressed(tmp, q=q)
    """
    path = Path(path)
    tmp = temp_path(path)
    try:
        yield tmp
    except BaseException:
        if tmp.exists():
            tmp.unlink()
        raise
    if tmp.exists():
        publish(tmp, path, replaces, what)


@contextlib.contextmanager
def folder_lock(folder, what: str = "--out") -> Iterator[Path]:
    """Hold an exclusive advisory lock on the existing folder ``folder`` inside the
    block; a :class:`YarnEnvError` naming the folder and the option ``what`` when another
    run holds it. Where the system has no ``flock`` (Windows) or the file system refuses
    it, the block runs unlocked (the per-file checks of :func:`publish` still hold)."""
    folder = Path(folder)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - no advisory locks on this system
        yield folder
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        locked = True
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise YarnEnvError(f"{what} {folder}: another run is writing to this folder; wait for "
                               f"it to end or give this run another {what}") from None
        except OSError:  # a file system without locks (some network mounts)
            locked = False
        try:
            yield folder
        finally:
            if locked:  # for every process that shares the descriptor, a forked child too
                fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)
