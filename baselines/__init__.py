"""Switch selectors for the GaitTransition envs, their evaluation, RL training and the analysis
of the results, in four folders by layer (each imports only from the ones before it):

- ``selection/``: the analytic selectors (eq. 16's argmin, the oracle and its pool, random,
  fixed), the policies ``evaluate`` runs by name, the learned cost model and its decision data;
- ``evaluation/``: ``evaluate`` (episodes here, in a process pool or on Ray), its report, and
  ``collect`` (the oracle's decisions for the cost model);
- ``rl/``: PPO and DQN training with Stable-Baselines3 (hyperparameters, the asynchronous
  collector, validation, seeds' sweeps, Ray tasks, the rollout benchmark);
- ``analysis/``: the comparison against argmin, its figure, learning curves, shipped models' cards.

The modules' old paths (``baselines.selectors`` ...) import for one release with a
DeprecationWarning, through :mod:`gait_env._moved`; :mod:`baselines.train_ppo`, already a
deprecated re-export of the training names, stays here until it goes with them.
"""

from gait_env._moved import install

install()
