"""The command line: a user's mistake is one line on stderr and exit status 2,
never a traceback; ``--out`` never overwrites a file without ``--force``."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from yarn_env.tools.cli import main

ROOT = Path(__file__).resolve().parents[2]
DROP = str(ROOT / "scenes" / "paper_drop.toml")
PIECING = str(ROOT / "scenes" / "paper_piecing.toml")
#: a run of a few milliseconds: 2 elements, 5 ms
CHEAP = ["--set", "model.elements=2", "--set", "run.t_end=0.005", "--set", "run.report_times=[0.005]"]


def one_error_line(capsys) -> str:
    """The single ``yarn-env: error: ...`` line on stderr (and nothing else)."""
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("yarn-env: error: ")
    return lines[0][len("yarn-env: error: "):]


@pytest.mark.parametrize("override, message", [
    ("yarn.length=-0.32", "yarn.length = -0.32: expected a value in (0, 20] m"),
    ("model.elements=0", "model.elements = 0: expected an integer in [1, 512]"),
    ("effects.magnetism=true",
     "effects.magnetism = '<unknown key>': expected one of contact, drag, gravity, viscosity"),
    ("yarn.lenght=0.32", "(did you mean 'length'?)"),
    ("yarn.length=320",
     "yarn.length = 320.0: expected a value in (0, 20] m (the value looks like millimetres"),
    ("yarn.diameter=0.92",
     "yarn.diameter = 0.92: expected a value in (0, 0.02] m (the value looks like millimetres"),
    ("yarn.linear_density=614.2",
     "yarn.linear_density = 614.2: expected a value in (0, 0.1] kg/m (the value looks like tex"),
    ('yarn.E_L="1.03e8"', "yarn.E_L = '1.03e8': expected a number [Pa]"),
    ("model.elements=512", "yarn.diameter = 0.00092: expected a diameter smaller than the element length"),
    ("model.elements=abc", "--set model.elements = 'abc': expected a TOML value"),
    ("model.elements=[1,", "--set model.elements = '[1,': expected a TOML value"),
    ("materials.E=1e8", "materials = '<unknown key>': expected one of bodies, description, effects"),
    ("model.elements", "--set = 'model.elements': expected section.key=value"),
    ('ends.end="clamped"', "gripper.schedule = [[0.1, 0.0, 0.0]]: expected an end of kind 'gripper'"),
    ('solver.integrator="euler"', "solver.integrator = 'euler': expected one of 'generalized-alpha', 'rk45'"),
])
def test_bad_set_value(capsys, override, message):
    assert main(["simulate", DROP, "--set", override]) == 2
    assert message in one_error_line(capsys)


def test_bad_value_for_static(capsys):
    assert main(["static", DROP, "--set", "yarn.length=-1"]) == 2
    assert one_error_line(capsys).startswith("yarn.length = -1.0: expected")


def test_missing_scene_file(capsys, tmp_path):
    missing = tmp_path / "nope.toml"
    assert main(["simulate", str(missing)]) == 2
    assert one_error_line(capsys).startswith(f"scene = '{missing}': expected an existing TOML scene file "
                                             "or the name of a bundled scene (cantilever, paper_drop, ")


@pytest.mark.parametrize("content, allowed", [
    (b"[yarn]\nlength = 0.32 m\n", "expected a valid TOML file"),
    (b"\xff\xfe[yarn]\n", "expected a valid TOML file (UTF-8 text)"),
    (b"[yarn]\nlength = 0.32\ndiameter = 0.00092\nlinear_density = 614.2\nE_L = 1e8\n",
     "yarn.linear_density = 614.2"),
])
def test_bad_scene_file(capsys, tmp_path, content, allowed):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    assert main(["simulate", str(path)]) == 2
    assert allowed in one_error_line(capsys)


def test_simulation_error_is_one_line(capsys, monkeypatch):
    from yarn_env import simulate as sim
    from yarn_env.errors import BlowUpError

    def blow_up(*args, **kwargs):
        raise BlowUpError("node speed [m/s]", 2e4, 0.012, 12)

    monkeypatch.setattr(sim, "simulate", blow_up)
    assert main(["simulate", DROP]) == 2
    assert one_error_line(capsys) == ("numerical blow-up: node speed [m/s] reached 2.000e+04 "
                                      "(t = 0.012 s, step 12)")


def test_unknown_command_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["simulat", DROP])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "yarn-env: error: argument command: invalid choice: 'simulat'" in err
    assert "Traceback" not in err


# ----------------------------------------------------------------------------
# --out
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("given, existing", [("run.npz", "run.npz"), ("run", "run.npz")])
def test_out_refuses_to_overwrite_without_force(capsys, tmp_path, given, existing):
    """``np.savez`` adds ``.npz``: ``--out run`` must be refused when ``run.npz`` exists."""
    target = tmp_path / existing
    target.write_bytes(b"precious")
    assert main(["simulate", DROP, "--out", str(tmp_path / given)] + CHEAP) == 2
    line = one_error_line(capsys)
    assert str(target) in line and "pass --force to overwrite it" in line
    assert target.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == [existing]


def test_out_with_force_overwrites(capsys, tmp_path):
    target = tmp_path / "run.npz"
    target.write_bytes(b"old")
    assert main(["simulate", DROP, "--out", str(target), "--force", "--json"] + CHEAP) == 0
    result = json.loads(capsys.readouterr().out)
    with np.load(target) as data:
        # the bundled scene's cable element: 6 coordinates per node, 3 nodes
        assert data["q"].shape == (result["steps"] + 1, 6 * 3) and np.all(np.isfinite(data["q"]))
        assert data["positions"].shape == (result["steps"] + 1, 3, 3)
        assert data["t"][-1] == pytest.approx(0.005, abs=1e-12)


def test_out_adds_the_npz_suffix_it_checks(capsys, tmp_path):
    assert main(["simulate", DROP, "--out", str(tmp_path / "traj")] + CHEAP) == 0
    assert f"trajectory written to {tmp_path / 'traj.npz'}" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["traj.npz"]


@pytest.mark.parametrize("force", [[], ["--force"]])
def test_out_refuses_a_folder(capsys, tmp_path, force):
    folder = tmp_path / "out.npz"
    folder.mkdir()
    assert main(["simulate", DROP, "--out", str(folder)] + force + CHEAP) == 2
    assert "is a folder" in one_error_line(capsys)
    assert folder.is_dir() and not any(folder.iterdir())


def test_out_in_a_missing_folder(capsys, tmp_path):
    assert main(["simulate", DROP, "--out", str(tmp_path / "no" / "run.npz")] + CHEAP) == 2
    assert "does not exist" in one_error_line(capsys)


# ----------------------------------------------------------------------------
# a real process
# ----------------------------------------------------------------------------

def test_python_m_yarn_env_exits_2_without_traceback(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "yarn_env", "simulate", DROP,
                           "--set", "yarn.diameter=0.92"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.splitlines() == [
        "yarn-env: error: yarn.diameter = 0.92: expected a value in (0, 0.02] m "
        "(the value looks like millimetres: lengths are in metres)"]
    assert proc.stdout == ""


# ----------------------------------------------------------------------------
# simulate --out, long file names, the flag named in a message
# ----------------------------------------------------------------------------

def test_simulate_out_refuses_a_folder_without_suffix(capsys, tmp_path):
    folder = tmp_path / "results"
    folder.mkdir()
    assert main(["simulate", DROP, "--out", str(folder)] + CHEAP) == 2
    assert "is a folder" in one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_simulate_out_refuses_a_device(capsys):
    before = os.path.exists("/dev/null.npz")
    assert main(["simulate", DROP, "--out", "/dev/null"] + CHEAP) == 2
    assert "/dev/null: is not a regular file" in one_error_line(capsys)
    assert os.path.exists("/dev/null.npz") == before


def test_simulate_out_refuses_a_fifo(capsys, tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert main(["simulate", DROP, "--out", str(fifo), "--force"] + CHEAP) == 2
    assert "is not a regular file" in one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


def test_simulate_out_refuses_a_recording_that_would_not_fit(capsys, tmp_path):
    """``run.t_end = 1e4`` s with ``--out``: about 3 GiB of states, refused before it runs,
    naming the size; nothing written."""
    out = tmp_path / "long.npz"
    assert main(["simulate", DROP, "--out", str(out), "--set", "run.t_end=1e4",
                 "--set", "run.report_times=[1e4]"]) == 2
    line = one_error_line(capsys)
    assert "GiB: expected at most 2 GiB" in line and "run.t_end = 10000 s" in line
    assert not out.exists()


@pytest.mark.parametrize("argv", [
    ["simulate", "{long}.toml"],
    ["static", "{long}.toml"],
    ["simulate", DROP, "--out", "{long}.npz"] + CHEAP,
    ["replay", PIECING, "--agent", "table3", "--gif", "{long}.gif"],
    ["plot", DROP, "--out", "{long}.png"],
    ["bench", "speed", "--quick", "--out", "{long}"],
])
def test_a_file_name_too_long_is_one_clean_line(capsys, tmp_path, argv):
    """A 300-character file name (the scene, --out, --gif, bench --out): one line naming
    the length and the limit, exit 2, no traceback."""
    long = str(tmp_path / ("a" * 300))
    assert main([a.format(long=long) for a in argv]) == 2
    assert "the file name is too long (30" in one_error_line(capsys)


def test_messages_name_the_flag_the_user_gave(capsys, tmp_path):
    """``plan --start trained`` on another observation layout (every node of 16 elements;
    the default 9 points serve every mesh) says ``--start``, an existing ``--gif`` says
    ``--gif``, and a failed static solve has no time and step."""
    from yarn_env.policies.policy import shipped_dir
    if (shipped_dir() / "policy.npz").is_file():
        assert main(["plan", "piecing_random", "--start", "trained", "--set", "model.elements=16",
                     "--set", "env.observation_points=0",
                     "--iterations", "0", "--check-draws", "0"]) == 2
        assert one_error_line(capsys).startswith("--start trained: the policy observes")
    gif = tmp_path / "there.gif"
    gif.write_bytes(b"GIF89a")
    assert main(["replay", PIECING, "--agent", "table3", "--gif", str(gif)]) == 2
    assert one_error_line(capsys).startswith(f"--gif {gif}: the file exists")
    assert gif.read_bytes() == b"GIF89a"
    assert main(["static", str(ROOT / "scenes" / "cantilever.toml"), "--set",
                 "static.max_iter=1"]) == 2
    line = one_error_line(capsys)
    assert "static Newton failed" in line and "t = 0 s" not in line and "load steps" in line
