"""A frame of the winding environment: the bobbin and the yarn seen along the bobbin's axis
and across it (matplotlib, off screen)."""
from __future__ import annotations

import numpy as np

__all__ = ["draw"]

#: frame size [px]
WIDTH, HEIGHT = 800, 400


def draw(env) -> np.ndarray:
    """The frame ``(HEIGHT, WIDTH, 3)`` uint8 of ``env``'s current state."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    m, b = env.measure, env.bobbin
    centre = np.asarray(b.center) + np.asarray(b.velocity) * env.state.t
    d = env.yarn_points - centre
    u, w, h = d @ m.e1, d @ m.e2, d @ m.axis
    fig = Figure(figsize=(WIDTH / 100, HEIGHT / 100), dpi=100)
    FigureCanvasAgg(fig)
    whole, top, side = (fig.add_subplot(1, 3, k) for k in (1, 2, 3))
    a = np.linspace(0, 2 * np.pi, 200)
    R, half = b.radius * 1e3, m.half_length * 1e3
    zoom = 2.0 * R
    for ax in (whole, top):
        ax.fill(R * np.cos(a), R * np.sin(a), color="0.85")
        ax.plot(u * 1e3, w * 1e3, "b-", lw=1.2)
        ax.plot(u[-1] * 1e3, w[-1] * 1e3, "ro", ms=5)
        ax.set_aspect("equal")
    whole.set_title("along the axis [mm]", fontsize=9)
    top.set_xlim(-zoom, zoom)
    top.set_ylim(-zoom, zoom)
    top.set_title("the bobbin, along its axis", fontsize=9)
    side.fill([-R, R, R, -R], [-half, -half, half, half], color="0.85")
    front = w <= 0.0                                   # the yarn on the near side
    side.plot(np.where(front, u, np.nan) * 1e3, h * 1e3, "b-", lw=1.0)
    side.plot(np.where(front, np.nan, u) * 1e3, h * 1e3, "b:", lw=0.8)
    side.set_xlim(-zoom, zoom)
    side.set_ylim(-half - 5, half + 5)
    side.set_aspect("equal")
    side.set_title("across it (dotted: far side)", fontsize=9)
    wound = env._wound
    fig.suptitle(f"{env.scene.name}  t = {env.state.t:.2f} s  turns {wound.turns:.2f}  "
                 f"tension {wound.tension:.2f} N", fontsize=10)
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
