# Franka Emika Panda as the planner's arm: the URDF chain panda_link0 -> panda_hand_tcp, joint
# names and position and speed limits from the URDF's <limit> tags. URDF has no acceleration
# limits: these are Franka's published joint limits (rad/s^2), used by eq. (12).
urdf: panda_arm.urdf
base_link: panda_link0
tip_link: panda_hand_tcp
acceleration_limit: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
