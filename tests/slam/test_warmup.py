"""The kernels' compile-apart step: when the cache is cold, and what the warm flights exercise."""

import importlib.util
import json
import sys

import pytest

from tofslam.slam import run_slam, warmup


KERNEL_SOURCE = "import numba\n\n@numba.njit(cache=True)\ndef twice(x):\n    return 2.0 * x\n"


def _module_with_kernel(tmp_path, name, source=KERNEL_SOURCE):
    """A module file holding one cached numba kernel, imported afresh (its cache lands in tmp_path/__pycache__)."""
    src = tmp_path / f"{name}.py"
    src.write_text(source)
    spec = importlib.util.spec_from_file_location(name, src)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_cached_here_follows_numbas_own_index(tmp_path):
    mod = _module_with_kernel(tmp_path, "tofslam_warmup_probe")
    try:
        assert not warmup._cached_here(mod.twice)  # never called: no index on disk
        assert mod.twice(1.5) == 3.0
        assert warmup._cached_here(mod.twice)  # compiled and written for this CPU
        # The source changes (size and time): numba's index is stale, so the kernel is cold again.
        fresh = _module_with_kernel(tmp_path, "tofslam_warmup_probe", KERNEL_SOURCE + "\n# edited\n")
        assert not warmup._cached_here(fresh.twice)
    finally:
        sys.modules.pop("tofslam_warmup_probe", None)


def test_is_warm_needs_every_recorded_kernel_cached(tmp_path, monkeypatch):
    record = tmp_path / "tofslam-kernels-multizone.json"
    monkeypatch.setattr(warmup, "_record_path", lambda family, kernels: tmp_path / f"tofslam-kernels-{family}.json")
    names = sorted(warmup.slam_kernels())[:3]
    cached = set(names)
    monkeypatch.setattr(warmup, "_cached_here", lambda d: d.py_func.__module__ + "." + d.__name__ in cached)
    assert not warmup.is_warm("multizone")  # no record: never compiled apart
    record.write_text(json.dumps(names))
    assert warmup.is_warm("multizone")
    cached.discard(names[1])
    assert not warmup.is_warm("multizone")  # one kernel's cache went stale or missing
    record.write_text(json.dumps(names[:1] + ["tofslam.slam.matching.no_such_kernel"]))
    cached.add(names[1])
    assert not warmup.is_warm("multizone")  # a kernel the record names is gone from the package
    record.write_text("{not json")
    assert warmup.is_warm("multizone")  # unreadable record: compile in place, as without the step


def test_ensure_compiled_can_be_turned_off_and_checks_the_family(monkeypatch):
    monkeypatch.setattr(warmup, "is_warm", lambda family: False)
    monkeypatch.setenv("TOFSLAM_COMPILE_IN_PLACE", "1")
    assert warmup.ensure_compiled("dense") is False  # cold, but told to compile in place: no child
    with pytest.raises(ValueError, match="family 'ring'"):
        warmup.ensure_compiled("ring")


@pytest.mark.parametrize("family", warmup.FAMILIES)
def test_warm_flights_are_their_family_and_close_loops(family):
    # Each warm flight is detected as the family it compiles for, and its run searches loops,
    # so the branch-and-bound kernels are among those compiled.
    config = {"family": "auto", **warmup.WARM_CONFIG}
    result = run_slam(warmup.warm_flight(family), config=config, evaluate_ground_truth=False)
    assert result.family == family
    assert result.output.n_submaps >= 3
    summary = next(line for line in result.report.lines if line.startswith("SLAM:"))
    searches = int(summary.split(" from ")[1].split()[0])
    assert searches > 0
