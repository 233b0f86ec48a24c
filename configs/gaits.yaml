# The gait library. A gait is data: its period, and for each leg (order FR, FL, HR, HL)
# the phase offset at which its stance starts and its duty factor (stance fraction).
# Offsets and duties are MIT Cheetah-Software's tables (10 segments a period, divided by 10),
# so their period is 10 MPC steps of 0.026 s = 0.26 s. A duty may be one number for all legs.
#
# `tuning` overrides controller settings while the gait is in force
# (gait_env.core.gait.gaits.GaitTuning); a setting left out keeps the controller's own
# (configs/controller.yaml). One line of why per entry here; the measurements behind each are
# in docs/controller.md, one section per setting.
stand:
  period_s: 0.26
  offsets: [0.0, 0.0, 0.0, 0.0]
  duty: 1.0
walk:
  period_s: 0.26
  offsets: [0.0, 0.3, 0.5, 0.8]
  duty: 0.5
  tuning:
    # Attitude weighted 1 (default 0.25), as the bound: chosen by 20 s runs at the test speeds.
    mpc_state_weights: [1, 1, 10, 5, 5, 200, 0, 0, 0.3, 0.2, 0.2, 0.1]
trot:
  period_s: 0.26
  offsets: [0.0, 0.5, 0.5, 0.0]
  duty: 0.5
  tuning:
    # Stance points 0.03 m outward of the ab/ad joints: the hips' 0.062 fell at 2.5 m/s turning.
    footstep_lateral_offset_m: 0.03
    # Lateral integral action: turning fast against an outward sideways command it slid outward.
    lateral_integral_gain_per_s: 1.0
    # Wait for late feet: MPC force planned onto feet still in the air made it slide and run slow.
    late_touchdown: true
    # Roll compensation: turning, the trot rolled outward steadily.
    roll_integral_gain_per_s: 3.0
    # Horizontal stance damping: its fastest outward-sideways turns fell without it.
    stance_kd: [10.0, 10.0, 0.0]
trot_running:
  period_s: 0.26
  offsets: [0.0, 0.5, 0.5, 0.0]
  duty: 0.4
pace:
  period_s: 0.26
  offsets: [0.5, 0.0, 0.5, 0.0]
  duty: 0.5
  tuning:
    # Steps under the ab/ad joints: a lateral pair on the wide stance stands too far off the centre.
    footstep_lateral_offset_m: 0.0
bound:
  period_s: 0.26
  offsets: [0.5, 0.5, 0.0, 0.0]
  duty: 0.4
  tuning:
    # Whole-body stance: the legs are 60 % of the mass, and their motion spoils the lumped model.
    whole_body: true
    # Attitude weighted 1 (default 0.25): with the default weights the bound pitches up.
    mpc_state_weights: [1, 1, 10, 5, 5, 200, 0, 0, 0.3, 0.2, 0.2, 0.1]
    # Pitch compensation: the bound rode nose down.
    pitch_integral_gain_per_s: 3.0
    # Vertical stance damping: damps the trunk's pitch and roll rates between MPC steps.
    stance_kd: [0.0, 0.0, 8.0]
pronk:
  period_s: 0.26
  offsets: [0.0, 0.0, 0.0, 0.0]
  duty: 0.4
  tuning:
    # Whole-body stance: without it the pronk fell in 39 of its 100 envelope runs.
    whole_body: true
    # No swing feed-forward: all four legs swing together, and it shakes the pronk.
    swing_feedforward: false
    # A 4 cm swing (default 6 cm): chosen by the same 20 s runs as the other overrides.
    swing_apex_m: 0.04
gallop:
  period_s: 0.26
  offsets: [0.0, 0.2, 0.7, 0.9]
  duty: 0.4
  # Turning left faster than this the mirror image runs: each table falls in fast turns one way.
  mirror_turning_left_rad_s: 0.3
  tuning:
    # Whole-body stance: the legs are 60 % of the mass, and their motion spoils the lumped model.
    whole_body: true
    # Steps under the ab/ad joints: it cannot balance a single foot on the wide stance.
    footstep_lateral_offset_m: 0.0
    # Roll and pitch weighted 3, speed 1: with one or two feet down the attitude needs more weight.
    mpc_state_weights: [3, 3, 10, 2, 2, 200, 0, 0, 0.3, 1, 1, 0.1]
    # The full centrifugal term (h / g) v x w: at the seed's half the gallop slid outward in turns.
    footstep_centrifugal_gain: 1.0
    # First-step normal forces capped at 75% of joint torque: it asked more than its legs can push.
    stance_torque_margin: 0.75
    # Lateral integral action: its footfalls are not symmetric, and straight it drifted sideways.
    lateral_integral_gain_per_s: 1.0
    # Vertical stance damping: entering it from the bound the trunk pitched over between MPC steps.
    stance_kd: [0.0, 0.0, 15.0]
