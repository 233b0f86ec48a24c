# The cot selector's schedule (baselines.selection.choice_selectors, `evaluate --policies cot`):
# per energy measure, the least-CoT gaits in the order gait-env cot's crossovers pass them and
# the crossover speeds, m/s (gaits[i] below switch_speeds_m_s[i], gaits[i + 1] above it; the
# selector adds 0.1 m/s of hysteresis). GENERATED, do not edit: from gait-env cot's JSON by
#
#   python -m baselines.selection.cot_schedule docs/cot/cot.json --out configs/cot_schedule.yaml
#
# tests/test_cot_schedule.py checks these values equal what docs/cot/cot.json gives.
source: docs/cot/cot.json
sweep_commit: bebbab956baaec6d1073abea4408867ae13787d3
mechanical:
  gaits:
  - trot
  - pronk
  - gallop
  switch_speeds_m_s:
  - 1.0585463301842464
  - 1.3912400908374887
electrical:
  gaits:
  - trot
  - gallop
  switch_speeds_m_s:
  - 1.5313297655569542
