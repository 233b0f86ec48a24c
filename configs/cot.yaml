# Cost of transport against commanded speed for every gait (gait_env.studies.cost_of_transport,
# `gait-env cot --out DIR`): each gait at each speed from `starts` perturbed starts (RunSpec
# seeds 1..starts), `duration_s` each, straight unless yaw_rate_rad_s is set.
#
#   gait-env cot --out runs/cot
#   gait-env cot --config my_cot.yaml --gaits trot,gallop --yaw-rate 0.5 --out runs/cot
#
# The values below ARE the defaults of the code (tests/test_cot.py checks that). An unknown key,
# gait or an out-of-range value is an error naming the key and this file.

# The env's library of locomotion gaits. trot_running (the trot at duty 0.4, no tuning of its
# own) is left out: the envs never use it (it may be named here or with --gaits); stand is refused.
gaits: [walk, trot, pace, bound, gallop, pronk]
# Commanded forward speeds, m/s, each in [0.1, 4].
speeds_m_s: [0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0, 3.25, 3.5]
yaw_rate_rad_s: 0.0   # commanded yaw rate, rad/s (0: straight)
starts: 3             # perturbed starts per point: RunSpec seeds 1..starts
duration_s: 8.0       # simulated time of each run, s

# A point counts for the least-CoT gait (and the crossovers) only if at most max_fall_share of
# its starts fell and the gait held the command: its mean |v_x error| after the start-up ramp at
# most max(max_speed_error_m_s, max_speed_error_fraction * speed). Other points are still shown.
max_fall_share: 0.0
max_speed_error_m_s: 0.1
max_speed_error_fraction: 0.2

# --quick (a smoke test): a couple of gaits and speeds, one short run each.
quick:
  gaits: [trot, gallop]
  speeds_m_s: [1.0, 2.0]
  starts: 1
  duration_s: 2.0
