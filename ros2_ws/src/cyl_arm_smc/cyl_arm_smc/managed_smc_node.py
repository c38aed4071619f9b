"""The `smc_managed` node: the `smc` controller as a managed (lifecycle) node, as
ros2_control's controllers are.

    ros2 run cyl_arm_smc smc_managed --ros-args --params-file best_gains.yaml
    ros2 lifecycle set /smc configure     # checks the parameters, creates the topics
    ros2 lifecycle set /smc activate      # commands from the next state on, its t = 0
    ros2 lifecycle set /smc deactivate    # publishes zero effort once, commands no more

Unconfigured, the node has its parameters and lifecycle services only; `configure` builds
the controller from the parameters and fails, with the reason logged, if they are invalid
(the node stays unconfigured, so they can be set right and configure tried again).
Inactive, it subscribes `joint_states` and answers nothing. Its topics, parameters and the
control step are cyl_arm_smc.smc_control's, the same as `smc`'s.
"""

from rclpy.lifecycle import LifecycleNode
from rclpy.lifecycle import TransitionCallbackReturn

from cyl_arm_interface.spin import run_node
from cyl_arm_interface.topics import SMC_NODE
from cyl_arm_smc.smc_control import SmcControl
from cyl_arm_smc.smc_node import params_files_hint


class ManagedSmcNode(SmcControl, LifecycleNode):
    def __init__(self, **kwargs):
        LifecycleNode.__init__(self, SMC_NODE, **kwargs)
        self.init_control()

    def on_configure(self, state):
        try:
            self.build_controller()
        except (ValueError, TypeError, KeyError) as error:
            self.controller = None
            self.get_logger().error(f'configure failed: invalid parameters: {error}')
            return TransitionCallbackReturn.FAILURE
        self.load_law()
        self.create_control_interfaces()
        self.log_controller()
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        self.start_commanding()
        self.get_logger().info('active: commanding from the next joint state (t = 0)')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state):
        self.stop_commanding()
        self.get_logger().info('inactive: published zero effort; commanding no more')
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state):
        self.destroy_control_interfaces()
        self.controller = None
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state):
        if self.commanding:
            self.stop_commanding()
        if self.command_publisher is not None:
            self.destroy_control_interfaces()
        self.controller = None
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state):
        if self.command_publisher is not None:
            if self.commanding:
                self.stop_commanding()
            self.destroy_control_interfaces()
        self.controller = None
        return TransitionCallbackReturn.SUCCESS


def main(args=None):
    run_node('smc_managed', ManagedSmcNode, args, hint=params_files_hint())
