"""Run-folder policy: where a run writes and when an existing folder may be reused.

Public: ``prepare_run_dir(out, name, overwrite=False, resume=False) -> Path``,
``check_run_flags(overwrite, resume)``, ``check_resume(run_dir, cfg)``,
``write_resolved_config(run_dir, cfg) -> Path``, ``default_run_dir(name)``, ``RESOLVED_CONFIG``, ``CHECKPOINTS``.

Call :func:`prepare_run_dir` only after the config is valid (and its resource estimate fits), so
that bad input writes nothing. An existing non-empty folder is never reused silently: ``--overwrite``
empties it (only if it looks like a cgfem output folder), ``--resume`` continues in it from
``checkpoints/``. The folder is locked (``cgfem.io.lock``) for the rest of the process before anything
is deleted or written: a second process on the same folder stops with exit 2, a lock left by a killed
process does not block.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from cgfem.config import dump_config, load_config
from cgfem.config.schedule import resume_views
from cgfem.errors import ConfigError, InputError
from cgfem.io.atomic import atomic_write_text
from cgfem.io.lock import LOCK_NAME, hold_lock

__all__ = ["CHECKPOINTS", "RESOLVED_CONFIG", "check_resume", "check_run_flags", "default_run_dir",
           "prepare_run_dir", "write_resolved_config"]

RESOLVED_CONFIG = "config.resolved.yaml"
CHECKPOINTS = "checkpoints"
_CGFEM_MARKERS = (RESOLVED_CONFIG, "run.json", "material.csv")  # files only cgfem writes at a folder's top
# keys that may differ when resuming: they do not change the days already finished
_RESUME_MAY_CHANGE = ("name", "description", "postgrowth.", "output.", "solver.", "protocol.growth.days")


def default_run_dir(name: str) -> Path:
    """``results/<name>``, relative to the current working directory."""
    return Path("results") / name


def prepare_run_dir(out: Path | str | None, name: str, overwrite: bool = False, resume: bool = False) -> Path:
    """Return the run folder (``out`` or ``results/<name>``), created and empty unless resuming.

    Raises InputError for an occupied folder without ``overwrite``/``resume``, for both flags together,
    and for ``resume`` without an earlier run's ``checkpoints/``.
    """
    check_run_flags(overwrite, resume)
    run_dir = Path(out) if out is not None else default_run_dir(name)
    if resume:
        if not (run_dir / CHECKPOINTS).is_dir():
            raise InputError(f"{run_dir}: nothing to resume (no {CHECKPOINTS}/ folder); run without --resume")
        hold_lock(run_dir)
        return run_dir
    if run_dir.exists() and not run_dir.is_dir():
        raise InputError(f"{run_dir} exists and is not a folder; choose another --out")
    if run_dir.is_dir() and any(p.name != LOCK_NAME for p in run_dir.iterdir()):
        if not overwrite:
            raise InputError(f"{run_dir} exists; use --overwrite or --resume")
        _check_removable(run_dir)
        hold_lock(run_dir)
        _empty_run_dir(run_dir)
        return run_dir
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{run_dir}: cannot create the output folder ({exc.strerror})") from None
    hold_lock(run_dir)
    return run_dir


def check_run_flags(overwrite: bool, resume: bool) -> None:
    """InputError if both ``--overwrite`` and ``--resume`` are given."""
    if overwrite and resume:
        raise InputError("--overwrite and --resume exclude each other; use one of them")


def check_resume(run_dir: Path, cfg) -> None:
    """Refuse to resume with a config that would change the days already finished in ``run_dir``.

    Allowed to differ: name, description, postgrowth.*, output.*, solver.*, protocol.growth.days.
    """
    path = Path(run_dir) / RESOLVED_CONFIG
    if not path.is_file():
        raise InputError(f"{path}: not found; cannot resume a run whose config is unknown")
    try:
        old = load_config(path)
    except ConfigError as exc:
        raise InputError(f"{path}: corrupt resolved config ({exc.messages[0]})") from None
    # per-day schedules are compared on the days both configs simulate
    changed = [key for key in _changed_keys(*resume_views(old, cfg))
               if not key.startswith(_RESUME_MAY_CHANGE)]
    if changed:
        shown = ", ".join(changed[:4]) + (", ..." if len(changed) > 4 else "")
        raise InputError(f"{run_dir}: cannot --resume with changed {shown} (finished days used the old values); "
                         f"use --overwrite or another --out")


def write_resolved_config(run_dir: Path, cfg) -> Path:
    """Write ``config.resolved.yaml`` (exactly :func:`cgfem.config.dump_config`) and return its path."""
    return atomic_write_text(Path(run_dir) / RESOLVED_CONFIG, dump_config(cfg))


def _check_removable(run_dir: Path) -> None:
    resolved, cwd = run_dir.resolve(), Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents or resolved == Path.home().resolve():
        raise InputError(f"{run_dir}: refusing to delete it for --overwrite (it holds the working or home "
                         f"folder); choose another --out")
    if not any((run_dir / marker).is_file() for marker in _CGFEM_MARKERS):
        raise InputError(f"{run_dir}: refusing to delete it for --overwrite: not a cgfem output folder "
                         f"(no {' or '.join(_CGFEM_MARKERS)}); choose another --out")


def _empty_run_dir(run_dir: Path) -> None:
    """Delete everything in `run_dir` but its lock file (which this process holds)."""
    for child in run_dir.iterdir():
        if child.name == LOCK_NAME:
            continue
        if child.is_dir() and not child.is_symlink():
            shutil.rmtree(child)
        else:
            child.unlink()


def _changed_keys(old: dict, new: dict, prefix: str = "") -> list[str]:
    keys = []
    for key in dict.fromkeys([*old, *new]):
        a, b, dotted = old.get(key), new.get(key), f"{prefix}{key}"
        if isinstance(a, dict) and isinstance(b, dict):
            keys += _changed_keys(a, b, dotted + ".")
        elif a != b:
            keys.append(dotted)
    return keys
