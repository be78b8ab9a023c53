"""Every Jacobian of the model against central finite differences of its function."""

import numpy as np
import pytest
from hylos_description.geometry import load_default_geometry
from hylos_description.rotations import rotation_matrix
from hylos_posture.model.contact import contact_frames, contact_points
from hylos_posture.model.inverse_velocity import wheelbase_jacobian
from hylos_posture.model.kinematics import (
    Configuration,
    contact_force_components,
    leg_kinematics,
)
from hylos_posture.model.leg import leg_jacobians, steering_axes, wheel_axes, wheel_centres
from hylos_posture.model.rotations import euler_rates, t_phi
from hylos_posture.model.sampling import random_configuration
from hylos_posture.model.statics import body_centres, leg_weight_forces
from hylos_posture.model.velocity import (
    joint_jacobian,
    leg_joint_columns,
    locomotion_matrix,
    platform_matrices,
    platform_velocity_from_joint_rates,
    slip_velocity,
)

GEOMETRY = load_default_geometry()
STEP = 1e-6
SEEDS = range(6)


def central(function, x0: np.ndarray, direction: np.ndarray) -> np.ndarray:
    return (function(x0 + STEP * direction) - function(x0 - STEP * direction)) / (2 * STEP)


@pytest.mark.parametrize('seed', SEEDS)
def test_leg_jacobian_is_derivative_of_wheel_centres(seed):
    c = random_configuration(GEOMETRY, np.random.default_rng(seed))
    jac = leg_jacobians(GEOMETRY, c.alpha, c.beta)
    for joint in range(2):
        def centres(s, joint=joint):
            return wheel_centres(GEOMETRY, c.alpha + s * (joint == 0),
                                 c.beta + s * (joint == 1))
        numeric = (centres(STEP) - centres(-STEP)) / (2 * STEP)
        np.testing.assert_allclose(jac[:, :, joint], numeric, atol=1e-8)


def test_leg_jacobian_x_row_sign_differs_from_printed_eq21():
    c = Configuration.nominal(GEOMETRY)
    jac = leg_jacobians(GEOMETRY, c.alpha + 0.3, c.beta)
    a, ab = c.alpha + 0.3, c.alpha + 0.3 + c.beta
    printed = GEOMETRY.l1 * np.sin(a) + GEOMETRY.l2 * np.sin(ab)
    np.testing.assert_allclose(jac[:, 0, 0], -printed)


@pytest.mark.parametrize('seed', SEEDS)
def test_wheelbase_jacobian_is_derivative_of_half_wheelbases(seed):
    c = random_configuration(GEOMETRY, np.random.default_rng(seed))
    kin = leg_kinematics(GEOMETRY, c)
    j_e = wheelbase_jacobian(kin)
    for leg in range(4):
        for joint in range(2):
            delta = np.zeros(4)
            delta[leg] = STEP
            plus = wheel_centres(GEOMETRY, c.alpha + delta * (joint == 0),
                                 c.beta + delta * (joint == 1))[:, 0]
            minus = wheel_centres(GEOMETRY, c.alpha - delta * (joint == 0),
                                  c.beta - delta * (joint == 1))[:, 0]
            numeric = (plus - minus) / (2 * STEP)
            expected = np.zeros(4)
            expected[leg] = j_e[leg, 3 * leg + joint]
            np.testing.assert_allclose(numeric, expected, atol=1e-8)
        assert j_e[leg, 3 * leg + 2] == 0.0


@pytest.mark.parametrize('seed', SEEDS)
def test_t_phi_maps_euler_rates_to_body_rates(seed):
    rng = np.random.default_rng(seed)
    phi, phi_dot = rng.uniform(-1.0, 1.0, 3), rng.uniform(-1.0, 1.0, 3)
    rotation = rotation_matrix(*phi)
    derivative = central(lambda p: rotation_matrix(*p), phi, phi_dot)
    body = rotation.T @ derivative
    np.testing.assert_allclose(body, -body.T, atol=1e-8)
    omega = np.array([body[2, 1], body[0, 2], body[1, 0]])
    np.testing.assert_allclose(t_phi(phi[0], phi[1]) @ phi_dot, omega, atol=1e-8)


@pytest.mark.parametrize('seed', SEEDS)
def test_euler_rates_invert_t_phi(seed):
    rng = np.random.default_rng(seed)
    roll, pitch = rng.uniform(-1.2, 1.2, 2)
    phi_dot = rng.uniform(-1.0, 1.0, 3)
    np.testing.assert_allclose(euler_rates(roll, pitch, t_phi(roll, pitch) @ phi_dot),
                               phi_dot, atol=1e-14)


@pytest.mark.parametrize('seed', SEEDS)
def test_leg_kinematics_is_the_leg_and_contact_functions(seed):
    """leg_kinematics (floats, per leg) against leg.py and contact.py (numpy, per array)."""
    c = random_configuration(GEOMETRY, np.random.default_rng(seed))
    centres = wheel_centres(GEOMETRY, c.alpha, c.beta)
    axes = wheel_axes(c.alpha, c.beta, c.gamma)
    for exact in (True, False):
        kin = leg_kinematics(GEOMETRY, c, exact)
        expected = {'centres': centres, 'steering_axes': steering_axes(c.alpha, c.beta),
                    'wheel_axes': axes,
                    'contact_points': contact_points(GEOMETRY, centres, axes, c.normals,
                                                     exact=exact),
                    'contact_frames': contact_frames(axes, c.normals),
                    'leg_jacobians': leg_jacobians(GEOMETRY, c.alpha, c.beta)}
        for name, value in expected.items():
            np.testing.assert_allclose(getattr(kin, name), value, rtol=0, atol=1e-15,
                                       err_msg=name)


@pytest.mark.parametrize('seed', SEEDS)
def test_contact_force_components_are_the_forces_in_the_contact_frames(seed):
    """f . t_i and f . l_i in floats against the frames of leg_kinematics."""
    rng = np.random.default_rng(seed)
    c = random_configuration(GEOMETRY, rng)
    forces = rng.uniform(-100.0, 100.0, (4, 3))
    frames = leg_kinematics(GEOMETRY, c).contact_frames
    along, lateral = contact_force_components(c, forces)
    np.testing.assert_allclose(along, np.einsum('ij,ij->i', forces, frames[:, :, 0]),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(lateral, np.einsum('ij,ij->i', forces, frames[:, :, 1]),
                               rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match='shape'):
        contact_force_components(c, forces[:3])


@pytest.mark.parametrize('seed', SEEDS)
def test_odometry_with_a_gyro_is_the_least_squares_of_l(seed):
    """The closed form of rho_dot (the mean over the legs) is lstsq on L's rho columns,
    with the residual of the rolling constraints, for slipping joint rates too."""
    rng = np.random.default_rng(seed)
    c = random_configuration(GEOMETRY, rng)
    rates, phi_dot = rng.uniform(-1.0, 1.0, 16), rng.uniform(-0.5, 0.5, 3)
    for exact in (True, False):
        kin = leg_kinematics(GEOMETRY, c, exact)
        lin = locomotion_matrix(kin, c.roll, c.pitch)
        rhs = -joint_jacobian(kin, GEOMETRY, exact) @ rates
        rho_dot = np.linalg.lstsq(lin[:, :3], rhs - lin[:, 3:] @ phi_dot, rcond=None)[0]
        expected = np.concatenate((rho_dot, phi_dot))
        x_dot, residual = platform_velocity_from_joint_rates(GEOMETRY, c, rates, phi_dot,
                                                             exact=exact)
        np.testing.assert_allclose(x_dot, expected, rtol=0, atol=1e-14)
        assert residual == pytest.approx(np.max(np.abs(lin @ expected - rhs)), abs=1e-14)
        assert residual > 0.01


@pytest.mark.parametrize('seed', SEEDS)
def test_locomotion_matrix_is_velocity_of_platform_fixed_point(seed):
    """d/dt (rho + R(phi) p) = R L_i x_dot for p fixed in base_link (eq. 2-7)."""
    rng = np.random.default_rng(seed)
    c = random_configuration(GEOMETRY, rng)
    kin = leg_kinematics(GEOMETRY, c)
    x_dot = rng.uniform(-1.0, 1.0, 6)
    blocks = platform_matrices(kin, c.roll, c.pitch)
    rotation = c.rotation
    pose = np.array([0.3, -0.2, 0.1, c.roll, c.pitch, 0.0])
    for leg in range(4):
        point = kin.contact_points[leg]
        numeric = central(lambda q, p=point: q[:3] + rotation_matrix(*q[3:]) @ p, pose, x_dot)
        np.testing.assert_allclose(rotation.T @ numeric, blocks[leg] @ x_dot, atol=1e-8)
    lin = locomotion_matrix(kin, c.roll, c.pitch).reshape(4, 3, 6)
    frames = kin.contact_frames
    np.testing.assert_allclose(lin, np.einsum('lji,ljk->lik', frames, blocks))


@pytest.mark.parametrize('seed', SEEDS)
def test_contact_point_derivatives_match_j_up_to_rolling(seed):
    """dp_i/d(alpha, beta, gamma) of the rim contact point (n_i fixed in base_link) equals
    the J_i column (velocity of the wheel's material point at p_i) plus a multiple of t_i:
    the contact point only rolls around the rim relative to the wheel. So the l and n
    components agree, which makes the solver's contact rows keep the wheel on the ground
    and its lateral row exact."""
    c = random_configuration(GEOMETRY, np.random.default_rng(seed))
    kin = leg_kinematics(GEOMETRY, c)
    columns = leg_joint_columns(kin, GEOMETRY)

    def points(alpha, beta, gamma):
        centres = wheel_centres(GEOMETRY, alpha, beta)
        return contact_points(GEOMETRY, centres, wheel_axes(alpha, beta, gamma), c.normals)

    for joint in range(3):
        delta = STEP * np.ones(4)
        args_plus = [c.alpha, c.beta, c.gamma]
        args_minus = [c.alpha, c.beta, c.gamma]
        args_plus[joint] = args_plus[joint] + delta
        args_minus[joint] = args_minus[joint] - delta
        numeric = (points(*args_plus) - points(*args_minus)) / (2 * STEP)
        difference = numeric - columns[:, :, joint]
        in_contact_frame = np.einsum('lji,lj->li', kin.contact_frames, difference)
        np.testing.assert_allclose(in_contact_frame[:, 1:], 0.0, atol=1e-8)
        assert np.max(np.abs(numeric)) > 1e-3


@pytest.mark.parametrize('seed', SEEDS)
def test_contact_point_over_ground_moves_like_l_up_to_rolling(seed):
    """Platform pose moves, ground fixed in the world (so n_i turns in base_link): the
    world contact point moves at R L_i x_dot plus a multiple of t_i."""
    rng = np.random.default_rng(seed)
    c = random_configuration(GEOMETRY, rng)
    kin = leg_kinematics(GEOMETRY, c)
    blocks = platform_matrices(kin, c.roll, c.pitch)
    world_normals = (c.rotation @ c.normals.T).T
    x_dot = rng.uniform(-1.0, 1.0, 6)
    pose = np.array([0.0, 0.0, 0.0, c.roll, c.pitch, 0.0])

    def world_points(q):
        rotation = rotation_matrix(*q[3:])
        seen = (rotation.T @ world_normals.T).T
        p = contact_points(GEOMETRY, kin.centres, kin.wheel_axes, seen)
        return q[:3] + (rotation @ p.T).T
    numeric = c.rotation.T @ central(world_points, pose, x_dot).T
    for leg in range(4):
        difference = numeric[:, leg] - blocks[leg] @ x_dot
        np.testing.assert_allclose(kin.contact_frames[leg].T[1:] @ difference, 0.0,
                                   atol=1e-8)


def _wheel_orientation(alpha_beta: float, gamma: float, spin: float) -> np.ndarray:
    """Wheel body orientation in base_link: link 2 (about -y_p by alpha+beta), then
    steering about the link's -x axis (= a_i), then spin about the wheel's y axis."""
    def about(axis, angle):
        axis = np.asarray(axis, float)
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    return (about([0, -1, 0], alpha_beta) @ about([-1, 0, 0], gamma) @
            about([0, 1, 0], spin))


@pytest.mark.parametrize('seed', SEEDS)
def test_slip_velocity_is_velocity_of_material_contact_point(seed):
    """v_s (exact) against finite differences of the world position of the wheel's
    material point that is at the contact now, for random x_dot and all 16 joint rates."""
    rng = np.random.default_rng(seed)
    c = random_configuration(GEOMETRY, rng)
    kin = leg_kinematics(GEOMETRY, c)
    x_dot = rng.uniform(-0.5, 0.5, 6)
    rates = rng.uniform(-2.0, 2.0, 16)
    slip = slip_velocity(GEOMETRY, c, x_dot, rates)
    axes = wheel_axes(c.alpha, c.beta, c.gamma)
    np.testing.assert_allclose(
        axes, np.array([_wheel_orientation(c.alpha[i] + c.beta[i], c.gamma[i], 0.0)[:, 1]
                        for i in range(4)]), atol=1e-12)
    for leg in range(4):
        body = _wheel_orientation(c.alpha[leg] + c.beta[leg], c.gamma[leg], 0.0).T @ (
            kin.contact_points[leg] - kin.centres[leg])
        q0 = np.concatenate(([0.0, 0.0, 0.0, c.roll, c.pitch, 0.0],
                             c.alpha, c.beta, c.gamma, np.zeros(4)))
        q_dot = np.concatenate((x_dot, rates.reshape(4, 4)[:, 0], rates.reshape(4, 4)[:, 1],
                                rates.reshape(4, 4)[:, 2], rates.reshape(4, 4)[:, 3]))

        def world_point(q, leg=leg, body=body):
            alpha, beta, gamma, spin = q[6:10], q[10:14], q[14:18], q[18:22]
            centre = wheel_centres(GEOMETRY, alpha, beta)[leg]
            local = centre + _wheel_orientation(alpha[leg] + beta[leg], gamma[leg],
                                                spin[leg]) @ body
            return q[:3] + rotation_matrix(*q[3:6]) @ local
        velocity_base = c.rotation.T @ central(world_point, q0, q_dot)
        np.testing.assert_allclose(kin.contact_frames[leg].T @ velocity_base, slip[leg],
                                   atol=1e-8)


def test_paper_model_misses_the_link_rotation():
    """exact=False (eq. 8-9) gives a different slip for a leg-rate command: the 9 mm/s
    kind of error docs/design.md (Conventions) reports for a half-wheelbase change."""
    c = Configuration.nominal(GEOMETRY)
    rates = np.zeros(16)
    rates[0], rates[1] = 0.1, -0.1
    exact = slip_velocity(GEOMETRY, c, np.zeros(6), rates)
    paper = slip_velocity(GEOMETRY, c, np.zeros(6), rates, exact=False)
    assert abs(exact[0, 0] - paper[0, 0]) < 1e-12  # alpha+beta constant: no link turn
    rates[1] = 0.0
    exact = slip_velocity(GEOMETRY, c, np.zeros(6), rates)
    paper = slip_velocity(GEOMETRY, c, np.zeros(6), rates, exact=False)
    assert abs(exact[0, 0] - paper[0, 0]) == pytest.approx(0.1 * GEOMETRY.wheel_radius)


def test_wheel_column_is_exactly_minus_r_t():
    c = random_configuration(GEOMETRY, np.random.default_rng(7))
    kin = leg_kinematics(GEOMETRY, c)
    jac = joint_jacobian(kin, GEOMETRY)
    for leg in range(4):
        np.testing.assert_allclose(jac[3 * leg:3 * leg + 3, 4 * leg + 3],
                                   [-GEOMETRY.wheel_radius, 0.0, 0.0], atol=1e-15)
    frames = contact_frames(kin.wheel_axes, c.normals)
    np.testing.assert_allclose(np.einsum('lij,lik->ljk', frames, frames),
                               np.tile(np.eye(3), (4, 1, 1)), atol=1e-12)
    np.testing.assert_allclose(steering_axes(c.alpha, c.beta) @ [0, 1, 0], 0.0)


@pytest.mark.parametrize('seed', SEEDS)
def test_leg_weight_forces_are_gradient_of_potential(seed):
    c = random_configuration(GEOMETRY, np.random.default_rng(seed))
    forces = leg_weight_forces(GEOMETRY, c).reshape(4, 4)
    g_base = c.rotation.T @ np.array([0.0, 0.0, -9.81])
    masses = (GEOMETRY.mass_link1, GEOMETRY.mass_link2, GEOMETRY.mass_wheel)

    def work(alpha, beta):
        return sum(m * (bodies @ g_base) for m, bodies in
                   zip(masses, body_centres(GEOMETRY, alpha, beta), strict=True))
    for joint in range(2):
        d = STEP * np.ones(4)
        plus = work(c.alpha + d * (joint == 0), c.beta + d * (joint == 1))
        minus = work(c.alpha - d * (joint == 0), c.beta - d * (joint == 1))
        np.testing.assert_allclose(forces[:, joint], (plus - minus) / (2 * STEP), atol=1e-6)
    np.testing.assert_allclose(forces[:, 2:], 0.0)
