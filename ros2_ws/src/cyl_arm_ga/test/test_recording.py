"""The WorkerTap starts recording only once both halves of every match are made: it sees each
worker topic's writer, and each writer says (in sim/status or smc/status) that it sees as
many readers as the tap's graph holds, the tap's own among them. A reader that sees a writer
says nothing of the writer seeing it, and a volatile reader gets only what is written after
the writer knows it (a recording that trusted its own side held 3 of an episode's 251 states
on a starved machine)."""

import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
import pytest
import rclpy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from cyl_arm_bag import BagWriter
from cyl_arm_ga.workers.processes import Worker
from cyl_arm_ga.workers.recording import WORKER_TOPICS
from cyl_arm_ga.workers.recording import WorkerTap
from cyl_arm_interface.topics import COMMANDS
from cyl_arm_interface.topics import JOINT_STATES
from cyl_arm_interface.topics import READERS_IN_STATUS
from cyl_arm_interface.topics import SIM_STATUS
from cyl_arm_interface.topics import SMC_STATUS
from cyl_arm_interface.topics import STATUS_QOS


START_TIMEOUT = 60.0  # s: the first start after a build compiles the numba kernels


class Warnings:
    """A logger that keeps what it is told to warn."""

    def __init__(self):
        self.texts = []

    def warning(self, text):
        self.texts.append(text)


def sleep_spin(timeout_sec):
    """What the tap's caller would spin; here there is no executor to serve."""
    time.sleep(timeout_sec)


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_a_tap_on_a_real_worker_opens_once_its_writers_see_it(ros_context, tmp_path, mode):
    """Both nodes count the readers of everything the tap records, in both modes: the tap
    opens without a warning, and then every writer's count includes the tap's reader."""
    namespace = f'/tap_{mode}'
    worker = Worker(namespace, '1khz_quick', mode=mode).start()
    bag = BagWriter(tmp_path / 'bag')
    tap = WorkerTap(ros_context, bag, [namespace])
    logger = Warnings()
    try:
        tap.open(sleep_spin, logger, timeout=START_TIMEOUT)
        assert worker.alive(), 'the sim or the smc exited'
        assert logger.texts == [], logger.texts
        assert tap.unseen() == []
        for status, key in READERS_IN_STATUS.values():
            count = tap._counts[f'{namespace}/{status}'][key]
            assert count >= 1, f'{namespace}/{status} says {key} {count}'
    finally:
        tap.close()
        bag.close()
        worker.stop()


def test_a_tap_waits_for_writers_that_do_not_see_it_and_names_them(ros_context, tmp_path):
    """A worker whose statuses say its writers see no reader: the tap sees every writer at
    once, yet waits its whole timeout and names each topic whose first messages it may miss.
    Saying one reader each (the tap alone, as far as this process's graph knows): the loop's
    two topics are still named, since a worker's own reader of them (its smc of the states,
    its sim of the commands) must be counted too, and sim/status, which the tap reads twice
    (to record it and for the counts). The same worker saying its writers see the
    tap and more: the tap opens without a word."""
    namespace = '/tap_fake'
    writers_context = rclpy.Context()
    rclpy.init(context=writers_context)
    node = rclpy.create_node('fake_worker', namespace=namespace, context=writers_context)
    publishers = [node.create_publisher(message_class, name, STATUS_QOS)
                  for name, message_class in WORKER_TOPICS.items() if name != SIM_STATUS]
    statuses = {name: node.create_publisher(DiagnosticStatus, name, STATUS_QOS)
                for name in (SIM_STATUS, SMC_STATUS)}

    def say_readers(count):
        for name, publisher in statuses.items():
            publisher.publish(DiagnosticStatus(name=name, values=[
                KeyValue(key=key, value=str(count))
                for status, key in READERS_IN_STATUS.values() if status == name]))
    bags = []
    try:
        say_readers(0)
        every_topic = [f'{namespace}/{topic}' for topic in READERS_IN_STATUS]
        loop_topics = [f'{namespace}/{topic}' for topic in (JOINT_STATES, COMMANDS,
                                                            SIM_STATUS)]
        for count, named in ((0, every_topic), (1, loop_topics), (100, [])):
            say_readers(count)
            bags.append(BagWriter(tmp_path / f'bag_{count}'))
            tap = WorkerTap(ros_context, bags[-1], [namespace])
            logger = Warnings()
            try:
                tap.open(sleep_spin, logger, timeout=3.0)
            finally:
                tap.close()
            if named:
                assert len(logger.texts) == 1, logger.texts
                listed = logger.texts[0].split('the writers of ')[1].split(' did not say')[0]
                assert sorted(listed.split(', ')) == sorted(named), logger.texts[0]
                assert 'did not say they see the recorder within 3 s' in logger.texts[0]
            else:
                assert logger.texts == [], logger.texts
    finally:
        for bag in bags:
            bag.close()
        del publishers
        node.destroy_node()
        rclpy.try_shutdown(context=writers_context)


class FakeLoop:
    """A worker's writers in a context of their own (reliable, volatile, deep), and
    statuses saying every writer sees plenty of readers."""

    def __init__(self, namespace):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('fake_loop', namespace=namespace, context=self.context)
        deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.writers = {name: self.node.create_publisher(message_class, name, deep)
                        for name, message_class in WORKER_TOPICS.items() if name != SIM_STATUS}
        self.states, self.commands = self.writers[JOINT_STATES], self.writers[COMMANDS]
        for name in (SIM_STATUS, SMC_STATUS):
            self.node.create_publisher(DiagnosticStatus, name, STATUS_QOS).publish(
                DiagnosticStatus(name=name, values=[
                    KeyValue(key=key, value='100')
                    for status, key in READERS_IN_STATUS.values() if status == name]))

    def publish(self, states, commands):
        for i in range(states):
            self.states.publish(JointState(position=[float(i)] * 3))
        for i in range(commands):
            self.commands.publish(Float64MultiArray(data=[float(i)] * 3))

    def close(self):
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def test_a_tap_drains_until_every_recorded_command_has_its_state(ros_context, tmp_path,
                                                                 wait_until):
    """States that arrive after their commands, later than the quiet period (as a reliable
    writer's resend after a starved reader dropped them): the drain waits for them; states
    that never come end the drain at its limit with a warning naming the topic."""
    namespace = '/tap_answers'
    loop = FakeLoop(namespace)
    bag = BagWriter(tmp_path / 'bag')
    tap = WorkerTap(ros_context, bag, [namespace])
    logger = Warnings()
    late = threading.Timer(1.0, loop.publish, args=(6, 0))
    try:
        tap.open(sleep_spin, logger, timeout=START_TIMEOUT)
        assert wait_until(lambda: loop.states.get_subscription_count()
                          and loop.commands.get_subscription_count(), 15), (
            'the fake loop never saw the tap')
        loop.publish(4, 10)
        late.start()
        tap.drain_until_quiet(quiet=0.3, limit=15.0)
        states, commands = f'{namespace}/{JOINT_STATES}', f'{namespace}/{COMMANDS}'
        assert (tap.recorded[states], tap.recorded[commands]) == (10, 10)
        assert logger.texts == [], logger.texts
        loop.publish(0, 3)  # commands whose states never come
        began = time.monotonic()
        tap.drain_until_quiet(quiet=0.3, limit=1.0)
        assert time.monotonic() - began >= 1.0
        assert tap.recorded[commands] == 13
        assert len(logger.texts) == 1 and states in logger.texts[0], logger.texts
        assert 'after 1 s; the bag misses them' in logger.texts[0]
    finally:
        late.cancel()
        tap.close()
        bag.close()
        loop.close()
