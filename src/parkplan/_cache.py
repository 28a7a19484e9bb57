"""Where numba keeps the compiled kernels: beside the sources, or in a per-user cache directory.

Numba caches each ``cache=True`` kernel in a ``__pycache__`` folder beside its source. In a
read-only or shared install (a system-wide ``pip install`` used by another user, a container image)
those folders cannot be written, and with no writable ``HOME`` numba's own fallback fails too: every
command, ``--version`` included, ended in "cannot cache function". :func:`choose` runs first thing
when ``parkplan`` is imported, before numba is: if ``NUMBA_CACHE_DIR`` is not set and the package
folder cannot be written, it points numba at ``$XDG_CACHE_HOME/parkplan/numba`` (``~/.cache/parkplan/numba``
without ``XDG_CACHE_HOME``), or, when that cannot be made either, at ``parkplan-numba-<uid>`` in the
temporary folder. The first run there compiles the kernels (minutes; README), later runs load them.
Numba writes each cache file to a temporary name and renames it, so two processes compiling at once
do not corrupt the cache.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

#: The environment variable numba reads its cache folder from.
ENV = "NUMBA_CACHE_DIR"


def _writable(folder: Path) -> bool:
    """Can files be created in ``folder`` (made if missing)?"""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


def _package_writable(package: Path) -> bool:
    """Can numba write beside the sources: the package folder, and the kernels' ``__pycache__``
    folders where they exist already (an install may ship them read-only)."""
    if not os.access(package, os.W_OK | os.X_OK):
        return False
    caches = [package / sub / "__pycache__" for sub in ("geometry", "planning", "trajectory", "baselines")]
    return all(os.access(c, os.W_OK | os.X_OK) for c in caches if c.is_dir())


def user_cache_dir(environ: dict | None = None) -> Path | None:
    """The per-user cache folder (``$XDG_CACHE_HOME/parkplan/numba`` or ``~/.cache/parkplan/numba``),
    or None when neither is set to an absolute path."""
    env = os.environ if environ is None else environ
    xdg = env.get("XDG_CACHE_HOME", "")
    if xdg and os.path.isabs(xdg):
        return Path(xdg) / "parkplan" / "numba"
    home = env.get("HOME", "")
    if home and os.path.isabs(home):
        return Path(home) / ".cache" / "parkplan" / "numba"
    return None


def choose(package: Path | None = None, environ: dict | None = None) -> str | None:
    """Set ``NUMBA_CACHE_DIR`` when the package folder is not writable; return the folder chosen
    (None: numba's own choice, beside the sources, or a ``NUMBA_CACHE_DIR`` already set)."""
    env = os.environ if environ is None else environ
    if env.get(ENV):
        return None
    package = package or Path(__file__).resolve().parent
    if _package_writable(package):
        return None
    user = user_cache_dir(env)
    scratch = Path(tempfile.gettempdir()) / f"parkplan-numba-{_uid()}"
    candidates = ([user] if user is not None else []) + [scratch]
    for folder in candidates:
        if _writable(folder):
            env[ENV] = str(folder)
            return str(folder)
    return None  # nowhere to write: numba compiles in memory (its warning, not a failure)


def _uid() -> str:
    return str(os.getuid()) if hasattr(os, "getuid") else os.environ.get("USERNAME", "user")


choose()  # on import, which parkplan/__init__.py does before anything imports numba
