"""numba's compile options, one definition for every compiled module of the package.

Read :mod:`yarn_env.physics.kernels` for why compiled code is split this way.
"""
CACHE = True
#: numba's error model for every kernel: a division by zero gives inf or nan (IEEE), as
#: in NumPy, instead of raising ``ZeroDivisionError`` out of compiled code; a degenerate
#: state (a rod's director along its tangent, two tangents opposite) then makes a
#: non-finite Newton correction, and the step is cut or the run ends in a typed error
#: (:class:`~yarn_env.errors.ConvergenceError`, :class:`~yarn_env.errors.BlowUpError`)
ERROR_MODEL = "numpy"
#: options of the kernels that Python calls
OUTER = {"cache": CACHE, "error_model": ERROR_MODEL}
#: options of the functions that only compiled code calls: no Python entry point
#: (calling one from Python crashes the interpreter)
INNER = {"cache": CACHE, "error_model": ERROR_MODEL, "no_cpython_wrapper": True,
         "no_cfunc_wrapper": True}
#: options of a helper that takes or returns many floats in tuples: inlined into its
#: caller's code before compilation, so that the tuples stay in registers and its loops
#: over fixed ranges unroll (see :mod:`yarn_env.physics.cable_point_kernels`); each
#: inlined call is compiled again, so only where LLVM would not inline the helper itself,
#: or for a thin wrapper (one level less of the call chain that LLVM re-optimizes)
INLINE = dict(INNER, inline="always")
