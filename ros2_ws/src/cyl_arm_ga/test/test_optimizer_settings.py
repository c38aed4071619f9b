"""The optimizer's settings without a node: a study that runs the GA (studies/comparison.py)
takes them from default_settings() + validate_settings(), and must get exactly what the
optimizer node's parameters give."""

from rclpy.parameter import Parameter

from cyl_arm_ga.optimizer_node import default_settings
from cyl_arm_ga.optimizer_node import OptimizerNode
from cyl_arm_ga.optimizer_node import validate_settings


def node_settings(context, values):
    node = OptimizerNode(context=context,
                         parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    try:
        return node.settings()
    finally:
        node.destroy_node()


def test_default_settings_validate_to_the_nodes_settings(ros_context, tmp_path):
    for values in ({'output_dir': str(tmp_path / 'a')},
                   {'output_dir': str(tmp_path / 'b'), 'scenario': '1khz_quick', 'seed': 3,
                    'evaluation': 'twin', 'verify': 'none', 'record': 'none',
                    'population_size': 10, 'max_generations': 15},
                   {'output_dir': str(tmp_path / 'c'), 'objective': 'pareto'}):
        assert validate_settings({**default_settings(), **values}) == \
            node_settings(ros_context, values), values
