# The command envelope of every gait (gait_env.studies.envelope, `gait-env envelope --out DIR`): the grid
# of commands each gait must hold without a fall (issue 9, item 2), every point run from `seeds`
# perturbed starts (RunSpec seeds 1..seeds) for `duration_s` each.
#
#   gait-env envelope --out runs/envelope
#   gait-env envelope --config my_envelope.yaml --gaits trot,bound --out runs/envelope
#
# Each grid is the product of its axes (body-frame forward speed vx, lateral speed vy, yaw rate),
# less the points where |vx * yaw rate| exceeds max_centripetal_m_s2 (the centripetal acceleration
# of the turn; null: no limit). vy_m_s may be left out (only 0). An unknown key, gait or an
# out-of-range value is an error naming the key and this file.

seeds: 5          # perturbed starts per grid point: RunSpec seeds 1..seeds
duration_s: 10.0  # simulated time of each run, s

# --quick (a smoke test): each axis keeps its two end values and its value nearest zero;
# fewer, shorter runs.
quick:
  seeds: 2
  duration_s: 2.0

gaits:
  trot:
    vx_m_s: [-0.5, 0.0, 0.5, 1.0, 1.5, 2.0, 2.5]
    vy_m_s: [-0.4, 0.0, 0.4]
    yaw_rate_rad_s: [-1.5, -0.75, 0.0, 0.75, 1.5]
    max_centripetal_m_s2: 2.0
  pace:
    vx_m_s: [0.0, 0.5, 1.0]
    yaw_rate_rad_s: [-1.0, -0.5, 0.0, 0.5, 1.0]
  walk:
    vx_m_s: [0.0, 0.2, 0.4, 0.6]
    yaw_rate_rad_s: [-1.0, -0.5, 0.0, 0.5, 1.0]
  bound:
    vx_m_s: [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    yaw_rate_rad_s: [-0.75, -0.375, 0.0, 0.375, 0.75]
  gallop:
    vx_m_s: [1.5, 2.0, 2.5, 3.0, 3.5]
    yaw_rate_rad_s: [-0.75, -0.375, 0.0, 0.375, 0.75]
  pronk:
    vx_m_s: [0.0, 0.5, 1.0, 1.5]
    yaw_rate_rad_s: [-0.5, -0.25, 0.0, 0.25, 0.5]
