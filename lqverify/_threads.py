"""BLAS thread limits chosen by problem size.

OpenBLAS (numpy's and scipy's BLAS here) starts as many threads as there
are cores and lets them spin while waiting for work.  On a machine whose
cores are busy with another process that costs far more than it gains
for the matrix sizes of most games: ``lqverify solve`` on a d = 100 game
took 0.76 s with one BLAS thread and 10.7 s with the default on a loaded
2-core machine.  So lqverify's numerical entry points run with **one BLAS
thread for d < MULTITHREAD_MIN_D** and leave the library's own setting
for larger problems, where the work per synchronization is large enough
for threads to pay.  Below ``SMALL_D`` nothing is changed at all: BLAS
does not thread such small products anyway, and the limit itself would
cost more than the solve.

The limits are set with ``threadpoolctl`` (the library scikit-learn uses
for the same purpose) rather than by environment variables, because the
latter only act before numpy is imported and would also slow down a
user's own large computations.  A user who wants other limits can wrap
calls in ``threadpoolctl.threadpool_limits`` themselves; lqverify's limit
applies only inside its own calls and is undone on return.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

__all__ = ["blas_threads_for", "limit_blas_by_size", "single_blas_thread", "SMALL_D",
           "MULTITHREAD_MIN_D"]

#: Below this state dimension no limit is set (BLAS runs single-threaded).
SMALL_D = 48
#: From this state dimension on the BLAS library's own thread count is used.
MULTITHREAD_MIN_D = 256

_state = threading.local()
_controller: Any = None


def _load_blas() -> None:
    """Load every BLAS lqverify calls (numpy's, and scipy's own copy, which
    scipy.linalg loads on import): threadpoolctl limits only the libraries
    loaded when the limit is set, so one loaded later runs with all cores
    (and a batch task's bytes depended on whether it was a worker's first)."""
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401


@contextmanager
def single_blas_thread() -> Iterator[None]:
    """Every BLAS library lqverify uses limited to one thread inside the
    block (both loaded first, :func:`_load_blas`): same inputs, same bits,
    whatever the machine's cores or the worker count.

    Yields
    ------
    None
    """
    from threadpoolctl import threadpool_limits

    _load_blas()
    with threadpool_limits(limits=1, user_api="blas"):
        yield


_controller_saw_scipy = False


def _get_controller() -> Any:
    """The process's threadpoolctl controller, made again once scipy.linalg
    (and its own BLAS) has been loaded: a controller knows only the
    libraries loaded when it was made.  (scipy is not imported here: ``lqverify
    solve`` does not need it and should not pay its import.)"""
    global _controller, _controller_saw_scipy
    import sys

    has_scipy = "scipy.linalg" in sys.modules
    if _controller is None or (has_scipy and not _controller_saw_scipy):
        from threadpoolctl import ThreadpoolController

        _controller, _controller_saw_scipy = ThreadpoolController(), has_scipy
    return _controller


def blas_threads_for(d: int) -> int | None:
    """The BLAS thread limit for a problem of state dimension ``d``.

    Parameters
    ----------
    d : int
        The state dimension of the game.

    Returns
    -------
    int or None
        ``1`` for ``SMALL_D <= d < MULTITHREAD_MIN_D``; ``None`` (leave the
        library's setting) otherwise.
    """
    if d < SMALL_D or d >= MULTITHREAD_MIN_D:
        return None
    return 1


@contextmanager
def _limited(d: int) -> Iterator[None]:
    limit = blas_threads_for(d)
    if limit is None or getattr(_state, "depth", 0) > 0:
        # Nested calls (an algorithm's inner solves) keep the outer limit.
        yield
        return
    _state.depth = 1
    try:
        with _get_controller().limit(limits=limit, user_api="blas"):
            yield
    finally:
        _state.depth = 0


F = TypeVar("F", bound=Callable[..., Any])


def limit_blas_by_size(func: F) -> F:
    """Run ``func(game, ...)`` under the BLAS thread limit for ``game.d``.

    A decorator.  Nested calls keep the limit of the outermost one, and
    for ``game.d < SMALL_D`` no limit is set.

    Parameters
    ----------
    func : callable
        A function whose first argument is the game (an object with an
        ``int`` attribute ``d``; without one it runs unlimited).

    Returns
    -------
    callable
        ``func`` wrapped (with :func:`functools.wraps`) so that each call
        runs under :func:`blas_threads_for` ``(game.d)`` BLAS threads.
    """

    @functools.wraps(func)
    def wrapper(game: Any, *args: Any, **kwargs: Any) -> Any:
        d = getattr(game, "d", 0)
        if d < SMALL_D:
            return func(game, *args, **kwargs)
        with _limited(d):
            return func(game, *args, **kwargs)

    return wrapper  # type: ignore[return-value]
