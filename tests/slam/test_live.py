"""The rerun live view: what a saved stream holds, bad targets, nothing left behind on failure."""

from collections import Counter

import pytest

from tofslam.cli import main
from tofslam.errors import SlamError
from tofslam.slam import run_slam
from tofslam.slam.synthetic import synthetic_loop_flight, write_recording

rerun_chunk = pytest.importorskip("rerun.chunk")


@pytest.fixture(scope="module")
def flight():
    return synthetic_loop_flight(8.0)


def _rows(path):
    rows = Counter()
    for chunk in rerun_chunk.RrdReader(str(path)).stream():
        rows[chunk.entity_path] += chunk.num_rows
    return rows


def test_saved_stream_holds_every_node_and_the_final_map(flight, tmp_path):
    path = tmp_path / "run.rrd"
    result = run_slam(flight, live=str(path))
    rows = _rows(path)
    n = len(result.output.nodes)
    assert n > 20
    assert rows["/map/scan"] == n and rows["/map/pose"] == n
    # One score per matched node (the first node has nothing to match against).
    assert rows["/quality/score"] == sum(1 for nd in result.output.nodes if nd.score == nd.score)
    assert rows["/map/trajectory"] >= n // 10
    assert rows["/map/submap"] >= 1
    assert rows["/map/final/cells"] == 1 and rows["/map/final/trajectory"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]  # no partial file left


def test_a_bad_target_is_a_clear_error_before_any_work(flight, tmp_path):
    with pytest.raises(SlamError, match=r"--live .*run\.txt: expected 'spawn', a FILE\.rrd"):
        run_slam(flight, live=str(tmp_path / "run.txt"))
    with pytest.raises(SlamError, match="does not exist"):
        run_slam(flight, live=str(tmp_path / "missing" / "run.rrd"))
    assert list(tmp_path.iterdir()) == []


def test_a_failed_run_leaves_no_stream_file(flight, tmp_path):
    rec = write_recording(flight, tmp_path / "rec", include_imu=False)
    with pytest.raises(SlamError, match="no IMU data"):
        run_slam(rec, live=str(tmp_path / "run.rrd"))
    assert not any(p.suffix in (".rrd", ".part") for p in tmp_path.iterdir())


def test_cli_live_option(flight, tmp_path):
    rec = write_recording(flight, tmp_path / "rec")
    assert main(["slam", str(rec), "--out", str(tmp_path / "run"), "--no-eval", "--live", str(tmp_path / "live.rrd")]) == 0
    assert _rows(tmp_path / "live.rrd")["/map/scan"] > 20
    assert main(["slam", str(rec), "--out", str(tmp_path / "run2"), "--live", "nowhere"]) == 2
    assert not (tmp_path / "run2").exists()


def test_without_the_sdk_the_live_view_is_a_clear_error(flight, tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_rerun(name, *args, **kwargs):
        if name == "rerun" or name.startswith("rerun."):
            raise ImportError("No module named 'rerun'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_rerun)
    with pytest.raises(SlamError, match=r"--live needs the rerun SDK: pip install 'tofslam\[live\]'"):
        run_slam(flight, live=str(tmp_path / "run.rrd"))
    assert list(tmp_path.iterdir()) == []
