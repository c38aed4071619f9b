"""Read an optimizer run's bag with an independent reader and recompute its episode's ISE.

A run (objective ise, `record:=best`, the default) re-runs its best gains over ROS and
records that episode in `<run directory>/bag`: a rosbag2 bag in MCAP storage. This example
reads it with `rosbags` (its own MCAP reader and Jazzy message types; neither rosbag2 nor
this project's code), recomputes ISE = Δ·Σ_k Σ_i (q_d,i − q_i)² from the recorded
`joint_states` and `smc/reference`, and sets it beside the fitness the run reported.

    ros2 run cyl_arm_ga optimizer --ros-args -p scenario:=1khz_quick \
        -p population_size:=4 -p max_generations:=1 -p output_dir:=runs/small
    python examples/read_run_bag.py runs/small
"""

import json
from pathlib import Path
import sys

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores


def stamped(reader, connection):
    """{stamp ns: position} of a JointState topic."""
    out = {}
    for _, _, raw in reader.messages(connections=[connection]):
        message = reader.deserialize(raw, connection.msgtype)
        out[message.header.stamp.sec * 10**9 + message.header.stamp.nanosec] = message.position
    return out


def main(run_directory):
    run = Path(run_directory)
    result = json.loads((run / 'result.json').read_text())
    with AnyReader([run / 'bag'], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        topics = {c.topic: c for c in reader.connections}
        for topic, connection in sorted(topics.items()):
            print(f'{topic:34} {connection.msgtype:34} {connection.msgcount:6d} messages')
        markers = [c for topic, c in topics.items() if topic.endswith('/optimizer/episode')]
        marker = next(json.loads(reader.deserialize(raw, c.msgtype).data)
                      for c, _, raw in reader.messages(connections=markers))
        worker = marker['worker']
        states = stamped(reader, topics[f'{worker}/joint_states'])
        desired = stamped(reader, topics[f'{worker}/smc/reference'])
    stamps = sorted(set(states) & set(desired))
    dt = np.median(np.diff(stamps)) / 1e9
    error = np.array([desired[k] - states[k] for k in stamps])
    ise = dt * np.sum(error[:-1] ** 2)   # samples k = 0 … K−1; the last state ends the episode
    print(f'episode of {worker}: {len(stamps)} states, Δ = {dt:g} s')
    print(f'ISE from the bag {ise:.10g}, fitness in the marker {marker["fitness"]:.10g}, '
          f'best_fitness in result.json {result["best_fitness"]:.10g}')


if __name__ == '__main__':
    if len(sys.argv) != 2:
        sys.exit('usage: python examples/read_run_bag.py RUN_DIRECTORY (a run with bag/)')
    main(sys.argv[1])
