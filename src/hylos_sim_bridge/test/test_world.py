"""The simulated rover: static loads, rolling, joint tracking and limits, sensors, the
asymmetric terrain with locked legs (issue 3, item 3)."""

import math

import numpy as np
import pytest
from hylos_description.geometry import load_default_geometry
from hylos_description.rotations import rotation_matrix
from hylos_sim_bridge.terrain import make_terrain
from hylos_sim_bridge.world import GRAVITY, HylosWorld, SensorNoise

GEOMETRY = load_default_geometry()
WEIGHT = GEOMETRY.total_mass * GRAVITY
ZERO = np.zeros(4)


@pytest.fixture
def flat_world():
    world = HylosWorld(GEOMETRY)
    yield world
    world.close()


def _rotation(reading):
    return rotation_matrix(*reading.rpy)


def test_at_rest_on_flat_ground_the_loads_sum_to_the_weight_and_are_even(flat_world):
    flat_world.step(200)
    reading = flat_world.read()
    assert np.all(reading.wheel_in_contact) and not reading.body_in_contact
    total = reading.contact_force.sum(axis=0)
    assert np.linalg.norm(total - [0.0, 0.0, WEIGHT]) < 0.01 * WEIGHT
    loads = reading.contact_force[:, 2]
    assert np.all(np.abs(loads - loads.mean()) < 0.10 * loads.mean()), loads
    # Inclinometer and accelerometer at rest: level, specific force +g up.
    assert reading.imu_roll_pitch == pytest.approx([0.0, 0.0], abs=1e-4)
    assert reading.imu_linear_acceleration == pytest.approx([0.0, 0.0, GRAVITY], abs=0.02)
    assert reading.position[2] == pytest.approx(0.26, abs=0.002)   # z_g on level ground


def _momentum(world) -> np.ndarray:
    """Linear momentum of the whole robot in odom (every link's mass at its CoM)."""
    c = world.client
    links = list(range(c.getNumJoints(world.robot)))
    total = c.getDynamicsInfo(world.robot, -1)[0] * np.array(c.getBaseVelocity(world.robot)[0])
    for link, state in zip(links, c.getLinkStates(world.robot, links, computeLinkVelocity=1),
                           strict=True):
        total += c.getDynamicsInfo(world.robot, link)[0] * np.array(state[6])
    return total


def test_contact_forces_are_the_ground_impulse_over_the_control_period():
    # The ground is the only external force besides gravity, so the momentum change of
    # the robot over a control period is T (m g + F) with F the period's mean contact
    # force. A reading of the last physics step alone misses this by up to 150-200 N
    # when the legs and wheels change speed (the solver moves the load between the
    # diagonals from one step to the next).
    world = HylosWorld(GEOMETRY, make_terrain('asymmetric'))
    try:
        rng = np.random.default_rng(0)
        substeps = round(world.physics_rate / 100.0)    # the world's default control rate
        period = substeps / world.physics_rate
        gravity = np.array([0.0, 0.0, -WEIGHT])
        before = _momentum(world)
        worst = 0.0
        for k in range(60):
            if k % 5 == 0:
                rates = rng.uniform(-0.6, 0.6, 4)
                world.set_command(rates, -rates, ZERO, rng.uniform(-5.0, 5.0, 4))
            world.step(substeps)
            reading = world.read()
            after = _momentum(world)
            ground = _rotation(reading) @ reading.contact_force.sum(axis=0)
            worst = max(worst, np.linalg.norm((after - before) / period - gravity - ground))
            before = after
        # (The rest is the platform turning within the period: each step's force is
        # turned into base_link with that step's attitude, the check turns back with the
        # last one.)
        assert worst < 0.01 * WEIGHT, worst
    finally:
        world.close()


def test_at_rest_the_contact_forces_are_steady_and_carry_the_weight(flat_world):
    loads = []
    for _ in range(100):
        flat_world.step(4)
        loads.append(flat_world.read().contact_force[:, 2])
    loads = np.array(loads)
    assert np.all(np.abs(np.diff(loads, axis=0)) < 2.0)
    assert loads.sum(axis=1).mean() == pytest.approx(WEIGHT, rel=0.01)


def test_at_rest_on_a_slope_friction_holds_the_weight_in_base_link():
    world = HylosWorld(GEOMETRY, make_terrain('slope', {'angle': 0.25, 'direction': 0.6}))
    try:
        world.spawn(0.3, -0.2, 1.0)
        world.step(200)
        reading = world.read()
        rotation = _rotation(reading)
        expected = rotation.T @ np.array([0.0, 0.0, WEIGHT])
        total = reading.contact_force.sum(axis=0)
        # Only a correctly signed friction force makes the sum point straight up.
        assert np.linalg.norm(total - expected) < 0.01 * WEIGHT, total
        assert reading.imu_linear_acceleration == pytest.approx(expected / GEOMETRY.total_mass,
                                                                abs=0.05)
        assert np.linalg.norm(reading.linear_velocity) < 1e-3
    finally:
        world.close()


@pytest.mark.parametrize('yaw', [0.0, 1.0, -2.5])
def test_spawn_puts_base_link_at_the_start_pose_on_a_slope(yaw):
    """The odometry starts at the start pose (docs/design.md, "Conventions"), so base_link
    must be there in the world: on a 30 deg slope G, 0.20 m above the wheel centres' plane,
    stands 0.20 sin 30 deg = 0.10 m downhill of the foot of its normal on that plane,
    which is where the rover was placed before (0.098 m off)."""
    world = HylosWorld(GEOMETRY, make_terrain('slope', {'angle': math.radians(30.0),
                                                        'direction': 0.785}))
    try:
        world.spawn(0.3, -0.2, yaw)
        reading = world.read()
        assert np.linalg.norm(reading.position[:2] - [0.3, -0.2]) < 0.005, reading.position
        assert reading.rpy[2] == pytest.approx(yaw, abs=0.01)
    finally:
        world.close()


def test_wheels_only_roll_r_omega_t_straight_ahead():
    world = HylosWorld(GEOMETRY)
    try:
        yaw = 0.7
        world.spawn(0.0, 0.0, yaw)
        omega, duration = 6.0, 2.0
        start = world.read()
        world.set_command(ZERO, ZERO, ZERO, np.full(4, omega))
        world.step(int(duration * world.physics_rate))
        end = world.read()
        travel = end.position[:2] - start.position[:2]
        along = travel @ [math.cos(yaw), math.sin(yaw)]
        assert along == pytest.approx(GEOMETRY.wheel_radius * omega * duration, rel=0.02)
        assert abs(math.degrees(end.rpy[2] - start.rpy[2])) < 0.5
        assert abs(travel @ [-math.sin(yaw), math.cos(yaw)]) < 0.005
        assert np.all(end.wheel_slip < 2e-3), end.wheel_slip
        assert end.joint_velocity[3::4] == pytest.approx(np.full(4, omega), rel=1e-3)
    finally:
        world.close()


def test_leg_rate_and_steering_commands_are_tracked_on_the_ground(flat_world):
    rate, duration = 0.3, 0.8
    alpha_rate = np.array([rate, rate, -rate, -rate])     # platform sinks, legs fold
    start = flat_world.read().joint_position
    flat_world.set_command(alpha_rate, -alpha_rate, ZERO, ZERO)
    flat_world.step(int(duration * flat_world.physics_rate))
    moved = flat_world.read()
    move = rate * duration
    assert np.all(np.abs((moved.joint_position - start)[0::4] - alpha_rate * duration)
                  < 0.01 * move)
    assert np.all(np.abs((moved.joint_position - start)[1::4] + alpha_rate * duration)
                  < 0.01 * move)
    # Front knees swinging the locked front wheels forward drag them over the ground.
    flat_world.spawn(0.0, 0.0, 0.0)
    flat_world.set_command(ZERO, np.array([0.5, 0.5, 0.0, 0.0]), ZERO, ZERO)
    flat_world.step(20)
    slip = flat_world.read().wheel_slip
    assert np.all(slip[:2] > 0.01) and np.all(slip[2:] < 0.5 * slip[:2]), slip
    flat_world.spawn(0.0, 0.0, 0.0)
    steer = np.array([0.6, -0.4, 0.3, -0.8])
    flat_world.set_command(ZERO, ZERO, steer, ZERO)
    flat_world.step(int(0.5 * flat_world.physics_rate))
    assert np.all(np.abs(flat_world.read().joint_position[2::4] - steer) < 0.01 * np.abs(steer))


def test_joint_rate_torque_and_angle_limits_hold():
    world = HylosWorld(GEOMETRY)
    c = world.client
    try:
        # Hold the platform in the air so that every joint can run into its limits.
        position, orientation = c.getBasePositionAndOrientation(world.robot)
        c.resetBasePositionAndOrientation(world.robot, [0, 0, 1.0], orientation)
        c.createConstraint(world.robot, -1, -1, -1, c.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                           [0, 0, 1.0])
        world.set_command(np.full(4, 5.0), np.array([-5.0, 5.0, -5.0, 5.0]),
                          np.full(4, 3.0), np.full(4, 100.0))
        peak = np.zeros(16)
        free_peak = np.zeros(16)
        low = np.tile([0, 0, 0, 0], 4).astype(float)
        low[0::4], low[1::4] = GEOMETRY.alpha_min, GEOMETRY.beta_min
        high = low.copy()
        high[0::4], high[1::4] = GEOMETRY.alpha_max, GEOMETRY.beta_max
        legs = np.sort(np.concatenate((np.arange(0, 16, 4), np.arange(1, 16, 4))))
        for _ in range(int(2.0 * world.physics_rate)):
            world.step()
            reading = world.read()
            speed = np.abs(reading.joint_velocity)
            peak = np.maximum(peak, speed)
            q = reading.joint_position[legs]
            if np.all(np.minimum(q - low[legs], high[legs] - q) > 0.05):
                free_peak = np.maximum(free_peak, speed)
            assert np.all(np.abs(reading.joint_effort) <= np.tile(
                [GEOMETRY.leg_effort, GEOMETRY.leg_effort, GEOMETRY.steer_effort,
                 GEOMETRY.wheel_effort], 4) + 1e-6)
        q = reading.joint_position
        tolerance = 1e-3
        assert np.all(q[0::4] <= GEOMETRY.alpha_max + tolerance)
        assert q[0::4] == pytest.approx(GEOMETRY.alpha_max, abs=0.01)
        assert np.all(q[1::4] >= GEOMETRY.beta_min - tolerance)
        assert np.all(q[1::4] <= GEOMETRY.beta_max + tolerance)
        assert q[2::4] == pytest.approx(np.full(4, GEOMETRY.steer_max), abs=0.01)
        # Moving freely, the leg joints run at their rate limit, no faster; when one stops
        # on an angle limit the jerk passes to the other through the (compliant) servo
        # for a step or two, by about 2 %.
        assert free_peak[legs] == pytest.approx(np.full(8, GEOMETRY.leg_rate), rel=0.01)
        assert np.all(peak[legs] <= GEOMETRY.leg_rate * 1.03)
        assert np.all(peak[2::4] <= GEOMETRY.steer_rate * 1.01)
        assert np.all(peak[3::4] <= GEOMETRY.wheel_rate * 1.01)
        assert peak[3::4] == pytest.approx(np.full(4, GEOMETRY.wheel_rate), rel=0.01)
        with pytest.raises(ValueError, match='wheel_rate'):
            world.set_command(ZERO, ZERO, ZERO, np.array([0.0, np.nan, 0.0, 0.0]))
    finally:
        world.close()


def test_locked_legs_on_the_asymmetric_terrain_roll_past_25_deg_or_tip_over():
    world = HylosWorld(GEOMETRY, make_terrain('asymmetric'), physics_rate=240.0)
    try:
        speed = 0.08
        world.set_command(ZERO, ZERO, ZERO, np.full(4, speed / GEOMETRY.wheel_radius))
        worst, tipped = 0.0, False
        while world.time < 40.0 and not tipped:
            world.step(24)
            reading = world.read()
            worst = max(worst, abs(reading.rpy[0]))
            tipped = reading.body_in_contact or worst > math.radians(60.0)
            if worst > math.radians(25.0) and reading.position[0] > 2.7:
                break
        assert tipped or math.degrees(worst) > 25.0
    finally:
        world.close()


def test_spawn_on_rough_ground_is_settled_not_dropped():
    world = HylosWorld(GEOMETRY, make_terrain('rough', {'seed': 2, 'amplitude': 0.05}))
    try:
        world.spawn(1.0, -0.5, 2.0)
        first = world.read()
        assert world.time == 0.0
        assert first.rpy[2] == pytest.approx(2.0, abs=0.02)
        assert np.linalg.norm(first.linear_velocity) < 0.02
        assert np.count_nonzero(first.wheel_in_contact) >= 3
        world.step(200)
        later = world.read()
        assert abs(later.position[2] - first.position[2]) < 0.003
        assert np.linalg.norm(later.position[:2] - first.position[:2]) < 0.003
    finally:
        world.close()


def test_spawn_conforms_the_legs_to_the_ground_under_each_wheel():
    """Every wheel touches at spawn and carries load, and nothing moves afterwards: on
    rough ground and with the front-left wheel alone beyond a 0.06 m drop (four contact
    points off any plane: the nominal legs would leave one wheel in the air)."""
    for terrain, x, yaw in ((make_terrain('rough', {'seed': 3, 'amplitude': 0.05}), 0.4, 0.3),
                            (make_terrain('step', {'height': -0.06, 'position': 0.4}), 0.2,
                             0.0)):
        world = HylosWorld(GEOMETRY, terrain)
        try:
            world.spawn(x, 0.0, yaw)
            first = world.read()
            assert np.all(first.wheel_in_contact)
            loads = first.contact_force[:, 2]
            assert np.all(loads > 0.3 * GEOMETRY.total_mass * 9.81 / 4), loads
            world.step(200)
            later = world.read()
            assert abs(later.position[2] - first.position[2]) < 0.002
            assert np.max(np.abs(later.rpy[:2] - first.rpy[:2])) < math.radians(0.2)
        finally:
            world.close()


def test_noise_is_seeded_and_off_means_exact():
    noise = SensorNoise(attitude=0.01, gyro=0.01, accel=0.1, encoder_resolution=0.001,
                        joint_velocity=0.01, contact_force=0.5)
    worlds = [HylosWorld(GEOMETRY, noise=noise, seed=s) for s in (3, 3, 4)]
    exact = HylosWorld(GEOMETRY)
    try:
        for w in worlds + [exact]:
            w.step(10)
        a, b, c = (w.read() for w in worlds)
        assert np.array_equal(a.imu_roll_pitch, b.imu_roll_pitch)
        assert np.array_equal(a.contact_force, b.contact_force)
        assert not np.array_equal(a.imu_roll_pitch, c.imu_roll_pitch)
        steps = a.joint_position / 0.001
        assert steps == pytest.approx(np.round(steps), abs=1e-6)
        e = exact.read()
        assert e.imu_roll_pitch == pytest.approx(e.rpy[:2], abs=1e-12)
        assert np.array_equal(e.position, a.position)     # noise never touches physics
    finally:
        for w in worlds + [exact]:
            w.close()


def test_friction_never_exceeds_the_coulomb_limit_while_the_legs_move(flat_world):
    rng = np.random.default_rng(0)
    c = flat_world.client
    worst = 0.0
    for k in range(150):
        if k % 10 == 0:
            rates = rng.uniform(-0.3, 0.3, 4)
            flat_world.set_command(rates, -rates, ZERO, rng.uniform(-1.0, 1.0, 4))
        flat_world.step(4)
        for point in c.getContactPoints(flat_world.robot, flat_world.terrain_id):
            if point[9] > 1.0:
                worst = max(worst, math.hypot(point[10], point[12]) / point[9])
    assert 0.5 < worst <= flat_world.friction.lateral * (1.0 + 1e-6)


def test_a_world_prints_nothing_on_standard_output(capfd):
    """PyBullet's ``argv[0]=`` on connecting stays off stdout (one line per world in a
    campaign's progress otherwise); what the process prints after it still arrives."""
    capfd.readouterr()
    world = HylosWorld(GEOMETRY)
    world.close()
    print('after the world')
    assert capfd.readouterr().out == 'after the world\n'
