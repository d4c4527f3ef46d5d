"""Optional dependencies, imported at the point of use.

The extras of ``pyproject.toml`` and what needs them:

| extra | packages | for |
|---|---|---|
| ``rl`` | torch, stable-baselines3, tensorboard | ``yarn-env train`` (``--tensorboard``), trained agents |
| ``viz`` | moviepy | Gymnasium's ``RecordVideo`` |
| ``ray`` | ray | ``--workers`` / ``--ray-address`` (:mod:`yarn_env.parallel`) |

GIFs (``--gif``) are written with Pillow and ``render_mode="human"`` draws in a
matplotlib window, both of the base install. :func:`require` imports a module or
raises :class:`~yarn_env.errors.MissingDependencyError` (an ``ImportError``) that
names the extra, e.g. ``--tensorboard needs tensorboard: pip install 'yarn_env[rl]'``.
"""
from __future__ import annotations

import importlib
from types import ModuleType

from .errors import MissingDependencyError

__all__ = ["require"]


def require(module: str, extra: str, feature: str, package: str | None = None) -> ModuleType:
    """Import ``module`` for ``feature``, or raise :class:`MissingDependencyError`.

    Parameters
    ----------
    module : str
        Module to import, e.g. ``"imageio.v3"``.
    extra : str
        The extra of yarn_env that installs it, e.g. ``"viz"``.
    feature : str
        What needs it, as the user asked for it (``"--gif"``).
    package : str, optional
        The distribution's name where it differs from the top-level module
        (``"stable-baselines3"``).
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        name = package or module.split(".")[0]
        raise MissingDependencyError(f"{feature} needs {name}, which is not installed: "
                                     f"pip install 'yarn_env[{extra}]'") from exc
