"""Workers on other hosts, found over the ROS 2 domain, and one host cut off mid-run.

Three network namespaces stand in for three machines: an optimizer host and two worker hosts,
joined by veth links to a bridge on the optimizer host, in a private subnet that exists only
inside them (nothing is added to the machine's own network). Discovery is configured as on
real hosts with ROS 2 Jazzy: ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (multicast on the link),
with DDS over UDP only (FASTDDS_BUILTIN_TRANSPORTS=UDPv4: shared memory would bypass the
links, since the "hosts" share one kernel). Each worker host runs the `worker` executable
(`sim` + `smc`) under its own namespace (/h1, /h2); the optimizer attaches to them
(spawn_workers:=false). Needs root and iproute2 (`ip netns`); skipped with the reason otherwise.
"""

import json
import os
import shutil
import signal
import subprocess
import time

import pytest

from cyl_arm_ga.workers.processes import executable


SUBNET = '10.213.7'  # /24, private, created only inside the test's namespaces
SMALL = ('scenario:=1khz_quick', 'population_size:=6', 'max_generations:=3', 'seed:=7',
         'verify:=none', 'record:=none')
RESULT_KEYS = ('best_fitness', 'best_genes', 'generations', 'evaluations', 'stop_reason')
RUN_TIMEOUT = 300.0
# Short, so that the cut host is dropped soon, but above what a worker's first step can take
# on two cores that both workers start on at once (3 s at step 0, all four match counts in
# place, on a quiet 2-core machine).
STALL_TIMEOUT = 6.0


def ip(*arguments, check=True):
    return subprocess.run(['ip', *arguments], capture_output=True, text=True, check=check,
                          timeout=30)


class Hosts:
    """The optimizer host and the worker hosts: names, addresses, and commands inside them."""

    def __init__(self, tag, workers=2):
        self.optimizer = f'cyl{tag}o'
        self.workers = [f'cyl{tag}h{i + 1}' for i in range(workers)]
        self.address = {self.optimizer: f'{SUBNET}.1'}
        self.address.update({h: f'{SUBNET}.{i + 2}' for i, h in enumerate(self.workers)})
        self.created = []

    def build(self):
        for host in [self.optimizer, *self.workers]:
            ip('netns', 'add', host)
            self.created.append(host)
            ip('-n', host, 'link', 'set', 'lo', 'up')
        o = self.optimizer
        ip('-n', o, 'link', 'add', 'br0', 'type', 'bridge', 'mcast_snooping', '0')
        ip('-n', o, 'addr', 'add', f'{self.address[o]}/24', 'dev', 'br0')
        ip('-n', o, 'link', 'set', 'br0', 'up')
        ip('-n', o, 'route', 'add', '224.0.0.0/4', 'dev', 'br0')
        for i, host in enumerate(self.workers):
            port = f'port{i + 1}'
            # One veth pair straight between the two namespaces: no end in the machine's own.
            ip('-n', o, 'link', 'add', port, 'type', 'veth', 'peer', 'name', 'eth0',
               'netns', host)
            ip('-n', o, 'link', 'set', port, 'master', 'br0', 'up')
            ip('-n', host, 'addr', 'add', f'{self.address[host]}/24', 'dev', 'eth0')
            ip('-n', host, 'link', 'set', 'eth0', 'up')
            ip('-n', host, 'route', 'add', '224.0.0.0/4', 'dev', 'eth0')

    def cut(self, host):
        """Pull the host's cable: its link down, on its side."""
        ip('-n', host, 'link', 'set', 'eth0', 'down')

    def end_processes(self, timeout=10.0):
        """SIGKILL whatever still runs inside the hosts (a worker's sim and smc are in
        sessions of their own, which ending the worker's group does not reach: an smc once
        outlived the test by an hour); returns the pids that did not end within `timeout`."""
        deadline = time.monotonic() + timeout
        while True:
            pids = {int(pid) for host in self.created
                    for pid in ip('netns', 'pids', host, check=False).stdout.split()}
            if not pids or time.monotonic() > deadline:
                return sorted(pids)
            for pid in pids:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            time.sleep(0.1)

    def remove(self):
        for host in reversed(self.created):
            ip('netns', 'del', host, check=False)
        self.created = []

    @staticmethod
    def env():
        return dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
                    FASTDDS_BUILTIN_TRANSPORTS='UDPv4')

    @staticmethod
    def inside(host, command):
        return ['ip', 'netns', 'exec', host, *command]


@pytest.fixture
def hosts(processes):
    if os.geteuid() != 0:
        pytest.skip('network namespaces need root')
    if shutil.which('ip') is None:
        pytest.skip('no `ip` command (Debian package iproute2)')
    probe = f'cyl{os.getpid()}p'
    added = subprocess.run(['ip', 'netns', 'add', probe], capture_output=True, text=True)
    if added.returncode != 0:
        pytest.skip(f'`ip netns add` is not permitted here: {added.stderr.strip()}')
    ip('netns', 'del', probe)
    network = Hosts(os.getpid())
    try:
        network.build()
        yield network
    finally:
        processes.stop_all()  # nothing may keep a namespace alive once it is deleted
        survivors = network.end_processes()
        network.remove()
    assert not survivors, f'processes {survivors} still ran inside the hosts after SIGKILL'


def start_worker(processes, hosts, host, namespace, log_dir):
    """The worker executable on `host`, as a user starts it on another machine; its own and
    its nodes' output go to `log_dir`, for the failure message."""
    log_dir.mkdir()
    command = [executable('cyl_arm_ga', 'worker'), '--log-dir', str(log_dir), '--ros-args',
               '-r', f'__ns:={namespace}', '-p', 'scenario:=1khz_quick']
    with open(log_dir / 'worker.log', 'w') as stream:
        processes.start(hosts.inside(host, command), env=hosts.env(), stdin=subprocess.DEVNULL,
                        stdout=stream)


def _p(parameters):
    return [argument for parameter in parameters for argument in ('-p', parameter)]


def checkpoint_generation(output_dir):
    try:
        return json.loads((output_dir / 'checkpoint.json').read_text())['ga']['generation']
    except (OSError, ValueError, KeyError):
        return -1


def test_a_run_over_two_worker_hosts_survives_losing_one(processes, hosts, tmp_path,
                                                         wait_until):
    h1, h2 = hosts.workers
    start_worker(processes, hosts, h1, '/h1', tmp_path / 'h1')
    start_worker(processes, hosts, h2, '/h2', tmp_path / 'h2')
    output = tmp_path / 'run'
    log = tmp_path / 'optimizer.log'

    def logs():
        files = [log, *sorted((tmp_path / 'h1').iterdir()), *sorted((tmp_path / 'h2').iterdir())]
        return '\n'.join(f'--- {path.relative_to(tmp_path)}\n{path.read_text()}'
                          for path in files)
    with open(log, 'w') as stream:
        optimizer = processes.start(hosts.inside(hosts.optimizer, [
            executable('cyl_arm_ga', 'optimizer'), '--ros-args', '-p', f'output_dir:={output}',
            *_p(SMALL), *_p(['evaluation:=ros', 'spawn_workers:=false',
                             "worker_namespaces:=['/h1', '/h2']",
                             f'stall_timeout:={STALL_TIMEOUT}'])]),
            env=hosts.env(), stdin=subprocess.DEVNULL, stdout=stream)
    # The run starts once both remote workers answer; cut /h1 off during generation 1.
    started = wait_until(lambda: checkpoint_generation(output) >= 0
                         or optimizer.poll() is not None, RUN_TIMEOUT)
    assert started and optimizer.poll() is None, \
        f'no generation done within {RUN_TIMEOUT:g} s, or the optimizer ended:\n{logs()}'
    hosts.cut(h1)
    # the reference: the twin's run of the same settings, alongside the rest of the run (not
    # at its start, where a worker's first step takes seconds of the two cores)
    twin = processes.start([executable('cyl_arm_ga', 'optimizer'), '--ros-args',
                            '-p', f'output_dir:={tmp_path / "twin"}', *_p(SMALL)],
                           stdin=subprocess.DEVNULL)
    assert optimizer.wait(timeout=RUN_TIMEOUT) == 0, logs()
    text = log.read_text()
    assert f'worker /h1 failed (/h1: no progress for {STALL_TIMEOUT:g} s' in text, logs()
    assert 'dropping it' in text, logs()
    assert 'worker /h2 failed' not in text, logs()
    twin_output, _ = twin.communicate(timeout=RUN_TIMEOUT)
    assert twin.returncode == 0, twin_output
    reference = json.loads((tmp_path / 'twin' / 'result.json').read_text())
    result = json.loads((output / 'result.json').read_text())
    for key in RESULT_KEYS:
        assert result[key] == reference[key], key
