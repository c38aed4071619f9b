"""`ros2 daemon status`: whether the daemon of this ROS domain is running."""

from cyl_arm_ros2.api import daemon


DESCRIPTION = 'Output the status of the daemon'


def add_arguments(parser):
    pass


def main(args):
    print('The daemon is running' if daemon.is_daemon_running() else 'The daemon is not running')
    return 0
