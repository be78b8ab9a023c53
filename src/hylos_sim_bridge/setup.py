from glob import glob

from setuptools import find_packages, setup

package_name = 'hylos_sim_bridge'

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
    description='PyBullet simulation of the Hylos rover behind the hardware topics.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_bridge = hylos_sim_bridge.sim_bridge:main',
        ],
    },
)
