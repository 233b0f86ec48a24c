# PPO hyperparameters, one section per env id (rl-baselines3-zoo style).
#
#   gait-env train --algo ppo --env GaitTransition-v1 --config configs/ppo.yaml --out runs/ppo_v1
#   gait-env train --algo ppo --env GaitChoice-v1 --seeds 0,1,2 --out runs/ppo_choice_v1
#
# Keys are the fields of baselines.rl.hyperparams.PPOHyperparams; a key left out keeps its default.
# An unknown key (or env id) or an out-of-range value is an error naming the key and this file.
# One step is one gait-transition decision (a handful per 12 s episode), and decisions are
# nearly independent of each other: a short discount, small networks, small rollouts. The
# rollout (n_steps x n_envs) is sized for the default 2 envs of a 2-core machine.

GaitTransition-v1:
  n_timesteps: 100000       # decisions over all envs; --timesteps overrides
  collector: async         # each worker steps its own env a whole rollout: 1.86x one env process here,
                           # lockstep SubprocVecEnv 1.40x (python -m baselines.rl.rollout_bench)
  n_envs: null             # null: 1 per core with async (2 here), 2 per core with lockstep; --n-envs overrides
  n_steps: 512             # steps per env per rollout: 1024 decisions per update with 2 envs (~150 episodes)
  batch_size: 128          # 8 minibatches per epoch of a 1024-decision rollout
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

GaitTransitionBlind-v1:
  n_timesteps: 100000     
  collector: async
  n_envs: null
  n_steps: 512
  batch_size: 128          # 8 minibatches per epoch of a 1024-decision rollout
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
  normalize:               # VecNormalize of the training env 
    obs: true
    reward: true
    clip_obs: 10.0
    clip_reward: 10.0

# GaitChoice: one step is the gait for the next 0.26 s (47 decisions in a 12 s episode), and a
# gait's worth shows over several of them (a switch's transient, then the gait's steady cost and
# its risk of a fall), so the discount is longer than GaitTransition's. Not searched: set from
# that horizon; the rest as GaitTransition's.
GaitChoice-v1:
  n_timesteps: 100000
  collector: async
  n_envs: null
  n_steps: 512             # 1024 decisions per update with 2 envs (~22 episodes)
  batch_size: 128
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.95              # per decision of 0.26 s: a horizon of ~20 decisions, ~5 s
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
