"""`cyl_arm_ga.tune(settings)` without ROS: its import, the result.json schema check
(tuning.RESULT_KEYS) and the refusal of a run that needs a node's workers; its results for
both objectives are pinned in test_tuning_pinned.py."""

import subprocess
import sys

import pytest

from cyl_arm_ga import tune
from cyl_arm_ga import TuningSettings
from cyl_arm_ga.tuning.tune import result_schema_errors


def test_tune_and_its_settings_import_without_rclpy_or_messages():
    code = ('import sys\nimport cyl_arm_ga\ncyl_arm_ga.tune, cyl_arm_ga.TuningSettings\n'
            'from cyl_arm_ga.tuning.settings import TuningSettings\n'
            'assert "rclpy" not in sys.modules, "rclpy imported"\n'
            'assert "std_msgs" not in sys.modules, "std_msgs imported"\n'
            'assert "cyl_arm_ga.tuning.tune" in sys.modules\nprint("ok")\n')
    completed = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                               timeout=120)
    assert completed.returncode == 0 and completed.stdout == 'ok\n', completed.stderr


def test_the_schema_check_names_what_a_result_lacks_or_mistypes(tmp_path):
    result = tune(TuningSettings(output_dir=str(tmp_path / 'run'), population_size=4,
                                 max_generations=1, verify='none', record='none'))
    record = dict(result.record, generations='3')
    del record['objective']
    assert result_schema_errors(record) == [
        'objective: missing', "generations: str, not <class 'int'>",
        "objective: None, not 'ise' or 'pareto'"]


def test_tune_over_ros_without_a_node_is_refused_saying_what_it_needs(tmp_path):
    with pytest.raises(ValueError, match='over ROS needs the workers of a node'):
        tune(TuningSettings(output_dir=str(tmp_path / 'run'), population_size=4,
                            max_generations=1))   # verify 'final' by default
