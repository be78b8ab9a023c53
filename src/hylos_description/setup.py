from setuptools import find_packages, setup

package_name = 'hylos_description'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', ['config/hylos.yaml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Hylos posture suite maintainers',
    maintainer_email='hylos@example.com',
    description='The Hylos rover: hylos.yaml, the Geometry loader, frames and the URDF.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'generate_urdf = hylos_description.urdf:main',
        ],
    },
)
