"""The learning curve of a training run: the policy on the validation episodes, every so often.

:class:`ValidationCallback` runs the current deterministic policy on the episodes
``reset(seed=S)`` of the given validation seeds (``configs/evaluation.yaml``) at the start of
training and every ``eval_freq`` decisions, in one env in the training process, with the
observations normalized by the training env's running statistics at that moment. It keeps
the model of the best mean validation return (``OUT/best/``, with its statistics) and writes
``OUT/validation.json`` after every evaluation (so a run stopped early keeps its curve):

- ``reference``: the label REF of the analytic selector a learner is measured against
  (:func:`reference_of`): ``argmin`` (eq. 16) on the GaitTransition envs, ``speed`` (the speed
  schedule) on the GaitChoice envs;
- ``REF``: its returns on the same episodes (evaluated once, at the start), and their mean;
- ``points``: per evaluation, ``decisions``, ``train_wall_s`` (the run's wall time without the
  validation evaluations: what the run would take without the curve), ``wall_s`` (with them),
  the episodes' ``returns`` and ``falls``, ``mean_return`` and ``paired_vs_REF`` (the mean
  over episodes of return minus the reference's return);
- ``first_at_REF``: the first point whose mean return reaches the reference's (None until then).

A file without ``reference`` (written before the GaitChoice envs could be trained) is argmin's:
:func:`baselines.analysis.learning_curves.reference_label` reads both.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from baselines.evaluation.episode_runner import run_episode
from baselines.rl.run_files import BEST_DIR, BEST_MODEL_FILE, VECNORMALIZE_FILE, atomic_save
from baselines.selection.choice_selectors import SpeedScheduleSelector, is_choice_env
from baselines.selection.selectors import ArgminSelector

VALIDATION_FILE = "validation.json"


def reference_of(env: Any) -> tuple[str, Any]:
    """The label and the selector a learner on ``env`` is measured against: the speed schedule on a
    GaitChoice env (the gait choice the GaitTransition envs make), eq. 16's argmin otherwise."""
    if is_choice_env(env):
        return "speed", SpeedScheduleSelector(env)
    return "argmin", ArgminSelector(env)


class _TrainingPolicy:
    """The model being trained, acting deterministically on normalized observations."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def reset(self, seed: int | None = None) -> None:
        pass

    def predict(
        self, observation: np.ndarray, state: Any = None, episode_start: Any = None, deterministic=True
    ):
        normalizer = self.model.get_vec_normalize_env()
        if normalizer is not None:
            observation = normalizer.normalize_obs(observation)
        return self.model.predict(observation, state=state, episode_start=episode_start, deterministic=True)


class ValidationCallback(BaseCallback):
    """Validation return every ``eval_freq`` decisions (see the module docstring).

    Args:
        env_id: the env the run trains on.
        env_config: its settings (:class:`gait_env.envs.env_config.EnvConfig`).
        seeds: the validation episodes' seeds.
        eval_freq: decisions (over all envs) between evaluations.
        out_dir: the run directory (``best/`` and ``validation.json`` go there).
        save_best: keep the model (and statistics) of the best mean validation return.
    """

    def __init__(
        self,
        env_id: str,
        env_config: Any,
        seeds: list[int],
        eval_freq: int,
        out_dir: Path,
        save_best: bool = True,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        self.env_id = env_id
        self.env_config = env_config
        self.seeds = list(seeds)
        self.eval_freq = eval_freq
        self.out_dir = Path(out_dir)
        self.save_best = save_best
        self.points: list[dict[str, Any]] = []
        self.reference = "argmin"  # set by the env at the start of training (reference_of)
        self.reference_returns: list[float] = []
        self.best_mean = -np.inf
        self.validation_s = 0.0
        self._env: Any = None
        self._start = 0.0
        self._last_eval = 0

    # -- SB3's hooks ---------------------------------------------------------------------------
    def _on_training_start(self) -> None:
        from gait_env.envs import register_envs

        register_envs()
        self._env = gymnasium.make(self.env_id, config=self.env_config)
        self._start = time.perf_counter()
        begin = time.perf_counter()
        self.reference, selector = reference_of(self._env)
        self.reference_returns = [run_episode(self._env, selector, s).ret for s in self.seeds]
        self.validation_s += time.perf_counter() - begin
        self._evaluate()

    def _on_step(self) -> bool:
        if self.num_timesteps - self._last_eval >= self.eval_freq:
            self._evaluate()
        return True

    def _on_training_end(self) -> None:
        if self.points[-1]["decisions"] != self.num_timesteps:
            self._evaluate()
        if self._env is not None:
            self._env.close()
            self._env = None

    # -- the evaluation ------------------------------------------------------------------------
    def _evaluate(self) -> None:
        begin = time.perf_counter()
        self._last_eval = self.num_timesteps
        policy = _TrainingPolicy(self.model)
        results = [run_episode(self._env, policy, s) for s in self.seeds]
        returns = [r.ret for r in results]
        self.validation_s += time.perf_counter() - begin
        wall_s = time.perf_counter() - self._start
        mean = float(np.mean(returns))
        point = {
            "decisions": int(self.num_timesteps),
            "train_wall_s": wall_s - self.validation_s,
            "wall_s": wall_s,
            "mean_return": mean,
            self._paired: float(np.mean(np.subtract(returns, self.reference_returns))),
            "falls": int(sum(r.fell for r in results)),
            "returns": returns,
        }
        self.points.append(point)
        self.logger.record("validation/mean_return", mean)
        self.logger.record(f"validation/{self._paired}", point[self._paired])
        if self.save_best and mean > self.best_mean:
            self.best_mean = mean
            self._save_best()
        self._write()
        if self.verbose:
            print(
                f"validation at {point['decisions']} decisions: {mean:.2f} "
                f"({point[self._paired]:+.2f} against {self.reference}, {point['falls']} falls)"
            )

    def _save_best(self) -> None:
        best = self.out_dir / BEST_DIR
        best.mkdir(parents=True, exist_ok=True)
        atomic_save(self.model.save, best / BEST_MODEL_FILE)
        normalizer = self.model.get_vec_normalize_env()
        if normalizer is not None:
            atomic_save(normalizer.save, best / VECNORMALIZE_FILE)

    @property
    def _paired(self) -> str:
        return f"paired_vs_{self.reference}"

    def summary(self) -> dict[str, Any]:
        """The curve (``validation.json``'s content)."""
        ref = self.reference
        ref_mean = float(np.mean(self.reference_returns)) if self.reference_returns else None
        first = next((p for p in self.points if ref_mean is not None and p["mean_return"] >= ref_mean), None)
        best = max(self.points, key=lambda p: p["mean_return"]) if self.points else None
        return {
            "env_id": self.env_id,
            "seeds": self.seeds,
            "reference": ref,
            ref: {"returns": self.reference_returns, "mean_return": ref_mean},
            "points": self.points,
            "best": None
            if best is None
            else {k: best[k] for k in ("decisions", "mean_return", self._paired)},
            f"first_at_{ref}": None
            if first is None
            else {k: first[k] for k in ("decisions", "train_wall_s", "wall_s", "mean_return")},
            "validation_s": self.validation_s,
        }

    def _write(self) -> None:
        path = self.out_dir / VALIDATION_FILE
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(json.dumps(self.summary(), indent=1))
        os.replace(tmp, path)
