"""Where numba caches the compiled leg-tick kernels, and dropping that cache when it is stale.

:func:`configure` runs when :mod:`gait_env.core.kernels.kernel_basics` is imported, which every kernel
module imports before its first ``@njit(cache=True)``:

- numba caches in the package's ``__pycache__`` or else in the user's cache folder; with
  neither writable (a read-only install, a HOME not writable) and no ``NUMBA_CACHE_DIR``, its
  decorators raise ``RuntimeError: cannot cache function ...: no locator available`` at import.
  Then the cache goes to a folder of this user's in the temp folder instead (still on disk, so
  later processes load it).
- numba checks a cached function against its own file only, but the kernels compile in code of
  other files (the swing curve of ``swing.py``, ``GRAVITY_M_S2`` of ``spatial.py``, the helpers
  of ``kernel_basics.py``): a cache index older than any of :data:`KERNEL_SOURCES` is deleted
  with its data, and recompiled on the next call. A few ``stat`` calls at import.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

KERNEL_DIR = Path(__file__).resolve().parent
CORE_DIR = KERNEL_DIR.parent
KERNEL_MODULES = ("kernel_basics", "gait_clock", "whole_body_kernels", "leg_kernels", "plan_kernels")
# The switch batch compiles the gait clock's code too, from its own folder.
SWITCH_BATCH = CORE_DIR / "gait" / "switch_batch.py"
# Every file whose code the compiled kernels hold.
KERNEL_SOURCES = (
    *(KERNEL_DIR / f"{name}.py" for name in (*KERNEL_MODULES, "swing")),
    CORE_DIR / "spatial.py",
)
# The modules numba names the kernels' cache files by (swing_point, compiled in leg_kernels, is
# cached as swing's).
CACHED_MODULES = (*KERNEL_MODULES, "swing", SWITCH_BATCH.stem)

_configured = False


def writable(folder: str | os.PathLike[str]) -> bool:
    """Whether numba could cache in ``folder``, tested as its locators do: made if missing, and
    a temporary file written in it."""
    try:
        os.makedirs(folder, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def user_cache_dir() -> str:
    """numba's user-wide cache folder (``~/.cache/numba`` on Linux)."""
    from numba.misc.appdirs import AppDirs

    return AppDirs(appname="numba", appauthor=False).user_cache_dir


def fallback_cache_dir(
    configured: str, package_dir: str | os.PathLike[str], user_dir: str | os.PathLike[str]
) -> str | None:
    """A folder for numba's cache where it would find none, else None.

    None if ``configured`` (numba's ``CACHE_DIR``, from ``NUMBA_CACHE_DIR``) is set, or the
    package's ``__pycache__`` or ``user_dir`` is writable. Otherwise a folder of this user's in
    the temp folder (made 0700; one that exists is used only if this user owns it and no one
    else may write it), or a new temporary folder.
    """
    if configured or writable(Path(package_dir) / "__pycache__") or writable(user_dir):
        return None
    uid = os.getuid() if hasattr(os, "getuid") else None
    folder = Path(tempfile.gettempdir()) / f"gait_env-numba-cache-{uid if uid is not None else 'user'}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        info = folder.stat()
        private = uid is None or (info.st_uid == uid and not info.st_mode & (stat.S_IWGRP | stat.S_IWOTH))
        if private and writable(folder):
            return str(folder)
    except OSError:
        pass
    return tempfile.mkdtemp(prefix="gait_env-numba-cache-")


def cache_dirs() -> list[Path]:
    """Where numba may hold the kernels' cache: the package's ``__pycache__``, the folder of
    ``NUMBA_CACHE_DIR`` and the user-wide one (these two in numba's subfolder for this package)."""
    from numba.core import config

    sources = (KERNEL_DIR / "leg_kernels.py", SWITCH_BATCH)
    folders = [source.parent / "__pycache__" for source in sources]
    try:  # numba's private naming of its subfolders: a numba without it leaves those unchecked
        from numba.core.caching import _CacheLocator

        subs = [_CacheLocator.get_suitable_cache_subpath(str(source)) for source in sources]
    except (ImportError, AttributeError):
        return folders
    for sub in subs:
        folders.append(Path(user_cache_dir()) / sub)
        if config.CACHE_DIR:
            folders.append(Path(config.CACHE_DIR) / sub)
    return folders


def drop_stale_caches(folders: list[Path] | None = None) -> list[Path]:
    """Delete each kernel cache index (``MODULE.FUNCTION-LINE.pyXY.nbi``, with its ``.nbc`` data)
    older than the newest of :data:`KERNEL_SOURCES`; the files deleted."""
    newest = max((p.stat().st_mtime_ns for p in KERNEL_SOURCES if p.exists()), default=0)
    removed: list[Path] = []
    for folder in cache_dirs() if folders is None else folders:
        try:
            entries = list(folder.iterdir())
        except OSError:
            continue
        for index in entries:
            if index.suffix != ".nbi" or index.name.split(".", 1)[0] not in CACHED_MODULES:
                continue
            try:
                if index.stat().st_mtime_ns >= newest:
                    continue
                stem = index.name.removesuffix(".nbi")
                for entry in entries:
                    if entry == index or (entry.name.startswith(stem + ".") and entry.suffix == ".nbc"):
                        entry.unlink(missing_ok=True)
                        removed.append(entry)
            except OSError:  # a read-only cache: numba's own check is all there is
                continue
    return removed


def configure() -> None:
    """Point numba's cache at :func:`fallback_cache_dir` where needed, and drop stale caches.
    Once per process; before the first ``@njit(cache=True)`` of the kernels."""
    global _configured
    if _configured:
        return
    _configured = True
    from numba.core import config

    folder = fallback_cache_dir(config.CACHE_DIR, KERNEL_DIR, user_cache_dir())
    if folder is not None:
        # No folder numba would cache in: without this, the decorators raise "no locator
        # available" at import. The variable too, so that numba's reload of its settings from
        # the environment (the compiler does it) keeps the folder; child processes inherit it.
        os.environ["NUMBA_CACHE_DIR"] = folder
        config.CACHE_DIR = folder
    drop_stale_caches()
