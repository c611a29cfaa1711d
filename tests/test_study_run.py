"""cgfem study end to end on tiny axisymmetric specimens: a case holds the tables of a normal run (with
--keep-cases it is one), 1 and 2 Dask workers give the same study.csv, the rows the workers return give the
study.csv the case folders give, --resume skips finished cases, a case without a steady state is a row."""

from pathlib import Path

import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from cgfem.study.execute import run_study, write_study_csv
from cgfem.study.spec import load_study

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
TINY = {"mesh.kind": "axisymmetric", "mesh.n_radial": 2, "mesh.n_thickness": 3, "protocol.growth.days": 1, "postgrowth.days": [1],
        "output.vtu": False, "output.figures": False}
TIMING = {"wall_s"}
# distributed leaves sockets of its scheduler to the garbage collector (ResourceWarning), not a test problem
pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning", "ignore::pytest.PytestUnraisableExceptionWarning")


def _study(tmp_path, name, vary, design="grid", samples=None, seed=4, extra=None):
    data = {"name": name, "base": str(CONFIGS / "smoke.yaml"), "set": {**TINY, **(extra or {})},
            "design": design, "seed": seed,
            "vary": vary}
    if samples:
        data["samples"] = samples
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _tables_equal(a: Path, b: Path):
    for name in ("daily.csv", "slices.csv", "release.csv", "cc.csv", "profiles.csv"):
        ta, tb = pd.read_csv(a / "tables" / name), pd.read_csv(b / "tables" / name)
        keep = [c for c in ta.columns if c not in TIMING]
        assert list(ta.columns) == list(tb.columns), name
        pd.testing.assert_frame_equal(ta[keep], tb[keep], check_exact=True, obj=name)


def _table_from_folders(study, out: Path) -> str:
    """study.csv as one DataFrame of the row dicts read from every finished case folder."""
    import io
    import json

    from cgfem.study.outcomes import case_outcomes, order_outcome_columns, split_outcome

    rows = []
    for case in study.cases:
        info = json.loads((out / "cases" / case.name / "case.json").read_text())
        rows.append({"case": case.name, **case.values, "status": info["status"], "reason": info["reason"],
                     "contact_lost_day": info.get("contact_lost_day"), "wall_s": info["wall_s"],
                     **case_outcomes(out / "cases" / case.name)})
    fixed = ["case", *study.columns, "status", "reason", "contact_lost_day", "wall_s"]
    outcome = order_outcome_columns([k for r in rows for k in r if split_outcome(k) and k not in fixed])
    buf = io.StringIO()
    pd.DataFrame(rows, columns=fixed + outcome).to_csv(buf, index=False, float_format="%.10g")
    return buf.getvalue()


def test_one_case_study_equals_cgfem_run(tmp_path):
    from cgfem_cli.main import cli

    path = _study(tmp_path, "one", [{"key": "material.pg.alpha1_MPa", "values": [0.05]}],
                  extra={"protocol.permeation.velocity_um_per_s": 0.3})
    res = CliRunner().invoke(cli, ["study", str(path), "--out", str(tmp_path / "one"), "--workers", "1",
                                   "--keep-cases"])
    assert res.exit_code == 0, res.output
    case = tmp_path / "one" / "cases" / "case_0000"
    assert {"case.json", "config.resolved.yaml", "tables", "checkpoints", "run.json"} <= {p.name for p in case.iterdir()}
    run = CliRunner().invoke(cli, ["run", str(case / "config.resolved.yaml"), "--out", str(tmp_path / "run"), "-q"])
    assert run.exit_code == 0, run.output
    _tables_equal(case, tmp_path / "run")
    row = pd.read_csv(tmp_path / "one" / "study.csv").iloc[0]
    slices = pd.read_csv(case / "tables" / "slices.csv")
    d = slices[(slices.day == 1) & (slices.slice == "D")].iloc[0]
    assert row["status"] == "done" and row["material.pg.alpha1_MPa"] == 0.05
    assert row["day1.slices.D.gag_per_wwi"] == d["gag_per_wwi"]
    assert row["day1.release.edge_lift_um"] == pd.read_csv(case / "tables" / "release.csv").iloc[0]["edge_lift_um"]
    # the case folder (--keep-cases) works with the run tools
    again = CliRunner().invoke(cli, ["postgrow", str(case), "--day", "1"])
    assert again.exit_code == 0, again.output


def test_a_case_folder_holds_its_tables_only_by_default(tmp_path):
    """Without --keep-cases a case is evaluated in memory: its folder holds exactly case.json,
    config.resolved.yaml and tables/, the tables are those of `cgfem run` on the case's config, and
    study.csv built from the rows the workers returned equals the one built from the case folders."""
    from cgfem_cli.main import cli

    path = _study(tmp_path, "tabs", [{"key": "protocol.permeation.velocity_um_per_s", "values": [0.3, 5.0]}])
    out = tmp_path / "tabs"
    res = CliRunner().invoke(cli, ["study", str(path), "--out", str(out), "--workers", "1"])
    assert res.exit_code == 0, res.output
    for name in ("case_0000", "case_0001"):
        case = out / "cases" / name
        assert sorted(p.name for p in case.iterdir()) == ["case.json", "config.resolved.yaml", "tables"]
    case = out / "cases" / "case_0000"
    assert sorted(p.name for p in (case / "tables").iterdir()) == \
        ["cc.csv", "daily.csv", "profiles.csv", "release.csv", "slices.csv"]
    assert list((out / "cases" / "case_0001" / "tables").iterdir()) == []   # no steady state on day 0
    run = CliRunner().invoke(cli, ["run", str(case / "config.resolved.yaml"), "--out", str(tmp_path / "run"), "-q"])
    assert run.exit_code == 0, run.output
    _tables_equal(case, tmp_path / "run")
    # the rows kept in memory give the table the folders give (read back by write_study_csv, and by
    # one DataFrame of the row dicts, as study.csv was built before the rows were kept)
    from_memory = (out / "study.csv").read_text()
    write_study_csv(load_study(path), out)
    assert (out / "study.csv").read_text() == from_memory == _table_from_folders(load_study(path), out)
    t = pd.read_csv(out / "study.csv")
    assert list(t["status"]) == ["done", "no_steady_state"]
    # no checkpoints: postgrow says so
    again = CliRunner().invoke(cli, ["postgrow", str(case), "--day", "1"])
    assert again.exit_code == 2 and "no checkpoint for day 1" in again.output


def test_one_and_two_workers_give_the_same_table_and_resume(tmp_path, monkeypatch):
    import cgfem.study.outcomes as outcomes

    vary = [{"key": "protocol.permeation.velocity_um_per_s", "values": [0.3, 5.0]},
            {"key": "material.pg.alpha1_MPa", "distribution": "lognormal", "mean": 0.046, "cv": 0.2}]
    path = _study(tmp_path, "mc", vary, design="monte_carlo", samples=2)
    st = load_study(path)
    read_back = []                     # case folders whose tables the parent process reads
    real = outcomes.case_outcomes
    monkeypatch.setattr(outcomes, "case_outcomes", lambda d: read_back.append(Path(d).name) or real(d))
    r1 = run_study(st, tmp_path / "w1", workers=1, log=lambda m: None)
    assert read_back == []             # the rows came from the workers, not from the folders
    r2 = run_study(st, tmp_path / "w2", workers=2, log=lambda m: None, warm=False)
    t1, t2 = pd.read_csv(tmp_path / "w1" / "study.csv"), pd.read_csv(tmp_path / "w2" / "study.csv")
    assert list(t1.columns) == list(t2.columns)
    keep = [c for c in t1.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(t1[keep], t2[keep], check_exact=True)
    assert (r1.n_cases, r1.workers, r2.workers) == (4, 1, 2)
    # 5 um/s exceeds what the specimen carries: rows with the reason, the study goes on
    assert list(t1["status"]) == ["done", "done", "no_steady_state", "no_steady_state"]
    assert t1["reason"].iloc[2].startswith("day 0: permeation: no steady state exists at 5 um/s")
    assert t1["day1.slices.total.gag_per_wwi"].notna().sum() == 2
    # the study.csv of the rows the workers returned is the one read back from the case folders
    text = (tmp_path / "w2" / "study.csv").read_text()
    write_study_csv(st, tmp_path / "w2")
    assert (tmp_path / "w2" / "study.csv").read_text() == text
    assert read_back == ["case_0000", "case_0001", "case_0002", "case_0003"]
    read_back.clear()
    # --resume: only the unfinished case runs again; the table is the same
    (tmp_path / "w1" / "cases" / "case_0001" / "case.json").unlink()
    log = []
    r3 = run_study(st, tmp_path / "w1", workers=1, resume=True, log=log.append, warm=False)
    assert r3.skipped == 3 and any("3 of 4 cases already finished" in m for m in log)
    assert read_back == ["case_0000", "case_0002", "case_0003"]      # each finished case read once
    t3 = pd.read_csv(tmp_path / "w1" / "study.csv")
    pd.testing.assert_frame_equal(t1[keep], t3[keep], check_exact=True)
    # a changed study refuses to resume into the old folder
    from cgfem.errors import InputError

    st2 = load_study(path, samples=3)
    with pytest.raises(InputError, match="cannot --resume"):
        run_study(st2, tmp_path / "w1", workers=1, resume=True, log=log.append)


def test_a_study_folder_held_by_another_process_is_refused(tmp_path):
    """The study folder is locked while a study runs: a second process gets one line, exit 2, and
    nothing is written into the folder."""
    import subprocess
    import sys

    from click.testing import CliRunner

    from cgfem_cli.main import cli

    path = _study(tmp_path, "locked", [{"key": "protocol.permeation.velocity_um_per_s", "values": [0.5]}])
    out = tmp_path / "out"
    out.mkdir()
    holder = ("import sys, time\nfrom cgfem.io.lock import hold_lock\nhold_lock(sys.argv[1], 'study folder')\n"
              "print('locked', flush=True)\ntime.sleep(600)\n")
    proc = subprocess.Popen([sys.executable, "-c", holder, str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "locked"
        res = CliRunner().invoke(cli, ["study", str(path), "--out", str(out), "--workers", "1"])
        assert res.exit_code == 2, res.output
        lines = [ln for ln in res.output.splitlines() if ln.startswith("error:")]
        assert len(lines) == 1 and "study folder" in lines[0], res.output
        assert sorted(p.name for p in out.iterdir()) == [".cgfem.lock"]
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()


def test_a_bug_in_a_case_is_a_failed_row_with_the_finished_days(tmp_path, monkeypatch):
    """run_case in this process: an exception that is not a verdict (here a bug injected after day 0)
    gives status failed with its type and text, error.txt with the traceback, and the tables and
    outcomes of day 0, as the run folder of such a run holds them."""
    import json

    import cgfem.protocol.runner as runner
    from cgfem.config import dump_config
    from cgfem.study.execute import run_case

    path = _study(tmp_path, "bug", [{"key": "protocol.permeation.velocity_um_per_s", "values": [0.3]}])
    case = load_study(path).cases[0]

    def broken(ctx, state, stim):
        raise RuntimeError("injected after day 0")

    monkeypatch.setattr(runner, "grow_and_reequilibrate", broken)
    info = run_case(str(tmp_path / "case"), dump_config(case.cfg))
    assert info["status"] == "failed" and info["reason"] == "RuntimeError: injected after day 0"
    assert json.loads((tmp_path / "case" / "case.json").read_text())["status"] == "failed"
    assert "injected after day 0" in (tmp_path / "case" / "error.txt").read_text()
    daily = pd.read_csv(tmp_path / "case" / "tables" / "daily.csv")
    assert list(daily["day"]) == [0]
    assert info["outcomes"]["day0.daily.pressure_drop_MPa"] == pytest.approx(daily["pressure_drop_MPa"].item(), rel=1e-9)
    assert not any(k.startswith("day1.") for k in info["outcomes"])
