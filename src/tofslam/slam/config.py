"""Configuration of the 2D SLAM: one strict model, defaults per sensor-mode family.

Families (chosen from the recording with ``family: auto``; never per dataset):

* ``dense``: the simulated dense LIDAR pair (the thesis's "unfiltered" row).
* ``multizone``: VL53L1X arrays at 4x4 or 3x3 zones per sensor.
* ``sparse``: 2x2 or 1x1 zones per sensor (a dozen readings per read-out cycle).

A user config (``--config FILE.yaml``) holds only the keys it changes; it is merged over the
family's defaults and validated strictly (an unknown key is an error naming it and its line).
The effective config is written into every run folder.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, model_validator

from tofslam.config import StrictModel, deep_merge, read_yaml, validate_model
from tofslam.errors import ConfigError

Family = Literal["dense", "multizone", "sparse"]


class RangeFilterConfig(StrictModel):
    """Which readings enter a scan (Cartographer's min/max range and min_z/max_z)."""

    min_range_m: float = Field(0.05, ge=0.0, description="readings closer than this are dropped")
    max_hit_range_m: float | None = Field(
        None, gt=0.0,
        description="readings at or beyond this add free space only; null = the sensors' reach found in the recording",
    )
    cut_at_mode_reach: bool = Field(
        True,
        description="valid readings at or beyond a sensor's mode reach (from the layout.yaml beside the recording) count "
                    "as no target: the VL53L1X compresses them toward the reach (thesis 4.1.2: 2.75 m at a true 3 m). "
                    "Measured on thesis-2d-physical: 9 -> 13 of 17 rows tracked. Not applied to recordings emulated with the "
                    "thesis reading model (its config.yaml beside them), which is exact up to its max range",
    )
    mode_reach_hit_share: float = Field(
        0.93, gt=0.0, le=1.0,
        description="with cut_at_mode_reach, valid readings count as hits only below this share of their mode's "
                    "reach, and as no target from there on. The reach is where the compression starts for a target "
                    "facing the zone; an oblique wall returns less signal (the cos of its incidence) and is "
                    "compressed from reach * sqrt(cos) on: 0.93 of the reach at 30 deg. benchmarks/reading_accuracy.py "
                    "--by reported, thesis-2d-physical's 8 x 3x3 220 ms recordings at seed 0 (reach 2.5 m): readings "
                    "reported at 2.325-2.4 and 2.4-2.5 m were 3.8 and 8.5 cm short on average in thesis-b (3.8 and "
                    "7.0 in thesis-a), 17 and 36 % of them more than 10 cm off (16 and 28), against 0.4 cm and 2 % "
                    "(1.3 cm, 4.6 %) at 2-2.25 m. Measured on the 14 multizone rows (cumulated RMS summed, capped at "
                    "3 m): thesis-2d-physical seeds 0-2 666.2 -> 647.6 cm, thesis-b at worst 0.58 / 0.54 / 0.44 -> "
                    "0.28 / 0.27 / 0.39 m; office-c seeds 0-4 2082.6 -> 1879.2 cm, runs lost 12 -> 11 of 25. Held "
                    "out: physical seeds 3-4 677.2 -> 643.7 cm; warehouse-d seeds 0-2 3211.5 -> 2670.8 cm (13 of 15 "
                    "lost either way); few-sensors' 4- and 5-sensor rows 201.8 -> 246.5 cm (worse). Chosen with the "
                    "1x1 and 2x2 rows in the sums (870.6 cm at 1.0): 0.85 and 0.90 lost thesis-b at seed 0 (1128.7, "
                    "1143.4 cm), 0.96 gave 841.3 cm and office-c 2059.5 cm. The sparse family keeps 1.0",
    )
    free_space_reach_m: float | None = Field(
        1.0, gt=0.0,
        description="length of the free-space ray of a no-target reading; null = the reach found in the recording. A "
                    "VL53L1X zone without a valid target only says no return was strong enough: a dark or oblique wall "
                    "well inside the reach fails too, and free space cast to the reach erases it. Measured on thesis-a "
                    "(studies thesis-2d and thesis-2d-physical, 33 sparse rows): 1.0 m tracked 8 of 16 physical-model "
                    "rows against 0 at the reach (2 at 1.5 m, 6 at 0.5 m) and kept the thesis-model rows as they were",
    )
    sigma_fail_hits: bool = Field(
        True,
        description="readings of status 1 (sigma fail) that carry a range are hits. A VL53L1X reports the range of a "
                    "zone whose returns spread beyond its sigma limit (a wall's edge, an oblique wall across a wide cone): "
                    "the signal-weighted blend, which the thesis's reading model uses for every zone. Off, they count as "
                    "no target (free space to free_space_reach_m). Measured on thesis-2d-physical (48 % of 1x1 readings, "
                    "cumulated RMS summed over 16 rows, capped at 3 m): seeds 0-2 2192 -> 1116 cm, lost 4 -> 2; held-out "
                    "seeds 3-4 1878 -> 1055 cm, lost 4 -> 1; 13 x 1x1 tracked at 4 of 5 seeds (lost at all 5 before)",
    )
    sigma_fail_reach_share: float | None = Field(
        None, gt=0.0, le=1.0,
        description="sigma-fail hits (sigma_fail_hits) only below this share of their sensor's hit limit (its mode's "
                    "reach with cut_at_mode_reach, else the recording's; no cut when neither is known); farther sigma-fail "
                    "readings are dropped, neither hit nor free space. null = up to the limit of valid readings",
    )
    drop_reach_smear_m: float | None = Field(
        None, gt=0.0,
        description="width of the band below the largest reading checked for a smear toward the reach "
                    "(slam.readings.estimate_reach): when it holds more than twice the readings of the band before it, "
                    "its readings are dropped, neither hit nor free space; null = not checked. The rule assumes readings "
                    "thin out with range; a flight that spends most of its time 3.5-4 m from every wall would lose real "
                    "readings to it (zoned VL53L1X modes reach about 2.5 m, so real multizone data does not get there)",
    )
    min_z_m: float = Field(-0.3, description="points lower than this relative to the drone (gravity-aligned) are floor hits, dropped")
    max_z_m: float = Field(0.3, description="points higher than this relative to the drone are ceiling hits, dropped")
    voxel_size_m: float = Field(0.0, ge=0.0, description="2D voxel filter of the hits of one scan (0 = off; used for dense clouds)")
    max_free_rays_per_scan: int = Field(400, ge=0, description="free-space-only rays kept per scan (evenly sub-sampled)")

    @model_validator(mode="after")
    def _check(self) -> RangeFilterConfig:
        if self.min_z_m >= self.max_z_m:
            raise ValueError(f"min_z_m ({self.min_z_m}) must be below max_z_m ({self.max_z_m})")
        return self


class ImuConfig(StrictModel):
    """Attitude filter and motion prediction (Cartographer's ImuTracker + PoseExtrapolator)."""

    gravity_time_constant_s: float = Field(
        20.0, gt=0.0,
        description="attitude filter: how slowly the accelerometer corrects the gyro-propagated roll/pitch; a "
                    "short constant absorbs real accelerations into the tilt (the velocity change over t comes out "
                    "tau/t (1 - e^-t/tau) of the truth: 0.79 at 2 s over 1 s, 0.975 at 20 s), a long one leaves a "
                    "roll/pitch gyro bias b a tilt error b tau (a slow horizontal bias the motion filter's bias "
                    "state absorbs)",
    )
    max_accel_deviation_ratio: float = Field(
        0.15, gt=0.0, description="accelerometer not used for gravity when |f| differs from g by more than this share"
    )
    use_accelerometer_velocity: bool = Field(
        True, description="propagate horizontal velocity with the accelerometer between scans (else constant velocity)"
    )
    accel_noise_mps2: float = Field(
        1.0, gt=0.0, description="motion filter: white horizontal acceleration noise (IMU noise, tilt error, model error)"
    )
    accel_bias_walk_mps2_per_sqrt_s: float = Field(
        0.02, ge=0.0, description="motion filter: random walk of the horizontal accelerometer bias (tilt error)"
    )
    initial_velocity_sigma_mps: float = Field(0.3, gt=0.0, description="motion filter: initial velocity uncertainty")
    initial_accel_bias_sigma_mps2: float = Field(0.2, gt=0.0, description="motion filter: initial bias uncertainty")
    max_gap_s: float = Field(0.1, gt=0.0, description="IMU gaps longer than this are logged and mark the scans they touch")
    rest_bias_window_s: float = Field(
        0.0, ge=0.0,
        description="gyro bias = mean rate over the first this-many seconds if the drone is at rest then (0 = off; "
                    "off by default: the rest test cannot tell a hovering start from a grounded one, and the simulated "
                    "flights start hovering, whose mean rate of ~0.002 rad/s would be subtracted as a false bias)",
    )
    rest_max_rate_rad_s: float = Field(0.02, gt=0.0, description="at rest: mean gyro rate on every axis below this")
    rest_max_accel_std_mps2: float = Field(0.2, gt=0.0, description="at rest: accelerometer std below this")
    yaw_bias_time_constant_s: float = Field(
        30.0, ge=0.0,
        description="z-gyro bias estimated online from matched yaw vs integrated gyro, with this time constant (0 = off)",
    )
    estimator: Literal["ins", "complementary"] = Field(
        "ins",
        description="ins: error-state Kalman filter over the full IMU state, corrected by every matched scan "
                    "(tofslam.slam.ins); complementary: gravity-corrected attitude filter + horizontal Kalman filter",
    )
    gyro_noise_density_rad_s_sqrt_hz: float = Field(
        1.0e-4, gt=0.0, description="ins: gyro white noise (datasheet); the IMU message's covariance replaces it when given"
    )
    gyro_bias_walk_rad_s2_sqrt_hz: float = Field(2.0e-5, ge=0.0, description="ins: gyro bias random walk")
    map_yaw_sigma_deg: float = Field(
        0.0, ge=0.0,
        description="ins: std of the matched yaw's slowly varying error, deg. A matched yaw is measured against maps "
                    "built from earlier matches, and a scan much like the last ones (a drone at rest, a slow turn) "
                    "is matched with much the same error: its error is not white. With this the navigator holds "
                    "that error as a state of its own (the matched yaw = the heading + it; first-order Gauss-Markov, "
                    "correlation time map_yaw_time_s), and the gyro bias learns only a yaw trend that outlasts it. "
                    "0 = the matched yaw's errors are white (a young map's offset is learnt as a gyro bias). "
                    "Family defaults: dense 0.1 deg / 3 s (30 sweeps a second), multizone and sparse 0",
    )
    map_yaw_time_s: float = Field(10.0, gt=0.0, description="ins: correlation time of map_yaw_sigma_deg's error, s")
    wind_sigma_mps: float | None = Field(
        None, gt=0.0,
        description="ins, with rotor_drag: the std of the horizontal air velocity (draughts, the rotors' own wash off "
                    "walls), a first-order Gauss-Markov state per map axis of correlation time wind_time_s. The "
                    "drag measures the airspeed, and a wind correlated over seconds taken as white noise at every "
                    "match counts the same error many times over. null = not modelled",
    )
    wind_time_s: float = Field(2.0, gt=0.0, description="ins: correlation time of wind_sigma_mps's air velocity, s")
    accel_noise_density_m_s2_sqrt_hz: float = Field(
        2.0e-3, gt=0.0, description="ins: accelerometer white noise (datasheet); the message's covariance replaces it when given"
    )
    accel_bias_walk_m_s3_sqrt_hz: float = Field(4.0e-4, ge=0.0, description="ins: accelerometer bias random walk")
    use_message_covariance: bool = Field(
        True, description="ins: take the white-noise densities from the IMU messages' covariance when it is not zero"
    )
    level_window_s: float = Field(
        1.0, gt=0.0,
        description="ins: the initial roll/pitch come from the mean specific force over this first stretch, each sample "
                    "turned back to the first with the gyro; right while the drone's velocity changes little in it (at "
                    "rest or hovering; a change of dv m/s tilts it by dv / (g * window) rad)",
    )
    initial_tilt_sigma_deg: float = Field(1.0, gt=0.0, description="ins: roll/pitch uncertainty after levelling")
    level_ties_accel_bias: bool = Field(
        False,
        description="ins: the initial tilt error carries the levelling's image of the accelerometer bias, fully "
                    "correlated with it (initial_tilt_sigma_deg is then the levelling's own error on top); false = "
                    "the two independent. Measured on the 14 multizone rows (cumulated RMS summed, capped at 3 m): "
                    "thesis-2d-physical seeds 0-2 647.6 -> 583.9 cm, office-c seeds 0-4 1879.2 -> 1672.0 cm, "
                    "house-e's ToF rows seeds 0-2 1181.7 -> 926.6 cm (lost 4 -> 5), but thesis-2d seeds 0-2 (a "
                    "noise-free IMU) 352.5 -> 466.6 cm with thesis-b lost at seed 0: off until a default serves both",
    )
    initial_gyro_bias_sigma_rad_s: float = Field(
        0.001, gt=0.0,
        description="ins: initial gyro bias uncertainty: a calibrated MEMS gyro's turn-on residual (0.05 deg/s, "
                    "the simulator's IMU). Looser lets a few matches' errors move the bias, so the tilt and then the "
                    "velocity run away where a scan fixes one axis only. Measured 0.005 -> 0.001 over seeds 0-3: "
                    "thesis-2d sums 732 -> 686 cm (3 seeds), physical 2538 -> 2454 (rows capped at 1 m, 4 seeds, "
                    "as many lost), office-c physical 0 -> 2 of 3 layouts tracked (thesis model 79 -> 129 cm)",
    )
    gap_accel_sigma_mps2: float = Field(2.0, ge=0.0, description="ins: unknown acceleration assumed across an IMU gap")
    gap_rate_sigma_rad_s: float = Field(0.5, ge=0.0, description="ins: unknown rotation rate assumed across an IMU gap")
    max_speed_mps: float = Field(
        4.0, gt=0.0,
        description="ins: a horizontal speed above this (beyond the planner's 3 m/s limit) means the filter has "
                    "diverged: its velocity is restarted at zero and the node flagged 'diverged'",
    )
    drag_divergence_mps: float | None = Field(
        0.5, gt=0.0,
        description="ins: the navigator has diverged when the airspeed the rotor drag implies (with a drag "
                    "coefficient) differs from its velocity by more than this on average over "
                    "drag_divergence_window_s, and beyond drag_divergence_chi2 of the gap's own covariance (an "
                    "accelerometer bias not yet estimated leaves a gap of bias / drag coefficient); it is then "
                    "restarted and flagged 'diverged' as for max_speed_mps. Catches a navigator that runs away at "
                    "a plausible speed with a map built from its own velocity. Measured (office-c, seeds 0-4, 30 "
                    "runs): runs ending more than 10 m off 7 -> 5, the worst 163 -> 38 m; thesis-2d seeds 0-2 and "
                    "thesis-2d-physical seeds 0-4 unchanged but for one lost 1x1 run (19 -> 23 m). null = off",
    )
    fade_after_inconsistent: float | None = Field(
        None, ge=1.0,
        description="ins: a match beyond matcher.max_innovation_chi2 right after another one first scales the "
                    "navigator's covariance by its chi^2 over that gate, at most this many times (a fading-memory "
                    "filter: two disagreements in a row say the prediction was the overconfident one). null = off. "
                    "Measured at 10 on the multizone rows (cumulated RMS summed, runs capped at 3 m): thesis-2d "
                    "seeds 0-2 and 3-4 and thesis-b 3-5 unchanged (no two in a row); office-c seeds 0-4 2190 -> "
                    "2033 cm, lost 14 -> 13 of 25, but its worst run 13.3 -> 36.4 m off; warehouse-d 3321 -> 3385 "
                    "cm (all lost either way, the worst 30 -> 85 m); thesis-2d-physical 687.9 -> 706.7 cm and "
                    "held out 683.0 -> 710.8 cm: not on by default",
    )
    drag_divergence_window_s: float = Field(2.0, gt=0.0, description="ins: the window of that average")
    drag_divergence_chi2: float = Field(
        13.8, gt=0.0, description="ins: the mean gap's chi^2 (2 dof) against its covariance must exceed this too"
    )
    vertical_velocity_sigma_mps: float = Field(
        0.5, gt=0.0, description="ins: zero-vertical-velocity pseudo-measurement at each scan (the height is not measured)"
    )
    rotor_drag: bool = Field(
        True,
        description="ins: rotor-drag velocity aiding. A multirotor's horizontal body specific force is -drag x body "
                    "airspeed (+ accelerometer bias), so the accelerometer measures the velocity where the scans leave "
                    "it open (a corridor, a room wider than the reach). Needs the drag coefficient: "
                    "rotor_drag_per_s, or the vehicle.yaml beside the recording (a simulated flight carries one; "
                    "`tofslam calibrate drag` writes one for a real vehicle); without either it is off",
    )
    rotor_drag_unmatched: bool = Field(
        True,
        description="ins: a scan that could not be matched (too few hits) gets the drag measurement alone. Measured "
                    "(rows capped at 3 m): thesis-2d-physical seeds 0-2 2381 -> 2192 cm, rows tracked 45 -> 47 of 51 "
                    "(thesis-b 122 -> 55 and 96 -> 38 cm at seeds 1 and 2); office-c seeds 0-4 5458 -> 5306 cm; "
                    "thesis-2d (noise-free IMU, which the navigator's default noise overstates) seeds 0-2 220 / 236 / 251 "
                    "-> 234 / 244 / 254 cm, targets 13 / 10 / 10 -> 13 / 9 / 10, thesis-b 43 -> 57 cm and lost at seed 0",
    )
    rotor_drag_per_s: float | None = Field(
        None, gt=0.0,
        description="ins: the vehicle's drag coefficient (1/s: linear drag force / mass / airspeed, from a "
                    "calibration flight, `tofslam calibrate drag`); null = from vehicle.yaml beside the recording",
    )
    rotor_drag_sigma_mps2: float = Field(
        0.03, gt=0.0,
        description="ins: std of the drag model's specific force (gusts, unmodelled aerodynamics; the simulator's "
                    "wind leaves 0.02 m/s^2)",
    )
    rotor_drag_window_s: float = Field(0.2, gt=0.0, description="ins: the specific force is averaged over this window")
    rotor_drag_when: Literal["always", "weak_match", "open_direction"] = Field(
        "open_direction",
        description="ins: where the drag measurement is applied: at every match; at matches that leave the velocity "
                    "open (degenerate, or flagged low-score / unmapped); or, on a degenerate match, only along its "
                    "open direction (flagged matches: fully). Measured (physical seeds 0-2 / office-c seeds 0-2 / "
                    "thesis-2d seed 0, rows capped at 3 m): off 2328 / 3875 / 209 cm; always 2136 / 3074 / 229; "
                    "weak_match 2319 / 2874 / 223; open_direction 2381 / 3250 / 220 with thesis-2d's targets kept "
                    "(13) and office-c runs over 10 m off 10 -> 4 of 18 (mu 0.133 1/s, the simulator's vehicle)",
    )


class ScanConfig(StrictModel):
    """How many read-out cycles form one scan."""

    min_readings: int = Field(60, ge=3, description="accumulate read-out cycles until a scan holds this many readings")
    min_duration_s: float = Field(0.15, ge=0.0, description="and spans at least this long (several cycles of fast sensors)")
    max_duration_s: float = Field(0.6, gt=0.0, description="but never longer than this")
    min_hits: int = Field(6, ge=3, description="a scan with fewer hits is not matched (prediction only, low quality)")


class SurfaceConfig(StrictModel):
    """Surface completion for sparse zones: hits likely on one wall are joined by hit samples.

    A fixed zone sweeps along a wall as the drone moves, and horizontally adjacent zones of one
    sensor see neighbouring stretches of the same wall; a submap holding only the isolated hit
    cells would pull every new scan back onto the old dots (the matcher's minimum sits at
    "no motion"). Joining consecutive hits of one zone, and hits of adjacent zones in one
    read-out, with hit samples makes walls continuous in the grid.
    """

    enabled: bool = True
    max_link_distance_m: float = Field(0.5, gt=0.0, description="hits farther apart are not joined (doorways, corners)")
    max_link_time_s: float = Field(0.6, gt=0.0, description="consecutive hits of one zone further apart in time are not joined")
    join_adjacent_zones: bool = Field(True, description="also join horizontally adjacent zones of one sensor in one read-out")


class GridConfig(StrictModel):
    """Probability grid of a submap (Cartographer's probability_grid_range_data_inserter)."""

    resolution_m: float = Field(
        0.05, gt=0.0,
        description="cell size. On 10 cm cells (the former multizone default) the matcher lagged the true motion "
                    "by ~1 cm per scan even against a map built from true poses (cell quantization at the frontier of "
                    "new walls), and maps came out 2-3 % small. Measured (thesis-2d, 8 x 3x3 220 ms 2.75 m): 10 cm "
                    "28 cm, 5 cm 10.3 cm, 3 cm 5.6 cm; but 3 cm fails the synthetic box-world loop (38 cm against "
                    "3.1 cm on 5 cm): too few hits per cell to shape the walls. 5 cm holds on both",
    )
    hit_probability: float = Field(0.62, gt=0.5, lt=1.0)
    miss_probability: float = Field(0.4, gt=0.0, lt=0.5)
    min_probability: float = Field(0.1, gt=0.0, lt=0.5)
    max_probability: float = Field(0.9, gt=0.5, lt=1.0)
    unknown_probability: float = Field(
        0.5, gt=0.0, lt=1.0,
        description="what the matcher sees in unobserved cells: 0.5 = neutral, so observed free space (below 0.5) repels points",
    )
    match_floor_probability: float = Field(
        0.1, gt=0.0, lt=1.0,
        description="the matchers see max(p, this); 0.5 would make free and unknown alike (measured worse: free space disambiguates)",
    )
    free_ray_stop_probability: float = Field(
        0.6, gt=0.5, lt=1.0, description="a no-target ray stops at a cell already believed occupied above this"
    )
    no_target_spares_hits: bool = Field(
        True,
        description="free space of no-target readings never lowers a cell that has a hit, before or after: a cell's "
                    "first hit takes back what no-target rays carved into it, and they stop at cells with a hit. "
                    "Measured (seeds 0/1/2): thesis-2d-physical sum 818/834/802 -> 790/784/754 cm, motion scale "
                    "0.979 -> 0.983; thesis-2d 203/247/236 -> 209/248/245 cm",
    )


class SubmapConfig(StrictModel):
    num_scans: int = Field(40, ge=2, description="scans inserted into a submap before the next one starts (two overlap)")


class MatcherConfig(StrictModel):
    """Least-squares scan matcher on the smooth grid (Cartographer's ceres_scan_matcher)."""

    occupied_space_weight: float = Field(1.0, gt=0.0)
    translation_weight: float = Field(
        0.75, ge=0.0, description="pull toward the predicted position, per metre (2.0 measured worse with the matched node position)"
    )
    rotation_weight: float = Field(20.0, ge=0.0, description="pull toward the IMU-predicted yaw, per radian")
    max_iterations: int = Field(20, ge=1)
    degeneracy_ratio: float = Field(
        0.1, ge=0.0, lt=1.0,
        description="min/max eigenvalue of the translation information below which a direction is degenerate. With the "
                    "pull along walls scaled down (wall_window_cells) a corridor's information is honest and 0.2 flagged "
                    "too much: 0.2 / 0.1 / 0.05 measured 258 / 202 / 196 cm summed over thesis-2d and 953 / 857 / 863 over "
                    "thesis-2d-physical",
    )
    degeneracy_from: Literal["gradient", "geometric", "either"] = Field(
        "either",
        description="information the degeneracy is judged on: the matcher's Gauss-Newton information at the optimum "
                    "(gradient), the wall normals of the map under the scan's points, point-to-line ICP's "
                    "(geometric; wall_window_cells, at least 2, either side of each point), or both (either: "
                    "degenerate when one of them is below degeneracy_ratio, along the weaker one's direction). "
                    "gradient -> either measured, cumulated RMS summed over the multizone rows (capped at 3 m): "
                    "thesis-2d seeds 0-2 450 -> 395 cm, its thesis-b seeds 3-5 159 -> 98 cm (lost 2 -> 0), "
                    "thesis-2d-physical seeds 0-2 776 -> 746 cm and held-out 3-4 773 -> 827 cm, office-c seeds 0-4 "
                    "2600 -> 2479 cm. geometric alone: 390, 83, 841, 854, 2313 cm (the physical model's noisy walls "
                    "are mapped thick, less straight, so its corridors keep information along them)",
    )
    low_score: float = Field(0.45, ge=0.0, le=1.0, description="a match scoring below this marks a low-quality node")
    max_unmapped_share: float = Field(
        0.5, gt=0.0, le=1.0, description="a scan with more of its hits in never-observed cells is flagged (drift risk)"
    )
    max_innovation_chi2: float = Field(
        13.8, gt=0.0, description="a match farther from the IMU prediction than this chi^2 (2 dof; 13.8 = 0.1 %) is flagged"
    )
    wall_window_cells: int = Field(
        2, ge=0, le=5,
        description="cells either side of each point over which the local wall direction is found; the matcher's pull "
                    "along a straight wall is scaled down (kept at corners, and at wall ends the grid saw as free, such "
                    "as door jambs, when skip_unknown is on). 0 = off",
    )
    skip_unknown: bool = Field(
        True,
        description="points in never-observed cells get no gradient (their misfit still counts in the residual scale). "
                    "At the frontier of a half-seen wall the smooth grid pulls new points back along the wall, against "
                    "the motion: the matcher trailed and maps came out small (2.5 cm range noise: 4.9 % against 2.2 %). "
                    "Measured: thesis-2d 8 x 3x3 220 ms 2.75 m 11.1 -> 5.7 cm, thesis-2d-physical 13 -> 14 of 17 tracked",
    )
    position_sigma_m: float = Field(
        0.03, gt=0.0,
        description="floor of a matched position's std in every direction (the fit's own covariance below it is "
                    "raised to it); family defaults: dense 0.03, multizone 0.01, sparse 0.002 m"
    )
    yaw_sigma_deg: float = Field(
        0.5, gt=0.0, description="ins: floor of the matched yaw's standard deviation (a perfect fit is not exact)"
    )
    keep_matched_position: bool = Field(
        True,
        description="the node takes the matched position (true) or the motion filter's fused one (false; measured worse: "
        "the filter's prediction lags the motion, and fusing it on top of the prior pull shortens every step)",
    )
    free_space_weight: float = Field(
        0.0, ge=0.0,
        description="cost of a sample seen empty (no-target cone, or before a hit) landing on an occupied cell, relative to a hit's "
        "(0 = off; 0.5-2.0 measured no gain on thesis-a/b 8-sensor rows)",
    )
    edge_hit_weight: float = Field(
        1.0, gt=0.0, le=1.0,
        description="weight in the match of a zone hit at a range edge: a horizontal neighbour zone of the same sensor "
                    "and read-out reported no target, or a range more than edge_range_step_m away. Such a zone straddles "
                    "a wall's end or a step, and its range blends both (1 = every hit alike; 0.3 and 0.6 measured worse on "
                    "thesis-a, whose corridors are held along their length by such edges: door frames, corners)",
    )
    edge_range_step_m: float = Field(
        0.3, gt=0.0, description="range difference between horizontal neighbour zones that makes both edge hits"
    )
    free_space_hit_margin_m: float = Field(0.2, ge=0.0, description="free samples of a hit ray stop this short of the hit")
    free_space_max_rays: int = Field(300, ge=0, description="rays per scan whose free samples enter the match (evenly sub-sampled)")


class CorrelativeConfig(StrictModel):
    """Real-time correlative search before least squares (Olson 2009)."""

    mode: Literal["auto", "always", "never"] = Field(
        "auto", description="auto = when the prediction is uncertain (start, gaps, low previous score)"
    )
    linear_window_m: float = Field(0.2, gt=0.0)
    angular_window_deg: float = Field(8.0, gt=0.0)
    translation_delta_cost_weight: float = Field(0.1, ge=0.0)
    rotation_delta_cost_weight: float = Field(0.1, ge=0.0)


class MotionFilterConfig(StrictModel):
    """A scan is inserted into the submaps only after this much motion (Cartographer's motion_filter)."""

    max_time_s: float = Field(5.0, gt=0.0)
    max_distance_m: float = Field(0.05, ge=0.0)
    max_angle_deg: float = Field(1.0, ge=0.0)


class LoopClosureConfig(StrictModel):
    """Constraints of nodes against finished submaps by branch-and-bound search (Hess et al. 2016)."""

    enabled: bool = True
    sampling_ratio: float = Field(0.3, gt=0.0, le=1.0, description="share of node/submap pairs searched")
    max_distance_m: float = Field(
        1.5, gt=0.0,
        description="only submaps seen from a node this close to the node's estimate are searched. A zone reading depends "
                    "on where it was seen from (the cone's footprint on corners and oblique walls): matched against a "
                    "submap seen from farther away, a node is pulled toward that submap's viewpoints (measured on "
                    "thesis-a, 13 x 4x4 30 Hz: closure error median 1 cm within 0.6 m of a viewpoint, 18 cm at "
                    "1.5-2.5 m, always toward the submap). Measured: 13 x 4x4 30 Hz 19.3 -> 7.6 cm (4 m from the "
                    "submap's centre, the former rule)",
    )
    linear_window_m: float = Field(1.0, gt=0.0)
    angular_window_deg: float = Field(15.0, gt=0.0)
    min_score: float = Field(0.6, gt=0.0, lt=1.0)
    branch_and_bound_depth: int = Field(6, ge=1, le=10)
    min_hits: int = Field(20, ge=3, description="nodes with fewer hits are not searched")
    skip_degenerate: bool = Field(True, description="do not search nodes whose scan is degenerate (corridor aliasing)")
    huber_k: float = Field(1.0, gt=0.0, description="robust kernel threshold in standard deviations (robust_kernel's k)")
    robust_kernel: Literal["huber", "cauchy"] = Field(
        "huber",
        description="the closures' robust kernel: huber (weight k / |r| beyond k sigmas: a far closure keeps a linear "
                    "pull) or cauchy (weight 1 / (1 + (r / k)^2): a far closure's pull fades). Cauchy at k = 2 (the "
                    "Huber-at-1 weight at 3 sigmas, a tenth of it at 20) measured worse on the multizone rows, "
                    "cumulated RMS summed: thesis-2d seeds 0-2 352.5 -> 358.4 cm, office-c seeds 0-4 2082.6 -> "
                    "2152.0 cm, though thesis-2d-physical seeds 0-2 666.2 -> 659.6 cm",
    )
    translation_sigma_m: float = Field(
        0.05, gt=0.0, description="a closure's translation sigma (along its best-constrained direction with weak_direction_from)")
    weak_direction_from: Literal["none", "gradient", "geometric", "either"] = Field(
        "none",
        description="shape a closure's translation covariance by its own match (criteria as matcher.degeneracy_from): "
                    "along the least-constrained direction the sigma is translation_sigma_m / sqrt(ratio of the "
                    "translation information's eigenvalues), at most max_weak_sigma_m; none = isotropic",
    )
    max_weak_sigma_m: float = Field(0.5, gt=0.0, description="cap of a closure's sigma along its least-constrained direction")
    rotation_sigma_deg: float = Field(1.0, gt=0.0)
    split_yaw: bool = Field(
        False,
        description="a closure's translation and yaw are two factors, each with its own robust kernel, so that a closure "
                    "off in yaw keeps its translation's pull (false: one factor, one kernel). Family defaults: multizone "
                    "and sparse true, dense false (its row measured the same either way: 19.3 cm over thesis-2d seeds 0-2)",
    )
    optimize_every_n_nodes: int = Field(30, ge=0, description="0 = optimize only at the end")
    final_search_flagged: bool = Field(
        True,
        description="at the end of the run, search every flagged node (low quality, map conflict, unverified, open "
                    "drift) against every finished submap it is near, not a sampled share, and optimize again "
                    "(measured: thesis-2d-physical at held-out seeds 3-4 summed 1085 -> 993 cm, rows lost 1 -> 0; "
                    "office-c at seeds 0-4 3046 -> 2982 cm, tracked 11 -> 12 of 30)",
    )
    final_linear_window_m: float | None = Field(
        None, gt=0.0,
        description="the final search's linear window for the flagged nodes, wider than linear_window_m to reach a node "
                    "that drifted beyond it (the pairs searched online are searched again); null = linear_window_m",
    )
    final_consensus_m: float | None = Field(
        None, gt=0.0,
        description="in the run's last optimization, the untied nodes' closures must agree with each other: each "
                    "implies a correction of the local trajectory (the node's pose the closure gives, composed with "
                    "its local pose's inverse), and closures of nodes in one stretch (chained within "
                    "final_consensus_window_s) should imply much the same one: two agree when each one's correction "
                    "puts the other's node within this many metres of where the other puts it. Of a stretch's "
                    "closures (at least 3) the heaviest set that all agree is kept and the rest left out, when it "
                    "outweighs the heaviest such set among the rest. A stretch back from a "
                    "drift closes against the map from before it and against its own drifted submap, and a "
                    "repeated structure gives wrong closures that agree with nothing else. Each closure votes with "
                    "the share of its submap's nodes that are not untied: a submap built along the drift holds a "
                    "drifted copy of the place it ends in. null = off. Family defaults: multizone 0.5, dense and "
                    "sparse off",
    )
    final_consensus_window_s: float = Field(
        10.0, gt=0.0, description="closures of nodes this close in time are judged together (final_consensus_m)",
    )
    unverified_after_s: float = Field(
        2.0, ge=0.0,
        description="a stretch of low-quality nodes at least this long, timed from the last good node before it (gaps "
                    "of up to unverified_gap_nodes good nodes inside), leaves the pose unverified: the nodes after it "
                    "match a local map built while dead-reckoning, so they are flagged 'unverified' until a loop "
                    "closure ties a node after the stretch to the map from before it (0 = off)",
    )
    unverified_gap_nodes: int = Field(2, ge=0, description="good nodes a low-quality stretch may hold and stay one stretch")
    thin_below_hits: int | None = Field(
        None, ge=0,
        description="flag 'thin' the nodes after a stretch (at least thin_after_s long) of matches on fewer hits than "
                    "this, until a loop closure re-anchors them: dead reckoning in all but name (a room wider than "
                    "the reach). Only reports: the poses do not change. null = min_hits (a scan too thin to close a "
                    "loop with), 0 = off",
    )
    thin_after_s: float = Field(
        4.0, ge=0.0,
        description="the shortest stretch of thin matches that flags 'thin', timed from the last good node before it "
                    "(0 = off). Measured with the flag only (benchmarks/flags_vs_truth.py; share of the nodes more "
                    "than 0.5 m off flagged / of those within 0.3 m): thesis-2d-physical seeds 0-2, 16 ToF rows, "
                    "14.3 / 5.5 % without; 2 s 22.5 / 6.0 %, 4 s 22.5 / 5.7 %; office-c seeds 0-4 46.9 / 16.5 % "
                    "without, 2 s 50.9 / 26.6 %, 4 s unchanged",
    )
    verified_max_residual_m: float = Field(
        0.15, gt=0.0,
        description="a loop closure verifies a stretch only if the optimized graph agrees with it this closely (one the "
                    "robust kernel overruled does not)",
    )
    conflict_share: float = Field(
        0.5, ge=0.0, le=1.0,
        description="flag 'map_conflict' a node when a share this much larger of its hits falls deep in space older "
                    "submaps saw as free than in its own submaps (0 = off), and leave the nodes after it 'unverified' "
                    "until a loop closure re-anchors them. Its own submap was built from the same, possibly drifted, "
                    "poses and agrees with it; a map made earlier of the same place does not. The difference cancels "
                    "the readings no map explains (mixed-zone averages). Measured when it came (benchmarks/"
                    "flags_vs_truth.py, seed 0, before imu.rotor_drag_unmatched): nodes more than 0.5 m off that carry a flag 42 -> 100 % on thesis-2d, 25 -> 54 % on "
                    "thesis-2d-physical, 16 -> 68 % on office-c; nodes within 0.3 m flagged 1.7 -> 6.1, 1.5 -> 3.7, "
                    "0.3 -> 27 %",
    )
    conflict_min_age_s: float = Field(
        10.0, gt=0.0, description="older submaps: finished at least this long before the node (map_conflict)",
    )
    open_drift_m: float = Field(
        8.0, ge=0.0,
        description="flag 'open_drift' the nodes after this much travel along directions their scans left open "
                    "(degenerate: a corridor's length), summed since the last anchor: an accepted closure against a "
                    "submap finished at least conflict_min_age_s before (0 = off). Along such a direction the pose is "
                    "dead reckoning, and a slow drift there agrees with the local map built from it. Measured "
                    "(benchmarks/flags_vs_truth.py; off = more than 0.5 m off, on track = within 0.3 m): office-c seeds "
                    "0/1/2 off nodes flagged 71/63/25 -> 79/82/36 %, on-track 29/6/16 -> 29/25/20 % (the dense row); "
                    "thesis-2d-physical seeds 0/1/2 54/79/92 % (unchanged) and 2.6/5.1/4.2 -> 2.8/5.2/4.2 %; thesis-2d seed 0 100 % and 6.0 -> 6.1 %. "
                    "5 m: 83/88/45 % against 32/25/26 %, physical on-track 8.2 %; 12 m: 75/77/28 % against 29/20/16 %. "
                    "Held out (not used to choose 8 m): office-c seeds 3/4 46/57 -> 67/82 %, on-track 2/13 -> 16/18 %; "
                    "thesis-2d seeds 1/2 unchanged (74/47 %, 5.2/5.6 -> 5.2/5.7 %)",
    )


class PoseGraphConfig(StrictModel):
    """Sparse pose graph (gtsam Pose2 factors) that ties nodes and submaps together."""

    intra_translation_sigma_m: float = Field(0.05, gt=0.0, description="node-in-submap constraints from local SLAM")
    intra_rotation_sigma_deg: float = Field(1.0, gt=0.0)
    degenerate_sigma_m: float = Field(0.5, gt=0.0, description="along a degenerate direction, intra constraints are this loose")
    odometry_translation_sigma_m: float = Field(0.1, gt=0.0, description="between consecutive nodes, per node")
    odometry_rotation_sigma_deg: float = Field(0.5, gt=0.0, description="gyro yaw between consecutive nodes")
    heading_drift_min_span_s: float | None = Field(
        30.0, gt=0.0,
        description="after each optimization, fit the rate at which the loop closures turned the local heading (optimized "
                    "minus local yaw over all nodes, once they span this long and a closure ties a node to a submap "
                    "finished loop_closure.conflict_min_age_s before it) and take it out of the intra-submap and "
                    "odometry yaw constraints of the next one: a z-gyro bias the navigator missed turns the local "
                    "trajectory at that rate, and a sparse scan cannot see it within a submap (null = off). Measured "
                    "on the multizone rows, cumulated RMS summed (capped at 3 m): thesis-2d-physical seeds 0-2 746 -> "
                    "693 cm, held-out seeds 3-4 827 -> 714 cm; thesis-2d seeds 0-2 395 -> 392 cm (thesis-b no longer "
                    "lost at seed 0), thesis-b held-out seeds 3-5 98 -> 98 cm; office-c seeds 0-4 2479 -> 2356 cm, "
                    "tracked 15 -> 17 of 30",
    )
    heading_drift_from_closures: bool = Field(
        False,
        description="with heading_drift_min_span_s: add the drift rate left in the accepted closures' yaw residuals "
                    "(slope over the time from each closure's submap to its node) to the slope of optimized minus "
                    "local yaw; stiff intra/odometry yaw keep the graph from bending the drift out, so that slope "
                    "alone sees only part of it",
    )
    untied_intra_sigma_m: float | None = Field(
        0.5, gt=0.0,
        description="in the run's last optimization, the intra-submap constraints of the nodes the end of the run "
                    "judged untied (map_conflict, unverified, open_drift) are at least this loose, so the closures "
                    "bend those stretches instead of the trusted ones; the nodes keep their flags (their pose is then "
                    "the bend's, not their scans'). null = as stiff as every node's. Measured against null, cumulated "
                    "RMS summed (capped at 3 m): thesis-2d seeds 0-2 586 -> 577 cm (targets 44 -> 43 of 51); "
                    "thesis-2d-physical seeds 0-2 1166 -> 1119 cm, lost 3 -> 1; held out: thesis-2d-physical seeds 3-4 "
                    "993 -> 976 cm, thesis-b seeds 3-5 152 -> 159 cm (lost 1 -> 2), office-c seeds 0-4 2982 -> 2987 cm. "
                    "The multizone family's 100 m leaves those nodes to the odometry between them (with "
                    "loop_closure.final_consensus_m): their intra-submap constraints tie them to submaps that "
                    "their own drifted poses built",
    )
    untied_matched_intra_sigma_m: float | None = Field(
        None, gt=0.0,
        description="the untied nodes whose own scan holds them (not degenerate, at least loop_closure.min_hits "
                    "hits) get this instead of untied_intra_sigma_m: a well-matched stretch keeps its shape in its "
                    "submap and moves with it. null = untied_intra_sigma_m. Family defaults: multizone 2 m, "
                    "dense and sparse null",
    )
    max_iterations: int = Field(50, ge=1)
    online_relative_error_tol: float = Field(
        1e-3, gt=0.0,
        description="the optimizations during the run stop once an iteration lowers the graph's error by less than "
                    "this share (they place the nodes for the closure search and refit the heading drift; the "
                    "output comes from the final ones, which run to gtsam's 1e-5)",
    )


class OutputConfig(StrictModel):
    map_resolution_m: float | None = Field(None, gt=0.0, description="resolution of map.pgm; null = the grid resolution")


class SlamConfig(StrictModel):
    """Everything the 2D SLAM reads. Every key is used; unknown keys are errors."""

    family: Family | Literal["auto"] = "auto"
    seed: int = Field(0, ge=0, description="seeds the loop-closure sampling")
    filter: RangeFilterConfig = RangeFilterConfig()
    imu: ImuConfig = ImuConfig()
    scan: ScanConfig = ScanConfig()
    surfaces: SurfaceConfig = SurfaceConfig()
    grid: GridConfig = GridConfig()
    submaps: SubmapConfig = SubmapConfig()
    matcher: MatcherConfig = MatcherConfig()
    correlative: CorrelativeConfig = CorrelativeConfig()
    motion_filter: MotionFilterConfig = MotionFilterConfig()
    loop_closure: LoopClosureConfig = LoopClosureConfig()
    pose_graph: PoseGraphConfig = PoseGraphConfig()
    output: OutputConfig = OutputConfig()


# Family defaults: only what differs from the model defaults above (which are the multizone ones).
FAMILY_OVERRIDES: dict[str, dict[str, Any]] = {
    "multizone": {
        # A matched position's covariance is the fit's, floored at 1 cm in every direction (the
        # model default, 3 cm, stays for dense clouds: 1.5 cm measured 5.3 -> 7.2 cm there).
        # benchmarks/match_consistency.py on thesis-a's 8 x 3x3 220 ms 2.75 m row: at 3 cm the
        # matches' NEES was 0.07 (thesis model) and 0.50 (physical), far more accurate than stated.
        # Measured 0.03 -> 0.01 m (tofslam study, cumulated RMS summed over rows, capped at 3 m):
        # thesis-2d seeds 0/1/2 218/211/220 -> 183/209/201 cm, targets 15/11/10 -> 15/15/12 of 17
        # (thesis-b's worst error 1.12/0.50/0.27 -> 0.53/0.97/0.46 m); thesis-2d-physical seeds
        # 0/1/2 780/756/691 -> 759/740/719 cm, 47 of 51 rows tracked either way; held out, seeds
        # 3/4 903/1246 -> 753/1159 cm, tracked 27 -> 30 of 34; office-c seeds 0-4 5306 -> 5622 cm,
        # tracked 1 -> 3 of 30. 1.5 cm: thesis-2d seed 0 190 cm, physical seeds 0-2 2304 cm with 45
        # rows tracked, office-c seeds 0-2 2733 cm.
        "matcher": {"position_sigma_m": 0.01},
        # Readings smeared toward the reach are dropped (slam.readings.estimate_reach): the thesis
        # reading model's 4 m rows carry 20-22 % of their valid readings in the last 0.5 m, 69.5 %
        # of them more than 10 cm off (density ratio 2.48-2.78); 2.75 m rows (0.74-0.86) and the
        # physical model (0.65-1.35) show no smear, so they are unchanged. Measured on thesis-2d's five multizone 4 m rows (tofslam study --seeds; cumulated
        # RMS summed): seeds 0-2 141.9 -> 117.8 cm, targets 11 -> 12 of 15; held out, seeds 3-4
        # 93.3 -> 77.4 cm, targets 2 -> 7 of 10 (6 x 4x4 400 ms 4 m: 21.0/21.9/19.4/20.0/17.6 ->
        # 11.8/21.0/16.3/15.9/10.4 cm against its 18.66 target). Not for the sparse family: a cut
        # there (dropping from 3.46 m) measured 13 x 2x2 9.1/9.3/11.2 -> 17.7/18.4/13.4 cm.
        "filter": {"drop_reach_smear_m": 0.5},
        # A closure is loose along the direction its own match constrained least (by the ratio of
        # its translation information's eigenvalues, the gradient's or the walls' whichever is
        # lower, at most 0.2 m), except an untied node's in the last optimization. In office-c's
        # 24 m corridor 60-65 % of the closures were over 15 cm off the truth, nearly all of it
        # along that direction (those were 142 cm RMS off along it, 13 cm across, seed 3's 7 x 3x3
        # row). Measured
        # on the 14 multizone rows (tofslam study, cumulated RMS summed; mean tracked share):
        # thesis-2d seeds 0-2 392.0 -> 381.8 cm (0.980 -> 0.981), targets 38 -> 37 of 42 (13 x
        # 3x3 220 ms 4 m at seed 2 7.1 -> 7.4 against 7.33), thesis-b no longer lost at seed 0
        # (35.9 -> 31.6 cm); held-out seeds 3-4 259.7 -> 259.9 cm, targets 25 of 28 either way;
        # thesis-2d-physical seeds 0-2 693.2 -> 671.6 cm (0.962 -> 0.968), held-out 3-4 713.6 ->
        # 702.2 cm; thesis-b seeds 3-5 98.2 -> 96.1 cm, but seed 3's worst error crosses 0.5 m
        # (0.49 m before; 10.7 s above it now); office-c seeds 0-4 2356 -> 2220 cm, tracked share
        # 0.395 -> 0.427, runs lost 13 -> 14 (914 -> 822 s lost). A 0.5 m cap: 390.6 / 2193 cm,
        # thesis-b lost at seed 0, office-c 16 lost; 0.1 m: office-c 2276 cm, 16 lost; the
        # untied nodes' closures shaped too (0.2 m): 388.4 cm, thesis-b lost at seed 0; the walls'
        # ratio alone (0.5 m): 389.4 / 2207 cm. Dropping the closures whose walls' ratio is under
        # 0.1 instead: thesis-b seed 0 84.7 cm on a single run. Not for the sparse family (1x1 and
        # 2x2 rows, thesis-2d seeds 0-2: 104 -> 117 cm) or the dense one (5.5 / 5.1 -> 6.4 / 5.3 cm).
        # Each closure's translation and yaw are two factors, each robust on its own
        # (loop_closure.split_yaw): the physical model's closures are 2.5 deg RMS off in yaw (up
        # to 15), and as one factor such a yaw error took the translation's pull away with it.
        # Measured on the same sets, one factor -> two: thesis-2d 381.8 -> 384.4 cm, targets 37
        # -> 38 of 42; held-out 259.9 -> 256.8 cm, 25 -> 26 of 28; thesis-b seeds 3-5 96.1 ->
        # 95.4 cm, seed 3's worst 0.56 -> 0.49 m (all three under 0.5 m); physical 671.6 -> 687.9
        # cm, held-out 702.2 -> 683.0 cm (all rows tracked either way); office-c 2220 -> 2190
        # cm, tracked share 0.427 -> 0.446, runs lost 14 either way.
        # In the run's last optimization an untied stretch's closures must agree with each other
        # (loop_closure.final_consensus_m, 0.5 m; each closure's vote is the share of its submap's
        # nodes not untied), and its nodes keep no intra-submap constraint to speak of
        # (pose_graph.untied_intra_sigma_m 100 m): their shape comes from the odometry between them.
        # thesis-b at seed 0 came back from its open room closing against submap 0 (right within
        # 0.1-0.3 m) and against submap 6, built along the 1.1 m drift (1.0-1.4 m off), and the
        # graph settled between them: 0.95 m at worst. Measured (tofslam study, the 14 multizone rows,
        # cumulated RMS summed, capped at 3 m; thesis-b's worst error): thesis-2d seeds 0-2 363.9 ->
        # 355.0 cm, targets 38 -> 40 of 42, thesis-b 0.95 / 0.53 / 0.41 -> 0.27 / 0.43 / 0.43 m; held
        # out, thesis-b seeds 3-5 0.66 / 0.49 / 0.38 -> 0.46 / 0.48 / 0.27 m; thesis-2d-physical seeds
        # 0-2 671.6 -> 666.5 cm, thesis-b 0.68 / 0.58 / 0.57 -> 0.58 / 0.54 / 0.44 m; office-c seeds
        # 0-4, its 25 multizone runs: 4659.5 -> 4158.6 cm, lost 14 -> 12; held out, thesis-2d seeds 3-4
        # targets 16 / 14 -> 17 / 14 of 17, physical seeds 3-4 863.2 -> 856.0 cm (all tracked), but
        # warehouse-d seeds 0-2 tracked 3 -> 1 of its 15 multizone runs (14337 -> 14097 cm uncapped;
        # two runs 1.04 and 1.22 m off at worst before, 1.18 and 1.28 m now). At 0.3 m: 350.6 / 666.1
        # cm, held-out thesis-b seed 4 0.50 m. Either alone: the consensus at 0.3 m (a first form:
        # corrections compared at the map's origin, closures counted) with the 0.5 m intra
        # constraints, thesis-b 0.81 / 0.59 / 0.40 m; the free stretch without it, lost at seed 0
        # (1.40 m: a repeated corridor's wrong closures pulled it). The consensus unweighted (by count) at 0.5 m: lost at
        # seed 0 (the drifted submap's closures and the wrong ones outnumbered the right). Not for
        # the dense family (office-c's dense row at seed 2 lost: 0.92 -> 1.31 m at worst; each part
        # alone 21.9 / 20.3 cm against 18.0) or the sparse one (thesis-2d's 1x1 and 2x2 rows at
        # seeds 0-2 106.4 -> 108.8 cm, worse on three of six; physical 473.3 -> 472.4 cm).
        "loop_closure": {"weak_direction_from": "either", "max_weak_sigma_m": 0.2, "split_yaw": True,
                         "final_consensus_m": 0.5},
        # The untied nodes whose own scan holds them (not degenerate, enough hits to close a loop
        # with) are held to their submap at 2 m instead (pose_graph.untied_matched_intra_sigma_m): a
        # well-matched stretch keeps its shape and moves with its submap. thesis-b in still air at
        # seed 0 circled the open room's pillar on 400-560-hit matches, flagged open_drift, and the
        # freed stretch bent the wrong way (0.33 m off locally, 0.65 m after the graph). Measured
        # against 100 m for every untied node (the 14 multizone rows, summed, capped at 3 m):
        # thesis-2d seeds 0-2 355.0 -> 352.5 cm (targets 40 of 42 either way), thesis-b at worst
        # 0.27 / 0.43 / 0.43 -> 0.35 / 0.33 / 0.43 m, held-out seeds 3-5 0.46 / 0.48 / 0.27 -> 0.43 /
        # 0.44 / 0.27 m; held-out thesis-2d seeds 3-4 252.4 -> 251.3 cm; physical seeds 0-2 666.5 ->
        # 666.2 cm, held-out 3-4 677.4 -> 677.2 cm; office-c the same runs lost; warehouse-d tracked
        # 1 -> 2 of its 15 multizone runs (8 x 3x3 at seed 0 again, 50.4 cm); but thesis-b in still air
        # 0.65 / 0.51 / 0.39 -> 0.59 / 0.48 / 0.53 m. At 0.5 m: thesis-b 0.61 m at seed 0.
        "pose_graph": {"untied_intra_sigma_m": 100.0, "untied_matched_intra_sigma_m": 2.0},
    },
    "dense": {
        # The thesis's dense settings (section 4.2.1.1): z band -0.10..0.50 m, min range 0.4 m;
        # a voxel filter; 5 cm cells (after the z band only a few hundred rays per sweep remain,
        # so the multizone hit/miss updates measured better than Cartographer's 0.55/0.49).
        # A LIDAR ray without a return is free to the LIDAR's reach.
        "filter": {"min_range_m": 0.3, "min_z_m": -0.1, "max_z_m": 0.5, "voxel_size_m": 0.1, "max_free_rays_per_scan": 150,
                   "free_space_reach_m": None},
        "scan": {"min_readings": 100, "min_duration_s": 0.03, "max_duration_s": 0.1, "min_hits": 20},
        "surfaces": {"enabled": False},
        "grid": {"resolution_m": 0.05},
        # Submaps of 60 inserted sweeps (90 before, never measured): a submap's yaw walks with the
        # navigator's heading while it is built, and a smaller one carries less of that walk into
        # the map and gives the pose graph more, shorter pieces to turn back; along an aisle,
        # though, a small one holds nothing that fixes the aisle's length. Measured on the dense
        # rows (tofslam study, cumulated RMS; the worst error), 90 -> 60: thesis-2d seeds 0-2 5.54 /
        # 5.39 / 8.65 -> 4.91 / 3.54 / 5.77 cm (target 6.4, met at seed 2 now), held-out seeds 3-4
        # 4.98 / 7.78 -> 5.05 / 5.38 cm (met at 4 now); thesis-2d-physical seeds 0-2 22.7 -> 16.3 cm
        # summed, held-out 3-4 8.30 / 36.05 -> 7.41 / 22.60 cm; office-c seeds 0-4 60.5 -> 55.1 cm
        # summed (6.9 / 22.4 / 18.0 / 6.5 / 6.7 -> 7.7 / 11.9 / 7.1 / 18.7 / 9.7; at worst 0.92 m at
        # seed 2 -> 0.57 and 0.76 m at seeds 1 and 3); warehouse-d seeds 0-2 78.2 / 158.4 (lost) /
        # 45.2 -> 50.3 / 235.2 (lost) / 34.2 cm. At 40 (the other families' value): thesis-2d 12.6,
        # physical 16.1 (held out 8.6 and 19.1), office-c 49.6 cm (0.25 m at worst), but warehouse-d
        # lost at every seed (200.0 / 180.7 / 196.6 cm); 30: 10.6 / 10.5 / 61.2 cm; 150: 20.9 /
        # 30.5 / 104.5 cm.
        "submaps": {"num_scans": 60},
        # A LIDAR sweep sees the whole horizon, so few of its points sit past a wall's observed end;
        # the gradient of unknown cells next to voxelised walls helps it (thesis-a dense row: 8.1 cm
        # with matcher.skip_unknown, 6.4 cm without).
        # A room whose far walls are in reach gives a tenth of the information along one direction
        # as across it, and the match is right along it: 0.2 called that degenerate and put the
        # prediction back (office-c's dense row, seeds 0-4: 387 -> 41 cm summed with 0.05, lost 2 -> 0;
        # held-out seeds 5-6: 33.3 / 161.7 (lost) -> 6.2 / 12.3 cm;
        # thesis-a's 20 -> 23 cm at seeds 0-2 and 26 -> 23 cm with the physical study's noisy IMU,
        # 44 -> 50 cm at its held-out seeds 3-4).
        # The wall-normal criterion (degeneracy_from: either) measured worse here: office-c's dense
        # row 41 -> 85 cm summed over seeds 0-4 (thesis-a's unchanged).
        "matcher": {"translation_weight": 1.0, "rotation_weight": 10.0, "low_score": 0.5, "skip_unknown": False,
                    "degeneracy_ratio": 0.05, "degeneracy_from": "gradient"},
        "loop_closure": {"min_score": 0.65, "optimize_every_n_nodes": 90},
        # The heading drift taken out of the pose graph's yaw (the multizone default) measured no
        # gain here: thesis-a's dense row summed over seeds 0-2 23 -> 25 cm (thesis model), 23 -> 24
        # cm (physical), 50 -> 47 cm at the physical held-out seeds 3-4.
        "pose_graph": {"heading_drift_min_span_s": None},
        # 30 sweeps a second of much the same scene are matched with much the same yaw error: taken
        # as white, the first seconds' offsets against a young map were learnt as a gyro bias
        # (thesis-a, exact gyro: -0.55 mrad/s at 5 s, the local heading 0.8 deg off by 50 s). A
        # state for the matched yaw's slow error, at its size against an exact gyro (+-0.1 deg for
        # 2-5 s), absorbs them. Measured (dense rows summed): thesis-a seeds 0-2 23.3 -> 19.2 cm,
        # held-out 3-4 15.2 -> 12.6, physical 22.9 -> 23.0, physical held-out 49.9 -> 44.1,
        # office-c seeds 0-4 41.3 -> 43.0 (with a closure sampling ratio of 0.31: 41.4 -> 43.6).
        # Held longer or larger it hides a real bias: as the maps follow the navigator's heading a
        # bias error shows only as a steady offset, which the state then takes (0.3 deg / 10 s:
        # thesis-a 12.6 cm but office-c 85 cm; 0.15 deg / 2 s: office-c 85 cm, a run lost).
        "imu": {"map_yaw_sigma_deg": 0.1, "map_yaw_time_s": 3.0},
    },
    "sparse": {
        # A dozen readings per cycle: the multizone grid settings measured best (a coarser grid,
        # the thesis's remedy in 4.2.1.4, measured worse here); the minimum hit counts are lower.
        "scan": {"min_hits": 5},
        # A 1x1 zone blends the returns of the whole 27 deg cone: its sigma-fail readings
        # (benchmarks/reading_accuracy.py --status 1, thesis-a physical 1x1) are 25-32 % more than
        # 30 cm off from 2 m on, 15-19 % below. Sigma-fail hits end at 0.8 of the mode's reach
        # (2.7 m at 1x1, 2.4 m at 2x2). Measured (tofslam study thesis-2d-physical, seeds 0-7,
        # capped at 3 m): 1x1 655 -> 367 cm summed, lost 1 -> 0 (seed 1 was lost); 2x2 149 -> 187 cm,
        # worse at every seed, all tracked. office-c with the two rows added (seeds 0-4): 2x2 tracked
        # 0 -> 2 of 5, 1x1 lost at every seed either way. 0.7: 1x1 lost at seeds 0 and 5; 0.9: 1x1
        # 180 cm at seeds 0-2 (138 at 0.8). For the multizone family (0.8: 2.0 m) it measured a wash:
        # thesis-2d-physical's multizone rows 666 -> 604 cm at seeds 0-2 and 677 -> 678 cm at 3-4,
        # warehouse-d lost 13 -> 10 of 15, office-c lost 12 -> 15 of 25.
        # Hits to the whole mode reach (filter.mode_reach_hit_share 1.0): 0.93 (the multizone default)
        # measured worse here, with a 2x2 reach of 3.0 m and 1x1 of 3.36 m. The 1x1 and 2x2 rows
        # summed (cumulated RMS, capped at 3 m): thesis-2d-physical seeds 0-2 204.4 -> 211.9 cm,
        # held-out 3-4 148.2 -> 142.4 cm; office-c-sparse seeds 0-4 2035.0 -> 1777.5 cm but 2x2
        # tracked 2 -> 0 of 5; sparse-held-out seeds 0-2 997.7 -> 1310.1 cm, lost 6 -> 7 of 12.
        "filter": {"sigma_fail_reach_share": 0.8, "mode_reach_hit_share": 1.0},
        # One or four zones per sensor cannot fill a fine grid: 1x1 diverged on 3 and 5 cm cells
        # (2x2 measured 15.7 cm on 5 cm, 22.8 cm on 10 cm; 1x1 58 cm on 10 cm).
        "grid": {"resolution_m": 0.1},
        # Closures' translation and yaw robust apart (loop_closure.split_yaw; see multizone), measured
        # on the 1x1 and 2x2 rows: thesis-2d seeds 0-2 103.7 -> 104.5 cm, held-out 3-4 68.4 -> 63.4;
        # physical 307.0 -> 286.3, held-out 140.4 -> 128.2 cm; targets met the same.
        "loop_closure": {"min_hits": 12, "split_yaw": True},
        # 13x2x2 measured the same or worse with the multizone prior settings (55.8 vs 55.3 cm at
        # translation_weight 1.5; 88 cm at 0.75): a dozen readings per cycle need the firmer pull
        # and the filter's fused position.
        # The matched position's covariance is the fit's own (sigma^2 H^-1, no floor to speak of).
        # Measured (tofslam study, seeds 0/1/2, cumulated RMS, floor 0.03 -> 0.002 m): thesis-2d
        # 13 x 1x1 36.0/45.5/57.6 -> 23.4/26.8/32.5 cm, 13 x 2x2 12.8/23.0/20.8 -> 9.1/9.3/11.2 cm;
        # thesis-2d-physical 2x2 62.3/33.2/23.1 -> 30.8/34.2/28.2 cm (1x1 lost either way); office-c
        # (held out, 13 x 2x2 and 1x1 30 Hz 4 m rows added) 2x2 334/677/427 -> 112/83/44 cm, 1x1
        # 91/219/30 -> 70/574/77 cm. Other floors (tofslam slam on the studies' recordings, summed
        # over seeds 0-2; 0.002 m: 1x1 84, 2x2 28, physical 2x2 95 cm): 0.01 m 77, 38, 91 cm;
        # 0.015 m 97, 42, 109 cm.
        # degeneracy_from either (the multizone default) measured worse on one to four zones per
        # sensor: 1x1 and 2x2 summed over seeds 0-2, 107 -> 113 cm (thesis-2d), 317 -> 340 cm (physical).
        # Measured again with the far sigma-fail readings dropped: office-c's 2x2 tracked 2 -> 3 of
        # 5, thesis-2d 106.4 -> 105.3 and physical 204.4 -> 198.2 cm at seeds 0-2, but held out
        # thesis-2d 63.4 -> 72.0 cm (1x1 over its target at seed 4), physical 148.2 -> 157.2 cm at
        # seeds 3-4 and 1x1 lost at seed 5.
        "matcher": {"translation_weight": 2.0, "keep_matched_position": False, "position_sigma_m": 0.002,
                    "degeneracy_from": "gradient"},
        # A dozen readings per cycle make noisy closures, whose yaw turned the graph's heading away
        # from the local one (13 x 2x2 at held-out seed 4: 0.29 deg RMS local, 0.96 deg optimized):
        # the heading follows the gyro here (intra-submap yaw 0.3 deg, odometry 0.05 deg, against
        # 1 and 0.5), with the drift the closures measure taken out and its rate taken from their
        # yaw residuals too (the stiff graph keeps the local heading's shape, so the slope of
        # optimized minus local yaw alone sees a part of it). Measured (tofslam study, 1x1 and 2x2
        # rows, cumulated RMS summed): thesis-2d seeds 0-2 107 -> 104 cm, held-out 3-4 79 -> 68 cm
        # (targets 2 -> 4 of 4); thesis-2d-physical seeds 0-2 317 -> 307 cm, held-out 3-4 159 ->
        # 140 cm. The stiff yaw alone, without the drift: 103, 69, 310, 201 cm (1x1 lost at seed 4);
        # 0.15 / 0.02 deg with the drift: 107, 71, 298, 140 cm. Taking out the drift alone (the
        # multizone default) measured worse here: 107 -> 123 cm (thesis-2d), 317 -> 342 cm (physical).
        # The online optimizations converge fully here: the drift rate refitted from the closures'
        # yaw after each one feeds the next factors. Stopped at a 0.1 % fall of the error (the
        # others' default): thesis-2d-physical seeds 0-2 286.3 -> 309.9 cm, every run worse
        # (13 x 1x1 77.6 -> 88.0 cm at seed 2); thesis-2d 104.5 -> 105.9 cm, 13 x 2x2 over its
        # target at seed 1 (12.2 against 11.06).
        "pose_graph": {"intra_rotation_sigma_deg": 0.3, "odometry_rotation_sigma_deg": 0.05,
                       "heading_drift_from_closures": True, "online_relative_error_tol": 1e-5},
    },
}


def family_defaults(family: str) -> SlamConfig:
    """The default config of a sensor-mode family."""
    if family not in FAMILY_OVERRIDES:
        raise ConfigError(f"slam family '{family}': expected one of {sorted(FAMILY_OVERRIDES)}")
    data = deep_merge(SlamConfig().model_dump(mode="json"), FAMILY_OVERRIDES[family])
    data["family"] = family
    return SlamConfig.model_validate(data)


def resolve_config(user: dict | None, family: str, source: str = "config", lines: dict | None = None) -> SlamConfig:
    """Merge a user's partial config over the family defaults and validate it.

    Args:
        user: parsed YAML mapping (only the keys to change), or None.
        family: the detected family; a ``family`` key in ``user`` other than ``auto`` wins.
        source: names the file in errors.

    Raises:
        ConfigError: not a mapping, unknown key or invalid value (names the key and line).
    """
    user = {} if user is None else user
    if not isinstance(user, dict):
        raise ConfigError(f"{source}: expected a mapping of SLAM settings, got {type(user).__name__}")
    # Validate the user's keys alone first so errors name their lines, not merged values.
    validate_model(SlamConfig, user, source, lines)
    chosen = user.get("family", "auto")
    fam = family if chosen in (None, "auto") else chosen
    base = family_defaults(fam).model_dump(mode="json")
    merged = deep_merge(base, {k: v for k, v in user.items() if k != "family"})
    merged["family"] = fam
    return validate_model(SlamConfig, merged, source, lines)


def load_user_config(path: Path | None) -> tuple[dict | None, str, dict | None]:
    """Read a user's SLAM YAML (None = no file): (data, source name, line map)."""
    if path is None:
        return None, "config", None
    data, lines = read_yaml(Path(path))
    return data, str(path), lines
