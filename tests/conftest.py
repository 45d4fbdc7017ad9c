"""One BLAS thread in the test processes too, as the tofslam command runs (tofslam.threads), so
the tests see the numbers a user's run gives. ``bench_script`` loads a script of benchmarks/."""

import importlib.util
from pathlib import Path

import pytest

from tofslam.threads import one_blas_thread

one_blas_thread()

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture
def bench_script():
    """``bench_script("motion_scale")`` -> the module benchmarks/motion_scale.py (not a package)."""

    def load(name: str):
        spec = importlib.util.spec_from_file_location(f"{name}_benchmark", BENCHMARKS / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod

    return load
