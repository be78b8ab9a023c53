from glob import glob

from setuptools import find_packages, setup

package_name = 'hylos_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/scenarios', glob('config/scenarios/*')),
        ('share/' + package_name + '/config/campaigns', glob('config/campaigns/*')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/config/foxglove', glob('config/foxglove/*.json')),
        ('share/' + package_name + '/config/rviz', glob('config/rviz/*.rviz')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Hylos posture suite maintainers',
    maintainer_email='hylos@example.com',
    description='Parameters, launch files and the scenario runner of the Hylos posture suite.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'run_scenario = hylos_bringup.run_scenario:main',
            'campaign = hylos_bringup.campaign:main',
            'compare = hylos_bringup.compare:main',
            'publish_path = hylos_bringup.publish_path:main',
            'live_view = hylos_bringup.live_view:main',
        ],
    },
)
