"""Provenance of results: the code's fingerprint, the git commit, library versions."""

from __future__ import annotations

import hashlib
import platform
import subprocess
from functools import lru_cache
from importlib import metadata
from pathlib import Path


@lru_cache(maxsize=1)
def code_version() -> str:
    """Fingerprint of the code that makes records: package version + sources + policies.

    A SHA-256 over the ``.py`` files of ``annav_gym``, ``agents`` and ``benchmarks`` and the
    shipped policy files (``agents/models``), in sorted order, so any change to what could
    move a number changes it (an edit of a comment too: a rerun is then refused rather
    than risking a mix).
    """
    import agents
    import annav_gym
    import benchmarks

    digest = hashlib.sha256()
    for pkg in (annav_gym, agents, benchmarks):
        root = Path(str(pkg.__file__)).resolve().parent
        files = sorted(root.rglob("*.py")) + sorted((root / "models").glob("*"))
        for path in files:
            if path.is_file() and "__pycache__" not in path.parts:
                digest.update(str(path.relative_to(root.parent)).encode())
                digest.update(path.read_bytes())
    return f"{annav_gym.__version__}+{digest.hexdigest()[:12]}"


def git_commit() -> str | None:
    """``HEAD`` of the checkout the code runs from (``-dirty`` if modified), if any."""
    here = Path(__file__).resolve().parent
    try:
        git = ["git", "-C", str(here)]
        run = {"capture_output": True, "text": True, "timeout": 5}
        out = subprocess.run([*git, "rev-parse", "HEAD"], check=True, **run).stdout.strip()  # type: ignore[call-overload]
        dirty = subprocess.run([*git, "status", "--porcelain"], **run).stdout.strip()  # type: ignore[call-overload]
    except (OSError, subprocess.SubprocessError):
        return None
    return out + ("-dirty" if dirty else "")


def versions() -> dict[str, str]:
    """Versions of Python and the libraries that can move a number."""
    out = {"python": platform.python_version()}
    for lib in ("annav-gym", "numpy", "gymnasium", "pymunk", "numba", "torch",
                "stable-baselines3"):  # fmt: skip
        try:
            out[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            out[lib] = "not installed"
    return out
