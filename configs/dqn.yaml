# DQN hyperparameters of the GaitTransition envs, one section per env id (rl-baselines3-zoo style).
#
#   gait-env train --algo dqn --env GaitTransition-v1 --config configs/dqn.yaml --out runs/dqn_v1
#
# Keys are the fields of baselines.rl.hyperparams.DQNHyperparams; a key left out keeps its default.
# An unknown key (or env id) or an out-of-range value is an error naming the key and this file.
# A decision is nearly a contextual bandit (gamma 0.9 per decision), the action space is the 10
# candidate phases: a replay buffer holding the whole budget, a short warm-up, epsilon falling
# over the first fifth of the run. Search on validation (docs/learning/dqn_search.md, 20000 decisions
# a setting): these defaults against gamma 0 (-125.3 against -137.4, argmin -126.7); defaults kept.

GaitTransition-v1:
  n_timesteps: 100000        # decisions over all envs; --timesteps overrides
  n_envs: null               # null: 2 per core (4 here); --n-envs overrides
  learning_rate: 5.0e-4
  buffer_size: 100000        # the whole budget
  learning_starts: 2000      # transitions before the first update
  batch_size: 64
  gamma: 0.9
  train_freq: 1              # an update every vec-env step (4 decisions with 4 envs) ...
  gradient_steps: 2          # ... of 2 gradient steps: one per 2 decisions
  target_update_interval: 1000   # decisions between target-network copies
  exploration_fraction: 0.2
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.02
  max_grad_norm: 10.0
  policy_kwargs:
    net_arch: [64, 64]
    activation: relu
  normalize:
    obs: true
    reward: true
    clip_obs: 10.0
    clip_reward: 10.0
