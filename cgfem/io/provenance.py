"""run.json: version, git commit, config hash, wall times, Newton and step statistics."""

from __future__ import annotations

import json
import platform
import subprocess
from datetime import datetime, timezone
from pathlib import Path


def git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent,
                             capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def write_run_json(path: Path, cfg, info: dict) -> None:
    from cgfem.version import __version__
    from cgfem.config import config_hash

    doc = {
        "cgfem_version": __version__,
        "git_commit": git_commit(),
        "config_name": cfg.name,
        "config_hash": config_hash(cfg),
        "python": platform.python_version(),
        "written_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        **info,
    }
    from cgfem.io.atomic import atomic_write_text

    atomic_write_text(path, json.dumps(doc, indent=2, default=_jsonable))


def _jsonable(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)
