"""Microseconds per full inverse-velocity solve (u and gamma for the four legs).

Two workloads, each timed solve by solve with time.perf_counter_ns:
- control loop: 200 random runs of 60 steps at 100 Hz; each run starts from a random
  configuration (attitude, legs, per-wheel tilted normals) and a random state velocity
  that drifts; every step integrates the joint rates of the previous solve over 10 ms and
  feeds its gamma back, as the solver node does (12,000 solves);
- cold start: 10,000 independent random states whose current gamma is unrelated to the
  answer (the fixed point on gamma starts far off).
Prints median, p99 and max residual; the target is a median of at most 50 us for the
control loop.

    source scripts/setup.sh && python bench/bench_model.py [--runs 200] [--steps 60]
"""

import argparse
import sys
import time

import numpy as np
from hylos_description.geometry import load_default_geometry
from hylos_posture.model.inverse_velocity import solve_inverse_velocity
from hylos_posture.model.kinematics import Configuration
from hylos_posture.model.sampling import random_configuration, random_xi_dot

TARGET_US = 50.0
DT = 0.01


def timed(geometry, configuration, xi_dot):
    start = time.perf_counter_ns()
    solution = solve_inverse_velocity(geometry, configuration, xi_dot)
    return (time.perf_counter_ns() - start) / 1e3, solution


def control_loop(geometry, runs: int, steps: int, rng) -> tuple[list, list]:
    times, residuals = [], []
    for _ in range(runs):
        c = random_configuration(geometry, rng, spread=0.25, attitude=0.2, tilt=0.3)
        xi_dot = random_xi_dot(rng)
        for _ in range(steps):
            xi_dot = xi_dot + random_xi_dot(rng, 0.05)
            micros, solution = timed(geometry, c, xi_dot)
            times.append(micros)
            residuals.append(solution.residual)
            u = solution.u.reshape(4, 3)
            c = Configuration(c.roll + DT * solution.scale * xi_dot[3],
                              c.pitch + DT * solution.scale * xi_dot[4],
                              c.alpha + DT * u[:, 0], c.beta + DT * u[:, 1], solution.gamma,
                              c.normals)
    return times, residuals


def cold_start(geometry, count: int, rng) -> tuple[list, list]:
    states = [(random_configuration(geometry, rng), random_xi_dot(rng)) for _ in range(count)]
    times, residuals = [], []
    for c, xi_dot in states:
        micros, solution = timed(geometry, c, xi_dot)
        times.append(micros)
        residuals.append(solution.residual)
    return times, residuals


def report(name: str, times: list, residuals: list) -> float:
    times = np.asarray(times)
    median = float(np.median(times))
    print(f'{name:>13}: {times.size} solves, median {median:.1f} us, p99 '
          f'{np.percentile(times, 99):.1f} us, max residual {max(residuals):.1e} m/s')
    return median


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=200)
    parser.add_argument('--steps', type=int, default=60)
    parser.add_argument('--cold', type=int, default=10000)
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args(argv)
    geometry = load_default_geometry()
    rng = np.random.default_rng(args.seed)
    cold_start(geometry, 500, rng)  # warm-up
    loop = report('control loop', *control_loop(geometry, args.runs, args.steps, rng))
    report('cold start', *cold_start(geometry, args.cold, rng))
    verdict = 'PASS' if loop <= TARGET_US else 'FAIL'
    print(f'target: control-loop median <= {TARGET_US:.0f} us: {verdict}')
    return 0 if loop <= TARGET_US else 1


if __name__ == '__main__':
    sys.exit(main())
