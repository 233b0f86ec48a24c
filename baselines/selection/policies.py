"""The policies ``evaluate`` runs: parsed from their names, and built to act in an env.

A policy is named ``argmin``, ``oracle``, ``random``, ``fixed`` (the analytic selectors of
:mod:`baselines.selection.selectors`; in a GaitChoice env ``speed``, ``cot``, ``argmin``, ``oracle`` and
``random``, those of :mod:`baselines.selection.choice_selectors`), ``ppo:PATH`` or ``dqn:PATH``: a
model saved by stable-baselines3's ``PPO.save`` (``DQN.save``), a ``.zip`` file or a directory
holding ``best_model.zip`` or ``model.zip``; a ``vecnormalize.pkl`` next to it normalizes the
observations; or
``costmodel:PATH``, the learned cost model of :mod:`baselines.selection.cost_model` (a directory holding
``costmodel.pkl``).
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.selection.choice_selectors import ChoiceSelectorName, choice_selector, is_choice_env
from baselines.selection.selectors import SelectorName, selector
from gait_env.errors import UsageError

PPO_PREFIX = "ppo:"
DQN_PREFIX = "dqn:"
# The SB3 algorithms a policy name may start with: prefix -> the algorithm's class name.
SB3_PREFIXES: dict[str, str] = {PPO_PREFIX: "PPO", DQN_PREFIX: "DQN"}
COSTMODEL_PREFIX = "costmodel:"
COSTMODEL_ALGO = "costmodel"
PPO_MODEL_FILES: tuple[str, ...] = ("best_model.zip", "model.zip")
VECNORMALIZE_FILE = "vecnormalize.pkl"


@dataclass(frozen=True)
class PolicySpec:
    """A policy to evaluate: a selector name (of the GaitTransition envs, ``selector``, and of the
    GaitChoice envs, ``choice``: a name may be both), or an SB3 model file (``path``) of ``algo``."""

    label: str
    selector: SelectorName | None = None
    path: Path | None = None
    algo: str = "PPO"
    choice: ChoiceSelectorName | None = None


def ppo_label(path: str, prefix: str = PPO_PREFIX) -> str:
    """A short name for an SB3 policy: its run directory (and ``/best`` for the best model)."""
    run = Path(path)
    if run.suffix == ".zip":
        run = run.parent if run.stem in ("model", "best_model") else run.with_suffix("")
    return f"{prefix}{run.parent.name}/best" if run.name == "best" else f"{prefix}{run.name}"


def parse_policies(text: str) -> list[PolicySpec]:
    """``"argmin,oracle,ppo:runs/x"`` -> specs; an unknown name or a missing model is a UsageError."""
    specs: list[PolicySpec] = []
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        if item.startswith(COSTMODEL_PREFIX):
            path = Path(item[len(COSTMODEL_PREFIX) :])
            if not (path / "costmodel.pkl").is_file() and not path.is_file():
                raise UsageError(f"cost model not found: {path} (a directory holding costmodel.pkl)")
            label = f"{COSTMODEL_PREFIX}{(path if path.is_dir() else path.parent).name}"
            specs.append(PolicySpec(label, path=path, algo=COSTMODEL_ALGO))
            continue
        prefix = next((p for p in SB3_PREFIXES if item.startswith(p)), None)
        if prefix is not None:
            path = item[len(prefix) :]
            specs.append(
                PolicySpec(ppo_label(path, prefix), path=resolve_model_path(path), algo=SB3_PREFIXES[prefix])
            )
            continue
        transition = next((s for s in SelectorName if s.value == item), None)
        choice = next((s for s in ChoiceSelectorName if s.value == item), None)
        if transition is None and choice is None:
            names = dict.fromkeys([s.value for s in SelectorName] + [s.value for s in ChoiceSelectorName])
            known = ", ".join([*names, *(f"{p}PATH" for p in (*SB3_PREFIXES, COSTMODEL_PREFIX))])
            raise UsageError(f"unknown policy {item!r}; known policies: {known}")
        specs.append(PolicySpec(item, selector=transition, choice=choice))
    if not specs:
        raise UsageError("no policy given")
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise UsageError(f"a policy is given twice: {', '.join(labels)}")
    return specs


def resolve_model_path(text: str) -> Path:
    """The model file of ``ppo:PATH``: PATH, PATH.zip, or PATH/best_model.zip or PATH/model.zip."""
    if not text:
        raise UsageError("ppo: (dqn:) needs a path, e.g. ppo:runs/ppo/best_model.zip")
    path = Path(text)
    candidates = (
        [path, path.with_name(path.name + ".zip")]
        if not path.is_dir()
        else [path / f for f in PPO_MODEL_FILES]
    )
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise UsageError(f"model not found: {text} (looked for {', '.join(map(str, candidates))})")


class SB3Policy:
    """A saved SB3 model (``algo``: PPO or DQN) with the observation normalization it was
    trained with (if saved next to it)."""

    def __init__(self, path: Path, env: Any, algo: str = "PPO") -> None:
        try:
            import stable_baselines3
        except ImportError:
            raise UsageError(
                "ppo: and dqn: policies need stable-baselines3 (pip install gait_env[rl])"
            ) from None
        try:
            self.model = getattr(stable_baselines3, algo).load(str(path), device="cpu")
        except Exception as exc:
            raise UsageError(f"cannot load the {algo} model {path}: {exc}") from None
        expected, got = self.model.observation_space.shape, env.observation_space.shape
        if expected != got:
            raise UsageError(
                f"the {algo} model {path} expects observations of shape {expected}, the env gives {got}: "
                "evaluate it on the env it was trained on (--env)"
            )
        if self.model.action_space != env.action_space:
            raise UsageError(
                f"the {algo} model {path} acts in {self.model.action_space}, the env in {env.action_space}"
            )
        self.normalizer = None
        stats = path.parent / VECNORMALIZE_FILE
        if stats.is_file():
            with stats.open("rb") as stream:
                self.normalizer = pickle.load(stream)
            self.normalizer.training = False

    def reset(self, seed: int | None = None) -> None:
        pass

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ):
        if self.normalizer is not None:
            observation = self.normalizer.normalize_obs(observation)
        return self.model.predict(
            observation, state=state, episode_start=episode_start, deterministic=deterministic
        )

    def choose_offline(self, observation: np.ndarray, predicted_costs: np.ndarray) -> int:
        """The action for a recorded decision: its observation (obs_dim,) as the env gave it
        (``predicted_costs`` (K,), the raw predicted costs, are not used: the model sees them
        through the observation, or not at all in the Blind variant)."""
        action, _ = self.predict(np.asarray(observation, dtype=np.float32), deterministic=True)
        return int(np.asarray(action).reshape(-1)[0])


def make_policy(spec: PolicySpec, env: Any, oracle_workers: int = 1) -> Any:
    """The policy of ``spec``, acting in ``env`` (the oracle with ``oracle_workers`` processes); a
    selector or cost model of the other family of envs is a UsageError naming it."""
    env_name = type(env.unwrapped).__name__
    if is_choice_env(env):
        if (spec.path is None and spec.choice is None) or spec.algo == COSTMODEL_ALGO:
            known = ", ".join(s.value for s in ChoiceSelectorName)
            raise UsageError(
                f"policy {spec.label!r} does not fit {env_name} (a GaitChoice env): its selectors are "
                f"{known}, and ppo:PATH / dqn:PATH models trained on it"
            )
        if spec.path is None:
            if spec.choice is ChoiceSelectorName.ORACLE:
                return choice_selector(spec.choice, env, workers=oracle_workers)
            return choice_selector(spec.choice, env)
    elif spec.path is None and spec.selector is None:
        known = ", ".join(s.value for s in SelectorName)
        raise UsageError(
            f"policy {spec.label!r} is a GaitChoice selector and does not fit {env_name}: "
            f"its selectors are {known}"
        )
    if spec.path is not None and spec.algo == COSTMODEL_ALGO:
        from baselines.selection.cost_model import CostModel, CostModelSelector

        return CostModelSelector(CostModel.load(spec.path), env)
    if spec.path is not None:
        return SB3Policy(spec.path, env, spec.algo)
    if spec.selector is SelectorName.ORACLE:
        return selector(spec.selector, env, workers=oracle_workers)
    return selector(spec.selector, env)
