"""`ros2 daemon start`: start the daemon of this ROS domain if it is not running."""

from cyl_arm_ros2.api import daemon


DESCRIPTION = 'Start the daemon if it isn\'t running'


def add_arguments(parser):
    pass


def main(args):
    state = daemon.daemon_state()
    if state == 'running':
        print('The daemon is already running')
        return 0
    if state == 'foreign':
        return (f'Port {daemon.daemon_port()} is held by something other than a daemon '
                f'for this domain ({daemon.daemon_key()})')
    if not daemon.spawn_daemon(wait=True):
        return f'The daemon did not answer within {daemon.START_TIMEOUT:g} s'
    print('The daemon has been started')
    return 0
