"""Typed errors raised by lqr_gym.

Every error for a bad *value* subclasses :class:`ValueError`, every error for a wrong *type* subclasses
:class:`TypeError`, and each names the argument it is about, so callers can both catch them generically and
read exactly what was wrong.
"""

from __future__ import annotations

__all__ = [
    "ArgumentTypeError",
    "ConvergenceError",
    "InvalidArgumentError",
    "LQRGymError",
    "NotStabilisableError",
    "NumericalAccuracyWarning",
    "NumericalOverflowError",
    "SolverError",
]


class LQRGymError(Exception):
    """Base class of every error lqr_gym raises on purpose."""


class InvalidArgumentError(LQRGymError, ValueError):
    """An argument has the right type but a bad value (shape, NaN, not PSD, ...).

    Parameters
    ----------
    argument
        Name of the offending argument, as the caller spelled it.
    message
        What was wrong with it.
    """

    def __init__(self, argument: str, message: str) -> None:
        self.argument = argument
        super().__init__(f"{argument}: {message}")


class ArgumentTypeError(LQRGymError, TypeError):
    """An argument has the wrong type."""

    def __init__(self, argument: str, message: str) -> None:
        self.argument = argument
        super().__init__(f"{argument}: {message}")


class NotStabilisableError(InvalidArgumentError):
    """An infinite-horizon solve was asked of a system with an unstable mode that ``B`` cannot reach.

    The finite-horizon solve of the same system is valid (notes §2.2, the broken-motor example).
    """

    def __init__(self, argument: str, message: str, eigenvalue: complex, left_eigenvector: object) -> None:
        self.eigenvalue = eigenvalue
        self.left_eigenvector = left_eigenvector
        super().__init__(argument, message)


class SolverError(LQRGymError, RuntimeError):
    """A solver could not produce a valid answer (e.g. a non-positive-definite ``Quu``)."""


class ConvergenceError(SolverError):
    """An iterative solver hit its iteration cap before reaching its tolerance."""


class NumericalOverflowError(SolverError, OverflowError):
    """A result exceeds the float64 range (about 1.8e308), so no finite answer can be returned.

    Raised instead of returning ``inf``/``NaN`` silently, e.g. when the optimal value of a long-horizon
    problem whose cost grows without bound passes 1e308, or when a matrix entry is so large that one
    Riccati step overflows. The message names the argument or time step responsible.
    """


class NumericalAccuracyWarning(UserWarning):
    """A result was returned although it misses the solver's accuracy target (an ill-conditioned problem).

    E.g. :func:`lqr_gym.solvers.solve_dare` when no method, even with Newton refinement, reaches a relative
    residual of 1e-10: the message states the residual that was reached.
    """
