"""Lazy heavy imports: ``numba.njit`` kernels compiled on first call, and ``scipy.linalg.lapack`` routines.

numba is imported, and the kernels loaded from the disk cache, on a kernel's first call.

Importing numba costs ~0.2–0.25 s and loading the cached kernels of a module ~0.1–0.3 s more — a large share of
a command such as ``lqr-gym solve``, whose small problem needs no compiled code (see
:func:`lqr_gym.solvers.backward_pass`). So the kernel modules (:mod:`lqr_gym.riccati_kernel`,
:mod:`lqr_gym.fast_ilqr`, :mod:`lqr_gym.dynamics.kernels`) decorate their functions with :func:`njit` from here
instead of ``numba.njit``: the decorator records the plain Python function and returns a :class:`LazyKernel`.

On the first call of any kernel of a module, :func:`materialise` imports numba, wraps every kernel of that
module in a real ``numba.njit`` dispatcher (same options, so the on-disk cache is the same) and rebinds the
module's globals to the dispatchers — including kernels the module imported from another kernel module — so
that numba, compiling a kernel, finds dispatchers (not proxies) for the kernels it calls. The names other
``lqr_gym`` modules imported are rebound as well; a reference kept elsewhere still works (the proxy's call
forwards to the dispatcher, one extra Python call).

The math lives in the decorated functions, untouched; only *when* numba sees them changes.

:class:`Lapack` defers ``import scipy.linalg`` (~0.2 s) in the same way, to the first call of a routine.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from typing import Any, TypeVar, cast

__all__ = ["Lapack", "LazyKernel", "is_loaded", "materialise", "njit"]

F = TypeVar("F", bound=Callable[..., Any])

_lock = threading.RLock()
_loaded_modules: set[str] = set()


class LazyKernel:
    """A kernel not compiled yet: the Python function and the ``numba.njit`` options it will be compiled with."""

    def __init__(self, py_func: Callable[..., Any], options: dict[str, Any]) -> None:
        self.py_func = py_func
        self.options = options
        self._dispatcher: Any = None
        self.__wrapped__ = py_func
        self.__name__ = py_func.__name__
        self.__qualname__ = py_func.__qualname__
        self.__doc__ = py_func.__doc__

    @property
    def dispatcher(self) -> Any:
        """The ``numba`` dispatcher (its module is materialised on first access)."""
        if self._dispatcher is None:
            materialise(self.py_func.__module__)
        return self._dispatcher

    def __call__(self, *args: Any) -> Any:
        dispatcher = self._dispatcher
        if dispatcher is None:
            dispatcher = self.dispatcher
        return dispatcher(*args)

    def __repr__(self) -> str:
        state = "loaded" if self._dispatcher is not None else "not loaded"
        return f"<LazyKernel {self.py_func.__module__}.{self.__qualname__} ({state})>"


def njit(**options: Any) -> Callable[[F], F]:
    """``numba.njit(**options)``, deferred to the first call (see the module docstring)."""

    def wrap(func: F) -> F:
        return cast(F, LazyKernel(func, dict(options)))

    return wrap


def materialise(module_name: str) -> None:
    """Give every :class:`LazyKernel` of ``module_name`` its dispatcher and rebind the module's globals to them.

    Kernels the module imported from another kernel module are materialised (in their own module) first.
    """
    with _lock:
        if module_name in _loaded_modules:
            return
        import numba

        namespace = vars(sys.modules[module_name])
        for name, value in list(namespace.items()):
            if not isinstance(value, LazyKernel):
                continue
            home = value.py_func.__module__
            if home != module_name:
                materialise(home)
            elif value._dispatcher is None:
                value._dispatcher = numba.njit(**value.options)(value.py_func)
            namespace[name] = value._dispatcher
        _loaded_modules.add(module_name)
        # modules that imported a kernel by name (``from lqr_gym.dynamics.kernels import model_step``) get the
        # dispatcher too, so their calls in iLQR's inner loop skip the proxy (its cost: scripts/bench_ilqr.py)
        for other_name, other in list(sys.modules.items()):
            if other is None or not (other_name == "lqr_gym" or other_name.startswith("lqr_gym.")):
                continue
            other_ns = vars(other)
            for name, value in list(other_ns.items()):
                if isinstance(value, LazyKernel) and value._dispatcher is not None:
                    other_ns[name] = value._dispatcher


def is_loaded(module_name: str) -> bool:
    """Whether the kernels of ``module_name`` have been handed to numba (numba is then imported)."""
    return module_name in _loaded_modules


class Lapack:
    """A ``scipy.linalg.lapack`` routine (``Lapack("dposv")``), looked up on its first call.

    Importing scipy.linalg costs ~0.2 s, which a small problem's solve (``m = 1``: no LAPACK call at all)
    need not pay.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self._routine: Callable[..., Any] | None = None

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        if self._routine is None:
            import scipy.linalg.lapack

            self._routine = getattr(scipy.linalg.lapack, self.name)
        return self._routine(*args, **kwargs)

    def __repr__(self) -> str:
        return f"<Lapack {self.name} ({'loaded' if self._routine is not None else 'not loaded'})>"
