# Settings of the GaitTransition envs (gait_env.envs.env_config.EnvConfig).
#
#   gait-env evaluate --config configs/env.yaml --out eval
#   gymnasium.make("GaitTransition-v1", config="configs/env.yaml")
#
# Every key is optional: a key left out keeps its default from the code. The values below ARE
# the defaults (tests/test_env.py checks that), so this file changes nothing until you edit it.
# An unknown key or an out-of-range value is an error naming the key and this file. The
# locomotion stack can be set here too, under `controller:` (the keys of configs/controller.yaml).

schedule:
  gaits: [trot, bound, gallop]   # from slow to fast; the observation's one-hots follow this order
  upper_speeds_m_s: [1.6, 2.3]   # gait i is desired up to upper_speeds_m_s[i] (reference forward speed, m/s)
  hysteresis_m_s: 0.1            # a gait is left only this far past its range, m/s

transition:
  candidates: grid               # the env needs `grid`: the action space is Discrete(grid_size)
  grid_size: 10                  # K candidate entry phases k / K of the target gait's cycle
  horizon: full                  # evaluation horizon of the predicted costs: full or half a target period
  method: qp                     # predicted cost: qp (MPC optimum) or rollout (closed loop on the lumped model)

episode:
  duration_s: 12.0               # simulated length of an episode, s
  speed_min_m_s: 0.4             # slowest forward-speed level, m/s
  speed_max_m_s: 3.0             # fastest forward-speed level, m/s (the gallop holds to 3 m/s)
  band_margin_m_s: 0.15          # levels keep this far from a threshold's hysteresis band, m/s
  hold_s: [1.0, 2.0]             # a level is held this long (uniform) once reachable, s
  ramp_s: [0.3, 1.2]             # a ramp between levels lasts this long (uniform), s
  step_probability: 0.3          # chance that a level change is a step instead of a ramp
  lateral_speed_max_m_s: 0.2     # lateral speed of a level, uniform in +- this, m/s ...
  lateral_probability: 0.3       # ... with this probability (else 0)
  yaw_rate_max_rad_s: 0.5        # yaw rate of a level, uniform in +- this, rad/s ...
  yaw_probability: 0.3           # ... with this probability (else 0)

reward:
  tracking_weight: 1.0           # reward_tracking = - this * sum over MPC steps of e^T Q e
  force_weight: 1.0              # reward_force = - this * sum over MPC steps of alpha ||f||^2
  fall_penalty: 100.0            # reward_fall = - (this + fall_penalty_per_s x the profile time left) on a fall
  fall_penalty_per_s: 40.0       # per second left: more than surviving costs, so an early fall never pays

render:
  width: 480                     # pixels
  height: 360
  distance_m: 1.6                # tracking camera distance from the trunk, m
  azimuth_deg: 120.0
  elevation_deg: -20.0
  fps: 30.0                      # video frames per simulated second

min_dwell_s: 0.5                 # a new decision waits this long after the last switch, s
init_joint_noise_rad: 0.02       # start: home leg angles +- this (uniform), rad
observe_costs: true              # false = the Blind variant (no predicted costs in the observation)
record_timing: false             # true: wall-clock timings (*_ms) in info (not deterministic)
