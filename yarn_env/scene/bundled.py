"""The scenes that ship with yarn_env, and scene arguments given by name or by path.

In the repository the scenes live in ``scenes/``; a built wheel carries the
same files as package data in ``yarn_env/scenes/`` (``pyproject.toml`` maps
the one folder onto the other). :func:`scenes_dir` finds whichever this copy
of yarn_env has, so ``load_scene("paper_drop")`` works from an installed
wheel, an editable install and a source checkout alike::

    from yarn_env.scene.bundled import bundled_scenes, resolve_scene
    bundled_scenes()              # ('cantilever', 'paper_drop', ...)
    resolve_scene("paper_drop")   # .../scenes/paper_drop.toml
"""
from __future__ import annotations

import difflib
from importlib import resources
from pathlib import Path

from ..errors import SceneError

__all__ = ["SCENE_SUFFIX", "bundled_scene", "bundled_scenes", "resolve_scene", "scenes_dir"]

#: file suffix of a scene
SCENE_SUFFIX = ".toml"


def scenes_dir() -> Path:
    """The folder of the bundled scenes.

    ``yarn_env/scenes`` inside the installed package (a wheel), found with
    :mod:`importlib.resources`; otherwise the repository's ``scenes/`` beside
    the package (a source checkout or an editable install). When neither
    exists (a broken install) the package's folder is returned, so that an
    error names the place where the scenes were looked for.
    """
    packaged = Path(str(resources.files("yarn_env").joinpath("scenes")))
    if packaged.is_dir():
        return packaged
    source = Path(__file__).resolve().parents[2] / "scenes"
    return source if source.is_dir() else packaged


def bundled_scenes() -> tuple[str, ...]:
    """Names (file stems, sorted) of the bundled scenes, e.g. ``"paper_drop"``."""
    folder = scenes_dir()
    if not folder.is_dir():
        return ()
    return tuple(sorted(p.stem for p in folder.glob("*" + SCENE_SUFFIX) if p.is_file()))


def _allowed(names) -> str:
    listed = ", ".join(names) if names else f"none: {scenes_dir()} holds no scene"
    return f"an existing TOML scene file or the name of a bundled scene ({listed})"


def bundled_scene(name: str) -> Path:
    """The file of the bundled scene ``name`` (``"paper_drop"`` or ``"paper_drop.toml"``).

    Raises
    ------
    SceneError
        ``name`` is no bundled scene (the message lists them).
    """
    names = bundled_scenes()
    stem = name[: -len(SCENE_SUFFIX)] if name.endswith(SCENE_SUFFIX) else name
    if stem in names:
        return scenes_dir() / (stem + SCENE_SUFFIX)
    close = difflib.get_close_matches(stem, names, n=1)
    raise SceneError("scene", name, _allowed(names), f"did you mean {close[0]!r}?" if close else "")


def resolve_scene(scene: str | Path) -> Path:
    """The scene file a scene argument means: a path that is an existing file wins
    (a folder is refused); otherwise a bare name (no folder part) is a bundled
    scene (:func:`bundled_scene`).

    Raises
    ------
    SceneError
        Neither an existing file nor a bundled name; the message lists the
        bundled names (and points to the bundled scene of the same name when a
        path to a missing file has one, e.g. ``scenes/paper_drop.toml`` run
        outside the repository).
    """
    path = Path(scene)
    if path.is_file():
        return path
    text = str(scene)
    names = bundled_scenes()
    if path.is_dir():
        raise SceneError("scene", text, _allowed(names), "that is a folder")
    if path.name == text:
        return bundled_scene(text)
    hint = f"no such file; the bundled scene of that name is {path.stem!r}" if path.stem in names else ""
    raise SceneError("scene", text, _allowed(names), hint)
