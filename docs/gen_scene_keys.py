"""Write the scene-key reference, ``docs/reference/scene_keys.md``, from the code.

Every section, key, accepted value, default and description on that page is read from
the scene's dataclasses and their parsers, not written by hand:

- the keys of a section: the parser's own list (the "expected one of ..." of an unknown
  key), in the order of the spec dataclass's fields;
- what a key accepts: the parser's message for a value of the wrong type and for values
  out of range (``1e300``, ``-1e300``), as a user meets it;
- the default: the spec that the parser builds from a table without the key ("required"
  where the parser asks for it);
- the description: the key's entry in the spec's docstring (``name : type`` of an
  Attributes or Parameters list, or a ``- ``name``: ...`` item), and the docstring's
  prose above each table.

Run from the repository root::

    python docs/gen_scene_keys.py            # rewrite docs/reference/scene_keys.md
    python docs/gen_scene_keys.py --check    # exit 1 if the page is not the code's

``tests/cli/test_docs_reference.py`` runs the check.
"""
from __future__ import annotations

import argparse
import inspect
import math
import re
import sys
import tempfile
import tomllib
from dataclasses import dataclass, fields, is_dataclass
from pathlib import Path
from typing import Any, Callable

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "reference" / "scene_keys.md"
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from yarn_env import scene as scene_mod  # noqa: E402
from yarn_env.bodies import hook_spec as hook_mod  # noqa: E402
from yarn_env.bodies import spec as bodies_mod  # noqa: E402
from yarn_env.scene.bundled import bundled_scenes, resolve_scene  # noqa: E402
from yarn_env.errors import SceneError  # noqa: E402
from yarn_env.scene.task_spec import WindingSpec  # noqa: E402
from yarn_env.physics.effects import EFFECTS  # noqa: E402
from yarn_env.piecing import randomize as random_mod  # noqa: E402

PROBE_KEY = "zz_no_such_key"
PROBE_TYPE = "?"
PROBE_FILE = "probe.obj"


class Probe(Exception):
    """A parser's complaint: the key it names, the value, and what it accepts."""

    def __init__(self, key: str, value: Any, allowed: str):
        super().__init__(f"{key} = {value!r}: {allowed}")
        self.key, self.value, self.allowed = key, value, allowed


@dataclass
class Section:
    """One scene table: its title, the spec class whose docstring describes it, and a
    ``parse(table) -> spec`` that raises :class:`Probe` for a bad entry."""

    title: str
    cls: type
    parse: Callable[[dict], Any]
    attr: dict | None = None          # scene key -> spec attribute where they differ
    skip: tuple = ()                  # keys documented elsewhere (a sub-table)
    required: tuple = ()              # keys that ``parse`` puts in every table it is given
    defaults: dict | None = None      # key -> default the parser takes from outside the table
    note: str = ""                    # a generated line below the table


# ----------------------------------------------------------------------------
# parsers, as probes
# ----------------------------------------------------------------------------

def _scene_error(prefix: str, exc: SceneError) -> Probe:
    field_ = exc.field
    key = field_[len(prefix) + 1:] if field_.startswith(prefix + ".") else field_
    return Probe(key, exc.value, exc.allowed)


def _via_scene_error(prefix: str, parse: Callable) -> Callable:
    def run(table):
        try:
            return parse(table)
        except SceneError as exc:
            raise _scene_error(prefix, exc) from None
    return run


def _hook_parse(kind: str, base_dir: Path) -> Callable:
    def run(table):
        try:
            return hook_mod.HookSpec.from_dict({"type": kind, **table}, base_dir=base_dir)
        except hook_mod.HookSpecError as exc:
            message = str(exc).split(": ", 1)[-1]
            allowed = re.findall(r"allowed keys: \[([^\]]*)\]", message)
            if allowed:
                return_keys = ", ".join(k.strip().strip("'") for k in allowed[0].split(","))
                raise Probe(exc.field, "<unknown key>", "one of " + return_keys) from None
            if message.startswith("missing"):
                raise Probe(exc.field, "<missing>", message) from None
            text = message.rsplit("expected ", 1)[-1] if "expected " in message else message
            raise Probe(exc.field, None, text) from None
    return run


def _spec_class(cls: type, name: str) -> type:
    """The spec class of dataclass ``cls``'s field ``name`` (its default factory)."""
    return next(f for f in fields(cls) if f.name == name).default_factory


def _task_parse(table):
    """``[task]`` in a scene without ``effects.contact``."""
    try:
        return _spec_class(scene_mod.Scene, "task").from_table(table, contact=False)
    except SceneError as exc:
        raise _scene_error("task", exc) from None


def _phase_parse(table):
    spec = scene_mod.GripperSpec.parse({"schedule": [table]})
    return spec.schedule[0]


def _body_parse(shape: str, base_dir: Path) -> Callable:
    def run(table):
        try:
            return bodies_mod.BodySpec.parse({"name": "b", "shape": shape, **table}, 0, base_dir)
        except SceneError as exc:
            raise _scene_error("bodies.b", exc) from None
    return run


# ----------------------------------------------------------------------------
# what the parsers say
# ----------------------------------------------------------------------------

def _samples() -> dict[str, dict]:
    """Every bundled scene's tables merged by section: sample values for required keys."""
    out: dict[str, dict] = {}
    for name in bundled_scenes():
        with resolve_scene(name).open("rb") as fh:
            data = tomllib.load(fh)
        for section, table in data.items():
            if isinstance(table, dict):
                out.setdefault(section, {})
                for key, value in table.items():
                    out[section].setdefault(key, value)
                    if isinstance(value, dict):
                        out.setdefault(f"{section}.{key}", {})
                        for k, v in value.items():
                            out[f"{section}.{key}"].setdefault(k, v)
    return out


GENERIC = (1.0, [1.0, 1.0, 1.0], True, PROBE_FILE)


def _minimal(parse: Callable, samples: dict) -> tuple[dict, Any]:
    """The smallest table the parser accepts (its required keys, from the bundled scenes'
    values or generic ones) and the spec it builds."""
    table: dict = {}
    for _ in range(64):
        try:
            return table, parse(table)
        except Probe as exc:
            if exc.value != "<missing>" or exc.key in table:
                raise RuntimeError(f"no minimal table: {exc}") from None
            key = exc.key
            candidates = ([samples[key]] if key in samples else []) + list(GENERIC)
            for value in candidates:
                table[key] = value
                try:
                    parse(table)
                    break
                except Probe as again:
                    if again.key != key:
                        break
            else:
                raise RuntimeError(f"no value accepted for {key}") from None
    raise RuntimeError("no minimal table")


def _keys(parse: Callable, table: dict) -> list[str]:
    try:
        parse({**table, PROBE_KEY: 0})
    except Probe as exc:
        if exc.key == PROBE_KEY and exc.allowed.startswith("one of "):
            return [k.strip() for k in exc.allowed[len("one of "):].split(",")]
    raise RuntimeError("the parser names no keys")


def _complaint(parse: Callable, table: dict, key: str, value) -> str | None:
    try:
        parse({**table, key: value})
    except Probe as exc:
        if exc.key == key or exc.key.startswith(key + "["):
            return exc.allowed
    return None


def _accepts(parse: Callable, table: dict, key: str) -> str:
    """What the parser accepts for ``key``, in its own words."""
    kind = _complaint(parse, table, key, PROBE_TYPE)
    if kind is None:
        return ""
    texts = [kind]
    if "list" in kind:
        text = _complaint(parse, table, key, [1e6, 1e6, 1e6])
        if text and text != kind:
            texts.append(text)
    elif "number" in kind and "integer" not in kind:
        for value in (1e300, -1e300):
            text = _complaint(parse, table, key, value)
            if text and text != kind:
                texts.append(text.removeprefix("a finite number, "))
    out = []
    for text in texts:
        if text not in out:
            out.append(text)
    return "; ".join(out)


def _fmt(value) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple):
        if not value:
            return "[]"
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, Path):
        return value.name
    if is_dataclass(value):
        return "table"
    return str(value)


def _default(parse, table, spec, key, attr) -> str:
    if key in table:
        return "required"
    value = getattr(spec, attr.get(key, key), None) if spec is not None else None
    # a default that follows a required value (``E_T`` is ``E_L``'s)
    for other, given in table.items():
        if isinstance(given, float) and isinstance(value, float) and value == given:
            try:
                moved = parse({**table, other: given * 1.01})
                if getattr(moved, attr.get(key, key), None) == given * 1.01:
                    return f"`{other}`"
            except Probe:
                pass
    return _fmt(value)


# ----------------------------------------------------------------------------
# docstrings
# ----------------------------------------------------------------------------

_ROLE = re.compile(r":(?:class|func|meth|mod|data|attr|exc|obj):`~?([^`]+)`")


def _rst(text: str) -> str:
    """Docstring markup as Markdown: roles to code spans of the last name, ``x`` to `x`."""
    text = _ROLE.sub(lambda m: "`" + m.group(1).rsplit(".", 1)[-1] + "`", text)
    text = text.replace("``", "`")
    out, block = [], None
    for line in text.splitlines():
        if block is not None:
            if not line.strip() or line.startswith("    "):
                block.append(line[4:])
                continue
            out += _fence(block)
            block = None
        if line.rstrip().endswith("::"):
            out.append(line.rstrip()[:-1])
            block = []
            continue
        out.append(line)
    if block is not None:
        out += _fence(block)
    return "\n".join(out).strip()


def _fence(block: list[str]) -> list[str]:
    text = "\n".join(block).strip("\n")
    return ["", "```toml", *text.splitlines(), "```", ""]


_HEADING = re.compile(r"^(Attributes|Parameters|Raises|Returns|Example)\s*$")


def _split_doc(doc: str) -> tuple[str, list[str]]:
    """The docstring's prose (before a numpy section) and its numpy entry lines."""
    lines = inspect.cleandoc(doc or "").splitlines()
    prose, entries, in_list = [], [], False
    i = 0
    while i < len(lines):
        line = lines[i]
        if _HEADING.match(line.strip()) and i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}:
            in_list = line.strip() in ("Attributes", "Parameters")
            i += 2
            if not in_list:
                break
            continue
        (entries if in_list else prose).append(line)
        i += 1
    return "\n".join(prose).strip(), entries


_ENTRY = re.compile(r"(?:^|[;,] )((?:\w+, )*\w+) : ")


def _entries(lines: list[str]) -> dict[str, str]:
    """``name, name : type [unit]`` entries (several may share a line) with their indented
    descriptions."""
    out: dict[str, str] = {}
    current: list[str] = []
    for line in lines:
        if line and not line.startswith(" ") and " : " in line:
            current = []
            heads = list(_ENTRY.finditer(line))
            for i, m in enumerate(heads):
                end = heads[i + 1].start() if i + 1 < len(heads) else len(line)
                kind = line[m.end():end].strip()
                for name in m.group(1).split(","):
                    name = name.strip()
                    out[name] = kind
                    current.append(name)
        elif line.startswith(" ") and current:
            for name in current:
                out[name] = (out[name] + " " + line.strip()).strip()
    return out


def _items(doc: str) -> dict[str, str]:
    """``- ``name`` ...: description`` items of a docstring, one per key."""
    out: dict[str, str] = {}
    text = inspect.cleandoc(doc or "")
    for m in re.finditer(r"^- ``(\w+)``(.*?)(?=^- ``|^\S|\Z)", text, re.S | re.M):
        out[m.group(1)] = " ".join((m.group(1) + m.group(2)).split())[len(m.group(1)):].lstrip(" :")
    return out


def _described(cls: type) -> tuple[str, dict[str, str]]:
    prose, lines = _split_doc(cls.__doc__ or "")
    entries = _entries(lines)
    module = sys.modules.get(cls.__module__)
    for key, text in {**_items(module.__doc__ if module else ""), **_items(cls.__doc__)}.items():
        entries.setdefault(key, text)
    return prose, entries


# ----------------------------------------------------------------------------
# the page
# ----------------------------------------------------------------------------

def _cell(text: str) -> str:
    return " ".join(_rst(text).split()).replace("|", "\\|")


def _table(section: Section, samples: dict, prefix: str) -> list[str]:
    table, spec = _minimal(section.parse, samples.get(prefix, {}))
    keys = _keys(section.parse, table)
    attr = section.attr or {}
    if is_dataclass(section.cls):
        order = [f.name for f in fields(section.cls)]
        back = {v: k for k, v in attr.items()}
        order = [back.get(name, name) for name in order]
        keys = sorted(keys, key=lambda k: (order.index(k) if k in order else len(order), keys.index(k)))
    prose, entries = _described(section.cls)
    lines = [f"## `{section.title}`", ""]
    if prose:
        lines += [_rst(prose), ""]
    types = {f.name: str(f.type) for f in fields(section.cls)} if is_dataclass(section.cls) else {}
    lines += ["| key | type | accepts | default | description |", "|---|---|---|---|---|"]
    for key in keys:
        if key in section.skip:
            accepts, default = "a table", "see below"
        else:
            accepts = _accepts(section.parse, table, key)
            default = _default(section.parse, table, spec, key, attr)
        if key in section.required:
            default = "required"
        if key in (section.defaults or {}):
            default = _fmt(section.defaults[key])
        described = entries.get(attr.get(key, key), entries.get(key, ""))
        kind = types.get(attr.get(key, key), "")
        lines.append(f"| `{key}` | {_cell(kind) or '-'} | {_cell(accepts) or '-'} | "
                     f"{_cell(default)} | {_cell(described)} |")
    if section.note:
        lines += ["", section.note]
    return lines + [""]


def sections(base_dir: Path) -> list[tuple[str, Section]]:
    """(samples' section, :class:`Section`) for every table a scene may have, in the order
    of :data:`yarn_env.scene.SECTIONS`."""
    s = scene_mod
    out = [("yarn", Section("[yarn]", s.YarnSpec, _via_scene_error("yarn", s.YarnSpec.parse))),
           ("model", Section("[model]", s.ModelSpec, _via_scene_error("model", s.ModelSpec.parse)))]
    for key, effect in EFFECTS.items():
        out.append((f"effects.{key}", Section(
            f"[effects.{key}]", effect.spec,
            _via_scene_error(f"effects.{key}", effect.spec.parse))))
    out += [
        ("ends", Section("[ends]", s.EndsSpec, _via_scene_error("ends", s.EndsSpec.parse))),
        ("gripper", Section("[gripper]", s.GripperSpec,
                            _via_scene_error("gripper", s.GripperSpec.parse),
                            skip=("schedule",))),
        ("gripper.schedule", Section("[gripper] schedule = [{...}, ...]", s.Phase,
                                     _via_scene_error("gripper.schedule[0]", _phase_parse))),
        ("solver", Section("[solver]", s.SolverSpec, _via_scene_error("solver", s.SolverSpec.parse),
                           note="`preset`: one of " + ", ".join(
                               f'`"{p}"`' for p in _presets()) + " (" + _preset_text() + ").")),
        ("run", Section("[run]", s.RunSpec, _via_scene_error("run", s.RunSpec.parse))),
        ("static", Section("[static]", s.StaticSpec, _via_scene_error("static", s.StaticSpec.parse))),
        ("initial", Section("[initial]", s.InitialSpec,
                            _via_scene_error("initial", s.InitialSpec.parse))),
    ]
    for shape in bodies_mod.SHAPES:
        out.append(("bodies", Section(f'[[bodies]] shape = "{shape}"', bodies_mod.BodySpec,
                                      _body_parse(shape, base_dir), required=("name", "shape"))))
    # the hook's type when the table names none: the one whose spec an empty table builds
    untyped = "mesh" if hook_mod.HookSpec.from_dict({}).is_mesh else "pigtail"
    for kind in hook_mod._TYPES:
        out.append(("hook", Section(f'[hook] type = "{kind}"', hook_mod.HookSpec,
                                    _hook_parse(kind, base_dir),
                                    attr={"eye": "mesh_eye", "arm": "mesh_arm"},
                                    defaults={"type": untyped})))
    env = _spec_class(scene_mod.Scene, "env")
    reward = _spec_class(env, "reward")
    out += [
        ("env", Section("[env]", env, _via_scene_error("env", env.from_table), skip=("reward",))),
        ("env.reward", Section("[env.reward]", reward,
                               _via_scene_error("env.reward", reward.from_table))),
        ("task", Section("[task]", _spec_class(scene_mod.Scene, "task"), _task_parse)),
        ("winding", Section("[winding]", WindingSpec, _via_scene_error("winding",
                                                                    WindingSpec.from_table))),
    ]
    return out


def _presets():
    from yarn_env.scene.presets import PRESETS
    return PRESETS


def _preset_text() -> str:
    parts = []
    for name, values in _presets().items():
        sets = ", ".join(f"`{sec}.{k} = {_fmt(v)}`" for sec, table in values.items()
                         for k, v in table.items())
        parts.append(f"`{name}`: {sets}")
    return "; ".join(parts)


def render() -> str:
    """The page's Markdown."""
    samples = _samples()
    lines = [
        "# Scene keys",
        "",
        "<!-- generated by docs/gen_scene_keys.py from the scene's dataclasses and parsers; "
        "do not edit: run `python docs/gen_scene_keys.py` -->",
        "",
        "Every key a scene file accepts, with what its parser accepts (its message for a "
        "wrong value), its default and its description. Units are SI (m, kg, s, Pa). "
        "A wrong key or value is a `SceneError` naming `section.key` "
        "(the command line: one line, exit status 2). "
        "Any value can be overridden on the command line with `--set section.key=value` "
        "(the value in TOML syntax).",
        "",
        "Top-level tables, in the parser's order: " + ", ".join(
            f"`{s}`" for s in scene_mod.SECTIONS) + ". `name` and `description` are strings.",
        "",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        (base / PROBE_FILE).write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
        documented = {"name", "description", "random"}
        for prefix, section in sections(base):
            lines += _table(section, samples, prefix)
            documented.add(prefix.split(".")[0])
    missing = set(scene_mod.SECTIONS) - documented
    if missing:
        raise RuntimeError(f"sections without a reference: {sorted(missing)}")
    prose = _rst(inspect.cleandoc(random_mod.__doc__ or "").split("\n", 1)[1].strip())
    lines += ["## `[random]`", "", prose, "",
              "Allowed sections: " + ", ".join(f"`{s}`" for s in random_mod.ALLOWED_SECTIONS) + ".",
              ""]
    return "\n".join(lines).rstrip() + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="exit 1 if the page differs")
    args = p.parse_args(argv)
    text = render()
    if args.check:
        if not OUT.is_file() or OUT.read_text() != text:
            print(f"{OUT.relative_to(ROOT)} is not the code's: run python docs/gen_scene_keys.py",
                  file=sys.stderr)
            return 1
        return 0
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
