"""The message type of a topic, looked up in the graph as ros2topic does it, and the argument
types the topic verbs share (with ros2topic.api's error texts)."""

import argparse
import time

import rclpy
from rclpy.exceptions import InvalidTopicNameException
from rclpy.expand_topic_name import expand_topic_name
from rclpy.validate_full_topic_name import validate_full_topic_name

from cyl_arm_ros2.api.message import get_message
from cyl_arm_ros2.api.node import ask_daemon_first
from cyl_arm_ros2.api.node import topic_names_and_types


def _message_class(node, topic_name):
    try:
        expanded = expand_topic_name(topic_name, node.get_name(), node.get_namespace())
    except ValueError as error:
        raise RuntimeError(error) from None
    try:
        validate_full_topic_name(expanded)
    except InvalidTopicNameException as error:
        raise RuntimeError(error) from None
    for name, types in topic_names_and_types(node, include_hidden=True):
        if name == expanded:
            if len(types) > 1:
                raise RuntimeError(
                    f"Cannot echo topic '{topic_name}', as it contains more than one type: "
                    f"[{', '.join(types)}]")
            message_type = types[0]
            break
    else:
        return None
    try:
        return get_message(message_type)
    except (AttributeError, ModuleNotFoundError, ValueError):
        raise RuntimeError(f"The message type '{message_type}' is invalid") from None


def message_class(args, node, topic_name, timeout, *, blocking=False):
    """The class of the messages on `topic_name`, None if it is not in the graph.

    Polls the daemon's graph, then the graph of the command's own `node`, for up to
    `timeout` seconds, then warns as ros2topic does; `blocking` then keeps polling (on
    `node`) until the topic appears (or the command is interrupted).
    """
    found = ask_daemon_first(args, node, lambda n: _message_class(n, topic_name), timeout)
    if found:
        return found
    print(f'WARNING: topic [{topic_name}] does not appear to be published yet')
    while blocking and rclpy.ok():
        found = _message_class(node, topic_name)
        if found:
            return found
        time.sleep(0.1)
    return None


def unsigned_int(text):
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError('value must be non-negative integer')
    return value


def positive_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError('Expects a floating point number') from None
    if value <= 0.0:
        raise argparse.ArgumentTypeError('Value must be positive')
    return value
