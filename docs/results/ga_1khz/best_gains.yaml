# GA best gains, scenario 1khz, seed 0: ISE 0.01306563785 (stall)
# Tuned without actuation delay or actuator limits (scenario 1khz): run these gains only in the
# lockstep loop (ros2 run cyl_arm_sim sim --ros-args -p scenario:=1khz -p mode:=lockstep);
# in a realtime loop they may diverge. Gains for a real loop (SPEC 5.1):
# ros2 run cyl_arm_ga optimizer --ros-args -p objective:=pareto   (or: make run)
# ros2 run cyl_arm_smc smc --ros-args --params-file best_gains.yaml
/**:
  ros__parameters:
    law: smc
    boundary_layer: 0.0
    c1: 0.10313102289780839
    c2: 0.0004597878467897625
    c3: 0.17565245333442575
    c4: 0.00010000674489868419
    c5: 0.22959313355104144
    c6: 0.0002481839539129225
    lambda1: 13.531533006715897
    lambda2: 69.57260885934754
    lambda3: 30.307394691517107
