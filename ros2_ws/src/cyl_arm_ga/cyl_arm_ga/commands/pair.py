"""`ros2 run cyl_arm_ga pair`: a worker's `sim` and `smc` nodes in one process, spun by one
executor, as a ROS 2 component container holds several nodes. They are the same nodes with
the same names, topics, services and parameters as the two executables; only a lockstep
step does not wake two processes (bench/README.md, figure 5). A `-p` or `--params-file`
value applies to whichever of the two declares it (their parameter names are disjoint).

    ros2 run cyl_arm_ga pair --ros-args -r __ns:=/w1 -p scenario:=1khz -p mode:=lockstep

The optimizer starts its workers this way (`-p compose_workers:=false`: a `sim` and an
`smc` process each), and so does the `worker` executable (`--separate`: two processes).
"""

from cyl_arm_interface.spin import run_nodes
from cyl_arm_sim.sim_node import SimNode
from cyl_arm_smc.smc_node import params_files_hint
from cyl_arm_smc.smc_node import SmcNode


def main(args=None):
    run_nodes('pair', (SimNode, SmcNode), args, hint=params_files_hint())
