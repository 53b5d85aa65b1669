# Parameters of the four nodes (ros2 launch fault_tolerant_planner bringup.launch.py).
# The keys match under any namespace (/**/planner matches /planner and /arm1/planner).
# File names without a folder are looked up in this package's config/ folder.
# Timeouts: Fast DDS pauses delivery for up to a few hundred ms when a process joins the graph
# (0.34 s measured here); 0.5 s rides that out, and the fault monitor ignores the samples of
# any gap in the commands longer than command_fresh_s, so a stall never declares a lock.
# The arm: arm_source file (the scenario's arm, the monitor's `arm`), parameter (URDF text in
# robot_description) or topic (the robot_description topic of robot_state_publisher), with the
# URDF chain's base_link / tip_link ('' = those of the arm file, else the root and only leaf).
# The commands: command_interface joint_state (joint_commands), forward_velocity (a ros2_control
# JointGroupVelocityController's Float64MultiArray on command_topic, in the order
# command_joints, default the arm's) or both; give the planner, sim_arm and fault_monitor the
# same three values (README, "Commands a real arm accepts").
/**/planner:
  ros__parameters:
    scenario: scenario_4_3.yaml
    coefficient_file: ck_scenario_4_3_joint_2.yaml   # written by `ftplanner precompute`
    rate_hz: 20.0                                    # Hz; the scenario's 1 / control_interval
    feedback_gain: 5.0                               # 1/s; 0 = open loop as in the paper
    state_timeout_s: 0.5                             # s; hold zero without joint states
    autostart: false                                 # true: no call of planner/start needed
    wait_for_subscribers: 3        # joint_commands: the arm (or its driver), monitor, recorder
    wait_for_recorder: true        # and the recorder has every per-tick topic
    frame_id: base
    arm_source: file                                 # file | parameter | topic
    command_interface: joint_state                   # joint_state | forward_velocity | both
    command_topic: forward_velocity_controller/commands
/**/sim_arm:
  ros__parameters:
    scenario: scenario_4_3.yaml
    rate_hz: 100.0                                   # Hz
    command_timeout_s: 0.5                           # s; hold still without commands
    wait_for_subscribers: 3        # joint_states: planner, fault_monitor, recorder
    arm_source: file
    publish_robot_description: false                 # true: its URDF on robot_description
    command_interface: joint_state
    command_topic: forward_velocity_controller/commands
/**/fault_monitor:
  ros__parameters:
    arm: ssrms_arm.yaml
    command_fresh_s: 0.15                            # s; 3 command periods
    settle_s: 0.1                                    # s; after a gap in the commands
    arm_source: file
    command_interface: joint_state
    command_topic: forward_velocity_controller/commands
/**/recorder:
  ros__parameters:
    output: ''                     # '' = rosbag2_YYYY_MM_DD-HH_MM_SS in the working directory
    discovery_period_s: 0.2                          # s
    chunk_flush_period_s: 0.5                        # s
