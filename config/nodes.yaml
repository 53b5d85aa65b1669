# Parameters of the four nodes (ros2 launch fault_tolerant_planner bringup.launch.py).
# File names without a folder are looked up in this package's config/ folder.
planner:
  ros__parameters:
    scenario: scenario_4_3.yaml
    coefficient_file: ck_scenario_4_3_joint_2.yaml   # written by `ftplanner precompute`
    rate_hz: 20.0                                    # Hz; the scenario's 1 / control_interval
    feedback_gain: 5.0                               # 1/s; 0 = open loop as in the paper
    frame_id: base
sim_arm:
  ros__parameters:
    scenario: scenario_4_3.yaml
    rate_hz: 100.0                                   # Hz
    command_timeout_s: 0.2                           # s
fault_monitor:
  ros__parameters:
    arm: ssrms_arm.yaml
recorder:
  ros__parameters:
    output: ''                                       # '' = runs/bag_<UTC time>
    discovery_period_s: 0.2                          # s
    chunk_flush_period_s: 0.5                        # s
