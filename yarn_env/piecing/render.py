"""Pictures of the piecing environment: a matplotlib view, a live window and a GIF writer.

:class:`Renderer` draws two panels into an RGB array ``(height, width, 3) uint8``:

* left, a 3D view framed on the yarn, the hook and the gripper's path, at one
  scale on the three axes: the hook is drawn as its triangle surface
  (:func:`add_hook_3d`), so its wire has its true thickness; the yarn is
  drawn at least 1.5 pt wide (its true diameter is below a pixel at this
  scale). A legend names the yarn, the gripper and its path, the hook's
  parts and, once the yarn touched the hook, the contact point (the touched
  part's surface point nearest to the yarn, from
  :attr:`PiecingTask.contact <yarn_env.piecing.task.PiecingTask.contact>`);
* right, the eye seen along its normal (hook frame, mm): the hook's triangles
  projected on the eye plane (:func:`add_hook_2d`, the wire's true outline
  for a parametric or a mesh hook), the yarn at its true thickness where it is
  within 15 mm of the eye plane, its crossing of the plane, the contact point
  when it falls in the view, and the task's contact and clearances.

The title line at the top holds the time and a caption (e.g. the GIF's
slow-down, :func:`speed_label`). The framing starts from the hook and the yarn
of the first frame of an episode and grows (by a margin, never shrinks) when
the yarn or the gripper leaves it, so every frame shows all of them.

:class:`LiveWindow` shows frames in a matplotlib window (``render_mode =
"human"``); :func:`window_backend` tells whether one can open. :func:`write_gif`
writes frames as a GIF at a given speed (:func:`gif_timing`).
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

__all__ = ["FRAME_SIZE", "HOOK_COLOURS", "LiveWindow", "Renderer", "add_hook_2d", "add_hook_3d", "gif_timing",
           "hook_triangles", "rollout_frames", "speed_label", "window_backend", "write_gif"]

#: width and height [px] of a frame
FRAME_SIZE = (960, 480)
#: face colour of each hook part
HOOK_COLOURS = {"eye": "tab:red", "arm": "0.45"}
_YARN = "tab:blue"
_PATH = "tab:green"
#: the contact response's points (a yarn pressing on a body)
_TOUCH = "tab:orange"
_CONTACT = "magenta"
_NEAR = 0.015       # m: yarn within this distance of the eye plane is drawn in the eye view
_MARGIN = 0.08      # framing margin, fraction of the largest extent
_MIN_ASPECT = 0.25  # no box side below this fraction of the longest (flat scenes stay readable)
_DPI = 80
#: shortest GIF frame delay [ms]: GIF delays are in 1/100 s, and players show
#: shorter delays (0 or 10 ms) as 100 ms
GIF_MIN_DELAY_MS = 20
#: the longest a GIF frame can show: the format's delay is a 16-bit count of 1/100 s
GIF_MAX_DELAY_MS = 655350
#: matplotlib backends that draw no window
_NO_WINDOW = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}


# --------------------------------------------------------------------------
# the hook, for any matplotlib axes
# --------------------------------------------------------------------------

def hook_triangles(hook, coarse: bool = False) -> dict[str, np.ndarray]:
    """The hook's triangles per part, ``(n_faces, 3, 3)`` world [m].

    ``coarse`` rebuilds a parametric hook at the coarsest mesh tolerance of
    :func:`~yarn_env.bodies.hook.build_hook` (0.1 of the wire radius), for 3D views
    where each triangle costs drawing time; a mesh hook is always as loaded.
    """
    from ..bodies.hook import build_hook

    if coarse and hook.is_parametric:
        hook = build_hook(hook.spec, tol=0.1)
    return {name: np.asarray(mesh.triangles) for name, mesh in hook.parts.items()}


def add_hook_3d(ax, hook, colours=None, alpha: float = 1.0, coarse: bool = True) -> list:
    """The hook's surface in the 3D axes ``ax`` (one shaded collection per part).

    ``colours``: part -> colour (default :data:`HOOK_COLOURS`). Returns the collections.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    colours = HOOK_COLOURS if colours is None else colours
    out = []
    for name, tri in hook_triangles(hook, coarse).items():
        colour = colours.get(name, "k")
        coll = Poly3DCollection(tri, facecolors=colour, edgecolors=colour, linewidths=0.0,
                                alpha=alpha, shade=alpha == 1.0)
        ax.add_collection3d(coll)
        out.append(coll)
    return out


def add_hook_2d(ax, hook, project, colours=None, alpha: float = 1.0, zorder: float = 1) -> list:
    """The hook's triangles projected into the 2D axes ``ax``: its outline, filled.

    ``project`` maps world points ``(n, 3)`` [m] to axes coordinates ``(n, 2)``.
    ``colours``: part -> colour (default :data:`HOOK_COLOURS`). Returns the collections.
    """
    from matplotlib.collections import PolyCollection

    colours = HOOK_COLOURS if colours is None else colours
    seam = 0.25 if alpha == 1.0 else 0.0  # opaque: edges of the face colour close the seams
    out = []
    for name, tri in hook_triangles(hook).items():
        flat = project(tri.reshape(-1, 3)).reshape(len(tri), 3, 2)
        colour = colours.get(name, "k")
        coll = PolyCollection(flat, facecolors=colour, edgecolors=colour, linewidths=seam,
                              alpha=alpha, zorder=zorder)
        ax.add_collection(coll)
        out.append(coll)
    return out


# --------------------------------------------------------------------------
# framing
# --------------------------------------------------------------------------

def grow_box(points: np.ndarray, box: np.ndarray | None = None, margin: float = _MARGIN) -> np.ndarray:
    """Axis limits ``(3, 2)`` [m] (rows x, y, z; columns low, high) holding ``points (n, 3)`` [m].

    Without ``box``: the points' bounding box, widened on every side by
    ``margin`` times its largest extent. With ``box``: ``box`` itself where it
    holds the points, else widened by that margin on the sides the points
    cross, only. No side ends shorter than :data:`_MIN_ASPECT` times the
    longest (the box is widened about its centre).
    """
    p_lo, p_hi = points.min(axis=0), points.max(axis=0)
    if box is None:
        lo, hi = p_lo, p_hi
        pad = margin * max(float((hi - lo).max()), 1e-3)
        lo, hi = lo - pad, hi + pad
    else:
        lo, hi = box[:, 0], box[:, 1]
        pad = margin * float(np.maximum(hi, p_hi).max() - np.minimum(lo, p_lo).min())
        lo = np.where(p_lo < lo, p_lo - pad, lo)
        hi = np.where(p_hi > hi, p_hi + pad, hi)
    grow = 0.5 * np.maximum(_MIN_ASPECT * (hi - lo).max() - (hi - lo), 0.0)
    return np.column_stack([lo - grow, hi + grow])


# --------------------------------------------------------------------------
# the picture
# --------------------------------------------------------------------------

class Renderer:
    """Draws the yarn, the gripper's path and the hook; one figure reused for every frame.

    Parameters
    ----------
    hook : yarn_env.bodies.hook.Hook
    scene : yarn_env.scene.Scene
        For the yarn's diameter [m].
    size : (int, int)
        Image width and height [px].
    caption : str
        Shown after the time in the title line (e.g. :func:`speed_label`).

    Attributes
    ----------
    ax3d, ax_eye : matplotlib axes
        The 3D view and the eye view.
    limits : (3, 2) float or None
        The 3D view's axis limits [m] (rows x, y, z); None before the first frame.
    caption : str
    """

    def __init__(self, hook, scene, size: tuple[int, int] = FRAME_SIZE, caption: str = "") -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.size = (int(size[0]), int(size[1]))
        self.caption = caption
        self.yarn_diameter = float(scene.yarn.diameter)
        self.fig = Figure(figsize=(size[0] / _DPI, size[1] / _DPI), dpi=_DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        self._title = self.fig.text(0.5, 0.975, "", ha="center", va="top", fontsize=12)
        self.ax3d = self.fig.add_axes((0.0, 0.0, 0.57, 0.95), projection="3d")
        self.ax_eye = self.fig.add_axes((0.615, 0.11, 0.36, 0.72))
        self._hook_artists: list = []
        self._keep = np.empty((0, 3))
        self.hook = None
        self._build_3d()
        self._build_eye()
        self._draw_hook(hook)
        self.reset()

    def _build_3d(self) -> None:
        from matplotlib.ticker import MaxNLocator

        ax = self.ax3d
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.zaxis.set_rotate_label(False)  # upright, whichever side the camera is on
        ax.set_zlabel("z [m]", rotation=90)
        ax.tick_params(labelsize=8)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(5))
        (self._yarn3d,) = ax.plot([], [], [], color=_YARN, lw=1.5)
        (self._path3d,) = ax.plot([], [], [], color=_PATH, ls="--", lw=1.2)
        (self._grip3d,) = ax.plot([], [], [], "s", color="k", ms=6)
        (self._contact3d,) = ax.plot([], [], [], "X", color=_CONTACT, mec="k", ms=13)
        (self._touch3d,) = ax.plot([], [], [], "o", color=_TOUCH, mec="k", ms=7)

    def _build_eye(self) -> None:
        e = self.ax_eye
        e.set_aspect("equal")
        e.set_xlabel("hook x (toward the arm) [mm]")
        e.set_ylabel("hook y [mm]")
        e.set_title("the eye, seen along its normal", fontsize=10)
        (self._rim2d,) = e.plot([], [], ":", color=HOOK_COLOURS["eye"], lw=0.8)
        (self._yarn2d,) = e.plot([], [], color=_YARN, alpha=0.6, solid_capstyle="round", zorder=3)
        (self._cross2d,) = e.plot([], [], "o", color=_YARN, mec="k", ms=5, zorder=4)
        (self._contact2d,) = e.plot([], [], "X", color=_CONTACT, mec="k", ms=13, zorder=5)
        (self._touch2d,) = e.plot([], [], "o", color=_TOUCH, mec="k", ms=7, zorder=5)
        self._text = e.text(0.02, 0.98, "", transform=e.transAxes, va="top",
                            family="monospace", fontsize=8, zorder=6)

    # ------------------------------------------------------------------
    def _draw_hook(self, hook) -> None:
        """Draw ``hook`` in both views (in place of the one drawn before)."""
        for artist in self._hook_artists:
            artist.remove()
        self.hook = hook
        self._rot = np.asarray(hook.spec.frame)  # hook -> world, columns x, y, z
        self._centre = np.asarray(hook.eye.centre)
        self._hook_pts = np.vstack([t.reshape(-1, 3) for t in hook_triangles(hook, True).values()])
        # the camera looks across the eye's normal (120 deg from it in azimuth), so the
        # yarn's passage through the eye is seen from the side; the eye view shows it face-on
        n = hook.eye.normal
        self.ax3d.view_init(elev=22, azim=math.degrees(math.atan2(n[1], n[0])) + 120.0)
        self._hook_artists = add_hook_3d(self.ax3d, hook)
        e = self.ax_eye
        r_in = hook.eye.inner_radius * 1e3
        lim = 2.5 * r_in
        e.set_xlim(-lim, lim)
        e.set_ylim(-lim, lim)
        self._hook_artists += add_hook_2d(e, hook, lambda p: self._local(p)[:, :2] * 1e3)
        phi = np.linspace(0, 2 * math.pi, 97)
        self._rim2d.set_data(r_in * np.cos(phi), r_in * np.sin(phi))

    def reset(self, hook=None, scene=None) -> None:
        """Start a new episode: the gripper's path and the contact mark are cleared and
        the framing is fitted again at the next frame. ``hook``, ``scene``: the episode's
        (a randomized scene draws a new hook and yarn diameter), default the last ones."""
        if hook is not None and hook is not self.hook:
            self._draw_hook(hook)
        if scene is not None:
            self.yarn_diameter = float(scene.yarn.diameter)
        e = self.ax_eye  # the yarn at its true width in the eye view
        pt_per_mm = e.get_position().width * self.size[0] / np.diff(e.get_xlim())[0] * 72.0 / _DPI
        self._yarn2d.set_linewidth(max(1.0, self.yarn_diameter * 1e3 * pt_per_mm))
        self._path: list[np.ndarray] = []
        self._last_t = -math.inf
        self.limits = None
        self._contact3d.set_data_3d([], [], [])
        self._contact2d.set_data([], [])
        self._touch3d.set_data_3d([], [], [])
        self._touch2d.set_data([], [])
        self._has_touch_legend = False
        self._legend(False)

    def _legend(self, contact: bool, touch: bool = False) -> None:
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        handles = [Line2D([], [], color=_YARN, lw=2, label=f"yarn ({self.yarn_diameter * 1e3:.2g} mm)"),
                   Line2D([], [], ls="none", marker="s", color="k", label="gripper"),
                   Line2D([], [], color=_PATH, ls="--", lw=1.2, label="gripper path"),
                   Patch(color=HOOK_COLOURS["eye"], label="hook: eye"),
                   Patch(color=HOOK_COLOURS["arm"], label="hook: arm")]
        if contact:
            handles.append(Line2D([], [], ls="none", marker="X", color=_CONTACT, mec="k", ms=10,
                                  label="contact point"))
        if touch:
            handles.append(Line2D([], [], ls="none", marker="o", color=_TOUCH, mec="k", ms=7,
                                  label="yarn pressing on a body"))
        self.ax3d.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.85)
        self._has_contact_legend = contact
        self._has_touch_legend = touch

    def _local(self, pts: np.ndarray) -> np.ndarray:
        """World points ``(n, 3)`` [m] in the hook frame [m]."""
        return (np.asarray(pts) - self._centre) @ self._rot

    def keep_in_view(self, points: np.ndarray) -> None:
        """Frame every later episode on ``points (n, 3)`` [m] too, from its first frame
        (e.g. a whole trajectory, so that a replay's framing never changes)."""
        self._keep = np.asarray(points, dtype=float).reshape(-1, 3)
        self.limits = None

    def _frame(self, pts: np.ndarray) -> None:
        """Fit the 3D limits on the hook, :meth:`keep_in_view`'s points and ``pts (n, 3)``
        [m] at an episode's first frame, and widen them when ``pts`` leave them."""
        if self.limits is None:
            limits = grow_box(np.vstack([self._hook_pts, self._keep, pts]))
        else:
            limits = grow_box(pts, self.limits)
            if np.array_equal(limits, self.limits):
                return
        self.limits = limits
        lo, hi = limits[:, 0], limits[:, 1]
        ax = self.ax3d
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(tuple(hi - lo), zoom=1.0)

    # ------------------------------------------------------------------
    def draw(self, points: np.ndarray, t: float, task=None, gripper=None,
             contacts=None) -> np.ndarray:
        """One frame ``(height, width, 3) uint8`` of the yarn at ``points (n, 3)`` [m], time ``t`` [s].

        ``task`` (a :class:`~yarn_env.piecing.task.PiecingTask`) adds its contact and
        clearances; ``gripper (3,)`` [m] is the gripper's position (default
        the last point), appended to its path when ``t`` is later than the
        previous frame's; ``contacts`` (the contact response's patches,
        :meth:`~yarn_env.physics.terms.contact.ContactTerm.contacts`) marks where the yarn
        presses on a body, with the normal force and slip in the eye view's text.
        """
        from .contact import eye_crossing

        pts = np.asarray(points, dtype=float)
        grip = pts[-1] if gripper is None else np.asarray(gripper, dtype=float)
        if t > self._last_t:
            self._path.append(grip.copy())
            self._last_t = t
        path = np.asarray(self._path)
        self._frame(np.vstack([pts, path]))
        self._yarn3d.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        self._path3d.set_data_3d(path[:, 0], path[:, 1], path[:, 2])
        self._grip3d.set_data_3d([grip[0]], [grip[1]], [grip[2]])

        loc = self._local(pts)
        xy = np.where((np.abs(loc[:, 2]) < _NEAR)[:, None], loc[:, :2] * 1e3, np.nan)
        self._yarn2d.set_data(xy[:, 0], xy[:, 1])
        cross = eye_crossing(self.hook, pts, 0.0 if task is None else task.yarn_radius)
        c = [] if cross is None else self._local(np.asarray(cross.point)[None])[0] * 1e3
        self._cross2d.set_data(c[:1], c[1:2])

        contact = None if task is None else task.contact
        lines = [f"in eye: {'yes' if cross is not None else 'no'}"]
        if contact is not None:
            lines.append(self._draw_contact(contact))
        elif task is not None:
            lines.append("contact: none")
        if task is not None:
            lines += [f"min clearance {p}: {c * 1e3:.2f} mm" for p, c in task.min_clearance.items()]
        if contacts is not None:
            lines += self._draw_touches(contacts)
        self._text.set_text("\n".join(lines))
        self._title.set_text(f"t = {t:.3f} s" + (f"   ({self.caption})" if self.caption else ""))
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def _draw_contact(self, contact: dict) -> str:
        """Mark the contact point in both views; its line of the eye view's text."""
        p = np.asarray(contact["point"], dtype=float)
        self._contact3d.set_data_3d([p[0]], [p[1]], [p[2]])
        loc = self._local(p[None])[0] * 1e3
        lim = self.ax_eye.get_xlim()[1]
        inside = abs(loc[0]) < lim and abs(loc[1]) < lim
        self._contact2d.set_data([loc[0]] if inside else [], [loc[1]] if inside else [])
        if not self._has_contact_legend:
            self._legend(True)
        where = "" if inside else f", {np.hypot(loc[0], loc[1]):.0f} mm from the eye centre"
        return f"contact: {contact['part']} at {contact['t']:.4f} s{where}"

    def _draw_touches(self, contacts) -> list[str]:
        """Mark the contact patches in both views; their lines of the eye view's text."""
        pts = np.array([c["point"] for c in contacts], dtype=float).reshape(-1, 3)
        self._touch3d.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        loc = self._local(pts) * 1e3
        self._touch2d.set_data(loc[:, 0], loc[:, 1])
        if len(contacts) and not self._has_touch_legend:
            self._legend(self._has_contact_legend, True)
        forces: dict[str, list] = {}
        for c in contacts:
            forces.setdefault(c["body"], []).append(c)
        return [f"pressing on {body}: {sum(c['normal_force'] for c in cs) * 1e3:.2f} mN, "
                f"slip {max(c['slip_speed'] for c in cs):.2f} m/s" for body, cs in forces.items()]

    def close(self) -> None:
        self.fig.clear()


# --------------------------------------------------------------------------
# live window (render_mode="human")
# --------------------------------------------------------------------------

def window_backend() -> str | None:
    """The matplotlib backend a window opens with, or None where none can open.

    None when the backend is a file backend (Agg, PDF, ...), which is what
    matplotlib picks without a display (no ``DISPLAY`` / ``WAYLAND_DISPLAY``
    on Linux) or under ``MPLBACKEND=agg``, or an inline (notebook) backend.
    """
    import matplotlib.pyplot as plt

    name = str(plt.get_backend())
    if name.lower() in _NO_WINDOW or "inline" in name.lower():
        return None
    return name


class LiveWindow:
    """A matplotlib window that shows frames, at most as fast as simulated time passes.

    Parameters
    ----------
    size : (int, int)
        Frame width and height [px].
    title : str
        The window's title.

    Raises
    ------
    RuntimeError
        When no window can open (:func:`window_backend` is None) or the
        backend fails to open one; the message says why.
    """

    def __init__(self, size: tuple[int, int], title: str = "yarn_env") -> None:
        backend = window_backend()
        if backend is None:
            import matplotlib
            raise RuntimeError(f"no window can open: matplotlib's backend is "
                               f"{matplotlib.get_backend()!r} (no display found, or a file backend chosen)")
        import matplotlib.pyplot as plt

        self._plt = plt
        try:
            self.fig = plt.figure(num=title, figsize=(size[0] / _DPI, size[1] / _DPI), dpi=_DPI)
        except Exception as exc:  # backends raise their toolkit's own error types
            raise RuntimeError(f"the {backend} backend could not open a window: {exc}") from exc
        ax = self.fig.add_axes((0, 0, 1, 1))
        ax.set_axis_off()
        self._image = ax.imshow(np.zeros((size[1], size[0], 3), np.uint8))
        self._shown_at = -math.inf
        plt.show(block=False)

    @property
    def is_open(self) -> bool:
        """False once the user closed the window."""
        return self._plt.fignum_exists(self.fig.number)

    def show(self, frame: np.ndarray, interval: float) -> None:
        """Show ``frame (h, w, 3) uint8`` no sooner than ``interval`` [s] after the previous one."""
        if not self.is_open:
            return
        self._image.set_data(frame)
        wait = self._shown_at + interval - time.perf_counter()
        self._plt.pause(max(wait, 1e-3))  # draws the window and runs its event loop
        self._shown_at = time.perf_counter()

    def close(self) -> None:
        self._plt.close(self.fig)


# --------------------------------------------------------------------------
# rollouts and GIFs
# --------------------------------------------------------------------------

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


def gif_timing(frame_dt: float, slowdown: float = 1.0) -> tuple[int, int, float]:
    """How to play frames ``frame_dt`` [s] of simulated time apart ``slowdown`` times slower
    than real time in a GIF.

    Returns ``(stride, delay_ms, slowdown)``: keep every ``stride``-th frame,
    show each for ``delay_ms`` (a whole number of 1/100 s, at least
    :data:`GIF_MIN_DELAY_MS`), which plays ``slowdown`` (returned: the one
    achieved) times slower than real time. Raises ValueError for a ``slowdown`` whose
    frames would show longer than :data:`GIF_MAX_DELAY_MS`, which the format cannot hold.
    """
    if not (math.isfinite(frame_dt) and frame_dt > 0):
        raise ValueError(f"frame_dt = {frame_dt!r}: expected a number > 0 [s]")
    if not (isinstance(slowdown, (int, float)) and math.isfinite(slowdown) and slowdown > 0):
        raise ValueError(f"slowdown = {slowdown!r}: expected a number > 0")
    wanted_ms = 1000.0 * frame_dt * slowdown
    stride = max(1, math.ceil(GIF_MIN_DELAY_MS / wanted_ms - 1e-9))
    delay_ms = max(GIF_MIN_DELAY_MS, 10 * round(stride * wanted_ms / 10))
    if delay_ms > GIF_MAX_DELAY_MS:
        most = GIF_MAX_DELAY_MS / (1000.0 * frame_dt)
        raise ValueError(f"slowdown = {slowdown!r}: expected at most {most:g} for frames "
                         f"{frame_dt:g} s apart (a GIF frame shows at most "
                         f"{GIF_MAX_DELAY_MS / 1000:g} s)")
    return stride, delay_ms, delay_ms / (1000.0 * stride * frame_dt)


def speed_label(slowdown: float) -> str:
    """``"real time"``, ``"10x slower than real time"`` or ``"2x faster than real time"``."""
    if abs(slowdown - 1.0) < 0.005:
        return "real time"
    if slowdown > 1.0:
        return f"{slowdown:.3g}x slower than real time"
    return f"{1.0 / slowdown:.3g}x faster than real time"


def write_gif(frames, path, fps: float = 20.0, hold_last: float = 1.0) -> Path:
    """Write ``frames`` (each ``(h, w, 3) uint8``) as a looping GIF played at ``fps`` frames/s.

    Above 50 frames/s (:data:`GIF_MIN_DELAY_MS`) every ``stride``-th frame is
    kept, and the last, so the GIF still plays at the pace ``fps`` asks for
    (:func:`gif_timing`). The last frame is held ``hold_last`` [s] more. All
    frames share one palette (from the first and last frames' pixels and a
    sample of the others), without dithering, so that a frame is stored as
    its change from the one before; a frame equal to the one before is merged
    into it (its time added), so the GIF's pace is kept.
    """
    from PIL import Image

    frames = [np.asarray(f, dtype=np.uint8) for f in frames]
    if not frames:
        raise ValueError("write_gif: no frames to write")
    if not (isinstance(hold_last, (int, float)) and hold_last >= 0):
        raise ValueError(f"write_gif: hold_last = {hold_last!r}: expected a number >= 0 [s]")
    stride, delay_ms, _ = gif_timing(1.0 / fps)
    kept = frames[::stride]
    if (len(frames) - 1) % stride:
        kept.append(frames[-1])
    durations = [delay_ms] * len(kept)
    durations[-1] += 10 * round(100 * hold_last)
    # the palette's colours: every pixel of the first and last frames, every 16th of the others
    sample = np.concatenate([kept[0].reshape(-1, 3), kept[-1].reshape(-1, 3)]
                            + [f[::4, ::4].reshape(-1, 3) for f in kept[1:-1]])
    palette = Image.fromarray(sample[:, None, :]).quantize(
        colors=255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in kept]
    path = Path(path)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=durations, loop=0)
    return path
