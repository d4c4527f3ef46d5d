"""Every flag of ``yarn-env`` (each sub-command) and of ``python -m agents.evaluate`` /
``agents.train`` has help text."""
from __future__ import annotations

import argparse

import pytest

from yarn_env.tools.cli import build_parser


class _Parsed(Exception):
    """Carries the parser that a ``main`` built out of its ``parse_args`` call."""


def parser_of(main, monkeypatch) -> argparse.ArgumentParser:
    """The parser ``main`` builds (captured at its ``parse_args``; nothing runs)."""
    def capture(self, *args, **kwargs):
        raise _Parsed(self)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", capture)
    with pytest.raises(_Parsed) as exc:
        main([])
    return exc.value.args[0]


def undocumented(parser: argparse.ArgumentParser, prefix: str) -> list[str]:
    """``prog flag`` for every action of ``parser`` and its sub-commands without help."""
    missing = []
    for action in parser._actions:
        name = "/".join(action.option_strings) or action.dest
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for command, sub in action.choices.items():
                if not helps.get(command):
                    missing.append(f"{prefix} {command} (the sub-command)")
                missing += undocumented(sub, f"{prefix} {command}")
            continue
        if not action.help or action.help == argparse.SUPPRESS:
            missing.append(f"{prefix} {name}")
    return missing


def test_every_yarn_env_flag_has_help():
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert set(commands) == {"simulate", "static", "plot", "replay", "plan", "bench", "train", "evaluate",
                             "warmup"}
    assert undocumented(parser, "yarn-env") == []


@pytest.mark.parametrize("module", ["agents.evaluate", "agents.train"])
def test_every_agents_flag_has_help(monkeypatch, module):
    import importlib
    parser = parser_of(importlib.import_module(module).main, monkeypatch)
    assert len(parser._actions) >= 5
    assert undocumented(parser, f"python -m {module}") == []


def test_the_walk_finds_a_flag_without_help():
    ap = argparse.ArgumentParser(prog="x")
    ap.add_argument("--documented", help="yes")
    ap.add_argument("--bare")
    sub = ap.add_subparsers().add_parser("cmd")
    sub.add_argument("pos")
    assert undocumented(ap, "x") == ["x --bare", "x cmd (the sub-command)", "x cmd pos"]
