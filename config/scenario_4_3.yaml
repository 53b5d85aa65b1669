# Sections 4.3 and 4.4 of the paper: a lock of joint 2 at an unknown time.
name: paper_section_4_3
arm: ssrms_arm.yaml
start_configuration_deg: [-61.5146, -176.3220, 145.8516, -60.7288, 129.9836, 169.1376, 0]
target_position: [9.6, 0.0, 3.0]       # m
duration: 12.0                         # s
blend_time: 2.0                        # s
control_interval: 0.05                 # s
lock: {joint: joint_2, time: 6.0}      # s; the time is only the default of single runs
position_threshold: [0.01, 0.01, 0.01] # m
c_search: {min: -2.0e-3, max: 2.0e-3, step: 1.0e-5}
# A-priori sampling and fit of c_k(t), Section 3.3.
# fit_threshold is on the relative criterion e / sum(c_i^2) (the paper's e_c = 1e-4 is in its own
# units of c and does not carry over).
sampling: {failure_times: 40, polynomial_order: 5, fit_threshold: 1.0e-2}
