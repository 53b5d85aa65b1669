# ftplanner demo --tasks config/tasks_two_locks.yaml
# The paper's task (Section 4.3, 12 s) first, then three goals sent while the nodes run:
# joint_2 locks during the second goal, joint_6 during the third (planned on the arm with
# joint_2 locked, its c(t) made for a lock of joint_6). Times: s after the first task started.
scenario: scenario_4_3.yaml
planner:
  lock_candidates: [joint_2, joint_6]   # c(t) of each goal covers a lock of these (healthy ones)
  max_tip_speed: 0.3                    # m/s
  max_tip_accel: 0.15                   # m/s^2
tasks:
  - {at: 13.0, goal: [9.0, 1.0, 3.0]}
  - {at: 21.0, goal: [8.2, 2.5, 4.0]}
  - {at: 26.0, lock: joint_2}
  - {at: 34.0, goal: [9.0, 0.5, 3.2]}
  - {at: 38.0, lock: joint_6}
timeout_s: 180
