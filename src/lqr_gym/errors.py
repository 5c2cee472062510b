"""Typed errors raised by lqr_gym.

Every error for a bad *value* subclasses :class:`ValueError`, every error for a wrong *type* subclasses
:class:`TypeError`, and each names the argument it is about, so callers can both catch them generically and
read exactly what was wrong.

Every class survives being rebuilt from its message, as ``type(e)(str(e))``, :mod:`copy`, :mod:`pickle`
(e.g. across a ``SubprocVecEnv`` or a process pool) and Gymnasium's ``make`` (which re-raises a constructor's
``TypeError`` as ``type(e)(f"{e} was raised from the environment creator ...")``) all do: the one-argument
form takes a whole message, keeps it unchanged, and recovers :attr:`~InvalidArgumentError.argument` from its
``"argument: "`` prefix.
"""

from __future__ import annotations

__all__ = [
    "ArgumentTypeError",
    "ConvergenceError",
    "InvalidArgumentError",
    "LQRGymError",
    "ModelSerializationError",
    "NotStabilisableError",
    "NumericalAccuracyWarning",
    "NumericalOverflowError",
    "SolverError",
    "StatelessPredictWarning",
]


class LQRGymError(Exception):
    """Base class of every error lqr_gym raises on purpose."""


def _compose(argument: str, message: str | None) -> tuple[str, str]:
    """``(argument, full message)`` from the two-argument form, or from a whole message (``message=None``).

    A whole message written by the two-argument form starts with ``"argument: "``; anything else keeps
    the message as it is and has ``argument == ""``.
    """
    if message is not None:
        return str(argument), f"{argument}: {message}"
    text = str(argument)
    head, sep, _ = text.partition(": ")
    return (head if sep and head and "\n" not in head else ""), text


class InvalidArgumentError(LQRGymError, ValueError):
    """An argument has the right type but a bad value (shape, NaN, not PSD, ...).

    Parameters
    ----------
    argument
        Name of the offending argument, as the caller spelled it. Called with this one argument only, it
        is taken as a whole message ``"argument: what was wrong"`` (the form ``str(error)`` has).
    message
        What was wrong with it.

    Attributes
    ----------
    argument : str
        The argument's name (``""`` if rebuilt from a message without an ``"argument: "`` prefix).
    """

    def __init__(self, argument: str, message: str | None = None) -> None:
        self.argument, text = _compose(argument, message)
        super().__init__(text)


class ArgumentTypeError(LQRGymError, TypeError):
    """An argument has the wrong type (same signature and attributes as :class:`InvalidArgumentError`)."""

    def __init__(self, argument: str, message: str | None = None) -> None:
        self.argument, text = _compose(argument, message)
        super().__init__(text)


class NotStabilisableError(InvalidArgumentError):
    """An infinite-horizon solve was asked of a system with an unstable mode that ``B`` cannot reach.

    The finite-horizon solve of the same system is valid (notes §2.2, the broken-motor example).

    Attributes
    ----------
    eigenvalue
        The unreachable unstable eigenvalue of ``A`` (``None`` when rebuilt from a message alone).
    left_eigenvector
        Its left eigenvector ``w`` (``wᵀA = λwᵀ``, ``wᵀB = 0``), or ``None``.
    """

    def __init__(
        self, argument: str, message: str | None = None, eigenvalue: complex | None = None,
        left_eigenvector: object = None,
    ) -> None:
        self.eigenvalue = eigenvalue
        self.left_eigenvector = left_eigenvector
        super().__init__(argument, message)


class ModelSerializationError(InvalidArgumentError):
    """A dynamics model cannot be written to, or rebuilt from, an agent file.

    Raised by ``save()`` for a model that does not implement
    :meth:`~lqr_gym.dynamics.base.DynamicsModel.params` (rather than dropping it, which would turn MPC off
    after ``load``), and by ``load()`` for a file naming a model class that is not registered (see
    :func:`lqr_gym.dynamics.base.model_class`) or whose parameters the class refuses.
    """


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


class StatelessPredictWarning(UserWarning):
    """A time-varying agent's ``predict`` was called again with ``state=None``: it acted as at ``t = 0`` again.

    SB3's ``predict(obs)`` without a state means "the first step", so a loop that never passes the returned
    state back applies the first gain ``K_0`` at every step and scores the wrong policy without any error.
    Issued once per agent, on the second consecutive call without ``state`` and ``episode_start``. Pass the
    state ``predict`` returns (as ``evaluate_policy`` and :func:`lqr_gym.evaluation.evaluate` do), or
    ``agent.initial_state(n_envs)`` to ask for ``t = 0`` explicitly.
    """
