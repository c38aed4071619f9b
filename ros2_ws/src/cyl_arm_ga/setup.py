from setuptools import find_packages
from setuptools import setup


package_name = 'cyl_arm_ga'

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
    description='GA tuning of the SMC gains: episodes over ROS and in process, the optimizer.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'optimizer = cyl_arm_ga.commands.optimizer_node:main',
            'evaluate = cyl_arm_ga.commands.evaluate:main',
            'compare = cyl_arm_ga.commands.compare:main',
            'worker = cyl_arm_ga.commands.worker:main',
            'pair = cyl_arm_ga.commands.pair:main',
            'realtime_check = cyl_arm_ga.commands.realtime_check:main',
        ],
    },
)
