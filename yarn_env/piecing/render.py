"""Pictures of the piecing environment: a matplotlib (Agg) view and a GIF writer.

:class:`Renderer` draws two panels into an RGB array:

* left, a 3D view of the yarn centre-line, the gripper and the hook meshes;
* right, the eye seen along its normal (hook frame, mm): the wire centre-lines
  drawn at the wire's thickness, the yarn where it is within 15 mm of the eye
  plane, and its crossing of the plane.

The figure is built once and only the data change between frames.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["Renderer", "rollout_frames", "write_gif"]

_NEAR = 0.015  # m: yarn within this distance of the eye plane is drawn in the eye view


class Renderer:
    """Draws the yarn and the hook; one figure reused for every frame.

    Parameters
    ----------
    hook : yarn_env.piecing.hook.Hook
    scene : yarn_env.scene.Scene
        For the overview limits (the yarn's length and start).
    size : (int, int)
        Image width and height [px].
    """

    def __init__(self, hook, scene, size: tuple[int, int] = (960, 480)) -> None:
        from matplotlib.figure import Figure
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection
        from .hook import build_hook

        self.hook = hook
        dpi = 80
        self.fig = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.fig.add_subplot(1, 2, 1, projection="3d")
        self.ax3d = ax
        # overview cube: centred between the straight yarn's middle and the eye,
        # wide enough for the yarn swung about its gripper end
        L = scene.yarn.length
        centre = np.asarray(hook.eye.centre)
        middle = np.asarray(scene.yarn.start) + 0.5 * L * np.asarray(scene.yarn.direction)
        mid = 0.5 * (middle + centre)
        half = 0.6 * L + 0.5 * float(np.abs(centre - middle).max())
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(mid[2] - half, mid[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        ax.view_init(elev=20, azim=-60)
        coarse = hook if not hook.is_parametric else build_hook(hook.spec, tol=0.1)
        colours = {"eye": "tab:red", "arm": "tab:gray"}
        for name, mesh in coarse.parts.items():
            tri = np.asarray(mesh.vertices)[np.asarray(mesh.faces)]
            ax.add_collection3d(Poly3DCollection(tri, facecolor=colours.get(name, "k"),
                                                 edgecolor="none", alpha=0.9))
        (self._yarn3d,) = ax.plot([], [], [], color="tab:blue", lw=1.5)
        (self._grip3d,) = ax.plot([], [], [], "s", color="k", ms=5)
        self._title = ax.set_title("")

        # eye view in the hook frame [mm]
        e = self.fig.add_subplot(1, 2, 2)
        self.ax_eye = e
        self._rot = np.asarray(hook.spec.frame)  # hook -> world, columns x, y, z
        self._centre = centre
        r_in = hook.eye.inner_radius
        lim = 2.5 * r_in * 1e3
        e.set_xlim(-lim, lim)
        e.set_ylim(-lim, lim)
        e.set_aspect("equal")
        e.set_xlabel("hook x (toward the arm) [mm]")
        e.set_ylabel("hook y [mm]")
        self.fig.tight_layout()
        # points per mm, to draw the wires and the yarn at their thickness
        width_px = e.get_position().width * size[0]
        pt_per_mm = width_px / (2 * lim) * 72.0 / dpi
        if hook.is_parametric:
            for name, line in hook.centrelines.items():
                loc = self._local(np.asarray(line)) * 1e3
                e.plot(loc[:, 0], loc[:, 1], color=colours.get(name, "k"), solid_capstyle="round",
                       lw=max(1.0, 2 * hook.wire_radius * 1e3 * pt_per_mm))
        else:
            for name, mesh in hook.parts.items():
                loc = self._local(np.asarray(mesh.vertices)) * 1e3
                e.plot(loc[:, 0], loc[:, 1], ",", color=colours.get(name, "k"))
        phi = np.linspace(0, 2 * math.pi, 97)
        e.plot(r_in * 1e3 * np.cos(phi), r_in * 1e3 * np.sin(phi), ":", color="tab:red", lw=0.8)
        yarn_lw = max(1.0, scene.yarn.diameter * 1e3 * pt_per_mm)
        (self._yarn2d,) = e.plot([], [], color="tab:blue", lw=yarn_lw, alpha=0.5,
                                 solid_capstyle="round")
        (self._cross2d,) = e.plot([], [], "o", color="tab:blue", ms=4)
        self._text = e.text(0.02, 0.98, "", transform=e.transAxes, va="top", family="monospace",
                            fontsize=8)

    def _local(self, pts: np.ndarray) -> np.ndarray:
        return (pts - self._centre) @ self._rot

    def draw(self, points: np.ndarray, t: float, task=None) -> np.ndarray:
        """One frame ``(height, width, 3) uint8`` of the yarn at ``points (n, 3)`` [m], time ``t`` [s].

        ``task`` (a :class:`~yarn_env.piecing.task.PiecingTask`) adds its contact and
        clearances to the picture.
        """
        from .contact import eye_crossing

        pts = np.asarray(points, dtype=float)
        self._yarn3d.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        self._grip3d.set_data_3d(pts[-1:, 0], pts[-1:, 1], pts[-1:, 2])
        self._title.set_text(f"t = {t:.3f} s")
        loc = self._local(pts)
        near = np.abs(loc[:, 2]) < _NEAR
        xy = np.where(near[:, None], loc[:, :2] * 1e3, np.nan)
        self._yarn2d.set_data(xy[:, 0], xy[:, 1])
        margin = task.yarn_radius if task is not None else 0.0
        cross = eye_crossing(self.hook, pts, margin)
        if cross is not None:
            c = self._local(np.asarray(cross.point)[None])[0] * 1e3
            self._cross2d.set_data([c[0]], [c[1]])
        else:
            self._cross2d.set_data([], [])
        lines = [f"in eye: {'yes' if cross is not None else 'no'}"]
        if task is not None:
            contact = task.contact
            lines.append("contact: none" if contact is None
                         else f"contact: {contact['part']} at {contact['t']:.4f} s")
            for part, c in task.min_clearance.items():
                lines.append(f"min clearance {part}: {c * 1e3:.2f} mm")
        self._text.set_text("\n".join(lines))
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        self.fig.clear()


def rollout_frames(env, agent, max_steps: int | None = None) -> list[np.ndarray]:
    """Reset ``env`` (render_mode ``"rgb_array"``), run ``agent`` and collect one frame a step."""
    obs, _ = env.reset()
    agent.reset()
    frames = [env.render()]
    steps = 0
    done = False
    while not done and (max_steps is None or steps < max_steps):
        action, _ = agent.predict(obs)
        obs, _, terminated, truncated, _ = env.step(action)
        frames.append(env.render())
        done = terminated or truncated
        steps += 1
    return frames


def write_gif(frames, path, fps: float = 20.0) -> Path:
    """Write ``frames`` (each ``(h, w, 3) uint8``) as a looping GIF at ``fps`` frames/s."""
    import imageio.v3 as iio

    path = Path(path)
    frames = [np.asarray(f, dtype=np.uint8) for f in frames]
    if not frames:
        raise ValueError("write_gif: no frames to write")
    iio.imwrite(path, np.stack(frames), extension=".gif", duration=1000.0 / fps, loop=0)
    return path
