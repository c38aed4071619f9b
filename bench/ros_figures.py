"""Figure 3: the cost of one lockstep control step over ROS against a plain ping-pong.

The lockstep step is measured as the optimizer runs it (cyl_arm_ga.workers.pool): a worker
(`sim` + `smc` child processes, cyl_arm_ga.workers.processes.Worker) and, in this process, a
RosEpisodeRunner spun by a SingleThreadedExecutor that sets the gains, resets the sim and
takes the episode's states (sim/episode_states). Per step = the episode's wall time / its K
steps (gains and reset included).

The baseline is bench/pingpong.py: two more child processes exchanging the step's two
messages (JointState out, Float64MultiArray back), one round trip per step, on each executor
and each wire (rclpy message objects; raw CDR bytes). Each step is taken against the fastest
ping-pong of message objects of the same repeat (the target's baseline: the fastest plain
ping-pong) and, in a second row, against the fastest raw one (the transport alone: the
nodes send and read raw bytes, cyl_arm_interface.wire). The sessions stay up for the whole figure
and their rounds are interleaved (ping-pong, episode, ping-pong, ...), so that each ratio
compares measurements taken seconds apart on the same load.
"""

import json
import os
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
import stats

from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_ga.workers.episode_runner import RosEpisodeRunner
from cyl_arm_ga.workers.processes import Worker
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.laws import ControllerConfig


HERE = os.path.dirname(os.path.abspath(__file__))
CONVENTIONAL = (20.0, 1.0, 20.0, 1.0, 20.0, 1.0, 50.0, 50.0, 50.0)


class PingPong:
    """A pong and a ping process; round() runs `count` exchanges and returns µs per one."""

    def __init__(self, executor, wire, namespace, count, warmup=200):
        self.executor = executor
        self.wire = wire
        script = os.path.join(HERE, 'pingpong.py')
        common = ['--executor', executor, '--wire', wire, '--namespace', namespace]
        self.pong = stats.start_process([sys.executable, script, 'pong', *common])
        self.ping = stats.start_process(
            [sys.executable, script, 'ping', *common, '--count', str(count),
             '--warmup', str(warmup), '--repeats', '0'],
            stdin=stats.subprocess.PIPE, stdout=stats.subprocess.PIPE, text=True)
        reply = self._read()
        if not reply.get('ready'):
            self.close()
            raise RuntimeError(f'ping-pong ({executor}, {wire}) did not start: {reply}')

    def _read(self):
        line = self.ping.stdout.readline()
        if not line:
            return {'error': f'ping exited with {self.ping.poll()}'}
        return json.loads(line)

    def round(self):
        self.ping.stdin.write('go\n')
        self.ping.stdin.flush()
        reply = self._read()
        if 'round_trip_us' not in reply:
            raise RuntimeError(f'ping-pong ({self.executor}, {self.wire}) failed: {reply}')
        return reply['round_trip_us']

    def close(self):
        try:
            self.ping.stdin.close()
        except OSError:
            pass
        stats.stop_process(self.ping)
        stats.stop_process(self.pong)


class Lockstep:
    """A spawned worker and a RosEpisodeRunner, as cyl_arm_ga.workers.pool drives them."""

    def __init__(self, namespace, scenario_name, genes=CONVENTIONAL, node_executor='single',
                 start_timeout=90.0):
        self.scenario = get_scenario(scenario_name)
        self.config = ControllerConfig(genes=genes)
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f'bench_lockstep_{node_executor}', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        previous = os.environ.get('CYL_ARM_EXECUTOR')
        os.environ['CYL_ARM_EXECUTOR'] = node_executor  # read by the worker's nodes
        try:
            self.worker = Worker(namespace, scenario_name).start()
        finally:
            if previous is None:
                del os.environ['CYL_ARM_EXECUTOR']
            else:
                os.environ['CYL_ARM_EXECUTOR'] = previous
        self.runner = RosEpisodeRunner(self.node, namespace, self.scenario, stall_timeout=20.0)
        deadline = time.monotonic() + start_timeout
        while not self.runner.services_ready():
            if time.monotonic() > deadline or not self.worker.alive():
                self.close()
                raise RuntimeError(f'worker {namespace} did not come up')
            self.executor.spin_once(timeout_sec=0.1)
        self.twin_ise = Twin(self.scenario).episode(genes).metrics['ise']

    def episode(self):
        """µs per step, gains and reset included."""
        episode = self.runner.run(self.config, self.executor)
        if episode.diverged or episode.metrics['ise'] != self.twin_ise:
            raise RuntimeError(f'lockstep episode differs from the twin: {episode.metrics}')
        return episode.wall_time_s / self.scenario.steps * 1e6

    def close(self):
        self.runner.close()
        self.worker.stop()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


PING_PONGS = [(executor, wire) for wire in ('objects', 'raw')
              for executor in ('single', 'events')]
OBJECTS_BASELINE = ('fastest ping-pong round trip of message objects '
                    '(JointState / Float64MultiArray)')
RAW_BASELINE = 'fastest raw ping-pong round trip (the same two messages as CDR bytes)'


def measure(repeats, scenario='1khz', node_executors=('single',), warmup=2):
    """The figure 3 rows: lockstep per step (per node executor) / the fastest ping-pongs."""
    steps = get_scenario(scenario).steps
    tag = os.getpid()
    baselines = {(ex, wire): PingPong(ex, wire, f'/bench_pp_{ex}_{wire}_{tag}', steps)
                 for ex, wire in PING_PONGS}
    sessions = {}
    try:
        for ex in node_executors:
            sessions[ex] = Lockstep(f'/bench_ls_{ex}_{tag}', scenario, node_executor=ex)
        for _ in range(warmup):
            for session in sessions.values():
                session.episode()
            for baseline in baselines.values():
                baseline.round()
        ping = {key: [] for key in baselines}
        wall = {ex: [] for ex in sessions}
        for _ in range(repeats):
            for key, baseline in baselines.items():
                ping[key].append(baseline.round())
            for ex, session in sessions.items():
                w = session.episode()
                wall[ex].append(w)
    finally:
        for session in sessions.values():
            session.close()
        for baseline in baselines.values():
            baseline.close()
    fastest = {wire: [min(pair) for pair in zip(*(ping[ex, w] for ex, w in PING_PONGS
                                                    if w == wire))]
               for wire in ('objects', 'raw')}
    driver = 'RosEpisodeRunner on a SingleThreadedExecutor (as cyl_arm_ga.workers.pool)'
    rows = []
    for ex in sessions:
        name = f'ROS lockstep step ({scenario}, nodes: {ex} executor)'
        rows.append(stats.figure(name, 'us/step', wall[ex], OBJECTS_BASELINE,
                                 fastest['objects'], target=1.3, driver=driver,
                                 node_executor=ex))
        rows.append(stats.figure(f'{name} against the raw transport', 'us/step', wall[ex],
                                 RAW_BASELINE, fastest['raw'], driver=driver,
                                 node_executor=ex))
    for ex, wire in PING_PONGS:
        rows.append(stats.figure(
            f'ping-pong round trip, {ex} executor, {wire}', 'us/round trip', ping[ex, wire],
            OBJECTS_BASELINE, fastest['objects']))
    return rows


if __name__ == '__main__':
    for row in measure(int(sys.argv[1]) if len(sys.argv) > 1 else 3,
                       node_executors=tuple(sys.argv[2:]) or ('single',)):
        print(json.dumps({k: row[k] for k in ('name', 'value', 'ratio')}))
