"""Rendering of the piecing environment: frames, framing, legend, contact mark, human mode, GIFs."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents import get_agent
from yarn_env.policies.schedules import ScheduleAgent
from yarn_env.tools.cli import main
from yarn_env.piecing import render
from yarn_env.piecing.env import YarnPiecingEnv
from yarn_env.piecing.hook import HookSpec, build_hook
from yarn_env.piecing.render import Renderer, gif_timing, speed_label, write_gif
from yarn_env.piecing.task import point_polyline_distance

SCENES = Path(__file__).resolve().parents[2] / "scenes"
PIECING = SCENES / "paper_piecing.toml"
MAGENTA = np.array([255, 0, 255])  # the contact mark's face colour


#: Table 3 with phase 1 cut to 0.06 s: phase 2 sweeps the yarn into the hook's support arm
#: (at t = 0.174 s); Table 3 hooks, table3_late misses the eye
STRIKING = (((0.0, 1.5, 1.5), 0.06), ((0.0, -4.0, 1.0), 0.05), ((0.0, -2.0, -0.4), 0.05))


def _episode(agent_name: str):
    """The bundled Case 2 scene played by a schedule (a name, or ``"striking"``:
    :data:`STRIKING`), a frame after reset and each step; with the yarn's node and
    centre-line positions and the limits at each frame."""
    env = YarnPiecingEnv(render_mode="rgb_array")
    agent = (ScheduleAgent(STRIKING, env.control_dt, env.v_max) if agent_name == "striking"
             else get_agent(agent_name, env.control_dt, env.v_max))
    obs, _ = env.reset(seed=0)
    agent.reset()
    rows = []
    done = False
    while True:
        frame = env.render()
        nodes = env.model.positions(env.state.q)
        rows.append({"frame": frame, "nodes": nodes, "line": env.yarn_points,
                     "limits": env.renderer.limits.copy(), "contact": env.task.contact})
        if done:
            break
        obs, _, term, trunc, _ = env.step(agent.predict(obs)[0])
        done = term or trunc
    return env, rows


@pytest.fixture(scope="module")
def table3():
    env, rows = _episode("table3")
    yield env, rows
    env.close()


@pytest.fixture(scope="module")
def late():
    env, rows = _episode("striking")
    yield env, rows
    env.close()


def test_frames_have_the_documented_shape(table3):
    env, rows = table3
    assert len(rows) == 19  # reset and 18 control steps of Table 3
    for r in rows:
        assert r["frame"].shape == (480, 960, 3) and r["frame"].dtype == np.uint8
    assert not np.array_equal(rows[0]["frame"], rows[-1]["frame"])


def test_framing_holds_the_hook_and_the_yarn(table3, late):
    for env, rows in (table3, late):
        eye = np.asarray(env.hook.eye.centre)
        hook_pts = np.vstack([np.asarray(m.vertices) for m in env.hook.parts.values()])
        seen = hook_pts
        for r in rows:
            lo, hi = r["limits"][:, 0], r["limits"][:, 1]
            for pts in (eye[None], hook_pts, r["nodes"], r["line"]):
                assert np.all(pts >= lo) and np.all(pts <= hi)
            # framed on them, not a fixed cube: the box is at most the bounding box of all
            # that was drawn so far widened on each side by the margin m = 0.08 of the
            # extent of that box with its margins, (1 + 2 m) of its own
            seen = np.vstack([seen, r["line"]])
            extent = float((seen.max(axis=0) - seen.min(axis=0)).max())
            m = render._MARGIN
            assert float((hi - lo).max()) <= (1 + 2 * m * (1 + 2 * m)) * extent + 1e-12
        ax = env.renderer.ax3d  # the axes show these limits
        np.testing.assert_allclose([ax.get_xlim(), ax.get_ylim(), ax.get_zlim()],
                                   rows[-1]["limits"])


def test_equal_scale_so_the_wire_has_its_true_thickness(table3):
    """The 3D box's aspect is its data extent: one metre is as long on every axis."""
    env, rows = table3
    ax = env.renderer.ax3d
    ext = np.diff(rows[-1]["limits"], axis=1)[:, 0]
    np.testing.assert_allclose(ax.get_box_aspect() / ax.get_box_aspect().max(), ext / ext.max(),
                               rtol=1e-9)


def test_legend_and_title_are_inside_the_frame(table3):
    env, _ = table3
    r = env.renderer
    labels = [t.get_text() for t in r.ax3d.get_legend().get_texts()]
    assert labels[:1] == ["yarn (0.66 mm)"]
    assert {"gripper", "gripper path", "hook: eye", "hook: arm"} <= set(labels)
    assert "contact point" not in labels  # Table 3 never touches the hook
    canvas = r.canvas.get_renderer()
    for artist in (r._title, r.ax3d.get_legend()):
        box = artist.get_window_extent(canvas)
        assert box.x0 >= 0 and box.y0 >= 0 and box.x1 <= r.size[0] and box.y1 <= r.size[1]
    assert r._title.get_text().startswith("t = 0.180 s")


def test_contact_point_is_drawn_on_the_failing_episode(late):
    """The striking schedule hits the support arm: the mark sits at the task's contact point,
    on the arm's surface, and appears in the frames from the contact on only."""
    env, rows = late
    contact = rows[-1]["contact"]
    assert contact["part"] == "arm"
    point = np.asarray(contact["point"])
    wire_r = env.hook.wire_radius
    assert point_polyline_distance(point, env.hook.centrelines["arm"]) == pytest.approx(wire_r, rel=0.02)
    # the touching yarn is within a yarn radius (plus the yarn's motion in the last sub-step)
    assert point_polyline_distance(point, rows[-1]["line"]) < 0.5e-3
    xs, ys, zs = env.renderer._contact3d.get_data_3d()
    np.testing.assert_allclose(np.r_[xs, ys, zs], point)
    assert "contact point" in [t.get_text() for t in env.renderer.ax3d.get_legend().get_texts()]

    def magenta(frame):
        return int(np.all(frame == MAGENTA, axis=2).sum())
    assert all(magenta(r["frame"]) == 0 for r in rows if r["contact"] is None)
    assert magenta(rows[-1]["frame"]) > 20


def test_a_randomized_scene_redraws_its_hook_each_episode():
    env = YarnPiecingEnv(scene=SCENES / "piecing_random.toml", render_mode="rgb_array")
    env.reset(seed=1)
    env.render()
    n_artists = len(env.renderer.ax_eye.collections) + len(env.renderer.ax3d.collections)
    first = np.asarray(env.hook.eye.centre)
    env.reset(seed=2)
    env.render()
    r = env.renderer
    assert r.hook is env.hook and not np.allclose(env.hook.eye.centre, first)
    assert len(r.ax_eye.collections) + len(r.ax3d.collections) == n_artists  # the old one removed
    lo, hi = r.limits[:, 0], r.limits[:, 1]
    assert np.all(env.hook.eye.centre >= lo) and np.all(env.hook.eye.centre <= hi)
    assert r.yarn_diameter == env.scene.yarn.diameter
    env.close()


def test_a_mesh_hook_is_drawn_as_a_surface(tmp_path, table3):
    env, _ = table3
    s = env.hook.spec
    local = build_hook(HookSpec(wire_diameter=s.wire_diameter, eye_diameter=s.eye_diameter,
                                gap=s.gap, gap_angle_deg=s.gap_angle_deg, arm_length=s.arm_length))
    for name, mesh in local.parts.items():
        mesh.export(tmp_path / f"{name}.stl")
    table = {"type": "mesh", "eye": "eye.stl", "arm": "arm.stl", "eye_diameter": s.eye_diameter,
             "position": list(s.position), "normal": list(s.normal),
             "arm_direction": list(s.arm_direction)}
    hook = build_hook(HookSpec.from_dict(table, base_dir=tmp_path))
    r = Renderer(hook, env.scene)
    frame = r.draw(env.yarn_points, 0.0, env.task)
    assert frame.shape == (480, 960, 3)
    n_faces = sum(len(m.faces) for m in hook.parts.values())
    assert sum(len(c.get_paths()) for c in r.ax_eye.collections) == n_faces
    assert sum(len(c.get_paths()) for c in r.ax3d.collections) >= n_faces
    assert not any(line.get_marker() == "," for line in r.ax_eye.lines)  # no vertex dots
    # the eye's wire is drawn where it is: red pixels at the rim, 4.9 mm from the centre
    red = np.all(frame == (214, 39, 40), axis=2)  # tab:red
    assert red[:, 600:].sum() > 1000
    r.close()


def test_human_mode_without_a_display_warns_once_and_runs(monkeypatch, caplog):
    """Without a display matplotlib picks Agg; the env then logs one warning, draws
    nothing and plays the episode exactly as without rendering."""
    import matplotlib.pyplot as plt
    monkeypatch.setattr(plt, "get_backend", lambda: "agg")
    assert render.window_backend() is None
    human = YarnPiecingEnv(render_mode="human")
    plain = YarnPiecingEnv()
    with caplog.at_level("WARNING", logger="yarn_env.piecing.env"):
        obs_h, _ = human.reset(seed=0)
        obs_p, _ = plain.reset(seed=0)
        for _ in range(3):
            a = np.array([0.0, 0.3, 0.3], np.float32)
            assert human.render() is None
            obs_h = human.step(a)[0]
            obs_p = plain.step(a)[0]
    warned = [r.getMessage() for r in caplog.records if r.name == "yarn_env.piecing.env"]
    assert len(warned) == 1
    assert "no window can open" in warned[0] and "render_mode='rgb_array'" in warned[0]
    assert obs_h.tobytes() == obs_p.tobytes()
    assert human._renderer is None  # nothing was drawn
    human.close()
    plain.close()


def test_human_mode_shows_every_step_in_a_window():
    """Where a display exists (skipped without one): the window shows the frame of the
    last step, and render() returns None."""
    if render.window_backend() is None:
        pytest.skip("no display: matplotlib has no window backend here")
    env = YarnPiecingEnv(render_mode="human")
    env.reset(seed=0)
    for _ in range(2):
        env.step(np.array([0.0, 0.3, 0.3], np.float32))
    assert env.render() is None and env._window.is_open
    shown = np.asarray(env._window._image.get_array())
    expected = env.renderer.draw(env.model.centreline(env.state.q, 16), env.state.t, env.task,
                                 gripper=env.state.q[env.model.drive])
    assert shown.shape == (480, 960, 3) and np.array_equal(shown, expected)
    env.close()


@pytest.mark.parametrize("name, expected", [("TkAgg", "TkAgg"), ("QtAgg", "QtAgg"),
                                            ("pdf", None),
                                            ("module://matplotlib_inline.backend_inline", None)])
def test_window_backend_names(monkeypatch, name, expected):
    import matplotlib.pyplot as plt
    monkeypatch.setattr(plt, "get_backend", lambda: name)
    assert render.window_backend() == expected


@pytest.mark.parametrize("dt, slowdown, stride, delay, achieved", [
    (0.01, 1.0, 2, 20, 1.0),     # 100 frames/s: every second frame, 20 ms each
    (0.01, 10.0, 1, 100, 10.0),
    (0.01, 1.5, 2, 30, 1.5),
    (0.004, 1.0, 5, 20, 1.0),
    (0.007, 1.0, 3, 20, 20 / 21),  # 21 ms is not a whole number of 1/100 s
])
def test_gif_timing(dt, slowdown, stride, delay, achieved):
    got = gif_timing(dt, slowdown)
    assert got[:2] == (stride, delay)
    assert got[2] == pytest.approx(achieved, rel=1e-12)
    assert got[2] == pytest.approx(delay / (1000 * stride * dt), rel=1e-12)


def test_speed_label():
    assert speed_label(1.0) == "real time"
    assert speed_label(10.0) == "10x slower than real time"
    assert speed_label(0.5) == "2x faster than real time"


def test_write_gif_plays_at_the_asked_pace(tmp_path):
    """100 frames/s asked: every second frame is kept (20 ms each), the last is held 1 s."""
    from PIL import Image
    frames = [np.full((8, 8, 3), 10 * k, np.uint8) for k in range(11)]
    path = write_gif(frames, tmp_path / "a.gif", fps=100.0, hold_last=1.0)
    with Image.open(path) as im:
        durations = []
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(im.info["duration"])
    assert durations == [20] * 5 + [1020]  # frames 0, 2, ..., 10: 0.1 s of frames at 100/s
    with pytest.raises(ValueError, match="hold_last"):
        write_gif(frames, tmp_path / "b.gif", hold_last=-1)


def test_replay_gif_is_labelled_and_paced(tmp_path, capsys):
    path = tmp_path / "t3.gif"
    code = main(["replay", str(PIECING), "--agent", "table3", "--json", "--gif", str(path),
                 "--gif-slowdown", "10"])
    assert code == 0 and json.loads(capsys.readouterr().out)["success"]
    from PIL import Image
    with Image.open(path) as im:
        n = im.n_frames
        durations = []
        for k in range(n):
            im.seek(k)
            durations.append(im.info["duration"])
    # 0.18 s of Table 3 at 10x: 19 frames of 100 ms (reset and 18 steps), the last held 1 s
    assert n == 19 and durations == [100] * 18 + [1100]
    assert path.stat().st_size < 2_000_000


def test_replay_refuses_a_bad_slowdown(tmp_path, capsys):
    code = main(["replay", str(PIECING), "--agent", "table3", "--gif", str(tmp_path / "x.gif"),
                 "--gif-slowdown", "0"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--gif-slowdown = 0.0" in err
    assert not (tmp_path / "x.gif").exists()


def test_a_gif_slowdown_beyond_the_format_fails_before_the_episode(tmp_path, capsys, monkeypatch):
    """``--gif-slowdown 1e5``: a 10 ms step would show 1000 s, past the GIF's 655.35 s (a
    16-bit count of 1/100 s). A clean error naming the flag and the largest value, before
    the episode runs, and no file."""
    import yarn_env.tools.replay as rp
    with pytest.raises(ValueError, match=r"slowdown = 100000.0: expected at most 65535"):
        gif_timing(0.01, 1e5)
    assert gif_timing(0.01, 65535)[1] == 655350
    ran = []
    monkeypatch.setattr(rp, "_episode", lambda *a, **k: ran.append(1) or (_ for _ in ()).throw(
        AssertionError("the episode ran")))
    out = tmp_path / "slow.gif"
    rc = main(["replay", "paper_piecing", "--agent", "table3", "--gif", str(out),
               "--gif-slowdown", "1e5"])
    assert rc != 0 and not ran and not out.exists()
    assert "--gif-slowdown" in capsys.readouterr().err


def test_contact_response_points_are_drawn_with_their_force():
    """With the contact response's patches the frame marks them and the eye view's text gives
    the normal force per body; without them nothing is marked."""
    from yarn_env.scene import load_scene
    scene = load_scene("piecing_contact")
    hook = build_hook(HookSpec.from_dict(scene.raw["hook"]))
    r = Renderer(hook, scene)
    pts = np.linspace(hook.eye.centre - [0.05, 0, 0], hook.eye.centre + [0.05, 0, 0], 20)
    plain = r.draw(pts, 0.0, contacts=[])
    assert "pressing" not in r._text.get_text()
    touch = {"body": "hook.eye", "point": list(hook.eye.centre + [0.0, 0.0, 0.004]),
             "normal_force": 0.0021, "slip_speed": 0.3, "penetration": 1e-6}
    marked = r.draw(pts, 0.01, contacts=[touch, dict(touch, normal_force=0.0009)])
    assert "pressing on hook.eye: 3.00 mN, slip 0.30 m/s" in r._text.get_text()
    assert len(r._touch2d.get_xdata()) == 2
    assert marked.shape == plain.shape and not np.array_equal(marked, plain)
