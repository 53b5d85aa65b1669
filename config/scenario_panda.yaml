# A Franka Panda straight-line task inside its limits, for the method on a second arm.
# The arm is the URDF chain of panda_arm.yaml, with the joint names and the position and speed
# limits of its <limit> tags (a `limits:` mapping here would override them, see core/scenario.py);
# angles in deg, lengths m, times s.
name: panda_straight_line
arm: panda_arm.yaml
start_configuration_deg:               # Franka's "ready" pose
  panda_joint1: 0.0
  panda_joint2: -45.0
  panda_joint3: 0.0
  panda_joint4: -135.0
  panda_joint5: 0.0
  panda_joint6: 90.0
  panda_joint7: 45.0
target_position: [0.45, 0.25, 0.35]    # m; the start's tip is at (0.307, 0, 0.487)
duration: 6.0                          # s
blend_time: 1.5                        # s
control_interval: 0.05                 # s
lock: {joint: panda_joint2, time: 3.0} # s
position_threshold: [0.01, 0.01, 0.01] # m
c_search: {min: -10.0, max: 10.0, step: 0.05}
sampling: {failure_times: 40, polynomial_order: 5, fit_threshold: 1.0e-2}
