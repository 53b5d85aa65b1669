# Section 4.2 of the paper: a lock of joint 2 at a known time, t_f = 10 s (Table 2).
name: paper_section_4_2
arm: ssrms_arm.yaml                    # relative to this file
start_configuration_deg: [-50, -170, 150, -60, 130, 170, 0]
target_position: [9.6, 0.0, 3.0]       # m; the paper's target pose also gives an orientation
                                       # (-1, -0.5, -2) rad, unused: the task is position only
duration: 20.0                         # s, task cycle T
blend_time: 5.0                        # s, parabolic blend t_a of the trapezoidal speed profile
control_interval: 0.05                 # s
lock: {joint: joint_2, time: 10.0}     # s
position_threshold: [0.01, 0.01, 0.01] # m, l of eq. (26)
# Grid of c for Section 3.2, in rad^2/(m^3 s) (c grad w is in rad/s). Signed: nothing in the
# method makes c >= 0. The paper's own values of c (0..0.36) are in other units.
c_search: {min: -2.0e-3, max: 2.0e-3, step: 1.0e-5}
