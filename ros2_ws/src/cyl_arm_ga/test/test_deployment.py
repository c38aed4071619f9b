"""The deployment study and section of `compare` (SPEC 4.1, 5.1): every controller on the same
acceptance plants under deployment conditions, the dominance verdict from the means, and
`compare --deployment` end to end (a quick pareto tuning, its realtime check, the section in
the report and in the bag, redrawn by --from-bags)."""

import json
import subprocess

import numpy as np
import pytest

from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_ga.studies.deployment import CHOSEN
from cyl_arm_ga.studies.deployment import deployment_study
from cyl_arm_ga.studies.deployment import dominance
from cyl_arm_ga.studies.deployment import front_from_run
from cyl_arm_ga.studies.deployment import mean_of
from cyl_arm_ga.workers.processes import executable
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.presets import load_preset


# A smooth gain set with a boundary layer (a/b·Δ = 0.05, λ/b = 400, φ = 0.5).
SMOOTH = ControllerConfig(genes=(50.0, 1.0, 40.0, 1.0, 30.0, 1.0, 400.0, 300.0, 300.0),
                          boundary_layer=0.5)


@pytest.fixture(scope='module')
def study():
    return deployment_study(SMOOTH, 'test', count=4)


def test_every_controller_meets_the_same_acceptance_plants(study):
    assert list(study['scenarios']) == ['1khz_deploy', '1khz_deploy_disturbed']
    for name, entry in study['scenarios'].items():
        assert list(entry['controllers']) == [CHOSEN, 'Conventional SMC', 'Fuzzy-SMC',
                                              'Table 2']
        scenario = get_scenario(name)
        twin = Twin(scenario, boundary_layer=0.5, plants=plant_set(2, 4))
        values = entry['controllers'][CHOSEN]
        for j in range(4):
            episode = twin.episode(SMOOTH.genes, plant=j)
            assert values['ise'][j] == episode.metrics['ise']
            assert values['e_max'][j] == episode.metrics['e_max']
            assert values['diverged'][j] is False


def test_the_verdict_follows_the_means(study):
    verdict = dominance(study)
    nominal = study['scenarios']['1khz_deploy']['controllers']
    for preset, row in verdict.items():
        ise = row['checks']['ise']
        assert ise == (mean_of(nominal[CHOSEN]['ise']), mean_of(nominal[preset]['ise']))
        lower = all(a < b for a, b in row['checks'].values())
        assert row['dominates'] == lower
    # this gain set chatters far less than the presets (its φ smooths the command) and
    # tracks better; its mean e_max under the pulse decides the verdict
    assert verdict['Conventional SMC']['checks']['chattering'][0] < \
        0.1 * verdict['Conventional SMC']['checks']['chattering'][1]


def test_a_diverging_chosen_point_never_dominates():
    unstable = load_preset('table2')
    study = deployment_study(unstable, 'test', count=2)
    entry = study['scenarios']['1khz_deploy']['controllers'][CHOSEN]
    entry['diverged'][1] = True  # as if it diverged on one plant
    assert not any(row['dominates'] for row in dominance(study).values())


def test_mean_leaves_out_diverged_plants():
    assert mean_of([1.0, None, 3.0]) == 2.0
    assert mean_of([None, None]) is None


def compare(*arguments, timeout=600):
    return subprocess.run([executable('cyl_arm_ga', 'compare'), *arguments],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.ros  # `compare` records its episodes over ROS
def test_compare_deployment_end_to_end(tmp_path):
    output = tmp_path / 'report'
    result = compare('--quick', '--scenarios', '1khz_quick', '--output-dir', str(output),
                     '--deployment')
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    text = (output / 'report.md').read_text()
    section = text[text.index('## Deployment'):text.index('## Reproduce')]
    for expected in ('| 1khz_deploy | GA-SMC (deployment) |', '| 1khz_deploy_disturbed | '
                     'Fuzzy-SMC |', 'Against Conventional SMC:', 'figures/deployment.png',
                     'figures/front.png', '### Realtime check', 'stayed bounded'):
        assert expected in section, expected
    realtime = json.loads((output / 'realtime_check' / 'realtime_check.json').read_text())
    assert realtime['bounded'] and realtime['twin_ise'] is not None
    assert (output / 'deployment_gains.yaml').is_file()
    redrawn = tmp_path / 'redrawn'
    again = compare('--from-bags', str(output), '--output-dir', str(redrawn))
    assert again.returncode == 0, again.stderr[-3000:]
    redrawn_text = (redrawn / 'report.md').read_text()
    assert section.split('### Realtime check')[0] in redrawn_text


def test_front_from_a_pareto_run_directory(tmp_path):
    (tmp_path / 'front.csv').write_text(
        'c1,mean_ise,mean_chattering,chosen\n1,0.2,1e5,0\n1,0.1,2e5,1\n')
    (tmp_path / 'result.json').write_text(json.dumps(
        {'presets': {'fuzzy_smc': {'mean_ise': 0.5, 'mean_chattering': 1e6}},
         'chattering_limit': 1e6, 'plants': 8, 'plant_seed': 1}))
    front = front_from_run(tmp_path)
    assert front['f'] == [[0.2, 1e5], [0.1, 2e5]] and front['chosen'] == 1
    assert (front['plants'], front['plant_seed'], front['chattering_limit']) == (8, 1, 1e6)
    assert np.isclose(front['presets']['fuzzy_smc']['mean_ise'], 0.5)


@pytest.mark.ros  # the `compare` executable
def test_compare_refuses_a_directory_that_is_not_a_pareto_run(tmp_path):
    result = compare('--deployment', str(tmp_path), '--output-dir', str(tmp_path / 'out'))
    assert result.returncode == 2
    assert f'--deployment {tmp_path}: no best_gains.yaml' in result.stderr
