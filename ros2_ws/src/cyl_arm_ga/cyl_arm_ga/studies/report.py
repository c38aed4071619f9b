"""The comparison report: the metrics table (markdown, CSV, JSON), the figures, report.md.

Everything is drawn from a comparison_bag.Comparison, i.e. from the bag, so that
`compare --from-bags` writes the same report without running anything.
"""

import csv
import json
import os

from cyl_arm_ga.strict_json import json_safe
from cyl_arm_ga.studies import figures
from cyl_arm_ga.studies.report_deployment import deployment_section
from cyl_arm_smc.laws import GENE_NAMES


METRIC_COLUMNS = ('ise', 'normalized_ise', 'iae', 'itae', 'e_max', 'chattering', 'tau_peak')
METRIC_TITLES = {'ise': 'ISE', 'normalized_ise': 'ISE/T', 'iae': 'IAE', 'itae': 'ITAE',
                 'e_max': 'e_max', 'chattering': 'chattering', 'tau_peak': 'τ_peak'}
# The paper's peak errors under the joint-3 disturbance (its Section 5), and the scenarios
# with SPEC 4's stand-in for that disturbance.
PAPER_PEAK_ERRORS = {'Conventional SMC': 0.5303, 'Fuzzy-SMC': 0.5585}
PAPER_DISTURBED = ('paper_disturbed', '1khz_disturbed')
# One title per kind of report: with a deployment section it answers how tuned gains run in
# a real loop; without one it reproduces the paper's comparison.
TITLES = {'paper': 'Reproducing the paper: GA-SMC against Table 2, conventional SMC and '
                   'Fuzzy-SMC',
          'deployment': 'Tuning for deployment: the GA\'s chosen gains against the presets '
                        'under delay, actuator limits and unseen plants'}


def table_rows(episodes):
    """One flat row per episode: status, every SPEC 3 metric summed and per joint."""
    rows = []
    for e in episodes:
        row = {'scenario': e.scenario.name, 'controller': e.controller,
               'gains_source': e.marker.get('gains_source', ''), 'law': e.marker['law'],
               'status': 'diverged' if e.diverged else 'ok', 'reason': e.reason,
               'diverged_at': e.diverged_at, 'steps': e.marker.get('steps'),
               **{name: e.marker['gains'][name] for name in GENE_NAMES}}
        for metric in METRIC_COLUMNS:
            row[metric] = e.metrics.get(metric)
            per_joint = e.metrics.get(f'{metric}_per_joint') or [None] * 3
            if metric != 'normalized_ise':
                for j, value in enumerate(per_joint):
                    row[f'{metric}_j{j + 1}'] = value
        row['ros_vs_twin'] = e.marker.get('twin_max_relative_difference')
        row['bag_vs_live'] = e.live_difference
        row['problems'] = '; '.join(e.problems)
        rows.append(row)
    return rows


def write_tables(episodes, directory):
    """metrics.csv (flat rows) and metrics.json (rows with the metrics as evaluate prints
    them); returns the rows."""
    rows = table_rows(episodes)
    with open(os.path.join(directory, 'metrics.csv'), 'w', newline='') as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]), lineterminator='\n')
        writer.writeheader()
        for row in rows:
            writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})
    detailed = [{'scenario': e.scenario.name, 'controller': e.controller,
                 'gains': e.marker['gains'], 'law': e.marker['law'],
                 'boundary_layer': e.marker['boundary_layer'], 'phi_s': e.marker['phi_s'],
                 'phi_r': e.marker['phi_r'], 'gains_source': e.marker.get('gains_source'),
                 'diverged': e.diverged, 'reason': e.reason, 'diverged_at': e.diverged_at,
                 'metrics': e.metrics, 'ros_vs_twin': e.marker.get('twin_max_relative_difference'),
                 'bag_vs_live': e.live_difference, 'problems': e.problems}
                for e in episodes]
    with open(os.path.join(directory, 'metrics.json'), 'w') as stream:
        json.dump(json_safe(detailed), stream, indent=2)
        stream.write('\n')
    return rows


def _number(value, digits=4):
    if value is None:
        return '—'
    return f'{value:.{digits}g}'


def _status(row):
    if row['status'] == 'diverged':
        return f'**diverged** ({row["reason"]} at t = {row["diverged_at"]:g} s)'
    return 'ok' + (f' ({row["problems"]})' if row['problems'] else '')


def markdown_tables(rows):
    """The summed table and the per-joint table, as markdown lines."""
    lines = ['| scenario | controller | ISE | ISE/T | IAE | ITAE | e_max | chattering | '
             'τ_peak | status |', '|---|---|---:|---:|---:|---:|---:|---:|---:|---|']
    for row in rows:
        lines.append(f'| {row["scenario"]} | {row["controller"]} | '
                     + ' | '.join(_number(row[m]) for m in METRIC_COLUMNS)
                     + f' | {_status(row)} |')
    lines += ['', 'Per joint (θ1 / q2 / q3; joint 1 in rad and N·m, joints 2 and 3 in m and N):',
              '', '| scenario | controller | ' + ' | '.join(
                  METRIC_TITLES[m] for m in METRIC_COLUMNS if m != 'normalized_ise') + ' |',
              '|---|---|' + '---|' * (len(METRIC_COLUMNS) - 1)]
    for row in rows:
        cells = [' / '.join(_number(row[f'{m}_j{j}'], 3) for j in (1, 2, 3))
                 for m in METRIC_COLUMNS if m != 'normalized_ise']
        lines.append(f'| {row["scenario"]} | {row["controller"]} | ' + ' | '.join(cells)
                     + ' |')
    return lines


def paper_lines(rows):
    """The peak errors under the disturbance next to the paper's."""
    disturbed = [r for r in rows if r['scenario'].endswith('_disturbed')]
    if not disturbed:
        return []
    lines = ['| scenario | controller | e_max after the onset (measured) | paper |',
             '|---|---|---:|---:|']
    for row in disturbed:
        paper = (PAPER_PEAK_ERRORS.get(row['controller'])
                 if row['scenario'] in PAPER_DISTURBED else None)
        measured = (_status(row) if row['status'] == 'diverged' else _number(row['e_max']))
        lines.append(f'| {row["scenario"]} | {row["controller"]} | {measured} | '
                     f'{_number(paper) if paper else "—"} |')
    return lines


def _scenario_lines(scenarios):
    lines = ['| scenario | Δ [s] | substeps | T [s] | disturbance | e_max from [s] |',
             '|---|---:|---:|---:|---|---:|']
    for s in scenarios:
        disturbance = '; '.join(
            f'joint {d["joint"]} {d["shape"]} {d["magnitude"]:g} N for '
            f'{d["start"]:g} ≤ t < {d["start"] + d["duration"]:g} s'
            for d in s.disturbances) or 'none'
        lines.append(f'| {s.name} | {s.dt:g} | {s.substeps} | {s.duration:g} | {disturbance} '
                     f'| {s.error_window_start:g} |')
    return lines


def _gains_lines(episodes):
    seen = {}
    for e in episodes:
        key = (e.controller, tuple(e.marker['gains'].values()), e.marker['law'])
        seen.setdefault(key, (e, []))[1].append(e.scenario)
    lines = ['| controller | law | ' + ' | '.join(GENE_NAMES) + ' | max a/b [1/s] | '
             'max a·Δ/b | source |', '|---|---|' + '---:|' * (len(GENE_NAMES) + 2) + '---|']
    for (name, genes, law), (e, scenarios) in seen.items():
        extra = (f' (Φs = {e.marker["phi_s"]:g}, Φr = {e.marker["phi_r"]:g})'
                 if law == 'fuzzy_smc' else '')
        ratio = max(genes[2 * i] / genes[2 * i + 1] for i in range(3))
        steps = ', '.join(f'{ratio * dt:.3g} (Δ = {dt:g} s)'
                          for dt in dict.fromkeys(s.dt for s in scenarios))
        lines.append(f'| {name} | {law}{extra} | ' + ' | '.join(f'{g:.6g}' for g in genes)
                     + f' | {ratio:.4g} | {steps} | {e.marker.get("gains_source", "")} |')
    lines += ['', 'On the sliding surface the error obeys ė = −(a/b)·e; sampled with period Δ '
              'and the command held, that is e_{k+1} ≈ (1 − a·Δ/b)·e_k, which grows once '
              'a·Δ/b > 2. The GA\'s best ISE sits near that edge (SPEC 5); gains tuned at '
              '10 kHz are past it at 1 kHz (Table 2: joint 3 has a/b ≈ 8300 1/s).']
    return lines


def _robustness_lines(study):
    lines = ['| scenario | controller | diverged | ISE median [IQR] | e_max median [IQR] | '
             'chattering median |', '|---|---|---:|---|---|---:|']
    import numpy as np
    for scenario, entry in study['scenarios'].items():
        for name, values in entry['controllers'].items():
            cells = []
            for metric in ('ise', 'e_max', 'chattering'):
                data = np.array([v for v in values[metric] if v is not None])
                if not len(data):
                    cells.append('—')
                    continue
                q1, q2, q3 = np.percentile(data, (25, 50, 75))
                cells.append(f'{q2:.4g} [{q1:.4g}, {q3:.4g}]' if metric != 'chattering'
                             else f'{q2:.4g}')
            lines.append(f'| {scenario} | {name} | {sum(values["diverged"])}/{study["n"]} | '
                         + ' | '.join(cells) + ' |')
    return lines


def _tradeoff_lines(study):
    lines = ['| chattering weight w | ISE | chattering | generations | gains (c1…c6, λ1…λ3) |',
             '|---:|---:|---:|---:|---|']
    for run in study['runs']:
        genes = ', '.join(f'{v:.3g}' for v in run['genes'].values())
        lines.append(f'| {run["chattering_weight"]:g} | {_number(run["ise"])} | '
                     f'{_number(run["chattering"])} | {run["generations"]} | {genes} |')
    return lines


def _paper_model_lines(study):
    """The printed model of SPEC 1.2: where each episode meets its singular M."""
    zeros = ', '.join(f'{r:.3f}' for r in study['diagonal_zeros'])
    lines = ['## The printed model (`paper`, SPEC 1.2)', '',
             'The same controllers on the matrices of the paper\'s Section 5 as printed (plant '
             'and nominal model), twin episodes (`evaluate --model paper` gives the same over '
             'ROS). That M is not symmetric and is indefinite: det M = m3·(M11·M33 − M13·M31) '
             f'changes sign on θ1 = q3 ∈ [−1, 1] at {zeros}. The simulator ends an episode at '
             'the control period in which an RK4 stage meets a singular M (rcond < 1e-9, a '
             'non-finite solve, or det M of the other sign than at the start).', '',
             '| scenario | controller | status | q = (θ1, q2, q3) at the last sample |',
             '|---|---|---|---|']
    for name, entry in study['scenarios'].items():
        for controller, e in entry['controllers'].items():
            status = (f'**diverged** ({e["reason"]} at t = {e["diverged_at"]:g} s)'
                      if e['diverged'] else 'ok (runs to T)')
            position = ', '.join(f'{v:.4f}' for v in e['position'])
            lines.append(f'| {name} | {controller} | {status} | ({position}) |')
    lines += ['', 'det M along the reference θ1d = q2d = q3d = sin(2πt + π/2), at the samples:',
              '', '| scenario | det M at q(0) | min | max | changes sign at t [s] |',
              '|---|---:|---:|---:|---|']
    for name, entry in study['scenarios'].items():
        changes = ', '.join(f'{t:.4f}' for t in entry['reference_sign_changes']) or 'never'
        lines.append(f'| {name} | {entry["det_at_start"]:.4g} | {entry["det_min"]:.4g} | '
                     f'{entry["det_max"]:.4g} | {changes} |')
    return lines + ['']


def _image(path, directory, caption):
    return [f'![{caption}]({os.path.relpath(path, directory)})', '', f'*{caption}*', '']


def title(comparison):
    """The report's title: TITLES['deployment'] with a deployment study, else the paper's."""
    return TITLES['deployment' if comparison.studies.get('deployment') else 'paper']


def _header_lines(comparison, rows, command, redrawn):
    """The title, where the episodes come from, the scenarios, the gains and the metric tables."""
    episodes = comparison.episodes
    run = comparison.runs[0] if comparison.runs else {}
    lines = [f'# {title(comparison)}', '']
    lines += [f'- Command: `{run.get("command", "?")}`',
              f'- Machine: {run.get("machine", "?")}']
    if redrawn:
        lines += [f'- Redrawn from the bag(s) {", ".join(comparison.bags)} by `{command}`']
    lines += ['- Every episode ran over ROS (spawned `sim` + `smc` workers, lockstep) and is '
              'recorded in the bag the command writes (`bag/`); the table and figures are '
              'computed from the recorded `joint_states` and `smc/*` topics. Each episode '
              'was also run on the twin: largest relative difference of any metric over ROS '
              'vs twin: '
              f'{_number(max((r["ros_vs_twin"] or 0.0) for r in rows), 2)}; '
              'bag vs live metrics: '
              f'{_number(max(r["bag_vs_live"] for r in rows), 2)}.', '',
              '## Scenarios', '', *_scenario_lines(_scenarios_of(episodes)), '',
              '## Controllers and gains', '', *_gains_lines(episodes), '',
              '## Metrics (SPEC 3)', '',
              'Summed over the joints (e_max and τ_peak: the largest joint). ISE, IAE, ITAE '
              'mix rad and m as the paper does; chattering = (1/T)·Σ|Δτ| grows like 1/Δ, so '
              'compare it at equal Δ only. Also in `metrics.csv` and `metrics.json`.', '',
              *markdown_tables(rows), '']
    paper = paper_lines(rows)
    if paper:
        lines += ['## Peak error under the joint-3 disturbance, next to the paper', '',
                  *paper, '',
                  'The paper does not state its disturbance; SPEC 4 chose the 4500 N, 0.1 s '
                  'pulse so that the conventional SMC lands near the paper\'s 0.5303. The '
                  'conventional SMC and Fuzzy-SMC here stand for the paper\'s [23] and [24], '
                  'whose gains it does not give (SPEC 2).', '']
    return lines


def _scenarios_of(episodes):
    """The episodes' scenarios, each once, in the order they first appear."""
    scenarios = []
    for e in episodes:
        if e.scenario.name not in [s.name for s in scenarios]:
            scenarios.append(e.scenario)
    return scenarios


def _scenario_figure_lines(episodes, directory, figure_dir):
    """Per scenario: trajectories, errors, their zoom, torques and sliding variables."""
    lines = ['## Figures', '']
    for scenario in _scenarios_of(episodes):
        chosen = [e for e in episodes if e.scenario.name == scenario.name]
        paths = figures.scenario_figures(chosen, scenario, figure_dir)
        disturbed = bool(scenario.disturbances)
        window = ' The shaded band is the disturbance window.' if disturbed else ''
        lines += [f'### {scenario.name}', '']
        lines += _image(paths['trajectories'], directory,
                        f'Joint trajectories against the reference, {scenario.name} '
                        f'(the paper\'s Fig. {6 if disturbed else 4}).{window}')
        lines += _image(paths['errors'], directory,
                        f'Tracking errors, {scenario.name} (the paper\'s Fig. '
                        f'{7 if disturbed else 5}).{window}')
        lines += _image(paths['errors_zoom'], directory,
                        f'Tracking errors from t = {scenario.error_window_start:g} s, where '
                        f'e_max is taken, {scenario.name}.{window}')
        lines += _image(paths['torques'], directory,
                        f'Applied torque/force per joint, {scenario.name} (symlog): the whole '
                        f'episode as range and mean per bin, and a window sample by sample.'
                        f'{window}')
        lines += _image(paths['sliding'], directory,
                        f'Sliding variables s/b, {scenario.name} (symlog): the whole episode as '
                        f'range and mean per bin, and a window sample by sample.{window}')
    return lines


def _convergence_lines(histories, directory, figure_dir):
    if not histories:
        return []
    path = figures.convergence(histories, os.path.join(figure_dir, 'ga_convergence.png'))
    lines = ['### GA convergence', '']
    for history in histories:
        result = history['result']
        lines.append(f'- GA on `{history["scenario"]}` (twin, seed {result["seed"]}): '
                     f'best ISE {result["best_fitness"]:.6g} after {result["generations"]} '
                     f'generations, {result["evaluations"]} evaluations, '
                     f'{result["message"]} Run directory: `{history["directory"]}`.')
    return lines + ['', *_image(path, directory, 'GA convergence: the best fitness so far and '
                                'the median of each generation\'s bounded episodes; the '
                                'diverged individuals (fitness 1e6) counted, not plotted '
                                '(history.csv, recorded in the bag)')]


def _robustness_section(robustness, directory, figure_dir):
    if not robustness:
        return []
    path = figures.robustness(robustness, os.path.join(figure_dir, 'robustness.png'))
    return ['## Beyond the paper: robustness (Monte Carlo on the twin)', '',
            f'{robustness["n"]} plants per scenario, the same for every controller '
            f'(seed {robustness["seed"]}): m2, m3 and I1 each scaled by '
            f'U(1 ± {robustness["mass_range"]:g}) against the controller\'s nominal '
            f'model, viscous friction Fv ~ U(0, {robustness["friction_max"]}) '
            '(N·m·s/rad, N·s/m, N·s/m), not compensated by the controller. '
            '**Measurement noise is not part of this study: the simulator does not '
            'implement it** (SPEC 4 allows it; nothing here fakes it).', '',
            *_robustness_lines(robustness), '',
            *_image(path, directory, 'Each controller\'s metric distribution over the '
                    'perturbed plants (box: quartiles, whiskers 1.5 IQR)')]


def _tradeoff_section(tradeoff, directory, figure_dir):
    if not tradeoff:
        return []
    path = figures.tradeoff(tradeoff, os.path.join(figure_dir, 'tradeoff.png'))
    return ['## Beyond the paper: the chattering trade-off', '',
            f'A GA (population {tradeoff["population_size"]}, at most '
            f'{tradeoff["max_generations"]} generations, seed {tradeoff["seed"]}) on '
            f'`{tradeoff["scenario"]}` for each weight w of the fitness '
            f'ISE + w·chattering (+ {tradeoff["torque_weight"]:g}·Σ τ_peak), twin '
            'episodes of the sign law. The paper\'s fitness is w = 0.', '',
            *_tradeoff_lines(tradeoff), '',
            *_image(path, directory, 'ISE against chattering of the GA\'s best for each '
                    'weight, with the presets for reference')]


def _reproduce_lines(comparison):
    """The commands that write this report again (run from where the first one ran)."""
    run = comparison.runs[0] if comparison.runs else {}
    front = (comparison.studies.get('deployment') or {}).get('front') or {}
    tuning = ([f'- The deployment tuning, into the run directory `{front["directory"]}`: '
               f'`{front["command"]}`'] if front.get('command') else [])
    return ['## Reproduce', '', 'From the directory the commands ran in (their paths are '
            'as given there):', '', *tuning,
            f'- This report, its tables and figures, and the bag of its episodes (`bag/`): '
            f'`{run.get("command", "ros2 run cyl_arm_ga compare")}`',
            f'- Redraw from that bag, running nothing: `ros2 run cyl_arm_ga compare '
            f'--from-bags {" ".join(comparison.bags) if comparison.bags else "DIR"}`',
            '- One row of the table: `ros2 run cyl_arm_ga evaluate --scenario NAME '
            '--preset PRESET` (or `--params-file best_gains.yaml`), same numbers.', '']


def write_report(comparison, directory, command, redrawn=False):
    """Figures, tables and report.md of `comparison` in `directory`; returns report.md."""
    os.makedirs(directory, exist_ok=True)
    figure_dir = os.path.join(directory, 'figures')
    os.makedirs(figure_dir, exist_ok=True)
    rows = write_tables(comparison.episodes, directory)
    lines = _header_lines(comparison, rows, command, redrawn)
    lines += _scenario_figure_lines(comparison.episodes, directory, figure_dir)
    lines += _convergence_lines(comparison.ga_histories, directory, figure_dir)
    lines += _robustness_section(comparison.studies.get('robustness'), directory, figure_dir)
    lines += _tradeoff_section(comparison.studies.get('tradeoff'), directory, figure_dir)
    if comparison.studies.get('paper_model'):
        lines += _paper_model_lines(comparison.studies['paper_model'])
    deployment = comparison.studies.get('deployment')
    if deployment:
        lines += deployment_section(deployment, directory, figure_dir)
    lines += _reproduce_lines(comparison)
    path = os.path.join(directory, 'report.md')
    with open(path, 'w') as stream:
        stream.write('\n'.join(lines))
    return path
