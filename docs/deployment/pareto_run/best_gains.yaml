# Tuned for deployment (objective pareto): scenario 1khz_deploy (one-period actuation delay, actuator limits), 8 plants of seed 1, NSGA-II seed 0
# mean ISE 0.115189, mean chattering 49496.2 (chattering_limit 1.03875e+06)
# ros2 run cyl_arm_sim sim --ros-args -p scenario:=1khz_deploy
# ros2 run cyl_arm_smc smc --ros-args --params-file best_gains.yaml
/**:
  ros__parameters:
    law: smc
    boundary_layer: 0.2560809120779008
    c1: 0.019820836151614982
    c2: 0.00010323105344871057
    c3: 0.8346006734882665
    c4: 0.019562724625020612
    c5: 3.3910557536520476
    c6: 0.122174121092773
    lambda1: 46.47749387990803
    lambda2: 13.447203071715586
    lambda3: 85.6121133071663
    torque_limit:
    - 3000.0
    - 6000.0
    - 6000.0
