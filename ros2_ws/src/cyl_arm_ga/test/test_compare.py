"""`ros2 run cyl_arm_ga compare` end to end, as a user runs it, plus its twin studies.

One short comparison (1khz_quick and 1khz_quick_disturbed, --quick GA, tiny studies) runs as a
subprocess over real DDS with spawned workers; its report must hold the figures, the table
and report.md, the table's numbers must be those `evaluate` prints for the same gains and
scenario, and `--from-bags` must rebuild the same table from the bag alone.
"""

from dataclasses import replace
import json
import math
import subprocess

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from cyl_arm_ga.episodes.metrics import METRICS
from cyl_arm_ga.episodes.metrics import relative_difference
from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_ga.studies.comparison_bag import scenario_from_record
from cyl_arm_ga.studies.comparison_bag import scenario_record
from cyl_arm_ga.studies.twin_studies import ChatteringFitness
from cyl_arm_ga.studies.twin_studies import perturbed_plants
from cyl_arm_ga.studies.twin_studies import robustness_study
from cyl_arm_ga.workers.processes import executable
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.presets import load_preset


pytestmark = pytest.mark.ros  # the `compare` executable records its episodes over ROS


SCENARIOS = ('1khz_quick', '1khz_quick_disturbed')
PRESETS = {'Table 2': 'table2', 'Conventional SMC': 'conventional_smc',
           'Fuzzy-SMC': 'fuzzy_smc'}
FIGURE_KINDS = ('trajectories', 'errors', 'errors_zoom', 'torques', 'sliding')


def compare(*arguments, timeout=600):
    return subprocess.run([executable('cyl_arm_ga', 'compare'), *arguments],
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope='module')
def report(tmp_path_factory):
    output = tmp_path_factory.mktemp('compare') / 'report'
    result = compare('--quick', '--scenarios', *SCENARIOS, '--output-dir', str(output),
                     '--robustness', '2', '--tradeoff', '--tradeoff-scenario', '1khz_quick')
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return output


def rows_of(directory):
    with open(directory / 'metrics.json') as stream:
        return {(r['scenario'], r['controller']): r for r in json.load(stream)}


def test_report_holds_figures_table_and_report_md(report):
    text = (report / 'report.md').read_text()
    for name in SCENARIOS:
        assert f'### {name}' in text
        for kind in FIGURE_KINDS:
            figure = report / 'figures' / f'{kind}_{name}.png'
            assert figure.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', figure
            assert f'(figures/{kind}_{name}.png)' in text
    for name in ('ga_convergence', 'robustness', 'tradeoff'):
        assert (report / 'figures' / f'{name}.png').stat().st_size > 10_000
        assert f'(figures/{name}.png)' in text
    assert 'Command: `ros2 run cyl_arm_ga compare --quick' in text
    assert 'Measurement noise is not part of this study' in text
    assert (report / 'metrics.csv').read_text().count('\n') == 1 + 4 * len(SCENARIOS)
    rows = rows_of(report)
    assert set(rows) == {(s, c) for s in SCENARIOS
                         for c in ('GA-SMC', 'Table 2', 'Conventional SMC', 'Fuzzy-SMC')}
    for row in rows.values():
        assert row['ros_vs_twin'] <= 1e-9 and row['bag_vs_live'] == 0.0
        assert not row['problems']


def test_every_episode_is_in_the_bag(report):
    steps = get_scenario('1khz_quick').steps
    with Reader(report / 'bag') as bag:
        counts = {c.topic: c.msgcount for c in bag.connections}
    assert counts['/compare/episode'] == 4 * len(SCENARIOS)
    assert counts['/compare/ga_history'] == 1
    for name in SCENARIOS:
        # Three full episodes and Table 2's, which diverges at the third state (more if the
        # sim resent a state that was not answered in time).
        for topic in ('joint_states', 'smc/reference', 'smc/tracking_error',
                      'smc/sliding_surface'):
            assert counts[f'/compare_{name}/{topic}'] >= 3 * (steps + 1) + 3, topic


def test_diverged_episode_is_a_row_not_a_crash(report):
    row = rows_of(report)[('1khz_quick', 'Table 2')]
    assert row['diverged'] is True and row['reason'] == 'state_bound'
    assert row['diverged_at'] == pytest.approx(0.002)
    assert row['metrics'] == {}
    assert '**diverged** (state_bound at t = 0.002 s)' in (report / 'report.md').read_text()


def test_table_equals_evaluate(report):
    """Rows against `ros2 run cyl_arm_ga evaluate` for the same gains and scenario: every
    controller in the disturbed scenario, and GA-SMC (its run's best_gains.yaml) in both."""
    ga_gains = ['--params-file', str(report / 'ga_1khz_quick' / 'best_gains.yaml')]
    jobs = {('1khz_quick_disturbed', controller): ['--preset', preset]
            for controller, preset in PRESETS.items()}
    jobs.update({(scenario, 'GA-SMC'): ga_gains for scenario in SCENARIOS})
    running = {key: subprocess.Popen([executable('cyl_arm_ga', 'evaluate'), '--scenario',
                                      key[0], *arguments], stdout=subprocess.PIPE, text=True)
               for key, arguments in jobs.items()}
    rows = rows_of(report)
    for key, process in running.items():
        stdout, _ = process.communicate(timeout=300)
        assert process.returncode == 0, key
        evaluated = json.loads(stdout)
        row = rows[key]
        assert row['diverged'] == evaluated['diverged'], key
        if row['diverged']:
            assert row['diverged_at'] == pytest.approx(evaluated['diverged_at']), key
            continue
        assert list(row['gains'].values()) == list(evaluated['gains'].values())
        for metric in (*METRICS, 'normalized_ise'):
            assert relative_difference(row['metrics'][metric], evaluated[metric]) <= 1e-9, \
                (key, metric)
        for metric in METRICS:
            for ours, theirs in zip(row['metrics'][f'{metric}_per_joint'],
                                    evaluated[f'{metric}_per_joint']):
                assert relative_difference(ours, theirs) <= 1e-9, (key, metric)
    assert rows['1khz_quick_disturbed', 'Table 2']['diverged']
    disturbed = rows['1khz_quick_disturbed', 'Conventional SMC']['metrics']
    assert disturbed['e_max'] > rows['1khz_quick', 'Conventional SMC']['metrics']['e_max']


def test_from_bags_rebuilds_the_same_table(report, tmp_path):
    again = tmp_path / 'again'
    result = compare('--from-bags', str(report), '--output-dir', str(again))
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert (again / 'metrics.csv').read_text() == (report / 'metrics.csv').read_text()
    assert rows_of(again) == rows_of(report)
    text = (again / 'report.md').read_text()
    assert 'Redrawn from the bag(s)' in text
    for name in SCENARIOS:
        for kind in FIGURE_KINDS:
            assert (again / 'figures' / f'{kind}_{name}.png').is_file()
    assert (again / 'figures' / 'ga_convergence.png').is_file()


def test_from_bags_finds_episodes_a_starved_recorder_received_in_one_burst(report, tmp_path):
    """The bag again, each worker's messages received at one instant after its scenario (as
    a starved recorder may get several episodes at once): found by their publish times, the
    episodes are the same and the table too."""
    from cyl_arm_bag import BagReader
    from cyl_arm_bag import BagWriter
    reader = BagReader(report / 'bag')
    messages = list(reader.messages())
    burst = {}  # worker namespace -> the last receive time of its messages
    for message in messages:
        if message.topic.startswith('/compare_'):
            namespace = message.topic.split('/')[1]
            burst[namespace] = max(burst.get(namespace, 0), message.log_time)
    with BagWriter(tmp_path / 'burst' / 'bag') as bag:
        for topic in reader.topics:
            bag.add_topic(topic.name, topic.type, topic.offered_qos_profiles,
                          type_description_hash=topic.type_description_hash)
        for message in messages:
            namespace = message.topic.split('/')[1]
            bag.write(message.topic, message.data, burst.get(namespace, message.log_time),
                      message.publish_time)
    again = tmp_path / 'again'
    result = compare('--from-bags', str(tmp_path / 'burst'), '--output-dir', str(again))
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert (again / 'metrics.csv').read_text() == (report / 'metrics.csv').read_text()


def test_from_bags_refuses_a_bag_without_episodes(tmp_path):
    from cyl_arm_bag import BagWriter
    with BagWriter(tmp_path / 'empty'):
        pass
    result = compare('--from-bags', str(tmp_path / 'empty'), '--output-dir',
                     str(tmp_path / 'out'))
    assert result.returncode == 2
    assert 'not a compare bag' in result.stderr


# -- the studies, on the twin (no ROS) ---------------------------------------------------------
def test_chattering_fitness_with_no_weight_is_the_ise():
    scenario = get_scenario('1khz_quick')
    twin = Twin(scenario)
    population = np.array([load_preset('conventional_smc').genes,
                           [5.0, 1.0, 3.0, 0.5, 8.0, 2.0, 10.0, 20.0, 30.0]])
    assert np.array_equal(ChatteringFitness(twin, 0.0)(population), twin.fitness(population))
    weighted = ChatteringFitness(twin, 1e-6)
    fitness = weighted(population)
    for f, genes in zip(fitness, population):
        metrics = twin.episode(genes).metrics
        assert f == pytest.approx(metrics['ise'] + 1e-6 * metrics['chattering'], rel=1e-12)
    with pytest.raises(ValueError):
        ChatteringFitness(twin, -1.0)


def test_perturbed_plants_are_seeded_and_within_bounds():
    scenario = get_scenario('1khz_quick')
    first, again = perturbed_plants(scenario, 5, seed=3), perturbed_plants(scenario, 5, seed=3)
    assert first == again
    assert first != perturbed_plants(scenario, 5, seed=4)
    for plant in first:
        assert all(0.8 <= v <= 1.2 for v in plant.plant_scale.values())
        assert plant.plant_params().m3 != scenario.plant_params().m3
        assert all(f >= 0.0 for f in plant.friction)


def test_robustness_study_runs_every_controller_on_the_same_plants():
    controllers = [(name, load_preset(preset)) for name, preset in PRESETS.items()]
    study = robustness_study([get_scenario('1khz_quick')], controllers, 3, seed=1)
    entry = study['scenarios']['1khz_quick']
    assert len(entry['plants']) == 3
    assert entry['controllers']['Table 2']['diverged'] == [True] * 3
    conventional = entry['controllers']['Conventional SMC']
    assert conventional['diverged'] == [False] * 3
    # A heavier, rubbing plant than the nominal model: the ISE moves away from nominal.
    nominal = Twin(get_scenario('1khz_quick')).episode(load_preset('conventional_smc').genes)
    assert all(not math.isclose(v, nominal.metrics['ise']) for v in conventional['ise'])


def test_scenario_record_round_trip():
    scenario = replace(get_scenario('paper_disturbed'), torque_limit=(math.inf, 500.0, 600.0))
    record = json.loads(json.dumps(scenario_record(scenario)))
    assert scenario_from_record(record) == scenario


def test_report_says_where_each_controller_meets_the_printed_models_singularity(report):
    """The section on model `paper` (SPEC 1.2): the twin's divergence of each preset, the
    zeros of det M on θ1 = q3, and det M along the reference; redrawn from the bag alike."""
    text = (report / 'report.md').read_text()
    section = text[text.index('## The printed model (`paper`, SPEC 1.2)'):]
    assert 'at -0.359, 0.021, 0.339' in section
    for scenario in SCENARIOS:
        paper = get_scenario(scenario).with_model('paper')
        for name, preset in PRESETS.items():
            config = load_preset(preset)
            twin = Twin(paper, law=config.law, phi_s=config.phi_s,
                        phi_r=config.phi_r).episode(config.genes)
            assert twin.diverged and twin.reason == 'singular_inertia', (scenario, name)
            assert (f'| {scenario} | {name} | **diverged** (singular_inertia at t = '
                    f'{twin.diverged_at:g} s) |') in section, (scenario, name)
        # the reference crosses det M = 0 near q = 0.339 at t ≈ 0.195 s: inside 0.25 s
        assert f'| {scenario} | 314.1 |' in section and '| 0.1950, ' in section
    record = json.loads(json.dumps(scenario_record(get_scenario('1khz').with_model('paper'))))
    assert scenario_from_record(record).model == 'paper'
