"""The "deployment" section of the compare report: the chosen gain set against the presets
on the acceptance plants under deployment conditions, its front, its realtime check."""

import os

from cyl_arm_ga.plotting.front import front_figure
from cyl_arm_ga.studies import figures
from cyl_arm_ga.studies.deployment import BASELINES
from cyl_arm_ga.studies.deployment import CHOSEN
from cyl_arm_ga.studies.deployment import dominance
from cyl_arm_ga.studies.deployment import mean_of


def _number(value, digits=4):
    return '—' if value is None else f'{value:.{digits}g}'


def _image(path, directory, caption):
    return [f'![{caption}]({os.path.relpath(path, directory)})', '', f'*{caption}*', '']


def _table(study):
    lines = ['| scenario | controller | diverged | mean ISE | mean chattering | mean e_max | '
             'mean τ_peak |', '|---|---|---:|---:|---:|---:|---:|']
    for scenario, entry in study['scenarios'].items():
        for name, values in entry['controllers'].items():
            cells = [_number(mean_of(values[m])) for m in study['metrics']]
            lines.append(f'| {scenario} | {name} | {sum(values["diverged"])}/{study["n"]} | '
                         + ' | '.join(cells) + ' |')
    return lines


def _dominance_lines(study):
    lines = []
    for preset, row in dominance(study).items():
        ise, chattering, e_max = (row['checks'][k] for k in ('ise', 'chattering', 'e_max'))
        verdict = 'dominates it' if row['dominates'] else '**does not dominate it**'
        lines.append(
            f'- Against {preset}: mean ISE {_number(ise[0])} vs {_number(ise[1])}, mean '
            f'chattering {_number(chattering[0], 3)} vs {_number(chattering[1], 3)} '
            f'(1khz_deploy), mean e_max after the onset {_number(e_max[0])} vs '
            f'{_number(e_max[1])} (1khz_deploy_disturbed): the chosen point {verdict}.')
    return lines


def _claim_lines(study):
    """The paper's chattering claim, answered with the measured means."""
    nominal = study['scenarios'].get('1khz_deploy', {}).get('controllers', {})
    chosen = nominal.get(CHOSEN)
    if chosen is None:
        return []
    ours = mean_of(chosen['chattering'])
    parts = [f'{name} {mean_of(nominal[name]["chattering"]) / ours:.3g}×' for name in BASELINES
             if name in nominal and ours]
    table2 = nominal.get('Table 2')
    paper_gains = (f' The paper\'s own GA gains (Table 2, tuned for ISE alone) reach a mean '
                   f'ISE of {_number(mean_of(table2["ise"]))} here, '
                   f'{sum(table2["diverged"])}/{study["n"]} diverged, with the actuators '
                   'saturated.' if table2 else '')
    return [f'The paper claims GA-SMC "reduces the chattering effect". Tuned for deployment '
            f'(both objectives, delay and limits in the loop), the GA\'s chosen point has a '
            f'mean chattering of {_number(ours, 3)} on the {study["n"]} acceptance plants '
            f'(1khz_deploy); the presets chatter {", ".join(parts)} as much.' + paper_gains]


def _realtime_lines(realtime):
    if not realtime:
        return []
    bounded = (f'stayed bounded for the {realtime["duration"]:g} s asked (recorded: '
               f'{realtime["sim_time"]:.3g} s)' if realtime['bounded'] else
               f'**did not stay bounded for {realtime["duration"]:g} s** '
               f'({realtime["reason"] or "stopped early"}, recorded: '
               f'{realtime["sim_time"]:.3g} s)')
    return [f'`sim` in realtime mode (`scenario:={realtime["scenario"]}`, no artificial delay) '
            f'with `smc --params-file {realtime["params_file"]}`, recorded in '
            f'`{realtime["bag"]}`: the arm {bounded}; ISE over the first 2 s '
            f'{_number(realtime["ise"])} '
            f'against the twin\'s {_number(realtime["twin_ise"])} (ratio '
            f'{_number(realtime["ratio"], 3)}; ±30 % asked: '
            f'{_verdict(realtime)}); '
            f'{realtime["missing_states"]} states missing from the recording.' + _lag(realtime)]


def _verdict(realtime):
    if not realtime.get('timing_kept', True):
        return 'not compared: the loop did not keep its period'
    return 'met' if realtime['within_tolerance'] else 'not met'


def _lag(realtime):
    delay = realtime.get('delay_periods') or {}
    if not delay:
        return ''
    return (f' The loop\'s own delay (periods between the state a command answered and the '
            f'period it was applied over, {delay["matched"]} periods matched): median '
            f'{delay["p50"]:g}, 99th percentile {delay["p99"]:g}, worst {delay["max"]:g}.')


def _front_lines(front, directory, figure_dir):
    if not front or not front.get('f'):
        return []
    path = front_figure(front['f'], front['chosen'], front['presets'],
                        front['chattering_limit'],
                        f'Tuning for deployment (one-period delay, actuator limits): the front '
                        f'over {front["plants"]} tuning plants of seed {front["plant_seed"]}',
                        os.path.join(figure_dir, 'front.png'))
    where = f' (run directory `{front["directory"]}`)' if front.get('directory') else ''
    return _image(path, directory, f'The front of the deployment tuning{where}, with the '
                  'presets on the same tuning plants and the chattering limit')


def deployment_section(study, directory, figure_dir):
    """Markdown lines of the deployment section (draws its figures into figure_dir)."""
    chosen = study['chosen']
    gains = ', '.join(f'{k} {v:.4g}' for k, v in chosen['gains'].items())
    boxes = figures.deployment_boxes(study, os.path.join(figure_dir, 'deployment.png'))
    return ['## Deployment: gains a real arm can run (SPEC 4.1, 5.1)', '',
            f'The chosen point ({chosen["source"]}): law {chosen["law"]}, boundary layer '
            f'φ = {chosen["boundary_layer"]:.4g}, {gains}. Against the presets on the '
            f'{study["n"]} acceptance plants of seed {study["seed"]} (plant 0 nominal; never '
            'seen in tuning), every episode on the twin under deployment conditions '
            '(one-period actuation delay, actuator limits [3000, 6000, 6000]); metrics of '
            'the applied τ, means over the plants that did not diverge.', '',
            *_table(study), '', *_dominance_lines(study), '', *_claim_lines(study), '',
            *_image(boxes, directory, 'Each controller over the acceptance plants, nominal '
                    '(top) and disturbed (bottom); box: quartiles, whiskers 1.5 IQR'),
            *_front_lines(study.get('front'), directory, figure_dir),
            '### Realtime check', '', *(_realtime_lines(study.get('realtime'))
                                        or ['Not run.']), '']
