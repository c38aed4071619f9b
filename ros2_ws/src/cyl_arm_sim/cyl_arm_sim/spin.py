"""How the nodes run and spin: the executor is chosen here, once for all of them.

The default is rclpy's experimental EventsExecutor: a lockstep step costs less with it than
with the SingleThreadedExecutor (bench/README.md, figure 3). In this Jazzy build its own
`spin()` executes no callback at all (no subscription, timer or service: hence the earlier
"parameter calls are never answered") and ignores shutdown, while `spin_once()` works,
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


def spin(node):
    executor = make_executor(node.context)
    executor.add_node(node)
    try:
        if isinstance(executor, SingleThreadedExecutor):
            executor.spin()
        else:
            while node.context.ok():
                executor.spin_once(timeout_sec=EVENTS_POLL)
    finally:
        executor.remove_node(node)
        executor.shutdown()


def run_node(name, make_node, args=None, hint=''):
    """The `main()` of a node executable: init, make the node, spin it until Ctrl-C or
    shutdown. Bad arguments or initial parameter values (-p, --params-file) end it with a
    message that says which and exit status 1; `hint` is added to the parameter message."""
    try:
        rclpy.init(args=args)
    except RuntimeError as error:  # rcl could not parse the arguments (e.g. --params-file)
        print(f'{name}: invalid arguments: {error}', file=sys.stderr)
        sys.exit(1)
    node = None
    try:
        node = make_node()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as error:
        if node is None and not rclpy.ok():
            return  # Ctrl-C or SIGTERM while the node was being made (see below)
        print(f'{name}: invalid parameters{hint}: {error}', file=sys.stderr)
        sys.exit(1)
    except Exception:
        # Ctrl-C or SIGTERM while the node was being made (the smc loads its compiled law
        # then): rclpy's handler shut the context down, so what the node creates next fails.
        # That is a stop as asked, not an error to print a traceback for.
        if node is None and not rclpy.ok():
            return
        raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
