"""The hostile study (configs/study_stress_shear.yaml: the shipped shear tissue with every spread
doubled), reduced: 20 draws on 2 Dask workers, and two cases of the shipped shear study whose flux
continuation used to stall although a steady state exists. Every case must end with a physical
verdict (done, no_steady_state, contact_lost), none failed."""

from pathlib import Path

import pandas as pd
import pytest

from cgfem.study.execute import run_study
from cgfem.study.spec import load_study

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
VERDICTS = {"done", "no_steady_state", "contact_lost"}
pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning",
                                        "ignore::pytest.PytestUnraisableExceptionWarning")


def test_twenty_hostile_draws_on_two_workers_have_no_failed_case(tmp_path):
    study = load_study(CONFIGS / "study_stress_shear.yaml", samples=20)
    assert study.spec.refine_on_capacity
    run = run_study(study, tmp_path / "hostile", workers=2, log=lambda msg: None)
    table = pd.read_csv(tmp_path / "hostile" / "study.csv")
    assert len(table) == 20 and run.failed == 0, table.loc[table.status == "failed", "reason"].tolist()
    assert set(table["status"]) <= VERDICTS
    assert (table["mesh_n_thickness"] % study.cases[0].cfg.postgrowth.n_slices == 0).all()
    nss = table[table.status == "no_steady_state"]
    assert nss["reason"].str.contains("converged").all()


@pytest.mark.parametrize("name", ["case_0069", "case_0175"])
def test_shipped_cases_whose_flux_continuation_stalled_are_not_failed(name):
    """Day 4 (case_0069) and day 0 (case_0175) of the shipped shear study stalled in the flux
    continuation of the model's Newton although the pressure-controlled branch passes the target;
    the confined column solves them. case_0175's day-0 steady state has a tensile supply-platen
    stress (a contact_lost verdict on day 0, with its day-0 row); case_0069 keeps contact."""
    import cgfem

    study = load_study(CONFIGS / "study_power_shear.yaml")
    case = next(c for c in study.cases if c.name == name)
    r = cgfem.evaluate(case.cfg, postgrowth=False)
    assert r.status in {"done", "contact_lost"}, r.reason
    assert 0 in r.days_completed and len(r.tables["daily"]) >= 1
    if r.status == "contact_lost":
        assert r.tables["daily"]["supply_stress_zz_MPa"].iloc[-1] > 0
    else:
        assert (r.tables["daily"]["supply_stress_zz_MPa"] <= 0).all()
