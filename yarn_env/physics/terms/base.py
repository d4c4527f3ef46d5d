"""The interface every generalized force term implements."""
from __future__ import annotations

import numpy as np


class ForceTerm:
    """A generalized force ``Q(q, v, t)`` on the full coordinate vector.

    Subclasses set :attr:`name` and implement :meth:`add_force`; terms whose
    force depends on the state also implement :meth:`add_jacobian`.

    Attributes
    ----------
    name : str
        Short identifier (``"elastic"``, ``"gravity"``, ...).
    is_load : bool
        True for external loads that static load stepping scales.
    uses_velocity : bool
        True when the force depends on ``v`` (it then vanishes in statics).
    time_dependent : bool
        True when the term's compiled data depends on ``t`` (its slot's ``clock`` kernel
        sets it, :func:`yarn_env.physics.fused.fused_clock`).
    """

    name = "term"
    is_load = False
    uses_velocity = False
    time_dependent = False
    #: the term's compiled part, the name :func:`yarn_env.physics.fused.register_slot`
    #: returns, or None for a term that only has the Python methods below
    fused_slot = None

    def fused_data(self):
        """The term's part of :meth:`yarn_env.physics.fused.FusedTerms.data`: an instance of
        its slot's data class (a ``NamedTuple`` of the arrays and floats its kernels take)."""
        raise NotImplementedError

    def add_force(self, q: np.ndarray, v: np.ndarray, t: float, out: np.ndarray) -> None:
        """Add ``Q (n_dof,)`` [N, N m] at state ``q, v (n_dof,)``, time ``t`` [s] into ``out``."""
        raise NotImplementedError

    def add_jacobian(self, q, v, t, cq: float, cv: float, band) -> None:
        """Add ``-cq dQ/dq - cv dQ/dv`` on the free coordinates into ``band``
        (a :class:`~yarn_env.linalg.banded.BandMatrix`). Constant forces add nothing."""

    def potential_energy(self, q: np.ndarray) -> float:
        """Potential ``V`` with ``Q = -dV/dq`` for conservative terms [J]; 0 otherwise."""
        return 0.0

    def dissipation(self, q, v, t) -> float:
        """Power drawn from the yarn, ``-Q . v`` [W], for dissipative terms; 0 otherwise."""
        return 0.0
