"""The package works outside the checkout: a wheel with every subpackage, the MJCF and the configs.

The fast tests build the wheel (no dependencies, a few seconds) and read its file list; the slow
one installs it into a fresh venv exactly as the README says (torch pinned first, then the
extras) and runs every command of the README's command table from a temporary directory.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from baselines.rl.training import DEFAULT_HYPERPARAMS_FILE
from gait_env.config_loader import PACKAGE_CONFIG_DIR, packaged_config
from gait_env.core.gait.gaits import GAIT_LIBRARY_FILE
from gait_env.core.planning.candidates import TRANSITIONS_FILE
from gait_env.envs.env_config import DEFAULT_ENV_CONFIG_FILE
from gait_env.sim.robot import ASSET_DIR

REPO = Path(__file__).resolve().parent.parent
IN_CHECKOUT = (REPO / "pyproject.toml").is_file() and (REPO / "configs").is_dir()
needs_checkout = pytest.mark.skipif(not IN_CHECKOUT, reason="needs the source checkout")
# Not part of a build: a copy of the tree without them is what a fresh clone holds.
NOT_SOURCE = (".git", "runs", "build", "dist", "docs", "*.egg-info", "__pycache__", ".*_cache", "out")
TORCH_PIN = "torch==2.13.0"  # the README's install line: torch first, pinned
EXTRAS = "rl,solvers,video,dev"


def test_every_default_config_is_found_by_the_one_function() -> None:
    assert GAIT_LIBRARY_FILE == packaged_config("gaits.yaml")
    assert DEFAULT_ENV_CONFIG_FILE == packaged_config("env.yaml")
    assert TRANSITIONS_FILE == packaged_config("transitions.yaml")
    assert DEFAULT_HYPERPARAMS_FILE == packaged_config("ppo.yaml")
    for path in (GAIT_LIBRARY_FILE, DEFAULT_ENV_CONFIG_FILE, TRANSITIONS_FILE, DEFAULT_HYPERPARAMS_FILE):
        assert path.is_file(), path
        assert path.parent == PACKAGE_CONFIG_DIR


def test_no_module_finds_the_configs_its_own_way() -> None:
    """Paths to the configs are built in gait_env.config_loader only (others call packaged_config)."""
    by_hand = re.compile(r"""(/\s*["']configs["'])|(["']configs["']\s*/)|(parent\s*/\s*["']configs)""")
    offenders = []
    for root in (REPO / "gait_env", REPO / "baselines"):
        for path in root.rglob("*.py"):
            if path.name != "config_loader.py" or path.parent.name != "gait_env":
                if by_hand.search(path.read_text()):
                    offenders.append(str(path.relative_to(REPO)))
    assert not offenders, f"build config paths with gait_env.config_loader.packaged_config: {offenders}"


@needs_checkout
def test_the_packaged_configs_are_the_repositorys_configs() -> None:
    """One source: configs/ in the repository; gait_env/configs/ links to it (byte-equal if copied)."""
    repo_files = sorted(p.name for p in (REPO / "configs").glob("*.yaml"))
    packaged = sorted(p.name for p in PACKAGE_CONFIG_DIR.glob("*.yaml"))
    assert repo_files == packaged
    for name in repo_files:
        assert (REPO / "configs" / name).read_bytes() == packaged_config(name).read_bytes(), name


def copy_source(destination: Path) -> Path:
    """The working tree as a fresh clone would hold it (links kept as links)."""
    shutil.copytree(REPO, destination, symlinks=True, ignore=shutil.ignore_patterns(*NOT_SOURCE))
    return destination


def build_wheel(tmp_path: Path) -> Path:
    source = copy_source(tmp_path / "src")
    dist = tmp_path / "dist"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(dist),
            ".",
        ],
        cwd=source,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    (wheel,) = dist.glob("gait_env-*.whl")
    return wheel


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if not IN_CHECKOUT:
        pytest.skip("needs the source checkout")
    return build_wheel(tmp_path_factory.mktemp("wheel"))


def test_the_wheel_carries_every_subpackage_the_mjcf_and_the_configs(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for package in ("gait_env", "baselines"):
        for init in (REPO / package).rglob("__init__.py"):
            assert str(init.relative_to(REPO)) in names, f"the wheel lacks the package {init.parent.name}"
        for module in (REPO / package).rglob("*.py"):
            if "__pycache__" not in module.parts:
                assert str(module.relative_to(REPO)) in names, module
    for xml in ASSET_DIR.glob("*.xml"):
        assert f"gait_env/assets/{xml.name}" in names
    for yaml_file in (REPO / "configs").glob("*.yaml"):
        assert f"gait_env/configs/{yaml_file.name}" in names
    assert not any(n.startswith(("tests/", "configs/", "docs/")) for n in names)


# ---- a fresh venv, as the README installs it ------------------------------------------------

# The smallest run of every command of the README's command table, in the order they can run
# (evaluate loads the model train wrote, ship the two). A new command in the table needs a row here.
SMALLEST: dict[str, list[str]] = {
    "run": ["run", "--gait", "trot", "--speed", "1.0", "--duration", "0.5", "--out", "run"],
    "transition": [
        "transition", "--from", "trot", "--to", "gallop", "--speed-from", "1.8", "--speed-to", "2.4",
        "--at", "0.5", "--out", "transition",
    ],
    "figures": ["figures", "--quick", "--out", "figures"],
    "survey": ["survey", "--only", "transitions", "--out", "survey"],
    "envelope": ["envelope", "--quick", "--gaits", "pace", "--workers", "1", "--out", "envelope"],
    "switches": ["switches", "--quick", "--cases", "trot-pace", "--workers", "1", "--out", "switches"],
    "bench": ["bench", "--quick", "--out", "bench.json"],
    "cot": ["cot", "--quick", "--workers", "1", "--no-progress", "--out", "cot"],
    "train": [
        "train", "--algo", "ppo", "--env", "GaitTransition-v1", "--timesteps", "64", "--n-envs", "1",
        "--seed", "0", "--eval-episodes", "1", "--throughput-probe", "0", "--out", "ppo",
    ],
    "evaluate": [
        "evaluate", "--policies", "argmin,ppo:ppo", "--episodes", "3", "--seed", "10000", "--out", "eval",
    ],
    "collect": ["collect", "--split", "validation", "--episodes", "1", "--out", "collect_val"],
    "fit-costmodel": [
        "fit-costmodel", "--train", "collect_train", "--validation", "collect_val", "--grid", "one",
        "--out", "costmodel",
    ],
    "curves": ["curves", "--runs", "ppo=ppo", "--out", "curves"],
    "compare": ["compare", "--evaluations", "eval/evaluation.json", "--resamples", "200", "--out", "compare"],
    "ship": [
        "ship", "--model", "ppo", "--name", "ppo_small", "--validation", "eval/evaluation.json:ppo:ppo",
        "--test", "eval/evaluation.json:ppo:ppo", "--models-root", "models",
    ],
    "video": ["video", "--policy", "argmin", "--out", "episode.mp4"],
    "trace": ["trace", "--seed", "1", "--window", "1", "--out", "trace"],
    "gaitmap": ["gaitmap", "--evaluation", "choice_eval/evaluation.json", "--out", "gaitmap"],
}  # fmt: skip
# What each run must leave behind.
OUTPUTS: dict[str, list[str]] = {
    "run": ["run/summary.json", "run/tracking.png"],
    "transition": ["transition/transition.json", "transition/contacts.png"],
    "figures": ["figures/REPORT.md", "figures/fig4.png"],
    "survey": ["survey/survey.json"],
    "envelope": ["envelope/envelope.json", "envelope/envelope_pace.png"],
    "switches": ["switches/switches.json", "switches/switches.png"],
    "bench": ["bench.json"],
    "cot": ["cot/cot.json", "cot/cot.png"],
    "train": ["ppo/model.zip", "ppo/summary.json"],
    "evaluate": ["eval/evaluation.json", "eval/evaluation.png"],
    "collect": ["collect_val/decisions.npz", "collect_val/evaluation.json"],
    "fit-costmodel": ["costmodel/costmodel.pkl", "costmodel/card.json"],
    "curves": ["curves/curves.png", "curves/curves.json"],
    "compare": ["compare/comparison.json", "compare/comparison.md", "compare/paired_differences.png"],
    "ship": ["models/ppo_small/card.json", "models/ppo_small/model.zip", "models/ppo_small/validation.json"],
    "video": ["episode.mp4"],
    "trace": ["trace/trace.json", "trace/trace.png"],
    "gaitmap": ["gaitmap/gait_map.json", "gaitmap/gait_map.md", "gaitmap/gait_map.png"],
}
# What a row needs that another command must write first (fit-costmodel: decisions of other episodes).
PREPARE: dict[str, list[list[str]]] = {
    "fit-costmodel": [["collect", "--split", "train", "--episodes", "1", "--out", "collect_train"]],
    "gaitmap": [
        [
            "evaluate",
            "--env",
            "GaitChoice-v1",
            "--policies",
            "speed",
            "--episodes",
            "1",
            "--out",
            "choice_eval",
        ]
    ],
}
# The README's own first command, exactly.
README_EVALUATE = "gait-env evaluate --policies argmin,oracle,random,fixed --episodes 3 --out runs/eval"
MAKE_ENV = """
import gymnasium
env = gymnasium.make("gait_env:GaitTransition-v1")  # the module named in the id: no other import
obs, info = env.reset(seed=0)
obs, reward, terminated, truncated, info = env.step(int(info["candidate_costs"].argmin()))
import gait_env
print(gait_env.__file__, float(reward))
"""


def readme_commands() -> list[str]:
    """The commands of the README's command table."""
    text = (REPO / "README.md").read_text()
    return re.findall(r"^\| `gait-env ([\w-]+)", text, flags=re.MULTILINE)


@needs_checkout
def test_the_smallest_runs_cover_the_readme_command_table() -> None:
    assert sorted(readme_commands()) == sorted(SMALLEST)
    assert README_EVALUATE in (REPO / "README.md").read_text()


def fresh_venv_environ(venv: Path) -> dict[str, str]:
    """A user's shell with the venv active: no PYTHONPATH, no MUJOCO_GL, no display."""
    drop = ("PYTHONPATH", "MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY", "PYTHONHOME")
    environ = {k: v for k, v in os.environ.items() if k not in drop}
    environ["PATH"] = f"{venv / 'bin'}{os.pathsep}{environ.get('PATH', '')}"
    environ["VIRTUAL_ENV"] = str(venv)
    return environ


@pytest.mark.slow
def test_a_wheel_in_a_fresh_venv_runs_every_command_outside_the_checkout(wheel: Path, tmp_path: Path) -> None:
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=600)
    python = venv / "bin" / "python"
    environ = fresh_venv_environ(venv)
    for requirement in (TORCH_PIN, f"{wheel}[{EXTRAS}]"):
        done = subprocess.run(
            [str(python), "-m", "pip", "install", "-q", requirement],
            env=environ,
            capture_output=True,
            text=True,
            timeout=3600,
        )
        assert done.returncode == 0, done.stderr[-3000:]
    work = tmp_path / "elsewhere"
    work.mkdir()

    def run(argv: list[str]) -> subprocess.CompletedProcess[str]:
        return subprocess.run(argv, cwd=work, env=environ, capture_output=True, text=True, timeout=3600)

    done = run([str(python), "-c", MAKE_ENV])
    assert done.returncode == 0, done.stderr[-3000:]
    module_file, reward = done.stdout.split()
    assert Path(module_file).is_relative_to(venv), module_file  # the wheel's copy, not the checkout's
    assert float(reward) < 0
    from gait_env.sim.headless_gl import loadable_backends

    renders = bool(loadable_backends())
    for name, argv in SMALLEST.items():
        for before in PREPARE.get(name, []):
            done = run([str(venv / "bin" / "gait-env"), *before])
            assert done.returncode == 0, f"gait-env {' '.join(before)}:\n{done.stderr[-3000:]}"
        done = run([str(venv / "bin" / "gait-env"), *argv])
        if name == "video" and not renders:
            assert done.returncode == 2 and "libosmesa6" in done.stderr, done.stderr[-3000:]
            continue
        assert done.returncode == 0, f"gait-env {' '.join(argv)}:\n{done.stderr[-3000:]}"
        for output in OUTPUTS[name]:
            assert (work / output).is_file(), f"gait-env {name} did not write {output}"
    evaluation = json.loads((work / "eval" / "evaluation.json").read_text())
    assert set(evaluation["policies"]) == {"argmin", "ppo:ppo"}
    done = run(README_EVALUATE.split())
    assert done.returncode == 0, done.stderr[-3000:]
    assert (work / "runs" / "eval" / "evaluation.json").is_file()
