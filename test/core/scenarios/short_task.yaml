# Scenario 4.3 in T = 2 s: the c = 0 path already breaks the limits.
name: short_task
arm: ../../../config/ssrms_arm.yaml
start_configuration_deg: [-61.5146, -176.322, 145.8516, -60.7288, 129.9836, 169.1376,
  0]
target_position: [9.6, 0.0, 3.0]
duration: 2.0
blend_time: 0.5
control_interval: 0.05
lock: {joint: joint_2, time: 1.0}
position_threshold: [0.01, 0.01, 0.01]
c_search: {min: -0.002, max: 0.002, step: 1.0e-05}
sampling: {failure_times: 40, polynomial_order: 5, fit_threshold: 0.01}
