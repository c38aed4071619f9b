"""ROS-free genetic algorithm core: an ask()/tell() GA with MATLAB `ga` semantics (SPEC 5).

No rclpy, no messages: the optimizer node evaluates what `GA.ask()` returns (over ROS or on
the in-process twin) and hands the fitness back with `GA.tell()`. See `algorithm` for the
generation scheme and operators, `options` for its settings, `termination` for the stopping
tests; `nsga2` (with `ranking`) is the multi-objective variant (NSGA-II) of SPEC 5.1; `result`
the one Result both return.
"""

from cyl_arm_ga.ga.algorithm import GA
from cyl_arm_ga.ga.algorithm import minimize
from cyl_arm_ga.ga.nsga2 import minimize_pareto
from cyl_arm_ga.ga.nsga2 import NSGA2
from cyl_arm_ga.ga.nsga2 import NSGA2Options
from cyl_arm_ga.ga.options import GAOptions
from cyl_arm_ga.ga.options import JOINT_GROUPS
from cyl_arm_ga.ga.result import Result
from cyl_arm_ga.ga.termination import Termination


__all__ = ['GA', 'GAOptions', 'JOINT_GROUPS', 'NSGA2', 'NSGA2Options', 'Result',
           'Termination', 'minimize', 'minimize_pareto']
