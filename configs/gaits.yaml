# The gait library. A gait is data: its period, and for each leg (order FR, FL, HR, HL)
# the phase offset at which its stance starts and its duty factor (stance fraction).
# Offsets and duties are MIT Cheetah-Software's tables (10 segments a period, divided by 10),
# so their period is 10 MPC steps of 0.026 s = 0.26 s. A duty may be one number for all legs.
stand:
  period_s: 0.26
  offsets: [0.0, 0.0, 0.0, 0.0]
  duty: 1.0
walk:
  period_s: 0.26
  offsets: [0.0, 0.3, 0.5, 0.8]
  duty: 0.5
trot:
  period_s: 0.26
  offsets: [0.0, 0.5, 0.5, 0.0]
  duty: 0.5
trot_running:
  period_s: 0.26
  offsets: [0.0, 0.5, 0.5, 0.0]
  duty: 0.4
pace:
  period_s: 0.26
  offsets: [0.5, 0.0, 0.5, 0.0]
  duty: 0.5
bound:
  period_s: 0.26
  offsets: [0.5, 0.5, 0.0, 0.0]
  duty: 0.4
pronk:
  period_s: 0.26
  offsets: [0.0, 0.0, 0.0, 0.0]
  duty: 0.4
gallop:
  period_s: 0.26
  offsets: [0.0, 0.2, 0.7, 0.9]
  duty: 0.4
