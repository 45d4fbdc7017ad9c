import os
import subprocess
import sys

from tofslam.threads import THREAD_ENV, one_blas_thread


def test_one_blas_thread_sets_each_count_to_one_and_keeps_the_users(monkeypatch):
    for name in THREAD_ENV:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "4")
    one_blas_thread()
    assert os.environ["OMP_NUM_THREADS"] == "1" and os.environ["MKL_NUM_THREADS"] == "1"
    assert os.environ["OPENBLAS_NUM_THREADS"] == "4"


def test_the_command_sets_the_thread_count_before_numpy_loads():
    # OpenBLAS reads its thread count when numpy first loads: the command's modules must not load
    # numpy before main() sets it, and after main() the count holds in the process.
    code = (
        "import os, sys\n"
        "for n in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'): os.environ.pop(n, None)\n"
        "import tofslam.cli\n"
        "assert 'numpy' not in sys.modules, 'tofslam.cli loads numpy at import'\n"
        "code = tofslam.cli.main(['world', 'list'])\n"
        "assert code == 0 and os.environ['OPENBLAS_NUM_THREADS'] == '1', (code, os.environ.get('OPENBLAS_NUM_THREADS'))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
