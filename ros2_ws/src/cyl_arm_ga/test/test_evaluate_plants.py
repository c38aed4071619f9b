"""`evaluate --plants SEED:N`: each plant of the set (SPEC 4.1) and the means, on the twin and
over ROS."""

import json

import numpy as np
import pytest

from cyl_arm_ga.commands.evaluate import main
from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.presets import load_preset


def evaluate(capsys, *arguments):
    assert main(list(arguments)) == 0
    return json.loads(capsys.readouterr().out)


def test_each_plant_and_the_means_are_the_twins(capsys):
    report = evaluate(capsys, '--scenario', '1khz_deploy', '--preset', 'fuzzy_smc',
                      '--plants', '2:5')
    assert (report['plant_seed'], report['plants'], report['diverged_plants']) == (2, 5, 0)
    config = load_preset('fuzzy_smc')
    plants = plant_set(2, 5)
    result = Twin(get_scenario('1khz_deploy'), law='fuzzy_smc', plants=plants) \
        .plant_set_objectives([config.genes])
    rows = report['per_plant']
    assert [row['plant'] for row in rows] == list(range(5))
    assert [row['ise'] for row in rows] == result.ise[0].tolist()
    np.testing.assert_allclose([row['chattering'] for row in rows], result.chattering[0],
                               rtol=1e-12)
    assert [(row['m2'], row['m3'], row['I1'], tuple(row['friction'])) for row in rows] == \
        [(p.m2, p.m3, p.I1, p.friction) for p in plants]
    assert report['mean']['ise'] == pytest.approx(result.ise.mean(), rel=1e-12)
    assert report['mean']['e_max'] == pytest.approx(np.mean([r['e_max'] for r in rows]))


def test_a_diverging_plant_is_counted_and_left_out_of_the_means(capsys):
    table2 = '2.1815,0.0008,2.2091,0.0012,1.6590,0.0002,52.0574,47.3860,49.9532'
    report = evaluate(capsys, '--scenario', '1khz', '--gains', table2, '--plants', '1:2')
    assert report['diverged_plants'] == 2
    assert all(row['diverged'] and row['fitness'] == 1e6 for row in report['per_plant'])
    assert report['mean']['ise'] is None


@pytest.mark.ros  # a worker of sim and smc processes
def test_over_ros_the_plants_are_the_twins(capsys):
    twin = evaluate(capsys, '--scenario', '1khz_deploy', '--preset', 'conventional_smc',
                    '--plants', '2:3')
    ros = evaluate(capsys, '--scenario', '1khz_deploy', '--preset', 'conventional_smc',
                   '--plants', '2:3', '--backend', 'ros')
    for a, b in zip(twin['per_plant'], ros['per_plant']):
        assert b['ise'] == pytest.approx(a['ise'], rel=1e-9)
        assert b['chattering'] == pytest.approx(a['chattering'], rel=1e-9)
