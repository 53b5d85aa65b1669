format: fault_tolerant_planner/coefficient_function
version: 1
units:
  time: s
  c: rad^2/(m^3 s)
  jump: rad/s
method: direct
arm:
  name: panda
  fingerprint: 0f5ef4c9f9e24495
path:
  scenario: panda_straight_line
  fingerprint: 7ce58942447441f7
  duration: 6.0
  blend_time: 1.5
  control_interval: 0.05
locked_joint: panda_joint4
joints_considered:
- panda_joint4
bernstein:
  degree: 6
  duration: 6.0
  weights:
  - -0.7446559275274055
  - 34.40765873520562
  - -74.4544030197893
  - 47.5038611845284
  - -44.56312445825309
  - -34.40415660952855
  - -6.917600932021481
fit:
  iterations: 5
  shrink: 1.0
  objective: mean
verification:
  panda_joint4:
    avg_jump_before: 0.06051117283384271
    avg_jump_after: 0.02173524667895195
    reduction: 0.6408060584342887
    max_jump_before: 0.13774849746077245
    max_jump_after: 0.06082797029359748
    max_reduction: 0.5584128218101263
    healthy_max_step_change: 0.012165663383955859
    checks_passed: true
    lock_times_checked: 120
