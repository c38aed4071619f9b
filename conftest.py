"""Test-session settings shared by every test directory.

Each pytest session gets a ROS domain of its own, reserved as ROS's own tests reserve one
(`domain_coordinator`: an ID in 1..100, held by a lock while the session runs), and
discovery stays on localhost, so concurrent sessions (and CI next to a developer) never
see each other's nodes. An exported ROS_DOMAIN_ID is used when it is free under the same
lock. The `ros2` daemons the session started in its domains are stopped at its end.
"""

import contextlib
import faulthandler
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import domain_coordinator
import pytest


DAEMON_BASE_PORT = 11511  # ros2cli's daemon listens on 11511 + ROS_DOMAIN_ID
_reservations = contextlib.ExitStack()
_reserved = []


def _daemon_listening(domain):
    with socket.socket() as probe:
        return probe.connect_ex(('127.0.0.1', DAEMON_BASE_PORT + domain)) == 0


def reserve_domain(preferred=None):
    """A ROS domain ID (1..100, or `preferred` if free) held until the session ends.

    A domain whose `ros2` daemon port is taken is in use by someone who did not take the
    lock (a developer's shell): it is passed over.
    """
    candidates = iter([d for d in ([preferred] if preferred is not None else [])
                       + list(range(1, 101)) if not _daemon_listening(d)])
    domain = _reservations.enter_context(
        domain_coordinator.domain_id(selector=lambda: next(candidates)))
    _reserved.append(domain)
    return domain


def _exported_domain():
    text = os.environ.get('ROS_DOMAIN_ID', '')
    return int(text) if text.isdigit() else None


# Set before any test module imports rclpy: the middleware reads these at context init.
os.environ['ROS_DOMAIN_ID'] = str(reserve_domain(_exported_domain()))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')


def pytest_report_header(config):
    return f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} (reserved by domain_coordinator)"


# Many times the suite's longest test (under two minutes): a test that runs this long is
# hung. It fails with every thread's stack in its report, and if it still does not end (a
# wait no Python signal can interrupt) the session ends SESSION_HANG_GRACE later, its
# processes killed: CI says where it hung instead of timing out.
# (TEST_HANG_LIMIT / SESSION_HANG_GRACE in the environment: the guard's own test sets them)
TEST_HANG_LIMIT = float(os.environ.get('TEST_HANG_LIMIT', 600.0))  # s
SESSION_HANG_GRACE = float(os.environ.get('SESSION_HANG_GRACE', 120.0))  # s


class HungTest(Exception):
    pass


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """The hang guard above, around each test's setup, call and teardown."""
    if threading.current_thread() is not threading.main_thread():  # no signals there
        yield
        return

    def hung(signum, frame):
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        raise HungTest(f'{item.nodeid}: still running after {TEST_HANG_LIMIT:g} s, hung '
                       '(every thread\'s stack is in the captured stderr)')

    backstop = threading.Timer(TEST_HANG_LIMIT + SESSION_HANG_GRACE, _end_hung_session,
                               (item.config, item.nodeid))
    backstop.daemon = True
    previous = signal.signal(signal.SIGALRM, hung)
    signal.setitimer(signal.ITIMER_REAL, TEST_HANG_LIMIT)
    backstop.start()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        backstop.cancel()


def _end_hung_session(config, nodeid):
    capture = config.pluginmanager.getplugin('capturemanager')
    if capture is not None:
        capture.suspend_global_capture(in_=True)  # to the real stderr: the session ends
    print(f'{nodeid}: hung beyond its failure; every thread\'s stack, then the session '
          'ends with its processes killed', file=sys.stderr, flush=True)
    faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
    for registry in list(_live_registries):
        registry.kill_all()
    sys.stderr.flush()
    os._exit(1)


ROS_FIXTURES = {'processes', 'module_processes', 'ros_context', 'spare_domains',
                'spin_in_thread', 'output_lines', 'graph', 'ros2', 'ros2_many'}


@pytest.hookimpl(tryfirst=True)  # before `-m` selects by the marks
def pytest_collection_modifyitems(config, items):
    """Mark `ros` every test that needs ROS processes or a DDS graph: the system tests of
    tests/ (but for modules marked `ros_free`), those that take one of the fixtures that start
    or reach them (ROS_FIXTURES), and those of modules marked `ros` themselves (`pytestmark`).
    `make test-fast` runs the rest."""
    system_tests = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'tests') + os.sep
    for item in items:
        system = (str(item.path).startswith(system_tests)
                  and item.get_closest_marker('ros_free') is None)
        if system or ROS_FIXTURES & set(getattr(item, 'fixturenames', ())):
            item.add_marker(pytest.mark.ros)


def pytest_unconfigure(config):
    """Stop the `ros2` daemons of the session's domains (a command may have spawned one)."""
    ros2 = shutil.which('ros2')
    for domain in _reserved:
        if ros2 and _daemon_listening(domain):
            subprocess.run([ros2, 'daemon', 'stop'], capture_output=True, timeout=30,
                           env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    _reservations.close()


@pytest.fixture(scope='session')
def spare_domains():
    """`spare_domains(n)`: n more ROS domains of this session's own, reserved as above."""
    return lambda count: [reserve_domain() for _ in range(count)]


class Processes:
    """Starts child processes in their own process groups and ends every one of them."""

    def __init__(self):
        self._children = []
        _live_registries.add(self)

    def start(self, cmd, **kwargs):
        kwargs.setdefault('stdout', subprocess.PIPE)
        kwargs.setdefault('stderr', subprocess.STDOUT)
        kwargs.setdefault('text', True)
        process = subprocess.Popen(cmd, start_new_session=True, **kwargs)
        self._children.append(process)
        return process

    @staticmethod
    def stop(process, timeout=5.0):
        """SIGINT, then SIGKILL after `timeout`; returns the exit code."""
        if process.poll() is None:
            try:
                os.killpg(process.pid, signal.SIGINT)
                process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait(timeout=timeout)
            except ProcessLookupError:
                pass
        return process.returncode

    def stop_all(self):
        for process in reversed(self._children):
            self.stop(process)
        self.kill_all()  # the groups may still hold grandchildren
        _live_registries.discard(self)

    def kill_all(self):
        for process in self._children:
            try:
                os.killpg(process.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass


_live_registries = set()  # the Processes of running tests, for _end_hung_session


class OutputLines:
    """A process's output lines, read by a thread as they come: a test that waits for a
    line polls them with a deadline and cannot block on a read that never returns."""

    def __init__(self, process):
        self.lines = []
        self._thread = threading.Thread(target=self._read, args=(process,), daemon=True)
        self._thread.start()

    def _read(self, process):
        for line in process.stdout:
            self.lines.append(line.rstrip('\n'))

    def wait_for(self, found, timeout=20.0):
        """Poll until `found(lines)` (or, for a text, a line containing it); its last value."""
        if isinstance(found, str):
            text = found
            found = lambda lines: any(text in line for line in lines)  # noqa: E731
        return _wait_until(lambda: found(list(self.lines)), timeout)

    def text(self):
        self._thread.join(5)  # the rest of the output, once the process has ended
        return '\n'.join(self.lines)


@pytest.fixture
def output_lines():
    """`output_lines(process)`: an OutputLines of a process started with stdout=PIPE."""
    return OutputLines


@pytest.fixture
def processes():
    """Start processes with `processes.start([...])`; all are ended after the test."""
    registry = Processes()
    yield registry
    registry.stop_all()


@pytest.fixture(scope='module')
def module_processes():
    """`processes` for a module's fixtures: all are ended after the module's last test."""
    registry = Processes()
    yield registry
    registry.stop_all()


@pytest.fixture
def ros_context():
    """An rclpy context of the test's own, shut down afterwards."""
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)


class SpunNodes:
    """Nodes of one rclpy context, spun by one executor in a thread of their own: their
    callbacks run while the test waits. `close()` ends the thread and destroys the nodes."""

    def __init__(self, *nodes):
        from rclpy.executors import SingleThreadedExecutor
        self._nodes = nodes
        self.executor = SingleThreadedExecutor(context=nodes[0].context)
        for node in nodes:
            self.executor.add_node(node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def close(self):
        self.executor.shutdown()
        self._thread.join(5.0)
        for node in self._nodes:
            node.destroy_node()


@pytest.fixture
def spin_in_thread():
    """`spin_in_thread(*nodes)`: a SpunNodes, which the test closes."""
    return SpunNodes


def _wait_until(predicate, timeout, interval=0.05):
    """Poll `predicate` until it is true or `timeout` seconds pass; returns its last value."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(interval)


@pytest.fixture
def wait_until():
    """`wait_until(predicate, timeout)`: a bounded poll."""
    return _wait_until
