# Episode seeds of the GaitTransition envs, split once (gait_env.envs.seed_splits.SeedSplits).
#
#   gait-env evaluate --split test --policies argmin,ppo:models/ppo_seed0 --out eval
#   gait-env train --algo ppo --seed 0 --out runs/ppo     # trains on the train split, validates on validation
#
# An episode is reset(seed=S): S draws the command profile and the start. The ranges must not
# overlap; an unknown key or a bad range is an error naming the key and this file.

train:          # training envs: env i of run seed s starts its stream at start + 100 s + i (lower half);
                # gait-env collect --split train: episodes from start + count / 2 on (upper half)
  start: 100000000
  count: 10000000
validation:     # model and hyperparameter choice, learning curves, the eval callback
  start: 20000000
  count: 100
test:           # the final table only: nothing (controller or learner) is tuned on these
  start: 30000000
  count: 500
controller_tuning:   # the controller was tuned on these episodes: never used for testing
  start: 10000
  count: 600
