from glob import glob

from setuptools import find_packages, setup

package_name = 'hylos_posture'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Hylos posture suite maintainers',
    maintainer_email='hylos@example.com',
    description='Kinetostatic model and posture control nodes of the Hylos wheeled-legged rover.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'model_report = hylos_posture.model_report:main',
            'state_estimator = hylos_posture.nodes.state_estimator:main',
            'posture_controller = hylos_posture.nodes.posture_controller:main',
            'trajectory_controller = hylos_posture.nodes.trajectory_controller:main',
            'inverse_velocity_solver = hylos_posture.nodes.inverse_velocity_solver:main',
            'suite = hylos_posture.nodes.suite:main',
        ],
    },
)
