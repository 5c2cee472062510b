"""The interface every dynamics model implements, and small helpers shared by the models.

A :class:`DynamicsModel` is a discrete-time system ``x_{t+1} = f(x_t, u_t)`` with its analytic first and
second derivatives: the ``A_t, B_t`` of the linearisation step of iLQR (notes §2.4, step 2) and the
second-order terms DDP adds (notes §2.5).
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lqr_gym.errors import InvalidArgumentError, LQRGymError, ModelSerializationError

__all__ = ["DynamicsModel", "FloatArray", "model_class", "model_key", "registered_models", "wrap_angle"]

FloatArray = NDArray[np.float64]
_M = TypeVar("_M", bound="DynamicsModel")

_REGISTRY: dict[str, type[DynamicsModel]] = {}
"""Every :class:`DynamicsModel` subclass defined so far, by :func:`model_key` (filled by ``__init_subclass__``)."""

_LEGACY_NAMES = {"PendulumModel": "lqr_gym.dynamics.pendulum:PendulumModel",
                 "CartPoleModel": "lqr_gym.dynamics.cartpole:CartPoleModel"}
"""Bare class names that agent files written before the registry existed use for the built-in models."""


def model_key(cls: type[DynamicsModel]) -> str:
    """The name an agent file records for a model class: ``"module:QualifiedName"``."""
    return f"{cls.__module__}:{cls.__qualname__}"


def model_class(key: str) -> type[DynamicsModel]:
    """The registered model class named ``key`` (a :func:`model_key`, or a legacy bare built-in name).

    Only classes already defined (imported) are known; nothing is imported from the name.

    Raises
    ------
    ModelSerializationError
        Naming ``model``, if no such class is registered.
    """
    cls = _REGISTRY.get(_LEGACY_NAMES.get(key, key)) if isinstance(key, str) else None
    if cls is None:
        raise ModelSerializationError(
            "model", f"unknown model class {key!r}: no DynamicsModel subclass of that name is defined (import "
            "the module that defines it before loading)"
        )
    return cls


def registered_models() -> dict[str, type[DynamicsModel]]:
    """A copy of the registry: every defined :class:`DynamicsModel` subclass by :func:`model_key`."""
    return dict(_REGISTRY)


def wrap_angle(theta: ArrayLike) -> FloatArray:
    """Wrap angles to the half-open interval ``(−π, π]`` (so ``π ↦ π`` and ``−π ↦ π``).

    Angles already in the interval are returned unchanged (bit for bit).
    """
    th = np.asarray(theta, dtype=np.float64)
    inside = (th > -np.pi) & (th <= np.pi)
    return np.where(inside, th, np.pi - np.mod(np.pi - th, 2.0 * np.pi))



class DynamicsModel(ABC):
    """A discrete-time dynamics model ``x' = f(x, u)`` with analytic derivatives.

    Attributes
    ----------
    n
        State dimension.
    m
        Control dimension.
    dt
        Time step Δt of the discretisation, in seconds.

    Notes
    -----
    Subclasses implement :meth:`step`, :meth:`jacobians` and :meth:`hessians`; :meth:`rollout` is shared.
    Everything is float64. ``step`` does not check for NaN (it is called in inner loops): NaN in gives NaN
    out. Shapes are checked.
    """

    n: int
    m: int
    dt: float

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Register every subclass by :func:`model_key`, so agent files can name it (a redefinition replaces)."""
        super().__init_subclass__(**kwargs)
        _REGISTRY[model_key(cls)] = cls

    # ------------------------------------------------------------------ serialisation
    def params(self) -> dict[str, Any]:
        """The JSON-safe constructor arguments that rebuild this model: ``type(self).from_params(self.params())``.

        Agent files store them (with :func:`model_key`), so a loaded iLQR agent keeps its model (and MPC).
        A new model implements this (and :meth:`from_params` if its constructor does not take the returned
        keys); the default refuses.

        Raises
        ------
        ModelSerializationError
            If the model does not implement it (e.g. :class:`~lqr_gym.dynamics.linearize.FunctionDynamics`,
            which wraps arbitrary code).
        """
        raise ModelSerializationError(
            "model", f"{type(self).__name__} cannot be saved: it does not implement params() -> dict (the "
            "JSON-safe constructor arguments; see CONTRIBUTING.md, 'A new nonlinear model')"
        )

    @classmethod
    def from_params(cls: type[_M], params: Mapping[str, Any]) -> _M:
        """Rebuild a model from :meth:`params` (default: ``cls(**params)``; the constructor checks the values).

        Raises
        ------
        ModelSerializationError
            If ``params`` is not a mapping with string keys, or the constructor does not take those keys.
        InvalidArgumentError, ArgumentTypeError
            From the constructor, for bad values.
        """
        if not isinstance(params, Mapping) or not all(isinstance(key, str) for key in params):
            raise ModelSerializationError("params", f"expected a dict with string keys, got {params!r}")
        try:
            return cls(**params)
        except TypeError as exc:
            if isinstance(exc, LQRGymError):
                raise
            raise ModelSerializationError("params", f"{cls.__name__} does not take {sorted(params)}: {exc}") from None

    def to_json(self) -> dict[str, Any]:
        """``{"class": model_key, "params": params()}``, checked to be JSON-safe (finite numbers only).

        Raises
        ------
        ModelSerializationError
            If the model cannot be serialised (see :meth:`params`) or its parameters are not JSON-safe.
        """
        params = self.params()
        try:
            json.dumps(params, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise ModelSerializationError(
                "model", f"{type(self).__name__}.params() is not JSON-safe (finite numbers, lists, strings): {exc}"
            ) from None
        return {"class": model_key(type(self)), "params": params}

    @staticmethod
    def from_json(spec: Any) -> DynamicsModel:
        """The model :meth:`to_json` described (its class must be registered, i.e. defined).

        Raises
        ------
        ModelSerializationError
            If ``spec`` is malformed or names an unknown class.
        """
        if not isinstance(spec, Mapping) or set(spec) != {"class", "params"}:
            raise ModelSerializationError("model", f"malformed model specification {spec!r}")
        return model_class(spec["class"]).from_params(spec["params"])

    _kernel_kind: int | None = None
    """Id of the compiled kernel (:mod:`lqr_gym.dynamics.kernels`) of a built-in model, else ``None``."""

    # ------------------------------------------------------------------ compiled kernel
    def _kernel_params(self) -> FloatArray:  # pragma: no cover - only models with a kernel define it
        raise NotImplementedError

    def _kernel_owner(self) -> type[DynamicsModel] | None:
        """The built-in class whose kernel this model's dynamics are, if the dynamics are not overridden."""
        for cls in type(self).__mro__:
            if "_kernel_kind" in vars(cls) and vars(cls)["_kernel_kind"] is not None:
                return cls
        return None

    def _kernel_step(self, kind: int, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """:meth:`step` of a built-in model through its compiled kernel, any batch shape."""
        from lqr_gym.dynamics.kernels import model_step, step_many

        if (type(x) is np.ndarray and type(u) is np.ndarray and x.shape == (self.n,) and u.shape == (self.m,)
                and x.dtype == np.float64 and u.dtype == np.float64 and x.flags.c_contiguous
                and u.flags.c_contiguous):  # one state (an env step): no batch handling
            out1 = np.empty(self.n)
            model_step(kind, x, u, self._kernel_params(), out1)
            return out1
        xa, ua = self._xu(x, u)
        lead = xa.shape[:-1]
        X = np.ascontiguousarray(xa.reshape(-1, self.n))
        out = np.empty_like(X)
        step_many(kind, self._kernel_params(), X, np.ascontiguousarray(ua.reshape(-1, self.m)), out)
        return out.reshape(*lead, self.n)

    def _kernel_jacobians(self, kind: int, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """:meth:`jacobians` of a built-in model through its compiled kernel, any batch shape."""
        from lqr_gym.dynamics.kernels import jacobians_many

        xa, ua = self._xu(x, u)
        lead = xa.shape[:-1]
        X = np.ascontiguousarray(xa.reshape(-1, self.n))
        A = np.empty((X.shape[0], self.n, self.n))
        B = np.empty((X.shape[0], self.n, self.m))
        jacobians_many(kind, self._kernel_params(), X, np.ascontiguousarray(ua.reshape(-1, self.m)), A, B)
        return A.reshape(*lead, self.n, self.n), B.reshape(*lead, self.n, self.m)

    def kernel(self) -> tuple[int, FloatArray] | None:
        """``(kind, params)`` of the compiled kernel that computes :meth:`step` and :meth:`jacobians`, or
        ``None`` (a user model: the plain-Python path is used everywhere).

        A subclass of a built-in model that overrides ``step`` or ``jacobians`` changes the physics, so it
        gets no kernel: the compiled path can never silently disagree with the model's own methods.
        """
        owner = self._kernel_owner()
        if owner is None:
            return None
        cls = type(self)
        if cls.step is not owner.step or cls.jacobians is not owner.jacobians:
            return None
        kind = owner._kernel_kind
        assert kind is not None
        return kind, self._kernel_params()

    # ------------------------------------------------------------------ helpers for subclasses
    def _xu(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``x, u`` as float64 arrays with trailing sizes ``n`` and ``m`` (leading dims broadcast)."""
        xa = np.asarray(x, dtype=np.float64)
        ua = np.asarray(u, dtype=np.float64)
        if xa.ndim == 0 or xa.shape[-1] != self.n:
            raise InvalidArgumentError("x", f"expected shape (..., {self.n}), got {xa.shape}")
        if ua.ndim == 0 or ua.shape[-1] != self.m:
            raise InvalidArgumentError("u", f"expected shape (..., {self.m}), got {ua.shape}")
        try:
            lead = np.broadcast_shapes(xa.shape[:-1], ua.shape[:-1])
        except ValueError:
            raise InvalidArgumentError(
                "x, u", f"leading dimensions do not broadcast: {xa.shape} and {ua.shape}"
            ) from None
        return (np.broadcast_to(xa, (*lead, self.n)), np.broadcast_to(ua, (*lead, self.m)))

    # ------------------------------------------------------------------ interface
    @abstractmethod
    def step(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """Next state ``f(x, u)``.

        Parameters
        ----------
        x
            States, shape ``(..., n)``.
        u
            Controls, shape ``(..., m)``; leading dimensions broadcast against those of ``x``.

        Returns
        -------
        numpy.ndarray
            Next states, shape ``(..., n)``, float64.
        """

    @abstractmethod
    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Analytic Jacobians ``A = ∂f/∂x``, ``B = ∂f/∂u`` (notes §2.4, step 2).

        Parameters
        ----------
        x
            States, shape ``(T, n)`` (any leading dimensions work).
        u
            Controls, shape ``(T, m)``.

        Returns
        -------
        A, B
            ``(T, n, n)`` with ``A[t, i, a] = ∂f_i/∂x_a`` and ``(T, n, m)`` with ``B[t, i, b] = ∂f_i/∂u_b``.
        """

    @abstractmethod
    def hessians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Analytic second derivatives of every output component (the extra terms of DDP, notes §2.5).

        Returns
        -------
        fxx, fxu, fuu
            ``(T, n, n, n)`` with ``fxx[t, i, a, b] = ∂²f_i/∂x_a∂x_b``, ``(T, n, n, m)`` with
            ``fxu[t, i, a, b] = ∂²f_i/∂x_a∂u_b`` and ``(T, n, m, m)`` with
            ``fuu[t, i, a, b] = ∂²f_i/∂u_a∂u_b``.
        """

    def rollout(self, x0: ArrayLike, U: ArrayLike) -> FloatArray:
        """Simulate ``x_{t+1} = f(x_t, u_t)`` from ``x0`` under the open-loop controls ``U``.

        Parameters
        ----------
        x0
            Initial state ``(n,)`` (or a batch ``(..., n)``).
        U
            Controls ``(T, m)`` (or ``(T, ..., m)`` for a batch).

        Returns
        -------
        numpy.ndarray
            States ``X`` of shape ``(T+1, n)`` (``(T+1, ..., n)``) with ``X[0] = x0``.
        """
        from lqr_gym.dynamics.rollout import simulate

        x = np.asarray(x0, dtype=np.float64)
        Ua = np.asarray(U, dtype=np.float64)
        if x.ndim == 0 or x.shape[-1] != self.n:
            raise InvalidArgumentError("x0", f"expected shape ({self.n},), got {x.shape}")
        if Ua.ndim < 2 or Ua.shape[-1] != self.m:
            raise InvalidArgumentError("U", f"expected shape (T, {self.m}), got {Ua.shape}")
        try:
            lead = np.broadcast_shapes(x.shape[:-1], Ua.shape[1:-1])
        except ValueError:
            raise InvalidArgumentError(
                "x0, U", f"batch dimensions do not broadcast: {x.shape} and {Ua.shape}"
            ) from None
        T = Ua.shape[0]
        x_flat = np.broadcast_to(x, (*lead, self.n)).reshape(-1, self.n)
        U_flat = np.broadcast_to(Ua, (T, *lead, self.m)).reshape(T, -1, self.m)
        X, _ = simulate(self, x_flat, None, U_flat)
        return X.reshape(T + 1, *lead, self.n)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n={self.n}, m={self.m}, dt={self.dt})"
