from setuptools import find_packages, setup

package_name = 'hylos_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Hylos posture suite maintainers',
    maintainer_email='hylos@example.com',
    description='Node machinery shared by the Hylos control nodes and the sim bridge.',
    license='Apache-2.0',
)
