"""The documentation stays the code's: the scene-key reference is the generator's output
(``python docs/gen_scene_keys.py`` rewrites it), every figure in docs/ has a page that shows
it, and the README's links point at files that exist."""
from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


def _generator():
    spec = importlib.util.spec_from_file_location("gen_scene_keys", DOCS / "gen_scene_keys.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(spec.name, module)     # its dataclasses look their module up
    spec.loader.exec_module(sys.modules[spec.name])
    return sys.modules[spec.name]


def test_the_scene_key_reference_is_the_generators_output():
    gen = _generator()
    committed = gen.OUT.read_text()
    assert committed == gen.render(), (
        "docs/reference/scene_keys.md differs from the scene's dataclasses: "
        "run python docs/gen_scene_keys.py")


def test_the_reference_names_every_section_and_key_the_parsers_accept():
    from yarn_env.scene import SECTIONS, SolverSpec, YarnSpec
    from yarn_env.physics.effects import EFFECTS
    text = (DOCS / "reference" / "scene_keys.md").read_text()
    for section in SECTIONS:
        assert f"`{section}`" in text, section
    for key in EFFECTS:
        assert f"## `[effects.{key}]`" in text, key
    for key in YarnSpec.KEYS + SolverSpec.KEYS:
        assert f"| `{key}` |" in text, key


def _links(text: str) -> list[str]:
    return re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)


def test_every_figure_in_docs_is_shown_by_a_page():
    pages = {p: p.read_text() for p in DOCS.rglob("*.md")}
    shown = {(page.parent / link).resolve() for page, text in pages.items()
             for link in _links(text)}
    figures = [p for ext in ("png", "gif") for p in DOCS.rglob(f"*.{ext}")]
    assert figures
    missing = [str(f.relative_to(ROOT)) for f in figures if f.resolve() not in shown]
    assert not missing, f"figures no page shows: {missing}"


def test_the_readme_links_resolve_and_its_first_lines_are_the_two_commands():
    text = (ROOT / "README.md").read_text()
    for link in _links(text):
        if "://" not in link:
            assert (ROOT / link).exists(), link
    lines = text.splitlines()
    assert lines[2:6] == ["```bash", "pip install -e . && yarn-env simulate scenes/paper_drop.toml",
                          "pip install -e '.[test]' && python -m pytest -q", "```"]
    assert len(lines) <= 250


# ----------------------------------------------------------------------------
# the bundled scenes' comments
# ----------------------------------------------------------------------------

def test_scene_comments_cite_only_files_that_exist():
    import re
    for scene in (ROOT / "scenes").glob("*.toml"):
        for name in re.findall(r"\b([A-Za-z_/]+\.md)\b", scene.read_text()):
            assert (ROOT / name).exists(), f"{scene.name} cites {name}"
