"""From a run's bag to its time series and summary (docs/design.md, Scenarios and reports).

The time series has one row per control step (the stamps of ``ground_truth/odom``); every
other topic is joined on the latest sample stamped at or before that step. The figures
of the summary are computed from ground truth (the bridge's pose, contact forces and
wheel slip) and the measured joints, never from the suite's own estimates, except the
odometry drift, which measures the estimator against the truth.
"""

import array
import csv
import math
import operator
from collections import defaultdict
from pathlib import Path

import numpy as np
from hylos_description.rotations import rpy_from_quaternion

from hylos_bringup import metrics
from hylos_bringup.bag import message_fields, read_bag
from hylos_bringup.scenario import (
    Scenario,
    node_parameters,
    reference_trajectory,
    trajectory_end_time,
)

LEGS = ('fl', 'fr', 'rl', 'rr')
JOINT_KINDS = ('alpha', 'beta', 'steer', 'wheel')
POSTURE_NAMES = ('roll', 'pitch', 'z_g', 'e_fl', 'e_fr', 'e_rl', 'e_rr')
GRAVITY = 9.81
# Force-angle margin (deg) the stance must be back at after a wheel returns to the ground.
RECOVERY_MARGIN_DEG = 10.0


def _stamp(header) -> float:
    """Seconds of a header's stamp, as the in-process transport computes them (ns / 1e9):
    sec + 1e-9 nanosec rounds differently in the last bit, which moved a lift-off time by
    1e-15 s between the two transports."""
    return _seconds(header.stamp)


def _seconds(time) -> float:
    return (time.sec * 1_000_000_000 + time.nanosec) / 1_000_000_000


def _rpy(q) -> tuple[float, float, float]:
    """Roll, pitch, yaw of a geometry_msgs Quaternion (hylos_description.rotations)."""
    return tuple(float(a) for a in rpy_from_quaternion(np.array([q.x, q.y, q.z, q.w])))


def _finite_fields(message, allowed_nan: set[str] = frozenset(), prefix: str = '') -> list[str]:
    """Names of the float fields of a message that hold NaN or infinity."""
    if not prefix and _all_finite(message):
        return []
    bad = []
    for name in _float_bearing(message):
        value = getattr(message, name)
        path = f'{prefix}{name}'
        if isinstance(value, float):
            if not math.isfinite(value) and path not in allowed_nan:
                bad.append(path)
        elif isinstance(value, (list, tuple)) and value and not isinstance(
                value[0], (float, int, str)):
            for item in value:
                bad.extend(_finite_fields(item, allowed_nan, f'{path}[].'))
        elif isinstance(value, (list, tuple, np.ndarray, array.array)):
            numbers = np.asarray(value)
            if numbers.dtype.kind == 'f' and not np.isfinite(numbers).all() and (
                    path not in allowed_nan):
                bad.append(path)
        else:   # a nested message (_float_bearing left out ints, strings and bools)
            bad.extend(_finite_fields(value, allowed_nan, f'{path}.'))
    return bad


def _all_finite(message) -> bool:
    """Whether every float of a message is finite, by its class's float scalars summed in
    one go (NaN or infinity makes the sum non-finite; a false alarm, finite values whose
    sum overflows, is settled by :func:`_finite_fields`' field-by-field walk), its float
    arrays and its sequences of messages: the check read_run makes on every message."""
    scalars, arrays, sequences = _float_plan(message)
    if scalars is not None and not math.isfinite(sum(scalars(message), 0.0)):
        return False
    for get in arrays:
        numbers = np.asarray(get(message))
        if numbers.dtype.kind == 'f' and not np.isfinite(numbers).all():
            return False
    for get in sequences:
        items = get(message)
        if items and isinstance(items[0], (float, int)):
            if not np.isfinite(np.asarray(items, dtype=float)).all():
                return False
        elif items and not isinstance(items[0], str):
            if not all(_all_finite(item) for item in items):
                return False
    return True


# Per message class: the getter of its float scalars at any depth of nested messages (one
# attrgetter, a tuple), and those of its float arrays and its sequences, from one instance
# as _float_bearing decides (an empty sequence's items are looked at when it has some).
_FLOAT_PLANS: dict[type, tuple] = {}


def _float_plan(message) -> tuple:
    plan = _FLOAT_PLANS.get(type(message))
    if plan is None:
        scalars, arrays, sequences = [], [], []

        def walk(msg, prefix: str) -> None:
            for name in _float_bearing(msg):
                value, path = getattr(msg, name), prefix + name
                if isinstance(value, float):
                    scalars.append(path)
                elif isinstance(value, (list, tuple)) and (not value or not isinstance(
                        value[0], (float, int, str))):
                    sequences.append(path)
                elif isinstance(value, (list, tuple, np.ndarray, array.array)):
                    arrays.append(path)
                else:
                    walk(value, path + '.')

        walk(message, '')
        getter = operator.attrgetter(*scalars) if scalars else None
        plan = ((getter if len(scalars) > 1 else (lambda m, g=getter: (g(m),)))
                if getter else None,
                [operator.attrgetter(p) for p in arrays],
                [operator.attrgetter(p) for p in sequences])
        _FLOAT_PLANS[type(message)] = plan
    return plan


# Per message class, the fields that can hold a float: a field's type is the message
# type's, so one instance tells (an empty sequence stays in, its items unknown).
_FLOAT_BEARING: dict[type, tuple[str, ...]] = {}


def _float_bearing(message) -> tuple[str, ...]:
    """The fields of ``message``'s type that can hold a float (cached per class)."""
    names = _FLOAT_BEARING.get(type(message))
    if names is None:
        names = tuple(name for name in message_fields(message)
                      if _may_hold_float(getattr(message, name)))
        _FLOAT_BEARING[type(message)] = names
    return names


def _may_hold_float(value) -> bool:
    if isinstance(value, (str, bytes, bool, int)):
        return False
    if isinstance(value, float):
        return True
    if isinstance(value, np.ndarray):
        return value.dtype.kind == 'f'
    if isinstance(value, array.array):
        return value.typecode in 'fd'
    if isinstance(value, (list, tuple)):
        return not value or not isinstance(value[0], (str, bytes, bool, int))
    return bool(_float_bearing(value))


def _command_nan_ok(message) -> bool:
    """joint_commands carries NaN exactly in the unused field (docs/design.md, Topic
    contract): position of the velocity-controlled joints, velocity of the steering joints."""
    for k, name in enumerate(message.name):
        steer = name.endswith('_steer')
        used = message.position[k] if steer else message.velocity[k]
        if not math.isfinite(used):
            return False
    return True


class _Series:
    def __init__(self):
        self.t: list[float] = []
        self.rows: list = []

    def add(self, t: float, row) -> None:
        self.t.append(t)
        self.rows.append(row)

    def on(self, base_t: np.ndarray, width: int) -> np.ndarray:
        """Latest row stamped at or before each base time (NaN before the first)."""
        out = np.full((len(base_t), width), np.nan)
        if not self.t:
            return out
        order = np.argsort(np.asarray(self.t), kind='stable')
        t = np.asarray(self.t)[order]
        rows = np.asarray(self.rows, dtype=float).reshape(len(t), -1)[order]
        index = np.searchsorted(t, base_t + 1e-9, side='right') - 1
        valid = index >= 0
        out[valid] = rows[index[valid]]
        return out


def read_run(bag_path: str | Path, namespace: str = '', end_time: float | None = None
             ) -> tuple[dict, dict]:
    """(columns, checks) of a run: time series aligned on the ground-truth stamps up to
    ``end_time`` (s, stamp time; all when None), and the per-topic message counts and
    non-finite values found in every message of the bag (parameter events aside), every
    float field at any depth (lists of messages too: transforms, diagnostics)."""
    prefix = namespace.rstrip('/') + '/' if namespace else '/'
    series = new_series()
    counts, nan_topics = defaultdict(int), defaultdict(int)
    clock_sent, clock_sim, slips = [], [], []
    # In the file's order: the runner's bags are written in log-time order, and what is
    # read here is keyed by stamps.
    for topic, _, _, msg, sent_ns in read_bag(bag_path, log_time_order=False):
        counts[topic] += 1
        name = topic[len(prefix):] if topic.startswith(prefix) else topic
        if name == 'joint_commands':
            if not _command_nan_ok(msg) or _finite_fields(msg, {'position', 'velocity'}):
                nan_topics[topic] += 1
        elif name.rsplit('/', 1)[-1] != 'parameter_events' and _finite_fields(msg):
            # NaN is how the bridge declares a double it does not use (terrain.cell_size
            # on a slope): parameter values are not data.
            nan_topics[topic] += 1
        if name == 'ground_truth/odom':
            p, v = msg.pose.pose.position, msg.twist.twist.linear
            series['gt'].add(_stamp(msg.header), (p.x, p.y, p.z, *_rpy(msg.pose.pose.orientation),
                                                  v.x, v.y))
        elif name == 'odom':
            p = msg.pose.pose.position
            series['odom'].add(_stamp(msg.header),
                               (p.x, p.y, p.z, _rpy(msg.pose.pose.orientation)[2]))
        elif name == 'joint_states':
            index = {n: k for k, n in enumerate(msg.name)}
            row = [msg.position[index[f'{leg}_{kind}']] if f'{leg}_{kind}' in index else np.nan
                   for kind in JOINT_KINDS for leg in LEGS]
            series['joints'].add(_stamp(msg.header), row)
        elif name == 'joint_commands':
            index = {n: k for k, n in enumerate(msg.name)}
            row = [msg.position[index[f'{leg}_steer']] if f'{leg}_steer' in index else np.nan
                   for leg in LEGS]
            series['steer_cmd'].add(_stamp(msg.header), row)
        elif name.startswith('contact_forces/') and name.split('/')[-1] in LEGS:
            f = msg.wrench.force
            series[f'force_{name.split("/")[-1]}'].add(_stamp(msg.header), (f.x, f.y, f.z))
        elif name == 'clock':
            clock_sent.append(sent_ns)
            clock_sim.append(_seconds(msg.clock))
        elif name == 'ground_truth/wheel_slip':
            if hasattr(msg, 'header'):
                series['slip'].add(_stamp(msg.header), _slip_values(msg))
            else:
                slips.append((sent_ns, _slip_values(msg)))
        elif name == 'posture':
            index = {n: k for k, n in enumerate(msg.name)}
            series['posture'].add(_stamp(msg.header), [
                msg.position[index[n]] if n in index else np.nan for n in POSTURE_NAMES])
        elif name == 'cmd_vel':
            tw = msg.twist
            series['cmd_vel'].add(_stamp(msg.header), (tw.linear.x, tw.linear.y, tw.angular.z))
    # A Float64MultiArray has no stamp: the bridge publishes it after the clock of its
    # step, so it belongs to the last clock the bridge sent before it (send times of one
    # publisher are exact; delivery order across topics is not).
    order = np.argsort(clock_sent, kind='stable')
    sent, sim = np.asarray(clock_sent)[order], np.asarray(clock_sim)[order]
    for sent_ns, values in slips:
        k = int(np.searchsorted(sent, sent_ns, side='right')) - 1
        series['slip'].add(float(sim[k]) if k >= 0 else 0.0, values)
    if not series['gt'].t:
        raise ValueError(f'{bag_path}: no ground_truth/odom messages')
    checks = {'message_counts': dict(sorted(counts.items())),
              'non_finite_messages': dict(sorted(nan_topics.items()))}
    return series_columns(series, end_time), checks


def new_series() -> defaultdict:
    """Per stream (``gt``, ``joints``, ``force_<leg>``, ...), its stamped rows: what
    :func:`read_run` collects from a bag and the in-process transport records directly."""
    return defaultdict(_Series)


def series_columns(series: dict, end_time: float | None = None) -> dict:
    """The time series aligned on the ground-truth stamps up to ``end_time``."""
    base_t = np.unique(np.asarray(series['gt'].t))
    if end_time is not None:
        base_t = base_t[base_t <= end_time + 1e-9]
    columns = {'t': base_t}
    gt = series['gt'].on(base_t, 8)
    for k, key in enumerate(('x', 'y', 'z', 'roll', 'pitch', 'yaw', 'vx', 'vy')):
        columns[f'gt_{key}'] = gt[:, k]
    joints = series['joints'].on(base_t, 16)
    for k, (kind, leg) in enumerate((kind, leg) for kind in JOINT_KINDS for leg in LEGS):
        columns[f'{kind}_{leg}'] = joints[:, k]
    steer_cmd = series['steer_cmd'].on(base_t, 4)
    for k, leg in enumerate(LEGS):
        columns[f'steer_cmd_{leg}'] = steer_cmd[:, k]
        force = series[f'force_{leg}'].on(base_t, 3)
        for j, axis in enumerate('xyz'):
            columns[f'force_{leg}_{axis}'] = force[:, j]
    slip = series['slip'].on(base_t, 4)
    for k, leg in enumerate(LEGS):
        columns[f'slip_{leg}'] = slip[:, k]
    odom = series['odom'].on(base_t, 4)
    for k, key in enumerate(('x', 'y', 'z', 'yaw')):
        columns[f'odom_{key}'] = odom[:, k]
    posture = series['posture'].on(base_t, 7)
    for k, key in enumerate(POSTURE_NAMES):
        columns[f'est_{key}'] = posture[:, k]
    cmd = series['cmd_vel'].on(base_t, 3)
    for k, key in enumerate(('vx', 'vy', 'wz')):
        columns[f'cmd_{key}'] = cmd[:, k]
    return columns


def _slip_values(msg) -> list[float]:
    """Slip speed per wheel (m/s) from the bridge's ``ground_truth/wheel_slip``."""
    if hasattr(msg, 'name') and hasattr(msg, 'velocity'):  # JointState-like, named per leg
        index = {n.split('_')[0]: k for k, n in enumerate(msg.name)}
        values = msg.velocity if len(msg.velocity) else msg.position
        return [abs(values[index[leg]]) if leg in index else math.nan for leg in LEGS]
    data = list(getattr(msg, 'data', []))
    return [abs(v) for v in data[:4]] + [math.nan] * (4 - len(data[:4]))


def add_derived_columns(columns: dict, scenario: Scenario) -> dict:
    """Reference, desired attitude, vertical loads and contact force norms, from the raw
    columns."""
    t = columns['t']
    reference = reference_trajectory(scenario)
    ref = reference.position_at(t)
    columns['ref_x'], columns['ref_y'] = ref[:, 0], ref[:, 1]
    columns['ref_yaw'] = np.interp(t, reference.t, reference.yaw)
    columns['desired_roll'] = np.zeros_like(t)
    columns['desired_pitch'] = desired_pitch(scenario, columns['gt_yaw'])
    forces = np.stack([np.column_stack([columns[f'force_{leg}_{a}'] for a in 'xyz'])
                       for leg in LEGS], axis=1)
    loads = metrics.vertical_loads(forces, columns['gt_roll'], columns['gt_pitch'])
    norms = np.linalg.norm(forces, axis=2)
    for k, leg in enumerate(LEGS):
        columns[f'load_{leg}'] = loads[:, k]
        columns[f'force_norm_{leg}'] = norms[:, k]
    return columns


def desired_pitch(scenario: Scenario, yaw: np.ndarray) -> np.ndarray:
    """Pitch the posture mode asks for, from the true terrain: zero, except in ``slope``
    mode on a slope terrain, where the platform's x axis lies in the slope plane."""
    if scenario.posture_mode == 'slope' and scenario.terrain.kind == 'slope':
        options = scenario.terrain.options
        return metrics.slope_pitch(float(options.get('angle', 0.2)),
                                   float(options.get('direction', 0.0)), yaw)
    return np.zeros_like(np.asarray(yaw, dtype=float))


def contact_window(columns: dict, scenario: Scenario) -> int:
    """The scenario's contact window in samples."""
    t = columns['t']
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
    return max(1, int(round(scenario.metrics.contact_window / period)))


# A free wheel's force sensor reads the norm of its noise (sigma per component): 1.6
# sigma on average, with a spread of 0.3 sigma over the 5 samples of the contact window,
# so three sigma is 4.7 spreads above it (and the estimator's own 3 N contact threshold
# with the default noise).
NOISE_FLOOR = 3.0


def contact_threshold(scenario: Scenario) -> float:
    """N: the force a wheel's sensor must read for the wheel to count as on the ground,
    the scenario's ``metrics.contact_force``, raised above the force sensors' noise floor
    (NOISE_FLOOR times the bridge's ``noise.contact_force``): the contact figures read the
    force sensors, as on the robot, and with 1 N of noise per component a wheel in the air
    read 1.6 N, never below the 1 N of exact sensors."""
    noise = float(node_parameters(scenario)['sim_bridge'].get('noise.contact_force', 0.0))
    return max(scenario.metrics.contact_force, NOISE_FLOOR * noise)


def in_contact(columns: dict, scenario: Scenario) -> np.ndarray:
    """(n, 4) wheel in contact: force norm, averaged over the contact window, at or above
    :func:`contact_threshold`."""
    norms = np.column_stack([columns[f'force_norm_{leg}'] for leg in LEGS])
    return metrics.moving_average(norms, contact_window(columns, scenario)) >= \
        contact_threshold(scenario)


def stability_margins(columns: dict, contact: np.ndarray, max_evaluations: int = 2000
                      ) -> np.ndarray:
    """Force-angle stability margin (rad, Papadopoulos and Rey 2000) at each step, from the
    true roll and pitch and the measured joints: contact points of the direct kinematic
    model, whole-robot centre of mass, gravity as the net force; the support polygon holds
    the wheels in contact only (fewer than three: margin 0). Evaluated on at most
    ``max_evaluations`` evenly spread steps and on every step where the wheels in contact
    change, and held in between, so that a held value is always one of the same stance
    (held across a change, a margin of three wheels was counted in the four-wheel
    figures: -0.4 deg for 33.3). The steps on four wheels whose quadrilateral is its own
    hull (nearly all) are evaluated in one numpy pass
    (model.stability_posture.force_angle_margins), the others one by one."""
    from hylos_description.geometry import load_default_geometry
    from hylos_description.rotations import rotation_matrix
    from hylos_posture.model.posture import direct_kinematics
    from hylos_posture.model.stability import force_angle_margin
    from hylos_posture.model.stability_posture import (
        centres_of_mass,
        force_angle_margins,
        quadrilateral_is_hull,
        weight_directions,
    )
    from hylos_posture.model.statics import centre_of_mass

    geometry = load_default_geometry()
    n = len(columns['t'])
    stride = max(1, math.ceil(n / max_evaluations))
    margins = np.full(n, np.nan)
    joints = {kind: np.column_stack([columns[f'{kind}_{leg}'] for leg in LEGS])
              for kind in ('alpha', 'beta', 'steer')}
    roll, pitch = np.asarray(columns['gt_roll']), np.asarray(columns['gt_pitch'])
    weight = np.array([0.0, 0.0, -geometry.total_mass * GRAVITY])
    changes = np.flatnonzero(np.any(contact[1:] != contact[:-1], axis=1)) + 1
    four, points = [], []
    for k in np.union1d(np.arange(0, n, stride), changes).tolist():
        alpha, beta, gamma = joints['alpha'][k], joints['beta'][k], joints['steer'][k]
        if not np.all(np.isfinite([roll[k], pitch[k], *alpha, *beta, *gamma])):
            continue
        if np.count_nonzero(contact[k]) < 3:
            margins[k] = 0.0
            continue
        estimate = direct_kinematics(geometry, roll[k], pitch[k], alpha, beta, gamma)
        if contact[k].all():
            four.append(k)
            points.append(estimate.contact_points)
            continue
        margins[k] = force_angle_margin(estimate.contact_points[contact[k]],
                                        centre_of_mass(geometry, alpha, beta),
                                        rotation_matrix(roll[k], pitch[k]).T @ weight
                                        ).margin_rad
    if four:
        index = np.array(four)
        points = np.array(points)
        com = centres_of_mass(geometry, joints['alpha'][index], joints['beta'][index])
        force = geometry.total_mass * GRAVITY * weight_directions(roll[index], pitch[index])
        hull = quadrilateral_is_hull(points, force)
        margins[index[hull]] = force_angle_margins(points[hull], com[hull], force[hull])
        for j in np.flatnonzero(~hull):
            margins[index[j]] = force_angle_margin(points[j], com[j], force[j]).margin_rad
    valid = np.isfinite(margins)
    if np.any(valid):
        index = np.maximum.accumulate(np.where(valid, np.arange(n), 0))
        margins = np.where(np.arange(n) >= np.argmax(valid), margins[index], np.nan)
    return margins


def summarize(columns: dict, checks: dict, scenario: Scenario, real_time_factor: float,
              stability=None) -> dict:
    """The figures of docs/design.md, "Scenarios and reports" (angles in degrees, lengths
    in metres)."""
    t = columns['t']
    settle = scenario.metrics.settle_time
    roll_max, roll_rms = metrics.attitude_errors(t, columns['gt_roll'], columns['desired_roll'],
                                                 settle)
    pitch_max, pitch_rms = metrics.attitude_errors(t, columns['gt_pitch'],
                                                   columns['desired_pitch'], settle)
    reference = reference_trajectory(scenario)
    path = np.column_stack((reference.x, reference.y))
    position = np.column_stack((columns['gt_x'], columns['gt_y']))
    final_ref = reference.position_at(np.array([t[-1]]))[0]
    window = t >= settle
    loads = np.column_stack([columns[f'load_{leg}'] for leg in LEGS])[window]
    norms = np.column_stack([columns[f'force_norm_{leg}'] for leg in LEGS])
    slips = np.column_stack([columns[f'slip_{leg}'] for leg in LEGS])
    contact = in_contact(columns, scenario)
    start, end = float(t[0]), float(t[-1])
    from_settle = [float(t[window][0]) if np.any(window) else end, end]
    summary = {
        'scenario': scenario.name,
        'terrain': scenario.terrain.kind,
        'posture_mode': scenario.posture_mode,
        'trajectory_controller': scenario.trajectory.controller,
        'speed_mps': scenario.trajectory.speed,
        'seed': scenario.seed,
        'noise_seed': scenario.sensor_seed,
        'sensors': scenario.sensors,
        'duration_s': float(t[-1] - t[0]),
        'samples': int(len(t)),
        'roll_error_max_deg': roll_max, 'roll_error_rms_deg': roll_rms,
        'pitch_error_max_deg': pitch_max, 'pitch_error_rms_deg': pitch_rms,
        'roll_abs_max_deg': float(np.degrees(np.max(np.abs(columns['gt_roll'])))),
        'pitch_abs_max_deg': float(np.degrees(np.max(np.abs(columns['gt_pitch'])))),
        'tipped_over': metrics.tipped_over(columns['gt_roll'], columns['gt_pitch'],
                                           scenario.metrics.tip_angle),
    }
    if stability is not None:
        summary['stability_margin_min_deg'] = float(np.degrees(np.nanmin(stability)))
        # With the whole stance on the ground, once settled: what a posture keeps (a wheel
        # in the air leaves the centre of mass near the diagonal of the other three).
        stance = window & contact.all(axis=1) & np.isfinite(stability)
        summary['stance_margin_min_deg'] = float(np.degrees(np.min(stability[stance]))) \
            if np.any(stance) else math.nan
        summary.update(metrics.margin_recovery(t, stability, contact.all(axis=1),
                                               math.radians(RECOVERY_MARGIN_DEG)))
    summary.update(metrics.load_spread(loads))
    summary.update(metrics.lift_off(t[window], norms[window], contact_threshold(scenario),
                                    contact_window(columns, scenario)))
    finite_slip = np.isfinite(slips)
    summary.update(metrics.slip_figures(np.where(finite_slip, slips, 0.0),
                                        contact & finite_slip))
    summary.update(metrics.path_errors(t, position, path, final_ref,
                                       start_time=scenario.trajectory.start_time))
    summary.update(motion_figures(columns, scenario))
    summary['final_heading_error_deg'] = float(np.degrees(
        math.remainder(columns['gt_yaw'][-1] - reference.yaw[-1], 2 * math.pi)))
    summary['trajectory_end_time_s'] = trajectory_end_time(scenario.trajectory)
    if scenario.trajectory.shape == 'segments':
        summary.update(metrics.locomotion_figures(
            t, position, columns['gt_yaw'],
            np.column_stack([columns[f'steer_cmd_{leg}'] for leg in LEGS]),
            scenario.trajectory.segments, scenario.trajectory.start_time))
    odom_ok = np.all(np.isfinite([columns['odom_x'], columns['odom_y']]), axis=0)
    if np.count_nonzero(odom_ok) >= 2:
        summary.update(metrics.odometry_drift(
            position[odom_ok], columns['gt_yaw'][odom_ok],
            np.column_stack((columns['odom_x'], columns['odom_y']))[odom_ok],
            columns['odom_yaw'][odom_ok]))
    summary['windows'] = _windows(summary, start, end, from_settle,
                                  scenario.trajectory.start_time,
                                  t[odom_ok] if np.count_nonzero(odom_ok) >= 2 else None)
    summary['real_time_factor'] = float(real_time_factor)
    summary['non_finite_messages'] = int(sum(checks['non_finite_messages'].values()))
    summary['non_finite_topics'] = sorted(checks['non_finite_messages'])
    summary['message_counts'] = checks['message_counts']
    return summary


def _windows(summary: dict, start: float, end: float, from_settle: list, path_start: float,
             odometry_t) -> dict:
    """[t0, t1] (sim s) over which each figure of the summary is taken, by figure."""
    whole = [start, end]
    groups = {
        'from_settle_time': (from_settle, ('roll_error_', 'pitch_error_', 'mean_loads_n',
                                           'load_', 'lift_off_', 'stance_margin_')),
        'whole_run': (whole, ('roll_abs_', 'pitch_abs_', 'tipped_over', 'stability_margin_',
                              'margin_recovery_', 'contact_returns', 'wheel_slip_')),
        'from_trajectory_start': ([max(start, min(path_start, end)), end],
                                  ('cross_track_',)),
        'last_sample': ([end, end], ('final_',)),
        'by_segment': ([max(start, min(path_start, end)), end],
                       ('crab_', 'spot_turn_', 'steering_flips')),
    }
    if 'motion_window_s' in summary:
        groups['motion'] = (summary['motion_window_s'], ('motion_',))
    if odometry_t is not None:
        groups['odometry'] = ([float(odometry_t[0]), float(odometry_t[-1])],
                              ('odometry_', 'distance_travelled_m'))
    windows = {}
    for span, prefixes in groups.values():
        for key in summary:
            if key.startswith(prefixes):
                windows[key] = span
    return windows


def motion_figures(columns: dict, scenario: Scenario) -> dict:
    """Whole-run figures over the motion phase, from ``trajectory.start_time`` to the
    planned end (issue 8 item 1): the smallest load of each wheel over its own mean,
    the steering swings (counted on a straight path only, where none should happen),
    the attitude errors, and the advance and sideways drift against the plan."""
    t = columns['t']
    start, end = scenario.trajectory.start_time, trajectory_end_time(scenario.trajectory)
    window = (t >= start) & (t <= end + 1e-9)
    if np.count_nonzero(window) < 2 or scenario.trajectory.shape == 'none':
        return {}
    loads = np.column_stack([columns[f'load_{leg}'] for leg in LEGS])[window]
    ratios = metrics.load_ratio_min(loads)
    figures = {'motion_window_s': [float(start), float(end)],
               'motion_load_ratio_min': float(min(ratios)),
               'motion_load_ratio_min_per_wheel': ratios}
    for name in ('roll', 'pitch'):
        error = columns[f'gt_{name}'][window] - columns[f'desired_{name}'][window]
        figures[f'motion_{name}_error_max_deg'] = float(np.degrees(np.max(np.abs(error))))
    if scenario.trajectory.shape == 'straight':
        gamma = np.column_stack([columns[f'steer_{leg}'] for leg in LEGS])[window]
        swings = metrics.steering_swings(gamma)
        figures['motion_steering_swings'] = int(sum(swings))
        figures['motion_steering_abs_max_rad'] = float(np.nanmax(np.abs(gamma)))
    position = np.column_stack((columns['gt_x'], columns['gt_y']))[window]
    reference = np.column_stack((columns['ref_x'], columns['ref_y']))[window]
    figures.update({f'motion_{key}': value for key, value in metrics.advance_and_drift(
        position, reference, float(columns['ref_yaw'][window][0])).items()})
    return figures


def write_timeseries(columns: dict, path: str | Path) -> None:
    names = list(columns)
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(names)
        for row in zip(*(columns[n] for n in names), strict=True):
            writer.writerow(f'{v:.6g}' for v in row)


def read_timeseries(path: str | Path) -> dict:
    with open(path, newline='', encoding='utf-8') as stream:
        reader = csv.reader(stream)
        names = next(reader)
        rows = np.array([[float(v) for v in row] for row in reader]).reshape(-1, len(names))
    return {name: rows[:, k] for k, name in enumerate(names)}
