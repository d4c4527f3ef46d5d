"""What a bobbin has wound: turns, their axial spacing, and the yarn's tension.

The yarn's centre line is sampled at fixed material points, from the end the bobbin holds
along the yarn. A point is *on* the bobbin while its distance to the bobbin's axis is at
most ``R + r (1 + lay_tolerance)`` (``R`` the bobbin's radius, ``r`` the yarn's); the
*wound run* is the points on the bobbin from the held end up to the first that is not. Its
angle about the axis, unwrapped along the run, gives the turns (the run reaches a little
past the lay point, where the free span is still within the tolerance: ``arctan(s /
(R + r)) / 2 pi`` turns with ``s^2 = reach^2 - (R + r)^2``, 0.047 turns for the paper's
yarn on a 15 mm bobbin at the default tolerance); its axial coordinate ``h``
as a function of that angle gives the advance per turn, ``|h(theta + 2 pi) - h(theta)|``,
whose least value over the run says whether turns lie on each other (crossing) or side by
side. The tension is the elastic one, ``E_L A e11`` with the Green-Lagrange strain ``e11 =
(|r_x|^2 - 1) / 2`` (the paper's eq. 25; the viscous part is left out), its mean over the
free span (the points past the wound run): the span is straight and its tension nearly
uniform, and largest there (friction on the bobbin lowers it along the wound run, the
capstan law). Its pointwise largest value is not a result: on the bobbin and next to the lay
point an element that spans a large angle of it carries a strain of its own shape functions
(16 elements of 25 mm on a 15 mm bobbin: 8 N where the span holds 1.5 N), and a node's
strain spikes in the start's transient (87 N at 16 elements, 38 N at 32, against a span
strained 0.6 %, 0.5 N).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["WindingMeasure", "WindingState"]

#: material points per element at which the centre line is sampled
SAMPLES_PER_ELEMENT = 16


@dataclass(frozen=True)
class WindingState:
    """What the bobbin holds at one instant.

    Attributes
    ----------
    turns : float [-], the wound run's turns about the axis
    wound_length : float [m], the run's length of unstretched yarn
    min_advance : float [m], the least axial advance per turn over the run (inf below one
        turn)
    axial_range : (2,) [m], the run's lowest and highest axial coordinate from the bobbin's
        centre
    within_length : bool, every point of the run within the bobbin's length (less the yarn's
        radius at each end)
    tension : float [N], the mean elastic tension over the free span
    """

    turns: float
    wound_length: float
    min_advance: float
    axial_range: tuple
    within_length: bool
    tension: float


class WindingMeasure:
    """The :class:`WindingState` of a model's states (module docstring).

    Parameters
    ----------
    model : :class:`~yarn_env.physics.model.Model`
    bobbin : :class:`~yarn_env.bodies.spec.BodySpec`, a cylinder (its ``velocity``
        moves its axis)
    held : ``"start"`` or ``"end"``, the end the bobbin holds
    lay_tolerance : float [-] (:class:`~yarn_env.scene.task_spec.WindingSpec`)
    """

    def __init__(self, model, bobbin, held: str, lay_tolerance: float = 2.0):
        yarn = model.scene.yarn
        length = yarn.length
        n = model.n_el * SAMPLES_PER_ELEMENT + 1
        s = np.linspace(0.0, length, n)
        if held == "end":
            s = s[::-1].copy()
        self.s = s
        self.W = np.ascontiguousarray(model.material_map(s))
        self.Wx = np.ascontiguousarray(model.material_map(s, slope=True))
        self.n_centre = model.n_centre
        self.axis = np.asarray(bobbin.axis, dtype=float)
        self.centre = np.asarray(bobbin.center, dtype=float)
        self.velocity = np.asarray(bobbin.velocity, dtype=float)
        e1 = np.cross(self.axis, [1.0, 0.0, 0.0])
        if np.linalg.norm(e1) < 0.5:
            e1 = np.cross(self.axis, [0.0, 1.0, 0.0])
        self.e1 = e1 / np.linalg.norm(e1)
        self.e2 = np.cross(self.axis, self.e1)
        r = 0.5 * yarn.diameter
        self.radius, self.yarn_radius = float(bobbin.radius), r
        self.half_length = 0.5 * float(bobbin.length)
        self.reach = self.radius + r * (1.0 + lay_tolerance)
        self.EA = yarn.E_L * math.pi * r * r

    def points(self, q) -> np.ndarray:
        """The sampled centre line ``(n, 3)`` [m], from the held end."""
        return self.W @ q[:self.n_centre].reshape(-1, 3)

    def _run(self, q, t: float):
        """``(h (n,), radial (n, 3), n_on)``: the axial coordinates and radial offsets of the
        samples from the bobbin's axis at time ``t`` [s], and the wound run's length."""
        d = self.points(q) - (self.centre + self.velocity * t)
        h = d @ self.axis
        radial = d - np.outer(h, self.axis)
        rho = np.linalg.norm(radial, axis=1)
        off = np.flatnonzero(rho > self.reach)
        return h, radial, int(off[0]) if off.size else rho.size

    def _span_tension(self, q, n_on: int) -> float:
        if n_on >= self.s.size:
            return 0.0
        rx = self.Wx[n_on:] @ q[:self.n_centre].reshape(-1, 3)
        e11 = 0.5 * (np.einsum("ij,ij->i", rx, rx) - 1.0)
        return float(self.EA * max(e11.mean(), 0.0))

    def tension(self, q, t: float) -> float:
        """The mean elastic tension over the free span [N] (module docstring)."""
        return self._span_tension(q, self._run(q, t)[2])

    def __call__(self, q, t: float) -> WindingState:
        """The state of ``q (n_dof,)`` at time ``t`` [s] (the bobbin's axis moved by
        ``velocity t``)."""
        h, radial, n_on = self._run(q, t)
        tension = self._span_tension(q, n_on)
        if n_on < 2:
            return WindingState(0.0, 0.0, math.inf, (float(h[0]), float(h[0])),
                                bool(abs(h[0]) <= self.half_length), tension)
        theta = np.unwrap(np.arctan2(radial[:n_on] @ self.e2, radial[:n_on] @ self.e1))
        phi = np.maximum.accumulate(np.abs(theta - theta[0]))     # wound angle, monotonic
        run_h = h[:n_on]
        turns = float(phi[-1] / (2.0 * math.pi))
        advance = math.inf
        later = phi + 2.0 * math.pi <= phi[-1]
        if later.any():
            h_next = np.interp(phi[later] + 2.0 * math.pi, phi, run_h)
            advance = float(np.abs(h_next - run_h[later]).min())
        inside = bool(np.all(np.abs(run_h) <= self.half_length - self.yarn_radius))
        return WindingState(turns, float(abs(self.s[n_on - 1] - self.s[0])), advance,
                            (float(run_h.min()), float(run_h.max())), inside, tension)
