"""The `optimizer` node: the GA that tunes the SMC gains, the project's main job.

It asks the GA (cyl_arm_ga.ga) for a generation, evaluates it on the twin (default) or over
ROS on a pool of sim + smc workers, publishes the progress on `/optimizer/...`, prints one
line per generation like MATLAB's `ga` (its diverged individuals counted in the line), and
keeps the run directory of SPEC 6.5 current: checkpoint.json, history.csv and diverged.csv
after every generation, then best_gains.yaml, result.json and the run bag. With `verify`
the best gains are re-run over ROS and their metrics checked against the twin's to 1e-9
relative; a mismatch fails the run loudly.
"""

import math
import shlex
import sys

from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import Int64
from std_msgs.msg import MultiArrayDimension
from std_msgs.msg import String

from cyl_arm_ga.commands.stop_signals import Stop
from cyl_arm_ga.commands.stop_signals import StopSignals
from cyl_arm_ga.ga import GAOptions
from cyl_arm_ga.tuning.deployment import DEFAULT_GENERATIONS
from cyl_arm_ga.tuning.deployment import DEFAULT_POPULATION
from cyl_arm_ga.tuning.ise_start import DEFAULT_REFERENCE
from cyl_arm_ga.tuning.ise_summary import summary
from cyl_arm_ga.tuning.pareto_search import pareto_summary
from cyl_arm_ga.tuning.run import VerificationError
from cyl_arm_ga.tuning.run_directory import RunDirectoryError
from cyl_arm_ga.tuning.settings import SettingsError
from cyl_arm_ga.tuning.settings import TuningSettings
from cyl_arm_ga.tuning.tune import Tuning
from cyl_arm_ga.workers.pool import NoWorkers
from cyl_arm_ga.workers.pool import WorkerPool
from cyl_arm_interface.spin import make_executor
from cyl_arm_smc.laws import GENE_NAMES


def _typed_parameters(d):
    """(name, default, description) of each read-only parameter with a typed default;
    `d` holds the GA's defaults."""
    return (
        ('objective', 'ise', "'ise' (the paper's: ISE in one scenario) or 'pareto' "
         '(tuning for deployment: mean ISE and mean chattering over a plant set)'),
        ('scenario', '', 'Scenario of every episode (config/scenarios.yaml; '
         'default: paper for ise, 1khz_deploy for pareto)'),
        ('plants', 8, 'pareto: plants in the tuning set (SPEC 4.1)'),
        ('plant_seed', 1, 'pareto: seed of the tuning plant set'),
        ('model', '', "Plant and nominal model: 'lagrange' or 'paper' (the printed "
         "matrices, SPEC 1.2); '' = the scenario's"),
        ('law', 'smc', "Control law tuned: 'smc' or 'fuzzy_smc'"),
        ('boundary_layer', 0.0, 'Boundary layer φ of smc (0: sign)'),
        ('max_evaluations', 0, 'Stop after this many episodes (0: no cap)'),
        ('crossover_fraction', d.crossover_fraction,
         'Share of the non-elite children made by crossover (the rest by mutation)'),
        ('elite_count', -1, 'Best individuals kept as they are (-1: ceil(5 % of pop))'),
        ('fitness_limit', d.fitness_limit, 'Stop when the best fitness is below'),
        ('stall_generations', d.stall_generations,
         'Stop after this many generations without relative improvement'),
        ('function_tolerance', d.function_tolerance, 'Relative improvement that counts'),
        ('seed', 0, 'Seed of the run (same seed, same run)'),
        ('evaluation', 'twin', "'twin' (in process) or 'ros' (every episode on workers)"),
        ('workers', 1, 'Number of workers (sim + smc pairs) to spawn or attach to'),
        ('spawn_workers', True, 'Start the workers as child processes (else attach)'),
        ('compose_workers', True,
         "A spawned worker's sim and smc in one process (false: one process each)"),
        ('worker_namespaces', [''],
         'Namespaces of the workers (default <optimizer namespace>/w1 … /wN)'),
        ('verify', 'final', "Re-run over ROS and check against the twin: 'none', "
         "'final' (the best) or 'improvements' (every new best)"),
        ('record', 'best', "Episodes recorded in the run bag: 'none', 'best', 'all'"),
        ('output_dir', '', 'Run directory (default ./runs/<timestamp>)'),
        ('resume', False, 'Continue the run in output_dir from its checkpoint'),
        ('stall_timeout', 10.0, 'Seconds without progress before a worker is replaced'),
        *((name, default, f"ise: the sine reference's {name.removeprefix('reference.')} per "
           "joint, sent to the smc (q_d = A sin(2πft + φ) + offset; SPEC 2's by default)")
          for name, default in DEFAULT_REFERENCE.items()))


class OptimizerNode(Node):
    def __init__(self, **kwargs):
        super().__init__('optimizer', **kwargs)
        d = GAOptions()
        declare = self.declare_parameter
        for name, default, description in _typed_parameters(d):
            try:
                declare(name, default, ParameterDescriptor(description=description,
                                                           read_only=True))
            except ParameterException as error:  # e.g. -p population_size:=abc
                raise SettingsError(f'parameter {name}: {error}') from None
        # Unset by default, so that the default can depend on the objective (validated in
        # validate_settings, with a reason naming the parameter, like the typed ones).
        for name, description in (
                ('population_size', f'Individuals per generation (default: '
                 f'{d.population_size} for ise, {DEFAULT_POPULATION} for pareto)'),
                ('max_generations', f'Stop after this many generations (default: '
                 f'{d.max_generations} for ise, {DEFAULT_GENERATIONS} for pareto)'),
                ('chattering_limit', 'pareto: the chosen point has mean chattering <= this '
                 "(default: the fuzzy_smc preset's over the tuning plants)")):
            declare(name, None, ParameterDescriptor(description=description, read_only=True,
                                                    dynamic_typing=True))
        self.progress = self._progress_publishers()
        self.episode_publisher = self.create_publisher(String, '~/episode', 10)

    def _progress_publishers(self):
        """One publisher per key of a progress row (`publish_progress`)."""
        return {
            'generation': self.create_publisher(Int64, '~/generation', 10),
            'evaluations': self.create_publisher(Int64, '~/evaluations', 10),
            'best': self.create_publisher(Float64, '~/best_fitness', 10),
            'mean': self.create_publisher(Float64, '~/mean_fitness', 10),
            'worst': self.create_publisher(Float64, '~/worst_fitness', 10),
            'best_x': self.create_publisher(Float64MultiArray, '~/best_genes', 10),
            'elapsed_s': self.create_publisher(Float64, '~/elapsed', 10),
            'best_chattering': self.create_publisher(Float64, '~/best_chattering', 10),
            'hypervolume': self.create_publisher(Float64, '~/hypervolume', 10),
        }

    def settings(self, command=''):
        """The parameters as TuningSettings (raises SettingsError naming the parameter)."""
        values, reference = {}, {}
        for name in self._parameters:
            if name == 'use_sim_time' or name.startswith('start_type'):
                continue
            try:
                value = self.get_parameter(name).value
            except ParameterUninitializedException:  # `:=[]` has no type, so no value
                if name != 'worker_namespaces':
                    raise SettingsError(f'parameter {name}: no value given') from None
                value = ['']  # an empty list: the default namespaces
            (reference if name.startswith('reference.') else values)[name] = value
        return TuningSettings(**values, reference=reference, namespace=self.get_namespace(),
                              command=command)

    def publish_progress(self, row):
        for key in ('generation', 'evaluations'):
            self.progress[key].publish(Int64(data=int(row[key])))
        for key in ('best', 'mean', 'worst', 'elapsed_s', 'best_chattering', 'hypervolume'):
            if key not in row:   # the last two: objective pareto only
                continue
            value = row[key]
            self.progress[key].publish(Float64(data=float(value if value is not None
                                                          else math.inf)))
        genes = Float64MultiArray(data=[float(v) for v in row['best_x']])
        names = row.get('gene_names', GENE_NAMES)
        genes.layout.dim = [MultiArrayDimension(label=','.join(names), size=len(names),
                                                stride=len(names))]
        self.progress['best_x'].publish(genes)


class NodeSink:
    """The optimizer node's topics as the sink of a run (run.SilentSink says what a
    sink is)."""

    def __init__(self, node):
        self.node = node

    def progress(self, row):
        self.node.publish_progress(row)

    def episode(self, marker):
        self.node.episode_publisher.publish(marker)

    def topic(self, key):
        publisher = (self.node.episode_publisher if key == 'episode'
                     else self.node.progress[key])
        return publisher.topic_name


def worker_pools(node, executor, settings):
    """The node's WorkerPool of a run's workers (tuning.Tuning's `workers`)."""
    def workers(scenario, namespaces, log_dir):
        return WorkerPool(node, executor, scenario, namespaces, settings.spawn_workers,
                          log_dir=log_dir, stall_timeout=settings.stall_timeout,
                          composed=settings.compose_workers)
    return workers


def command_line(argv):
    """The command that started the optimizer, as a user types it (result.json keeps it)."""
    return ' '.join(['ros2 run cyl_arm_ga optimizer', *(shlex.quote(a) for a in argv[1:])])


def _stopped(stop, run):
    where = run.directory.given if run else '(none yet)'
    print(f'optimizer: stopped by {stop}; checkpoint kept in {where} '
          f'(continue with -p resume:=true -p output_dir:={where})', file=sys.stderr)
    return 130


def main(args=None):
    # Our own handlers: SIGINT/SIGTERM end the run through the same clean path.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signals = StopSignals()
    signals.install()
    node = None
    run = None
    code = 0
    try:
        node = OptimizerNode()
        settings = node.settings(command_line(sys.argv if args is None else args))
        executor = signals.guarded(make_executor(node.context))
        executor.add_node(node)
        run = Tuning(settings, out=lambda text: print(text, flush=True), sink=NodeSink(node),
                     logger=node.get_logger(), workers=worker_pools(node, executor, settings))
        result = run()
        closing = pareto_summary if run.objective == 'pareto' else summary
        print(closing(result.record, run.directory.given), flush=True)
    except (SettingsError, RunDirectoryError) as error:
        print(f'optimizer: {error}', file=sys.stderr)
        code = 2
    except Stop as stop:
        code = _stopped(stop, run)
    except (VerificationError, NoWorkers) as error:
        print(f'optimizer: {type(error).__name__}: {error}', file=sys.stderr)
        code = 1
    except OSError as error:
        where = run.directory.given if run else ''
        print(f'optimizer: stopped, cannot write the run ({error}); the last checkpoint in '
              f'{where} is intact', file=sys.stderr)
        code = 1
    except Exception as error:
        # A signal that lands inside a C extension (e.g. rclpy's deserialize) comes back
        # wrapped in the extension's own error: it is still the user's stop.
        stop = error.__cause__ or error.__context__
        if not isinstance(stop, Stop):
            raise
        code = _stopped(stop, run)
    finally:
        signals.ignore()
        if run is not None:
            run.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)
