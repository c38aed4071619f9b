"""The optimizer's stop signals: a SIGTERM inside spin_once is raised only once it returns."""

import os
import signal
import threading

import pytest

from cyl_arm_ga.commands.stop_signals import Stop
from cyl_arm_ga.commands.stop_signals import STOP_SIGNALS
from cyl_arm_ga.commands.stop_signals import StopSignals


class CallbackExecutor:
    """Stands for an executor whose spin_once runs a callback; it is sent `signum` midway."""

    def __init__(self, signum=None):
        self.signum = signum
        self.callbacks_finished = 0
        self.nodes = []

    def spin_once(self, timeout_sec=None):
        if self.signum is not None:
            # To this thread, which blocks it while it spins: it is delivered when the
            # guard unblocks it (a signal to the process could go to another of its threads,
            # e.g. pytest-xdist's, and reach Python's handler at any later time)
            signal.pthread_kill(threading.main_thread().ident, self.signum)
        self.callbacks_finished += 1

    def add_node(self, node):
        self.nodes.append(node)


@pytest.fixture
def signals():
    previous = {signum: signal.getsignal(signum) for signum in STOP_SIGNALS}
    stop_signals = StopSignals()
    stop_signals.install()
    yield stop_signals
    for signum, handler in previous.items():
        signal.signal(signum, handler)


@pytest.mark.parametrize('signum', STOP_SIGNALS, ids=['SIGINT', 'SIGTERM'])
def test_a_signal_inside_spin_once_stops_the_run_after_the_callback_ends(signals, signum):
    inner = CallbackExecutor(signum)
    executor = signals.guarded(inner)
    with pytest.raises(Stop, match=signal.Signals(signum).name):
        executor.spin_once(timeout_sec=0.01)
    assert inner.callbacks_finished == 1  # the handler did not raise inside the callback
    inner.signum = None
    executor.spin_once(timeout_sec=0.01)  # the stop was raised once, not held again
    assert inner.callbacks_finished == 2


def test_a_signal_outside_spin_once_stops_the_run_where_it_is(signals):
    with pytest.raises(Stop, match='SIGTERM'):
        # to this thread: handled before the next line (to the process, it could be
        # another thread's to take, and come later)
        signal.pthread_kill(threading.main_thread().ident, signal.SIGTERM)
        signal.raise_signal(signal.SIGINT)  # not reached: the stop came before
    assert signals.pending is None


def test_the_guarded_executor_is_the_executor_otherwise(signals):
    inner = CallbackExecutor()
    executor = signals.guarded(inner)
    executor.add_node('node')
    assert inner.nodes == ['node'] and executor.nodes is inner.nodes


def test_after_ignore_a_signal_stops_nothing(signals):
    signals.ignore()
    os.kill(os.getpid(), signal.SIGTERM)
    signals.guarded(CallbackExecutor()).spin_once()
