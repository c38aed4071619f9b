"""`ros2 run cyl_arm_ga realtime_check`: the check a user makes before trusting a gain set.

    realtime_check --params-file runs/<run>/best_gains.yaml
    realtime_check --preset conventional_smc --duration 10 --output-dir reports/rt

It starts `sim` in its default `realtime` mode with `scenario:=1khz_deploy` (the actuator limits
and plant of the scenario; no artificial delay: the loop's own latency is the delay) and
`smc --params-file FILE`, as a user would in two shells, resets the sim once the loop is
connected, records the worker's topics into a bag, and reports from the recorded
`joint_states`: the ISE over the first 2 s next to the twin's prediction (the 1khz_deploy
episode, one period of delay), and whether the arm stayed bounded for the whole duration.
The result is printed as JSON and written to `<output-dir>/realtime_check.json`.
"""

import argparse
from dataclasses import asdict
from dataclasses import dataclass
import os
import sys
import time

import numpy as np

from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_ga.strict_json import dumps
from cyl_arm_interface.parameters import config_path
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.presets import config_from_parameters
from cyl_arm_smc.presets import parameters_from_file
from cyl_arm_smc.presets import PRESETS
from cyl_arm_smc.reference import paper_reference
from cyl_arm_smc.reference import reference_samples


NAMESPACE = '/cyl_arm_realtime_check'
START_TIMEOUT = 60.0   # s for the sim and smc to come up (the first start compiles kernels)
ISE_WINDOW = 2.0       # s: the ISE of the twin's 2 s episode
TOLERANCE = 0.3        # relative: the realtime ISE within ±30 % of the twin's
# The twin's 1khz_deploy episode applies each τ one period late. A loop that applied more
# than a tenth of the window's torques later than that did not run the loop the twin
# predicts (a host whose CPUs are busy with other work can lag tens of periods), so its ISE
# is not compared.
KEPT_DELAY_P90 = 1.0   # periods


@dataclass
class RealtimeCheck:
    """What the realtime loop did, next to the twin's prediction."""

    params_file: str
    scenario: str
    duration: float           # s of simulated time asked for
    sim_time: float           # s of simulated time recorded
    bounded: bool             # ran the whole duration without diverging
    reason: str               # the sim's divergence reason, '' if none
    missing_states: int       # stamps absent from the recorded stream
    ise: float                # over the first ISE_WINDOW s (None if not reached)
    twin_ise: float           # the twin's 1khz_deploy episode (None if it diverges)
    ratio: float              # ise / twin_ise
    within_tolerance: bool    # bounded, timing kept and |ratio − 1| <= TOLERANCE
    delay_periods: dict       # percentiles of the applied τ's delay (loop_delay)
    window_delay_periods: dict  # the same over the ISE window
    timing_kept: bool         # the window's p90 delay <= KEPT_DELAY_P90
    wall_time_s: float
    bag: str

    def to_json(self):
        return dumps(asdict(self), indent=2)


def analyse(stamps_ns, positions, scenario, window=ISE_WINDOW, reference=None):
    """(ISE over [0, window), missing stamps, recorded sim time) of a realtime stream that
    starts at the reset (stamp 0); duplicates are dropped, gaps counted."""
    reference = paper_reference() if reference is None else reference
    stamps_ns, first = np.unique(np.asarray(stamps_ns, dtype=np.int64), return_index=True)
    positions = np.asarray(positions, dtype=float)[first]
    k = stamps_ns // scenario.period_ns
    missing = int(k[-1] + 1 - len(k)) if len(k) else 0
    in_window = stamps_ns < round(window * 1e9)
    t = stamps_ns[in_window] / 1e9
    e = reference_samples(t, reference) - positions[in_window]
    reached = len(k) and k[-1] * scenario.dt >= window
    ise = float(scenario.dt * np.sum(e * e)) if reached else None
    return ise, missing, float(stamps_ns[-1] / 1e9) if len(k) else 0.0


def loop_delay(stamps_ns, efforts, answers, period_ns, limit, periods=None):
    """Percentiles of the delay (control periods) of the τ the sim applied: the effort of
    state k + 1 was applied over period k; the command it came from (matched by value,
    clipped to the actuator limits) answered state j, so its delay is k − j (0: in time).
    `periods`: only the first that many periods (None: all)."""
    clipped = {tuple(float(min(lim, max(-lim, v))) for v, lim in zip(values, limit)): stamp
               for values, stamp in answers.items()}
    delays = [k - clipped[effort] // period_ns
              for k, effort in enumerate(efforts[1:periods if periods is None else periods + 1])
              if effort in clipped]
    if not delays:
        return {}
    p50, p90, p99, worst = np.percentile(delays, (50, 90, 99, 100))
    return {'p50': float(p50), 'p90': float(p90), 'p99': float(p99), 'max': float(worst),
            'matched': len(delays)}


def twin_prediction(scenario, config):
    twin = Twin(scenario, law=config.law, boundary_layer=config.boundary_layer,
                phi_s=config.phi_s, phi_r=config.phi_r)
    episode = twin.episode(config.genes)
    return None if episode.diverged else episode.metrics['ise']


def result_of(params_file, scenario, duration, recorded, bag):
    """The RealtimeCheck of a finished run (`recorded`: what realtime_loop.run_loop
    returns)."""
    stamps, positions, efforts, answers, reason, wall = recorded
    config = config_from_parameters(parameters_from_file(params_file), source=params_file)
    ise, missing, sim_time = analyse(stamps, positions, scenario)
    twin_ise = twin_prediction(scenario, config)
    bounded = not reason and sim_time >= duration
    ratio = ise / twin_ise if ise is not None and twin_ise else None
    window = loop_delay(stamps, efforts, answers, scenario.period_ns, scenario.actuator_limit,
                        periods=round(ISE_WINDOW / scenario.dt))
    timing_kept = bool(window) and window['p90'] <= KEPT_DELAY_P90
    return RealtimeCheck(
        params_file=params_file, scenario=scenario.name, duration=duration, sim_time=sim_time,
        bounded=bounded, reason=reason, missing_states=missing, ise=ise, twin_ise=twin_ise,
        ratio=ratio, within_tolerance=bool(bounded and timing_kept and ratio is not None
                                           and abs(ratio - 1.0) <= TOLERANCE),
        delay_periods=loop_delay(stamps, efforts, answers, scenario.period_ns,
                                 scenario.actuator_limit),
        window_delay_periods=window, timing_kept=timing_kept, wall_time_s=wall, bag=bag)


def realtime_check(params_file, scenario_name='1khz_deploy', duration=10.0, output_dir='.',
                   namespace=NAMESPACE):
    """Run the realtime loop of `params_file` for `duration` s of simulated time, recorded
    into `<output_dir>/bag`; returns a RealtimeCheck."""
    from cyl_arm_ga.workers.realtime_loop import run_loop
    scenario = get_scenario(scenario_name)
    config_from_parameters(parameters_from_file(params_file), source=params_file)  # refuse
    bag = os.path.join(output_dir, 'bag')
    recorded = run_loop(params_file, scenario, duration, bag, namespace)
    result = result_of(params_file, scenario, duration, recorded, bag)
    with open(os.path.join(output_dir, 'realtime_check.json'), 'w') as stream:
        stream.write(result.to_json() + '\n')
    return result


def build_parser():
    parser = argparse.ArgumentParser(
        prog='realtime_check', description='Run sim (realtime) + smc --params-file FILE as a '
        'user would, record a bag, and report the ISE over the first 2 s against the twin '
        'and whether the arm stayed bounded.')
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('--params-file', metavar='FILE', help='gains to load into smc')
    source.add_argument('--preset', choices=PRESETS, help='a shipped preset')
    parser.add_argument('--scenario', default='1khz_deploy')
    parser.add_argument('--duration', type=float, default=10.0,
                        help='simulated seconds to stay bounded for (default 10)')
    parser.add_argument('--output-dir', default=None,
                        help='where the bag and realtime_check.json go (default '
                        'reports/realtime_check_<time>)')
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if not (args.duration >= ISE_WINDOW):
        parser.error(f'--duration must be >= {ISE_WINDOW:g} s (the ISE window), '
                     f'got {args.duration}')
    try:
        get_scenario(args.scenario)
        path = args.params_file or config_path(f'{args.preset}.yaml', package='cyl_arm_smc')
        config_from_parameters(parameters_from_file(path), source=path)
    except (ValueError, OSError) as error:
        parser.error(str(error))
    output_dir = os.path.normpath(args.output_dir or os.path.join(
        'reports', time.strftime('realtime_check_%Y-%m-%d_%H-%M-%S')))
    if os.path.exists(os.path.join(output_dir, 'bag')):
        parser.error(f'{output_dir} already holds a bag; choose another --output-dir')
    os.makedirs(output_dir, exist_ok=True)
    result = realtime_check(path, args.scenario, args.duration, output_dir)
    print(result.to_json())
    if not result.timing_kept:
        p90 = result.window_delay_periods.get('p90', float('nan'))
        print(f'realtime_check: the loop did not keep its period: over the first '
              f'{ISE_WINDOW:g} s the 90th percentile of the applied torques\' delay was '
              f'{p90:g} periods (the twin assumes 1), so its ISE is not compared; run it on '
              'a quieter host', file=sys.stderr)
    return 0 if result.within_tolerance else 1


if __name__ == '__main__':
    sys.exit(main())
