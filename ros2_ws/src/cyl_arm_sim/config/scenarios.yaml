# Benchmark scenarios of SPEC 4. Times in s, forces in N. Selected by name (`scenario`
# parameter of sim and optimizer, `--scenario` of evaluate).
# Optional keys: plant_scale {m1, m2, m3, I1} (the plant against the controller's nominal
# model), friction [Fv1, Fv2, Fv3], torque_limit [N·m, N, N], t_from (start of e_max),
# model (`lagrange`, the default, or `paper`: the printed matrices of SPEC 1.2).
paper:
  control_period: 1.0e-4   # 10 kHz, close to the paper's continuous-time setting
  substeps: 1
  duration: 2.0
paper_disturbed:
  control_period: 1.0e-4
  substeps: 1
  duration: 2.0
  disturbances:
    - {joint: 3, shape: pulse, magnitude: 4500.0, start: 0.5, duration: 0.1}
1khz:
  control_period: 1.0e-3   # a usual ROS 2 control rate
  substeps: 4
  duration: 2.0
1khz_disturbed:
  control_period: 1.0e-3
  substeps: 4
  duration: 2.0
  disturbances:
    - {joint: 3, shape: pulse, magnitude: 4500.0, start: 0.5, duration: 0.1}
1khz_quick:                # a first look in a fraction of a second (and the system tests)
  control_period: 1.0e-3
  substeps: 4
  duration: 0.25
1khz_quick_disturbed:      # 1khz_quick with a joint-3 pulse that fits its 0.25 s (compare's tests):
  control_period: 1.0e-3   # 4500 N as in paper_disturbed, for 0.15 <= t < 0.2 s (e_max from
  substeps: 4              # 0.15 s); not comparable with the paper's peak errors
  duration: 0.25
  disturbances:
    - {joint: 3, shape: pulse, magnitude: 4500.0, start: 0.15, duration: 0.05}
# Deployment conditions (SPEC 4.1): what a gain set meets on a real ROS 2 controlled arm. The
# command computed from the state at t_k is applied over [t_(k+1), t_(k+2)) (one period of
# actuation delay, τ = 0 over [0, Δ)), and the applied τ is clipped to ±actuator_limit.
1khz_deploy:
  control_period: 1.0e-3
  substeps: 4
  duration: 2.0
  actuation_delay: 1       # control periods
  actuator_limit: [3000.0, 6000.0, 6000.0]   # N·m, N, N
1khz_deploy_disturbed:
  control_period: 1.0e-3
  substeps: 4
  duration: 2.0
  actuation_delay: 1
  actuator_limit: [3000.0, 6000.0, 6000.0]
  disturbances:
    - {joint: 3, shape: pulse, magnitude: 4500.0, start: 0.5, duration: 0.1}
