"""run_node, the main() of every node: a stop asked for while the node is being made (Ctrl-C
or SIGTERM: rclpy's handler shuts the context down, so what the node creates next fails)
ends quietly; any other failure of the node's making is still raised."""

import pytest
import rclpy
from std_msgs.msg import String

from cyl_arm_interface.spin import run_node


pytestmark = pytest.mark.ros  # nodes in rclpy's default context


def test_a_stop_while_the_node_is_being_made_ends_quietly():
    def make_node():
        node = rclpy.create_node('spin_test_stopped')
        rclpy.shutdown()  # what rclpy's signal handler does on Ctrl-C or SIGTERM
        node.create_publisher(String, 'never', 10)
        return node
    run_node('spin_test', make_node, args=[])  # no exception, no exit
    assert not rclpy.ok()


def test_another_failure_of_the_node_s_making_is_raised():
    def make_node():
        raise RuntimeError('a broken node')
    with pytest.raises(RuntimeError, match='a broken node'):
        run_node('spin_test', make_node, args=[])
    assert not rclpy.ok()  # and rclpy is shut down all the same
