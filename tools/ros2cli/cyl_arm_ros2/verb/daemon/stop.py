"""`ros2 daemon stop`: stop the daemon of this ROS domain if it is running."""

from cyl_arm_ros2.api import daemon


DESCRIPTION = 'Stop the daemon if it is running'


def add_arguments(parser):
    pass


def main(args):
    if not daemon.is_daemon_running():
        print('The daemon is not running')
        return 0
    if not daemon.shutdown_daemon():
        return f'The daemon did not stop within {daemon.STOP_TIMEOUT:g} s'
    print('The daemon has been stopped')
    return 0
