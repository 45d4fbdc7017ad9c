"""Rotor-drag calibration: the coefficient the SLAM's drag-aided navigator needs, from a flight.

A multirotor's thrust acts along its body z axis, so the horizontal specific force its
accelerometer measures in the body frame is the drag alone: ``f_xy = -mu * v_body_xy + b_xy``
(``mu`` = linear drag / mass, 1/s; ``b`` the accelerometer bias; Leishman et al. 2014,
"Quadrotors and accelerometers"). A simulated recording carries ``mu`` in its ``vehicle.yaml``;
a real vehicle's must be measured. :func:`calibrate_rotor_drag` measures it from one flight with
a known trajectory: the recording's ``/ground_truth`` (a simulator, a motion-capture system) or
any TUM trajectory of the flight (a SLAM run without drag aiding, a total station track).

The flight is cut into windows of ``window_s``. Both sides of the model are averaged over each
window, which keeps them exactly comparable (the model is linear): the mean IMU specific force,
and the mean velocity ``(p(t1) - p(t0)) / window`` turned into the body frame with the attitude
at the window's middle. Wind and gusts (the drag acts on the airspeed, the trajectory gives the
ground speed) are the residual. One least-squares fit over x and y, with an intercept per axis
(the bias), gives ``mu``; a fit per axis shows whether one coefficient is enough. Hand-written
because it is a two-column linear regression (numpy's lstsq); no library calibrates this model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tofslam.errors import TofslamError


class CalibrationError(TofslamError):
    """A flight that cannot calibrate the model (too short, too slow, no trajectory)."""


MIN_WINDOWS = 20
"""Fewer usable windows than this cannot give a meaningful fit."""

MIN_SPEED_SPREAD_MPS = 0.1
"""The body velocities must vary at least this much (std), or the slope is not observable."""


@dataclass(frozen=True)
class DragFit:
    """A rotor-drag fit.

    Attributes:
        rotor_drag_per_s: the coefficient mu, 1/s (both horizontal axes).
        standard_error_per_s: its least-squares standard error (windows taken as independent).
        bias_mps2: (2,) intercepts, the horizontal accelerometer bias, m/s^2.
        residual_mps2: std of the fit residual over the windows (wind, gusts, unmodelled forces).
        per_axis_per_s: (2,) mu fitted on the x and on the y axis alone.
        explained: share of the specific force's variance (about each axis's mean) the fit
            explains (R^2); low when the trajectory is off (a SLAM run that slipped) or the
            vehicle does not follow the model.
        n_windows: windows used; window_s: their length.
        speed_std_mps: std of the windows' horizontal body velocities.
        velocity_body: (n, 2), specific_force: (n, 2) the windows' means (for the plot).
        source: where the trajectory came from.
    """

    rotor_drag_per_s: float
    standard_error_per_s: float
    bias_mps2: np.ndarray
    residual_mps2: float
    per_axis_per_s: np.ndarray
    explained: float
    n_windows: int
    window_s: float
    speed_std_mps: float
    velocity_body: np.ndarray
    specific_force: np.ndarray
    source: str


def window_means(imu_stamps_ns: np.ndarray, specific_force: np.ndarray, traj, window_s: float,
                 max_imu_gap_s: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Per window: mean body specific force (n, 2) and mean body velocity (n, 2).

    Windows tile the part of the IMU record the trajectory covers; a window with an IMU gap longer
    than ``max_imu_gap_s`` or fewer than 3 samples is skipped.
    """
    t = np.asarray(imu_stamps_ns, np.int64)
    f = np.asarray(specific_force, np.float64)
    lo = max(int(t[0]), int(traj.stamps_ns[0]))
    hi = min(int(t[-1]), int(traj.stamps_ns[-1]))
    w_ns = round(window_s * 1e9)
    if hi - lo < w_ns:
        return np.zeros((0, 2)), np.zeros((0, 2))
    starts = np.arange(lo, hi - w_ns + 1, w_ns, dtype=np.int64)
    ends = starts + w_ns
    a = np.searchsorted(t, starts, side="left")
    b = np.searchsorted(t, ends, side="left")
    # Mean of f over [a, b) per window by cumulative sums.
    csum = np.vstack([np.zeros((1, 3)), np.cumsum(f, axis=0)])
    count = b - a
    ok = count >= 3
    gaps = np.diff(t) > max_imu_gap_s * 1e9
    gsum = np.concatenate([[0], np.cumsum(gaps)])
    # A gap between samples k and k+1 lies inside the window when a <= k < b - 1.
    ok &= (gsum[np.maximum(b - 1, a)] - gsum[a]) == 0
    f_mean = (csum[b] - csum[a]) / np.maximum(count, 1)[:, None]
    p0 = traj.interpolate(starts)
    p1 = traj.interpolate(ends)
    mid = traj.interpolate(starts + w_ns // 2)
    v_world = (p1.positions_xyz - p0.positions_xyz) / window_s
    v_body = mid.rotations.inv().apply(v_world)
    return f_mean[ok, :2], v_body[ok, :2]


def fit_rotor_drag(f_xy: np.ndarray, v_xy: np.ndarray, window_s: float, source: str) -> DragFit:
    """Least-squares ``f = -mu v + b`` over both axes (one mu, a bias per axis).

    Raises:
        CalibrationError: too few windows, or velocities that hardly vary.
    """
    f_xy = np.asarray(f_xy, np.float64)
    v_xy = np.asarray(v_xy, np.float64)
    n = len(f_xy)
    if n < MIN_WINDOWS:
        raise CalibrationError(f"{source}: only {n} windows of {window_s:g} s with IMU samples and a trajectory "
                               f"(need {MIN_WINDOWS}): fly longer, or give a trajectory that covers the flight")
    speed_std = float(np.sqrt(np.mean(np.var(v_xy, axis=0))))
    if speed_std < MIN_SPEED_SPREAD_MPS:
        raise CalibrationError(f"{source}: the horizontal body velocity hardly varies ({speed_std:.3f} m/s std, need "
                               f"{MIN_SPEED_SPREAD_MPS} m/s): fly back and forth at changing speeds to calibrate drag")
    # Columns: -v (slope mu), 1 on x rows, 1 on y rows.
    A = np.zeros((2 * n, 3))
    A[:n, 0], A[n:, 0] = -v_xy[:, 0], -v_xy[:, 1]
    A[:n, 1] = 1.0
    A[n:, 2] = 1.0
    y = np.concatenate([f_xy[:, 0], f_xy[:, 1]])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    dof = max(2 * n - 3, 1)
    s2 = float(res @ res) / dof
    cov = s2 * np.linalg.inv(A.T @ A)
    centred = np.concatenate([f_xy[:, 0] - f_xy[:, 0].mean(), f_xy[:, 1] - f_xy[:, 1].mean()])
    explained = 1.0 - float(res @ res) / max(float(centred @ centred), 1e-12)
    per_axis = np.zeros(2)
    for k in range(2):
        Ak = np.column_stack([-v_xy[:, k], np.ones(n)])
        per_axis[k] = np.linalg.lstsq(Ak, f_xy[:, k], rcond=None)[0][0]
    return DragFit(
        rotor_drag_per_s=float(coef[0]), standard_error_per_s=float(math.sqrt(cov[0, 0])), bias_mps2=coef[1:3].copy(),
        residual_mps2=float(math.sqrt(s2)), per_axis_per_s=per_axis, explained=explained, n_windows=n, window_s=float(window_s),
        speed_std_mps=speed_std, velocity_body=v_xy, specific_force=f_xy, source=source,
    )


def check_window(window_s: float) -> None:
    """Raise CalibrationError unless ``window_s`` is a positive number of seconds."""
    if not (window_s > 0 and math.isfinite(window_s)):
        raise CalibrationError(f"--window {window_s:g}: expected a positive number of seconds")


def calibrate_rotor_drag(recording: Path, trajectory: Path | None = None, window_s: float = 1.0) -> DragFit:
    """Fit the rotor-drag coefficient of the flight in ``recording`` (see the module docstring).

    Args:
        recording: recording folder or bag with an ``/imu`` topic.
        trajectory: TUM file of the flight (map frame, any rate); None = the recording's
            ``/ground_truth``.
        window_s: averaging window, seconds (longer than the trajectory's sample spacing).

    Raises:
        CalibrationError, BagError, TrajectoryError: no trajectory, an unreadable file, a flight
            that cannot calibrate the model (the message says which and why).
    """
    from tofslam.io.bag import open_recording
    from tofslam.io.tum import read_tum

    check_window(window_s)
    rec = open_recording(Path(recording))
    imu = rec.imu()
    if trajectory is not None:
        traj = read_tum(Path(trajectory))
        source = str(trajectory)
    else:
        traj = rec.ground_truth()
        if traj is None:
            raise CalibrationError(f"{recording}: no /ground_truth in the recording; give the flight's trajectory "
                                   "with --trajectory FILE.tum")
        source = f"{recording} (/ground_truth)"
    if len(traj) < 2:
        raise CalibrationError(f"{source}: the trajectory has fewer than 2 poses")
    spacing = float(np.median(np.diff(traj.stamps_ns))) * 1e-9
    if spacing > window_s:
        raise CalibrationError(f"{source}: poses {spacing:.2f} s apart, longer than the {window_s:g} s window "
                               f"(use --window {math.ceil(2 * spacing)} or more)")
    f_xy, v_xy = window_means(imu.stamps_ns, imu.linear_acceleration_xyz, traj, window_s)
    return fit_rotor_drag(f_xy, v_xy, window_s, source)


def vehicle_yaml_text(fit: DragFit) -> str:
    """``vehicle.yaml`` for the calibrated vehicle (read by the SLAM beside a recording)."""
    return (
        "# Rotor drag calibrated by `tofslam calibrate drag` (the SLAM's rotor-drag aided navigator,\n"
        "# imu.rotor_drag): horizontal body specific force = -rotor_drag_per_s x body airspeed + bias.\n"
        f"# trajectory: {fit.source}\n"
        f"# {fit.n_windows} windows of {fit.window_s:g} s; standard error {fit.standard_error_per_s:.4f} 1/s; "
        f"residual {fit.residual_mps2:.4f} m/s^2; explained {fit.explained:.2f};\n"
        f"# per axis: x {fit.per_axis_per_s[0]:.4f}, y {fit.per_axis_per_s[1]:.4f} 1/s; "
        f"bias x {fit.bias_mps2[0]:.4f}, y {fit.bias_mps2[1]:.4f} m/s^2\n"
        f"rotor_drag_per_s: {fit.rotor_drag_per_s:.6g}\n"
    )


def plot_fit(fit: DragFit, path: Path) -> Path:
    """PNG: window-mean specific force against body velocity, per axis, with the fitted line."""
    from matplotlib.figure import Figure

    from tofslam.io.output import save_figure

    fig = Figure(figsize=(10, 4.2))
    axes = fig.subplots(1, 2)
    for k, (ax, name) in enumerate(zip(axes, ("x", "y"))):
        v = fit.velocity_body[:, k]
        ax.scatter(v, fit.specific_force[:, k], s=6, alpha=0.5, label=f"{fit.window_s:g} s windows")
        xs = np.linspace(float(v.min()), float(v.max()), 2)
        ax.plot(xs, -fit.rotor_drag_per_s * xs + fit.bias_mps2[k], "r-",
                label=f"-{fit.rotor_drag_per_s:.3f} v + {fit.bias_mps2[k]:.3f}")
        ax.set_xlabel(f"body velocity {name} [m/s]")
        ax.set_ylabel(f"specific force {name} [m/s$^2$]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"rotor drag {fit.rotor_drag_per_s:.4f} ± {fit.standard_error_per_s:.4f} 1/s, residual "
                 f"{fit.residual_mps2:.3f} m/s$^2$ ({fit.n_windows} windows)")
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)
