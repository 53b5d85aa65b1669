# SSRMS-type 7-DOF arm of the paper's Table 1, in SI units.
#
# Convention: STANDARD Denavit-Hartenberg rows (theta_i, d_i, a_i, alpha_i), link transform
#   A_i = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i),
# theta_i is an offset added to the joint angle q_i. The end-effector point is the origin of
# frame 7 (tool offset zero). Table 1 heads its last two columns a_{i-1}, alpha_{i-1}; read that
# way (modified DH) the table does not reproduce Table 3, read as standard rows it does.
name: ssrms_type_7dof
convention: standard          # standard | modified
units: {length: m, angle: rad}
joints:
  - {name: joint_1, theta: 0.0,                 d: 0.6, a: 0.0, alpha: 1.5707963267948966}
  - {name: joint_2, theta: 1.5707963267948966,  d: 0.5, a: 0.0, alpha: -1.5707963267948966}
  - {name: joint_3, theta: 0.0,                 d: 0.5, a: 5.0, alpha: 0.0}
  - {name: joint_4, theta: 0.0,                 d: 0.5, a: 5.0, alpha: 0.0}
  - {name: joint_5, theta: 0.0,                 d: 0.5, a: 0.0, alpha: 1.5707963267948966}
  - {name: joint_6, theta: -1.5707963267948966, d: 0.5, a: 0.0, alpha: -1.5707963267948966}
  - {name: joint_7, theta: 0.0,                 d: 0.6, a: 0.0, alpha: 0.0}
# End-effector point in frame 7, m.
tool: [0.0, 0.0, 0.0]
# Limits of eq. (12), the same for every joint unless a list of 7 is given.
# 0.1 rad/s (5.7 deg/s) is about the rated joint speed of SSRMS-class arms; 0.5 rad/s^2 bounds the
# planned (lock-free) motion only: the step at the lock is the quantity being minimised and is
# reported as an acceleration demand, not used to reject c.
velocity_limit: 0.1           # rad/s
acceleration_limit: 0.5       # rad/s^2
