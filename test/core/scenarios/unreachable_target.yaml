# Scenario 4.3 with a target 30 m away: beyond the arm's reach.
name: unreachable_target
arm: ../../../config/ssrms_arm.yaml
start_configuration_deg: [-61.5146, -176.322, 145.8516, -60.7288, 129.9836, 169.1376,
  0]
target_position: [30.0, 0.0, 0.0]
duration: 12.0
blend_time: 2.0
control_interval: 0.05
lock: {joint: joint_2, time: 6.0}
position_threshold: [0.01, 0.01, 0.01]
c_search: {min: -0.002, max: 0.002, step: 1.0e-05}
sampling: {failure_times: 40, polynomial_order: 5, fit_threshold: 0.01}
