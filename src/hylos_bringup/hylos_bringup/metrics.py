"""Figures of a run, from ground truth (docs/design.md, Scenarios and reports): pure numpy
on time series.

Every function takes arrays sampled at the control steps (time ``t`` in sim seconds) and
returns plain floats, so the summary is JSON and two runs compare exactly. Angles in the
summary are in degrees (the paper's unit), distances in metres.
"""

import math

import numpy as np


def attitude_errors(t: np.ndarray, actual: np.ndarray, desired: np.ndarray,
                    settle_time: float = 0.0) -> tuple[float, float]:
    """(max |error|, RMS error) in degrees of one attitude angle over t >= settle_time."""
    t, actual, desired = (np.asarray(a, dtype=float) for a in (t, actual, desired))
    window = t >= settle_time
    if not np.any(window):
        raise ValueError(f'no sample after settle_time = {settle_time} s')
    error = np.degrees(actual[window] - desired[window])
    return float(np.max(np.abs(error))), float(np.sqrt(np.mean(error**2)))


# Point-segment pairs per block of cross_track_errors: its memory stays about 100 MB
# whatever the run's length (all pairs at once took 24 GB for a 10-minute soak).
PAIRS_PER_BLOCK = 1 << 20


def cross_track_errors(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance of each point (n, 2) to the planned polyline path (m, 2), in blocks of
    points of at most PAIRS_PER_BLOCK point-segment pairs."""
    points, path = np.asarray(points, dtype=float), np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 2 or len(path) < 1:
        raise ValueError(f'path: expected (m, 2) with m >= 1, got {path.shape}')
    # Drop repeated samples (the path holds still before its start and after its end).
    keep = np.concatenate(([True], np.any(np.diff(path, axis=0) != 0.0, axis=1)))
    path = path[keep]
    if len(path) == 1:
        return np.linalg.norm(points - path[0], axis=1)
    a, b = path[:-1], path[1:]
    ab = b - a
    length2 = np.einsum('kj,kj->k', ab, ab)
    out = np.empty(len(points))
    size = max(1, PAIRS_PER_BLOCK // len(ab))
    for start in range(0, len(points), size):
        block = points[start:start + size]
        rel = block[:, None, :] - a[None, :, :]
        u = np.clip(np.einsum('nkj,kj->nk', rel, ab) / length2, 0.0, 1.0)
        nearest = a[None] + u[..., None] * ab[None]
        out[start:start + size] = np.min(np.linalg.norm(block[:, None, :] - nearest, axis=2),
                                         axis=1)
    return out


def path_errors(t: np.ndarray, position: np.ndarray, path: np.ndarray,
                final_reference: np.ndarray, start_time: float = 0.0) -> dict:
    """Max and RMS cross-track error (from ``start_time``) and final position error (m)."""
    t, position = np.asarray(t, dtype=float), np.asarray(position, dtype=float)
    window = t >= start_time
    if not np.any(window):
        window = np.ones_like(t, dtype=bool)
    cross = cross_track_errors(position[window], path)
    return {
        'cross_track_max_m': float(np.max(cross)),
        'cross_track_rms_m': float(np.sqrt(np.mean(cross**2))),
        'final_position_error_m': float(np.linalg.norm(position[-1] - final_reference)),
    }


def vertical_loads(forces_base: np.ndarray, roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """(n, 4) vertical (world z) component of each wheel's contact force, given in base_link.

    Yaw does not change a vertical component, so only roll and pitch (eq. 3) are needed.
    """
    forces_base = np.asarray(forces_base, dtype=float)
    cr, sr = np.cos(roll)[:, None], np.sin(roll)[:, None]
    cp, sp = np.cos(pitch)[:, None], np.sin(pitch)[:, None]
    fx, fy, fz = forces_base[..., 0], forces_base[..., 1], forces_base[..., 2]
    # Third row of Ry(pitch) Rx(roll): (-sp, cp sr, cp cr).
    return -sp * fx + cp * sr * fy + cp * cr * fz


def load_spread(loads: np.ndarray) -> dict:
    """Spread of the time-averaged vertical loads (n, 4) of the four wheels.

    ``load_spread`` = (max - min)/mean of the mean loads; ``load_max_deviation`` =
    max |mean_i - mean|/mean, the figure the ``within 10 % of their mean`` criterion reads.
    """
    mean_loads = np.mean(np.asarray(loads, dtype=float), axis=0)
    mean = float(np.mean(mean_loads))
    if mean <= 0.0:
        return {'mean_loads_n': mean_loads.tolist(), 'load_spread': math.inf,
                'load_max_deviation': math.inf}
    return {
        'mean_loads_n': [float(v) for v in mean_loads],
        'load_spread': float((np.max(mean_loads) - np.min(mean_loads)) / mean),
        'load_max_deviation': float(np.max(np.abs(mean_loads - mean)) / mean),
    }


def longest_run(t: np.ndarray, flags: np.ndarray) -> float:
    """Longest time (s) a boolean series stays true, counting one period per sample."""
    t, flags = np.asarray(t, dtype=float), np.asarray(flags, dtype=bool)
    if len(t) < 2 or not np.any(flags):
        return 0.0
    period = float(np.median(np.diff(t)))
    best, start = 0.0, None
    for k, flag in enumerate(flags):
        if flag and start is None:
            start = k
        if start is not None and (not flag or k == len(flags) - 1):
            end = k if flag else k - 1
            best = max(best, float(t[end] - t[start]) + period)
            start = None
    return best


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average along axis 0 over ``window`` samples (shrunk at the ends).

    The bridge samples each wheel's contact force at one physics step per control step;
    on stiff contacts that single step chatters between zero and twice the load, so the
    in-contact decision reads the force averaged over a few steps.
    """
    values = np.asarray(values, dtype=float)
    if window <= 1 or len(values) == 0:
        return values
    window = int(window)
    kernel = np.ones(window)
    ends = (window // 2, window - 1 - window // 2)
    ones = np.pad(np.ones(len(values)), ends)
    padded = np.pad(values, [ends] + [(0, 0)] * (values.ndim - 1))
    counts = np.convolve(ones, kernel, mode='valid')
    sums = np.apply_along_axis(lambda v: np.convolve(v, kernel, mode='valid'), 0, padded)
    return sums / counts.reshape((-1,) + (1,) * (values.ndim - 1))


def lift_off(t: np.ndarray, force_norms: np.ndarray, threshold: float, window: int = 1
             ) -> dict:
    """Per wheel, the longest time its contact force stayed below ``threshold`` N, and the
    time all four wheels spent there in sum (``lift_off_total_s``: how fast a posture gets
    its wheels back, over every contact loss rather than the worst).

    The force is averaged over ``window`` samples first (see :func:`moving_average`); a
    run of k lifted averages is a run of k + window - 1 force-free samples, which is what
    is reported.
    """
    smoothed = moving_average(force_norms, window)
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    lifted = smoothed < threshold
    longest = []
    for i in range(4):
        run = longest_run(t, lifted[:, i])
        longest.append(run + (window - 1) * period if run > 0.0 else 0.0)
    return {'lift_off_longest_s': [float(v) for v in longest],
            'lift_off_max_s': float(max(longest)),
            'lift_off_total_s': float(np.count_nonzero(lifted) * period)}


def tipped_over(roll: np.ndarray, pitch: np.ndarray, tip_angle: float) -> bool:
    return bool(np.max(np.abs(roll)) > tip_angle or np.max(np.abs(pitch)) > tip_angle)


def odometry_drift(gt_xy: np.ndarray, gt_yaw: np.ndarray, odom_xy: np.ndarray,
                   odom_yaw: np.ndarray) -> dict:
    """Final position error of the kinematic odometry, with the odometry's start pose
    aligned on the true start pose (the estimator may start at the origin)."""
    gt_xy, odom_xy = np.asarray(gt_xy, dtype=float), np.asarray(odom_xy, dtype=float)
    turn = gt_yaw[0] - odom_yaw[0]
    c, s = math.cos(turn), math.sin(turn)
    rel = odom_xy - odom_xy[0]
    aligned = gt_xy[0] + rel @ np.array([[c, s], [-s, c]])
    drift = float(np.linalg.norm(aligned[-1] - gt_xy[-1]))
    travelled = float(np.sum(np.linalg.norm(np.diff(gt_xy, axis=0), axis=1)))
    return {'odometry_drift_m': drift,
            'odometry_drift_percent': 100.0 * drift / travelled if travelled > 0.01 else 0.0,
            'distance_travelled_m': travelled}


def slip_figures(slip: np.ndarray, in_contact: np.ndarray) -> dict:
    """Max and RMS wheel slip speed (m/s) over the wheels in contact."""
    slip = np.abs(np.asarray(slip, dtype=float))
    values = slip[np.asarray(in_contact, dtype=bool)]
    if values.size == 0:
        return {'wheel_slip_max_mps': 0.0, 'wheel_slip_rms_mps': 0.0}
    return {'wheel_slip_max_mps': float(np.max(values)),
            'wheel_slip_rms_mps': float(np.sqrt(np.mean(values**2)))}


def slope_pitch(eta: float, uphill_direction: float, yaw: np.ndarray) -> np.ndarray:
    """Pitch of a zero-roll platform whose x axis lies in the slope plane (ROS sign:
    nose-down positive, so climbing is negative): tan(pitch) = -tan(eta) cos(yaw - uphill)."""
    return -np.arctan(math.tan(eta) * np.cos(np.asarray(yaw, dtype=float) - uphill_direction))


def contact_returns(t: np.ndarray, all_in_contact: np.ndarray) -> np.ndarray:
    """Times (s) at which the stance is whole again: the first sample with every wheel in
    contact after one or more without."""
    t, whole = np.asarray(t, dtype=float), np.asarray(all_in_contact, dtype=bool)
    back = np.flatnonzero(whole[1:] & ~whole[:-1]) + 1
    return t[back]


def margin_recovery(t: np.ndarray, margin: np.ndarray, all_in_contact: np.ndarray,
                    threshold: float) -> dict:
    """After each return of the whole stance (:func:`contact_returns`), the time until the
    stability margin (rad) is back at or above ``threshold`` (rad) with every wheel in
    contact; a margin that never recovers counts until the end of the series. The worst
    over the run (0 without a return) and the number of returns."""
    t, margin = np.asarray(t, dtype=float), np.asarray(margin, dtype=float)
    whole = np.asarray(all_in_contact, dtype=bool)
    recovered = whole & (np.nan_to_num(margin, nan=-math.inf) >= threshold)
    times = []
    for start in contact_returns(t, whole):
        after = np.flatnonzero(recovered & (t >= start))
        times.append(float((t[after[0]] if after.size else t[-1]) - start))
    return {'margin_recovery_max_s': max(times, default=0.0), 'contact_returns': len(times)}


# rad: a commanded steering step this large within one control step, while the command
# is steady, is a branch flip (gamma to gamma +- pi); a re-steer to a new mode can swing
# up to 154 deg, so only steady windows count.
FLIP_STEP = 0.75 * math.pi
# s after the start of a segment before its command counts as steady (the re-steering).
RESTEER_TIME = 1.0


def locomotion_figures(t: np.ndarray, xy: np.ndarray, yaw: np.ndarray,
                       steer_cmd: np.ndarray, segments, start_time: float) -> dict:
    """The locomotion modes' figures (docs/teleop.md) of a ``segments`` trajectory, from
    ground truth. Each crab (vy != 0, no yaw rate) and spot turn (yaw rate alone) is judged
    from its start to the start of the next segment that moves, so that a closed loop may
    make up its re-steering time during a pause: the distance along the commanded
    direction (in the heading at its start) against speed x duration and the largest yaw
    drift (crab); the turned angle against yaw rate x duration and the largest distance of
    G from where it started (spot turn). The worst over the segments of each kind (empty
    without one), and the branch flips (:data:`FLIP_STEP`) over the steady windows of the
    segments that move (a pause commands nothing to steer for: a closed loop's
    millimetre corrections there are issue 8's low-speed steering)."""
    t, xy, yaw = np.asarray(t, float), np.asarray(xy, float), np.unwrap(np.asarray(yaw, float))
    steer_cmd = np.asarray(steer_cmd, float)
    bounds = start_time + np.concatenate(([0.0], np.cumsum([s[3] for s in segments])))
    ends = list(bounds[1:])
    for k in range(len(segments) - 2, -1, -1):   # a pause belongs to the motion before it
        if not any(segments[k + 1][:3]):
            ends[k] = ends[k + 1]
    crab, turn, flips = [], [], 0
    for (vx, vy, wz, duration), t0, t1, end in zip(segments, bounds[:-1], bounds[1:], ends,
                                                   strict=True):
        window = (t >= t0) & (t <= end)
        if np.count_nonzero(window) < 2:
            continue
        first = np.flatnonzero(window)[0]
        steady = np.flatnonzero((t >= t0 + RESTEER_TIME) & (t <= t1))
        if steady.size >= 2 and any((vx, vy, wz)):
            steps = np.abs(np.diff(steer_cmd[steady], axis=0))
            flips += int(np.count_nonzero(np.max(steps, axis=1) > FLIP_STEP))
        if wz == 0.0 and vy != 0.0:
            heading = yaw[first] + math.atan2(vy, vx)
            along = (xy[window] - xy[first]) @ np.array([math.cos(heading), math.sin(heading)])
            crab.append((float(along[-1]), math.hypot(vx, vy) * duration,
                         float(np.max(np.abs(yaw[window] - yaw[first])))))
        elif vx == 0.0 and vy == 0.0 and wz != 0.0:
            turn.append((float(yaw[window][-1] - yaw[first]), wz * duration,
                         float(np.max(np.linalg.norm(xy[window] - xy[first], axis=1)))))
    out = {'steering_flips': flips}
    if crab:
        worst = min(crab, key=lambda c: c[0] / c[1])
        out.update({'crab_distance_m': worst[0], 'crab_commanded_m': worst[1],
                    'crab_ratio': worst[0] / worst[1],
                    'crab_yaw_drift_deg': math.degrees(max(c[2] for c in crab))})
    if turn:
        worst = min(turn, key=lambda c: c[0] / c[1])
        out.update({'spot_turn_rad': worst[0], 'spot_turn_commanded_rad': worst[1],
                    'spot_turn_ratio': worst[0] / worst[1],
                    'spot_turn_centre_drift_m': max(c[2] for c in turn)})
    return out


def load_ratio_min(loads: np.ndarray) -> list[float]:
    """Per wheel, the smallest of its vertical loads (n, 4) over its own mean load (a
    mean hides a wheel that reads 0 N at moments; this does not)."""
    loads = np.asarray(loads, dtype=float)
    means = np.mean(loads, axis=0)
    return [float(np.min(loads[:, i]) / means[i]) if means[i] > 0.0 else 0.0
            for i in range(loads.shape[1])]


def steering_swings(gamma: np.ndarray, threshold: float = 0.3) -> list[int]:
    """Per wheel, how often the steering angle (n, 4) changes sign with |gamma| above
    ``threshold`` (rad) on both sides: from above +threshold to below -threshold or back
    (the small crossings of a wheel holding near zero do not count)."""
    gamma = np.asarray(gamma, dtype=float)
    counts = []
    for column in gamma.T:
        side, count = 0, 0
        for value in column[np.isfinite(column)]:
            now = 1 if value > threshold else -1 if value < -threshold else 0
            if now and side and now != side:
                count += 1
            side = now or side
        counts.append(count)
    return counts


def advance_and_drift(position: np.ndarray, reference: np.ndarray, heading: float) -> dict:
    """Motion against the plan over a window, from its first sample: ``advance_m`` is the
    displacement along ``heading`` (rad, the path's heading at the window's start) at the
    window's end, ``advance_ratio`` that over the reference's own advance, and
    ``sideways_drift_m`` the largest distance across ``heading`` between the rover's and
    the reference's displacements."""
    position = np.asarray(position, dtype=float)
    reference = np.asarray(reference, dtype=float)
    along = np.array([math.cos(heading), math.sin(heading)])
    across = np.array([-along[1], along[0]])
    moved, planned = position - position[0], reference - reference[0]
    advance = float(moved[-1] @ along)
    commanded = float(planned[-1] @ along)
    return {'advance_m': advance,
            'advance_ratio': advance / commanded if abs(commanded) > 1e-9 else math.nan,
            'sideways_drift_m': float(np.max(np.abs((moved - planned) @ across)))}
