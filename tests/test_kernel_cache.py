"""Where the compiled kernels cache (a temp folder where numba finds none) and stale caches."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import gait_env
from gait_env.core.kernels import kernel_cache


def _unwritable(tmp_path: Path) -> Path:
    """A path no one can make a folder at, root included: under a regular file."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    return blocker / "folder"


def test_no_fallback_where_numba_has_a_place(tmp_path) -> None:
    nowhere = _unwritable(tmp_path)
    assert kernel_cache.fallback_cache_dir("/set/by/NUMBA_CACHE_DIR", nowhere, nowhere) is None
    assert kernel_cache.fallback_cache_dir("", tmp_path / "package", nowhere) is None
    assert kernel_cache.fallback_cache_dir("", nowhere, tmp_path / "user") is None


def test_a_writable_temp_folder_where_numba_has_none(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(kernel_cache.tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    nowhere = _unwritable(tmp_path)
    folder = kernel_cache.fallback_cache_dir("", nowhere, nowhere)
    assert folder is not None and Path(folder).parent == tmp_path / "tmp" and kernel_cache.writable(folder)
    assert kernel_cache.fallback_cache_dir("", nowhere, nowhere) == folder  # the same folder again


def test_leg_kernels_import_and_cache_with_no_writable_package_or_home(tmp_path) -> None:
    """A copy of gait_env whose core/__pycache__ cannot be made, HOME unusable, no NUMBA_CACHE_DIR:
    numba would raise "no locator available" at import; the cache goes to the temp folder."""
    source = Path(gait_env.__file__).parent
    shutil.copytree(source, tmp_path / "gait_env", ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "gait_env" / "core" / "kernels" / "__pycache__").write_text("")  # a file: no folder there
    (tmp_path / "tmp").mkdir()
    environ = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    environ.update(PYTHONPATH=str(tmp_path), HOME=str(_unwritable(tmp_path)), TMPDIR=str(tmp_path / "tmp"))
    code = (
        "import numpy as np\n"
        "from numba.core import config\n"
        "from gait_env.core.kernels import leg_kernels\n"
        f"assert leg_kernels.__file__.startswith({str(tmp_path)!r}), leg_kernels.__file__\n"
        "leg_kernels.positive_power_w(np.ones(12), np.ones(18))\n"
        "print(config.CACHE_DIR)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=environ, capture_output=True,
                          text=True, check=False, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    folder = Path(done.stdout.strip())
    assert folder.parent == tmp_path / "tmp"
    assert any(p.name.startswith("leg_kernels.positive_power_w") for p in folder.rglob("*.nbi"))


def test_an_index_older_than_a_kernel_source_is_dropped_with_its_data(tmp_path) -> None:
    newest = max(p.stat().st_mtime_ns for p in kernel_cache.KERNEL_SOURCES)
    names = ["leg_kernels.leg_tick-300.py311.nbi", "leg_kernels.leg_tick-300.py311.1.nbc",
             "whole_body_kernels._whole_body_map-40.py311.nbi", "leg_kernels.leg_tick-300.py311x.nbc",
             "other.f-1.py311.nbi"]  # fmt: skip
    for name in names:
        (tmp_path / name).write_text("")
        os.utime(tmp_path / name, ns=(newest - 10**9, newest - 10**9))
    fresh = tmp_path / "whole_body_kernels._whole_body_map-40.py311.nbi"
    os.utime(fresh, ns=(newest + 10**9, newest + 10**9))
    removed = kernel_cache.drop_stale_caches([tmp_path])
    assert sorted(p.name for p in removed) == sorted(names[:2])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names[2:])


def test_the_cache_checks_cover_the_files_compiled_into_the_kernels() -> None:
    names = {p.name for p in kernel_cache.KERNEL_SOURCES}
    assert {"swing.py", "spatial.py", "leg_kernels.py", "whole_body_kernels.py", "kernel_basics.py"} <= names
    assert "gait_clock.py" in names  # compiled into the plan kernels and the switch batch
    assert all(p.exists() for p in kernel_cache.KERNEL_SOURCES)
