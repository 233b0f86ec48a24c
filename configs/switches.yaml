# The switch table (gait_env.studies.switch_cases.SwitchTableConfig): every switch the env can ask for,
# each run at EVERY candidate entry phase of the env's grid from the same steady start.
#
#   gait-env switches --out runs/switches
#   gait-env switches --config my_switches.yaml --cases 'trot-bound*' --out runs/tb
#
# Each entry is one switch, run once per yaw rate in `yaw_rates_rad_s` (the yaw-rate command holds
# before and after the switch; counter-clockwise +). The robot starts at home in `from_gait`,
# commanded to `speed_from` (forward, m/s); at `switch_time_s` (moved to the next MPC step) the
# command steps to `speed_to` and the robot enters `to_gait` at the candidate phase of the run,
# while the body reference accelerates toward `speed_to` at its limit
# (ReferenceConfig.max_accel_m_s2, 2 m/s^2). The realized cost covers the second after the switch.
#
# Switches between two gaits of the env's schedule (configs/env.yaml: trot, bound, gallop, with
# thresholds 1.6 and 2.3 m/s and hysteresis 0.1 m/s) must be switches the env asks for: speed_from
# where the schedule keeps from_gait, speed_to where it leaves from_gait for to_gait (checked, an
# error names the entry). Here each speed sits 0.2 m/s past a threshold (0.1 past its hysteresis);
# trot <-> gallop spans both thresholds. The other entries are the paper's other switches,
# straight. Case names: FROM-TO, with -yaw+W / -yaw-W when turning (e.g. trot-bound-yaw+0.5);
# with `gait-env switches --switch-steps N` each switch is also decided at each of the next N - 1
# MPC steps, cases FROM-TO@+K (the gait being left then at another phase of its cycle).
#
# An unknown key or an out-of-range value is an error naming the key and this file.

switch_time_s: 3.0               # when the switch is decided, s: the gait is steady by then

switches:
  # the env's gaits: every ordered pair, straight and turning
  - {from_gait: trot, to_gait: bound, speed_from: 1.4, speed_to: 1.8, yaw_rates_rad_s: [0.0, 0.5, -0.5]}
  - {from_gait: bound, to_gait: trot, speed_from: 1.8, speed_to: 1.4, yaw_rates_rad_s: [0.0, 0.5, -0.5]}
  - {from_gait: bound, to_gait: gallop, speed_from: 2.1, speed_to: 2.5, yaw_rates_rad_s: [0.0, 0.5, -0.5]}
  - {from_gait: gallop, to_gait: bound, speed_from: 2.5, speed_to: 2.1, yaw_rates_rad_s: [0.0, 0.5, -0.5]}
  - {from_gait: trot, to_gait: gallop, speed_from: 1.4, speed_to: 2.5, yaw_rates_rad_s: [0.0, 0.5, -0.5]}
  - {from_gait: gallop, to_gait: trot, speed_from: 2.5, speed_to: 1.4, yaw_rates_rad_s: [0.0, 0.5, -0.5]}
  # the paper's other switches: trot to pace, pronk and walk and back, straight
  - {from_gait: trot, to_gait: pace, speed_from: 0.5, speed_to: 0.5}
  - {from_gait: pace, to_gait: trot, speed_from: 0.5, speed_to: 0.5}
  - {from_gait: trot, to_gait: pronk, speed_from: 0.5, speed_to: 0.5}
  - {from_gait: pronk, to_gait: trot, speed_from: 0.5, speed_to: 0.5}
  - {from_gait: trot, to_gait: walk, speed_from: 0.5, speed_to: 0.3}
  - {from_gait: walk, to_gait: trot, speed_from: 0.3, speed_to: 0.5}

quick:                           # --quick (the tests): a couple of cases, fewer phases
  cases: [trot-pace, trot-bound]
  phases: [0, 3, 7]              # candidate indices of the grid
