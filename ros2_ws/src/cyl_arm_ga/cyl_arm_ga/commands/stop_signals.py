"""SIGINT and SIGTERM as a Stop exception, raised only where Python can unwind.

A Python signal handler runs between two bytecodes of the main thread, and under the
EventsExecutor that can be inside a subscription or timer callback its C++ `spin_once`
called: an exception raised there unwinds through C++ that does not expect one, and can
end the process with a segmentation fault. Inside `spin_once` the stop is held, and raised
as soon as it returns.
"""

import signal


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Stop(Exception):
    """SIGINT or SIGTERM: end cleanly, keeping the checkpoint."""


class StopSignals:
    """The handlers of STOP_SIGNALS; spin through `guarded(executor)` under them."""

    def __init__(self):
        self.spinning = False
        self.pending = None  # the name of a signal held until spin_once returns

    def install(self):
        for signum in STOP_SIGNALS:
            signal.signal(signum, self._handler)

    @staticmethod
    def ignore():
        """From here on nothing stops the clean-up (a second Ctrl-C included)."""
        for signum in STOP_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)

    def guarded(self, executor):
        return GuardedExecutor(executor, self)

    def _handler(self, signum, frame):
        name = signal.Signals(signum).name
        if self.spinning:
            self.pending = self.pending or name
            return
        raise Stop(name)

    def raise_pending(self):
        name, self.pending = self.pending, None
        if name is not None:
            raise Stop(name)


class GuardedExecutor:
    """An rclpy executor whose `spin_once` holds a stop signal until it has returned."""

    def __init__(self, executor, signals):
        self._executor = executor
        self._signals = signals

    def spin_once(self, timeout_sec=None):
        self._signals.spinning = True
        # Blocked in this thread, a stop signal interrupts no system call of the executor's
        # (it goes to another thread, or waits for the unblocking); Python still runs the
        # handler in this thread, which only holds it while `spinning`.
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        try:
            self._executor.spin_once(timeout_sec=timeout_sec)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)
            self._signals.spinning = False
        self._signals.raise_pending()

    def __getattr__(self, name):
        return getattr(self._executor, name)
