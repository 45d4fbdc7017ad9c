"""Were the scan matches and the navigator's predictions as accurate as their covariances said?

The SLAM fuses each scan match with a covariance, and the inertial navigator predicts each scan's
pose with one (``matches.csv`` of a run folder, local frame). With ground truth the stated and
the real errors can be compared: the normalized estimation error squared,
NEES = e' C^-1 e, averages the number of dimensions (2 for a position) when the covariance is
right; much more means overconfident, much less conservative.

The local frame drifts from the truth, and a match is only asked to agree with its local map.
So each node's truth is brought into the local frame by the 2D transform that fits the truth to
the local trajectory over the nodes within ``window_s`` of it: the rotation is the mean heading
offset (the gyro-propagated heading is far more precise over a few seconds than a rotation
fitted to positions a few centimetres off), the translation the mean position offset once each
node's truth is turned by its own heading offset. The error left is the match's own over that
span, not the drift. Written by hand: evo aligns whole trajectories, not a window per pose.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tofslam.errors import EvaluationError
from tofslam.geometry import ypr_from_wxyz
from tofslam.io.tum import parse_stamp_ns, read_tum

MATCHES_FILE = "matches.csv"
TRUTH_FILE = "ground_truth_matched.tum"
NEES_CAP = 100.0  # a single wild node should not make the mean; medians are printed too
POINT_BINS = ((0, 30), (30, 80), (80, 200), (200, None))


@dataclass(frozen=True)
class Consistency:
    """Stated against real errors of one group of nodes (position: 2 dof; yaw: 1 dof).

    Attributes:
        name: the group.
        n: nodes in it.
        nees_mean, nees_median: position NEES (each capped at ``NEES_CAP`` for the mean); a
            consistent estimate gives 2 and 1.39.
        rms_error_m: RMS position error; sigma_m: median stated sigma, sqrt(trace C).
        yaw_nees_mean: yaw NEES (consistent: 1).
    """

    name: str
    n: int
    nees_mean: float
    nees_median: float
    rms_error_m: float
    sigma_m: float
    yaw_nees_mean: float


@dataclass(frozen=True)
class GatedMatches:
    """The matches flagged 'inconsistent' (beyond the navigator's chi^2 gate) against the predictions
    they contradicted: which of the two was right?

    Attributes:
        n: such matches with a prediction (and an innovation); match_nearer: those nearer the truth
            than their prediction.
        shares: (n,) the truth's offset from the prediction along the innovation (match minus
            prediction) over the innovation's length: 1 the match was right, 0 the prediction,
            above 1 the truth lay beyond the match (the match under-corrected).
    """

    n: int
    match_nearer: int
    shares: np.ndarray


@dataclass(frozen=True)
class ConsistencyReport:
    """``matches`` for the fused scan matches, ``predictions`` for the navigator (empty without one),
    ``gated`` for the matches beyond its chi^2 gate (None without predictions)."""

    matches: list[Consistency]
    predictions: list[Consistency]
    gated: GatedMatches | None = None


def run_files(run_dir: Path, *names: str) -> tuple[Path, ...]:
    """The paths of ``names`` in ``run_dir``.

    Raises:
        EvaluationError: one of them is missing (naming it).
    """
    paths = tuple(Path(run_dir) / n for n in names)
    for p in paths:
        if not p.is_file():
            raise EvaluationError(f"{p}: missing (a `tofslam slam` run of a recording with ground truth writes it)")
    return paths


def _read_matches(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    need = ("t", "local_x", "local_y", "local_yaw", "match_x", "match_y", "match_yaw", "match_var_x", "match_cov_xy",
            "match_var_y", "match_var_yaw", "n_points", "degenerate", "flags")
    if rows and any(k not in rows[0] for k in need):
        missing = [k for k in need if k not in rows[0]]
        raise EvaluationError(f"{path}: missing columns {', '.join(missing)}")
    cols: dict[str, np.ndarray] = {
        "stamp_ns": np.array([parse_stamp_ns(r["t"], path, i) for i, r in enumerate(rows, start=2)], np.int64),
        "flagged": np.array([bool(r["flags"]) for r in rows], bool),
        "inconsistent": np.array(["inconsistent" in r["flags"].split("|") for r in rows], bool),
    }
    for key in rows[0] if rows else need:
        if key in ("t", "flags"):
            continue
        vals = []
        for line_no, r in enumerate(rows, start=2):
            try:
                vals.append(float(r[key]) if r[key] not in ("", None) else np.nan)
            except ValueError:
                raise EvaluationError(f"{path}: line {line_no}: {key} '{r[key]}' is not a number") from None
        cols[key] = np.array(vals)
    return cols


def _errors(pos, yaw, var_x, cov_xy, var_y, var_yaw, truth_xy, truth_yaw):
    e = pos - truth_xy
    det = var_x * var_y - cov_xy**2
    nees = (var_y * e[:, 0] ** 2 - 2 * cov_xy * e[:, 0] * e[:, 1] + var_x * e[:, 1] ** 2) / det
    eyaw = (yaw - truth_yaw + np.pi) % (2 * np.pi) - np.pi
    return nees, np.hypot(e[:, 0], e[:, 1]), np.sqrt(var_x + var_y), eyaw**2 / var_yaw


def _group(name: str, m: np.ndarray, nees, err, sigma, ynees) -> Consistency | None:
    m = m & np.isfinite(nees)
    if not m.any():
        return None
    return Consistency(name, int(m.sum()), float(np.mean(np.minimum(nees[m], NEES_CAP))), float(np.median(nees[m])),
                       float(np.sqrt(np.mean(err[m] ** 2))), float(np.median(sigma[m])),
                       float(np.mean(np.minimum(ynees[m], NEES_CAP))))


def _groups(c, nees, err, sigma, ynees) -> list[Consistency]:
    deg = c["degenerate"] > 0
    clean = ~deg & ~c["flagged"]
    out = [
        _group("all", np.ones(len(nees), bool), nees, err, sigma, ynees),
        _group("clean", clean, nees, err, sigma, ynees),
        _group("degenerate", deg, nees, err, sigma, ynees),
        _group("flagged", c["flagged"], nees, err, sigma, ynees),
    ]
    for lo, hi in POINT_BINS:
        m = clean & (c["n_points"] >= lo) & (c["n_points"] < (np.inf if hi is None else hi))
        out.append(_group(f"clean, {lo}{'+' if hi is None else f'-{hi - 1}'} points", m, nees, err, sigma, ynees))
    return [g for g in out if g is not None]


def match_consistency(run_dir: Path, window_s: float = 3.0) -> ConsistencyReport:
    """Stated against real errors of the matches and predictions of ``run_dir`` (see module docstring).

    Raises:
        EvaluationError: no matches.csv or no ground_truth_matched.tum in ``run_dir``, or too few
            nodes with a truth.
    """
    mpath, tpath = run_files(run_dir, MATCHES_FILE, TRUTH_FILE)
    c = _read_matches(mpath)
    truth = read_tum(tpath)
    at = {int(s): i for i, s in enumerate(truth.stamps_ns.tolist())}
    idx = np.array([at.get(int(s), -1) for s in c["stamp_ns"]])
    keep = idx >= 0
    if keep.sum() < 3:
        raise EvaluationError(f"{mpath}: {int(keep.sum())} matched nodes have a truth in {tpath.name}; need 3")
    c = {k: v[keep] for k, v in c.items()}
    gxy = truth.positions_xyz[idx[keep], :2]
    gyaw = ypr_from_wxyz(truth.quats_wxyz[idx[keep]])[:, 0]
    t = (c["stamp_ns"] - c["stamp_ns"][0]) * 1e-9
    local = np.column_stack([c["local_x"], c["local_y"]])
    truth_xy = np.zeros_like(local)
    truth_yaw = np.zeros(len(t))
    lo = np.searchsorted(t, t - window_s, side="left")
    hi = np.searchsorted(t, t + window_s, side="right")
    # Each node's heading offset turns its own truth position; the offsets and the positions
    # left over are averaged over the window (a frame turning slowly about a far point moves
    # every position, which one rotation for the whole window would leave as an error).
    off = c["local_yaw"] - gyaw
    cs, sn = np.cos(off), np.sin(off)
    shift = local - np.column_stack([cs * gxy[:, 0] - sn * gxy[:, 1], sn * gxy[:, 0] + cs * gxy[:, 1]])
    for k in range(len(t)):
        w = slice(lo[k], hi[k])
        th = float(np.arctan2(sn[w].sum(), cs[w].sum()))
        R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        truth_xy[k] = R @ gxy[k] + shift[w].mean(axis=0)
        truth_yaw[k] = gyaw[k] + th
    match_xy = np.column_stack([c["match_x"], c["match_y"]])
    matches = _groups(c, *_errors(match_xy, c["match_yaw"], c["match_var_x"], c["match_cov_xy"], c["match_var_y"],
                                  c["match_var_yaw"], truth_xy, truth_yaw))
    predictions: list[Consistency] = []
    gated = None
    if "pred_x" in c and np.isfinite(c["pred_x"]).any():
        pred_xy = np.column_stack([c["pred_x"], c["pred_y"]])
        predictions = _groups(c, *_errors(pred_xy, c["pred_yaw"], c["pred_var_x"], c["pred_cov_xy"], c["pred_var_y"],
                                          c["pred_var_yaw"], truth_xy, truth_yaw))
        gated = _gated(c["inconsistent"], match_xy, pred_xy, truth_xy)
    return ConsistencyReport(matches, predictions, gated)


def _gated(inconsistent: np.ndarray, match_xy: np.ndarray, pred_xy: np.ndarray, truth_xy: np.ndarray) -> GatedMatches:
    """:class:`GatedMatches` of the nodes ``inconsistent`` (positions in the local frame)."""
    d = match_xy - pred_xy
    length = np.hypot(d[:, 0], d[:, 1])
    m = inconsistent & np.isfinite(length) & (length > 0)
    shares = np.einsum("ij,ij->i", truth_xy[m] - pred_xy[m], d[m]) / length[m] ** 2
    nearer = np.hypot(*(match_xy[m] - truth_xy[m]).T) < np.hypot(*(pred_xy[m] - truth_xy[m]).T)
    return GatedMatches(int(m.sum()), int(nearer.sum()), shares)
