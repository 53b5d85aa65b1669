# Scenario 4.3 with the start configuration perturbed by 3 degrees on joints 1-6.
name: perturbed_start
arm: ../../../config/ssrms_arm.yaml
start_configuration_deg: [-58.5146, -179.322, 148.8516, -63.7288, 132.9836, 166.1376,
  0]
target_position: [9.6, 0.0, 3.0]
duration: 12.0
blend_time: 2.0
control_interval: 0.05
lock: {joint: joint_2, time: 6.0}
position_threshold: [0.01, 0.01, 0.01]
c_search: {min: -0.002, max: 0.002, step: 1.0e-05}
sampling: {failure_times: 40, polynomial_order: 5, fit_threshold: 0.01}
