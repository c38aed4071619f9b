"""The optimizer's display stays a table: one row per generation, whose Diverged cell counts
the individuals that diverged (worst reason, short), while each diverged episode is a row of
the run directory's diverged.csv; the same for objective ise and objective pareto."""

import csv
import re

from cyl_arm_ga.tuning.divergences import diverged_cell
from cyl_arm_ga.tuning.divergences import worst_reason
from cyl_arm_ga.tuning.ise_search import run_on_twin
from cyl_arm_ga.tuning.pareto_search import pareto_run
from cyl_arm_ga.tuning.settings import TuningSettings


ROW = re.compile(r'^ +(\d+) +\d+ .*?(\d+)(?: (state bound|singular M))?$')


def settings(output_dir, **values):
    return TuningSettings(output_dir=str(output_dir), verify='none', record='none', **values)


def run_lines(run):
    lines = []
    run.out = lines.append
    run.open()
    try:
        run.run()
    finally:
        run.close()
    return '\n'.join(lines).splitlines()


def rows_of(path):
    with open(path, newline='') as stream:
        return list(csv.DictReader(stream))


def table(lines):
    """{generation: (diverged count, short reason)} of the display's rows; every line is a
    header line, a row, or the opening and closing line."""
    rows = {}
    for line in lines:
        match = ROW.match(line)
        if match:
            rows[int(match[1])] = (int(match[2]), match[3] or '')
        else:
            assert (not line.strip() or 'Generation' in line or 'Best' in line
                    or 'Front' in line or line.startswith(('cyl_arm optimizer:', 'ga stopped',
                                                           'nsga-ii stopped'))), line
    return rows


def test_the_worst_reason_is_the_singular_inertia_then_the_state_bound():
    assert worst_reason(['state_bound', 'singular_inertia', '']) == 'singular_inertia'
    assert worst_reason(['state_bound', '']) == 'state_bound' and worst_reason([]) == ''
    assert diverged_cell(0, '', 6) == '     0'
    assert diverged_cell(12, 'singular_inertia', 6) == '    12 singular M'


def test_diverged_individuals_of_objective_ise_are_counted_in_their_generations_row(tmp_path):
    # 1khz, seed 2: several individuals of the first generations leave the state bounds
    run = run_on_twin(settings(tmp_path / 'ise', scenario='1khz', seed=2,
                                           population_size=10, max_generations=4), out=str)
    shown = table(run_lines(run))
    assert sorted(shown) == [0, 1, 2, 3, 4]
    diverged = rows_of(tmp_path / 'ise' / 'diverged.csv')
    history = rows_of(tmp_path / 'ise' / 'history.csv')
    assert sum(count for count, _ in shown.values()) == len(diverged) > 0
    for row in history:
        g = int(row['generation'])
        mine = [d for d in diverged if int(d['generation']) == g]
        assert shown[g][0] == int(row['diverged']) == len(mine), g
        assert row['diverged_reason'] == worst_reason(d['reason'] for d in mine)
        assert all(d['where'] == 'twin' and float(d['fitness']) == 1e6 for d in mine)
        assert shown[g][1] == {'state_bound': 'state bound', 'singular_inertia': 'singular M',
                               '': ''}[row['diverged_reason']]
        # the median is of the bounded episodes: far below the penalty whatever diverged
        assert float(row['median']) < 1e3 and float(row['worst']) == 1e6 or not mine


def test_gain_sets_of_objective_pareto_that_diverge_on_a_plant_are_counted_too(tmp_path):
    # 1khz has no actuator limits: seed 3's first generations hold gain sets that diverge
    values = settings(tmp_path / 'pareto', objective='pareto', scenario='1khz', plants=2,
                      population_size=12, max_generations=2, seed=3)
    shown = table(run_lines(pareto_run(values)))
    assert sorted(shown) == [0, 1, 2]
    diverged = rows_of(tmp_path / 'pareto' / 'diverged.csv')
    assert len(diverged) > 0
    for row in rows_of(tmp_path / 'pareto' / 'history.csv'):
        g = int(row['generation'])
        mine = [d for d in diverged if int(d['generation']) == g]
        assert shown[g][0] == int(row['diverged']) == len(mine), g
        if g == 0:   # its population is the batch evaluated
            assert int(row['feasible']) == 12 - len(mine)
        assert all(d['plants'] and set(d['plants'].split()) <= {'0', '1'} for d in mine)
