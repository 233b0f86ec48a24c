# PPO hyperparameters of the GaitTransition envs, one section per env id (rl-baselines3-zoo style).
#
#   gait-env train --algo ppo --env GaitTransition-v0 --config configs/ppo.yaml --out runs/ppo_v0
#
# Keys are the fields of baselines.train_ppo.PPOHyperparams; a key left out keeps its default.
# An unknown key (or env id) or an out-of-range value is an error naming the key and this file.
# One step is one gait-transition decision (a handful per 12 s episode), and decisions are
# nearly independent of each other: a short discount, small networks, small rollouts.

GaitTransition-v0:
  n_timesteps: 8192        # decisions over all envs; --timesteps overrides
  n_envs: null             # null: one per core; --n-envs overrides (more than one: SubprocVecEnv)
  n_steps: 256             # steps per env per rollout
  batch_size: 64
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.9               # per decision: the next decision is ~1-3 s of simulated time away
  gae_lambda: 0.95
  ent_coef: 0.01
  vf_coef: 0.5
  clip_range: 0.2
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [64, 64]
    activation: tanh
  normalize:               # VecNormalize of the training env (saved as vecnormalize.pkl)
    obs: true
    reward: true
    clip_obs: 10.0
    clip_reward: 10.0

GaitTransitionBlind-v0:
  n_timesteps: 8192
  n_envs: null
  n_steps: 256
  batch_size: 64
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.9
  gae_lambda: 0.95
  ent_coef: 0.01
  vf_coef: 0.5
  clip_range: 0.2
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [64, 64]
    activation: tanh
  normalize:
    obs: true
    reward: true
    clip_obs: 10.0
    clip_reward: 10.0
