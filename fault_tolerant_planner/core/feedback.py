"""
Drift-free tracking: resolved rate with task-space feedback (beyond the paper).

The paper integrates open loop (eq. 19) and accepts the drift. With the commanded task velocity

    xd_cmd(t_s) = xd_d(t_s) + K (x_d(t_s) - p_e(q_s)),

the Euler-integrated error obeys e_{s+1} = (1 - K dt) e_s + d_s, with d_s the one-step drift
of the open-loop law (of order 1e-5 m here): it stays near d / (K dt) instead of summing up.
The default K = 5 1/s (K dt = 0.25 at 20 Hz) keeps the error under 1 mm with margin (0.7 mm
in the 4.3 scenario, 0.84 mm with K = 4), is an eighth of the discrete stability bound 2 / dt,
and stays insensitive to measurement latency (K * 10 ms = 0.05), provided the error is taken
at the measurement's own time (the planner node does). The feedback term is small at a lock
(K times a sub-millimetre error), so the jump of eq. (14) and its compensation are kept.
``gain = 0`` is the paper's open loop. Runs with feedback: :func:`delayed_lock.simulate_loop`.
"""

DEFAULT_GAIN = 5.0   # 1/s
