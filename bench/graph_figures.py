"""Figure 7: what fresh `ros2` commands see of a live sim + smc, with and without the daemon.

A realtime sim (`1khz`) and an smc run in namespace /bench_graph on the benchmark's domain,
with a `ros2` daemon that has seen all of them. Then batches of fresh processes (each batch
started at once, as a user's scripts or a CI job start them): `ros2 node list`, `ros2 topic
list` and `ros2 param get /bench_graph/smc c1`, through the daemon and with `--no-daemon`, a
daemon batch and a `--no-daemon` batch taken one after the other. A command hits when it
prints exactly the live graph (or the value); a `--no-daemon` command discovers the graph in
its own spin time and may miss part of it, which it then leaves out (the suite asserts that
it never prints anything that is not there). Rows per command: the share of hits without the
daemon against the share through it (higher is better), and a command's wall time without the
daemon against through it (lower is better). One more row: the share of `ros2 topic echo
--once` runs of a still sim's 1 kHz states (no gravity, no controller: it cannot diverge)
that printed their message without a lost-message notice first (a 1 kHz writer can outrun a
reader that is starting; ros2cli prints such losses).
"""

import re
import subprocess
import time

import stats

from cyl_arm_ga.workers.processes import executable
from cyl_arm_ros2.api import daemon


NS = '/bench_graph'
STILL = '/bench_still'
NODES = [f'{NS}/sim', f'{NS}/smc', f'{STILL}/sim']
TOPICS = [f'{NS}/effort_controller/commands', f'{NS}/joint_states', f'{NS}/sim/status',
          f'{NS}/smc/reference', f'{NS}/smc/sliding_surface', f'{NS}/smc/status',
          f'{NS}/smc/tracking_error', f'{STILL}/joint_states', '/parameter_events', '/rosout']
FAST_DDS_LOG = re.compile(r'\[[A-Z_]+ (Error|Warning|Info)\]')  # Fast DDS logs to stdout
COMMAND_TIMEOUT = 60.0
START_TIMEOUT = 120.0


def ros2(*args):
    return subprocess.run(['ros2', *args], capture_output=True, text=True,
                          timeout=COMMAND_TIMEOUT)


def batch(arguments, size):
    """(share of the `size` processes that printed `expected`, wall time per command)."""
    command, expected = arguments
    started = time.perf_counter()
    processes = [subprocess.Popen(['ros2', *command], text=True, stdout=subprocess.PIPE,
                                  stderr=subprocess.DEVNULL, start_new_session=True)
                 for _ in range(size)]
    outputs = [p.communicate(timeout=COMMAND_TIMEOUT)[0] for p in processes]
    seconds = (time.perf_counter() - started) / size
    lines = [[line for line in output.splitlines() if not FAST_DDS_LOG.search(line)]
             for output in outputs]
    return sum(found == expected for found in lines) / size, seconds


def visible(name):
    return not any(part.startswith('_') for part in name.split('/'))


def daemon_graph():
    """(nodes, topics) as `ros2 node list` and `ros2 topic list` print them, from the daemon;
    None until it holds NODES, TOPICS and the smc's parameter service."""
    with daemon.DaemonNode() as node:
        names = sorted(name for name in (ns.rstrip('/') + '/' + name for name, ns
                                         in node.get_node_names_and_namespaces())
                       if visible(name))
        topics = sorted(name for name, _ in node.get_topic_names_and_types() if visible(name))
        services = {name for name, _ in node.get_service_names_and_types()}
    complete = (set(NODES) <= set(names) and set(TOPICS) <= set(topics)
                and f'{NS}/smc/get_parameters' in services)
    return (names, topics) if complete else None


def wait_for(predicate, what):
    deadline = time.monotonic() + START_TIMEOUT
    while not (value := predicate()):
        if time.monotonic() > deadline:
            raise RuntimeError(f'{what} did not come up in {START_TIMEOUT:g} s')
        time.sleep(0.1)
    return value


def echo_clean(runs):
    """The share of `ros2 topic echo --once` runs that printed no lost-message notice."""
    clean = 0
    for _ in range(runs):
        result = ros2('topic', 'echo', f'{STILL}/joint_states', '--once')
        if result.returncode != 0:
            raise RuntimeError(f'ros2 topic echo --once failed: {result}')
        clean += not result.stdout.startswith('A message was lost')
    return clean / runs


def measure(batches, batch_size=10):
    """The figure 7 rows, over `batches` pairs of batches of `batch_size` commands each."""
    started = ros2('daemon', 'start')
    if started.returncode != 0:
        raise RuntimeError(f'ros2 daemon start failed: {started}')
    nodes = [stats.start_process([executable('cyl_arm_sim', 'sim'), '--ros-args', '-r',
                                  f'__ns:={NS}', '-p', 'scenario:=1khz']),
             stats.start_process([executable('cyl_arm_smc', 'smc'), '--ros-args', '-r',
                                  f'__ns:={NS}']),
             stats.start_process([executable('cyl_arm_sim', 'sim'), '--ros-args', '-r',
                                  f'__ns:={STILL}', '-p', 'scenario:=1khz', '-p', 'g:=0.0'])]
    try:
        nodes_listed, topics_listed = wait_for(
            daemon_graph, 'the sims and the smc in the daemon\'s graph')
        commands = {'ros2 node list': (('node', 'list'), nodes_listed),
                    'ros2 topic list': (('topic', 'list'), topics_listed),
                    'ros2 param get': (('param', 'get', f'{NS}/smc', 'c1'),
                                       ['Double value is: 20.0'])}
        rows = []
        for name, (command, expected) in commands.items():
            hits = {'daemon': [], 'no daemon': []}
            seconds = {'daemon': [], 'no daemon': []}
            for _ in range(batches):
                for mode, extra in (('daemon', ()), ('no daemon', ('--no-daemon',))):
                    share, per_command = batch(((*command, *extra), expected), batch_size)
                    hits[mode].append(share)
                    seconds[mode].append(per_command)
            rows.append(stats.figure(
                f'{name} --no-daemon: share of complete answers', 'share',
                hits['no daemon'], f'{name} through the daemon: share', hits['daemon'],
                ratios=[n / d if d else float('nan')
                        for n, d in zip(hits['no daemon'], hits['daemon'])],
                better='higher', batch_size=batch_size))
            rows.append(stats.figure(
                f'{name} --no-daemon: wall time per command', 's', seconds['no daemon'],
                f'{name} through the daemon: wall time', seconds['daemon'],
                batch_size=batch_size))
        clean = [echo_clean(batch_size) for _ in range(batches)]
        rows.append(stats.figure(
            'ros2 topic echo --once of 1 kHz states: share without a lost notice', 'share',
            clean, 'every run', [1.0] * batches, better='higher', runs_per_repeat=batch_size))
        return rows
    finally:
        for process in reversed(nodes):
            stats.stop_process(process)
        ros2('daemon', 'stop')
