"""A teleop publisher in its own process, as teleop_twist_keyboard or teleop_twist_joy
run beside the suite: a zero-stamped TwistStamped on ``cmd_vel`` at a wall-clock rate,
its command chosen by the sim clock it hears on its own ``clock`` subscription (a test
process busy with its own subscriptions hears the clock late, and under load its commands
switched up to a second of sim time late).

``python -m hylos_testing.teleop PLAN``: PLAN is JSON, a list of phases ``{"rate": Hz,
"segments": [[duration, vx, vy, yaw_rate], ...]}`` driven one after the other on the sim
clock from ``lead`` s after the clock heard once a subscriber (the solver) has matched
its ``cmd_vel``. It prints one JSON line: every change
of command as ``[sim s, wall s, vx, vy, yaw_rate]`` (the sim time of the newest clock when
it was first sent) and last ``[sim s, wall s]`` where the plan ended, the commands sent per
phase and each phase's longest gap between two commands ``[wall s, sim s]`` (a publisher
starved by the machine's load for longer than the solver's ``cmd_vel_timeout`` of sim time
stops the rover, as it must); it exits after the last phase (or at ``--timeout`` wall
seconds).
"""

import argparse
import json
import sys
import threading
import time

NANO = 1e-9


def schedule(plan: list, start: float) -> list:
    """[(sim start, sim end, rate, (vx, vy, yaw rate)), ...] of ``plan`` from ``start``."""
    rows, t = [], start
    for phase in plan:
        for duration, vx, vy, yaw_rate in phase['segments']:
            rows.append((t, t + duration, float(phase['rate']), (vx, vy, yaw_rate)))
            t += duration
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('plan')
    parser.add_argument('--lead', type=float, default=0.2, help='sim s before the plan')
    parser.add_argument('--timeout', type=float, default=300.0, help='wall s at most')
    args = parser.parse_args(argv)
    plan = json.loads(args.plan)

    import rclpy
    from geometry_msgs.msg import TwistStamped
    from hylos_common.node import SuiteNode
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    rclpy.init()
    node = SuiteNode('teleop')
    clock = {'sim': None}

    def on_clock(msg) -> None:
        clock['sim'] = msg.clock.sec + msg.clock.nanosec * NANO

    node.create_subscription(Clock, 'clock', on_clock,
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    publisher = node.create_publisher(TwistStamped, 'cmd_vel', 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    deadline = time.monotonic() + args.timeout
    message = TwistStamped()
    twist = message.twist
    # Zero commands until the clock is heard and the solver subscribes, at the first
    # phase's rate: a publisher that is there but silent is waited for as a source in step
    # (once, cmd_vel_wait). The plan starts only once its commands can arrive: in a run
    # whose DDS discovery matched the clock first, 1.4 s of sim time went by in lock-step
    # before the first command reached the solver, a sixth of the crab.
    while ((clock['sim'] is None or publisher.get_subscription_count() == 0)
           and time.monotonic() < deadline):
        publisher.publish(message)
        time.sleep(1.0 / plan[0]['rate'])
    changes, sent = [], [0] * len(plan)
    gaps = [[0.0, 0.0] for _ in plan]
    if clock['sim'] is not None:
        rows = schedule(plan, clock['sim'] + args.lead)
        phase_of = {}
        for k, phase in enumerate(plan):
            for _ in phase['segments']:
                phase_of[len(phase_of)] = k
        current, next_send, row = None, time.monotonic(), 0
        last = None   # (wall, sim) of the previous command
        while time.monotonic() < deadline:
            sim = clock['sim']
            while row < len(rows) and sim >= rows[row][1]:
                row += 1
            if row == len(rows):
                break
            start, _, rate, command = rows[row]
            if sim < start:
                command = (0.0, 0.0, 0.0)
            twist.linear.x, twist.linear.y, twist.angular.z = command
            publisher.publish(message)
            now, phase = time.monotonic(), phase_of[row]
            sent[phase] += 1
            if last is not None:
                gaps[phase] = [max(gaps[phase][0], now - last[0]),
                               max(gaps[phase][1], sim - last[1])]
            last = (now, sim)
            if command != current:
                changes.append([sim, now, *command])
                current = command
            next_send += 1.0 / rate
            time.sleep(max(0.0, next_send - time.monotonic()))
        if current != (0.0, 0.0, 0.0):
            twist.linear.x = twist.linear.y = twist.angular.z = 0.0
            publisher.publish(message)
            changes.append([clock['sim'], time.monotonic(), 0.0, 0.0, 0.0])
        changes.append([clock['sim'], time.monotonic()])   # the end of the plan
    print(json.dumps({'changes': changes, 'sent': sent, 'gaps': gaps}), flush=True)
    executor.shutdown()
    spinner.join(5.0)   # a spin thread left running aborted the exit ("terminate called")
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if changes else 1


if __name__ == '__main__':
    sys.exit(main())
