# The gait library. A gait is data: its period, and for each leg (order FR, FL, HR, HL)
# the phase offset at which its stance starts and its duty factor (stance fraction).
# Offsets and duties are MIT Cheetah-Software's tables (10 segments a period, divided by 10),
# so their period is 10 MPC steps of 0.026 s = 0.26 s. A duty may be one number for all legs.
#
# `tuning` overrides controller settings while the gait is in force (gait_env.core.gaits.GaitTuning).
# The overrides were chosen by 20 s closed-loop runs of every gait at the speeds of the test
# list: with the default weights the bound pitches up and the gallop falls; with the
# weights that hold them the trot rides 2 cm high; the pronk falls with the swing legs'
# inertial feed-forward, which the trot needs above 1.5 m/s. The pronk keeps the default MPC
# weights: the angular-rate and speed weights it once had, tuned before the MPC took its moment
# arms about the measured position, made it pitch 10 to 17 degrees RMS and fall in 14 of 18
# runs at up to 1.5 m/s and +-0.25 rad/s (8 s, seeds 2 and 3); with the defaults, 0 of 18.
# The pace steps under its ab/ad joints (footstep_lateral_offset_m 0): with the stance points
# of the other gaits, 0.11 m to the side, each lateral pair stands too far off the centre
# of mass and the pace fell within a second at every command of an 8 s sweep. The gallop
# too: with the wide stance it fell in 6 of 9 commands of that sweep, without in 3.
# The bound, the pronk and the gallop map the MPC's forces through the whole robot's dynamics
# (whole_body, gait_env.whole_body): the legs are 60 % of the mass, and their motion spoils the
# lumped model. In 8 s runs from 2 seeds over the envelope's grids, with it against the 10 s
# envelope without: gallop (1.5 to 3.5 m/s, -0.75 to 0.75 rad/s) 9 falls of 50 against 62 of 125;
# pronk (0 to 1.5 m/s, -0.5 to 0.5 rad/s) 0 of 40 against 39 of 100; bound at 2 to 3 m/s turning
# 1 of 24 against 35 of 60. The trot keeps it off: with it the trot fell at 2 m/s.
stand:
  period_s: 0.26
  offsets: [0.0, 0.0, 0.0, 0.0]
  duty: 1.0
walk:
  period_s: 0.26
  offsets: [0.0, 0.3, 0.5, 0.8]
  duty: 0.5
  tuning:
    mpc_state_weights: [1, 1, 10, 5, 5, 200, 0, 0, 0.3, 0.2, 0.2, 0.1]
trot:
  period_s: 0.26
  offsets: [0.0, 0.5, 0.5, 0.0]
  duty: 0.5
  tuning:
    # Stance points 0.03 m outward of the ab/ad joints, not the hip link's 0.062: at 2.5 m/s
    # turning at 0.75 rad/s (with and without 0.4 m/s sideways), 10 s from 5 starts, 9 of 45
    # runs fell, where the last envelope (docs/envelope before this change) had 29 of 45. At
    # 1 m/s turning at 1 rad/s it rolls 2.5 degrees against 1.4 and drifts 0.03 m/s against
    # 0.02 (8 s, 2 starts); the env's argmin falls in 10 of 100 episodes against 9.
    footstep_lateral_offset_m: 0.03
    # Lateral integral action (gait_env.core.reference): at 2.5 m/s turning at 0.75 rad/s with
    # a lateral command outward of the turn the trot slid outward at 0.36 to 0.42 m/s and fell
    # in 9 of 10 runs; with a gain of 1/s 5 of 10 (the envelope's fast trot, 165 runs: 6 falls
    # against 10; 4 with the MPC's trim not rate-limited, which made argmin's phase fall in the
    # switch table; at 2/s, 7).
    lateral_integral_gain_per_s: 1.0
    # Late touchdown (gait_env.core.controller_config.LegControlConfig.late_touchdown): at
    # 2.5 m/s turning at 0.75 rad/s against 0.4 m/s outward of the turn, 8 to 10 % of the
    # planned stance time had the foot still in the air, and a quarter of the MPC's vertical
    # force went to such feet: the trot slid outward at 0.77 m/s (0.37 over its command) and ran
    # 0.25 m/s slow. Waiting for those feet (at most 15% of the stance), 0.45 m/s (0.05 over)
    # and 0.07 m/s, 1 degree of roll (3 starts of 10 s). argmin on 100 env episodes: 0 falls
    # either way.
    late_touchdown: true
    # Roll compensation (gait_env.core.reference): turning, the trot rolled outward steadily (mean
    # |roll| 1.3 to 1.8 degrees at 1 m/s and 0.75 to 1.5 rad/s, 2.6 at 2 m/s and 0.75 rad/s, 9.4
    # and 9.8 at 2.5 m/s against a lateral command outward of the turn); with a gain of 3/s 0.2,
    # 0.45, 0.4, and 4.5 and 6.0 (the envelope, 5 starts of 10 s). Its falls at 2.5 m/s turning at
    # 0.75 rad/s: 7 of 30 against 6. argmin on the env's episodes, with the bound's pitch compensation: 9 falls
    # of 300 (3, 2 and 4 per hundred; seeds 10000 to 10299) against 13 with the bound's alone.
    roll_integral_gain_per_s: 3.0
    # Stance damping, horizontal only (gait_env.core.controller_config.LegControlConfig.stance_kd;
    # the bound's and the gallop's are vertical): with the elliptic friction cone (gait_env/assets)
    # the envelope's trot fell in 3 of its 435 runs, all at 2.5 m/s turning left at 0.75 rad/s
    # against a 0.4 m/s sideways command outward of the turn, and in none with it; there its peak
    # pitch is 10.5 degrees against 32.7, but it still slid outward at 0.36 m/s (until its late
    # touchdown above), and its speed
    # error at the two such corners is 0.24 and 0.30 m/s against 0.22 and 0.16. Leaving the gallop
    # for the trot (the switch table, 1 step) argmin's phase fell in 3 of 3 cases without it, 0
    # with it. argmin on the env's episodes: 2 falls of 600 (seeds 10000 to 10599) as without,
    # mean return -121.9 against -122.0. At 10 on every axis the envelope's edge held too but
    # argmin fell in 3 of 300 (-125.2); at 5 on every axis 1 of 90 edge runs fell; before the
    # cone, 20 sideways made the fast trot slide outward at 0.45 to 0.62 m/s.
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
    footstep_lateral_offset_m: 0.0
bound:
  period_s: 0.26
  offsets: [0.5, 0.5, 0.0, 0.0]
  duty: 0.4
  tuning:
    whole_body: true
    mpc_state_weights: [1, 1, 10, 5, 5, 200, 0, 0, 0.3, 0.2, 0.2, 0.1]
    # Pitch compensation (gait_env.core.reference): the bound rode nose down, mean pitch 5.4
    # degrees at 2.5 m/s straight and 6.5 turning at 0.75 rad/s (seconds 3 to 6, seed 1), peak
    # 25 to 27 at 2.5 m/s turning at 0.75 rad/s over the envelope; with a gain of 3/s the mean is
    # 0.1 and -0.05 (0.19 and 0.31 with the stance damping below, the elliptic friction cone and
    # the forward trim, which leave 1.8 and 2.5 without the gain), and the envelope's peak pitch
    # 13.2 at most wherever the bound held. At 3
    # m/s turning at 0.75 rad/s it fell in 4 of 10 runs against 6. argmin on the env's
    # episodes: 13 falls of 300 as without (with the trot's roll compensation 9). The gallop
    # keeps none: with the same gain it fell in 3 of its 75 fast envelope runs (against 0) and
    # slid outward at 0.25 to 0.28 m/s turning at 0.375 rad/s.
    pitch_integral_gain_per_s: 3.0
    # Stance damping, vertical only (gait_env.core.controller_config.LegControlConfig.stance_kd),
    # as the gallop's but at 8 N s/m. Before the elliptic friction cone (gait_env/assets) the bound
    # fell in 4 of 10 runs at 3 m/s turning at +-0.75 rad/s without it and in none with it (at 15
    # argmin fell in 2 of 300 env episodes against 0 at 8). With that cone it holds there either
    # way, and the damping keeps its peak pitch at 11.6 degrees against 16.0 and its outward drift
    # at 0.13 m/s against 0.20 (the envelope's 5 starts), its speed error 0.20 against 0.17 m/s;
    # argmin falls in 2 of 600 env episodes against 1 with the gallop's damping alone.
    stance_kd: [0.0, 0.0, 8.0]
pronk:
  period_s: 0.26
  offsets: [0.0, 0.0, 0.0, 0.0]
  duty: 0.4
  tuning:
    whole_body: true
    swing_feedforward: false
    swing_apex_m: 0.04
gallop:
  period_s: 0.26
  offsets: [0.0, 0.2, 0.7, 0.9]
  duty: 0.4
  # Turning left faster than 0.3 rad/s, the gallop runs its mirror image (FL at 0, FR at 0.2,
  # HL at 0.7, HR at 0.9). This table holds fast turns to the right and falls in fast turns to
  # the left, its mirror image the other way round: 10 s from 5 starts, at 3 m/s and +0.75 rad/s
  # 5 of 5 runs fell, mirrored 0; at 2.5 m/s 1 of 5 and 0; at 3 m/s and -0.75 rad/s 0 of 5,
  # mirrored 5 of 5. Up to 0.375 rad/s this table holds both ways to 3 m/s, and in the env's
  # episodes (turns up to 0.5 rad/s) entering the mirror image from the bound turning left at
  # 0.24 to 0.35 rad/s fell where this table held (argmin 8 falls of 100 against 6), hence a
  # threshold of 0.5 until the stance damping below. With it this table drifted inward at 0.17 to
  # 0.27 m/s turning left at 0.375 rad/s from 2.5 to 3.5 m/s (its lateral trim at its bound); at
  # 0.3 the mirror image runs there and drifts 0.05 to 0.10, as this table turning right, and
  # argmin falls in 2 of 600 env episodes (seeds 10000 to 10599) against 1, mean return -122.0
  # against -121.9 (the elliptic friction cone of gait_env/assets). The table is chosen when the
  # gait starts or is entered, from the command's yaw rate, and kept until the gait is left.
  mirror_turning_left_rad_s: 0.3
  tuning:
    whole_body: true
    footstep_lateral_offset_m: 0.0
    # Roll and pitch weighted 3, not 1: argmin on the env's episodes fell in 16 of 300 (seeds
    # 10000 to 10299, 5, 5 and 6 per hundred) against 22 (8, 7 and 7); the envelope's gallop
    # peak pitch at 2.5 m/s fell from 9.8 to 7.0 degrees. Weighting roll alone (5) fell in 13
    # of the first hundred, the bound's roll and pitch at 3 as well in 12.
    mpc_state_weights: [3, 3, 10, 2, 2, 200, 0, 0, 0.3, 1, 1, 0.1]
    # The footstep planner's centrifugal term at its full (h / g) v x w, not half: with one or
    # two feet down the lateral force must pass near the centre of mass, and at half the
    # gallop slid outward in turns: mean body-frame drift 0.20 to 0.47 m/s at 0.75 rad/s and
    # 1.5 to 3 m/s, 0.04 to 0.29 at 0.375 rad/s; at 1.0, 0.04 to 0.12 at all of them (the
    # envelope, 5 starts of 10 s). Straight, it still drifts 0.09 to 0.14 m/s. The trot keeps
    # 0.5: at 1.0 it rolled less turning at 1 m/s (0.4 degrees against 1.8) but fell in 26 of
    # the envelope's 435 runs against 9, at 2.5 m/s turning at 0.75 rad/s.
    footstep_centrifugal_gain: 1.0
    # The MPC's first-step normal forces capped by what each leg's joints can push in its pose,
    # at 75% of their torque limits over the whole friction pyramid (gait_env.core.torque_caps).
    # Without it the gallop fell in 16 of the envelope's 125 runs, all at 3.5 m/s turning, where
    # stance joints sat at their torque limits; with it in 0 of 250 (10 starts a point). At 0.8,
    # 11 of 250 fell; at 0.6 it could not hold 3 m/s turning at 0.375 rad/s. argmin on the env's
    # episodes: 13 falls of 300 against 15 (seeds 10000 to 10299).
    stance_torque_margin: 0.75
    # Lateral integral action (gait_env.core.reference), as the trot: straight, the gallop drifted
    # sideways at 0.09 to 0.15 m/s from 1.5 to 3.5 m/s with its cap and no integral (its footfalls
    # are not symmetric); with a gain of 1/s at 0.002 to 0.034 (0.063 at most turning; the
    # envelope, 5 starts of 10 s), and no run of it fell. argmin on the env's episodes, with the
    # trot's: 13 falls of 300 (4, 2 and 7 per hundred), as with the gallop's cap alone.
    lateral_integral_gain_per_s: 1.0
    # Stance damping, vertical only (gait_env.core.controller_config.LegControlConfig.stance_kd):
    # each stance foot's ground force is the MPC's plus 15 N s/m times the vertical part (trunk
    # axes) of v_foot - omega x (foot - trunk). Over a planted foot that is -omega x (foot -
    # trunk): it damps the trunk's roll and pitch rates (not its heave) at every leg tick, between
    # the MPC's 26 ms steps. argmin fell in the env's episodes 0.3 to 0.5 s after entering the
    # gallop from the bound: both hind feet down, nose up, then down at 2.5 rad/s, the front joints
    # at their limits, one front foot left to stop the pitch and the trunk rolling over. Every
    # bound phase at the switch x every gallop entry (600 switches from a 2.45 m/s bound
    # accelerating to 2.9 m/s, straight and +-0.3 rad/s, 2 starts; the bound damped at 8): 62 fell
    # without, 38 / 37 / 29 / 30 with 10 / 15 / 20 / 30 (79 without the bound's too). argmin on
    # the env's episodes (seeds 10000 to 10599, the gallop damped alone): 20 falls of 600 without,
    # 1 at 15 and 1 at 20 (mean return -122.0 and -125.4 against -127.3), 2 of the first 300 at
    # 10, 0 of 300 at 30 (-135.1). These were measured before the elliptic friction cone
    # (gait_env/assets); with it, 28 of 600 fall without any stance damping, 2 with the bound's
    # and this. The horizontal parts slowed the bound by 0.25 to 0.5 m/s (a
    # bound's pitch swing is part of its stride: damping it through the feet's horizontal forces
    # takes thrust).
    stance_kd: [0.0, 0.0, 15.0]
