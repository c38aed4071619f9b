"""Workers: a `sim` + `smc` pair in its own namespace, started as child processes (one
each, or both nodes in one `pair` process).

The executables are found through the ament index exactly as `ros2 run` finds them
(`<prefix>/lib/<package>/<executable>`), and each worker runs in its own process group so that
ending it (or the optimizer) leaves nothing behind.
"""

import ctypes
import os
import signal
import subprocess

from ament_index_python.packages import get_package_prefix


def executable(package, name):
    path = os.path.join(get_package_prefix(package), 'lib', package, name)
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f'no executable {name!r} in package {package!r} ({path})')
    return path


class Worker:
    """One sim + smc pair under `namespace`, in lockstep mode (or `mode`), for `scenario`;
    the smc loads `params_file` if one is given. `model` sets the plant's model and the
    controller's nominal one (None: the scenario's and the smc's defaults). `composed`: both
    nodes in one process (`pair`, cyl_arm_ga.commands.pair), else one process each."""

    def __init__(self, namespace, scenario, log_dir=None, mode='lockstep', params_file=None,
                 model=None, composed=False):
        self.namespace = namespace
        self.scenario = scenario
        self.log_dir = log_dir
        self.mode = mode
        self.params_file = params_file
        self.model = model
        self.composed = composed
        self.processes = {}

    def start(self):
        ros_args = ['--ros-args', '-r', f'__ns:={self.namespace}']
        sim_parameters = ['-p', f'scenario:={self.scenario}', '-p', f'mode:={self.mode}',
                          '-p', 'autostart:=false']
        smc_parameters = ['--params-file', self.params_file] if self.params_file else []
        smc_parameters += ['-p', 'publish_diagnostics:=false']
        if self.model:
            sim_parameters += ['-p', f'model:={self.model}']
            smc_parameters += ['-p', f'nominal.model:={self.model}']
        if self.composed:  # the nodes' parameter names are disjoint: one list serves both
            commands = {'pair': [executable('cyl_arm_ga', 'pair'), *ros_args,
                                 *sim_parameters, *smc_parameters]}
        else:
            commands = {'sim': [executable('cyl_arm_sim', 'sim'), *ros_args, *sim_parameters],
                        'smc': [executable('cyl_arm_smc', 'smc'), *ros_args, *smc_parameters]}
        for name, command in commands.items():
            log = subprocess.DEVNULL
            if self.log_dir:
                log_name = f'{self.namespace.strip("/").replace("/", "_")}_{name}.log'
                log = open(os.path.join(self.log_dir, log_name), 'ab')
            self.processes[name] = subprocess.Popen(
                command, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                start_new_session=True, preexec_fn=_end_with_parent)
            if log is not subprocess.DEVNULL:
                log.close()
        return self

    def alive(self):
        return bool(self.processes) and all(p.poll() is None for p in self.processes.values())

    def kill(self):
        """SIGKILL every process, without waiting: see ended()."""
        for process in self.processes.values():
            _signal_group(process, signal.SIGKILL)

    def ended(self):
        """Whether every process has exited and been reaped (without waiting)."""
        return all(p.poll() is not None for p in self.processes.values())

    def stop(self, timeout=5.0):
        for process in self.processes.values():
            _signal_group(process, signal.SIGINT)
        for process in self.processes.values():
            try:
                process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                _signal_group(process, signal.SIGKILL)
                process.wait(timeout=timeout)
        self.processes = {}


def _signal_group(process, signum):
    try:
        os.killpg(process.pid, signum)
    except (ProcessLookupError, PermissionError):
        pass
    # A stopped (SIGSTOP) process only acts on signals once continued.
    try:
        os.killpg(process.pid, signal.SIGCONT)
    except (ProcessLookupError, PermissionError):
        pass


def _end_with_parent():
    """In the child: receive SIGTERM when the optimizer dies, even by SIGKILL (Linux)."""
    PR_SET_PDEATHSIG = 1
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass
