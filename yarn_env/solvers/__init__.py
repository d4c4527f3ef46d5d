"""Time integrators: separate objects that step a model's state.

The model never knows which integrator drives it. Each integrator declares
its order of accuracy and advances a :class:`~yarn_env.physics.model.State` to a
target time with :meth:`advance`.
"""
from .base import Integrator, check_finite
from .generalized_alpha import GeneralizedAlpha
from .rk45 import RK45


def make_integrator(solver):
    """The integrator a :class:`~yarn_env.scene.SolverSpec` asks for."""
    if solver.integrator == "rk45":
        return RK45(rtol=solver.rtol, atol=solver.atol, max_step=solver.dt)
    return GeneralizedAlpha(dt=solver.dt, rho_inf=solver.rho_inf, newton_tol=solver.newton_tol,
                            max_iter=solver.newton_max_iter, jacobian_reuse=solver.jacobian_reuse)


__all__ = ["Integrator", "GeneralizedAlpha", "RK45", "make_integrator", "check_finite"]
