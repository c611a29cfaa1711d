"""Platen contact as a verdict: a day whose supply-platen solid stress is tensile ends the run with
status contact_lost (recorded rows kept, then the run stops), in cgfem.evaluate, cgfem run (exit 4),
cgfem study (status and contact_lost_day columns) and cgfem power (verdict fractions)."""

import json
import re

import pandas as pd
import pytest
import yaml
from click.testing import CliRunner

from cgfem.evaluation import evaluate, short_reason, verdict
from cgfem.errors import ContactLostError, NumericalError
from cgfem_cli.main import cli
from support import small_config

pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning", "ignore::pytest.PytestUnraisableExceptionWarning")

OFF = {"output": {"vtu": False, "figures": False}}
STRAIN = 0.125                     # on this coarse disk: tensile supply stress at 0.5 um/s, compressive at 0.3


def _day0_lost(**protocol):
    """Contact lost on day 0: 12.5 % precompression at 0.5 um/s (supply stress about +0.007 MPa)."""
    return small_config({"protocol": {"growth": {"days": 1}, "precompression": {"height_mm": 0.29 * (1 - STRAIN)},
                                      **protocol}, **OFF}, n_thickness=3, n_radial=2)


def _day1_lost(**protocol):
    """Contact kept on day 0 (0.3 um/s), lost on day 1 (0.49 um/s), a day 2 after it."""
    return small_config({"protocol": {"growth": {"days": 2}, "precompression": {"height_mm": 0.29 * (1 - STRAIN)},
                                      "permeation": {"velocity_um_per_s": [0.3, 0.49, 0.3]}, **protocol},
                         "postgrowth": {"days": [0]}, **OFF}, n_thickness=3, n_radial=2)


def _same_rows(a, b):
    keep = [c for c in a.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(a[keep].reset_index(drop=True), b[keep].reset_index(drop=True), check_exact=True)


def test_a_tensile_supply_stress_on_day_0_is_the_contact_lost_verdict():
    r = evaluate(_day0_lost())
    daily = r.tables["daily"]
    assert list(daily["day"]) == [0]                               # the day is recorded, then the run stops
    szz = float(daily["supply_stress_zz_MPa"].iloc[0])
    assert szz > 0
    assert r.status == "contact_lost" and r.contact_lost_day == 0 and r.info["status"] == "contact_lost"
    assert isinstance(r.error, ContactLostError) and r.error.stress_MPa == szz
    assert r.reason == (f"day 0: contact lost: the solid stress at the supply platen is {szz:+.4g} MPa (tensile) "
                        f"at 12.5 % precompression; the disk would lift off the platen (a larger "
                        f"protocol.precompression keeps contact: cgfem design min-precompression)")
    assert len(r.tables["release"]) == 0                           # postgrowth skipped, as after no_steady_state
    off = evaluate(_day0_lost(contact_check=False), postgrowth=False)
    assert off.status != "contact_lost" and off.contact_lost_day is None
    _same_rows(daily, off.tables["daily"].iloc[:1])                # the verdict changes no number


def test_contact_lost_on_a_later_day_keeps_the_days_before_it():
    r = evaluate(_day1_lost())
    daily = r.tables["daily"]
    assert list(daily["day"]) == [0, 1]
    assert daily["supply_stress_zz_MPa"].iloc[0] < 0 < daily["supply_stress_zz_MPa"].iloc[1]
    assert r.status == "contact_lost" and r.contact_lost_day == 1 and r.reason.startswith("day 1: contact lost: ")
    off = evaluate(_day1_lost(contact_check=False))
    assert off.status == "done" and list(off.tables["daily"]["day"]) == [0, 1, 2]
    _same_rows(daily, off.tables["daily"].iloc[:2])
    assert len(off.tables["release"]) == 1 and len(r.tables["release"]) == 0


def test_verdict_words():
    assert verdict(ContactLostError("contact lost: x", day=3))[0] == "contact_lost"
    assert verdict(NumericalError("no steady state exists at 1 um/s", step="permeation"))[0] == "no_steady_state"
    assert verdict(NumericalError("Newton failed"))[0] == "failed"
    assert ContactLostError("x").exit_code == 4 and NumericalError("x").exit_code == 3


def test_cgfem_run_says_it_on_the_day_and_exits_4(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(_day1_lost().model_dump(mode="json")))
    out = tmp_path / "run"
    res = CliRunner().invoke(cli, ["run", str(cfg), "--out", str(out)])
    assert res.exit_code == 4, res.output
    lines = res.output.splitlines()
    day1 = next(i for i, s in enumerate(lines) if re.search(r"\] day 1: pressure drop", s))
    lost = next(i for i, s in enumerate(lines) if re.search(r"\] day 1: contact lost: the solid stress", s))
    assert lost == day1 + 1                                       # printed on the day it happens
    assert lines[-1].startswith("stopped: day 1: contact lost: ") and \
        lines[-1].endswith(f"(finished results are kept in {out})")
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "contact_lost" and info["days_completed"] == [0, 1]
    assert list(pd.read_csv(out / "tables" / "daily.csv")["day"]) == [0, 1]
    assert (out / "checkpoints" / "day_001.npz").exists() and not (out / "checkpoints" / "day_002.npz").exists()
    quiet = CliRunner().invoke(cli, ["run", str(cfg), "--out", str(tmp_path / "q"), "-q"])
    assert quiet.exit_code == 4 and quiet.output.count("\n") == 1 and quiet.output.startswith("stopped: day 1: ")


def test_short_reason_is_a_complete_clause():
    cases = {
        "day 0: permeation: no steady state exists at 0.5 um/s: the largest steady flux this specimen carries "
        "is 0.2005 um/s (at a pressure drop of 2.5 MPa; the flux decreases with pressure beyond this point); "
        "flux continuation reached 0.2 um/s": "day 0: permeation: no steady state exists at 0.5 um/s",
        "day 4: permeation: the solver failed at 0.4858 um/s (target 0.5 um/s) although a steady state exists "
        "(pressure-controlled continuation reaches 0.5285 um/s): steady permeation: Newton failed (line_search)":
            "day 4: permeation: the solver failed at 0.4858 um/s although a steady state exists",
        "day 12, postgrowth: release: release (constraints removed by unloading their reactions): Newton failed "
        "(line_search) (worst element in layer 1 of 12, 1 = drain), min J/phi_s = 7.96 (reached 70.2% of the step)":
            "day 12, postgrowth: release: Newton failed, min J/phi_s = 7.96",
        "day 0: contact lost: the solid stress at the supply platen is +0.0031 MPa (tensile) at 13.8 % "
        "precompression; the disk would lift off": "day 0: contact lost: the solid stress at the supply platen is "
                                                   "+0.0031 MPa at 13.8 % precompression",
        "worker lost: KilledWorker: ('cgfem-s-case_0001', <WorkerState 'tcp://127.0.0.1:1', status: closed>)":
            "worker lost: KilledWorker",
    }
    for reason, short in cases.items():
        assert short_reason(reason) == short
    long = "day 1: " + " ".join(["word"] * 100)
    s = short_reason(long, limit=60)
    assert len(s) <= 64 and s.endswith(" word ...")


def test_a_study_counts_contact_lost_and_power_states_the_fractions(tmp_path):
    from cgfem.study.execute import progress_line

    study = {"name": "contact", "base": "base.yaml", "design": "grid",
             "vary": [{"key": "protocol.permeation.velocity_um_per_s", "values": [0.3, 0.5]}]}
    base = small_config({"protocol": {"growth": {"days": 1}, "precompression": {"height_mm": 0.29 * (1 - STRAIN)}},
                         "postgrowth": {"days": [1]}, **OFF}, n_thickness=3, n_radial=2, kind="axisymmetric")
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base.model_dump(mode="json")))
    path = tmp_path / "contact.yaml"
    path.write_text(yaml.safe_dump(study))
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["study", str(path), "--out", str(out), "--workers", "1"])
    assert res.exit_code == 0, res.output
    assert "done: 1 done, 0 no_steady_state, 1 contact_lost, 0 failed" in res.output
    assert re.search(r"case_0001 contact_lost in [\d.]+ s \(contact_lost: day 0: contact lost: the solid stress at "
                     r"the supply platen is \+[\d.e-]+ MPa at 12\.5 % precompression\) \| 2/2: 1 done, "
                     r"1 contact_lost, 0 failed", res.output), res.output
    t = pd.read_csv(out / "study.csv")
    cols = list(t.columns)
    assert cols[cols.index("status"):cols.index("status") + 4] == ["status", "reason", "contact_lost_day", "wall_s"]
    assert list(t["status"]) == ["done", "contact_lost"]
    assert t["contact_lost_day"].isna().iloc[0] and t["contact_lost_day"].iloc[1] == 0
    assert (out / "study.csv").read_text().splitlines()[1].split(",")[4] == ""   # empty unless contact_lost
    assert json.loads((out / "cases" / "case_0001" / "case.json").read_text())["contact_lost_day"] == 0
    # cgfem power: the done rows, and the fractions of every verdict
    t2 = t.copy()
    t2["status"] = ["done", "no_steady_state"]
    both = pd.concat([t, t2.iloc[[0]], t2.iloc[[1]]], ignore_index=True)
    both.to_csv(out / "study.csv", index=False)                  # 4 rows: 2 done, 1 contact_lost, 1 no_steady_state
    pw = CliRunner().invoke(cli, ["power", str(out), "--no-figures"])
    assert pw.exit_code == 0, pw.output
    assert (f"study A ({out}): 4 cases: 2 done (50.0 %), 1 no_steady_state (25.0 %), 1 contact_lost (25.0 %), "
            f"0 failed (0.0 %); power uses the 2 done") in pw.output
    doc = json.loads((out / "power.json").read_text())
    a = doc["studies"][0]
    assert (a["n_cases_total"], a["n_done"], a["n_contact_lost"], a["n_no_steady_state"], a["n_failed"]) == (4, 2, 1, 1, 0)
    assert (a["fraction_contact_lost"], a["fraction_no_steady_state"], a["fraction_failed"]) == (0.25, 0.25, 0.0)
    p = pd.read_csv(out / "power.csv")
    assert set(p["n_cases_a"]) == {2}
    info = {"status": "no_steady_state", "wall_s": 1.0,
            "reason": "day 2: permeation: no steady state exists at 5 um/s: the largest steady flux this specimen "
                      "carries is 0.2005 um/s (at a pressure drop of 0.7 MPa; the flux decreases)"}
    line = progress_line(3.0, "case_0007", info, 3, 5, {"done": 2, "no_steady_state": 1, "contact_lost": 0,
                                                        "failed": 0}, 4.0)
    assert line == ("[    3.0 s] case_0007 no_steady_state in 1.0 s (no_steady_state: day 2: permeation: no steady "
                    "state exists at 5 um/s) | 3/5: 2 done, 1 no_steady_state, 0 failed | ETA 4 s")
