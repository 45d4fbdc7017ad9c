"""Do a SLAM run's low-quality flags mark the poses that are really off? (Against the truth.)

The SLAM flags nodes it does not trust (``quality.csv``, column ``flags``). With ground truth we
can check that: the share of nodes more than ``off_m`` from the truth that carry a flag (recall:
a wrong pose reported as confident is what the flags exist to prevent) and the share of nodes
within ``on_m`` that carry one (false alarms). The error is the thesis-compensated position
error the evaluation writes (``trajectory_compensated.tum`` against ``ground_truth_matched.tum``).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tofslam.io.tum import parse_stamp_ns, read_tum

# The flags carried on from a stretch (after it, until re-anchored), not set by the node's own scan.
STRETCH_FLAGS = ("unverified", "thin")


@dataclass(frozen=True)
class FlagAgreement:
    """Counts of one run (or several, summed with ``+``).

    Attributes:
        n_nodes: nodes with a ground-truth match.
        n_off, off_flagged, off_flagged_other: nodes more than ``off_m`` off; of them flagged;
            flagged by more than the stretch flags ('unverified', 'thin').
        n_on, on_flagged, on_flagged_other: the same for the nodes within ``on_m``.
    """

    n_nodes: int
    n_off: int
    off_flagged: int
    off_flagged_other: int
    n_on: int
    on_flagged: int
    on_flagged_other: int

    def __add__(self, other: FlagAgreement) -> FlagAgreement:
        return FlagAgreement(*(a + b for a, b in zip(self._counts(), other._counts())))

    def _counts(self) -> tuple[int, ...]:
        return (self.n_nodes, self.n_off, self.off_flagged, self.off_flagged_other, self.n_on, self.on_flagged,
                self.on_flagged_other)

    @property
    def off_flagged_share(self) -> float | None:
        return self.off_flagged / self.n_off if self.n_off else None

    @property
    def on_flagged_share(self) -> float | None:
        return self.on_flagged / self.n_on if self.n_on else None


def flag_agreement(run_dir: Path, off_m: float = 0.5, on_m: float = 0.3) -> FlagAgreement | None:
    """The flags of ``run_dir`` against the truth, or None without quality.csv or an evaluation."""
    run_dir = Path(run_dir)
    files = [run_dir / "quality.csv", run_dir / "trajectory_compensated.tum", run_dir / "ground_truth_matched.tum"]
    if not all(f.is_file() for f in files):
        return None
    with open(files[0], newline="") as f:
        rows = list(csv.DictReader(f))
    est, gt = read_tum(files[1]), read_tum(files[2])
    if len(est) != len(gt):
        return None
    # Nodes are matched by stamp: the trajectory drops nodes that share one.
    off_by = np.hypot(*(est.positions_xyz[:, :2] - gt.positions_xyz[:, :2]).T)
    err_at = dict(zip(est.stamps_ns.tolist(), off_by))
    err, flagged, other = [], [], []
    for line_no, r in enumerate(rows, start=2):
        e = err_at.get(parse_stamp_ns(r["t"], files[0], line_no))
        if e is None:
            continue
        flags = [x for x in r["flags"].split("|") if x]
        err.append(e)
        flagged.append(bool(flags))
        other.append(any(x not in STRETCH_FLAGS for x in flags))
    e, fl, ot = np.array(err), np.array(flagged, bool), np.array(other, bool)
    off, on = e > off_m, e < on_m
    return FlagAgreement(len(e), int(off.sum()), int((fl & off).sum()), int((ot & off).sum()),
                         int(on.sum()), int((fl & on).sum()), int((ot & on).sum()))
