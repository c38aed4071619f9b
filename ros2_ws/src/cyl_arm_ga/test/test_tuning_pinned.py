"""Both tunings pinned bit for bit: `ros2 run cyl_arm_ga optimizer` as `make run` starts it
(objective pareto) and as `make run OBJECTIVE=ise` starts it, at a small budget and fixed
seeds, give exactly these genes and objective values (compared as floats, so as their reprs);
so do `cyl_arm_ga.tune` at the same settings and the resumed run directories of
test/data/run_directories (written by the optimizer at these settings; objective ise's
checkpoint carries no objective). Every result.json follows tuning.RESULT_KEYS.

The numbers are what the optimizer gives at these settings, measured, not derived: a change
that moves any of them changes what users get from a seed, and so is no refactoring.
"""

import json
import os
import shutil
import subprocess

import pytest

from cyl_arm_ga import tune
from cyl_arm_ga import TuningSettings
from cyl_arm_ga.tuning.tune import result_schema_errors
from cyl_arm_ga.workers.processes import executable
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.presets import config_from_parameters
from cyl_arm_smc.presets import parameters_from_file


PARETO_PARAMETERS = ('objective:=pareto', 'plants:=2', 'population_size:=12',
                     'max_generations:=6', 'seed:=3', 'verify:=none')
PARETO_CHOSEN_GENES = {
    'c1': 0.6870011951883079, 'c2': 0.0012063028431892283, 'c3': 0.02184934099725363,
    'c4': 0.011108395672774456, 'c5': 1.0953104933978195, 'c6': 0.0009797018806020352,
    'lambda1': 11.406547062016127, 'lambda2': 0.26225729844183293,
    'lambda3': 10.312927261354588, 'boundary_layer': 0.0032729588762336367}
PARETO_CHOSEN = (0.4060412323805168, 893450.3998464793)   # mean ISE, mean chattering
PARETO_CHATTERING_LIMIT = 1548678.8982263524
PARETO_FRONT = [
    (0.22513074582278697, 2757560.522446864), (0.34559609570514616, 1984730.5681442814),
    (0.4060412323805168, 893450.3998464793), (1.4487161276519167, 24973.613019136603),
    (2.481806197622913, 21879.01423479113), (2.8484799789715547, 20673.509993325002),
    (2.974734401335465, 20452.955552341442), (2.9886899097660837, 20355.984659758844),
    (2.9886899097660837, 20355.984659758844), (2.9886899097660837, 20355.984659758844)]

ISE_PARAMETERS = ('objective:=ise', 'population_size:=6', 'max_generations:=3', 'seed:=5',
                  'verify:=none', 'record:=none')
ISE_BEST_GENES = {
    'c1': 100.0, 'c2': 13.510565130490317, 'c3': 0.010880100273511129,
    'c4': 0.06357145385153753, 'c5': 69.66815515847084, 'c6': 1.330949002991837,
    'lambda1': 68.61107562309701, 'lambda2': 0.0067220308889203275,
    'lambda3': 0.2401249369213608}
ISE_BEST_FITNESS = 4.263824557979587

RUN_DIRECTORIES = os.path.join(os.path.dirname(__file__), 'data', 'run_directories')
# The settings of test_tuning_pinned's runs, as TuningSettings.
PINNED = {
    'pareto': dict(objective='pareto', plants=2, population_size=12, max_generations=6,
                   seed=3, verify='none'),
    'ise': dict(objective='ise', population_size=6, max_generations=3, seed=5,
                verify='none', record='none'),
}


def tuned(output_dir, parameters):
    """result.json of an optimizer run with `parameters`, started as a user starts it."""
    command = [executable('cyl_arm_ga', 'optimizer'), '--ros-args',
               '-p', f'output_dir:={output_dir}']
    for parameter in parameters:
        command += ['-p', parameter]
    completed = subprocess.run(command, capture_output=True, text=True, timeout=240)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    return json.loads((output_dir / 'result.json').read_text())


@pytest.mark.parametrize('objective', ['pareto', 'ise'])
def test_a_seed_gives_the_pinned_genes_and_objectives(tmp_path, objective):
    if objective == 'pareto':
        result = tuned(tmp_path / 'pareto', PARETO_PARAMETERS)
        assert result['chosen']['genes'] == PARETO_CHOSEN_GENES
        assert result['best_genes'] == PARETO_CHOSEN_GENES
        assert (result['chosen']['mean_ise'], result['chosen']['mean_chattering']) == \
            PARETO_CHOSEN
        assert result['chattering_limit'] == PARETO_CHATTERING_LIMIT
        assert [(p['mean_ise'], p['mean_chattering']) for p in result['front']] == \
            PARETO_FRONT
        assert (result['generations'], result['evaluations']) == (6, 84)
    else:
        result = tuned(tmp_path / 'ise', ISE_PARAMETERS)
        assert result['best_genes'] == ISE_BEST_GENES
        assert result['best_fitness'] == ISE_BEST_FITNESS
        assert (result['generations'], result['evaluations']) == (3, 21)
    assert result['stop_reason'] == 'max_generations'
    assert result_schema_errors(result) == []


def check_pinned(result, objective):
    if objective == 'pareto':
        assert result.record['chosen']['genes'] == PARETO_CHOSEN_GENES
        assert [(p['mean_ise'], p['mean_chattering']) for p in result.front] == PARETO_FRONT
        assert (result.record['chosen']['mean_ise'],
                result.record['chosen']['mean_chattering']) == PARETO_CHOSEN
        genes = PARETO_CHOSEN_GENES
        assert result.chosen_config.boundary_layer == genes['boundary_layer']
    else:
        assert result.record['best_genes'] == ISE_BEST_GENES
        assert result.front == [{'genes': ISE_BEST_GENES, 'ise': ISE_BEST_FITNESS}]
        genes = ISE_BEST_GENES
    assert result.chosen_config.genes == tuple(genes[name] for name in GENE_NAMES)


@pytest.mark.parametrize('objective', ['pareto', 'ise'])
def test_tune_gives_the_optimizers_pinned_result_and_its_run_directory(tmp_path, objective):
    rows = []
    result = tune(TuningSettings(output_dir=str(tmp_path / 'run'), **PINNED[objective]),
                  progress=rows.append)
    assert result.objective == objective
    check_pinned(result, objective)
    assert [row['generation'] for row in rows] == [row['generation'] for row in
                                                   result.history] == list(range(len(rows)))
    assert result.generations == len(rows) - 1 and result.stop_reason == 'max_generations'
    written = json.loads((tmp_path / 'run' / 'result.json').read_text())
    assert written == json.loads(json.dumps(result.record))
    assert result_schema_errors(written) == []
    assert written['objective'] == objective
    # The gains file holds the chosen gains, bit for bit.
    gains = config_from_parameters(parameters_from_file(tmp_path / 'run' / 'best_gains.yaml'))
    assert gains.genes == result.chosen_config.genes


@pytest.mark.parametrize('objective', ['pareto', 'ise'])
def test_a_run_directory_on_disk_resumes_to_its_pinned_result(tmp_path, objective):
    directory = tmp_path / objective
    shutil.copytree(os.path.join(RUN_DIRECTORIES, objective), directory)
    settings = TuningSettings(output_dir=str(directory), resume=True, verify='none',
                              record='none')   # objective ise: the checkpoint's objective
    result = tune(settings)
    assert result.objective == objective
    check_pinned(result, objective)
    assert result_schema_errors(json.loads((directory / 'result.json').read_text())) == []
