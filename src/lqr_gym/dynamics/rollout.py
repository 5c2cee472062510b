"""The one rollout of lqr_gym: a model simulated under an affine feedback law, for a batch of starts.

``u_t = clip(K_t x_t + b_t, lower, upper)``, ``x_{t+1} = f(x_t, u_t)`` (notes §2.4, step 5). Every
simulation in the package goes through :func:`simulate`: :meth:`DynamicsModel.rollout` (open loop,
``K = 0``), iLQR's forward pass and line search (:func:`lqr_gym.optimizers.closed_loop_rollout`, one batch
entry per step size), the warm start of a replan (:func:`lqr_gym.optimizers.policy_rollout`, used by MPC).

Built-in models run the compiled kernel :func:`lqr_gym.dynamics.kernels.rollout_many`; any other model
(plain Python, NumPy, torch behind a NumPy ``step``) runs the same loop in Python, one batched
``model.step`` per time step — the same answer, just slower.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from lqr_gym.dynamics.base import DynamicsModel
from lqr_gym.dynamics.kernels import rollout_many
from lqr_gym.errors import InvalidArgumentError

__all__ = ["simulate"]

FloatArray = NDArray[np.float64]


def simulate(
    model: DynamicsModel,
    x0: FloatArray,
    KT: FloatArray | None,
    b: FloatArray,
    lower: FloatArray | None = None,
    upper: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Simulate ``u_t = clip(K_t x_t + b_t)``, ``x_{t+1} = f(x_t, u_t)`` for ``N`` starts at once.

    Parameters
    ----------
    model
        The dynamics.
    x0
        ``(N, n)`` initial states.
    KT
        ``(T, n, m)`` transposed feedback gains ``K_tᵀ`` shared by the batch, or ``None`` (open loop).
    b
        ``(T, N, m)`` feedforward terms (the controls themselves when ``KT`` is ``None``).
    lower, upper
        ``(m,)`` control limits (``None``: unbounded).

    Returns
    -------
    Xs, Us
        ``(T+1, N, n)`` states and ``(T, N, m)`` applied controls. Not checked for NaN/inf: a diverged
        rollout is the caller's to reject. A model that raises :class:`InvalidArgumentError` (e.g. a
        :class:`~lqr_gym.dynamics.FunctionDynamics` refusing a NaN) raises it here, argument ``"step"``,
        with the time step named.
    """
    T, N, m = b.shape
    n = x0.shape[1]
    kernel = model.kernel()
    if kernel is not None:
        kind, params = kernel
        lo = np.full(m, -np.inf) if lower is None else np.ascontiguousarray(lower, dtype=np.float64)
        hi = np.full(m, np.inf) if upper is None else np.ascontiguousarray(upper, dtype=np.float64)
        Kc = np.zeros((T, n, m)) if KT is None else np.ascontiguousarray(KT, dtype=np.float64)
        Xs = np.empty((T + 1, N, n))
        Us = np.empty((T, N, m))
        rollout_many(kind, params, np.ascontiguousarray(x0, dtype=np.float64), Kc,
                     np.ascontiguousarray(b, dtype=np.float64), lo, hi, Xs, Us)
        return Xs, Us
    Xs = np.empty((T + 1, N, n))
    Us = np.empty((T, N, m))
    x = np.array(x0, dtype=np.float64)
    Xs[0] = x
    step = model.step
    for t in range(T):
        u = b[t].copy() if KT is None else x.dot(KT[t]) + b[t]
        if upper is not None:
            np.minimum(u, upper, out=u)
        if lower is not None:
            np.maximum(u, lower, out=u)
        Us[t] = u
        try:
            x = np.asarray(step(x, u), dtype=np.float64)
        except InvalidArgumentError as exc:  # name the time step of a user model's refusal
            detail = str(exc).removeprefix(f"{exc.argument}: ").replace(" at time step t=0", "")
            raise InvalidArgumentError("step", f"rollout failed at time step t={t}: {detail}") from None
        Xs[t + 1] = x
    return Xs, Us
