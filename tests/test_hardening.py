"""Hardening: finite floats, no traceback on any input (hypothesis), resource estimate and refusal,
MemoryError as exit 3, the run-folder lock against a real second process, atomic writes, damaged
tables and checkpoints detected and recovered from, lint, doctests, the generated schema table,
references that resolve inside the repository, the changelog."""

from __future__ import annotations

import doctest
import importlib
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
import types
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cgfem.config import Config, load_config, load_config_dict
from cgfem_cli.main import cli

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs" / "smoke.yaml"
PY = sys.executable


def invoke(*args, env=None):
    return CliRunner(env=env).invoke(cli, [str(a) for a in args])


def error_lines(result) -> list[str]:
    lines = result.stderr.splitlines()
    assert lines and all(line.startswith("error: ") for line in lines), result.output
    return [line.removeprefix("error: ") for line in lines]


def no_traceback(result):
    """The CLI ended by itself (sys.exit), not by an exception that escaped."""
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"{type(result.exception).__name__}: {result.exception}\n{result.output}")
    assert "Traceback" not in result.output


@pytest.fixture
def fake_runner(monkeypatch):
    """Replace cgfem.protocol.runner: `run` goes through every check up to the first solve."""
    calls = []

    def run_experiment(cfg, run_dir, resume=False, quiet=False):
        calls.append((cfg, Path(run_dir), resume))
        (Path(run_dir) / "checkpoints").mkdir(exist_ok=True)

    fake = types.ModuleType("cgfem.protocol.runner")
    fake.run_experiment = run_experiment
    fake.run_postgrowth = lambda cfg, run_dir, days=None: calls.append((cfg, Path(run_dir), days))
    monkeypatch.setitem(sys.modules, "cgfem.protocol.runner", fake)
    return calls


def float_keys(model=Config, prefix=""):
    """Every dotted key whose value is a float (including optional and list-of-float keys)."""
    from pydantic import BaseModel

    out = []
    for name, field in model.model_fields.items():
        ann = field.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out += float_keys(ann, f"{prefix}{name}.")
        elif "float" in str(ann) or ann is float:
            out.append(f"{prefix}{name}")
    return out


FLOAT_KEYS = float_keys()


# =========================================================================== 1. finite floats
def test_every_float_key_is_found():
    assert len(FLOAT_KEYS) >= 40 and "material.pg.alpha1_MPa" in FLOAT_KEYS
    assert "postgrowth.cc_strains" in FLOAT_KEYS and "protocol.growth.trigger.threshold_MPa" in FLOAT_KEYS


@pytest.mark.parametrize("key", FLOAT_KEYS)
@pytest.mark.parametrize("value", [".inf", "-.inf", ".nan", "1e400"])
def test_every_float_key_rejects_non_finite_values(key, value):
    if key == "postgrowth.cc_strains":
        value = f"[0.1, {value}]"
    if key.startswith("protocol.growth.trigger.threshold_um_per_s"):
        extra = ["--set", "protocol.growth.trigger.kind=permeation_velocity",
                 "--set", "protocol.growth.trigger.threshold_MPa=null"]
    else:
        extra = []
    result = invoke("validate", SMOKE, "--set", f"{key}={value}", *extra)
    no_traceback(result)
    assert result.exit_code == 2, result.output
    lines = error_lines(result)
    assert len(lines) == 1 and "expected a finite number" in lines[0] and lines[0].startswith(key), lines


def test_finding_1_infinite_alpha1_in_a_file_is_exit_2(tmp_path):
    """Reported: `material.pg.alpha1_MPa: .inf` was accepted (validate exited 0)."""
    path = tmp_path / "inf.yaml"
    path.write_text("name: inf\nmaterial:\n  pg:\n    alpha1_MPa: .inf\n")
    result = invoke("validate", path)
    assert result.exit_code == 2
    assert error_lines(result) == ["material.pg.alpha1_MPa: expected a finite number, got .inf"]


# --------------------------------------------------------------------------- property-based
BASE = {"name": "prop", "mesh": {"n_thickness": 3, "n_radial": 3},
        "protocol": {"growth": {"days": 1}}, "output": {"vtu": False, "figures": False}}


def _leaf_keys(model=Config, prefix=""):
    from pydantic import BaseModel

    out = []
    for name, field in model.model_fields.items():
        ann = field.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out += _leaf_keys(ann, f"{prefix}{name}.")
        else:
            out.append(f"{prefix}{name}")
    return out


LEAF_KEYS = _leaf_keys()
SECTION_KEYS = sorted({k.rsplit(".", 1)[0] for k in LEAF_KEYS if "." in k})

values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-2.0, max_value=2.0),
    st.integers(min_value=-5, max_value=40),
    st.integers(),
    st.sampled_from([0, 1, 2, 3, 6, 12, 0.0, 0.5, 1e-300, 1e300, -1.0, 1e9, 10**30]),
    st.booleans(), st.none(), st.text(max_size=8),
    st.sampled_from(["quarter_disk", "axisymmetric", "tresca", "none", "permeation_velocity", "superlu",
                     "exp", "taylor", "transient", "reference", "radial", "half", "relative"]),
    st.lists(st.one_of(st.floats(allow_nan=True), st.integers(-3, 30)), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)
keys = st.one_of(st.sampled_from(LEAF_KEYS), st.sampled_from(SECTION_KEYS),
                 st.text(alphabet="abcdefghijklmnopqrstuvwxyz._", min_size=1, max_size=20))


def _set_dotted(data, key, value):
    *parents, leaf = key.split(".")
    node = data
    for part in parents:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    node[leaf] = value


@st.composite
def configs(draw):
    """A small valid config, then 0-4 random changes of random keys (valid and invalid values)."""
    data = json.loads(json.dumps(BASE))
    for _ in range(draw(st.integers(0, 4))):
        key, value = draw(keys), draw(values)
        if key and not key.startswith(".") and not key.endswith(".") and ".." not in key:
            _set_dotted(data, key, value)
    return data


set_values = st.one_of(
    st.text(max_size=12),
    st.sampled_from([".inf", "-.inf", ".nan", "1e400", "[1, 2", "{a: 1}", "null", "~", "''", "0x10", "1_000",
                     "!!python/object:os.system x", "&a [*a]", "-1", "1e-4", "[0.1, 0.2]", "{n_radial: 8}",
                     "{n_radial: 2000, n_thickness: 1200}", "2000", "true"]),
)
set_items = st.one_of(
    st.builds(lambda k, v: f"{k}={v}", st.sampled_from(LEAF_KEYS + SECTION_KEYS), set_values),
    st.text(max_size=20),
)

HYPOTHESIS = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                      suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def _check_outcome(result, folder: Path, before: set):
    no_traceback(result)
    assert result.exit_code in (0, 2), result.output
    if result.exit_code == 2:
        assert result.stderr and all(line.startswith("error: ") for line in result.stderr.splitlines())
        assert set(folder.rglob("*")) == before, "exit 2 wrote something"


@HYPOTHESIS
@given(data=configs(), sets=st.lists(set_items, max_size=3))
def test_property_validate_never_tracebacks(data, sets):
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        path = folder / "c.yaml"
        path.write_text(yaml.safe_dump(data, allow_unicode=True))
        before = set(folder.rglob("*"))
        args = ["validate", path] + [a for s in sets for a in ("--set", s)]
        _check_outcome(invoke(*args, env={"CGFEM_MEMORY_AVAILABLE": "4GiB"}), folder, before)


@HYPOTHESIS
@given(data=configs(), sets=st.lists(set_items, max_size=3), text=st.one_of(st.none(), st.text(max_size=40)))
def test_property_run_up_to_the_first_solve_never_tracebacks(data, sets, text, fake_runner):
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        path = folder / "c.yaml"
        path.write_text(text if text is not None else yaml.safe_dump(data, allow_unicode=True))
        before = set(folder.rglob("*"))
        out = folder / "run"
        args = ["run", path, "--out", out, "-q"] + [a for s in sets for a in ("--set", s)]
        result = invoke(*args, env={"CGFEM_MEMORY_AVAILABLE": "4GiB"})
        _check_outcome(result, folder, before)
        if result.exit_code == 0:
            assert (out / "config.resolved.yaml").is_file() and fake_runner


# =========================================================================== 2. resources
@pytest.mark.parametrize("kind, n_radial, n_thickness", [
    ("quarter_disk", 6, 6), ("quarter_disk", 10, 3), ("quarter_disk", 26, 12),
    ("axisymmetric", 26, 12), ("axisymmetric", 5, 3), ("axisymmetric", 40, 12)])
def test_estimate_counts_match_the_real_discretisation(kind, n_radial, n_thickness):
    from cgfem.protocol.specimen import build_model
    from cgfem.resources import estimate_counts

    cfg = load_config_dict({"name": "n", "mesh": {"kind": kind, "n_radial": n_radial,
                                                  "n_thickness": n_thickness}})
    model = build_model(cfg)
    dm = model.bc("permeation")
    c = estimate_counts(kind, n_radial, n_thickness)
    assert (c["elements"], c["nodes"], c["dofs"], c["free_dofs"]) == (model.nel, model.nnodes, model.ndof,
                                                                     dm.nfree)
    assert c["nonzeros"] == pytest.approx(dm.nnz, rel=0.06)


def test_finding_2_huge_mesh_is_refused_before_anything_is_written(tmp_path, monkeypatch):
    """Reported: this mesh validated, then `run` wrote config.resolved.yaml and died with a numpy
    _ArrayMemoryError traceback asking for 69 GiB."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("CGFEM_MEMORY_AVAILABLE", raising=False)
    sets = ["--set", "mesh={n_radial: 2000, n_thickness: 1200}"]
    for cmd in ("validate", "run"):
        result = invoke(cmd, SMOKE, *sets)
        no_traceback(result)
        assert result.exit_code == 2
        (line,) = error_lines(result)
        assert re.match(r"mesh: the 4\.6e9-element quarter_disk mesh needs about .+ GiB .*this machine has "
                        r"[0-9.]+ GiB available", line), line
    assert list(tmp_path.iterdir()) == []


def test_small_machine_override_refuses_and_validate_prints_the_estimate(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = invoke("validate", SMOKE, env={"CGFEM_MEMORY_AVAILABLE": "64MiB"})
    assert result.exit_code == 2
    assert error_lines(result)[0].endswith("this machine has 64 MiB available (reduce mesh.n_radial or "
                                           "mesh.n_thickness, or use mesh.kind: axisymmetric)")
    result = invoke("run", SMOKE, env={"CGFEM_MEMORY_AVAILABLE": "64MiB"})
    assert result.exit_code == 2 and list(tmp_path.iterdir()) == []
    ok = invoke("validate", SMOKE, env={"CGFEM_MEMORY_AVAILABLE": "64GiB"})
    assert ok.exit_code == 0
    comments = [line for line in ok.stdout.splitlines() if line.startswith("#")]
    assert comments[0].startswith("# quarter_disk mesh: 210 elements, 329 nodes, 1316 dofs (1000 free")
    assert comments[1].startswith("# memory: about")
    bad = invoke("validate", SMOKE, env={"CGFEM_MEMORY_AVAILABLE": "lots"})
    assert bad.exit_code == 2 and error_lines(bad)[0].startswith("CGFEM_MEMORY_AVAILABLE: expected a size")


def test_available_memory_reads_meminfo(monkeypatch):
    from cgfem.resources import available_memory

    monkeypatch.delenv("CGFEM_MEMORY_AVAILABLE", raising=False)
    avail = available_memory()
    if Path("/proc/meminfo").exists():
        assert avail is not None and avail > 2**26
    monkeypatch.setenv("CGFEM_MEMORY_AVAILABLE", "1.5GiB")
    assert available_memory() == 1.5 * 2**30


def _peak_rss_of_run(tmp_path, sets) -> float:
    """Peak RSS (bytes) of a real `cgfem run` child process (numba cache warm from earlier tests)."""
    script = textwrap.dedent(f"""
        import resource, subprocess, sys
        rc = subprocess.call([sys.executable, "-m", "cgfem_cli.main", "run", {str(SMOKE)!r}, "-q",
                              "--out", {str(tmp_path / 'rss')!r}] + {sets!r})
        print(rc, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
    """)
    out = subprocess.run([PY, "-c", script], capture_output=True, text=True, timeout=900, cwd=ROOT)
    rc, kb = out.stdout.split()
    assert rc == "0", out.stderr
    return float(kb) * 1024


def test_estimate_against_the_measured_peak_rss(tmp_path):
    """The estimate of a real (small) run against its measured peak RSS: an upper-side estimate within
    a factor 2 (the interpreter and its libraries dominate small runs)."""
    from cgfem.resources import estimate

    sets = ["--set", "mesh.kind=axisymmetric", "--set", "mesh.n_radial=60", "--set", "mesh.n_thickness=24",
            "--set", "protocol.growth.days=1", "--set", "postgrowth.days=[1]", "--set", "output.vtu=false"]
    measured = _peak_rss_of_run(tmp_path, sets)
    est = estimate(load_config(SMOKE, [s for s in sets if s != "--set"])).total_bytes
    assert 0.8 * measured <= est <= 2.0 * measured, (est / 2**20, measured / 2**20)


# --------------------------------------------------------------------------- MemoryError -> exit 3
TINY_AXI = ["--set", "mesh.kind=axisymmetric", "--set", "mesh.n_radial=4", "--set", "mesh.n_thickness=6",
            "--set", "protocol.growth.days=2", "--set", "postgrowth.days=[]", "--set", "output.vtu=false"]


def test_memory_error_during_a_run_is_exit_3_and_keeps_finished_days(tmp_path, monkeypatch):
    """A real numpy MemoryError (an impossible allocation) on day 1: exit 3 with the reason, the
    tables of days 0 and 1 and run.json stay."""
    import cgfem.protocol.runner as runner

    real = runner.grow_and_reequilibrate
    calls = []

    def grow_then_fail(ctx, state, stim):
        calls.append(state.day)
        if state.day == 1:
            np.empty(2**45)                      # numpy's _ArrayMemoryError: 256 TiB
        return real(ctx, state, stim)

    monkeypatch.setattr(runner, "grow_and_reequilibrate", grow_then_fail)
    out = tmp_path / "oom"
    result = invoke("run", SMOKE, "--out", out, "-q", *TINY_AXI)
    no_traceback(result)
    assert result.exit_code == 3, result.output
    (line,) = error_lines(result)
    assert line.startswith("day 1: out of memory: Unable to allocate") and f"kept in {out}" in line
    daily = (out / "tables" / "daily.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in daily[1:]] == ["0", "1"]
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "out_of_memory" and info["days_completed"] == [0, 1]


# =========================================================================== 3. lock
HOLDER = """
import sys, time
from cgfem.io.lock import hold_lock
hold_lock(sys.argv[1], sys.argv[2])
print("locked", flush=True)
time.sleep(600)
"""


def _holder(folder: Path, what="run folder"):
    proc = subprocess.Popen([PY, "-c", HOLDER, str(folder), what], stdout=subprocess.PIPE, text=True, cwd=ROOT)
    assert proc.stdout.readline().strip() == "locked"
    return proc


def _stop(proc):
    proc.kill()
    proc.wait()
    for stream in (proc.stdout, proc.stderr):
        if stream is not None:
            stream.close()


def _resumable(folder: Path):
    """A run folder that --resume accepts (resolved config + checkpoints/)."""
    folder.mkdir(parents=True)
    (folder / "checkpoints").mkdir()
    from cgfem.io.rundir import write_resolved_config

    write_resolved_config(folder, load_config(SMOKE))


def test_a_second_process_on_the_same_run_folder_is_refused(tmp_path, fake_runner):
    run_dir = tmp_path / "busy"
    _resumable(run_dir)
    holder = _holder(run_dir)
    before = {p: p.stat().st_mtime_ns for p in run_dir.rglob("*")}
    try:
        for flags in (["--resume"], ["--overwrite"]):
            result = invoke("run", SMOKE, "--out", run_dir, *flags)
            no_traceback(result)
            assert result.exit_code == 2
            (line,) = error_lines(result)
            assert line == (f"{run_dir}: the run folder is in use by another cgfem process (pid {holder.pid}, "
                            f"since {json.loads((run_dir / '.cgfem.lock').read_text())['started_utc']}); "
                            f"wait for it to finish or choose another --out")
        result = invoke("postgrow", run_dir, "--day", "0")
        assert result.exit_code == 2 and "in use by another cgfem process" in result.stderr
        assert {p: p.stat().st_mtime_ns for p in run_dir.rglob("*")} == before   # nothing touched
        assert fake_runner == []
    finally:
        _stop(holder)
    # the holder was killed (-9): its lock file stays, but does not block --resume
    assert holder.returncode == -signal.SIGKILL and (run_dir / ".cgfem.lock").exists()
    result = invoke("run", SMOKE, "--out", run_dir, "--resume", "-q")
    assert result.exit_code == 0, result.output
    assert fake_runner and fake_runner[0][2] is True


def test_two_real_cgfem_processes(tmp_path):
    """Two real `cgfem run` processes on one folder: the one that comes second gets exit 2. The
    first runs 400 growth days (about 0.1 s each on the smoke mesh) so that it still holds the
    folder when the second has started (a 12-day run can end first); it is stopped at the end."""
    out = tmp_path / "both"
    env = {**os.environ, "CGFEM_MEMORY_AVAILABLE": "64GiB"}
    first = subprocess.Popen([PY, "-m", "cgfem_cli.main", "run", str(SMOKE), "--out", str(out), "-q",
                              "--set", "protocol.growth.days=400", "--set", "postgrowth.days=[]"],
                             cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 300
        while not (out / "config.resolved.yaml").exists():
            assert first.poll() is None and time.time() < deadline, first.stderr.read() if first.stderr else ""
            time.sleep(0.2)
        second = subprocess.run([PY, "-m", "cgfem_cli.main", "run", str(SMOKE), "--out", str(out), "--overwrite"],
                                cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
        assert second.returncode == 2, second.stderr
        assert f"in use by another cgfem process (pid {first.pid}" in second.stderr
        assert "Traceback" not in second.stderr and (out / "config.resolved.yaml").exists()
    finally:
        _stop(first)


def test_study_folder_lock_is_the_same_helper(tmp_path):
    from cgfem.errors import InputError
    from cgfem.io.lock import FolderLock

    holder = _holder(tmp_path, "study folder")
    try:
        with pytest.raises(InputError, match=r"the study folder is in use by another cgfem process \(pid"):
            FolderLock(tmp_path, "study folder").acquire()
    finally:
        _stop(holder)
    with FolderLock(tmp_path, "study folder") as lock:       # free again once the holder is gone
        assert lock.held
    assert not lock.held


# =========================================================================== 4. atomic writes, damage
def test_a_writer_killed_mid_write_leaves_the_old_file(tmp_path):
    target = tmp_path / "daily.csv"
    target.write_text("day,x\n0,1\n")
    script = textwrap.dedent(f"""
        import os, signal
        from cgfem.io.atomic import atomic_path
        with atomic_path({str(target)!r}) as tmp:
            with open(tmp, "w") as fh:
                fh.write("day,x\\n0,1\\n1,")
                fh.flush()
                os.kill(os.getpid(), signal.SIGKILL)
    """)
    proc = subprocess.run([PY, "-c", script], cwd=ROOT)
    assert proc.returncode == -signal.SIGKILL
    assert target.read_text() == "day,x\n0,1\n"


def test_atomic_write_failure_keeps_the_old_file_and_no_temporary(tmp_path):
    from cgfem.io.atomic import atomic_path, atomic_write_text

    target = atomic_write_text(tmp_path / "run.json", "{}")
    with pytest.raises(ZeroDivisionError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise ZeroDivisionError
    assert target.read_text() == "{}" and sorted(p.name for p in tmp_path.iterdir()) == ["run.json"]


def test_truncated_tables_and_checkpoints_are_named(tmp_path):
    from cgfem.errors import InputError
    from cgfem.io.tables import CorruptTableError, read_csv_prefix, read_csv_rows, write_csv
    from cgfem.protocol.checkpoints import CorruptCheckpointError, load_checkpoint

    path = tmp_path / "daily.csv"
    write_csv(path, [{"day": d, "x": d * 0.5} for d in range(4)], ["day", "x"])
    assert len(read_csv_rows(path)) == 4
    text = path.read_text()
    path.write_text(text[:-3])                                   # cut inside the last row
    with pytest.raises(CorruptTableError, match=re.escape(str(path)) + r": corrupt table \(line 5 is cut short"):
        read_csv_rows(path)
    rows, problem = read_csv_prefix(path)
    assert [r["day"] for r in rows] == [0, 1, 2] and "cut short" in problem
    path.write_text(text.replace("2,1\n", "2\n"))
    with pytest.raises(CorruptTableError, match=r"line 4 has 1 of 2 fields"):
        read_csv_rows(path)
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(CorruptTableError):
        read_csv_rows(path)
    assert issubclass(CorruptTableError, InputError) and issubclass(CorruptCheckpointError, InputError)
    ck = tmp_path / "day_001.npz"
    np.savez(ck, day=1, x=np.zeros(8))
    ck.write_bytes(ck.read_bytes()[:-40])
    with pytest.raises(CorruptCheckpointError, match=re.escape(str(ck)) + r": corrupt"):
        load_checkpoint(ck, nel=1, ndof=8)


def _tables(folder: Path) -> dict:
    out = {}
    for name in ("daily", "profiles"):
        lines = (folder / "tables" / f"{name}.csv").read_text().splitlines()
        header = lines[0].split(",")
        skip = {header.index(c) for c in ("wall_s", "newton_iterations") if c in header}
        out[name] = [[v for i, v in enumerate(line.split(",")) if i not in skip] for line in lines]
    return out


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A real 3-day axisymmetric run (tiny mesh), and its tables."""
    folder = tmp_path_factory.mktemp("full") / "run"
    sets = ["protocol.growth.days=3" if s == "protocol.growth.days=2" else s for s in TINY_AXI]
    result = invoke("run", SMOKE, "--out", folder, "-q", *sets)
    assert result.exit_code == 0, result.output
    return folder, sets


def _copy(src: Path, dst: Path):
    import shutil

    shutil.copytree(src, dst, ignore=shutil.ignore_patterns(".cgfem.lock"))
    return dst


def test_resume_recovers_from_a_truncated_checkpoint(finished_run, tmp_path):
    folder, sets = finished_run
    part = _copy(folder, tmp_path / "part")
    ck = part / "checkpoints" / "day_003.npz"
    ck.write_bytes(ck.read_bytes()[: ck.stat().st_size // 2])
    (part / "checkpoints" / "day_002.npz").write_bytes(b"PK\x03\x04 not a zip")
    result = invoke("run", SMOKE, "--out", part, "--resume", *sets)
    assert result.exit_code == 0, result.output
    assert f"{part / 'checkpoints' / 'day_003.npz'}: corrupt" in result.output
    assert f"{part / 'checkpoints' / 'day_002.npz'}: corrupt" in result.output
    assert "resuming from day_001.npz" in result.output
    assert (part / "checkpoints" / "day_003.npz.corrupt").exists()
    assert _tables(part) == _tables(folder)


def test_resume_recovers_from_a_truncated_table(finished_run, tmp_path):
    folder, sets = finished_run
    part = _copy(folder, tmp_path / "part")
    daily = part / "tables" / "daily.csv"
    text = daily.read_text()
    daily.write_text(text[: text.index("\n2,") + 6])            # cut inside day 2's row
    result = invoke("run", SMOKE, "--out", part, "--resume", *sets)
    assert result.exit_code == 0, result.output
    assert f"{daily}: damaged table (line 4 " in result.output
    assert "resuming from day_002.npz" in result.output
    assert _tables(part) == _tables(folder)


def test_postgrow_on_a_damaged_checkpoint_is_one_line_exit_2(finished_run, tmp_path):
    folder, sets = finished_run
    part = _copy(folder, tmp_path / "part")
    ck = part / "checkpoints" / "day_001.npz"
    ck.write_bytes(ck.read_bytes()[:100])
    result = invoke("postgrow", part, "--day", "1")
    no_traceback(result)
    assert result.exit_code == 2
    (line,) = error_lines(result)
    assert line.startswith(f"{ck}: corrupt")


# =========================================================================== 5. lint, doctests
def test_ruff_lint_passes():
    out = subprocess.run([PY, "-m", "ruff", "check", "--no-cache", "."], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


DOCTEST_MODULES = ["cgfem.config", "cgfem.config.keys", "cgfem.io.atomic", "cgfem.resources"]


def test_every_module_with_doctests_is_listed():
    found = set()
    for path in (ROOT / "cgfem").rglob("*.py"):
        if ">>> " in path.read_text(encoding="utf-8"):
            rel = path.relative_to(ROOT).with_suffix("")
            found.add(".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts))
    assert found == set(DOCTEST_MODULES)


@pytest.mark.parametrize("name", DOCTEST_MODULES)
def test_doctests(name, monkeypatch):
    monkeypatch.chdir(ROOT)               # examples name configs/... relative to the repository
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


# =========================================================================== 6. docs
def test_docs_schema_table_is_generated_from_the_schema():
    from cgfem.config.schema_table import schema_table
    from cgfem.docgen import BLOCKS, block_text

    (table,) = [b for b in BLOCKS if b.name == "schema-table"]
    block = block_text((ROOT / table.path).read_text(encoding="utf-8"), table)
    assert block is not None, f"{table.path} lost its schema-table markers"
    assert block == schema_table(), f"{table.path}: schema table is stale: run `make docs`"


def test_schema_markdown_command_prints_the_table():
    from cgfem.config.schema_table import schema_table

    result = invoke("schema", "--markdown")
    assert result.exit_code == 0 and result.stdout == schema_table()
    keys = [row.split("|")[1].strip().strip("`") for row in result.stdout.splitlines()[2:]]
    assert len(keys) == len(LEAF_KEYS) and set(keys) == set(LEAF_KEYS)


def _texts():
    files = [ROOT / "README.md", ROOT / "CHANGELOG.md", *(ROOT / "docs").rglob("*.md")]
    files += [p for d in ("cgfem", "cgfem_cli", "tests", "benchmarks", "configs") for p in (ROOT / d).rglob("*")
              if p.suffix in (".py", ".yaml", ".md") and p.is_file()]
    return [p for p in files if p.exists()]


REF = re.compile(r"(?<![\w/.<*-])((?:\.\./)*(?:[\w.-]+/)*[\w.-]+\.(?:md|py|yaml|toml))\b")
#: names of files a run or a test writes (not files of the repository)
WRITTEN = {"config.resolved.yaml", "bad.yaml", "c.yaml", "inf.yaml", "REPORT.md", "REPORT_quick.md"}


def test_every_file_reference_resolves_inside_the_repository():
    """Every .md anywhere, and every path with a folder (docs/theory.md, cgfem/mesh.py), exists."""
    missing = []
    for path in _texts():
        if path.name in ("test_hardening.py", "test_docs.py"):   # their fixtures name files on purpose
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if "../shared" in line:
                missing.append(f"{path.relative_to(ROOT)}:{n}: ../shared")
            for ref in REF.findall(line):
                if ref in WRITTEN or ref.startswith(("results/", "tables/", "figures/", "vtu/")) \
                        or re.match(r"[A-Z_]+/", ref):       # RUN_DIR/..., ROOT/...: placeholders
                    continue
                if not ref.endswith(".md") and "/" not in ref:
                    continue                      # a bare module or config name: too ambiguous to check
                candidates = [ROOT / ref, path.parent / ref, ROOT / "docs" / ref]
                if not any(c.exists() for c in candidates):
                    missing.append(f"{path.relative_to(ROOT)}:{n}: {ref}")
    assert missing == []


PROCESS_WORDS = re.compile(r"\b(issue|issues|session|sessions)\b(?! trackers?)", re.IGNORECASE)


def test_docs_have_no_process_words():
    found = []
    for path in [ROOT / "README.md", ROOT / "CHANGELOG.md", *(ROOT / "docs").rglob("*.md")]:
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if PROCESS_WORDS.search(line):
                found.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()[:80]}")
    assert found == []


# =========================================================================== 7. changelog
def test_changelog_starts_with_this_release():
    import cgfem

    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    first = next(line for line in text.splitlines() if line.startswith("## "))
    assert first.startswith(f"## {cgfem.__version__}")
    for topic in ("finite", "memory", "lock", "atomic", "ruff", "schema"):
        assert topic in text.lower()
