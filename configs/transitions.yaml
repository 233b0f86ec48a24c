# Gait transitions (gait_env.core.planning.candidates): how candidate entry phases are generated and scored,
# and which gait the commanded speed asks for.
#
#   gait-env transition --from trot --to gallop --speed-from 1 --speed-to 1.5 --at 10 --out runs/t
#   gait-env transition ... --transitions my_transitions.yaml
#
# Every key is optional: a key left out keeps its default from the code. The values below ARE the
# defaults (tests/test_transition.py checks that). An unknown key or an out-of-range value is an
# error naming the key and this file.

transition:
  candidates: grid     # grid: grid_size equally spaced entry phases of the target gait;
                       # offsets: only its distinct phase offsets (the paper's code's candidates)
  grid_size: 10        # candidates per target period (10 = one per 0.026 s MPC step of a 0.26 s period)
  horizon: full        # evaluation horizon: full = one target period, half = half of it (MPC steps, rounded up)
  method: qp           # qp: optimal MPC QP cost; rollout: closed-loop MPC rollout on the lumped model

schedule:
  # The commanded forward speed picks the desired gait (the paper's section III): gaits[i] up to
  # upper_speeds_m_s[i], the last gait above the last threshold. The seed code used trot to
  # 2 m/s, gallop to 3 m/s and bound above; in MuJoCo this robot's bound holds 1-2.5 m/s and
  # its gallop 1.5-3 m/s, gallop to bound falls from 2.5 m/s up, and trot/bound at 1.4-1.8
  # m/s and bound/gallop at 2.1-2.5 m/s hold both ways. Hence trot, bound, gallop.
  gaits: [trot, bound, gallop]
  upper_speeds_m_s: [1.6, 2.3]
  hysteresis_m_s: 0.1  # leave the current gait only once the speed is this far past its range, m/s
