"""Genetic-algorithm tuning of the SMC gains: episodes over ROS and in process, optimizer node.

    from cyl_arm_ga import tune, TuningSettings
    result = tune(TuningSettings(objective='pareto', verify='none'))

`tune`, `Tuning`, `TuningResult` (cyl_arm_ga.tuning.tune) and `TuningSettings`, `SettingsError`
(cyl_arm_ga.tuning.settings) are imported when first used, so that importing one module of the
package (a node's) does not load the tuning stack; none of them imports rclpy.
"""

_LIBRARY = {'tune': 'tuning.tune', 'Tuning': 'tuning.tune', 'TuningResult': 'tuning.tune',
            'TuningSettings': 'tuning.settings', 'SettingsError': 'tuning.settings'}


def __getattr__(name):
    if name not in _LIBRARY:
        raise AttributeError(f"module 'cyl_arm_ga' has no attribute {name!r}")
    from importlib import import_module
    return getattr(import_module(f'cyl_arm_ga.{_LIBRARY[name]}'), name)
