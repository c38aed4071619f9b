"""The `smc` node: a sliding-mode controller over ROS 2, commanding from its start.

Its topics, parameters and behaviour are cyl_arm_smc.smc_control's; `smc_managed`
(cyl_arm_smc.managed_smc_node) is the same controller as a lifecycle node, which commands
only once configured and activated. Time is the JointState stamp counted from the first
state answered, so the node works in lockstep and in realtime, with the sim's simulated time
and with an arm's system-clock stamps.
"""

import sys

from rclpy.node import Node

from cyl_arm_interface.spin import run_node
from cyl_arm_interface.topics import SMC_NODE
from cyl_arm_smc.smc_control import SmcControl


class SmcNode(SmcControl, Node):
    def __init__(self, **kwargs):
        Node.__init__(self, SMC_NODE, **kwargs)
        self.init_control()
        self.build_controller()  # ValueError: the start's parameters are invalid
        self.load_law()
        self.create_control_interfaces()
        self.start_commanding()
        self.log_controller()


def params_files_hint():
    files = [sys.argv[i + 1] for i, arg in enumerate(sys.argv[:-1]) if arg == '--params-file']
    return f" (from {', '.join(files)})" if files else ''


def main(args=None):
    run_node('smc', SmcNode, args, hint=params_files_hint())
