"""Old import paths that still work for one release, with a DeprecationWarning.

The modules moved into folders by layer (``sim/``, ``control/``, ``studies/``, ``plots/``; in
``core/``: ``mpc/``, ``gait/``, ``planning/``, ``kernels/``; in ``baselines/``: ``selection/``,
``evaluation/``, ``rl/``, ``analysis/``), and a few public names were renamed.
Rather than a shim file at every old path, :data:`MOVED_MODULES` lists them once and
:func:`install` (run by ``import gait_env`` and ``import baselines``) puts a finder on
``sys.meta_path`` that imports the new module under the old name, warning once:
``from gait_env.closed_loop import ClosedLoop`` gives the same class as
``from gait_env.control.closed_loop import ClosedLoop``. A name renamed
inside its module is forwarded by that module's ``__getattr__`` from :func:`renamed`.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from collections.abc import Callable
from types import ModuleType
from typing import Any

# Old module path -> the module that holds its code now.
MOVED_MODULES: dict[str, str] = {
    "gait_env.robot": "gait_env.sim.robot",
    "gait_env.headless_gl": "gait_env.sim.headless_gl",
    "gait_env.video_frames": "gait_env.sim.video_frames",
    "gait_env.controller": "gait_env.control.controller",
    "gait_env.leg_tick": "gait_env.control.leg_tick",
    "gait_env.leg_tick_reference": "gait_env.control.leg_tick_twin",
    "gait_env.whole_body": "gait_env.control.whole_body",
    "gait_env.candidate_eval": "gait_env.control.candidate_eval",
    "gait_env.closed_loop": "gait_env.control.closed_loop",
    "gait_env.gait_run": "gait_env.studies.gait_run",
    "gait_env.transition_run": "gait_env.studies.switch_run",
    "gait_env.survey": "gait_env.studies.survey",
    "gait_env.envelope": "gait_env.studies.envelope",
    "gait_env.switch_table": "gait_env.studies.switch_table",
    "gait_env.switch_cases": "gait_env.studies.switch_cases",
    "gait_env.figures": "gait_env.studies.figures",
    "gait_env.figure_scenarios": "gait_env.studies.figure_scenarios",
    "gait_env.figures_report": "gait_env.studies.figures_report",
    "gait_env.episode_trace": "gait_env.studies.episode_trace",
    "gait_env.cost_of_transport": "gait_env.studies.cost_of_transport",
    "gait_env.process_pool": "gait_env.studies.process_pool",
    "gait_env.plotting": "gait_env.plots.plotting",
    "gait_env.envelope_plot": "gait_env.plots.envelope_plot",
    "gait_env.switch_plot": "gait_env.plots.switch_plot",
    "gait_env.trace_plot": "gait_env.plots.trace_plot",
    "gait_env.cot_plot": "gait_env.plots.cot_plot",
    "gait_env.core.mpc": "gait_env.core.mpc.convex_mpc",
    "gait_env.core.mpc_config": "gait_env.core.mpc.mpc_config",
    "gait_env.core.condensed_qp": "gait_env.core.mpc.condensed_qp",
    "gait_env.core.lumped_model": "gait_env.core.mpc.lumped_model",
    "gait_env.core.mpc_dense": "gait_env.core.mpc.mpc_dense",
    "gait_env.core.mpc_dense_batch": "gait_env.core.mpc.mpc_dense_batch",
    "gait_env.core.daqp_dense": "gait_env.core.mpc.daqp_dense",
    "gait_env.core.piqp_dense": "gait_env.core.mpc.piqp_dense",
    "gait_env.core.torque_caps": "gait_env.core.mpc.torque_caps",
    "gait_env.core.gaits": "gait_env.core.gait.gaits",
    "gait_env.core.scheduler": "gait_env.core.gait.scheduler",
    "gait_env.core.switch_batch": "gait_env.core.gait.switch_batch",
    "gait_env.core.footstep": "gait_env.core.planning.footstep",
    "gait_env.core.reference": "gait_env.core.planning.reference",
    "gait_env.core.candidates": "gait_env.core.planning.candidates",
    "gait_env.core.kernel_basics": "gait_env.core.kernels.kernel_basics",
    "gait_env.core.kernel_cache": "gait_env.core.kernels.kernel_cache",
    "gait_env.core.leg_kernels": "gait_env.core.kernels.leg_kernels",
    "gait_env.core.mpc_kernels": "gait_env.core.kernels.mpc_kernels",
    "gait_env.core.plan_kernels": "gait_env.core.kernels.plan_kernels",
    "gait_env.core.whole_body_kernels": "gait_env.core.kernels.whole_body_kernels",
    "gait_env.core.swing": "gait_env.core.kernels.swing",
    # baselines/ by layer: selection, evaluation, rl (training), analysis.
    "baselines.selectors": "baselines.selection.selectors",
    "baselines.oracle_pool": "baselines.selection.oracle_pool",
    "baselines.policies": "baselines.selection.policies",
    "baselines.cost_model": "baselines.selection.cost_model",
    "baselines.decision_data": "baselines.selection.decision_data",
    "baselines.evaluate": "baselines.evaluation.evaluate",
    "baselines.episode_runner": "baselines.evaluation.episode_runner",
    "baselines.episode_pool": "baselines.evaluation.episode_pool",
    "baselines.episode_worker": "baselines.evaluation.episode_worker",
    "baselines.evaluation_report": "baselines.evaluation.evaluation_report",
    "baselines.ray_actor": "baselines.evaluation.ray_actor",
    "baselines.ray_backend": "baselines.evaluation.ray_backend",
    "baselines.collect": "baselines.evaluation.collect",
    "baselines.training": "baselines.rl.training",
    "baselines.hyperparams": "baselines.rl.hyperparams",
    "baselines.validation": "baselines.rl.validation",
    "baselines.sweep": "baselines.rl.sweep",
    "baselines.ray_training": "baselines.rl.ray_training",
    "baselines.async_rollouts": "baselines.rl.async_rollouts",
    "baselines.throughput": "baselines.rl.throughput",
    "baselines.rollout_bench": "baselines.rl.rollout_bench",
    "baselines.run_files": "baselines.rl.run_files",
    "baselines.comparison": "baselines.analysis.comparison",
    "baselines.comparison_plot": "baselines.analysis.comparison_plot",
    "baselines.learning_curves": "baselines.analysis.learning_curves",
    "baselines.model_card": "baselines.analysis.model_card",
}

# Module -> {old public name: its new name in that module} (issue 24's names: one word,
# switch, for a gait change; a numpy twin named NAME_twin; a gait's run run_gait).
RENAMED: dict[str, dict[str, str]] = {
    "gait_env.studies.switch_run": {
        "TransitionSpec": "SwitchSpec",
        "TransitionRunResult": "SwitchRunResult",
        "run_transition": "run_switch",
    },
    "gait_env.core.planning.candidates": {
        "TransitionConfig": "SwitchConfig",
        "TransitionSettings": "SwitchSettings",
        "load_transition_settings": "load_switch_settings",
    },
    "gait_env.studies.survey": {
        "TransitionCase": "SurveySwitchCase",
        "TRANSITION_CASES": "SWITCH_CASES",
    },
    "gait_env.studies.figure_scenarios": {
        "transition_record": "switch_record",
    },
    "gait_env.plots.plotting": {
        "plot_transition_contacts": "plot_switch_contacts",
        "plot_transition_forces": "plot_switch_forces",
    },
    "gait_env.studies.gait_run": {
        "run_closed_loop": "run_gait",
    },
    "gait_env.control.leg_tick_twin": {
        "reference_leg_torques": "leg_torques_twin",
        "reference_apply": "apply_twin",
    },
    "gait_env.control.candidate_eval": {
        "evaluate_candidates_reference": "evaluate_candidates_twin",
    },
    # The pure numpy twins moved to gait_env.core.twins (a dotted new name: another module's).
    "gait_env.core.mpc.mpc_dense": {
        "step_terms_numpy": "gait_env.core.twins.step_terms_twin",
        "plan_problem_numpy": "gait_env.core.twins.plan_problem_twin",
        "condense_numpy": "gait_env.core.twins.condense_twin",
    },
}


def _caller_stacklevel() -> int:
    """The ``stacklevel`` of the first frame outside this module and the import machinery, so
    that the warning names the line that imported the old path (``warnings`` itself skips the
    import machinery's frames, so only this module's are counted)."""
    level, frame = 2, sys._getframe(2)
    while frame is not None and (
        frame.f_code.co_filename == __file__ or frame.f_code.co_filename.startswith("<frozen importlib")
    ):
        level += frame.f_code.co_filename == __file__
        frame = frame.f_back
    return level


def _warn(old: str, new: str) -> None:
    warnings.warn(
        f"{old} moved to {new}; the old path goes in the next release",
        DeprecationWarning,
        stacklevel=_caller_stacklevel(),
    )


class _MovedLoader(importlib.abc.Loader):
    """Loads an old path as the new module itself (the import system returns what the loader
    left in ``sys.modules``), so the old and new paths give the same objects."""

    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return None  # a placeholder, replaced in exec_module

    def exec_module(self, module: ModuleType) -> None:
        old = module.__spec__.name
        _warn(old, self.new)
        sys.modules[old] = importlib.import_module(self.new)


class MovedFinder(importlib.abc.MetaPathFinder):
    """Finds the old paths of :data:`MOVED_MODULES` (and nothing else)."""

    def find_spec(
        self, fullname: str, path: Any = None, target: Any = None
    ) -> importlib.machinery.ModuleSpec | None:
        new = MOVED_MODULES.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _MovedLoader(new))


def install() -> None:
    """Put :class:`MovedFinder` on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, MovedFinder) for f in sys.meta_path):
        sys.meta_path.append(MovedFinder())


def renamed(module: str, forward_to: str | None = None) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``module``: an old name of :data:`RENAMED` gives the new
    one (in ``module``, or in another if the new name is dotted), with a warning; with
    ``forward_to`` (a package that took an old module's path), any other name of that module is
    looked up there, with a warning."""

    def __getattr__(name: str) -> Any:
        new_name = RENAMED.get(module, {}).get(name)
        if new_name is not None:
            # A dotted new name is another module's: the name moved as well as renamed.
            where, _, attr = new_name.rpartition(".") if "." in new_name else (module, "", new_name)
            _warn(f"{module}.{name}", f"{where}.{attr}")
            value = getattr(importlib.import_module(where), attr)
            setattr(sys.modules[module], name, value)  # warned once
            return value
        if forward_to is not None and not name.startswith("__"):
            target = importlib.import_module(forward_to)
            if hasattr(target, name) and not isinstance(getattr(target, name), ModuleType):
                _warn(f"{module}.{name}", f"{forward_to}.{name}")
                value = getattr(target, name)
                setattr(sys.modules[module], name, value)  # warned once
                return value
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    return __getattr__
