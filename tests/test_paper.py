"""A CI-sized `cgfem paper`: the pipeline runs, REPORT.md has every row, and the paper's
qualitative findings (orderings and signs) hold. No paper number is an expected value here."""

import pandas as pd
import pytest

from cgfem.paper import run_paper
from cgfem.report import ROWS, Runs, measures


@pytest.fixture(scope="module")
def paper_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("paper")
    runs = run_paper(root, quick=True, figures=False, only=["day0", "permeation", "shear"],
                     log=lambda *a: None, days=4,
                     mesh={"kind": "axisymmetric", "n_thickness": 12, "n_radial": 13})
    return root, runs


def test_pipeline_runs_and_writes_the_report(paper_root):
    root, runs = paper_root
    assert [r.status for r in runs] == ["done", "done", "done"]
    text = (root / "REPORT.md").read_text()
    table = [l for l in text.splitlines() if l.startswith("| ") and "---" not in l][1:]
    assert len(table) == len(ROWS) + len(runs) + 1      # + the run table and its header
    for label, *_ in ROWS[:3]:
        assert label.split(",")[0] in text
    assert (root / "permeation" / "tables" / "capacity.csv").exists()


def test_qualitative_findings(paper_root):
    root, _ = paper_root
    m = measures(Runs(root), "", D=4)
    assert m["contact_shear"] and m["contact_permeation"]      # supply face stays on the platen
    assert m["rows_adjacent_drain"] and m["rows0"] >= 1        # the shear trigger zone starts at the drain
    assert m["drain_highest"]                                  # D slice stiffest after shear growth
    minima, cases = map(int, m["ha_min30"].split(" of "))
    assert cases > 0 and minima == cases                       # stress softening: minimum H_A at 30 %
    assert m["k0_ratio_perm"] < 1 and m["k0_ratio_shear"] < 1  # deposited mass lowers k0
    assert m["dh_perm"] > m["dh_shear"] > 0 and m["dd_perm"] > m["dd_shear"] > 0
    assert m["lift_shear"] > 0                                 # edges curve toward the supply side
    assert abs(m["lift_perm"]) < 1e-3                          # homogeneous growth stays flat
    assert m["gag_per_wwi_perm"] > m["gag_per_wwi_shear"] > m["col_per_wwi_shear"] > 0
    assert m["col_per_wwf_perm"] < 0                           # COL concentration falls
    assert m["DS_gag_per_wwi"] > 0                             # more GAG in the drain slice
    daily = pd.read_csv(root / "shear" / "tables" / "daily.csv")
    assert (daily["pressure_drop_MPa"].diff().dropna() > 0).all()   # rising pressure drop


def test_round_off_zero_is_printed_as_zero():
    """The homogeneous specimen's edge lift is zero by symmetry; its round-off (1e-14 um, either
    sign from run to run) prints as 0 so the REPORT table does not change with the last bits, and a
    real lift still prints its value."""
    from cgfem.report import _fmt

    assert _fmt(-1.288e-14, key="lift_perm") == _fmt(1.1e-15, key="lift_perm") == "0 (below 1e-09: round-off)"
    assert _fmt(2.5e-3, key="lift_perm") == "0.0025" and _fmt(45.9, key="lift_shear") == "45.9"
