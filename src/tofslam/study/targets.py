"""Judging a row against issue 5's targets (the rules are data: :class:`tofslam.study.spec.TargetRule`)."""

from __future__ import annotations

from dataclasses import dataclass

from tofslam.study.spec import StudyRow, TargetRule


@dataclass(frozen=True)
class RowFigures:
    """What the verdict looks at, from one row's evaluation (None where the row failed).

    Attributes:
        ok: the row ran to its evaluation.
        cumulated_rms_m: our thesis metric (RMS x + RMS y), metres.
        lost: tracking health's lost flag.
        max_error_m: largest thesis-compensated position error, metres.
    """

    ok: bool
    cumulated_rms_m: float | None = None
    lost: bool | None = None
    max_error_m: float | None = None


@dataclass(frozen=True)
class Check:
    """One criterion of one target on one row.

    Attributes:
        target: the target's name.
        criterion: the criterion in words with its threshold ("<= 44.75 cm (0.5 x thesis)").
        met: whether the row meets it.
    """

    target: str
    criterion: str
    met: bool


@dataclass(frozen=True)
class Verdict:
    """All checks of a row; ``met`` is None when no target applies to it."""

    checks: tuple[Check, ...]

    @property
    def met(self) -> bool | None:
        return all(c.met for c in self.checks) if self.checks else None

    @property
    def criteria_text(self) -> str:
        return "; ".join(c.criterion for c in self.checks) or "-"

    @property
    def met_text(self) -> str:
        return "-" if self.met is None else ("yes" if self.met else "no")


def ratio_to_thesis(row: StudyRow, cumulated_rms_m: float | None) -> float | None:
    """Our cumulated RMS over the thesis's (None if either is missing)."""
    thesis = row.thesis.cumulated_rms_cm
    if thesis is None or cumulated_rms_m is None:
        return None
    return cumulated_rms_m * 100.0 / thesis


def judge(row: StudyRow, figures: RowFigures, rules: list[TargetRule]) -> Verdict:
    """Check a row's figures against the targets that apply to it.

    A ratio criterion applies only where the thesis gives a cumulated figure; a failed row meets
    no criterion. Thresholds are inclusive ("at most").
    """
    checks: list[Check] = []
    cum_cm = None if figures.cumulated_rms_m is None else figures.cumulated_rms_m * 100.0
    for rule in rules:
        if not rule.applies_to(row.name):
            continue
        if rule.max_ratio_to_thesis is not None and row.thesis.cumulated_rms_cm is not None:
            limit = rule.max_ratio_to_thesis * row.thesis.cumulated_rms_cm
            checks.append(Check(
                rule.name,
                f"<= {limit:.2f} cm ({rule.max_ratio_to_thesis:g} x thesis)",
                figures.ok and cum_cm is not None and cum_cm <= limit,
            ))
        if rule.max_cumulated_rms_cm is not None:
            checks.append(Check(
                rule.name,
                f"<= {rule.max_cumulated_rms_cm:g} cm",
                figures.ok and cum_cm is not None and cum_cm <= rule.max_cumulated_rms_cm,
            ))
        if rule.not_lost:
            checks.append(Check(rule.name, "not lost", figures.ok and figures.lost is False))
        if rule.max_error_m is not None:
            checks.append(Check(
                rule.name,
                f"no error over {rule.max_error_m:g} m",
                figures.ok and figures.max_error_m is not None and figures.max_error_m <= rule.max_error_m,
            ))
    return Verdict(tuple(checks))
