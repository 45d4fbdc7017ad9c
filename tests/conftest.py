"""One BLAS thread in the test processes too, as the tofslam command runs (tofslam.threads), so
the tests see the numbers a user's run gives."""

from tofslam.threads import one_blas_thread

one_blas_thread()
