"""The compiled-kernel cache of read-only and shared installs (issue 23, :mod:`parkplan._cache`).

The unit tests choose folders for made-up environments. The last test runs ``parkplan --version``
and an import as the user ``nobody`` (whom the checkout's folders are not writable for) with no
home folder; it needs root to switch users and skips otherwise.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from parkplan import _cache


@pytest.fixture
def read_only(tmp_path, monkeypatch):
    """A package folder numba cannot write (as the unit tests may run as root, who can write any
    folder, the test of the folder itself is replaced; the last test runs as another user)."""
    package = tmp_path / "site" / "parkplan"
    package.mkdir(parents=True)
    monkeypatch.setattr(_cache, "_package_writable", lambda folder: folder != package)
    real = _cache._writable
    monkeypatch.setattr(_cache, "_writable", lambda f: not str(f).startswith("/nonexistent") and real(f))
    return package


def test_a_writable_package_keeps_numbas_own_cache(tmp_path) -> None:
    env: dict = {"HOME": str(tmp_path)}
    assert _cache.choose(tmp_path, env) is None and _cache.ENV not in env


def test_a_cache_folder_already_set_is_kept(tmp_path) -> None:
    env = {_cache.ENV: "/somewhere/else", "HOME": str(tmp_path)}
    assert _cache.choose(tmp_path / "missing", env) is None
    assert env[_cache.ENV] == "/somewhere/else"


def test_read_only_package_uses_xdg_then_home(read_only, tmp_path) -> None:
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg"), "HOME": str(tmp_path / "home")}
    assert _cache.choose(read_only, env) == str(tmp_path / "xdg" / "parkplan" / "numba")
    env = {"HOME": str(tmp_path / "home")}
    assert _cache.choose(read_only, env) == str(tmp_path / "home" / ".cache" / "parkplan" / "numba")
    assert Path(env[_cache.ENV]).is_dir()


def test_read_only_package_without_home_uses_the_temporary_folder(read_only) -> None:
    env = {"HOME": "/nonexistent/parkplan-test"}
    folder = _cache.choose(read_only, env)
    assert folder == str(Path(tempfile.gettempdir()) / f"parkplan-numba-{os.getuid()}")
    assert env[_cache.ENV] == folder


def test_user_cache_dir_needs_absolute_paths() -> None:
    assert _cache.user_cache_dir({"HOME": "relative"}) is None
    assert _cache.user_cache_dir({"XDG_CACHE_HOME": "rel", "HOME": "/h"}) == Path("/h/.cache/parkplan/numba")


def _as_nobody() -> list[str] | None:
    if os.geteuid() != 0 or shutil.which("setpriv") is None:
        return None
    try:
        import pwd

        pwd.getpwnam("nobody")
    except KeyError:
        return None
    return ["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups", "--"]


def test_version_and_import_as_a_user_who_cannot_write_the_package() -> None:
    """``nobody``, HOME missing: numba's own fallback failed here ("cannot cache function")."""
    prefix = _as_nobody()
    if prefix is None:
        pytest.skip("needs root, setpriv and the user nobody")
    import parkplan

    package = Path(parkplan.__file__).resolve().parent
    check = subprocess.run([*prefix, "test", "-w", str(package)], check=False)
    if check.returncode == 0:
        pytest.skip("nobody can write the package folder here")
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": "/nonexistent/parkplan-test"}
    exe = Path(sys.executable)
    if subprocess.run([*prefix, str(exe), "-c", "pass"], env=env, check=False).returncode != 0:
        pytest.skip(f"nobody cannot run {exe} here")
    version = subprocess.run([*prefix, str(exe), "-m", "parkplan.cli", "--version"], env=env,
                             capture_output=True, text=True, check=False, timeout=120)  # fmt: skip
    assert version.returncode == 0, version.stderr
    assert "version" in version.stdout and "cannot cache" not in version.stderr
    code = "import os, parkplan; print(os.environ['NUMBA_CACHE_DIR'])"
    where = subprocess.run([*prefix, str(exe), "-c", code], env=env, capture_output=True, text=True,
                           check=False, timeout=120)  # fmt: skip
    assert where.returncode == 0, where.stderr
    assert "parkplan-numba-" in where.stdout
