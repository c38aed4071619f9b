"""`ros2 run cyl_arm_ga evaluate`: one episode of one gain set, its metrics as one JSON object.

    evaluate --scenario paper --preset table2
    evaluate --scenario 1khz --gains 20,1,20,1,20,1,50,50,50 --backend ros
    evaluate --params-file runs/<run>/best_gains.yaml --repeat 5
    evaluate --scenario 1khz_deploy --preset fuzzy_smc --plants 2:30
    evaluate --model paper --preset table2         the printed model (SPEC 1.2): diverges

`--repeat N` runs the episode N times and reports the median compute time as wall_time_s,
and per control step as step_us (over ROS: the lockstep step, gains and reset included, as
`make bench` figure 3 measures it).
`--plants SEED:N` runs it on plants 0 … N−1 of the plant set SEED (SPEC 4.1) instead and
reports each plant's metrics and their means over the plants that did not diverge.
Bad arguments exit with code 2 and a message naming the problem.
"""

import argparse
import statistics
import sys
import time

import yaml

from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.metrics import METRICS
from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_ga.strict_json import dumps
from cyl_arm_model.dynamics import MODELS
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_sim.scenarios import load_scenarios
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.presets import config_from_parameters
from cyl_arm_smc.presets import load_preset
from cyl_arm_smc.presets import parameters_from_file
from cyl_arm_smc.presets import PRESETS


def build_parser():
    parser = argparse.ArgumentParser(
        prog='evaluate', description='Run one episode of one gain set and print its metrics '
        '(SPEC 3) as JSON.')
    parser.add_argument('--scenario', default='paper',
                        help=f'one of {", ".join(sorted(load_scenarios()))} (default paper)')
    source = parser.add_mutually_exclusive_group()
    source.add_argument('--preset', choices=PRESETS, help='a shipped preset')
    source.add_argument('--gains', metavar='c1,c2,c3,c4,c5,c6,l1,l2,l3',
                        help='nine comma-separated gains')
    source.add_argument('--params-file', metavar='FILE',
                        help='a ROS parameter file such as a run\'s best_gains.yaml')
    parser.add_argument('--model', choices=MODELS,
                        help="the plant's and the controller's nominal model (default: the "
                        "scenario's, lagrange); paper: the printed matrices of SPEC 1.2. With "
                        "--namespace the attached worker must run it itself (sim model:=, smc "
                        "nominal.model:=)")
    parser.add_argument('--law', choices=('smc', 'fuzzy_smc'), help='override the law')
    parser.add_argument('--boundary-layer', type=float, help='override the boundary layer φ')
    parser.add_argument('--backend', choices=('twin', 'ros'), default='twin')
    parser.add_argument('--repeat', type=int, default=1, help='episodes to time (median)')
    parser.add_argument('--plants', metavar='SEED:N', type=plants_argument,
                        help='run on plants 0..N-1 of the plant set SEED (SPEC 4.1)')
    parser.add_argument('--namespace', default=None,
                        help='ros backend: attach to the worker in this namespace instead of '
                        'starting one')
    return parser


def plants_argument(text):
    """`SEED:N` -> (seed, count); argparse reports the ValueError's reason in one line."""
    seed, colon, count = text.partition(':')
    try:
        seed, count = int(seed), int(count)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'not SEED:N (two integers, like 2:30): {text!r}') from None
    if not colon:
        raise argparse.ArgumentTypeError(f'not SEED:N (two integers, like 2:30): {text!r}')
    if seed < 0:
        raise argparse.ArgumentTypeError(f'SEED must be >= 0, got {seed}')
    if count < 1:
        raise argparse.ArgumentTypeError(f'N must be >= 1 (plants in the set), got {count}')
    return seed, count


def controller_from_args(args, parser):
    try:
        if args.gains is not None:
            try:
                genes = [float(v) for v in args.gains.split(',')]
            except ValueError:
                parser.error(f'--gains: not a list of numbers: {args.gains!r}')
            if len(genes) != 9:
                parser.error(f'--gains needs 9 values ({",".join(GENE_NAMES)}), '
                             f'got {len(genes)}')
            config = ControllerConfig(genes=tuple(genes))
        elif args.params_file is not None:
            try:
                values = parameters_from_file(args.params_file)
            except OSError as error:
                parser.error(f'--params-file {args.params_file}: {error.strerror}')
            except yaml.YAMLError as error:
                where = getattr(error, 'problem_mark', None)
                line = f' (line {where.line + 1})' if where is not None else ''
                parser.error(f'--params-file {args.params_file}: not YAML{line}')
            config = config_from_parameters(values, source=args.params_file)
        else:
            config = load_preset(args.preset or 'conventional_smc')
        law = args.law or config.law
        boundary_layer = (config.boundary_layer if args.boundary_layer is None
                          else args.boundary_layer)
        return ControllerConfig(genes=config.genes, law=law, boundary_layer=boundary_layer,
                                phi_s=config.phi_s, phi_r=config.phi_r,
                                torque_limit=config.torque_limit)
    except ValueError as error:
        parser.error(str(error))


def run_twin(spec, repeat):
    twin = Twin.of(spec)
    twin.episode(spec.controller.genes)  # compile (or load) the kernels outside the timing
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        episode = twin.episode(spec.controller.genes)
        times.append(time.perf_counter() - start)
    return episode, statistics.median(times)


def plant_report(episodes, plants):
    """Each plant's parameters and metrics, and the means over the plants that did not
    diverge (SPEC 3 metrics)."""
    per_plant = []
    for index, (episode, plant) in enumerate(zip(episodes, plants)):
        per_plant.append({
            'plant': index, 'm2': plant.m2, 'm3': plant.m3, 'I1': plant.I1,
            'friction': list(plant.friction), **episode.metrics, 'fitness': episode.fitness,
            'diverged': episode.diverged, 'reason': episode.reason,
            'diverged_at': episode.diverged_at})
    bounded = [e.metrics for e in episodes if not e.diverged]
    mean = {name: (statistics.fmean(m[name] for m in bounded) if bounded else None)
            for name in METRICS + ('normalized_ise',)}
    return {'per_plant': per_plant, 'mean': mean,
            'diverged_plants': sum(e.diverged for e in episodes)}


def run_twin_plants(spec, plants):
    twin = Twin.of(spec, plants=plants)
    return [twin.episode(spec.controller.genes, plant=j) for j in range(len(plants))]


def run_ros(spec, repeat, namespace, plants=None):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from cyl_arm_ga.workers.pool import WorkerPool
    rclpy.init()
    node = rclpy.create_node('evaluate')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    pool = None
    try:
        pool = WorkerPool(node, executor, spec.scenario, [namespace or '/cyl_arm_evaluate'],
                          spawn=namespace is None)
        pool.wait_ready()
        if plants is not None:
            return pool.evaluate([spec.with_plant(p) for p in plants]), None
        episodes = [pool.evaluate([spec])[0] for _ in range(repeat)]
        return episodes[-1], statistics.median(e.wall_time_s for e in episodes)
    finally:
        if pool is not None:
            pool.close()
        node.destroy_node()
        rclpy.try_shutdown()


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error(f'--repeat must be >= 1, got {args.repeat}')
    try:
        scenario = get_scenario(args.scenario).with_model(args.model)
    except ValueError as error:
        parser.error(f'--scenario: {error}')
    if args.namespace is not None and not args.namespace.startswith('/'):
        parser.error(f'--namespace must be absolute (like /w1), got {args.namespace!r}')
    config = controller_from_args(args, parser)
    plants = plant_set(*args.plants, base=scenario.plant_params()) if args.plants else None
    spec = EpisodeSpec(scenario, config)
    if args.backend == 'twin':
        episode, wall = (run_twin(spec, args.repeat) if plants is None
                         else (run_twin_plants(spec, plants), None))
    else:
        from cyl_arm_ga.workers.pool import NoWorkers
        try:
            episode, wall = run_ros(spec, args.repeat, args.namespace, plants)
        except NoWorkers as error:
            print(f'evaluate: {error}', file=sys.stderr)
            return 1
    report = {
        'scenario': scenario.name, 'model': scenario.model, 'law': config.law,
        'boundary_layer': config.boundary_layer,
        'gains': dict(zip(GENE_NAMES, config.genes)), 'backend': args.backend}
    if plants is None:
        report.update({
            **episode.metrics, 'fitness': episode.fitness, 'diverged': episode.diverged,
            'reason': episode.reason, 'diverged_at': episode.diverged_at,
            'steps': episode.steps, 'wall_time_s': wall,
            'step_us': wall / max(episode.steps, 1) * 1e6})
    else:
        report.update({'plant_seed': args.plants[0], 'plants': args.plants[1],
                       **plant_report(episode, plants)})
    print(dumps(report, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
