"""The arm as viewers see it: the URDF in the package's share, the drawn parts' poses, the
sim's `robot_description` (latched) and realtime `arm_markers`, and `arm_view`'s markers of
any joint_states, over DDS."""

import math
import os
import subprocess
import time
import xml.etree.ElementTree as ElementTree

from ament_index_python.packages import get_package_prefix
from ament_index_python.packages import get_package_share_directory
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray

from cyl_arm_model.dynamics import PlantParams
from cyl_arm_sim.arm_description import arm_urdf
from cyl_arm_sim.arm_description import EFFORT_LIMIT
from cyl_arm_sim.arm_description import MID_HEIGHT
from cyl_arm_sim.arm_description import part_poses
from cyl_arm_sim.scenarios import get_scenario


START_TIMEOUT = 60.0
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def installed_urdf():
    path = os.path.join(get_package_share_directory('cyl_arm_sim'), 'urdf', 'cyl_arm.urdf')
    with open(path) as stream:
        return stream.read()


def joints_of(urdf):
    root = ElementTree.fromstring(urdf)
    return {joint.get('name'): joint for joint in root.iter('joint')}


def vector(element, attribute):
    return np.array([float(v) for v in element.get(attribute).split()])


def test_the_shared_urdf_is_the_generated_one():
    assert installed_urdf() == arm_urdf()


def test_the_urdf_has_the_model_s_joints_masses_and_the_deployment_limits():
    urdf = installed_urdf()
    root = ElementTree.fromstring(urdf)
    joints = joints_of(urdf)
    kinds = {name: (j.get('type'), j.find('parent').get('link'), j.find('child').get('link'))
             for name, j in joints.items()}
    assert kinds == {'base_fixed': ('fixed', 'world', 'base_link'),
                     'theta1': ('revolute', 'base_link', 'column'),
                     'q2': ('prismatic', 'column', 'carriage'),
                     'q3': ('prismatic', 'carriage', 'radial_link')}
    assert list(vector(joints['theta1'].find('axis'), 'xyz')) == [0, 0, 1]
    assert list(vector(joints['q2'].find('axis'), 'xyz')) == [0, 0, 1]
    assert list(vector(joints['q3'].find('axis'), 'xyz')) == [1, 0, 0]
    plant = PlantParams()
    masses = {link.get('name'): float(link.find('inertial/mass').get('value'))
              for link in root.iter('link') if link.find('inertial') is not None}
    assert masses == {'column': plant.m1, 'carriage': plant.m2, 'radial_link': plant.m3}
    column = next(link for link in root.iter('link') if link.get('name') == 'column')
    assert float(column.find('inertial/inertia').get('izz')) == plant.I1
    efforts = tuple(float(joints[name].find('limit').get('effort'))
                    for name in ('theta1', 'q2', 'q3'))
    assert efforts == EFFORT_LIMIT == get_scenario('1khz_deploy').actuator_limit
    for name in ('theta1', 'q2', 'q3'):  # the reference's ±1 rad, ±1 m inside the strokes
        limit = joints[name].find('limit')
        assert float(limit.get('lower')) < -1.0 and float(limit.get('upper')) > 1.0
    assert ElementTree.fromstring(arm_urdf(PlantParams(m3=5.0))).find(
        "link[@name='radial_link']/inertial/mass").get('value') == '5.0'


def urdf_tool_position(urdf, q):
    """The radial link's origin by the URDF's chain: rotate θ1 about z, rise q2, reach q3."""
    joints = joints_of(urdf)
    theta, height, reach = q
    c, s = math.cos(theta), math.sin(theta)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    carriage = rotation @ (vector(joints['q2'].find('origin'), 'xyz')
                           + height * vector(joints['q2'].find('axis'), 'xyz'))
    return carriage + rotation @ (vector(joints['q3'].find('origin'), 'xyz')
                                  + reach * vector(joints['q3'].find('axis'), 'xyz'))


@pytest.mark.parametrize('q', [(0.0, 0.0, 0.0), (0.7, -0.4, 0.9), (-2.5, 1.1, -0.6)])
def test_the_drawn_tool_is_where_the_urdf_puts_the_radial_link(q):
    parts = {part.name: part for part in part_poses(q)}
    np.testing.assert_allclose(parts['tool'].centre, urdf_tool_position(arm_urdf(), q),
                               atol=1e-12)
    # the radial link is drawn from the axis to the tool, at the carriage's height
    np.testing.assert_allclose(np.array(parts['radial_link'].centre) * 2,
                               np.array(parts['tool'].centre) * [1, 1, 2], atol=1e-12)
    assert parts['carriage'].centre == (0.0, 0.0, MID_HEIGHT + q[1])
    assert all(part.yaw == q[0] for part in parts.values())


def test_a_realtime_sim_latches_its_urdf_and_publishes_the_arm_s_markers(
        processes, ros_context):
    namespace = '/arm_view_test'
    sim = processes.start([os.path.join(get_package_prefix('cyl_arm_sim'), 'lib',
                                        'cyl_arm_sim', 'sim'), '--ros-args',
                           '-r', f'__ns:={namespace}', '-p', 'scenario:=1khz', '-p', 'm3:=7.5'],
                          stdin=subprocess.DEVNULL)
    node = rclpy.create_node('viewer', namespace=namespace, context=ros_context)
    descriptions, markers = [], []
    node.create_subscription(String, 'robot_description', descriptions.append, LATCHED)
    node.create_subscription(MarkerArray, 'arm_markers', markers.append, 10)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    def stamps():
        return [m.markers[0].header.stamp.sec * 10**9 + m.markers[0].header.stamp.nanosec
                for m in markers]

    try:
        # the arm moves: the realtime sim runs, so a later marker is of a later state (the
        # first ones can all be of t = 0 while a loaded machine has not yet run a step)
        deadline = time.monotonic() + START_TIMEOUT
        while not (descriptions and len(markers) >= 3 and stamps()[-1] > stamps()[0]):
            assert sim.poll() is None, 'the sim exited'
            assert time.monotonic() < deadline, (
                f'{len(descriptions)} robot_description and {len(markers)} arm_markers '
                'messages arrived, waited for 1 and for 3 whose last is of a later state '
                f'than the first (stamps {stamps()[:3]} ... {stamps()[-1:]})')
            executor.spin_once(timeout_sec=0.05)
        assert descriptions[0].data == arm_urdf(PlantParams(m3=7.5))
        last = markers[-1].markers
        assert [m.type for m in last] == [Marker.CYLINDER, Marker.CUBE, Marker.CUBE,
                                          Marker.SPHERE]
        assert {m.header.frame_id for m in last} == {'world'}
        assert len({(m.ns, m.id) for m in last}) == 4  # each part replaces its last marker
        assert stamps() == sorted(stamps()), f'markers out of order: {stamps()}'
    finally:
        executor.shutdown()
        node.destroy_node()


def test_arm_view_draws_the_newest_state_of_any_joint_states(processes, ros_context):
    """A driver's JointState (other names, a gripper, another order) drawn by arm_view."""
    namespace = '/arm_view_driver'
    view = processes.start([os.path.join(get_package_prefix('cyl_arm_sim'), 'lib',
                                         'cyl_arm_sim', 'arm_view'), '--ros-args',
                            '-r', f'__ns:={namespace}',
                            '-p', 'joints:=[base_yaw, lift, reach]'], stdin=subprocess.DEVNULL)
    node = rclpy.create_node('driver', namespace=namespace, context=ros_context)
    states = node.create_publisher(JointState, 'joint_states', 10)
    markers = []
    node.create_subscription(MarkerArray, 'arm_markers', markers.append, 10)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    q = (0.4, -0.3, 0.8)
    state = JointState(name=['gripper', 'reach', 'base_yaw', 'lift'],
                       position=[0.01, q[2], q[0], q[1]], velocity=[0.0] * 4)
    state.header.stamp.sec = 1_766_300_000
    try:
        deadline = time.monotonic() + START_TIMEOUT
        while not markers:
            assert view.poll() is None, 'arm_view exited'
            assert time.monotonic() < deadline, 'no arm_markers came from arm_view'
            states.publish(state)  # again until drawn: the first may precede the match
            executor.spin_once(timeout_sec=0.05)
        tool = markers[-1].markers[3]
        expected = {p.name: p for p in part_poses(q)}['tool'].centre
        assert (tool.pose.position.x, tool.pose.position.y, tool.pose.position.z) == expected
        assert tool.header.stamp.sec == 1_766_300_000
    finally:
        executor.shutdown()
        node.destroy_node()
