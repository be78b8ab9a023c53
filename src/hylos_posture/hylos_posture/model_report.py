"""model_report: tables of the kinetostatic model of Hylos (issue 2 item 5).

Prints the real mobility index for the kinds of case of the paper's Fig. 7, the slope
postures of equal vertical loads for eta_s = 30 deg (Fig. 12) with the load spread of the
static model against the nominal posture, and an inverse-velocity example. Pure numpy:
``ros2 run hylos_posture model_report [--config hylos.yaml]``.
"""

import argparse
import math
import sys

import numpy as np
from hylos_description.geometry import LEGS, Geometry, load_default_geometry

from hylos_posture.model.inverse_velocity import solve_inverse_velocity
from hylos_posture.model.kinematics import Configuration
from hylos_posture.model.mobility import fig7_cases, gruebler_index, mobility_of
from hylos_posture.model.posture import (
    longitudinal_slope,
    nominal_posture,
    printed_slope_posture,
    slope_configuration,
    slope_posture,
)
from hylos_posture.model.state_velocity import state_velocity
from hylos_posture.model.statics import contact_forces, vertical_load_spread
from hylos_posture.model.velocity import slip_velocity


def table(headers: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(str(cell)) for cell in column) for column in zip(headers, *rows,
                                                                         strict=True)]
    line = '  '.join(f'{{:>{width}}}' for width in widths)
    rule = '  '.join('-' * width for width in widths)
    return '\n'.join([line.format(*headers), rule] + [line.format(*row) for row in rows])


def mobility_table(geometry: Geometry) -> str:
    rows = []
    for case in fig7_cases(geometry):
        rows.append([case.name, str(case.collinear_axes),
                     str(mobility_of(geometry, case.configuration)),
                     str(mobility_of(geometry, case.configuration, exact=False))])
    return (f'Mobility (eq. 23-24, Fig. 7): Gruebler m_g = {gruebler_index()}, real index '
            f'm_r = 22 - rank(A), wheels unsteered unless stated\n' +
            table(['case', 'axes on normals', 'm_r exact', 'm_r eq. 8-9'], rows))


def _spread(geometry, posture, eta, theta) -> str:
    try:
        c = slope_configuration(geometry, posture, eta, theta)
    except ValueError:
        return 'out of reach'
    return f'{vertical_load_spread(contact_forces(geometry, c).vertical_loads):.2e}'


def slope_table(geometry: Geometry, eta_deg: float = 30.0) -> str:
    eta = math.radians(eta_deg)
    nominal = nominal_posture(geometry)
    rows, notes = [], []
    for theta_deg in (0.0, 45.0, 90.0):
        theta = math.radians(theta_deg)
        pi_s = slope_posture(geometry, eta, theta)
        if pi_s[2] < nominal[2] - 1e-12:
            notes.append(f'theta_s = {theta_deg:.0f} deg: z_g lowered to {pi_s[2]:.3f} m to '
                         f'keep the legs within their limits')
        level = np.concatenate(([0.0, 0.0, pi_s[2]], nominal[3:]))
        pitched = np.concatenate((pi_s[:3], nominal[3:]))
        printed = printed_slope_posture(geometry, eta, theta, z_g=pi_s[2])
        rows.append([f'{theta_deg:.0f}', f'{math.degrees(longitudinal_slope(eta, theta)):.1f}',
                     ' '.join(f'{value:+.3f}' for value in pi_s),
                     _spread(geometry, pi_s, eta, theta), _spread(geometry, level, eta, theta),
                     _spread(geometry, pitched, eta, theta),
                     _spread(geometry, printed, eta, theta)])
    text = (f'Slope postures for eta_s = {eta_deg:.0f} deg (sec. 4.3, Fig. 12): pi_s = (roll, '
            f'pitch, z_g, e_fl, e_fr, e_rl, e_rr), ROS pitch (nose-down positive).\n'
            f'Vertical-load spread (max-min)/mean from the static model (minimum-norm '
            f'forces):\n  pi_n = nominal posture (level platform), pi_n pitched = nominal '
            f'wheelbases with the slope pitch, eq. 35 = as printed.\n' +
            table(['theta_s deg', "psi' deg", 'pi_s', 'spread pi_s', 'spread pi_n',
                   'pi_n pitched', 'eq. 35'], rows))
    return text + ''.join(f'\n  note: {note}' for note in notes)


def inverse_velocity_example(geometry: Geometry) -> str:
    c = Configuration.nominal(geometry)
    normal = np.array([0.0, 0.0, 1.0])
    posture_rate = np.array([0.05, 0.0, 0.01, 0.02, 0.02, 0.0, 0.0])
    xi_dot = state_velocity(c, normal, [0.1, 0.0], 0.2, posture_rate)
    first = solve_inverse_velocity(geometry, c, xi_dot)
    fed = c.with_gamma(first.gamma)
    solution = solve_inverse_velocity(geometry, fed, xi_dot)
    u = solution.u.reshape(4, 3)
    rows = [[leg, f'{u[i, 0]:+.4f}', f'{u[i, 1]:+.4f}', f'{u[i, 2]:+.4f}',
             f'{solution.gamma[i]:+.4f}'] for i, leg in enumerate(LEGS)]
    slip = slip_velocity(geometry, fed, solution.scale * xi_dot[:6], solution.joint_rates)
    return ('Inverse velocity (eq. 25-33), nominal posture on flat ground:\n'
            '  v_x = 0.1 m/s, yaw rate 0.2 rad/s, roll rate 0.05 rad/s, z_g rate 0.01 m/s, '
            'front e rate 0.02 m/s\n  xi_dot = ' +
            ' '.join(f'{value:+.3f}' for value in xi_dot) + '\n' +
            table(['leg', 'alpha_dot', 'beta_dot', 'omega', 'gamma'], rows) +
            f'\n  residual {solution.residual:.1e} m/s, max |v_s| with gamma fed back '
            f'{np.max(np.abs(slip)):.1e} m/s, cond(J~) {solution.condition_number:.1f}, '
            f'scale {solution.scale:.3f}, {solution.reason}')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog='model_report', description='Print the mobility, slope-posture and '
        'inverse-velocity tables of the Hylos kinetostatic model.')
    parser.add_argument('--config', metavar='YAML', default=None,
                        help='ROS 2 parameter file with the geometry (default: hylos.yaml '
                        'of hylos_bringup)')
    parser.add_argument('--eta', type=float, default=30.0, metavar='DEG',
                        help='slope angle eta_s of the slope-posture table (default 30)')
    args = parser.parse_args(argv)
    try:
        geometry = load_default_geometry() if args.config is None else \
            Geometry.from_yaml(args.config)
    except (OSError, ValueError) as error:
        print(f'model_report: {error}', file=sys.stderr)
        return 2
    source = args.config or 'hylos.yaml (default)'
    print(f'Hylos kinetostatic model, geometry from {source}: Lx {geometry.lx}, Ly '
          f'{geometry.ly}, L1 {geometry.l1}, L2 {geometry.l2}, r {geometry.wheel_radius} m, '
          f'{geometry.total_mass:.1f} kg\n')
    print(mobility_table(geometry), end='\n\n')
    print(slope_table(geometry, args.eta), end='\n\n')
    print(inverse_velocity_example(geometry))
    return 0


if __name__ == '__main__':
    sys.exit(main())
