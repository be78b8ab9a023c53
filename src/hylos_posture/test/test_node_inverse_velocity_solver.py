"""Inverse-velocity solver: the core against the model, and the node's stamp joins,
cmd_vel selection, time-outs and rejections (in-process, a fresh Context per test)."""

import math
import time
from contextlib import contextmanager

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from hylos_common.messages import set_stamp
from hylos_description.geometry import (
    JOINT_NAMES,
    LEGS,
    POSTURE_NAMES,
    load_default_geometry,
)
from hylos_posture.model.control import grounded_clearance
from hylos_posture.model.inverse_velocity import joint_rates_from_u
from hylos_posture.model.kinematics import Configuration, leg_kinematics
from hylos_posture.model.posture import direct_kinematics
from hylos_posture.model.state_velocity import state_velocity
from hylos_posture.model.statics import contact_forces
from hylos_posture.model.velocity import slip_velocity
from hylos_posture.nodes.common import plane_quaternion
from hylos_posture.nodes.inverse_velocity_solver import (
    CMD_VEL_RESYNC,
    MAX_TOE,
    CmdVelSync,
    InverseVelocitySolver,
    InverseVelocitySolverCore,
)
from hylos_testing.harness import RobotProbe, command_arrays, spin_until
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

GEOMETRY = load_default_geometry()
R = GEOMETRY.wheel_radius
ESTIMATE = direct_kinematics(GEOMETRY, 0.0, 0.0, GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal)
NORMAL = ESTIMATE.plane_normal
POSTURE = ESTIMATE.posture


def test_cmd_vel_sync_waits_for_the_previous_step_while_its_source_is_in_step():
    sync = CmdVelSync()
    sync.sensor(0)
    sync.sensor(10 * MS)
    sync.receive(0, np.array([0.1, 0.0, 0.0]))        # the answer to t_0 = 0 on sim time
    assert sync.buffer.newest_stamp == 0
    choice = sync.select(20 * MS, 10 * MS, has_source=lambda: True)
    assert choice.cmd_vel is None and choice.wait_for == 10 * MS and choice.start_wait
    again = sync.select(20 * MS, 10 * MS, has_source=lambda: True)
    assert again.cmd_vel is None and not again.start_wait and sync.waiting
    sync.receive(10 * MS, np.array([0.2, 0.0, 0.0]))
    choice = sync.select(20 * MS, 10 * MS, has_source=lambda: True)
    np.testing.assert_array_equal(choice.cmd_vel, [0.2, 0.0, 0.0])
    assert not choice.stale and not sync.waiting and not sync.wait_expired()


def test_cmd_vel_sync_without_a_source_or_waiting_takes_the_newest():
    sync = CmdVelSync()
    sync.receive(5 * MS, np.array([0.1, 0.0, 0.0]))
    for has_source, wait in ((False, True), (True, False)):
        sync.wait = wait
        choice = sync.select(30 * MS, 20 * MS, has_source=lambda h=has_source: h)
        np.testing.assert_array_equal(choice.cmd_vel, [0.1, 0.0, 0.0])
    assert sync.stale_steps == 0
    sync.timeout = 10 * MS
    stale = sync.select(30 * MS, 20 * MS, has_source=lambda: False)
    assert stale.stale and not stale.cmd_vel.any() and sync.stale_steps == 1


def test_cmd_vel_sync_out_of_step_after_a_time_out_until_it_answers_in_a_row():
    sync = CmdVelSync()
    assert sync.select(20 * MS, 10 * MS, has_source=lambda: True).cmd_vel is None
    assert sync.wait_expired() and not sync.in_step and sync.wait_timeouts == 1
    # Out of step: the newest cmd_vel (none: zero) without waiting.
    assert sync.select(20 * MS, 10 * MS, has_source=lambda: True).stale
    for k in range(2, 2 + CMD_VEL_RESYNC):
        assert not sync.in_step
        sync.sensor(k * 10 * MS)       # an answer is stamped like the sensors it answers
        sync.receive(k * 10 * MS, np.zeros(3))
        assert sync.select((k + 1) * 10 * MS, k * 10 * MS, lambda: True).cmd_vel is not None
    assert sync.in_step


def test_cmd_vel_sync_zero_stamp_is_teleop_at_the_newest_sensor_stamp():
    sync = CmdVelSync()
    sync.sensor(10 * MS)               # not sim time from 0: a zero stamp is teleop's
    sync.sensor(20 * MS)
    assert sync.receive(0, np.array([0.1, 0.0, 0.0])) == 20 * MS
    assert sync.receive(0, np.array([0.3, 0.0, 0.0])) == 20 * MS   # replaces it
    np.testing.assert_array_equal(sync.buffer.find(20 * MS), [0.3, 0.0, 0.0])
    assert sync.receive(10 * MS, np.zeros(3)) is None               # out of order


def test_cmd_vel_sync_teleop_is_filed_at_the_newest_sensor_stamp_and_the_newest_wins():
    sync = CmdVelSync()
    for k in range(4):
        sync.sensor(k * 10 * MS)
    wall = 1_765_000_000 * 1_000_000_000   # the sender's wall clock on a sim-time suite
    for stamp, vx in ((0, 0.1), (wall, 0.2), (25 * MS, 0.3), (0, 0.4)):
        assert not sync.is_answer(stamp)
        assert sync.receive(stamp, np.array([vx, 0.0, 0.0])) == 30 * MS
    assert len(sync.buffer) == 1 and sync.teleop_received == 4
    assert sync.is_answer(30 * MS) and sync.is_answer(40 * MS)   # a step on its way
    choice = sync.select(40 * MS, 30 * MS, has_source=lambda: True)
    np.testing.assert_array_equal(choice.cmd_vel, [0.4, 0.0, 0.0])


def test_cmd_vel_sync_a_burst_never_makes_a_step_wait():
    """One command per step or a burst of 1000: each step uses the newest command sent
    during the step before, and no wait ever times out (the lock-step clock would stand
    still); only t_2, on sim time from 0, waits for teleop's next command (its zero stamps
    looked like repeats of a t_0 answer until then)."""
    for per_step in (1, 10, 1000):
        sync = CmdVelSync()
        used = []
        for k in range(30):
            stamp = k * 10 * MS
            sync.sensor(stamp)
            choice = sync.select(stamp, stamp - 10 * MS if k else None, lambda: True)
            burst = [0.05 * (k + 1) - 1e-4 * (per_step - 1 - j) for j in range(per_step)]
            for vy in burst:
                sync.receive(0, np.array([0.0, vy, 0.0]))
            if choice.cmd_vel is None:
                assert k == 2 and not sync.waiting, per_step
                choice = sync.select(stamp, stamp - 10 * MS, lambda: True)
            used.append(choice.cmd_vel[1])
        assert not sync.in_step and not sync.waiting and sync.wait_timeouts == 0
        assert used[4:] == pytest.approx([0.05 * k for k in range(4, 30)])


def test_cmd_vel_sync_teleop_at_start_up_waits_only_on_the_sim_time_t0_answer():
    """On sim time from 0 a zero stamp up to the solve of t_2 may be the in-step source's
    answer to t_0, once for each t_0 received: a repeat is ignored, not teleop; a zero
    stamp beyond that count is teleop's and ends the wait of t_2."""
    sync = CmdVelSync()
    sync.sensor(0)
    assert sync.receive(0, np.array([0.1, 0.0, 0.0])) == 0
    sync.sensor(10 * MS)
    assert not sync.is_answer(0)                  # t_0 was received once, and answered
    assert sync.receive(0, np.array([0.9, 0.0, 0.0])) == 10 * MS    # teleop's
    np.testing.assert_array_equal(sync.select(10 * MS, 0, lambda: True).cmd_vel,
                                  [0.1, 0.0, 0.0])
    sync.sensor(20 * MS)
    assert sync.select(20 * MS, 10 * MS, lambda: True).cmd_vel is not None   # no wait
    sync = CmdVelSync()
    sync.sensor(0)
    sync.receive(0, np.array([0.1, 0.0, 0.0]))
    sync.sensor(10 * MS)
    sync.sensor(20 * MS)
    assert sync.select(20 * MS, 10 * MS, lambda: True).cmd_vel is None   # waits for t_1
    sync.receive(0, np.array([0.2, 0.0, 0.0]))     # teleop: the wait ends, no time-out
    assert not sync.in_step and not sync.waiting and sync.wait_timeouts == 0
    assert sync.select(20 * MS, 10 * MS, lambda: True).cmd_vel is not None


def test_cmd_vel_sync_a_late_repeat_of_the_t0_answer_is_not_teleop():
    """Under load the start-up hold republished t_0, and the trajectory controller's
    answer to that repeat reached the solver while t_2 waited for the answer to t_1: it
    was taken as teleop, filed at t_2, and the answer to t_1 after it was rejected as out
    of order (the run differed from the same run in process)."""
    sync = CmdVelSync()
    sync.sensor(0)
    sync.sensor(0)                                  # the hold's repeat of t_0
    sync.receive(0, np.array([0.1, 0.0, 0.0]))
    sync.sensor(10 * MS)
    assert sync.select(10 * MS, 0, lambda: True).cmd_vel is not None
    sync.sensor(20 * MS)
    assert sync.select(20 * MS, 10 * MS, lambda: True).cmd_vel is None   # waits for t_1
    assert sync.receive(0, np.array([0.1, 0.0, 0.0])) == 0    # the repeat: ignored
    assert sync.in_step and sync.waiting and sync.teleop_received == 0
    assert sync.receive(10 * MS, np.array([0.2, 0.0, 0.0])) == 10 * MS
    np.testing.assert_array_equal(sync.select(20 * MS, 10 * MS, lambda: True).cmd_vel,
                                  [0.2, 0.0, 0.0])
    assert sync.in_step and sync.wait_timeouts == 0
    sync.sensor(30 * MS)
    assert not sync.is_answer(0)                    # past t_2: teleop's


def test_cmd_vel_sync_an_answer_wins_over_teleop_of_its_step():
    sync = CmdVelSync()
    for k in range(4):
        sync.sensor(k * 10 * MS)
    sync.receive(0, np.array([0.1, 0.0, 0.0]))
    assert sync.receive(30 * MS, np.array([0.2, 0.0, 0.0])) == 30 * MS
    sync.receive(0, np.array([0.3, 0.0, 0.0]))      # teleop after the answer: ignored
    np.testing.assert_array_equal(sync.buffer.find(30 * MS), [0.2, 0.0, 0.0])
    for k in range(4, 4 + CMD_VEL_RESYNC):
        sync.sensor(k * 10 * MS)
        sync.select(k * 10 * MS, (k - 1) * 10 * MS, lambda: True)
        sync.receive(k * 10 * MS, np.zeros(3))
    assert sync.in_step


def nominal(gamma=None):
    return Configuration.make(0.0, 0.0, GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal,
                              gamma, NORMAL)


def residual(configuration, cmd_vel, pi_dot, command):
    x_dot = state_velocity(configuration, NORMAL, cmd_vel[:2], cmd_vel[2], pi_dot)[:6]
    return float(np.max(np.abs(slip_velocity(GEOMETRY, configuration, x_dot,
                                             joint_rates_from_u(command.u)))))


def test_forward_speed_gives_wheel_rates_v_over_r():
    core = InverseVelocitySolverCore(GEOMETRY)
    command = core.solve(nominal(), NORMAL, np.array([0.1, 0.0, 0.0]), np.zeros(7))
    u = command.u.reshape(4, 3)
    np.testing.assert_allclose(u[:, 2], 0.1 / R, atol=1e-9)
    np.testing.assert_allclose(u[:, :2], 0.0, atol=1e-9)
    np.testing.assert_allclose(command.gamma, 0.0, atol=1e-9)


def test_yaw_rate_gives_tangent_steering():
    core = InverseVelocitySolverCore(GEOMETRY)
    core.align_steering = False   # the steering solve alone (gamma = 0 is not fed back)
    command = core.solve(nominal(), NORMAL, np.array([0.0, 0.0, 0.2]), np.zeros(7))
    points = ESTIMATE.contact_points
    heading = np.column_stack((np.cos(command.gamma), np.sin(command.gamma)))
    # Each wheel heads perpendicular to its radius from the turning centre G.
    np.testing.assert_allclose(np.einsum('ij,ij->i', heading, points[:, :2]), 0.0,
                               atol=1e-9)
    speed = np.abs(command.u.reshape(4, 3)[:, 2]) * R
    np.testing.assert_allclose(speed, 0.2 * np.hypot(points[:, 0], points[:, 1]), rtol=1e-9)
    assert residual(nominal(command.gamma), np.array([0.0, 0.0, 0.2]), np.zeros(7),
                    command) < 1e-9


def test_roll_rate_needs_steering_and_does_not_slip_once_fed_back():
    core = InverseVelocitySolverCore(GEOMETRY)
    core.steering = 'exact'
    pi_dot = np.array([0.1, 0, 0, 0, 0, 0, 0])
    first = core.solve(nominal(), NORMAL, np.zeros(3), pi_dot)
    assert np.max(np.abs(first.gamma)) > 1.0
    assert np.max(np.abs(first.u.reshape(4, 3)[:, :2])) > 1e-3
    fed_back = nominal(first.gamma)
    second = core.solve(fed_back, NORMAL, np.zeros(3), pi_dot)
    assert residual(fed_back, np.zeros(3), pi_dot, second) < 1e-6


def test_locomotion_steering_holds_the_wheels_under_posture_motion():
    """The default rule: a roll rate at standstill, or under a cmd_vel below hold_speed,
    does not turn the wheels; a cmd_vel above it steers them along it."""
    core = InverseVelocitySolverCore(GEOMETRY)
    core.hold_speed = 0.005
    pi_dot = np.array([0.1, 0, 0, 0, 0, 0, 0])
    for cmd_vel in (np.zeros(3), np.array([0.002, 0.003, 0.0])):
        command = core.solve(nominal(), NORMAL, cmd_vel, pi_dot)
        np.testing.assert_array_equal(command.gamma, 0.0)
        assert np.max(np.abs(command.u.reshape(4, 3)[:, :2])) > 1e-3
    crab = core.solve(nominal(), NORMAL, np.array([0.02, 0.02, 0.0]), pi_dot)
    np.testing.assert_allclose(crab.gamma, np.pi / 4, atol=1e-9)


def test_traction_share_integrates_towards_equal_friction_ratios():
    """s_t integrates K_t (f_t - f_n sum f_t / sum f_n) over the stamps: the wheel pushing
    more than its share turns slower, the sum stays zero, a restart zeroes it."""
    core = InverseVelocitySolverCore(GEOMETRY)
    core.contact_force_gain = 1e-9
    core.traction_gain = 1e-3
    f_0, _ = core.reference_forces(nominal())
    forces = np.column_stack((np.array([10.0, 10.0, 20.0, 20.0]), np.zeros(4), f_0))
    rates = []
    for k in range(3):
        command = core.solve(nominal(), NORMAL, np.array([0.05, 0.0, 0.0]), np.zeros(7),
                             f_0, (k + 1) * 10 * MS, forces)
        rates.append(command.u.reshape(4, 3)[:, 2])
    np.testing.assert_allclose(rates[0], 0.05 / R, atol=1e-12)   # the integral starts at 0
    step = 1e-3 * 0.01 * np.array([-5.0, -5.0, 5.0, 5.0])
    np.testing.assert_allclose(rates[1], (0.05 - step) / R, atol=1e-9)
    np.testing.assert_allclose(rates[2], (0.05 - 2 * step) / R, atol=1e-9)
    core.reset_force_filter()
    command = core.solve(nominal(), NORMAL, np.array([0.05, 0.0, 0.0]), np.zeros(7), f_0,
                         40 * MS, forces)
    np.testing.assert_allclose(command.u.reshape(4, 3)[:, 2], 0.05 / R, atol=1e-12)


def test_sideways_share_steers_a_toe_of_at_most_max_toe():
    """The sideways friction share leans each rolling wheel's heading (a toe angle); an
    internal sideways force no toe relieves must not wind the integral up beyond MAX_TOE
    of the commanded speed, however long it lasts."""
    core = InverseVelocitySolverCore(GEOMETRY)
    core.contact_force_gain = 1e-9
    core.traction_gain = 1e-2
    f_0, _ = core.reference_forces(nominal())
    # The left wheels pushed left, the right ones right: a squeeze, zero in sum.
    forces = np.column_stack((np.zeros(4), 20.0 * np.array([1.0, -1.0, 1.0, -1.0]), f_0))
    speed = 0.03
    for k in range(400):
        command = core.solve(nominal(), NORMAL, np.array([speed, 0.0, 0.0]), np.zeros(7),
                             f_0, (k + 1) * 10 * MS, forces)
    toe = np.abs(command.gamma)
    assert np.all(toe > 0.5 * MAX_TOE)        # it did steer against the squeeze
    np.testing.assert_allclose(toe, MAX_TOE, rtol=0.02)


def test_contact_force_correction_acts_on_the_twist_mode_only():
    """Eq. 37 on the diagonal pattern d: a load error on the moments statics fixes (total,
    front-rear, left-right) gives no leg motion; the twist part moves the overloaded
    diagonal out of the ground at K_f d d^T (f_n - f_0). per_wheel is the paper's form."""
    core = InverseVelocitySolverCore(GEOMETRY)
    core.contact_force_gain = 1e-3
    f_0, twist = core.reference_forces(nominal())
    np.testing.assert_allclose(twist, [0.5, -0.5, -0.5, 0.5], atol=1e-12)

    def normal_slip(forces):
        command = core.solve(nominal(), NORMAL, np.zeros(3), np.zeros(7), forces)
        return slip_velocity(GEOMETRY, nominal(), np.zeros(6),
                             joint_rates_from_u(command.u))[:, 2]

    statics_fixed = np.array([4.0, 4.0, 4.0, 4.0]) + np.array([3.0, 3.0, -3.0, -3.0]) \
        + np.array([2.0, -2.0, 2.0, -2.0])
    np.testing.assert_allclose(normal_slip(f_0 + statics_fixed), 0.0, atol=1e-12)
    diagonal = np.array([5.0, -5.0, -5.0, 5.0])
    np.testing.assert_allclose(normal_slip(f_0 + statics_fixed + diagonal), 1e-3 * diagonal,
                               atol=1e-9)
    core.contact_force_form = 'per_wheel'
    np.testing.assert_allclose(normal_slip(f_0 + statics_fixed + diagonal),
                               1e-3 * (statics_fixed + diagonal), atol=1e-9)
    core.contact_force_gain = 0.0
    assert np.all(core.solve(nominal(), NORMAL, np.zeros(3), np.zeros(7),
                             f_0 + diagonal).u == 0.0)


def test_a_lifted_wheel_is_pushed_to_the_ground_once_confirmed():
    """A wheel below lift_load_fraction of f_0 for lift_delay is driven into the ground
    (eq. 37's intent) at a speed that ramps at lift_acceleration up to lift_speed; its
    unloaded diagonal partner is left alone, and a single step of chatter does nothing."""
    core = InverseVelocitySolverCore(GEOMETRY)
    core.contact_force_gain = 1e-3
    core.lift_load_fraction = 0.25
    core.lift_speed, core.lift_delay, core.lift_acceleration = 0.25, 0.02, 5.0
    core.lift_descent = 0.0     # the leg alone (the next test: the platform comes down)
    f_0, _ = core.reference_forces(nominal())
    # fl in the air; rr, across the diagonal of fr and rl, nearly unloaded too.
    forces = np.array([0.0, 2.0 * f_0[1], 2.0 * f_0[2], 0.1 * f_0[3]])

    def normal_slip(stamp, loads):
        command = core.solve(nominal(), NORMAL, np.zeros(3), np.zeros(7), loads, stamp)
        return slip_velocity(GEOMETRY, nominal(), np.zeros(6),
                             joint_rates_from_u(command.u))[:, 2]

    first = normal_slip(10 * MS, forces)
    assert abs(first[0]) <= 1e-3 * 0.5 * 2.0 * f_0[0] + 1e-9    # the twist form only
    normal_slip(20 * MS, forces)
    confirmed = normal_slip(30 * MS, forces)
    assert confirmed[0] == pytest.approx(-5.0 * 0.02, abs=1e-9)    # 20 ms since the lift
    for stamp in (40, 50, 60, 70):
        ramped = normal_slip(stamp * MS, forces)
    assert ramped[0] == pytest.approx(-0.25, abs=1e-9)
    np.testing.assert_allclose(confirmed[1:], 0.0, atol=1e-9)   # no twist form meanwhile
    # Back on the ground: the twist form again, and a new lift waits lift_delay again.
    assert abs(normal_slip(80 * MS, f_0)[0]) < 1e-9
    assert abs(normal_slip(90 * MS, forces)[0]) < 0.05


def test_a_twisted_corner_is_pushed_from_rest_a_missing_wheel_at_once():
    """A lifted wheel whose diagonal partner keeps its share is a corner of a twisted
    stance, millimetres off its ground: its leg starts from rest at the lift's
    confirmation. One whose partner is unloaded too (the centre of mass on the diagonal
    of the other three: the wheel is missing) ramps from its first unloaded step, as the
    test above. Both ramped at once, a slope_45 stance spawned with the response on
    rocked between two such corners until 1.2 s (0.2 s without the response)."""
    core = InverseVelocitySolverCore(GEOMETRY)
    core.contact_force_gain = 1e-3
    core.lift_load_fraction = 0.25
    core.lift_speed, core.lift_delay, core.lift_acceleration = 0.25, 0.02, 5.0
    core.lift_descent = 0.0
    f_0, _ = core.reference_forces(nominal())
    corner = np.array([0.0, 1.5 * f_0[1], 1.5 * f_0[2], 0.9 * f_0[3]])   # rr keeps its share

    def leg_slip(stamp, loads):
        command = core.solve(nominal(), NORMAL, np.zeros(3), np.zeros(7), loads, stamp)
        return slip_velocity(GEOMETRY, nominal(), np.zeros(6),
                             joint_rates_from_u(command.u))[:, 2]

    leg_slip(10 * MS, corner)
    leg_slip(20 * MS, corner)
    assert leg_slip(30 * MS, corner)[0] == pytest.approx(0.0, abs=1e-9)   # confirmed: rest
    assert leg_slip(40 * MS, corner)[0] == pytest.approx(-5.0 * 0.01, abs=1e-9)
    missing = corner.copy()
    missing[3] = 0.1 * f_0[3]                  # now rr is unloaded too: fl is missing
    assert leg_slip(50 * MS, missing)[0] == pytest.approx(-5.0 * 0.04, abs=1e-9)


def test_the_platform_comes_down_on_the_grounded_legs_while_a_wheel_is_lifted():
    """With lift_descent the platform comes down along the plane normal at the lifted
    wheel's ramp while the three grounded wheels stay on the ground (no normal slip
    relative to the descending platform), so the lifted wheel meets the ground at
    lift_speed + lift_descent; by lift_descent_depth at most."""
    core = InverseVelocitySolverCore(GEOMETRY)
    core.contact_force_gain = 1e-3
    core.lift_load_fraction = 0.25
    core.lift_speed, core.lift_delay, core.lift_acceleration = 0.25, 0.02, 5.0
    core.lift_descent, core.lift_descent_depth, core.lift_min_clearance = 0.2, 0.06, 0.12
    f_0, _ = core.reference_forces(nominal())
    forces = np.array([0.0, 2.0 * f_0[1], 2.0 * f_0[2], 0.1 * f_0[3]])

    def normal_slip(stamp, descent, configuration=None):
        configuration = configuration or nominal()
        command = core.solve(configuration, NORMAL, np.zeros(3), np.zeros(7), forces, stamp)
        # The platform's own velocity: descent along the (level) plane normal.
        return slip_velocity(GEOMETRY, configuration, [0.0, 0.0, -descent, 0.0, 0.0, 0.0],
                             joint_rates_from_u(command.u))[:, 2]

    normal_slip(10 * MS, 0.0)
    normal_slip(20 * MS, 0.0)
    slip = normal_slip(30 * MS, 0.1)                 # 20 ms since the lift: ramp 0.1 m/s
    assert slip[0] == pytest.approx(-0.2, abs=1e-9)  # the leg's 0.1 and the platform's
    np.testing.assert_allclose(slip[1:], 0.0, atol=1e-9)
    slip = normal_slip(80 * MS, 0.2)                 # both at their top speed
    assert slip[0] == pytest.approx(-0.45, abs=1e-9)
    np.testing.assert_allclose(slip[1:], 0.0, atol=1e-9)
    # 0.06 m down from the clearance of the lift (0.26 m, nominal): the platform stops.
    # The grounded legs retracted by L1 sin(0.35) = 0.069 m, link 2 kept vertical.
    retract = np.array([0.0, 0.35, -0.35, -0.35])
    low = Configuration.make(0.0, 0.0, GEOMETRY.alpha_nominal + retract,
                             GEOMETRY.beta_nominal - retract, None, NORMAL)
    clearance = grounded_clearance(leg_kinematics(GEOMETRY, low).contact_points,
                                   low.rotation[2], [True, False, False, False])
    assert clearance == pytest.approx(0.26 - 0.2 * math.sin(0.35), abs=1e-6)
    slip = normal_slip(90 * MS, 0.0, low)
    assert slip[0] == pytest.approx(-0.25, abs=1e-9)    # the leg alone
    np.testing.assert_allclose(slip[1:], 0.0, atol=1e-9)


def test_force_error_is_low_passed_over_the_stamps_and_restarts():
    core = InverseVelocitySolverCore(GEOMETRY)
    core.force_time_constant = 0.03
    step = np.array([8.0, -8.0, -8.0, 8.0])
    np.testing.assert_array_equal(core.filtered_force_error(10 * MS, step), step)
    np.testing.assert_allclose(core.filtered_force_error(20 * MS, np.zeros(4)),
                               step * (1.0 - 0.01 / 0.04))
    # A long gap (or no stamp, or no forces) restarts it: the first value passes through.
    np.testing.assert_array_equal(core.filtered_force_error(500 * MS, np.zeros(4)), 0.0)
    core.reset_force_filter()
    np.testing.assert_array_equal(core.filtered_force_error(510 * MS, step), step)


@contextmanager
def solver_rig(*parameters):
    """A solver node (``parameters`` on top of its defaults) and a probe publishing its
    inputs, in one fresh Context. The probe's steering does not follow the commands, so
    the re-steering hold is off unless a test turns it on."""
    ctx = Context()
    rclpy.init(context=ctx)
    node = InverseVelocitySolver(context=ctx, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('steer_before_drive', value=False),
        *parameters])
    probe_node = rclpy.create_node('probe', context=ctx)
    probe = RobotProbe(probe_node, GEOMETRY)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    executor.add_node(probe_node)
    topics = ('posture', 'posture_rate', 'contact_plane', 'joint_states', 'cmd_vel',
              *(f'contact_forces/{leg}' for leg in LEGS))
    try:
        assert spin_until(executor, lambda: all(
            probe_node.count_subscribers(t) > 0 for t in topics)
            and probe_node.count_publishers('joint_commands') > 0, 5.0)
        yield node, probe, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        probe_node.destroy_node()
        rclpy.try_shutdown(context=ctx)


@pytest.fixture
def rig():
    with solver_rig() as parts:
        yield parts


def publish_inputs(probe, stamp, pi_dot=None, order=('sensors', 'posture', 'plane', 'rate'),
                   gamma=None, forces=None, target=None):
    """The solver's inputs of one stamp in the given order; 'sensors' is every sensor
    (forces first), 'joints' and 'forces' are joint_states and the contact forces alone."""
    def posture():
        msg = JointState()
        set_stamp(msg.header.stamp, stamp)
        msg.name = list(POSTURE_NAMES)
        msg.position = [float(v) for v in POSTURE]
        probe.posture_pub.publish(msg)

    def plane():
        from geometry_msgs.msg import PoseStamped
        msg = PoseStamped()
        set_stamp(msg.header.stamp, stamp)
        q = plane_quaternion(NORMAL)
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        probe.plane_pub.publish(msg)

    def rate():
        msg = JointState()
        set_stamp(msg.header.stamp, stamp)
        msg.name = list(POSTURE_NAMES)
        msg.position = [float(v) for v in (POSTURE if target is None else target)]
        msg.velocity = [float(v) for v in (np.zeros(7) if pi_dot is None else pi_dot)]
        probe.rate_pub.publish(msg)

    def joints():
        msg = JointState()
        set_stamp(msg.header.stamp, stamp)
        msg.name = list(JOINT_NAMES)
        legs = np.column_stack((GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal,
                                np.zeros(4) if gamma is None else gamma, np.zeros(4)))
        msg.position = [float(v) for v in legs.reshape(16)]
        msg.velocity = [0.0] * 16
        probe.joint_pub.publish(msg)

    def contact_forces():
        values = probe.static_forces(0.0, 0.0, GEOMETRY.alpha_nominal, GEOMETRY.beta_nominal,
                                     np.zeros(4)) if forces is None else forces
        for pub, force in zip(probe.force_pubs, values, strict=True):
            msg = WrenchStamped()
            set_stamp(msg.header.stamp, stamp)
            msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(v)
                                                                          for v in force)
            pub.publish(msg)

    actions = {'sensors': lambda: probe.sensors(stamp, gamma=gamma, forces=forces),
               'joints': joints, 'forces': contact_forces, 'posture': posture,
               'plane': plane, 'rate': rate}
    for name in order:
        actions[name]()


def answer(probe, executor, stamp):
    assert spin_until(executor, lambda: stamp in probe.commands, 5.0), f'no command at {stamp}'
    return command_arrays(probe.commands[stamp])


MS = 1_000_000


def test_node_result_does_not_depend_on_arrival_order(rig):
    node, probe, executor = rig
    probe.cmd_vel(5 * MS, 0.1, 0.0, 0.1)
    spin_until(executor, lambda: node._cmd_vel.newest_stamp == 5 * MS, 5.0)
    publish_inputs(probe, 10 * MS, np.array([0.05, 0, 0, 0, 0, 0, 0]))
    first = answer(probe, executor, 10 * MS)
    publish_inputs(probe, 20 * MS, np.array([0.05, 0, 0, 0, 0, 0, 0]),
                   order=('rate', 'plane', 'posture', 'sensors'))
    second = answer(probe, executor, 20 * MS)
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])
    assert np.all(np.isnan(first[2][[i for i, n in enumerate(JOINT_NAMES)
                                     if not n.endswith('steer')]]))
    assert np.all(np.isnan(first[3][2::4]))


# A lock-step run: stamps t_k, a roll rate (steering and leg motion), loads off f_0 on every
# mode, and the trajectory controller's cmd_vel of t_k (answered on odom t_k).
RUN_STAMPS = [10 * MS, 20 * MS, 30 * MS, 40 * MS, 50 * MS]
RUN_PI_DOT = np.array([0.05, 0.02, 0.01, 0, 0, 0, 0])


def run_forces(k):
    base = np.asarray(contact_forces(GEOMETRY, nominal()).forces_base, float)
    return base + np.outer([3.0 + k, -1.0, -2.0 * k, 4.0 - k], [0.1, 0.0, 1.0])


def run_cmd_vel(probe, k):
    probe.cmd_vel(RUN_STAMPS[k], 0.02 * (k + 1), -0.01 * k, 0.03 * k)


def run_in_order(node, probe, executor):
    """Every input of t_k (forces included) before posture_rate, the previous step's
    cmd_vel stored before t_k starts: what an idle machine delivers."""
    out = []
    for k, stamp in enumerate(RUN_STAMPS):
        if k:
            run_cmd_vel(probe, k - 1)
            previous = RUN_STAMPS[k - 1]
            assert spin_until(executor, lambda s=previous: node._cmd_vel.newest_stamp == s,
                              5.0)
        publish_inputs(probe, stamp, RUN_PI_DOT, forces=run_forces(k))
        out.append(answer(probe, executor, stamp))
    return out


def run_shuffled(node, probe, executor):
    """The same stamped inputs as a loaded machine delivers them: t_0 republished during
    the start-up hold (in other orders), the forces after posture_rate, and the previous
    step's cmd_vel only after everything else of t_k."""
    out = []
    orders = [('rate', 'forces', 'plane', 'posture', 'joints'),
              ('joints', 'rate', 'plane', 'forces', 'posture'),
              ('posture', 'plane', 'rate', 'joints', 'forces')]
    for k, stamp in enumerate(RUN_STAMPS):
        repeats = 3 if k == 0 else 1
        for r in range(repeats):
            publish_inputs(probe, stamp, RUN_PI_DOT, forces=run_forces(k),
                           order=orders[(k + r) % len(orders)])
            spin_until(executor, lambda: False, 0.05)
        if k:
            assert stamp not in probe.commands, 'answered without the cmd_vel of t_k-1'
            run_cmd_vel(probe, k - 1)
        out.append(answer(probe, executor, stamp))
        if k == 0:   # the hold ends with t_0 answered: a last repeat of t_0 before t_1
            publish_inputs(probe, stamp, RUN_PI_DOT, forces=run_forces(k))
            spin_until(executor, lambda: False, 0.05)
    return out


def test_node_same_stamped_inputs_give_the_same_commands_whatever_the_arrival():
    """docs/design.md, Pipeline and time: the cmd_vel of t_k-1 (waited for), the forces of
    t_k (waited for) and repeats of t_0 (no state advances) make the commands a function of
    the stamped inputs alone. Before the wait, a late cmd_vel left t_k on the cmd_vel of t_k-2.
    The exact steering rule, so that the roll rate shows in the steering too."""
    exact = Parameter('steering', value='exact')
    with solver_rig(exact) as rig:
        reference = run_in_order(*rig)
        assert rig[0].core.contact_force_gain > 0.0
    with solver_rig(exact) as shuffled:
        result = run_shuffled(*shuffled)
    for k, (a, b) in enumerate(zip(reference, result, strict=True)):
        np.testing.assert_array_equal(a[0], b[0], err_msg=f'u at t_{k}')
        np.testing.assert_array_equal(a[1], b[1], err_msg=f'gamma at t_{k}')
    # The cmd_vel, the roll rate and the force correction all show in the commands.
    assert np.ptp(np.array([a[0][2::3] for a in reference]), axis=0).min() > 1e-3
    assert reference[0][1].min() < -1.0 and np.abs(reference[0][0][:2]).max() > 1e-3


def test_node_takes_a_late_repeat_of_the_t0_cmd_vel_as_t0_not_as_teleop(rig):
    """Sim time starts at 0, so the trajectory controller's answer to t_0 is stamped 0, like
    teleop's unstamped cmd_vel. The start-up hold republishes t_0 and the chain answers it
    again, possibly after the sensors of t_1: re-stamped at t_1 as teleop, that repeat took
    the place of the real cmd_vel of t_1 and t_2 ran on the one of t_0 (the same-seed runs
    differed that way, depending on the arrival)."""
    node, probe, executor = rig
    probe.sensors(0)
    assert spin_until(executor, lambda: node.cmd_vel_sync.newest_sensor == 0, 5.0)
    probe.cmd_vel(0, 0.02)
    assert spin_until(executor, lambda: node._cmd_vel.newest_stamp == 0, 5.0)
    publish_inputs(probe, 0)
    np.testing.assert_array_equal(answer(probe, executor, 0)[0], 0.0)
    probe.sensors(10 * MS)
    assert spin_until(executor, lambda: node.cmd_vel_sync.newest_sensor == 10 * MS, 5.0)
    publish_inputs(probe, 0, order=('posture', 'plane', 'rate'))
    probe.cmd_vel(0, 0.02)
    spin_until(executor, lambda: False, 0.05)
    publish_inputs(probe, 10 * MS, order=('posture', 'plane', 'rate'))
    np.testing.assert_allclose(answer(probe, executor, 10 * MS)[0][2::3], 0.02 / R)
    probe.cmd_vel(10 * MS, 0.1)
    assert spin_until(executor, lambda: node._cmd_vel.newest_stamp == 10 * MS, 5.0)
    publish_inputs(probe, 20 * MS)
    np.testing.assert_allclose(answer(probe, executor, 20 * MS)[0][2::3], 0.1 / R)


def test_node_stops_waiting_for_a_cmd_vel_source_out_of_step():
    with solver_rig(Parameter('cmd_vel_wait', value=0.2)) as (node, probe, executor):
        probe.cmd_vel(5 * MS, 0.1)
        assert spin_until(executor, lambda: node._cmd_vel.newest_stamp == 5 * MS, 5.0)
        publish_inputs(probe, 10 * MS)
        answer(probe, executor, 10 * MS)
        # No cmd_vel stamped 10 ms: the wait is bounded, then the newest one is used ...
        start = time.monotonic()
        publish_inputs(probe, 20 * MS)
        np.testing.assert_allclose(answer(probe, executor, 20 * MS)[0][2::3], 0.1 / R)
        assert time.monotonic() - start >= 0.2
        assert node.diagnostics.values['cmd_vel_wait_timeouts'] == 1
        # ... and the source, out of step, is not waited for again.
        publish_inputs(probe, 30 * MS)
        answer(probe, executor, 30 * MS)
        assert node.diagnostics.values['cmd_vel_wait_timeouts'] == 1
        # Two steps in a row with the previous step's cmd_vel: in step again, waited for.
        for stamp in (40 * MS, 50 * MS):
            probe.cmd_vel(stamp - 10 * MS, 0.05)
            assert spin_until(executor,
                              lambda s=stamp: node._cmd_vel.newest_stamp == s - 10 * MS, 5.0)
            publish_inputs(probe, stamp)
            answer(probe, executor, stamp)
        publish_inputs(probe, 60 * MS)
        spin_until(executor, lambda: False, 0.1)
        assert 60 * MS not in probe.commands
        probe.cmd_vel(50 * MS, 0.2)
        np.testing.assert_allclose(answer(probe, executor, 60 * MS)[0][2::3], 0.2 / R)
        assert node.diagnostics.values['cmd_vel_wait_timeouts'] == 1


def test_node_holds_the_legs_when_the_posture_controller_holds(rig):
    """Posture control off (pi_d = pi, pi_dot = 0): pure rolling, no eq. 37 leg motion
    even with the diagonals loaded unevenly; aiming anywhere else, the correction acts."""
    node, probe, executor = rig
    forces = run_forces(0)
    publish_inputs(probe, 10 * MS, forces=forces)
    np.testing.assert_array_equal(answer(probe, executor, 10 * MS)[0], 0.0)
    target = POSTURE + np.array([0, 0, 1e-9, 0, 0, 0, 0])
    publish_inputs(probe, 20 * MS, forces=forces, target=target)
    u = answer(probe, executor, 20 * MS)[0].reshape(4, 3)
    assert np.abs(u[:, :2]).max() > 1e-4
    f_0, twist = node.core.reference_forces(nominal())
    assert abs(twist @ (forces @ NORMAL - f_0)) > 1.0


def test_node_uses_the_cmd_vel_of_the_previous_step_and_times_it_out(rig):
    node, probe, executor = rig
    # A cmd_vel stamped t_k is not used at t_k (one step of delay), only later.
    probe.cmd_vel(10 * MS, 0.1)
    spin_until(executor, lambda: node._cmd_vel.newest_stamp == 10 * MS, 5.0)
    publish_inputs(probe, 10 * MS)
    assert np.all(answer(probe, executor, 10 * MS)[0] == 0.0)
    publish_inputs(probe, 20 * MS)
    np.testing.assert_allclose(answer(probe, executor, 20 * MS)[0][2::3], 0.1 / R, rtol=1e-9)
    # Older than cmd_vel_timeout (0.5 s of stamp time): the horizontal motion stops.
    publish_inputs(probe, 510 * MS)
    np.testing.assert_allclose(answer(probe, executor, 510 * MS)[0][2::3], 0.1 / R)
    publish_inputs(probe, 511 * MS)
    assert np.all(answer(probe, executor, 511 * MS)[0] == 0.0)
    # A teleop cmd_vel without a stamp counts as received at the newest sensor stamp.
    probe.cmd_vel(0, 0.2)
    spin_until(executor, lambda: node._cmd_vel.newest_stamp == 511 * MS, 5.0)
    publish_inputs(probe, 521 * MS)
    np.testing.assert_allclose(answer(probe, executor, 521 * MS)[0][2::3], 0.2 / R)


def test_node_rejects_bad_input_and_never_publishes_nan(rig):
    node, probe, executor = rig
    probe.cmd_vel(5 * MS, float('nan'))
    assert spin_until(executor, lambda: 'bad_cmd_vel' in node.diagnostics.rejected, 5.0)
    bad = JointState()
    set_stamp(bad.header.stamp, 10 * MS)
    bad.name = list(POSTURE_NAMES[:6])
    bad.velocity = [0.0] * 6
    probe.rate_pub.publish(bad)
    assert spin_until(executor, lambda: 'bad_posture_rate' in node.diagnostics.rejected, 5.0)
    publish_inputs(probe, 10 * MS, np.array([math.inf, 0, 0, 0, 0, 0, 0]))
    spin_until(executor, lambda: node.diagnostics.rejected.get('bad_posture_rate', 0) > 1, 5.0)
    assert 10 * MS not in probe.commands
    publish_inputs(probe, 20 * MS)
    u, gamma, _, _ = answer(probe, executor, 20 * MS)
    assert np.all(np.isfinite(u)) and np.all(np.isfinite(gamma))
    status = node.diagnostics.status()
    assert status.level == b'\x01' and 'rejected' in status.message


def test_node_stops_when_posture_rate_is_stale_and_on_shutdown(rig):
    node, probe, executor = rig
    probe.cmd_vel(5 * MS, 0.1)
    spin_until(executor, lambda: node._cmd_vel.newest_stamp == 5 * MS, 5.0)
    publish_inputs(probe, 10 * MS)
    assert np.any(answer(probe, executor, 10 * MS)[0] != 0.0)
    # Sensors go on, posture_rate does not: stop once older than its time-out (0.1 s).
    probe.sensors(110 * MS)
    spin_until(executor, lambda: False, 0.2)
    assert 110 * MS not in probe.commands
    probe.sensors(111 * MS)
    u, gamma, _, _ = answer(probe, executor, 111 * MS)
    assert np.all(u == 0.0)
    np.testing.assert_array_equal(gamma, probe.commands[10 * MS].position[2::4])
    received = []
    probe.on_command = received.append
    node.on_shutdown()
    assert spin_until(executor, lambda: received, 5.0)
    assert np.all(command_arrays(received[0])[0] == 0.0)


def test_node_refuses_invalid_parameters(rig):
    node = rig[0]
    for name, value in (('cmd_vel_timeout', -1.0), ('contact_force_gain', 1.0),
                        ('damping', float('nan'))):
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful, name
    assert node.get_parameter('cmd_vel_timeout').value == 0.5
    assert node.set_parameters([Parameter('contact_force_gain', value=0.0)])[0].successful
    assert node.core.contact_force_gain == 0.0


def test_node_answers_a_repeat_on_every_output(rig):
    """Issue 11 item 10: an answered lock-step repeat got joint_commands only, not the two
    ros2_control topics."""
    from std_msgs.msg import Float64MultiArray
    node, probe, executor = rig
    outputs = {'leg_velocity_controller/commands': [], 'steering_position_controller/commands':
               [], 'joint_commands': []}
    for topic, got in outputs.items():
        kind = JointState if topic == 'joint_commands' else Float64MultiArray
        probe.node.create_subscription(kind, topic, got.append, 10)
    assert spin_until(executor, lambda: all(probe.node.count_publishers(t)
                                            for t in outputs), 5.0)
    probe.cmd_vel(5 * MS, 0.1)
    spin_until(executor, lambda: node._cmd_vel.newest_stamp == 5 * MS, 5.0)
    publish_inputs(probe, 10 * MS)
    answer(probe, executor, 10 * MS)
    assert spin_until(executor, lambda: all(len(got) == 1 for got in outputs.values()), 5.0)
    publish_inputs(probe, 10 * MS, order=('rate',))    # the bridge republishing t_0
    assert spin_until(executor, lambda: all(len(got) == 2 for got in outputs.values()), 5.0)
    for got in outputs.values():
        first, again = got
        if isinstance(first, JointState):
            assert first.header.stamp == again.header.stamp
            first, again = first.velocity, again.velocity
        else:
            first, again = first.data, again.data
        np.testing.assert_array_equal(np.asarray(first), np.asarray(again))


def test_node_commands_stay_within_the_limits_whatever_comes_in(rig):
    """Issue 11 item 4: a held or failed solve copied the measured steering, out of its
    limits, into the command. Every output is finite and within hylos.yaml's limits, and
    each correction is counted in diagnostics since start and in the last period."""
    from std_msgs.msg import Float64MultiArray
    node, probe, executor = rig
    steering = []
    probe.node.create_subscription(Float64MultiArray, 'steering_position_controller/commands',
                                   steering.append, 10)
    assert spin_until(executor, lambda: probe.node.count_publishers(
        'steering_position_controller/commands') > 0, 5.0)
    g = GEOMETRY
    measured = np.array([2.2, -2.2, 0.3, g.steer_max])     # within the plausibility margin
    probe.sensors(10 * MS, gamma=measured)
    probe.sensors(200 * MS, gamma=measured)                 # no posture_rate: stop, held
    _, gamma, _, _ = answer(probe, executor, 200 * MS)
    np.testing.assert_array_equal(gamma, [g.steer_max, g.steer_min, 0.3, g.steer_max])
    assert spin_until(executor, lambda: steering, 5.0)
    assert list(steering[-1].data) == list(gamma)
    total, last_period, _ = node.diagnostics.events['steering_clipped']
    assert total == last_period == 1
    # Whatever reaches the publisher (a broken model), the command is finite and bounded.
    u, clipped = node._within_limits(np.array([1e30, -1e30, np.nan] * 4),
                                     np.array([np.nan, 1e30, -1e30, 0.1]))
    assert np.all(np.isfinite(u)) and np.all(np.isfinite(clipped))
    assert np.all(np.abs(u) <= np.tile([g.leg_rate, g.leg_rate, g.wheel_rate], 4))
    assert np.all((clipped >= g.steer_min) & (clipped <= g.steer_max))
    assert node.diagnostics.events['command_not_finite'][0] == 2
    node.diagnostics.publish()     # a report: the period's counts restart, totals stay
    status = node.diagnostics.status()
    values = {kv.key: kv.value for kv in status.values}
    assert values['steering_clipped.total'] == '2' and values['steering_clipped.last_period'] \
        == '0'
