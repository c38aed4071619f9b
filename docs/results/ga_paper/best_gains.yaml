# GA best gains, scenario paper, seed 0: ISE 0.003578780838 (stall)
# Tuned without actuation delay or actuator limits (scenario paper): run these gains only in the
# lockstep loop (ros2 run cyl_arm_sim sim --ros-args -p scenario:=paper -p mode:=lockstep);
# in a realtime loop they may diverge. Gains for a real loop (SPEC 5.1):
# ros2 run cyl_arm_ga optimizer --ros-args -p objective:=pareto   (or: make run)
# ros2 run cyl_arm_smc smc --ros-args --params-file best_gains.yaml
/**:
  ros__parameters:
    law: smc
    boundary_layer: 0.0
    c1: 0.13996176212087946
    c2: 0.00011601189343705806
    c3: 0.12613403814180696
    c4: 0.0001
    c5: 0.24709160310259953
    c6: 0.00010008625481094982
    lambda1: 98.86966531657426
    lambda2: 99.91923699090275
    lambda3: 99.59096321503002
