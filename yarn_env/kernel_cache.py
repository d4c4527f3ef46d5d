"""numba's on-disk cache, keyed by the package's kernel sources.

numba checks a cached function against its own source file only (its modification time
and size), while the machine code it stores holds the code of every compiled function it
calls, inlined or linked. An edit of a callee in another module, or an upgrade over a cache
that survives, would leave the callers' cached code in force: the physics silently the
old one. :func:`configure` therefore points numba's cache (``numba.config.CACHE_DIR``) at
a folder named by the package version and a hash of every package module that holds
compiled code (:func:`source_key`): any change to a kernel's source, in any module, is a
new folder, compiled afresh; an unchanged package finds its folder again, in every process
(the warm-up child included).

The folder is ``<base>/numba-<version>-<key>``, ``<base>`` the ``NUMBA_CACHE_DIR`` the
user set, else ``$XDG_CACHE_HOME/yarn_env`` (``~/.cache/yarn_env``). Older folders are
left to the user (``yarn-env`` does not delete what it did not just write). Set
``YARN_ENV_KERNEL_CACHE=off`` for numba's own layout (beside the sources).
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

#: the environment variable that turns the keyed cache off (``off``)
ENV_VAR = "YARN_ENV_KERNEL_CACHE"
_ROOT = Path(__file__).resolve().parent
_MARKERS = (b"njit", b"numba")


def kernel_sources(root: Path = _ROOT) -> list[Path]:
    """The package's modules that hold or steer compiled code (they mention numba), sorted."""
    return sorted(p for p in root.rglob("*.py")
                  if "__pycache__" not in p.parts and any(m in p.read_bytes() for m in _MARKERS))


def source_key(root: Path = _ROOT) -> str:
    """12 hex digits of the SHA-256 of the :func:`kernel_sources` (their paths and bytes)."""
    h = hashlib.sha256()
    for path in kernel_sources(root):
        h.update(str(path.relative_to(root)).encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:12]


def cache_dir(version: str, root: Path = _ROOT) -> Path:
    """The cache folder of this package's sources (see the module docstring)."""
    base = os.environ.get("NUMBA_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        base = os.path.join(xdg, "yarn_env")
    return Path(base) / f"numba-{version}-{source_key(root)}"


def configure(version: str) -> Path | None:
    """Point numba's cache at :func:`cache_dir` (before any kernel of the package is
    defined); returns the folder, or None when ``YARN_ENV_KERNEL_CACHE=off``."""
    if os.environ.get(ENV_VAR, "").lower() == "off":
        return None
    from numba.core import config
    where = cache_dir(version)
    config.CACHE_DIR = str(where)
    return where


def active_dir() -> Path | None:
    """The folder numba caches the package's kernels in now, or None when caching is off."""
    if os.environ.get(ENV_VAR, "").lower() == "off":
        return None
    from numba.core import config
    return Path(config.CACHE_DIR) if config.CACHE_DIR else None
