"""`realtime_check`: sim in realtime mode with 1khz_deploy and smc --params-file, recorded; the
conventional preset stays bounded for the run's duration (3 s here, 10 s by default) and,
when the loop kept its period, its ISE over the first 2 s is within ±30 % of the twin's
1khz_deploy episode (when it did not, the check says so and fails)."""

import json

import numpy as np
import pytest

from cyl_arm_bag import BagReader
from cyl_arm_ga.commands.realtime_check import analyse
from cyl_arm_ga.commands.realtime_check import loop_delay
from cyl_arm_ga.commands.realtime_check import main
from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.presets import load_preset
from cyl_arm_smc.reference import paper_reference
from cyl_arm_smc.reference import reference_samples


DURATION = 3.0  # s of simulated time: the ISE window (2 s) and one more second bounded


@pytest.mark.ros  # sim and smc in the realtime loop over DDS
def test_the_conventional_preset_in_the_realtime_loop(tmp_path, capsys):
    code = main(['--preset', 'conventional_smc', '--duration', str(DURATION),
                 '--output-dir', str(tmp_path)])
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert json.loads((tmp_path / 'realtime_check.json').read_text()) == result
    assert result['bounded'] and result['reason'] == '' and result['sim_time'] >= DURATION
    twin = Twin(get_scenario('1khz_deploy')).episode(load_preset('conventional_smc').genes)
    assert result['twin_ise'] == twin.metrics['ise']
    window = result['window_delay_periods']
    if result['timing_kept']:  # the loop the twin predicts: its ISE must be the twin's
        assert window['p90'] <= 1.0
        assert result['ise'] == pytest.approx(result['twin_ise'], rel=0.3), \
            f'realtime ISE {result["ise"]} vs twin {result["twin_ise"]}; loop delay in ' \
            f'periods {window}'
        assert result['within_tolerance'] and code == 0
    else:  # a loaded host (two CPU hogs: p90 20-57 periods): the check must not pass it
        assert window['p90'] > 1.0
        assert not result['within_tolerance'] and code == 1
        assert 'did not keep its period' in captured.err
    assert result['missing_states'] == 0
    delay = result['delay_periods']
    assert 0.0 <= delay['p50'] <= delay['p99'] <= delay['max']
    # nearly every applied τ (one a period) traced back to its command
    assert delay['matched'] > 0.9 * DURATION / get_scenario('1khz_deploy').dt
    topics = {t.name for t in BagReader(tmp_path / 'bag').topics}
    assert '/cyl_arm_realtime_check/joint_states' in topics
    assert '/cyl_arm_realtime_check/effort_controller/commands' in topics


def test_loop_delay_traces_each_applied_tau_to_the_state_its_command_answered():
    period = 1_000_000
    commands = {(float(k), 0.0, 9000.0 + k): k * period for k in range(6)}
    # applied over period k: the answer to state k (in time), then to k − 1 (late), clipped
    efforts = [(0.0, 0.0, 0.0), (0.0, 0.0, 6000.0), (1.0, 0.0, 6000.0), (1.0, 0.0, 6000.0),
               (3.0, 0.0, 6000.0)]
    delay = loop_delay(np.arange(5) * period, efforts, commands, period,
                       (3000.0, 6000.0, 6000.0))
    assert delay['matched'] == 4
    assert (delay['p50'], delay['max']) == (0.0, 1.0)  # delays 0, 0, 1, 0


def test_analyse_takes_the_ise_window_and_counts_gaps_and_duplicates():
    scenario = get_scenario('1khz_deploy')
    stamps = np.arange(3000) * 1_000_000
    t = stamps / 1e9
    positions = reference_samples(t, paper_reference()) - 0.01  # e = 0.01 on every joint
    keep = np.ones(3000, bool)
    keep[[10, 2500]] = False  # two lost states
    stamps_kept = np.concatenate([stamps[keep], stamps[[20]]])  # and one resent
    positions_kept = np.concatenate([positions[keep], positions[[20]]])
    ise, missing, sim_time = analyse(stamps_kept, positions_kept, scenario)
    assert missing == 2
    assert sim_time == 2.999
    assert ise == pytest.approx(1e-3 * 1999 * 3 * 1e-4, rel=1e-9)  # 2000 samples − 1 lost
    assert analyse(stamps[:1500], positions[:1500], scenario)[0] is None  # 2 s not reached


@pytest.mark.parametrize('arguments, reason', [
    (['--preset', 'conventional_smc', '--duration', '1'], '--duration must be >= 2 s'),
    (['--params-file', '/nonexistent.yaml'], 'No such file'),
    (['--preset', 'fuzzy_smc', '--scenario', 'nowhere'], "unknown scenario 'nowhere'"),
])
def test_bad_arguments_exit_2_with_the_reason(arguments, reason, capsys):
    with pytest.raises(SystemExit) as exited:
        main(arguments)
    assert exited.value.code == 2
    assert reason in capsys.readouterr().err
