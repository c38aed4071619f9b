"""How the nodes run and spin: the executor is chosen here, once for all of them.

The default is rclpy's experimental EventsExecutor: a lockstep step costs less with it than
with the SingleThreadedExecutor (bench/README.md, figure 3). In this Jazzy build its own
`spin()` executes no callback at all (no subscription, timer or service: parameter calls
would never be answered) and ignores shutdown, while `spin_once()` works,
services included, so it is driven here by a `spin_once()` loop. CYL_ARM_EXECUTOR=single
selects the SingleThreadedExecutor (what `rclpy.spin` uses), as does an rclpy without the
EventsExecutor.
"""

import os
import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.executors import SingleThreadedExecutor


# s: the longest an EventsExecutor spin_once() waits before the loop checks for shutdown.
EVENTS_POLL = 0.1


def make_executor(context=None):
    if os.environ.get('CYL_ARM_EXECUTOR', 'events') == 'events':
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor(context=context)
        except ImportError:
            pass
    return SingleThreadedExecutor(context=context)


def spin(*nodes):
    """Spin `nodes` (of one context) on one executor until the context shuts down."""
    executor = make_executor(nodes[0].context)
    for node in nodes:
        executor.add_node(node)
    try:
        if isinstance(executor, SingleThreadedExecutor):
            executor.spin()
        else:
            while nodes[0].context.ok():
                executor.spin_once(timeout_sec=EVENTS_POLL)
    finally:
        for node in nodes:
            executor.remove_node(node)
        executor.shutdown()


def run_node(name, make_node, args=None, hint=''):
    """The `main()` of a node executable: init, make the node, spin it until Ctrl-C or
    shutdown. Bad arguments or initial parameter values (-p, --params-file) end it with a
    message that says which and exit status 1; `hint` is added to the parameter message."""
    run_nodes(name, (make_node,), args, hint)


def run_nodes(name, makers, args=None, hint=''):
    """run_node for several nodes in one process, made in order, spun on one executor."""
    try:
        rclpy.init(args=args)
    except RuntimeError as error:  # rcl could not parse the arguments (e.g. --params-file)
        print(f'{name}: invalid arguments: {error}', file=sys.stderr)
        sys.exit(1)
    nodes = []
    try:
        for make_node in makers:
            nodes.append(make_node())
        spin(*nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as error:
        if len(nodes) < len(makers) and not rclpy.ok():
            return  # Ctrl-C or SIGTERM while a node was being made (see below)
        print(f'{name}: invalid parameters{hint}: {error}', file=sys.stderr)
        sys.exit(1)
    except Exception:
        # Ctrl-C or SIGTERM while a node was being made (the smc loads its compiled law
        # then): rclpy's handler shut the context down, so what the node creates next fails.
        # That is a stop as asked, not an error to print a traceback for.
        if len(nodes) < len(makers) and not rclpy.ok():
            return
        raise
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
