"""PPO and DQN on the GaitTransition envs with Stable-Baselines3: the run (:mod:`.training`), its
hyperparameters (:mod:`.hyperparams`), the asynchronous collector (:mod:`.async_rollouts`), the
validation callback (:mod:`.validation`), the run's files (:mod:`.run_files`), decisions per
second (:mod:`.throughput`), one run per seed (:mod:`.sweep`, on Ray :mod:`.ray_training`) and the
rollout benchmark (``python -m baselines.rl.rollout_bench``)."""
