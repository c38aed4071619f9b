"""The suite's hang guard (conftest.py): a hung test fails with its stack, and a test that
will not end ends the session with its processes killed, instead of CI running out of time.

Each case runs a small pytest session of its own on the project's conftest, with limits of
seconds instead of minutes.
"""

import os
import pathlib
import subprocess
import sys
import textwrap

import pytest


REPO = pathlib.Path(__file__).resolve().parents[1]
HANG_LIMIT = '3'  # s
# The grace after a hung test's failure: for the session to go on, room for the failure's
# report on a loaded machine (the session goes on at once, it never waits this out); for a
# test that will not end, short (the session ends when it runs out)
GRACE_TO_GO_ON = '60'  # s
GRACE_TO_END = '3'  # s
SESSION_TIMEOUT = 120.0  # s: far beyond the limits above and a session's start

HUNG_READ = '''
    def test_a_read_of_a_silent_process(processes, tmp_path):
        silent = processes.start(['sleep', '1000'])
        (tmp_path.parent / 'child.pid').write_text(str(silent.pid))
        silent.stdout.readline()  # sleep prints nothing: this read never returns


    def test_the_next_test(processes):
        assert True
'''
SWALLOWED = '''
    import time


    def test_that_swallows_its_failure(processes, tmp_path):
        silent = processes.start(['sleep', '1000'])
        (tmp_path.parent / 'child.pid').write_text(str(silent.pid))
        while True:
            try:
                time.sleep(1000)
            except Exception:
                pass
'''


def run_session(tmp_path, source, grace):
    (tmp_path / 'test_case.py').write_text(textwrap.dedent(source))
    return subprocess.run(
        [sys.executable, '-m', 'pytest', '-p', 'conftest', '-p', 'no:cacheprovider',
         '-n', '0', '--basetemp', str(tmp_path / 'base'), 'test_case.py'],
        cwd=tmp_path, capture_output=True, text=True, timeout=SESSION_TIMEOUT,
        env=dict(os.environ, PYTHONPATH=str(REPO), TEST_HANG_LIMIT=HANG_LIMIT,
                 SESSION_HANG_GRACE=grace))


def running(pid):
    """Whether the process runs (a zombie nobody reaped has ended)."""
    try:
        state = pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != 'Z'


@pytest.fixture
def child_pid(tmp_path):
    """The pid the inner test wrote; killed here if the guard (or its absence) left it."""
    written = tmp_path / 'base' / 'child.pid'
    yield lambda: int(written.read_text())
    if written.exists() and running(int(written.read_text())):
        os.kill(int(written.read_text()), 9)


def test_a_hung_test_fails_with_its_stack_and_the_session_goes_on(tmp_path, child_pid):
    session = run_session(tmp_path, HUNG_READ, GRACE_TO_GO_ON)
    assert session.returncode == 1, session
    assert '1 failed, 1 passed' in session.stdout, session.stdout
    assert 'still running after 3 s, hung' in session.stdout, session.stdout
    # the captured stderr holds the stack, down to the read that never returned
    assert 'in test_a_read_of_a_silent_process' in session.stdout, session.stdout
    assert not running(child_pid()), 'the hung test\'s process outlived its test'


def test_a_test_that_will_not_end_ends_the_session_and_its_processes(tmp_path, child_pid):
    session = run_session(tmp_path, SWALLOWED, GRACE_TO_END)
    assert session.returncode == 1, session
    assert 'test_that_swallows_its_failure: hung beyond its failure' in session.stderr, session
    assert 'in test_that_swallows_its_failure' in session.stderr, session.stderr
    assert not running(child_pid()), 'the session ended, its process did not'
