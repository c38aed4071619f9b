from glob import glob

from setuptools import find_packages
from setuptools import setup


package_name = 'cyl_arm_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='cyl_arm maintainers',
    maintainer_email='maintainers@cyl-arm.dev',
    description='The plant: the 3-DOF cylindrical (RPP) arm integrated in sampled time, its '
                'scenarios and its simulator node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim = cyl_arm_sim.sim_node:main',
            'arm_view = cyl_arm_sim.arm_view_node:main',
        ],
    },
)
