"""How right was each loop closure, and did the pose graph believe the right ones? (Against the truth.)

A closure says where a node sits in an older submap's frame. That frame is the local one moved to
the submap's origin, and the submap's walls were drawn from the local poses of its own nodes: if
those were off (a slip before the submap began), the map is off with them, and a closure against
it is right when it agrees with the map, not with the truth. So each submap's frame is carried
into the ground-truth frame by the rigid transform that best maps its nodes' local poses onto their
truth (the mean heading difference, then the translation between the means), and a closure's error
is its pose of the node carried through that transform minus the node's truth: what the closure
gets wrong that the map it was matched against does not explain.

From ``closures.csv`` (the run's closures, as the final graph judged them), ``matches.csv`` (the
local poses) and ``ground_truth_matched.tum``. A closure whose submap has fewer than two matched
nodes with a truth, or whose node has none, is left out. Where the run shaped its closures
(``loop_closure.weak_direction_from``: closures.csv's ``weak_dir_deg``), the error is also split
along and across the direction the closure's match constrained least. Written by hand: evo and
the thesis metric compare trajectories, not the constraints that made them.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tofslam.errors import EvaluationError
from tofslam.evaluate.consistency import MATCHES_FILE, TRUTH_FILE, _read_matches, run_files
from tofslam.evaluate.thesis import wrap_angle_rad
from tofslam.geometry import ypr_from_wxyz
from tofslam.io.tum import read_tum

CLOSURES_FILE = "closures.csv"
_NEED = ("node", "submap", "submap_first_node", "submap_last_node", "origin_x", "origin_y", "origin_yaw",
         "rel_x", "rel_y", "rel_yaw", "residual_m", "accepted")
_OPTIONAL = ("weak_dir_deg", "weak_sigma_m")


@dataclass(frozen=True)
class ClosureErrors:
    """Per closure (those with a truth): its node's seconds from the first matched node, node and
    submap indices, error against the truth (xy in metres, ground-truth frame; yaw in radians,
    wrapped), the final graph's residual (metres) and whether it accepted the closure; the unit
    vector of its weak direction in the ground-truth frame and its sigma along it (NaN where the
    closure is isotropic, or the run predates the columns)."""

    t_s: np.ndarray
    node: np.ndarray
    submap: np.ndarray
    error_xy: np.ndarray
    error_yaw_rad: np.ndarray
    residual_m: np.ndarray
    accepted: np.ndarray
    weak_direction_xy: np.ndarray
    weak_sigma_m: np.ndarray

    @property
    def error_m(self) -> np.ndarray:
        return np.hypot(self.error_xy[:, 0], self.error_xy[:, 1])

    @property
    def error_along_weak_m(self) -> np.ndarray:
        """(C,) |error| along the weak direction (NaN without one)."""
        return np.abs((self.error_xy * self.weak_direction_xy).sum(axis=1))

    @property
    def error_across_weak_m(self) -> np.ndarray:
        """(C,) |error| across the weak direction (NaN without one)."""
        d = self.weak_direction_xy
        return np.abs(self.error_xy[:, 1] * d[:, 0] - self.error_xy[:, 0] * d[:, 1])


def _compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """2D pose composition a * b, yaw unwrapped. tofslam.slam.local_builder.compose is the same (it
    wraps); importing it would make the evaluation load the SLAM's grid and matcher modules."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2]])


def _read_closures(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if rows and any(k not in rows[0] for k in _NEED):
        raise EvaluationError(f"{path}: missing columns {', '.join(k for k in _NEED if k not in rows[0])}")
    cols = {}
    for key in (*_NEED, *_OPTIONAL):
        optional = key in _OPTIONAL  # empty (or absent) where the closure is isotropic: NaN
        vals = []
        for line_no, r in enumerate(rows, start=2):
            v = r.get(key) or ""
            try:
                vals.append(math.nan if optional and not v.strip() else float(v))
            except ValueError:
                raise EvaluationError(f"{path}: line {line_no}: {key} '{v}' is not a number") from None
        cols[key] = np.array(vals, float)
    return cols


def closure_errors(run_dir: Path) -> ClosureErrors:
    """Each closure of ``run_dir`` against the truth (see the module docstring).

    Raises:
        EvaluationError: a missing or malformed closures.csv, matches.csv or ground_truth_matched.tum,
            or fewer than two matched nodes with a truth.
    """
    cpath, mpath, tpath = run_files(run_dir, CLOSURES_FILE, MATCHES_FILE, TRUTH_FILE)
    cl = _read_closures(cpath)
    m = _read_matches(mpath)
    if "node" not in m:
        raise EvaluationError(f"{mpath}: missing column node")
    truth = read_tum(tpath)
    at = {int(s): i for i, s in enumerate(truth.stamps_ns.tolist())}
    idx = np.array([at.get(int(s), -1) for s in m["stamp_ns"]], np.int64)
    keep = idx >= 0
    if keep.sum() < 2:
        raise EvaluationError(f"{mpath}: {int(keep.sum())} matched nodes have a truth in {tpath.name}; need 2")
    nodes = m["node"][keep].astype(np.int64)
    local = np.column_stack([m["local_x"][keep], m["local_y"][keep], m["local_yaw"][keep]])
    gt = np.column_stack([truth.positions_xyz[idx[keep], :2], ypr_from_wxyz(truth.quats_wxyz[idx[keep]])[:, 0]])
    t_s = (m["stamp_ns"][keep] - m["stamp_ns"][0]) * 1e-9
    row_of = {int(n): i for i, n in enumerate(nodes.tolist())}

    frames: dict[int, np.ndarray | None] = {}

    def frame(k: int, first: int, last: int) -> np.ndarray | None:
        """The submap's local-to-truth transform (x, y, yaw), from its matched nodes with a truth."""
        if k not in frames:
            sel = (nodes >= first) & (nodes <= last)
            if sel.sum() < 2:
                frames[k] = None
            else:
                d = wrap_angle_rad(gt[sel, 2] - local[sel, 2])
                th = float(np.arctan2(np.sin(d).mean(), np.cos(d).mean()))
                c, s = math.cos(th), math.sin(th)
                ml, mg = local[sel, :2].mean(axis=0), gt[sel, :2].mean(axis=0)
                frames[k] = np.array([mg[0] - (c * ml[0] - s * ml[1]), mg[1] - (s * ml[0] + c * ml[1]), th])
        return frames[k]

    out = {k: [] for k in ("t", "node", "submap", "exy", "eyaw", "res", "acc", "wdir", "wsig")}
    for i in range(len(cl["node"])):
        n, k = int(cl["node"][i]), int(cl["submap"][i])
        a = frame(k, int(cl["submap_first_node"][i]), int(cl["submap_last_node"][i]))
        r = row_of.get(n)
        if a is None or r is None:
            continue
        origin = np.array([cl["origin_x"][i], cl["origin_y"][i], cl["origin_yaw"][i]])
        rel = np.array([cl["rel_x"][i], cl["rel_y"][i], cl["rel_yaw"][i]])
        est = _compose(a, _compose(origin, rel))
        out["t"].append(t_s[r])
        out["node"].append(n)
        out["submap"].append(k)
        out["exy"].append(est[:2] - gt[r, :2])
        out["eyaw"].append(float(wrap_angle_rad(np.array([est[2] - gt[r, 2]]))[0]))
        out["res"].append(cl["residual_m"][i])
        out["acc"].append(bool(cl["accepted"][i]))
        w = math.radians(cl["weak_dir_deg"][i]) + origin[2] + a[2]  # submap frame -> truth frame
        out["wdir"].append((math.cos(w), math.sin(w)))
        out["wsig"].append(cl["weak_sigma_m"][i])
    return ClosureErrors(np.array(out["t"], float), np.array(out["node"], np.int64), np.array(out["submap"], np.int64),
                         np.array(out["exy"], float).reshape(-1, 2), np.array(out["eyaw"], float),
                         np.array(out["res"], float), np.array(out["acc"], bool),
                         np.array(out["wdir"], float).reshape(-1, 2), np.array(out["wsig"], float))
