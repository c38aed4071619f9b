"""Running the `ros2` command under test as a subprocess, always bounded in time."""

import contextlib
import os
import pathlib
import shutil
import signal
import subprocess
import sys

import pytest


ROS2 = shutil.which('ros2') or str(pathlib.Path(sys.executable).with_name('ros2'))
COMMAND_TIMEOUT = 30.0
# Discovery on a loaded machine can take seconds (a missed announcement waits for the next
# periodic one, 3 s later): the tests give the bounded waits room.
LIST_SPIN = ('--spin-time', '3.5')  # listing commands spin this long, then answer
LOOKUP = ('--spin-time', '2.0')  # lookups of a named topic or node give up after 2 + 2.5 s
NODE_TIMEOUT = ('--timeout', '10')  # ros2 param: wait up to 10 s for the node
STACK_DUMP_TIMEOUT = 5.0  # seconds for a command that did not end to write its stacks


class Result:
    def __init__(self, process, stdout, stderr):
        self.returncode = process.returncode
        self.stdout = stdout
        self.stderr = stderr

    def __repr__(self):
        return f'Result({self.returncode}, stdout={self.stdout!r}, stderr={self.stderr!r})'


def start_ros2(*args, env=None):
    """The command in its own process group (so that a timeout can end all of it), with
    faulthandler on, so that one that does not end can be asked where it waits."""
    env = dict(os.environ if env is None else env, PYTHONFAULTHANDLER='1')
    return subprocess.Popen(
        [ROS2, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True, env=env)


def finish(process, timeout=COMMAND_TIMEOUT):
    """Wait for the command; if it does not end in time, fail the test with its output and
    every thread's stack (SIGABRT makes faulthandler write them on its stderr), its process
    group killed."""
    try:
        stdout, stderr = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGABRT)
        try:
            process.wait(timeout=STACK_DUMP_TIMEOUT)
        except subprocess.TimeoutExpired:
            pass
        with contextlib.suppress(ProcessLookupError):  # the group may have ended with it
            os.killpg(process.pid, signal.SIGKILL)
        stdout, stderr = process.communicate()
        pytest.fail(f'ros2 command did not end in {timeout:g} s; stdout={stdout!r} '
                    f'stderr (with its stacks)={stderr!r}')
    return Result(process, stdout, stderr)
