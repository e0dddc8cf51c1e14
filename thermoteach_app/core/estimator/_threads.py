"""A bounded numba thread pool for the duration of one estimator step.

On a shared or small machine numba's default pool (one thread per core) makes every parallel
kernel wait for the busiest core: on 2 loaded cores the Laplacian kernels took 50-60 ms per
region instead of about 3 ms with one thread. The estimator therefore runs its kernels with
``EstimatorConfig.numba_threads`` threads and restores the caller's setting afterwards (numba's
thread count is per calling thread, so other threads of the app are not affected).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def numba_threads(n: int) -> Iterator[None]:
    """Run the block with at most ``n`` numba threads (``n <= 0``: leave numba's setting alone)."""
    if n <= 0:
        yield
        return
    import numba  # lazily: numba's import costs about a second at start-up

    previous = numba.get_num_threads()
    numba.set_num_threads(min(int(n), numba.config.NUMBA_NUM_THREADS))
    try:
        yield
    finally:
        numba.set_num_threads(previous)
