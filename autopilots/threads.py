"""BLAS on one thread for the computations whose last bits must not depend on how flightsim runs.

OpenBLAS picks its kernels and splits its work by the number of threads it has, so a matrix
product's last bits can change with ``OPENBLAS_NUM_THREADS``: the X-15 law's zero-order-hold
``B`` (a matrix exponential) differs by 4.7e-25 in a structurally zero entry between one
thread and two. The command line runs BLAS on one thread (:func:`flightsim.cli.main.one_blas_thread`,
for speed) and a script keeps its threads, so without this a law designed in a script and the
same law designed by ``flightsim`` would fly different bits, and a campaign row from a script
would not re-fly bit for bit from the command line. :func:`one_blas_thread` runs a block on one
BLAS thread (threadpoolctl: it sets every loaded BLAS, NumPy's and SciPy's, and restores them);
the discretizations of the design library and the linear predictions use it.
``tests/test_blas_threads.py`` checks every campaign's prepared arrays for equality under one
thread and two.
"""

from __future__ import annotations

from threadpoolctl import threadpool_limits


def one_blas_thread():
    """A context manager: BLAS on one thread inside, the threads as they were after."""
    return threadpool_limits(limits=1, user_api="blas")
