from glob import glob

from setuptools import find_packages
from setuptools import setup


package_name = 'cyl_arm_smc'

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
    maintainer='cyl_arm maintainers',
    maintainer_email='maintainers@cyl-arm.dev',
    description='Sliding-mode control laws (SMC, boundary layer, Fuzzy-SMC) and the SMC node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'smc = cyl_arm_smc.smc_node:main',
            'smc_managed = cyl_arm_smc.managed_smc_node:main',
        ],
    },
)
