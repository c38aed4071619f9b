from setuptools import find_packages
from setuptools import setup


package_name = 'cyl_arm_interface'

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
    maintainer='cyl_arm maintainers',
    maintainer_email='maintainers@cyl-arm.dev',
    description='The ROS interface every cyl_arm node and tool stands on: names, QoS, status '
                'formats, the wire format, the node runner.',
    license='Apache-2.0',
)
