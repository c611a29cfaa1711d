"""`cgfem.evaluate(cfg)`: the protocol in memory. Its tables are the run folder's CSV files (to their 10
digits), its postgrowth rows those `cgfem postgrow` computes from the run's checkpoints (exactly), a
numerical failure is a status with the run's reason and the days that finished, and it writes no file."""

import builtins
import io
import os
import subprocess
import sys
import tempfile

import numpy as np
import pandas as pd
import pytest

import cgfem
from cgfem.errors import InputError, NumericalError
from cgfem.evaluation import TABLES, evaluate, table_series, table_value, table_values
from cgfem.protocol.runner import run_experiment, run_postgrowth
from cgfem.study.outcomes import case_outcomes, outcomes_from_tables
from support import small_config

TIMING = "wall_s"


def _config(kind, **over):
    d = {"protocol": {"growth": {"days": 1}, "permeation": {"velocity_um_per_s": 0.3}},
         "postgrowth": {"days": [0, 1]},
         "output": {"vtu": False, "figures": False}}
    for k, v in over.items():
        d[k] = {**d.get(k, {}), **{kk: {**d.get(k, {}).get(kk, {}), **vv} if isinstance(vv, dict) else vv
                                   for kk, vv in v.items()}}
    return small_config(d, n_thickness=3, n_radial=2, kind=kind)


def _csv_lines(df: pd.DataFrame) -> list[list[str]]:
    """The table as its CSV file holds it (10 significant digits), without the wall times."""
    buf = io.StringIO()
    df.drop(columns=[TIMING], errors="ignore").to_csv(buf, index=False, float_format="%.10g")
    return buf.getvalue().splitlines()


def _file_text_lines(path) -> list[str]:
    """The CSV file's own lines without the wall-time column (no parsing of the numbers)."""
    lines = path.read_text().splitlines()
    head = lines[0].split(",")
    drop = head.index(TIMING) if TIMING in head else None
    return [",".join(f for i, f in enumerate(line.split(",")) if i != drop) for line in lines]


@pytest.fixture(scope="module", params=["quarter_disk", "axisymmetric"])
def pair(request, tmp_path_factory):
    """The same config run into a folder (`cgfem run`) and evaluated in memory."""
    cfg = _config(request.param)
    run_dir = tmp_path_factory.mktemp(f"run_{request.param}")
    run_experiment(cfg, run_dir, quiet=True)
    return cfg, run_dir, evaluate(cfg)


def test_tables_are_the_run_folders_csv_files(pair):
    cfg, run_dir, r = pair
    assert (r.status, r.reason, r.error) == ("done", "", None)
    assert set(r.tables) == set(TABLES)
    for name in TABLES:
        path = run_dir / "tables" / f"{name}.csv"
        df = r.tables[name]
        assert list(df.columns) == path.read_text().splitlines()[0].split(","), name
        # written as the run writes it, the table is the file, character for character
        assert _csv_lines(df) == _file_text_lines(path), name
    assert r.days_completed == [0, 1] and r.info["days_completed"] == [0, 1]
    assert r.info["status"] == "done" and r.info["steps"] and r.wall_s > 0


def test_postgrowth_rows_equal_postgrow_on_the_checkpoints_exactly(pair):
    """Postgrowth in memory starts from the kept day states; `cgfem postgrow` from the checkpoint
    files: the rows are bit-identical (full precision, not just the CSV digits)."""
    cfg, run_dir, r = pair
    summary = run_postgrowth(cfg, run_dir)
    for name in ("cc", "slices", "release"):
        rows = [row for d in summary for row in (d[name] if name != "release" else [d[name]])]
        ref = pd.DataFrame(rows, columns=r.tables[name].columns).drop(columns=[TIMING], errors="ignore")
        got = r.tables[name].drop(columns=[TIMING], errors="ignore")
        pd.testing.assert_frame_equal(got.reset_index(drop=True), ref, check_exact=True, obj=name)


def test_outcomes_from_memory_equal_the_folders(pair):
    """A study row from the tables in memory has the columns of the one read from the case folder,
    in the same order, and the same values to the CSV digits (study.csv writes 10 digits)."""
    _, run_dir, r = pair
    mem, disk = outcomes_from_tables(r.tables), case_outcomes(run_dir)
    assert list(mem) == list(disk) and len(mem) > 50
    for k in mem:
        assert isinstance(mem[k], float), k
        assert f"{mem[k]:.10g}" == f"{disk[k]:.10g}", k
        assert mem[k] == pytest.approx(disk[k], rel=1e-9, abs=1e-300), k


def test_table_values_read_the_tables(pair):
    cfg, run_dir, r = pair
    slices = pd.read_csv(run_dir / "tables" / "slices.csv")
    release = pd.read_csv(run_dir / "tables" / "release.csv")
    daily = pd.read_csv(run_dir / "tables" / "daily.csv")
    points = [("slices", 1, "gag_per_wwi", "D"), ("slices", 0, "H_A_30_MPa", "total"),
              ("release", 1, "edge_lift_um", ""), ("daily", 0, "pressure_drop_MPa", None)]
    got = table_values(r, points)
    want = [slices[(slices.day == 1) & (slices.slice == "D")]["gag_per_wwi"].item(),
            slices[(slices.day == 0) & (slices.slice == "total")]["H_A_30_MPa"].item(),
            release[release.day == 1]["edge_lift_um"].item(),
            daily[daily.day == 0]["pressure_drop_MPa"].item()]
    assert got == pytest.approx(want, rel=1e-9)
    # full precision: the very values of the tables in memory
    df = r.tables["slices"]
    assert got[0] == df[(df.day == 1) & (df.slice == "D")]["gag_per_wwi"].item()
    assert table_value(r.tables, "release", 1, "edge_lift_um") == got[2]
    days, values = table_series(r, "slices", "gag_per_wwi", "D")
    assert list(days) == [0, 1] and values[1] == got[0]
    with pytest.raises(InputError, match=r"no slices value of gag_per_wwi on day 2, slice 'D'"):
        table_value(r, "slices", 2, "gag_per_wwi", "D")
    with pytest.raises(InputError, match="release has no measure 'gag_per_wwi'"):
        table_value(r, "release", 1, "gag_per_wwi")
    with pytest.raises(InputError, match="no table 'profiles'"):
        table_value(r, "profiles", 1, "z_mm")


def test_no_postgrowth_gives_empty_tables_with_the_columns():
    cfg = _config("axisymmetric", postgrowth={"days": []})
    r = evaluate(cfg)
    assert r.status == "done" and len(r.tables["daily"]) == 2
    for name in ("cc", "slices", "release"):
        assert len(r.tables[name]) == 0
    assert "H_A_45_MPa" in r.tables["slices"].columns and r.tables["slices"].columns[0] == "day"
    # postgrowth=False skips them on a config that has postgrowth days
    r2 = evaluate(_config("axisymmetric"), postgrowth=False)
    assert len(r2.tables["release"]) == 0
    pd.testing.assert_frame_equal(r.tables["daily"].drop(columns=[TIMING]),
                                  r2.tables["daily"].drop(columns=[TIMING]), check_exact=True)


def _failing_run(cfg, tmp_path):
    with pytest.raises(NumericalError) as exc:
        run_experiment(cfg, tmp_path / "run", quiet=True)
    return " ".join(str(exc.value).split())


def test_no_steady_state_on_day_0_is_a_status_with_the_runs_reason(tmp_path):
    cfg = _config("axisymmetric", protocol={"permeation": {"velocity_um_per_s": 5.0}})
    reason = _failing_run(cfg, tmp_path)
    r = evaluate(cfg)
    assert r.status == "no_steady_state" and r.reason == reason
    assert r.reason.startswith("day 0: permeation: no steady state exists at 5 um/s")
    assert isinstance(r.error, NumericalError) and r.info["status"] == "numerical_failure"
    assert all(len(r.tables[t]) == 0 for t in TABLES) and r.days_completed == []


def test_failure_on_day_1_keeps_day_0_as_the_run_folder_does(tmp_path):
    """0.125 precompression strain on this coarse disk carries 0.5 um/s on day 0 but not after a
    day of growth: the tables hold day 0, as the failed run's folder does. (The supply platen
    stress is tensile at this precompression: contact_check off keeps the bonded model.)"""
    cfg = small_config({"protocol": {"growth": {"days": 1}, "contact_check": False,
                                     "precompression": {"height_mm": 0.29 * (1 - 0.125)}},
                        "postgrowth": {"days": [1]}, "output": {"vtu": False, "figures": False}},
                       n_thickness=3, n_radial=2)
    reason = _failing_run(cfg, tmp_path)
    r = evaluate(cfg)
    assert r.status == "no_steady_state" and r.reason == reason and reason.startswith("day 1: ")
    assert r.days_completed == [0] and len(r.tables["profiles"]) == 3
    for name in ("daily", "profiles"):
        assert _csv_lines(r.tables[name]) == _file_text_lines(tmp_path / "run" / "tables" / f"{name}.csv")
    assert not (tmp_path / "run" / "tables" / "release.csv").exists() and len(r.tables["release"]) == 0


def test_evaluate_writes_no_file(tmp_path, monkeypatch):
    cfg = _config("axisymmetric", postgrowth={"days": [1]})
    evaluate(cfg)                         # every module imported and every kernel compiled first
    work, tmp = tmp_path / "cwd", tmp_path / "tmp"
    work.mkdir()
    tmp.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    writes = []
    real_open, real_os_open = builtins.open, os.open

    def guarded_open(file, mode="r", *args, **kwargs):
        if any(c in mode for c in "wax+"):
            writes.append(str(file))
        return real_open(file, mode, *args, **kwargs)

    def guarded_os_open(path, flags, *args, **kwargs):
        if flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT):
            writes.append(str(path))
        return real_os_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", guarded_open)
    monkeypatch.setattr(io, "open", guarded_open)
    monkeypatch.setattr(os, "open", guarded_os_open)
    monkeypatch.setattr(os, "mkdir", lambda *a, **k: writes.append(str(a[0])))
    r = evaluate(cfg)
    assert r.status == "done" and len(r.tables["release"]) == 1
    assert writes == []
    assert list(work.iterdir()) == [] and list(tmp.iterdir()) == []


def test_import_cgfem_is_light_and_evaluate_is_the_function():
    code = ("import sys, cgfem\n"
            "print(sorted(m for m in ('numpy', 'scipy', 'numba', 'pandas') if m in sys.modules))\n"
            "import cgfem.evaluation\n"
            "print(cgfem.evaluate is cgfem.evaluation.evaluate)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=os.path.dirname(os.path.dirname(cgfem.__file__))).stdout.splitlines()
    assert out == ["[]", "True"]
    assert cgfem.evaluate is evaluate
    with pytest.raises(AttributeError):
        cgfem.no_such_name  # noqa: B018


def test_written_tables_are_the_run_folders_files(pair, tmp_path):
    """Evaluation.write_tables (a study case folder's tables/) gives the run's CSV files."""
    _, run_dir, r = pair
    paths = r.write_tables(tmp_path / "tables")
    assert sorted(p.name for p in paths) == sorted(f"{t}.csv" for t in TABLES)
    for p in paths:
        assert _file_text_lines(p) == _file_text_lines(run_dir / "tables" / p.name), p.name
    assert np.isfinite(r.tables["daily"]["pressure_drop_MPa"]).all()


def test_resumed_run_takes_earlier_postgrowth_states_from_checkpoints(tmp_path, monkeypatch):
    """A run resumed after day 1 has day 0's state only as a checkpoint, day 2's in memory: its
    tables are those of an uninterrupted run (and of evaluate)."""
    from cgfem.evaluation import evaluate_run_folder
    from cgfem.protocol.runner import RunFolder

    full = _config("axisymmetric", protocol={"growth": {"days": 2}}, postgrowth={"days": [0, 2]})
    part = _config("axisymmetric", postgrowth={"days": []})
    run_experiment(part, tmp_path / "b", quiet=True)
    from_files = []
    real = RunFolder.saved_state
    monkeypatch.setattr(RunFolder, "saved_state", lambda self, ctx, day: from_files.append(day) or real(self, ctx, day))
    r_resumed = evaluate_run_folder(full, tmp_path / "b", resume=True)
    assert from_files == [0]
    run_experiment(full, tmp_path / "a", quiet=True)
    r = evaluate(full)
    assert r_resumed.status == r.status == "done" and [int(d) for d in r_resumed.tables["release"]["day"]] == [0, 2]
    for name in TABLES:
        a, b = tmp_path / "a" / "tables" / f"{name}.csv", tmp_path / "b" / "tables" / f"{name}.csv"
        assert _file_text_lines(a) == _file_text_lines(b) == _csv_lines(r.tables[name]), name
    for name in ("cc", "slices", "release"):
        pd.testing.assert_frame_equal(r_resumed.tables[name].drop(columns=[TIMING], errors="ignore"),
                                      r.tables[name].drop(columns=[TIMING], errors="ignore"), check_exact=True)
