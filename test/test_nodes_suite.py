"""Topic level: ``suite`` runs the four nodes in one process; the chain from sensors to
joint_commands includes the trajectory controller (odom -> cmd_vel, one step of delay)."""

import time

import numpy as np
import pytest
from hylos_description.geometry import load_default_geometry
from hylos_testing.harness import ProbeRig, command_arrays, spin_until

# Serial: stamped on the wall clock, against the solver's sensor time-out (alone on
# the cores, after the parallel tests).
pytestmark = [pytest.mark.topic, pytest.mark.serial]

GEOMETRY = load_default_geometry()
NAMES = {'state_estimator', 'posture_controller', 'trajectory_controller',
         'inverse_velocity_solver'}


def test_suite_runs_the_four_nodes_and_drives_at_the_constant_velocity(tmp_path):
    velocity = '[0.1, 0.0, 0.0]'
    with ProbeRig(['suite'], tmp_path, extra_args=[
            '-p', f'trajectory_controller:constant_velocity:={velocity}']) as rig:
        assert rig.wait_for_graph(
            subscribers={'joint_states': 2, 'imu': 1, 'odom': 2, 'cmd_vel': 2},
            publishers={'joint_commands': 1, 'cmd_vel': 1, 'posture_rate': 1}), rig.log_tails()
        assert spin_until(rig.executor, lambda: NAMES <= set(rig.node.get_node_names()), 10.0)
        assert len(rig.processes) == 1
        rig.next_stamp()   # stamp time from the wall clock on (the solver's sensor time-out)
        deadline = time.monotonic() + 20.0
        wheels = []
        while len(wheels) < 3 or not np.allclose(wheels[-3:], 0.1 / GEOMETRY.wheel_radius):
            assert time.monotonic() < deadline, f'wheel rates {wheels[-3:]}\n{rig.log_tails()}'
            rig.probe.sensors(rig.advance_stamp(10_000_000))
            msg = rig.probe.step(rig.executor)
            assert msg is not None, rig.log_tails()
            u, gamma, *_ = command_arrays(msg)
            assert np.all(np.isfinite(u)) and np.all(np.isfinite(gamma))
            wheels.append(u[2::3])
        stamp = rig._stamp
        # The cmd_vel the solver used at t_k is the one the trajectory controller
        # published for t_(k-1), on that step's odom.
        history = rig.probe.history.setdefault('cmd_vel', {})
        assert spin_until(rig.executor, lambda: stamp - 10_000_000 in history, 5.0)
        cmd = history[stamp - 10_000_000]
        assert cmd.twist.linear.x == pytest.approx(0.1)
