"""The realtime loop of `realtime_check`, over ROS: a `sim` (realtime) + `smc --params-file`
worker, reset once connected, its topics recorded into a bag; the states are read back from
the bag, so the check reports what the bag holds."""

import time

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from cyl_arm_bag import BagReader
from cyl_arm_bag import BagWriter
from cyl_arm_ga.workers.processes import Worker
from cyl_arm_ga.workers.recording import WorkerTap
from cyl_arm_interface.topics import answered_stamp
from cyl_arm_interface.topics import COMMANDS
from cyl_arm_interface.topics import EPISODE_KEY
from cyl_arm_interface.topics import JOINT_STATES
from cyl_arm_interface.topics import loop_wired
from cyl_arm_interface.topics import match_counts
from cyl_arm_interface.topics import REASON_KEY
from cyl_arm_interface.topics import SIM_RESET
from cyl_arm_interface.topics import SIM_STATUS
from cyl_arm_interface.topics import SMC_STATUS
from cyl_arm_interface.topics import STATUS_KEY
from cyl_arm_interface.topics import STATUS_QOS
from cyl_arm_interface.topics import STATUS_READER_QOS
from cyl_arm_interface.topics import STEP_KEY
from cyl_arm_sim.simulator import DIVERGED
from cyl_arm_sim.simulator import READY


START_TIMEOUT = 60.0  # s: the first start compiles the numba kernels if not cached
TAIL = 1.0            # s of wall time past the duration (the sim keeps the wall clock)


def _values(status):
    return {kv.key: kv.value for kv in status.values}


class _Loop:
    def __init__(self, namespace, scenario, params_file, context):
        self.ns = namespace.rstrip('/')
        self.node = rclpy.create_node('realtime_check', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.reset_client = self.node.create_client(Trigger, f'{self.ns}/{SIM_RESET}')
        self.statuses = []
        self.node.create_subscription(DiagnosticStatus, f'{self.ns}/{SIM_STATUS}',
                                      self.statuses.append, STATUS_READER_QOS)
        # What the sim and the smc last said they are matched with (their latest status),
        # and the sim's episode then (a status at a match change repeats it).
        self.matched = {}
        self.episode_seen = -1
        for topic in (SIM_STATUS, SMC_STATUS):
            self.node.create_subscription(DiagnosticStatus, f'{self.ns}/{topic}',
                                          self._latest_status, STATUS_QOS)
        self.worker = Worker(namespace, scenario.name, mode='realtime',
                             params_file=params_file).start()

    def spin_until(self, condition, timeout):
        deadline = time.monotonic() + timeout
        while not condition() and time.monotonic() < deadline:
            if not self.worker.alive():
                raise RuntimeError(f'the sim or smc of {self.ns} exited')
            self.executor.spin_once(timeout_sec=0.05)
        return condition()

    def _latest_status(self, msg):
        self.matched.update(match_counts(msg))
        episode = _values(msg).get(EPISODE_KEY, '')
        if episode.isdigit():
            self.episode_seen = max(self.episode_seen, int(episode))

    def connected(self):
        """The reset is served and the sim and the smc each say they see the other."""
        return (self.reset_client.service_is_ready()
                and loop_wired(self.matched))

    def reset(self):
        """Reset the sim; returns the number of the episode it started, as `sim/status`
        announces it (the status of step 0 that the reset publishes)."""
        before = max(self.announced(), self.episode_seen)
        future = self.reset_client.call_async(Trigger.Request())
        if not self.spin_until(lambda: future.done() and self.announced() > before,
                               START_TIMEOUT):
            raise RuntimeError(f'{self.ns}/{SIM_RESET} did not answer, or {self.ns}/'
                               f'{SIM_STATUS} announced no new episode')
        if not future.result().success:
            raise RuntimeError(f'{self.ns}/sim refused the reset: {future.result().message}')
        return self.announced()

    def announced(self):
        """The newest episode a reset's status announced (-1: none yet)."""
        return max((int(values[EPISODE_KEY]) for values in map(_values, self.statuses)
                    if values.get(STEP_KEY) == '0' and values.get(STATUS_KEY) == READY),
                   default=-1)

    def divergence(self, episode):
        for values in map(_values, self.statuses):
            if values.get(EPISODE_KEY) == str(episode) and values.get(STATUS_KEY) == DIVERGED:
                return values.get(REASON_KEY, DIVERGED)
        return ''

    def close(self):
        self.worker.stop()
        self.executor.shutdown()
        self.node.destroy_node()


def states_from_bag(path, namespace):
    """(stamps ns, positions, efforts, {command values: stamp answered}) of the last episode
    in the bag (from its last stamp 0: the reset's initial state)."""
    ns = namespace.rstrip('/')
    stamps, positions, efforts, answers = [], [], [], {}
    for message in BagReader(path).messages([f'{ns}/{JOINT_STATES}',
                                             f'{ns}/{COMMANDS}']):
        if message.topic.endswith('/commands'):
            command = deserialize_message(message.data, Float64MultiArray)
            stamp = answered_stamp(command)
            if stamp is not None:
                answers[tuple(command.data)] = stamp
            continue
        state = deserialize_message(message.data, JointState)
        stamp = state.header.stamp.sec * 1_000_000_000 + state.header.stamp.nanosec
        if stamp == 0:
            stamps, positions, efforts = [], [], []
        stamps.append(stamp)
        positions.append(list(state.position))
        efforts.append(tuple(state.effort))
    return (np.array(stamps, dtype=np.int64), np.array(positions).reshape(-1, 3), efforts,
            answers)


def run_loop(params_file, scenario, duration, bag_path, namespace):
    """Run the loop for `duration` s after a reset; returns (stamps, positions, efforts,
    command answers, divergence reason, wall time), read back from the bag."""
    context = rclpy.Context()
    rclpy.init(context=context)
    loop, tap = None, None
    bag = BagWriter(bag_path, flush_interval=1.0,
                    custom_data={'cyl_arm.realtime_check': params_file})
    try:
        loop = _Loop(namespace, scenario, params_file, context)
        if not loop.spin_until(loop.connected, START_TIMEOUT):
            raise RuntimeError(f'the sim and smc of {namespace} did not connect within '
                               f'{START_TIMEOUT:g} s')
        tap = WorkerTap(context, bag, [namespace])
        tap.open(loop.executor.spin_once, loop.node.get_logger(), threaded=True)
        started = time.monotonic()
        episode = loop.reset()
        loop.spin_until(lambda: loop.divergence(episode), duration + TAIL)
        reason, wall = loop.divergence(episode), time.monotonic() - started
    finally:
        if tap is not None:
            tap.close()
        bag.close()
        if loop is not None:
            loop.close()
        rclpy.try_shutdown(context=context)
    return (*states_from_bag(bag_path, namespace), reason, wall)
