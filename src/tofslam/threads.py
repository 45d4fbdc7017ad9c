"""One BLAS/OpenMP thread per process: faster here, and results that do not depend on the machine.

The stages' linear algebra is on small matrices (3 x 3 covariances, the navigator's 15-18-state
filter, the pose graph's blocks), where a multithreaded BLAS only adds thread hand-offs: the
thesis-a pipeline ran its SLAM in 2.35 s against 2.64 s with numpy's default thread count on a
2-core machine, the dense recording in 22.0 s against 26.5 s. And a threaded BLAS may sum in
another order for another thread count: with the default, the pipeline's simulated flight (its
IMU and ground truth) differed in the last bits from the study's flight of the same world and
seed, whose workers ran one thread, and so did the SLAM run on it; a machine with another core
count can differ again.

The count must be set before numpy is first imported (OpenBLAS reads it when it loads); a count
the user set in the environment is kept.
"""

from __future__ import annotations

import os

THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread() -> None:
    """Ask the BLAS and OpenMP runtimes for one thread each, unless the environment names a count."""
    for name in THREAD_ENV:
        os.environ.setdefault(name, "1")
