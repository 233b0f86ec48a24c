# Example override of the locomotion controller's settings (gait_env.core.controller_config.ControllerConfig).
#
#   gait-env run --gait trot --speed 1.0 --config configs/controller.yaml
#
# Every key is optional: a key left out keeps its default from the code. The values below ARE
# the defaults (tests/test_cli_run.py checks that), so this file changes nothing until you edit
# it. An unknown key or an out-of-range value is an error naming the key and this file. Each run
# writes its fully resolved settings to <out>/config.yaml.
#
# A gait may set its own value of some of these while it is in force (configs/gaits.yaml,
# `tuning:`). gait_env.core.settings lists every tuning setting once, with its default here, the
# gaits that override it and why, and resolves a gait's effective settings.

mpc:
  horizon_steps: 10        # MPC steps over the horizon (10 x 0.026 s = one 0.26 s gait period)
  dt_s: 0.026              # length of one MPC step, s; a whole multiple of leg_dt_s (0.002 s)
  mu: 0.4                  # friction coefficient of the friction pyramid
  fz_max_n: 180.0          # largest normal force of one foot, N
  # Diagonal of Q, order: roll, pitch, yaw, x, y, z, wx, wy, wz, vx, vy, vz.
  state_weights: [0.25, 0.25, 10.0, 5.0, 5.0, 200.0, 0.0, 0.0, 0.3, 0.2, 0.2, 0.1]
  force_weight: 4.0e-05    # alpha of R = alpha I, 1/N^2
  solver: daqp             # daqp or piqp: their own dense path; proxqp, clarabel, quadprog, osqp: through qpsolvers

footstep:
  raibert_gain: 0.03       # k of the Raibert heuristic, s: foothold += k (v - v_cmd)
  max_offset_m: 0.2        # foothold offset from the hip clipped to +- this, m
  use_centrifugal: true    # add the centrifugal term of the footstep planner (eq. 4)
  centrifugal_gain: 0.5    # its factor of (h / g) v x w (the seed's 1/2; gaits.yaml: 1.0 for the gallop)
  lateral_offset_m: 0.062  # stance points this far outward of the ab/ad joints, m (gaits.yaml: trot, pace, gallop)

legs:
  swing_apex_m: 0.06       # swing-foot rise at mid-swing, m
  swing_kp: [700.0, 700.0, 400.0]   # swing Cartesian stiffness, body x y z, N/m
  swing_kd: [7.0, 7.0, 10.0]        # swing Cartesian damping, body x y z, N s/m
  stance_kd: [0.0, 0.0, 0.0]        # stance damping, body x y z, N s/m (gaits.yaml: z for bound, gallop)
  swing_feedforward: true  # add the swing legs' inverse-dynamics torques M J^-1 a_des
  late_touchdown: false    # on: a foot late to touch down carries no MPC force and reaches down
  reach_down_m: 0.03       # how far below the ground a late foot reaches, m
  late_touchdown_window: 0.15 # a late foot is waited for up to this fraction of its stance
  whole_body: false        # stance torques through the whole robot's dynamics (gaits.yaml: on for bound, gallop, pronk)
  whole_body_accel_weight: 3.0  # trunk-acceleration error against force change in that map

reference:
  max_accel_m_s2: 2.0      # ramp of the reference speed toward the command, m/s^2
  max_speed_error_m_s: 0.3  # the reference speed stays within this of the measured speed, m/s
  lateral_integral_gain_per_s: 0.0  # lateral integral action, 1/s (0: off; gaits.yaml: 1.0 for the trot and gallop)
  roll_integral_gain_per_s: 0.0   # roll compensation, 1/s (0: off; gaits.yaml sets it per gait)
  pitch_integral_gain_per_s: 0.0  # pitch compensation, 1/s (0: off; gaits.yaml sets it per gait)
  ramp_over_horizon: true   # the horizon's speed goes on ramping toward the command at max_accel_m_s2
  forward_integral_gain_per_s: 1.0  # forward integral action, every gait (each its own trim), 1/s (0: off)
  lateral_trim_max_m_s: 0.3         # the lateral trim's largest magnitude, m/s
  lateral_trim_rate_m_s2: 0.3       # how fast the lateral trim handed to the MPC may move, m/s^2
  forward_trim_max_m_s: 0.3         # the forward trim's largest magnitude, m/s
  forward_trim_rate_m_s2: 0.3       # how fast the forward trim handed to the MPC may move, m/s^2
  attitude_trim_max_rad: 0.2        # the roll and pitch trims' largest magnitude, rad
  attitude_trim_rate_rad_s: 0.5     # how fast the attitude trims handed to the MPC may move, rad/s
  attitude_trim_min_speed_m_s: 0.2  # the attitude trims integrate only above this forward speed, m/s

# Gait switches (gait_env.core.gait.scheduler.GaitScheduler.switch): a leg in stance whose swing
# left in the target gait is short stays down through it, if its whole stance then lets the
# foot, falling behind its hip at the body's speed, travel at most switch_stance_travel_m
# (twice the footstep planner's 0.2 m reach); else it lifts off for the short swing.
min_swing_fraction: 0.5    # of the target's swing time: shorter swings are skipped
switch_stance_travel_m: 0.4  # m
