"""A WorkerPool counts an attached worker ready only when the sim and the smc each say they
see the other (sim/status, smc/status), not when its own graph shows both: on other hosts the
worker's two nodes can find each other a DDS announcement period after the optimizer finds
them, and a first episode would then stall at step 0 (as test_hosts can under CPU load)."""

from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from cyl_arm_ga.workers.pool import NoWorkers
from cyl_arm_ga.workers.pool import WorkerPool
from cyl_arm_ga.workers.processes import executable
from cyl_arm_interface.topics import COMMAND_QOS
from cyl_arm_interface.topics import COMMAND_READERS_KEY
from cyl_arm_interface.topics import COMMANDS
from cyl_arm_interface.topics import JOINT_STATES
from cyl_arm_interface.topics import SMC_NODE
from cyl_arm_interface.topics import SMC_STATUS
from cyl_arm_interface.topics import STATE_QOS
from cyl_arm_interface.topics import STATE_WRITERS_KEY
from cyl_arm_interface.topics import STATUS_QOS
from cyl_arm_sim.scenarios import get_scenario


START_TIMEOUT = 60.0  # s: the first start after a build compiles the numba kernels
NAMESPACE = '/pool_test_w1'


@pytest.fixture
def fake_smc():
    """A node named like the smc in the worker's namespace: its parameter services, a
    command writer and a state reader, and an smc/status that says what it is told to."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(SMC_NODE, namespace=NAMESPACE, context=context)
    node.create_publisher(Float64MultiArray, COMMANDS, COMMAND_QOS)
    node.create_subscription(JointState, JOINT_STATES, lambda msg: None, STATE_QOS['lockstep'])
    status = node.create_publisher(DiagnosticStatus, SMC_STATUS, STATUS_QOS)

    def say(count):
        status.publish(DiagnosticStatus(name=f'{NAMESPACE}/{SMC_NODE}', values=[
            KeyValue(key=key, value=str(count))
            for key in (STATE_WRITERS_KEY, COMMAND_READERS_KEY)]))
    yield say
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def test_an_attached_worker_is_ready_only_when_its_smc_says_it_sees_the_sim(
        processes, ros_context, fake_smc):
    processes.start([executable('cyl_arm_sim', 'sim'), '--ros-args', '-r',
                     f'__ns:={NAMESPACE}', '-p', 'mode:=lockstep', '-p', 'autostart:=false',
                     '-p', 'scenario:=1khz_quick'])
    node = rclpy.create_node('pool_test', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    pools = []

    def pool():
        pools.append(WorkerPool(node, executor, get_scenario('1khz_quick'), [NAMESPACE],
                                spawn=False))
        return pools[-1]
    try:
        fake_smc(1)
        pool().wait_ready(timeout=START_TIMEOUT)  # the sim is up and sees the fake smc
        fake_smc(0)
        waiting = pool()
        with pytest.raises(NoWorkers, match='are not connected'):
            waiting.wait_ready(timeout=3.0)
        fake_smc(1)
        waiting.wait_ready(timeout=START_TIMEOUT)
    finally:
        for each in pools:
            each.close()
        executor.shutdown()
        node.destroy_node()
