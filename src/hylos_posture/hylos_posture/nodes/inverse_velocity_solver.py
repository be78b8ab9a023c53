"""Inverse-velocity solver: xi_dot -> joint rates u and steering angles gamma (eq. 25-33),
with the contact-force correction of eq. 37 on the twist mode, s_n = K_f d d^T (f_n - f_0)
(model.control.contact_force_correction says why not the paper's per-wheel form).

On each ``posture_rate`` stamped t_k, joined with the ``posture``, ``joint_states``,
``contact_plane`` (and, when K_f > 0, the four ``contact_forces/*``, projected on the plane
normal) of the same stamp, it
builds xi_dot from pi_dot and the ``cmd_vel`` of the previous step (stamped t_k-1, the
stamp answered before; one step of delay), solves the model with the measured steering
fed back, and publishes ``joint_commands`` stamped t_k. When the posture controller holds
(pi_d = pi and pi_dot = 0 exactly: ``off`` mode, pure rolling), the legs hold too: no
force correction.

The cmd_vel of t_k-1 comes from the trajectory controller, which runs on the odometry of
t_k-1 off the critical path, so it may reach us after the sensors of t_k: taking "the
newest one there" made the run depend on the machine's load (docs/design.md, Pipeline and
time). While the cmd_vel source is in step (it has answered the stamps we solve), t_k waits for it,
at most ``cmd_vel_wait`` of wall time (the lock-step clock stands still meanwhile); a
time-out marks the source out of step (teleop, a dead controller: the newest cmd_vel
before t_k is used from then on, without waiting) until it answers two steps in a row.

A cmd_vel stamped unlike every recent joint_states (zero, or the sender's clock) is
teleop's (:class:`CmdVelSync`): it counts as received at the newest sensor stamp, the newest
wins, and no step waits for it; plain Twist on ``cmd_vel_unstamped`` (parameter) is the same.

Safety (docs/design.md): stale cmd_vel stops the horizontal motion; stale
posture_rate or sensors stop everything (zero rates, steering held).
"""

import math
import sys
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, WrenchStamped
from hylos_common.diagnostics import WARN, Diagnostics
from hylos_common.messages import (
    QOS,
    JointIndex,
    JointStateWriter,
    all_finite,
    set_stamp,
    stamp_ns,
)
from hylos_common.node import SuiteNode, run_nodes
from hylos_common.parameter_spec import load_spec
from hylos_common.parameters import ParameterTable, declare_geometry
from hylos_common.stamp_join import StampedBuffer, StampJoin
from hylos_description.geometry import JOINT_NAMES, LEGS, POSTURE_NAMES, Geometry
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from hylos_posture.model.control import (
    PARTNERS,
    contact_force_correction,
    grounded_clearance,
    lift_descent_speed,
    lifted_wheel_correction,
    lifted_wheels,
    reference_normal_forces,
    stance_twist_mode,
    traction_correction,
    wheel_heights,
)
from hylos_posture.model.inverse_velocity import solve_inverse_velocity
from hylos_posture.model.kinematics import (
    Configuration,
    contact_force_components,
    leg_kinematics,
)
from hylos_posture.model.locomotion import (
    ALIGNED_STEERING_ERROR,
    rolling_wheel_rates,
    steering_alignment,
    steering_error,
)
from hylos_posture.model.plausibility import InputBounds
from hylos_posture.model.state_velocity import state_velocity
from hylos_posture.nodes.common import (
    SilentInputs,
    StampWindow,
    read_posture,
    store_contact_force,
    store_contact_plane,
)

NAN = float('nan')
# rad (and unit-normal components): f_0 and the twist mode d change by well under 1 %
# within this.
F0_REUSE_TOLERANCE = 2e-3
# Share of traction_gain on the sideways friction (a toe angle): at the full gain the
# rear axle's sideways forces swung +-10 N on slope_90 and a wheel touched 0 N.
LATERAL_SHARE = 0.2
# rad, the largest toe angle the sideways share may steer (anti-windup): on slope_0 the
# sideways forces are internal (the stance squeezes the ground), no toe relieves them, and
# the integral wound up to 0.38 rad of toe, lost 12 % of the advance and swung the loads.
MAX_TOE = 0.05
# pi_dot along z_g alone (eq. 36's posture coordinates: roll, pitch, z_g, e_i).
Z_G = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0])
MAX_FORCE_FILTER_GAP = 100_000_000  # ns; a longer stamp gap restarts the force filter
SHUTDOWN_ACK_TIMEOUT = 0.5  # s of wall time for the readers to acknowledge the last stop
# Solves in a row that found the cmd_vel of their previous step before a source that timed
# out counts as in step again (a 10 Hz teleop stamped with sim time never does).
CMD_VEL_RESYNC = 2
# joint_states stamps remembered to tell a cmd_vel that answers a step from teleop's.
SENSOR_STAMPS = 16
# Columns of joint_commands (JOINT_NAMES order) that carry a velocity / a position.
_VELOCITY_COLUMNS = np.array([i for i, n in enumerate(JOINT_NAMES) if not n.endswith('steer')])
_STEER_COLUMNS = np.array([i for i, n in enumerate(JOINT_NAMES) if n.endswith('steer')])


@dataclass(frozen=True)
class JointCommand:
    """u (12,) = (alpha_dot, beta_dot, omega) per leg, gamma (4,), and how it was made."""

    u: np.ndarray
    gamma: np.ndarray
    success: bool
    reason: str
    scale: float = 1.0
    residual: float = 0.0
    condition_number: float = 1.0
    # While re-steering: the factor on the horizontal command (wait), the smallest share
    # of its commanded rate a wheel rolls at (roll; negative: it rolls the other way on
    # its way to a reversed root).
    alignment: float = 1.0


class InverseVelocitySolverCore:
    """From (configuration, plane normal, cmd_vel, pi_dot, normal forces) to a command.

    Approximations made explicit (sec. 4.4): the horizontal command (vx, vy, yaw rate) is
    lifted onto the average contact plane and z_g_dot is taken along the plane normal
    (model.state_velocity), instead of the paper's v_z = -z_dot with z_s_dot = 0; the
    roll and pitch rates are used as given (no small-angle omega ~ phi_dot).
    """

    def __init__(self, geometry: Geometry):
        self.geometry = geometry
        self.damping = 0.01
        self.hold_speed = 1e-4
        self.exact = True
        self.contact_force_gain = 0.0
        self.contact_force_form = 'twist'
        self.max_normal_speed = 0.02
        self.lift_load_fraction = 0.0
        self.lift_speed = 0.3
        self.lift_delay = 0.02
        self.lift_acceleration = 2.0
        self.lift_descent = 0.3
        self.lift_descent_depth = 0.06
        self.lift_min_clearance = 0.12
        self._descent_from = None   # m: the clearance when a wheel was found lifted
        self.force_time_constant = 0.0
        self.align_steering = True   # re-steer before the wheels drive (model.locomotion)
        self.resteering = 'roll'     # meanwhile the wheels roll along their headings | wait
        self.traction_gain = 0.0
        self.steering = 'locomotion'
        self.steering_scrub = 0.0
        self._f0_cache = None
        self._steer_stamp = None    # stamp ns of the previous solve (steering rate limit)
        self._force_error = None    # (stamp ns, low-passed f_n - f_0)
        self._lifted_since = np.full(4, -1, dtype=np.int64)   # stamp ns, -1: on the ground
        self._gamma_command = None  # the last solved steering: the branch reference
        self._traction_slip = None  # (stamp ns, s_t along each wheel's travel)
        self._travel = np.ones(4)   # sign of each wheel's last commanded rate: +-t_i

    def configure(self, values: dict) -> None:
        """The solve's settings from the node's parameter values (its spec's names): one
        place, so the in-process transport (hylos_bringup.inprocess) solves as the node."""
        self.damping = float(values['damping'])
        self.hold_speed = float(values['hold_speed'])
        self.exact = bool(values['exact_model'])
        self.align_steering = bool(values['steer_before_drive'])
        self.resteering = str(values['resteering'])
        self.contact_force_gain = float(values['contact_force_gain'])
        self.contact_force_form = str(values['contact_force_form'])
        self.force_time_constant = float(values['contact_force_time_constant'])
        self.traction_gain = float(values['traction_gain'])
        self.steering = str(values['steering'])
        self.steering_scrub = float(values['steering_scrub'])
        self.max_normal_speed = float(values['max_normal_speed'])
        self.lift_load_fraction = float(values['lift_load_fraction'])
        self.lift_speed = float(values['lift_speed'])
        self.lift_delay = float(values['lift_delay'])
        self.lift_acceleration = float(values['lift_acceleration'])
        self.lift_descent = float(values['lift_descent'])
        self.lift_descent_depth = float(values['lift_descent_depth'])
        self.lift_min_clearance = float(values['lift_min_clearance'])

    def filtered_force_error(self, stamp: int | None, error: np.ndarray) -> np.ndarray:
        """f_n - f_0 low-passed with ``force_time_constant`` over the stamps (one update
        per solved stamp). The contact answers a leg velocity at once (contact damping,
        docs/nodes.md): unfiltered, the loop K_f c must stay below 1, which is too slow
        for a terrain that twists the stance; the low-pass takes the gain away at the
        two-step period and lets K_f be several times higher."""
        previous = self._force_error
        if (stamp is None or previous is None or self.force_time_constant <= 0.0
                or not 0 < stamp - previous[0] <= MAX_FORCE_FILTER_GAP):
            filtered = error
        else:
            dt = (stamp - previous[0]) * 1e-9
            filtered = previous[1] + dt / (self.force_time_constant + dt) * (error - previous[1])
        self._force_error = None if stamp is None else (stamp, filtered)
        return filtered

    def integrated_traction_slip(self, stamp: int | None, error: np.ndarray,
                                 bound: np.ndarray) -> np.ndarray:
        """s_t = K_t times the integral over stamp time of the traction error (N), each
        element clipped to +-``bound`` (m/s; the state too, against wind-up). Integral,
        not proportional: the friction of a rolling wheel answers a slip speed at once (a
        damper, like the normal contact, docs/nodes.md), so a proportional s_t only
        divides a steady share error by 1 + K c; the integrator removes it at the rate
        K_t c. Restarts (zero) with the force filter."""
        previous = self._traction_slip
        if stamp is None or previous is None or not 0 < stamp - previous[0] <= \
                MAX_FORCE_FILTER_GAP or previous[1].shape != error.shape:
            slip = np.zeros(error.shape)
        else:
            slip = np.clip(previous[1] + self.traction_gain * (stamp - previous[0]) * 1e-9
                           * error, -bound, bound)
        self._traction_slip = None if stamp is None else (stamp, slip)
        return slip

    def reset_force_filter(self) -> None:
        self._force_error = None
        self._lifted_since = np.full(4, -1, dtype=np.int64)
        self._descent_from = None
        self._traction_slip = None

    def confirmed_lifts(self, stamp: int | None, lifted: np.ndarray
                        ) -> tuple[np.ndarray, float]:
        """The wheels lifted (on the unfiltered load) at every stamp for ``lift_delay``, and
        the time (s) since the first of those stamps. A lone step of contact chatter must
        not send a leg down, and a leg that starts at once at lift_speed kicks a wheel
        still rolling over an edge into it (the kick tips the platform about the diagonal
        of the others), so the speed ramps up at lift_acceleration. None: no delay, full
        speed."""
        if stamp is None or self.lift_delay <= 0.0:
            return lifted, float('inf')
        since = self._lifted_since
        since[~lifted] = -1
        since[lifted & (since < 0)] = stamp
        elapsed = (stamp - since) * 1e-9
        confirmed = lifted & (elapsed >= self.lift_delay - 1e-9)
        return confirmed, float(np.max(elapsed[confirmed], initial=0.0))

    def reference_forces(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        """(f_0, d): f_0 of eq. 37 (model.reference_normal_forces) and the twist mode
        (model.stance_twist_mode), reused while the configuration stays within
        F0_REUSE_TOLERANCE of the one they were computed for: the force balance costs
        about as much as the whole inverse-velocity solve and moves slowly."""
        # A list of floats: this check runs every cycle, the computation rarely.
        key = [configuration.roll, configuration.pitch, *configuration.alpha.tolist(),
               *configuration.beta.tolist(), *configuration.normals[0].tolist()]
        cache = self._f0_cache
        if cache is None or max(abs(a - b) for a, b in zip(key, cache[0], strict=True)
                                ) > F0_REUSE_TOLERANCE:
            kinematics = leg_kinematics(self.geometry, configuration)   # shared by both
            cache = (key, np.asarray(reference_normal_forces(
                self.geometry, configuration, kinematics=kinematics), dtype=float),
                     stance_twist_mode(self.geometry, configuration, kinematics))
            self._f0_cache = cache
        return cache[1], cache[2]

    def solve(self, configuration: Configuration, plane_normal: np.ndarray,
              cmd_vel: np.ndarray, pi_dot: np.ndarray,
              normal_forces: np.ndarray | None = None, stamp: int | None = None,
              contact_forces: np.ndarray | None = None) -> JointCommand:
        """The command for xi_dot; ``normal_forces`` None (or K_f = 0): no eq. 37 term (and
        the force filter restarts). ``stamp`` (ns) times the force filter and the steering
        rate limit; None: neither. ``contact_forces`` (4, 3), the measured forces in
        base_link, give the traction share (model.control.traction_correction) when
        ``traction_gain`` > 0. The locomotion rule holds and follows the last solved
        steering (the branch reference; at first the measured one)."""
        xi_dot = state_velocity(configuration, plane_normal, cmd_vel[:2], float(cmd_vel[2]),
                                pi_dot)
        s_n = s_t = s_l = None
        if self.contact_force_gain > 0.0 and normal_forces is not None:
            f_n = np.asarray(normal_forces, float)
            f_0, twist = self.reference_forces(configuration)
            traction = self.traction_gain > 0.0 and contact_forces is not None
            error = f_n - f_0
            if traction:
                # f_t, f_l along each wheel's t_i (omega drives it) and l_i (the steering
                # leans the heading towards it), DESIGN.md sec. 3.
                along, lateral = contact_force_components(configuration, contact_forces)
                # The traction along each wheel's direction of travel: a wheel on a
                # reversed root (spot turn, crab at -pi/2) pushes along -t_i, and shared
                # in its own t_i the reversed wheels' pushes cancel the others' in
                # sum(f_t), so that every wheel of a spot turn counted as pushing more than
                # its share and all rolled slower (5 % of the yaw rate, winding up).
                error = np.concatenate((error,
                                        traction_correction(self._travel * along, f_n, 1.0),
                                        traction_correction(lateral, f_n, 1.0)))
            error = self.filtered_force_error(stamp, error)
            s_n = np.clip(contact_force_correction(
                error[:4], np.zeros(4), self.contact_force_gain,
                twist=twist if self.contact_force_form == 'twist' else None),
                -self.max_normal_speed, self.max_normal_speed)
            below = f_n < self.lift_load_fraction * f_0
            if self.lift_load_fraction > 0.0 and below.any():
                kinematics = leg_kinematics(self.geometry, configuration)
                heights = wheel_heights(configuration, kinematics)
                lifted, airborne = self.confirmed_lifts(stamp, lifted_wheels(
                    f_n, f_0, self.lift_load_fraction, previous=self._lifted_since >= 0,
                    heights=heights))
                if lifted.any():
                    # A lifted wheel whose diagonal partner keeps its share is a corner
                    # of a twisted stance, millimetres off its ground, not a wheel past
                    # the diagonal of the other three: its leg starts from rest when the
                    # lift is confirmed (docs/nodes.md, "Lifted wheels").
                    corners = lifted & ~below[PARTNERS]
                    start = self.lift_delay if np.all(corners[lifted]) else 0.0
                    ramp = self.lift_acceleration * max(0.0, airborne - start)
                    clearance = grounded_clearance(kinematics.contact_points,
                                                   configuration.rotation[2], lifted)
                    if self._descent_from is None:
                        self._descent_from = clearance
                    descent = lift_descent_speed(
                        clearance, min(self.lift_descent, ramp),
                        max(self.lift_min_clearance,
                            self._descent_from - self.lift_descent_depth),
                        self.lift_acceleration)
                    # On three wheels the loads are statically determinate: the twist
                    # error is the missing wheel itself, and the twist form would push its
                    # unloaded diagonal partner down, tipping the platform onto it.
                    s_n = lifted_wheel_correction(lifted, min(self.lift_speed, ramp) + descent)
                    if descent > 0.0:
                        xi_dot = state_velocity(configuration, plane_normal, cmd_vel[:2],
                                                float(cmd_vel[2]),
                                                np.asarray(pi_dot, float) - descent * Z_G)
            elif self.lift_load_fraction > 0.0:
                # Every wheel loaded again: the next lift comes down from where it starts.
                self._lifted_since[:] = -1
                self._descent_from = None
            if traction:
                # The sideways share moves only a rolling wheel (a toe angle): frozen
                # while the steering holds.
                speed = float(np.hypot(cmd_vel[0], cmd_vel[1]))
                rolling = speed >= self.hold_speed
                toe = min(self.max_normal_speed, math.tan(MAX_TOE) * speed)
                slips = self.integrated_traction_slip(
                    stamp, np.concatenate((error[4:8], LATERAL_SHARE * error[8:] if rolling
                                           else np.zeros(4))),
                    np.repeat([self.max_normal_speed, toe], 4))
                s_t, s_l = self._travel * slips[:4], -slips[4:]
        else:
            self.reset_force_filter()
        common = {'damping': self.damping, 'exact': self.exact, 'hold_speed': self.hold_speed}
        if s_n is not None:
            common['normal_slip'] = s_n
        if s_t is not None:
            common['tangential_slip'] = s_t
        # The wheels steer for the horizontal command alone (DESIGN.md sec. 3): steered
        # for the whole xi_dot, a posture correction at a low wheel speed (the roll rate
        # at the start of a slope run) turned them by up to 1.7 rad at the rate limit.
        kwargs = {**common, 'branch_reference': self._gamma_command}
        if self.steering == 'locomotion':
            kwargs['steering_xi_dot'] = state_velocity(configuration, plane_normal,
                                                       cmd_vel[:2], float(cmd_vel[2]),
                                                       np.zeros(7))
            last, self._steer_stamp = self._steer_stamp, stamp
            if self.steering_scrub > 0.0 and stamp is not None and last is not None and \
                    0 < stamp - last <= MAX_FORCE_FILTER_GAP:
                kwargs['steer_scrub'] = self.steering_scrub * (stamp - last) * 1e-9
            if s_l is not None:
                kwargs['lateral_slip'] = s_l
        solution = solve_inverse_velocity(self.geometry, configuration, xi_dot, **kwargs)
        gamma = np.asarray(solution.gamma, float)
        if solution.success:
            self._gamma_command = gamma
            # Held at a standstill, where the legs' motion alone turns the wheels.
            rolling = np.abs(solution.u[2::3]) * self.geometry.wheel_radius >= \
                self.hold_speed
            if np.any(cmd_vel != 0.0):
                self._travel = np.where(rolling, np.sign(solution.u[2::3]), self._travel)
        alignment = 1.0
        if self.align_steering and solution.success and \
                steering_error(gamma, configuration.gamma) > ALIGNED_STEERING_ERROR:
            # Re-steering to a new mode: steer to the full command's angles while the
            # wheels roll along their current headings or wait (model.locomotion).
            if self.resteering == 'roll':
                target = solution.u[2::3]
                solution = solve_inverse_velocity(self.geometry, configuration, xi_dot,
                                                  steer=False, **common)
                u = np.array(solution.u, float)
                u[2::3] = rolling_wheel_rates(u[2::3], target)
                moving = np.abs(target) > 0.0
                alignment = float(np.min(u[2::3][moving] / target[moving], initial=1.0))
                return JointCommand(u, gamma, bool(solution.success), str(solution.reason),
                                    float(solution.scale), float(solution.residual),
                                    float(solution.condition_number), alignment)
            alignment = steering_alignment(gamma, configuration.gamma)
            xi_dot = state_velocity(configuration, plane_normal, alignment * cmd_vel[:2],
                                    alignment * float(cmd_vel[2]), pi_dot)
            solution = solve_inverse_velocity(self.geometry, configuration, xi_dot, **kwargs)
        return JointCommand(np.asarray(solution.u, float), gamma,
                            bool(solution.success), str(solution.reason),
                            float(solution.scale), float(solution.residual),
                            float(solution.condition_number), alignment)


@dataclass(frozen=True)
class CmdVelChoice:
    """What the solve of one stamp does about cmd_vel (:meth:`CmdVelSync.select`)."""

    cmd_vel: np.ndarray | None   # (vx, vy, yaw rate) to use; None: wait for ``wait_for``
    wait_for: int | None = None  # stamp (ns) of the cmd_vel awaited
    start_wait: bool = False     # the wait begins now: start its wall-clock bound
    stale: bool = False          # missing or older than the time-out: zero is used


class CmdVelSync:
    """Which cmd_vel the solve of t_k uses (module docstring): the one of the previous step
    while its source is in step, waited for; else the newest before t_k; zero when missing
    or stale. The wait is bounded in wall time by the adapter, which calls
    :meth:`wait_expired` when the bound passes (sim time stands still meanwhile).

    Teleop rules (docs/teleop.md). A cmd_vel stamped like a recent joint_states (a source
    in step answers the sensors of t_k with a cmd_vel stamped t_k) is an answer, filed
    under its stamp. Any other stamp (zero, an old one, or the sender's own clock: a wall
    clock far ahead of sim time) is teleop's: filed at the newest sensor
    stamp, where the newest command replaces the one before, so the choice never depends
    on how many arrived within a step, and its stamp is never adopted as the newest.
    Teleop never answers a step, so once it is heard past the start-up the source counts
    as out of step: no step waits for it (a 1 kHz burst never stalls a lock-step step);
    only answers of two steps in a row bring the wait back.
    """

    def __init__(self):
        self.buffer = StampedBuffer()
        self.timeout = 500_000_000  # ns of stamp age beyond which cmd_vel counts as zero
        self.wait = True            # wait at all (cmd_vel_wait > 0)
        self.in_step = True         # the source answers the stamps we solve
        self.waiting = False
        self.wait_timeouts = 0
        self.stale_steps = 0        # steps solved with cmd_vel missing or stale (zero)
        self.teleop_received = 0    # cmd_vel taken as teleop's (not an answer to a step)
        self.first_sensor = None    # stamps (ns) of the first and newest joint_states
        self.newest_sensor = None
        self._sensors = deque(maxlen=SENSOR_STAMPS)   # recent joint_states stamps
        self._answers = deque(maxlen=SENSOR_STAMPS)   # stamps answered by a cmd_vel
        self._teleop_stamp = None   # where the newest teleop command is filed
        self._hits = 0
        self._zero_sensors = 0      # joint_states stamped 0 (t_0 and its repeats) received
        self._zero_answers = 0      # zero-stamped cmd_vel taken as their answers

    def restart(self) -> None:
        """Start again as at start-up (the clock went back), keeping the settings and the
        count of wait time-outs."""
        self.buffer.clear()
        self.in_step = True
        self.waiting = False
        self.first_sensor = self.newest_sensor = None
        self._sensors.clear()
        self._answers.clear()
        self._teleop_stamp = None
        self._hits = self._zero_sensors = self._zero_answers = 0

    def sensor(self, stamp: int) -> None:
        """Note a joint_states stamp (a teleop cmd_vel counts as received then)."""
        if self.first_sensor is None:
            self.first_sensor = stamp
        if self.newest_sensor != stamp:
            self._sensors.append(stamp)
        self.newest_sensor = stamp
        self._zero_sensors += stamp == 0

    def is_answer(self, stamp: int) -> bool:
        """Whether a cmd_vel stamped ``stamp`` answers a step: stamped like a recent
        joint_states or a little ahead of the newest (a step whose sensors are still on
        their way; at most ``timeout``), or any stamp before the first joint_states
        (nothing to tell teleop by yet). On sim time from 0 a zero stamp answers t_0 while
        the source is in step, up to the solve of t_2 (which waits for the answer of t_1,
        sent after every answer of t_0), and at most once for each t_0 joint_states
        received (the start-up hold republishes t_0, and each is answered; such repeats,
        late under load, are ignored); any other zero stamp is teleop's."""
        if self.first_sensor is None:
            return stamp != 0
        if stamp == 0:
            return (self.in_step and self.first_sensor == 0 and len(self._sensors) <= 3
                    and self._zero_answers < self._zero_sensors)
        return stamp in self._sensors or 0 < stamp - self.newest_sensor <= self.timeout

    def receive(self, stamp: int, value: np.ndarray) -> int | None:
        """Store a cmd_vel; the stamp it is filed under, None when out of order."""
        if self.is_answer(stamp):
            self._zero_answers += stamp == 0
            if stamp == self._teleop_stamp:
                self._drop_teleop()   # an answer wins over teleop filed at its stamp
            if not self.buffer.add(stamp, value):
                return None
            self._answers.append(stamp)
            return stamp
        self.teleop_received += 1
        if len(self._sensors) >= 3:
            # Past the start-up (where a repeat of the t_0 answer still looks like this):
            # teleop answers no step, so no step waits for it.
            self.in_step = False
            self.waiting = False
            self._hits = 0
        stamp = max(self.newest_sensor or 0, self.buffer.newest_stamp or 0)
        if self.buffer.newest_stamp == stamp and stamp not in self._answers:
            self._drop_teleop()   # the newest command wins
        elif self.buffer.newest_stamp == stamp:
            return stamp          # an answer of this step is there: it wins
        self.buffer.add(stamp, value)
        self._teleop_stamp = stamp
        return stamp

    def _drop_teleop(self) -> None:
        self.buffer.discard(self._teleop_stamp)
        self._teleop_stamp = None

    def select(self, stamp: int, previous: int | None, has_source: Callable[[], bool]
               ) -> CmdVelChoice:
        """The choice for the solve of ``stamp``; ``previous``: the stamp solved before,
        ``has_source()``: whether anybody publishes cmd_vel (asked only before a wait)."""
        entry = self.buffer.newest_before(stamp)
        if previous is not None and previous < stamp:
            if entry is not None and entry[0] == previous and previous in self._answers:
                self._hits += 1
                if self._hits >= CMD_VEL_RESYNC:
                    self.in_step = True
            else:
                self._hits = 0
                if ((entry is None or entry[0] < previous) and self.in_step and self.wait
                        and has_source()):
                    start = not self.waiting
                    self.waiting = True
                    return CmdVelChoice(None, previous, start)
        self.waiting = False
        if entry is None or stamp - entry[0] > self.timeout:
            self.stale_steps += 1
            return CmdVelChoice(np.zeros(3), stale=True)
        return CmdVelChoice(entry[1])

    def wait_expired(self) -> bool:
        """The wall-clock bound of the wait passed: the source is out of step (the newest
        cmd_vel is used without waiting until it answers CMD_VEL_RESYNC steps in a row).
        False when no wait was on."""
        if not self.waiting:
            return False
        self.waiting = False
        self.in_step = False
        self.wait_timeouts += 1
        return True


class InverseVelocitySolver(SuiteNode):
    """ROS adapter of :class:`InverseVelocitySolverCore` with the stamp joins and the
    time-outs."""

    def __init__(self, **kwargs):
        super().__init__('inverse_velocity_solver', **kwargs)
        self.geometry = declare_geometry(self)
        self.diagnostics = Diagnostics(self)
        self.core = InverseVelocitySolverCore(self.geometry)
        self.cmd_vel_sync = CmdVelSync()
        self._cmd_vel = self.cmd_vel_sync.buffer
        self.params = ParameterTable(
            self, load_spec('hylos_posture', 'inverse_velocity_solver'), self._apply_parameters)
        self.params.start()

        self._bounds = InputBounds.from_geometry(self.geometry)
        g = self.geometry
        self._rate_limits = np.tile([g.leg_rate, g.leg_rate, g.wheel_rate], 4)   # u order
        self._window = StampWindow(self, self.diagnostics)
        self._joints = JointIndex(JOINT_NAMES)
        self._posture_index = JointIndex(POSTURE_NAMES)
        self._rate_index = JointIndex(POSTURE_NAMES)
        self._joint_states = StampedBuffer()
        self._postures = StampedBuffer()
        self._planes = StampedBuffer()
        self._forces = [StampedBuffer() for _ in LEGS]
        self._join = StampJoin('posture_rate', self._inputs_of, self.diagnostics.reject)
        self._measured_gamma = None
        self._held_gamma = None
        self._stopped_for = None
        self._silent = SilentInputs(self, self.diagnostics, self._newest_inputs)
        self.on_clock_reset(self._restart_time)

        self._writer = JointStateWriter(JOINT_NAMES, 'base_link')
        self._writer.position[:] = NAN
        self._writer.velocity[:] = NAN
        self._legs_msg = Float64MultiArray()
        self._steer_msg = Float64MultiArray()
        self.command_pub = self.create_publisher(JointState, 'joint_commands', QOS)
        self.legs_pub = self.create_publisher(Float64MultiArray,
                                              'leg_velocity_controller/commands', QOS)
        self.steer_pub = self.create_publisher(Float64MultiArray,
                                               'steering_position_controller/commands', QOS)
        self.create_subscription(JointState, 'posture_rate', self._on_posture_rate, QOS)
        self.create_subscription(JointState, 'posture', self._on_posture, QOS)
        self.create_subscription(JointState, 'joint_states', self._on_joint_states, QOS)
        self.create_subscription(PoseStamped, 'contact_plane', self._on_plane, QOS)
        # Its topic_name is the remapped, namespaced name: the one to count publishers on.
        self._cmd_vel_sub = self.create_subscription(TwistStamped, 'cmd_vel',
                                                     self._on_cmd_vel, QOS)
        if self.params.values['cmd_vel_unstamped']:
            self.create_subscription(Twist, 'cmd_vel_unstamped', self._on_cmd_vel_unstamped,
                                     QOS)
        for i, leg in enumerate(LEGS):
            self.create_subscription(WrenchStamped, f'contact_forces/{leg}',
                                     lambda msg, i=i: self._on_force(i, msg), QOS)
        self._watchdog = self.create_timer(self._watchdog_period, self._check_sensors)
        self._make_cmd_vel_timer()
        self.diagnostics.values['solved'] = 0

    def _apply_parameters(self, values: dict) -> None:
        self.core.configure(values)
        self.cmd_vel_sync.timeout = int(float(values['cmd_vel_timeout']) * 1e9)
        self._rate_timeout = int(float(values['posture_rate_timeout']) * 1e9)
        self._sensor_timeout = int(float(values['sensor_timeout']) * 1e9)
        self._controller_commands = bool(values['controller_commands'])
        wait = float(values['cmd_vel_wait'])
        if getattr(self, '_cmd_vel_wait', wait) != wait and hasattr(self, '_cmd_vel_timer'):
            self._cmd_vel_wait = wait
            self._make_cmd_vel_timer()
        self._cmd_vel_wait = wait
        self.cmd_vel_sync.wait = wait > 0.0
        period = float(values['watchdog_period'])
        if getattr(self, '_watchdog_period', period) != period and hasattr(self, '_watchdog'):
            self._watchdog.cancel()
            self.destroy_timer(self._watchdog)
            self._watchdog = self.create_timer(period, self._check_sensors)
        self._watchdog_period = period

    def _restart_time(self) -> None:
        for buffer in (self._joint_states, self._postures, self._planes, *self._forces):
            buffer.clear()
        self._join.reset()
        self._silent.restart()
        self.cmd_vel_sync.restart()
        self._cmd_vel_timer.cancel()
        self.core.reset_force_filter()
        self._stopped_for = None

    def _newest_inputs(self) -> dict:
        """Newest stamp of each input the solve joins (the silent-input report; cmd_vel
        has its own time-out and teleop may send none)."""
        newest = {'joint_states': self._joint_states.newest_stamp,
                  'posture': self._postures.newest_stamp,
                  'contact_plane': self._planes.newest_stamp,
                  'posture_rate': self._join.newest}
        if self.core.contact_force_gain > 0.0:
            newest.update({f'contact_forces/{leg}': buffer.newest_stamp
                           for leg, buffer in zip(LEGS, self._forces, strict=True)})
        return newest

    # -- inputs --------------------------------------------------------------------------

    def _on_joint_states(self, msg: JointState) -> None:
        stamp = stamp_ns(msg.header.stamp)
        try:
            position, _ = self._joints.read(msg, need_velocity=False)
        except ValueError as error:
            self.diagnostics.reject('bad_joint_states', str(error))
            return
        if (reason := self._bounds.joints(position)) is not None:
            self.diagnostics.reject('implausible_joint_states', reason)
            return
        if self._window.ahead(stamp, 'joint_states'):
            return
        if not self._joint_states.add(stamp, position):
            self.diagnostics.reject('out_of_order', f'joint_states stamp {stamp} ns')
            return
        self._measured_gamma = position[2::4].copy()
        self.cmd_vel_sync.sensor(stamp)
        # posture_rate stale behind the sensors: the pipeline upstream is broken.
        reference = self._join.newest if self._join.newest is not None else (
            self.cmd_vel_sync.first_sensor)
        if stamp - reference > self._rate_timeout:
            self._stop('posture_rate stale', msg.header.stamp)
            return
        if self._join:
            self._process()

    def _on_posture(self, msg: JointState) -> None:
        read = read_posture(msg, self._posture_index, self._bounds, self.diagnostics, 'posture')
        if read is None:
            return
        posture = read[0]
        stamp = stamp_ns(msg.header.stamp)
        if self._window.ahead(stamp, 'posture'):
            return
        if not self._postures.add(stamp, posture):
            self.diagnostics.reject('out_of_order', 'posture stamp')
            return
        if self._join:
            self._process()

    def _on_plane(self, msg: PoseStamped) -> None:
        if self._window.ahead(stamp_ns(msg.header.stamp), 'contact_plane'):
            return
        if store_contact_plane(self._planes, msg, self.diagnostics) and self._join:
            self._process()

    def _on_force(self, leg: int, msg: WrenchStamped) -> None:
        if self._window.ahead(stamp_ns(msg.header.stamp), f'contact_forces/{LEGS[leg]}'):
            return
        if not store_contact_force(self._forces[leg], LEGS[leg], msg, self.diagnostics,
                                   self._bounds):
            return
        if self._join and self.core.contact_force_gain > 0.0:
            self._process()

    def _on_cmd_vel(self, msg: TwistStamped) -> None:
        self._receive_cmd_vel(stamp_ns(msg.header.stamp), msg.twist)

    def _on_cmd_vel_unstamped(self, msg: Twist) -> None:
        self._receive_cmd_vel(0, msg)   # teleop's, like a zero stamp

    def _receive_cmd_vel(self, stamp: int, t: Twist) -> None:
        value = np.array([t.linear.x, t.linear.y, t.angular.z])
        if not np.isfinite(value).all():
            self.diagnostics.reject('bad_cmd_vel', 'non-finite')
            return
        sync = self.cmd_vel_sync
        # Only an answer's stamp is adopted; teleop's is replaced by the sensors' time.
        if sync.is_answer(stamp) and self._window.ahead(stamp, 'cmd_vel'):
            return
        waiting = sync.waiting
        if sync.receive(stamp, value) is None:
            self.diagnostics.reject('out_of_order', f'cmd_vel stamp {stamp} ns')
            return
        self.diagnostics.values['cmd_vel_teleop'] = sync.teleop_received
        if waiting:
            self._process()

    def _on_posture_rate(self, msg: JointState) -> None:
        stamp = stamp_ns(msg.header.stamp)
        read = read_posture(msg, self._rate_index, self._bounds, self.diagnostics,
                            'posture_rate', need_velocity=True)
        if read is None:
            return
        target, rate = read
        if self._window.ahead(stamp, 'posture_rate'):
            return
        if not self._join.add(stamp, (msg.header.stamp, target, rate), self._republish):
            return
        self._process()

    # -- solve ---------------------------------------------------------------------------

    def _inputs_of(self, stamp: int):
        """(joints, posture, normal, f_n or None) of ``stamp``, or None while one is
        missing (the forces only when K_f > 0)."""
        joints = self._joint_states.find(stamp)
        posture = self._postures.find(stamp)
        normal = self._planes.find(stamp)
        if joints is None or posture is None or normal is None:
            return None
        if self.core.contact_force_gain <= 0.0:
            return joints, posture, normal, None
        found = [buffer.find(stamp) for buffer in self._forces]
        if any(force is None for force in found):
            return None
        return joints, posture, normal, np.array(found)   # (4, 3) in base_link

    def _process(self) -> None:
        while (ready := self._join.first_ready()) is not None:
            stamp, (stamp_msg, target, rate), (joints, posture, normal, forces) = ready
            choice = self.cmd_vel_sync.select(stamp, self._join.last_answered,
                                              self._has_cmd_vel_source)
            if choice.cmd_vel is None:
                if choice.start_wait:
                    self._cmd_vel_timer.reset()
                return   # later stamps wait behind this one
            self._cmd_vel_timer.cancel()
            self.diagnostics.condition('cmd_vel', WARN if choice.stale else None,
                                       'cmd_vel missing or stale: horizontal motion stopped')
            self.diagnostics.values['cmd_vel_stale_steps'] = self.cmd_vel_sync.stale_steps
            self._join.take(stamp)
            if forces is not None and not rate.any() and np.array_equal(target, posture):
                forces = None   # the posture controller holds (off): so do the legs
            self._solve(stamp, stamp_msg, rate, joints, posture, normal, forces,
                        choice.cmd_vel)

    def _has_cmd_vel_source(self) -> bool:
        # The resolved name: under a namespace or a remap 'cmd_vel' is not the topic.
        return self.count_publishers(self._cmd_vel_sub.topic_name) > 0

    def _make_cmd_vel_timer(self) -> None:
        """A one-shot wall-clock timer bounding the wait for a cmd_vel: sim time stands
        still while the lock-step bridge waits for us."""
        if hasattr(self, '_cmd_vel_timer'):
            self._cmd_vel_timer.cancel()
            self.destroy_timer(self._cmd_vel_timer)
        self._cmd_vel_timer = self.create_timer(
            max(self._cmd_vel_wait, 1e-3), self._on_cmd_vel_wait_expired,
            clock=Clock(clock_type=ClockType.STEADY_TIME), autostart=False)
        self.cmd_vel_sync.waiting = False

    def _on_cmd_vel_wait_expired(self) -> None:
        self._cmd_vel_timer.cancel()
        if not self.cmd_vel_sync.wait_expired():
            return
        self.diagnostics.values['cmd_vel_wait_timeouts'] = self.cmd_vel_sync.wait_timeouts
        self.get_logger().warning(
            f'no cmd_vel for the previous step within {self._cmd_vel_wait} s: its source '
            'is out of step, the newest cmd_vel is used without waiting')
        self._process()

    def _solve(self, stamp, stamp_msg, rate, joints, posture, normal, forces,
               cmd_vel) -> None:
        legs = joints.reshape(4, 4)
        try:
            configuration = Configuration(roll=float(posture[0]), pitch=float(posture[1]),
                                          alpha=legs[:, 0], beta=legs[:, 1], gamma=legs[:, 2],
                                          normals=normal)
            command = self.core.solve(configuration, normal, cmd_vel, rate,
                                      None if forces is None else forces @ normal, stamp,
                                      forces)
        except (ValueError, np.linalg.LinAlgError) as error:
            command = JointCommand(np.zeros(12), self._hold_gamma(legs[:, 2]), False,
                                   str(error))
        if not all_finite(command.u, command.gamma):
            command = JointCommand(np.zeros(12), self._hold_gamma(legs[:, 2]), False,
                                   'non-finite solution')
        if not command.success:
            self.diagnostics.event('solve_failed', command.reason)
        self._join.last_answered = stamp
        self._stopped_for = None
        self.diagnostics.condition('stale', None)
        self._publish(stamp_msg, command.u, command.gamma)
        self._update_diagnostics(command)

    def _hold_gamma(self, measured: np.ndarray) -> np.ndarray:
        """The steering to hold: the last command, else the measured angles."""
        return (self._held_gamma if self._held_gamma is not None else measured).copy()

    def _within_limits(self, u: np.ndarray, gamma: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
        """The last line of defence (docs/design.md, Safety): whatever the inputs and the
        solve, every command is finite, the rates within hylos.yaml's limits and the
        steering within [steer_min, steer_max]. Each correction is counted in
        diagnostics; the solve's own saturation normally leaves nothing to do here."""
        g = self.geometry
        if not all_finite(u):
            self.diagnostics.event('command_not_finite', 'joint rates: zero')
            u = np.zeros(12)
        if not all_finite(gamma):
            self.diagnostics.event('command_not_finite', 'steering: held')
            held = self._held_gamma if self._held_gamma is not None else np.zeros(4)
            gamma = np.where(np.isfinite(gamma), gamma, held)
        if np.any(np.abs(u) > self._rate_limits * (1.0 + 1e-9)):
            self.diagnostics.event('rate_clipped', f'max |u| {np.max(np.abs(u)):.4g}')
            u = np.clip(u, -self._rate_limits, self._rate_limits)
        if np.any(gamma < g.steer_min) or np.any(gamma > g.steer_max):
            self.diagnostics.event('steering_clipped', f'gamma {gamma.round(3).tolist()} '
                                   f'to [{g.steer_min}, {g.steer_max}]')
            gamma = np.clip(gamma, g.steer_min, g.steer_max)
        return u, gamma

    def _publish(self, stamp_msg, u: np.ndarray, gamma: np.ndarray) -> None:
        u, gamma = self._within_limits(u, gamma)
        writer = self._writer
        writer.velocity[_VELOCITY_COLUMNS] = u
        writer.position[_STEER_COLUMNS] = gamma
        self._held_gamma = gamma.copy()
        writer.stamped(stamp_msg)
        self._legs_msg.data = [float(v) for v in u]
        self._steer_msg.data = [float(v) for v in gamma]
        self._republish()

    def _republish(self) -> None:
        """(Again) the last command on every output: a lock-step repeat of an answered
        stamp gets the same answer on the ros2_control topics too."""
        self.command_pub.publish(self._writer.msg)
        if self._controller_commands:
            self.legs_pub.publish(self._legs_msg)
            self.steer_pub.publish(self._steer_msg)

    def _update_diagnostics(self, command: JointCommand) -> None:
        d = self.diagnostics
        d.values['solved'] += 1
        d.values['scale'] = f'{command.scale:.3f}'
        d.values['residual'] = f'{command.residual:.2e}'
        d.values['condition_number'] = f'{command.condition_number:.1f}'
        d.condition('solve', None if command.success else WARN,
                    f'inverse velocity failed: {command.reason}')
        d.condition('saturation', WARN if command.scale < 1.0 else None,
                    f'xi_dot scaled by {command.scale:.2f} to respect the joint limits')

    # -- safety --------------------------------------------------------------------------

    def _stop(self, reason: str, stamp_msg=None) -> None:
        """Zero rates, steering held at the last command (or the measured angle)."""
        gamma = self._held_gamma if self._held_gamma is not None else self._measured_gamma
        if gamma is None:
            return
        if stamp_msg is None:
            stamp_msg = self.get_clock().now().to_msg()
        if self._stopped_for != reason:
            self.get_logger().warning(f'stopping the rover: {reason}')
        self._stopped_for = reason
        self.core.reset_force_filter()
        self.diagnostics.condition('stale', WARN, f'stopped: {reason}')
        self._publish(stamp_msg, np.zeros(12), gamma)

    def _check_sensors(self) -> None:
        newest = self.cmd_vel_sync.newest_sensor
        if newest is None:
            return
        if self.get_clock().now().nanoseconds - newest > self._sensor_timeout:
            self._stop('sensors stale')

    def on_shutdown(self) -> None:
        """Clean shutdown publishes a zero command (docs/design.md, Safety)."""
        stamp = self.get_clock().now().to_msg()
        if self.cmd_vel_sync.newest_sensor is not None:
            set_stamp(stamp, max(self.cmd_vel_sync.newest_sensor, stamp_ns(stamp)))
        self._stop('shutdown', stamp)
        # The node is destroyed right after: let the reliable readers have the stop first.
        self.command_pub.wait_for_all_acked(Duration(seconds=SHUTDOWN_ACK_TIMEOUT))


def main(args=None) -> int:
    return run_nodes([InverseVelocitySolver], args=args)


if __name__ == '__main__':
    sys.exit(main())
