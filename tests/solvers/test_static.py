"""The static solver (:mod:`yarn_env.solvers.static`) as ``yarn-env static`` reports its failures."""
from __future__ import annotations

import pytest

from yarn_env.tools.cli import main

from tests.helpers import ROOT, one_error_line


# ----------------------------------------------------------------------------
# a failed static solve names the missing support
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("ends, message", [
    (("free", "free"), "no support"),
    (("pinned", "free"), "clamped"),
])
def test_static_failures_name_the_missing_support(capsys, ends, message):
    cantilever = str(ROOT / "scenes" / "cantilever.toml")
    assert main(["static", cantilever, "--set", f'ends.start="{ends[0]}"',
                 "--set", f'ends.end="{ends[1]}"', "--set", "static.max_cuts=2"]) == 2
    assert message in one_error_line(capsys)
