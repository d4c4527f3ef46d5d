"""Figures of yarn shapes (yarn_env.tools.plots) on short, cheap versions of the paper scenes."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from yarn_env.tools.cli import main
from yarn_env.errors import YarnEnvError
from yarn_env.tools.plots import motion_kind, plot_scene, plot_viscosity_comparison
from yarn_env.scene import load_scene

from tests.helpers import CHEAP, one_error_line

SCENES = Path(__file__).resolve().parents[2] / "scenes"
DROP = SCENES / "paper_drop.toml"
PIECING = SCENES / "paper_piecing.toml"

CHEAP_DROP = ["model.elements=4", "run.t_end=0.05", "run.report_times=[0, 0.05]"]
CHEAP_PIECING = ["model.elements=4", "run.t_end=0.02", "run.report_times=[0, 0.02]"]
HOOK = ['hook.type="pigtail"', "hook.wire_diameter=0.0018", "hook.eye_diameter=0.01",
        "hook.gap=0.003", "hook.arm_length=0.04", "hook.position=[0.25, 0.0, 0.05]",
        "hook.normal=[1.0, 0.0, 0.0]", "hook.arm_direction=[0.0, 0.0, 1.0]"]

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def assert_png(path: Path, min_bytes: int = 10_000) -> None:
    data = Path(path).read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > min_bytes


def test_motion_kind_of_the_paper_scenes():
    assert motion_kind(load_scene(DROP)) == "xz"
    assert motion_kind(load_scene(PIECING)) == "3d"


def test_plot_scene_xz_writes_png(tmp_path):
    import matplotlib.pyplot as plt
    before = set(plt.get_fignums())
    out = tmp_path / "drop.png"
    path = plot_scene(DROP, CHEAP_DROP, out=out, progress=False)
    assert Path(path) == out
    assert_png(out)
    assert set(plt.get_fignums()) == before    # no pyplot figure left open


def test_plot_scene_default_out_in_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = plot_scene(DROP, CHEAP_DROP, progress=False)
    assert Path(path).resolve() == (tmp_path / "paper_drop_shapes.png").resolve()
    assert_png(tmp_path / "paper_drop_shapes.png")


def test_plot_scene_refuses_to_overwrite_without_force(tmp_path):
    out = tmp_path / "drop.png"
    out.write_bytes(b"keep me")
    with pytest.raises(YarnEnvError, match="exists"):
        plot_scene(DROP, CHEAP_DROP, out=out, progress=False)
    assert out.read_bytes() == b"keep me"
    plot_scene(DROP, CHEAP_DROP, out=out, force=True, progress=False)
    assert_png(out)


def test_plot_scene_missing_folder_and_bad_kind(tmp_path):
    with pytest.raises(YarnEnvError, match="does not exist"):
        plot_scene(DROP, CHEAP_DROP, out=tmp_path / "no" / "x.png", progress=False)
    with pytest.raises(YarnEnvError, match="kind"):
        plot_scene(DROP, CHEAP_DROP, out=tmp_path / "x.png", kind="side", progress=False)
    assert not (tmp_path / "x.png").exists()


def test_plot_scene_3d_for_case_2(tmp_path):
    out = tmp_path / "piecing.png"
    plot_scene(PIECING, CHEAP_PIECING, out=out, progress=False)
    assert_png(out, 30_000)


def test_plot_scene_draws_the_hook_in_both_kinds(tmp_path):
    for kind in ("xz", "3d"):
        out = tmp_path / f"hook_{kind}.png"
        plot_scene(DROP, CHEAP_DROP + HOOK, out=out, kind=kind, progress=False)
        assert_png(out)


def test_cli_plot(tmp_path, capsys):
    from yarn_env.tools.cli import main
    out = tmp_path / "cli.png"
    args = ["plot", str(DROP), "--out", str(out)]
    for s in CHEAP_DROP:
        args += ["--set", s]
    assert main(args) == 0
    assert str(out) in capsys.readouterr().out
    assert_png(out)
    size = out.stat().st_size
    assert main(args) == 2                     # exists, no --force
    assert "exists" in capsys.readouterr().err
    assert out.stat().st_size == size


def test_viscosity_comparison_returns_free_end_positions(tmp_path):
    out = tmp_path / "visc.png"
    ends = plot_viscosity_comparison(DROP, out, models=("none", "axial"), overrides=CHEAP_DROP,
                                     progress=False)
    assert set(ends) == {"none", "axial"}
    for p in ends.values():
        assert p.shape == (3,)
        # at 0.05 s the released end has fallen about g t^2 / 2 = 12 mm
        assert -0.02 < p[2] < -0.005
        assert 0.0 <= p[0] < 0.02
    assert_png(out)
    with pytest.raises(YarnEnvError, match="exists"):
        plot_viscosity_comparison(DROP, out, models=("none",), overrides=CHEAP_DROP, progress=False)
    with pytest.raises(YarnEnvError, match="viscosity models"):
        plot_viscosity_comparison(DROP, tmp_path / "v2.png", models=("sticky",), progress=False)


# ----------------------------------------------------------------------------
# plot --out: checked before the figure is drawn
# ----------------------------------------------------------------------------

def no_simulation(monkeypatch):
    """Make any simulation fail the test: the command must refuse before it."""
    from yarn_env import plots

    def boom(*args, **kwargs):
        raise AssertionError("the command simulated before checking its output")

    monkeypatch.setattr(plots, "run_shapes", boom)


def test_plot_out_without_suffix_checks_the_png_it_writes(capsys, tmp_path, monkeypatch):
    """``--out keep`` writes ``keep.png``: an existing ``keep.png`` is refused, by name."""
    no_simulation(monkeypatch)
    keep = tmp_path / "keep.png"
    keep.write_text("precious\n")
    assert main(["plot", str(DROP), "--out", str(tmp_path / "keep")] + CHEAP) == 2
    line = one_error_line(capsys)
    assert str(keep) in line and "--force" in line
    assert keep.read_text() == "precious\n"


def test_plot_out_without_suffix_reports_the_png(capsys, tmp_path):
    assert main(["plot", str(DROP), "--out", str(tmp_path / "fig")] + CHEAP) == 0
    assert f"figure written to {tmp_path / 'fig.png'}" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]


def test_plot_out_with_an_unknown_format_is_refused_first(capsys, tmp_path, monkeypatch):
    no_simulation(monkeypatch)
    assert main(["plot", str(DROP), "--out", str(tmp_path / "fig.xyz")] + CHEAP) == 2
    line = one_error_line(capsys)
    assert "fig.xyz" in line and "'xyz'" in line and "png" in line
    assert not any(tmp_path.iterdir())
