"""The old import paths of the modules that moved into folders: the same objects, a warning."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

from gait_env._moved import MOVED_MODULES, RENAMED


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)


def test_an_old_path_gives_the_same_object_and_warns_once() -> None:
    code = (
        "import warnings\n"
        "warnings.simplefilter('always')\n"
        "with warnings.catch_warnings(record=True) as seen:\n"
        "    from gait_env.closed_loop import ClosedLoop as old\n"
        "    import gait_env.closed_loop\n"
        "    from gait_env.core.mpc import ConvexMPC as old_mpc\n"
        "    from gait_env.core.mpc import ConvexMPC\n"
        "from gait_env.control.closed_loop import ClosedLoop\n"
        "from gait_env.core.mpc.convex_mpc import ConvexMPC as new_mpc\n"
        "assert old is ClosedLoop and old_mpc is new_mpc\n"
        "assert sys.modules['gait_env.closed_loop'] is sys.modules['gait_env.control.closed_loop']\n"
        "assert ClosedLoop.__module__ == 'gait_env.control.closed_loop'\n"
        "messages = [str(w.message) for w in seen if w.category is DeprecationWarning]\n"
        "assert len(messages) == 2, messages\n"
        "assert 'gait_env.control.closed_loop' in messages[0], messages\n"
        "assert 'gait_env.core.mpc.convex_mpc' in messages[1], messages\n"
        "assert all(w.filename == '<string>' for w in seen), [w.filename for w in seen]\n"
    )
    done = _run("import sys\n" + code)
    assert done.returncode == 0, done.stderr


def test_the_new_paths_do_not_warn() -> None:
    imports = "\n".join(f"import {new}" for new in sorted(set(MOVED_MODULES.values())))
    done = _run(f"import warnings\nwarnings.simplefilter('error', DeprecationWarning)\n{imports}\n")
    assert done.returncode == 0, done.stderr


def test_every_old_path_names_a_module_that_exists() -> None:
    for old, new in MOVED_MODULES.items():
        assert importlib.util.find_spec(new) is not None, new
        assert old.startswith(("gait_env.", "baselines.")) and old != new
        assert old.split(".")[0] == new.split(".")[0], (old, new)


def test_an_old_baselines_path_gives_the_same_module_and_warns() -> None:
    # ``import baselines`` installs the finder itself: no ``import gait_env`` first.
    code = (
        "import sys, warnings\n"
        "warnings.simplefilter('always')\n"
        "with warnings.catch_warnings(record=True) as seen:\n"
        "    from baselines.selectors import ArgminSelector as old\n"
        "    import baselines.evaluate\n"
        "from baselines.selection.selectors import ArgminSelector\n"
        "assert old is ArgminSelector and ArgminSelector.__module__ == 'baselines.selection.selectors'\n"
        "assert sys.modules['baselines.evaluate'] is sys.modules['baselines.evaluation.evaluate']\n"
        "messages = [str(w.message) for w in seen if w.category is DeprecationWarning]\n"
        "assert len(messages) == 2, messages\n"
        "assert 'baselines.selection.selectors' in messages[0], messages\n"
        "assert 'baselines.evaluation.evaluate' in messages[1], messages\n"
        "assert all(w.filename == '<string>' for w in seen), [w.filename for w in seen]\n"
    )
    done = _run(code)
    assert done.returncode == 0, done.stderr


def test_a_renamed_name_gives_the_new_one_and_warns() -> None:
    code = (
        "import warnings\n"
        "warnings.simplefilter('always')\n"
        "with warnings.catch_warnings(record=True) as seen:\n"
        "    from gait_env.gait_run import run_closed_loop\n"
        "    from gait_env.core.candidates import TransitionConfig\n"
        "from gait_env.studies.gait_run import run_gait\n"
        "from gait_env.core.planning.candidates import SwitchConfig\n"
        "assert run_closed_loop is run_gait and TransitionConfig is SwitchConfig\n"
        "messages = [str(w.message) for w in seen if w.category is DeprecationWarning]\n"
        "assert any('run_gait' in m for m in messages), messages\n"
        "assert any('SwitchConfig' in m for m in messages), messages\n"
    )
    done = _run(code)
    assert done.returncode == 0, done.stderr


def test_every_renamed_name_exists_under_its_new_name() -> None:
    for module, names in RENAMED.items():
        loaded = importlib.import_module(module)
        for old, new in names.items():
            where, _, attr = new.rpartition(".") if "." in new else (module, "", new)
            assert hasattr(importlib.import_module(where), attr), (module, old, new)
            assert old not in vars(loaded), (module, old, new)


def test_a_twin_that_moved_module_is_found_from_its_old_name() -> None:
    code = (
        "import warnings\n"
        "warnings.simplefilter('always')\n"
        "with warnings.catch_warnings(record=True) as seen:\n"
        "    from gait_env.core.mpc.mpc_dense import condense_numpy\n"
        "from gait_env.core.twins import condense_twin\n"
        "assert condense_numpy is condense_twin\n"
        "messages = [str(w.message) for w in seen if w.category is DeprecationWarning]\n"
        "assert messages == ['gait_env.core.mpc.mpc_dense.condense_numpy moved to '\n"
        "    'gait_env.core.twins.condense_twin; the old path goes in the next release'], messages\n"
    )
    done = _run(code)
    assert done.returncode == 0, done.stderr
