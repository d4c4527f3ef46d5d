"""Figures of simulated yarn shapes, after Figures 10 and 14 of Li et al. (2019).

* :func:`plot_scene` simulates a scene and draws the yarn's centre-line at the
  scene's report times: the X-Z shapes (Figure 10, Case 1) when the gripper
  moves in the X-Z plane, otherwise a 3D view with the X-Y, X-Z and Y-Z plane
  views (Figure 14, Case 2). A scene's ``[hook]`` table is drawn too.
* :func:`plot_viscosity_comparison` runs a Case 1 scene once per viscosity
  model (``"none"`` switches the effect off) and puts the X-Z shapes side by
  side on the same axes.

The yarn is drawn with :meth:`Model.centreline <yarn_env.physics.model.Model.centreline>`
(the element's own shape functions between the nodes), the nodes as dots.
Figures are drawn with the Agg canvas on :class:`matplotlib.figure.Figure`,
never through ``pyplot``, so no global figure state is left behind.

Example::

    from yarn_env.tools.plots import plot_scene
    plot_scene("scenes/paper_drop.toml", out="drop.png")
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import YarnEnvError
from ..physics.model import Model, build_model
from ..safe_write import FileId, atomic_path, file_id
from ..scene import Scene, load_scene, parse_scene
from ..runtime.simulate import simulate

#: Axis ranges of the paper's figures [m]: Figure 10 (X-Z, Case 1), Figure 14 (Case 2).
PAPER_LIMITS_XZ = {"x": (0.0, 0.45), "z": (-0.35, 0.0)}
PAPER_LIMITS_3D = {"x": (0.0, 0.35), "y": (-0.15, 0.15), "z": (0.0, 0.18)}

#: Viscosity models compared by :func:`plot_viscosity_comparison`; ``"none"`` removes the effect.
VISCOSITY_CHOICES = ("none", "continuum", "axial", "relaxation")

_AXIS = {"x": 0, "y": 1, "z": 2}
_CMAP = "viridis"
_HOOK_COLOUR = "0.45"
_GRIPPER_COLOUR = "crimson"
_PER_ELEMENT = 8          # centre-line points drawn per element
_DPI = 130


# ----------------------------------------------------------------------------
# simulation -> shapes
# ----------------------------------------------------------------------------

@dataclass
class Shapes:
    """The yarn at the report times of one run.

    Attributes
    ----------
    scene : Scene
    times : (n,) [s] report times
    lines : (n, p, 3) [m] centre-line points (start end first)
    nodes : (n, n_nodes, 3) [m] node positions
    gripper_node : int or None, the node the gripper holds
    gripper_path : (m, 3) [m] or None, the gripper's position at every step
    """

    scene: Scene
    times: np.ndarray
    lines: np.ndarray
    nodes: np.ndarray
    gripper_node: int | None
    gripper_path: np.ndarray | None

    def free_end(self) -> int:
        """Index of the end node the gripper does not hold (node 0 if neither is held)."""
        return (self.nodes.shape[1] - 1) if self.gripper_node == 0 else 0

    def points(self) -> np.ndarray:
        """Every drawn point (for axis limits)."""
        pts = [self.lines.reshape(-1, 3)]
        if self.gripper_path is not None:
            pts.append(self.gripper_path)
        return np.vstack(pts)


def _gripper_node(scene: Scene, model: Model) -> int | None:
    end = scene.ends.gripper_end
    return None if end is None else (0 if end == "start" else model.n_nodes - 1)


def run_shapes(scene: Scene, progress: bool = True) -> Shapes:
    """Simulate ``scene`` (with a tqdm bar when ``progress``) and collect its shapes.

    The coordinates at each report time are those of the accepted step that
    ends there (report times are integrator events), so the centre-line is
    interpolated from the full ANCF coordinates, not only the node positions.
    """
    model = build_model(scene)
    traj = simulate(scene, model=model, record=True, progress=progress)
    lines = []
    for t, snap in zip(traj.report_times, traj.snapshots):
        k = int(np.argmin(np.abs(traj.times - t)))
        q = traj.q[k]
        if not np.allclose(model.positions(q), snap, rtol=0.0, atol=1e-12):  # pragma: no cover
            raise YarnEnvError(f"plot: no recorded step at the report time t = {t:g} s")
        lines.append(model.centreline(q, _PER_ELEMENT))
    g = _gripper_node(scene, model)
    s = model.node_dof
    path = None if g is None else traj.q[:, s * g: s * g + 3].copy()
    return Shapes(scene, np.asarray(traj.report_times, dtype=float), np.array(lines),
                  np.asarray(traj.snapshots), g, path)


def motion_kind(scene: Scene) -> str:
    """``"xz"`` when every gripper velocity has a zero Y component (planar motion
    in X-Z, Figure 10), otherwise ``"3d"`` (Figure 14)."""
    if all(ph.velocity[1] == 0.0 for ph in scene.gripper.schedule):
        return "xz"
    return "3d"


# ----------------------------------------------------------------------------
# shared drawing helpers
# ----------------------------------------------------------------------------

def time_colours(times: Sequence[float]) -> list:
    """One colour per report time, from the colormap by time (early dark, late light)."""
    from matplotlib import colormaps
    cmap = colormaps[_CMAP]
    times = np.asarray(times, dtype=float)
    span = times.max() - times.min() if times.size else 0.0
    frac = (times - times.min()) / span if span > 0 else np.zeros_like(times)
    return [cmap(0.05 + 0.85 * f) for f in frac]


def _time_label(t: float) -> str:
    return f"t = {t:.3g} s"


def axis_limits(points: np.ndarray, dims: str, paper: Mapping[str, tuple[float, float]] | None,
                pad: float = 0.02) -> dict[str, tuple[float, float]]:
    """Limits per axis: the paper's range where it contains the data, otherwise
    the union of the paper's range and the data range (padded by ``pad`` [m]).
    Data lying on a paper edge (e.g. the yarn at ``z = 0`` at rest) gets a small
    margin so that it is not hidden by the frame."""
    out = {}
    for d in dims:
        v = points[:, _AXIS[d]]
        lo, hi = float(v.min()), float(v.max())
        if paper is not None and d in paper:
            p_lo, p_hi = paper[d]
            edge = 0.02 * (p_hi - p_lo)
            lo = p_lo if lo > p_lo + 1e-9 else (lo - edge if lo >= p_lo - 1e-9 else lo - pad)
            hi = p_hi if hi < p_hi - 1e-9 else (hi + edge if hi <= p_hi + 1e-9 else hi + pad)
            out[d] = (lo, hi)
        else:
            out[d] = (lo - pad, hi + pad)
    return out


def setup_plane_axes(ax, dims: str, limits: Mapping[str, tuple[float, float]],
                     title: str | None = None) -> None:
    """A plane view: ``dims`` like ``"xz"``, equal aspect, labelled in metres."""
    a, b = dims
    ax.set_xlim(*limits[a])
    ax.set_ylim(*limits[b])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(f"{a.upper()} [m]")
    ax.set_ylabel(f"{b.upper()} [m]")
    ax.grid(True, lw=0.4, alpha=0.5)
    if title:
        ax.set_title(title, fontsize=9)


def draw_shapes_plane(ax, shapes: Shapes, dims: str, legend: bool = True,
                      legend_loc: str = "best") -> None:
    """The centre-lines of ``shapes`` projected on the plane ``dims``, one colour per
    time, nodes as dots, the gripper end and its path marked."""
    i, j = _AXIS[dims[0]], _AXIS[dims[1]]
    if shapes.gripper_path is not None and np.ptp(shapes.gripper_path, axis=0).max() > 0:
        ax.plot(shapes.gripper_path[:, i], shapes.gripper_path[:, j], ls=":", lw=0.9,
                color=_GRIPPER_COLOUR, alpha=0.7, label="gripper path")
    for t, line, nodes, c in zip(shapes.times, shapes.lines, shapes.nodes, time_colours(shapes.times)):
        ax.plot(line[:, i], line[:, j], color=c, lw=1.8, label=_time_label(t))
        ax.plot(nodes[:, i], nodes[:, j], ls="none", marker="o", ms=2.2, color=c)
        if shapes.gripper_node is not None:
            g = nodes[shapes.gripper_node]
            ax.plot(g[i], g[j], ls="none", marker="s", ms=5, mfc="none", mec=_GRIPPER_COLOUR, mew=1.2)
    if shapes.gripper_node is not None:
        ax.plot([], [], ls="none", marker="s", ms=5, mfc="none", mec=_GRIPPER_COLOUR, mew=1.2,
                label="gripper end")
    if legend:
        ax.legend(fontsize=7, loc=legend_loc, framealpha=0.85)


def draw_shapes_3d(ax, shapes: Shapes) -> None:
    """The centre-lines of ``shapes`` in a 3D axes, the gripper end and path marked."""
    if shapes.gripper_path is not None:
        p = shapes.gripper_path
        ax.plot(p[:, 0], p[:, 1], p[:, 2], ls=":", lw=0.9, color=_GRIPPER_COLOUR, alpha=0.7)
    for t, line, nodes, c in zip(shapes.times, shapes.lines, shapes.nodes, time_colours(shapes.times)):
        ax.plot(line[:, 0], line[:, 1], line[:, 2], color=c, lw=1.8, label=_time_label(t))
        if shapes.gripper_node is not None:
            g = nodes[shapes.gripper_node]
            ax.scatter([g[0]], [g[1]], [g[2]], marker="s", s=22, facecolors="none",
                       edgecolors=_GRIPPER_COLOUR, linewidths=1.2, depthshade=False)


def load_hook(scene: Scene):
    """The scene's guide hook (:class:`yarn_env.bodies.hook.Hook`) or ``None`` without a ``[hook]`` table."""
    if scene.hook is None:
        return None
    from ..bodies.hook import HookSpecError, build_hook
    try:
        return build_hook(scene.hook)
    except (HookSpecError, ValueError, OSError) as exc:
        raise YarnEnvError(f"plot: cannot build the scene's hook: {exc}") from None


def draw_hook_plane(ax, hook, dims: str) -> None:
    """The hook's triangles projected on the plane ``dims``, light grey (its silhouette)."""
    from ..piecing.render import add_hook_2d
    i, j = _AXIS[dims[0]], _AXIS[dims[1]]
    add_hook_2d(ax, hook, lambda p: p[:, [i, j]], dict.fromkeys(hook.parts, _HOOK_COLOUR), alpha=0.35)
    ax.plot([], [], ls="none", marker="s", ms=6, color=_HOOK_COLOUR, alpha=0.5, label="hook")


def draw_hook_3d(ax, hook) -> None:
    """The hook's triangles in a 3D axes, light grey."""
    from ..piecing.render import add_hook_3d
    add_hook_3d(ax, hook, dict.fromkeys(hook.parts, _HOOK_COLOUR), alpha=0.3, coarse=False)


def hook_points(hook) -> np.ndarray:
    return np.vstack([np.asarray(m.vertices) for m in hook.parts.values()])


def scene_title(scene: Scene) -> str:
    """Scene name, discretization, integrator, step and the effects switched on."""
    effects = scene.effects.titles()
    return (f"{scene.name}: {_mesh_label(scene)}, "
            f"{scene.solver.integrator}, dt = {scene.solver.dt:g} s\n"
            f"effects: {', '.join(effects) if effects else 'none'}")


def figure_path(out) -> Path:
    """The file matplotlib writes for ``out``: ``.png`` appended to a name without a
    suffix (as ``savefig`` does); a suffix that is not one of matplotlib's formats
    raises :class:`YarnEnvError` (before any simulation)."""
    path = Path(out)
    fmt = path.suffix[1:].lower()
    if not fmt:
        return path.with_name(path.name + ".png")
    formats = sorted(FigureCanvasAgg.get_supported_filetypes())
    if fmt not in formats:
        raise YarnEnvError(f"--out {path}: the format {fmt!r} is not one matplotlib writes; "
                           f"expected a name ending in one of {', '.join('.' + f for f in formats)}")
    return path


def resolve_out(out, default: str, force: bool) -> Path:
    """The output path: ``out`` (see :func:`figure_path`) or ``default`` in the
    current folder; refuses to overwrite an existing file unless ``force``."""
    path = Path(default) if out is None else figure_path(out)
    if path.exists() and not force:
        raise YarnEnvError(f"plot: {path} exists; pass force=True (--force) to overwrite it")
    if not path.parent.exists():
        raise YarnEnvError(f"plot: the folder {path.parent} does not exist")
    return path


def new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=_DPI)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: Path, replaces: FileId | None = None) -> Path:
    """Write ``fig`` to ``path`` whole and only where no other run wrote that file
    meanwhile (:func:`~yarn_env.safe_write.atomic_path`; ``replaces``: the file found
    there at the start, which ``force`` allows to replace)."""
    with atomic_path(path, replaces, "--out") as tmp:
        fig.savefig(tmp, dpi=_DPI, bbox_inches="tight")
    return path


# ----------------------------------------------------------------------------
# the two figures
# ----------------------------------------------------------------------------

def _figure_xz(shapes: Shapes, hook) -> Figure:
    pts = shapes.points() if hook is None else np.vstack([shapes.points(), hook_points(hook)])
    limits = axis_limits(pts, "xz", PAPER_LIMITS_XZ)
    fig = new_figure(7.5, 6.2)
    ax = fig.add_subplot()
    if hook is not None:
        draw_hook_plane(ax, hook, "xz")
    draw_shapes_plane(ax, shapes, "xz", legend_loc="lower left")
    setup_plane_axes(ax, "xz", limits)
    fig.suptitle(scene_title(shapes.scene), fontsize=9)
    return fig


def _figure_3d(shapes: Shapes, hook) -> Figure:
    pts = shapes.points() if hook is None else np.vstack([shapes.points(), hook_points(hook)])
    limits = axis_limits(pts, "xyz", PAPER_LIMITS_3D)
    fig = new_figure(11.0, 9.0)
    fig.subplots_adjust(wspace=0.3, hspace=0.25)
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    if hook is not None:
        draw_hook_3d(ax3, hook)
    draw_shapes_3d(ax3, shapes)
    ax3.set_xlim(*limits["x"])
    ax3.set_ylim(*limits["y"])
    ax3.set_zlim(*limits["z"])
    ax3.set_box_aspect([limits[d][1] - limits[d][0] for d in "xyz"], zoom=1.15)
    ax3.set_xlabel("X [m]", fontsize=8)
    ax3.set_ylabel("Y [m]", fontsize=8)
    ax3.set_zlabel("Z [m]", fontsize=8)
    ax3.tick_params(labelsize=7)
    ax3.view_init(elev=22, azim=-60)
    ax3.set_title("3D view", fontsize=9)
    for k, dims in enumerate(("xy", "xz", "yz"), start=2):
        ax = fig.add_subplot(2, 2, k)
        if hook is not None:
            draw_hook_plane(ax, hook, dims)
        draw_shapes_plane(ax, shapes, dims, legend=(dims == "xy"))
        setup_plane_axes(ax, dims, limits, f"{dims.upper()} plane")
    fig.suptitle(scene_title(shapes.scene) + "\nshapes at the end of each gripper phase "
                 "(report times); dotted: gripper path", fontsize=9)
    return fig


def plot_scene(scene_path, overrides: Sequence[str] = (), out=None, force: bool = False,
               kind: str | None = None, progress: bool = True) -> Path:
    """Simulate a scene and draw its shapes at the report times; return the PNG path.

    Parameters
    ----------
    scene_path : str or Path
        A TOML scene file.
    overrides : sequence of ``"section.key=value"``
    out : str or Path, optional
        The PNG file (default ``<scene stem>_shapes.png`` in the current folder).
    force : bool
        Overwrite ``out`` if it exists (otherwise :class:`YarnEnvError`).
    kind : ``"xz"``, ``"3d"`` or None
        The figure: X-Z shapes (Figure 10) or the 3D and plane views (Figure 14);
        None chooses from the gripper schedule (:func:`motion_kind`).
    progress : bool
        Show a tqdm bar over simulated time.
    """
    if kind not in (None, "xz", "3d"):
        raise YarnEnvError(f"plot: kind = {kind!r}: expected 'xz', '3d' or None")
    path = resolve_out(out, f"{Path(scene_path).stem}_shapes.png", force)
    replaces = file_id(path) if force else None
    scene = load_scene(scene_path, overrides)
    hook = load_hook(scene)
    kind = motion_kind(scene) if kind is None else kind
    shapes = run_shapes(scene, progress=progress)
    fig = _figure_xz(shapes, hook) if kind == "xz" else _figure_3d(shapes, hook)
    return save_figure(fig, path, replaces)


def _scene_with_viscosity(scene: Scene, model: str) -> Scene:
    """``scene`` re-validated with the viscosity ``model`` (``"none"``: without viscosity)."""
    data = copy.deepcopy(dict(scene.raw))
    effects = dict(data.get("effects", {}))
    if model == "none":
        effects.pop("viscosity", None)
    else:
        visc = effects.get("viscosity")
        if not isinstance(visc, Mapping) or "eta" not in visc:
            raise YarnEnvError(f"plot: the scene has no effects.viscosity eta to run the "
                               f"{model!r} model with")
        effects["viscosity"] = {**visc, "model": model}
    data["effects"] = effects
    return parse_scene(data, name=scene.name, source=scene.source)


def _position_at(shapes: Shapes, node: int, t: float) -> tuple[float, np.ndarray]:
    k = int(np.argmin(np.abs(shapes.times - t)))
    return float(shapes.times[k]), shapes.nodes[k, node].copy()


def _mesh_label(scene) -> str:
    """``"8 cable elements"`` or ``"8 beam elements (nodal)"``."""
    m = scene.model
    form = f" ({m.formulation})" if m.element == "beam" else ""
    return f"{m.elements} {m.element} elements{form}"


def plot_viscosity_comparison(scene_path, out, models: Sequence[str] = VISCOSITY_CHOICES,
                              overrides: Sequence[str] = (), force: bool = False,
                              t_compare: float = 0.6, progress: bool = True) -> dict[str, np.ndarray]:
    """One X-Z panel per viscosity model for a Case 1 scene, on the same axes.

    ``"none"`` removes the viscosity effect; the others keep the scene's ``eta``
    and change ``effects.viscosity.model``. Writes ``out`` (refusing an
    existing file unless ``force``) and returns the free-end position (3,) [m]
    (node 0 for the paper scenes) at the report time nearest ``t_compare`` [s]
    (0.6 s: the end of Case 1), per model.
    """
    bad = [m for m in models if m not in VISCOSITY_CHOICES]
    if bad or not models:
        raise YarnEnvError(f"plot: viscosity models {list(models)}: expected some of "
                           f"{', '.join(VISCOSITY_CHOICES)}")
    path = resolve_out(out, "viscosity_comparison.png", force)
    replaces = file_id(path) if force else None
    base = load_scene(scene_path, overrides)
    runs = {m: run_shapes(_scene_with_viscosity(base, m), progress=progress) for m in models}
    ends = {}
    pts = np.vstack([s.points() for s in runs.values()])
    limits = axis_limits(pts, "xz", PAPER_LIMITS_XZ)
    ncol = min(len(models), 2)
    nrow = -(-len(models) // ncol)
    fig = new_figure(6.0 * ncol, 4.9 * nrow)
    for k, (m, shapes) in enumerate(runs.items()):
        t, p = _position_at(shapes, shapes.free_end(), t_compare)
        ends[m] = p
        ax = fig.add_subplot(nrow, ncol, k + 1)
        draw_shapes_plane(ax, shapes, "xz", legend=(k == 0), legend_loc="lower left")
        ax.plot(p[0], p[2], ls="none", marker="x", ms=7, color="k")
        label = "no viscosity" if m == "none" else f"viscosity model \"{m}\""
        setup_plane_axes(ax, "xz", limits, f"{label}\nfree end at t = {t:.3g} s: "
                         f"x = {p[0]:.3f} m, z = {p[2]:.3f} m")
    title = scene_title(base).split("\n")[0]
    fig.suptitle(f"{title}\nX-Z shapes per viscosity model (eta = "
                 f"{base.effects.viscosity.eta:.3g} Pa s where on)" if base.effects.viscosity else title,
                 fontsize=10)
    save_figure(fig, path, replaces)
    return ends
