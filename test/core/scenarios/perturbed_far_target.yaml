# Start perturbed, target (10, -0.5, 2.5), T = 14 s: c = 0 already over the speed limit.
name: perturbed_far_target
arm: ../../../config/ssrms_arm.yaml
start_configuration_deg: [-58.5146, -179.322, 148.8516, -63.7288, 132.9836, 166.1376,
  0]
target_position: [10.0, -0.5, 2.5]
duration: 14.0
blend_time: 2.0
control_interval: 0.05
lock: {joint: joint_2, time: 6.0}
position_threshold: [0.01, 0.01, 0.01]
c_search: {min: -0.002, max: 0.002, step: 1.0e-05}
sampling: {failure_times: 40, polynomial_order: 5, fit_threshold: 0.01}
