"""Shared by the tests of the command line's checks and messages: the repository's folder,
the paper scenes' files, a cheap run, and the one error line a user's mistake gives."""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DROP = str(ROOT / "scenes" / "paper_drop.toml")
PIECING = str(ROOT / "scenes" / "paper_piecing.toml")
#: a run of a few milliseconds: 2 elements, 5 ms
CHEAP = ["--set", "model.elements=2", "--set", "run.t_end=0.005", "--set", "run.report_times=[0.005]"]


def one_error_line(capsys, prefix="yarn-env: error: ") -> str:
    """The single error line on stderr (and nothing else, no traceback)."""
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(prefix), err
    return lines[0][len(prefix):]
