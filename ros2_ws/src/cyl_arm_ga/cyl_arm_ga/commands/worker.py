"""`ros2 run cyl_arm_ga worker`: one lockstep `sim` + `smc` pair under a namespace.

It runs them as the optimizer spawns them (cyl_arm_ga.workers.processes.Worker), to start
on another host of the same ROS 2 domain. The optimizer attaches with `-p spawn_workers:=false
-p worker_namespaces:=[...]`.

    ros2 run cyl_arm_ga worker --namespace /w1 --scenario 1khz
    ros2 run cyl_arm_ga worker --ros-args -r __ns:=/w1 -p scenario:=1khz
    ros2 run cyl_arm_ga worker --namespace /w1 --separate   # a sim and an smc process

Both nodes run in one `pair` process, as the optimizer's spawned workers do by default
(`--separate`: one process each, as with its `compose_workers:=false`). It runs until
SIGINT/SIGTERM (then ends the nodes) or until a process of the worker exits (then ends the
other, if any, and exits 1, naming it).
"""

import argparse
import signal
import sys
import time

from cyl_arm_ga.workers.processes import Worker
from cyl_arm_sim.scenarios import load_scenarios


def ros_arguments(arguments):
    """(namespace, scenario) from `--ros-args -r __ns:=NS -p scenario:=NAME` (None if absent)."""
    namespace = scenario = None
    for previous, value in zip(arguments, arguments[1:]):
        if previous in ('-r', '--remap') and value.startswith('__ns:='):
            namespace = value.split(':=', 1)[1]
        if previous in ('-p', '--param') and value.startswith('scenario:='):
            scenario = value.split(':=', 1)[1]
    return namespace, scenario


def parse(argv):
    own, ros = (argv[:argv.index('--ros-args')], argv[argv.index('--ros-args') + 1:]) \
        if '--ros-args' in argv else (argv, [])
    parser = argparse.ArgumentParser(prog='worker', description=__doc__.splitlines()[0])
    parser.add_argument('--namespace', help='the worker namespace, e.g. /w1')
    parser.add_argument('--scenario', help='the scenario the optimizer runs (default 1khz)')
    parser.add_argument('--log-dir', help="write the nodes' output here (default: discard)")
    layout = parser.add_mutually_exclusive_group()
    layout.add_argument('--separate', dest='composed', action='store_false',
                        help='run sim and smc as two processes')
    layout.add_argument('--composed', dest='composed', action='store_true',
                        help='run sim and smc in one process (cyl_arm_ga pair; the default)')
    args = parser.parse_args(own)
    ros_namespace, ros_scenario = ros_arguments(ros)
    args.namespace = args.namespace or ros_namespace
    args.scenario = args.scenario or ros_scenario or '1khz'
    if not args.namespace or not args.namespace.startswith('/') or args.namespace == '/':
        parser.error('a worker needs a namespace like /w1 (--namespace or -r __ns:=/w1), '
                     f'got {args.namespace!r}')
    scenarios = load_scenarios()
    if args.scenario not in scenarios:
        parser.error(f'unknown scenario {args.scenario!r}; known: {", ".join(sorted(scenarios))}')
    return args


def main(argv=None):
    args = parse(sys.argv[1:] if argv is None else argv)
    stopping = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stopping.append(True))
    worker = Worker(args.namespace, args.scenario, log_dir=args.log_dir,
                    composed=args.composed).start()
    print(f'worker {args.namespace}: sim + smc in lockstep for scenario {args.scenario} '
          f'(pids {", ".join(str(p.pid) for p in worker.processes.values())})', flush=True)
    try:
        while not stopping:
            ended = [name for name, p in worker.processes.items() if p.poll() is not None]
            if ended:
                print(f'worker {args.namespace}: {", ".join(ended)} exited; ending the worker',
                      file=sys.stderr, flush=True)
                return 1
            time.sleep(0.2)
        return 0
    finally:
        worker.stop()


if __name__ == '__main__':
    sys.exit(main())
