"""`cgfem design`: bisection over full runs (evaluated in memory) brackets the switch between feasible and
infeasible."""

import pandas as pd
from click.testing import CliRunner

from cgfem import design
from cgfem_cli.main import cli
from support import small_config

TINY = {"protocol": {"growth": {"days": 1, "trigger": {"kind": "tresca"}}},
        "output": {"vtu": False, "figures": False}}


def test_min_precompression_brackets_platen_contact(tmp_path):
    cfg = small_config(TINY, n_thickness=6, n_radial=2)
    best, trials = design.min_precompression(cfg, tmp_path, strain_hi=0.2, tol=0.01)
    assert best is not None and 0.0 < best <= 0.2
    lost = sorted(t.value for t in trials if not t.feasible and t.days_completed == 2)
    assert lost and max(lost) < best                   # contact lost below the answer ...
    assert best - max(lost) <= 0.01 + 1e-12            # ... bracketed to the tolerance
    for t in trials:                                   # feasible = compressive platen stress every day
        assert t.feasible == (t.days_completed == 2 and t.max_supply_stress_zz_MPa < 0)
    assert list(tmp_path.iterdir()) == []              # trials run in memory: no trial folder


def test_max_velocity_cli_writes_the_table(tmp_path):
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text("name: tiny\nmesh: {n_thickness: 3, n_radial: 2}\n"
                        "protocol: {growth: {days: 1}}\noutput: {vtu: false, figures: false}\n")
    out = tmp_path / "dz"
    res = CliRunner().invoke(cli, ["design", "max-velocity", str(cfg_file), "--out", str(out),
                                   "--tol", "0.1", "--max-velocity", "1.5"])
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "design_max_velocity.csv")
    assert {"velocity_um_per_s", "feasible", "days_completed"} <= set(table.columns)
    ok, bad = table[table.feasible], table[~table.feasible]
    assert len(ok) and len(bad) and ok.velocity_um_per_s.max() < bad.velocity_um_per_s.min()
    assert "result: velocity_um_per_s =" in res.output
    assert sorted(p.name for p in out.iterdir() if p.name != ".cgfem.lock") == \
        ["config.resolved.yaml", "design_max_velocity.csv"]


def test_fast_design_takes_the_same_decisions_as_the_quarter_disk(tmp_path):
    """The searches run confined protocols, where the axisymmetric model is exact: every trial is
    judged the same and the answer is the same (`cgfem design ... --fast`)."""
    runs = {}
    for kind in ("quarter_disk", "axisymmetric"):
        cfg = small_config(TINY, n_thickness=6, n_radial=2, kind=kind)
        runs[kind] = design.min_precompression(cfg, tmp_path / kind, strain_hi=0.2, tol=0.02)
    (b3, t3), (ba, ta) = runs["quarter_disk"], runs["axisymmetric"]
    assert ba == b3
    assert [(t.value, t.feasible, t.days_completed) for t in ta] == \
           [(t.value, t.feasible, t.days_completed) for t in t3]
    for a, b in zip(ta, t3):
        assert abs(a.max_supply_stress_zz_MPa - b.max_supply_stress_zz_MPa) <= 1e-6 * abs(b.max_supply_stress_zz_MPa)


def test_design_fast_flag_runs_axisymmetric(tmp_path):
    cfg_file = tmp_path / "c.yaml"
    cfg_file.write_text("name: tiny\nmesh: {n_thickness: 6, n_radial: 4}\n"
                        "protocol: {growth: {days: 1}}\noutput: {vtu: false, figures: false}\n")
    out = tmp_path / "dz"
    res = CliRunner().invoke(cli, ["design", "max-velocity", str(cfg_file), "--out", str(out),
                                   "--tol", "0.2", "--max-velocity", "1.5", "--fast"])
    assert res.exit_code == 0, res.output
    assert "kind: axisymmetric" in (out / "config.resolved.yaml").read_text()


def test_a_trial_stopped_by_a_mesh_verdict_is_rerun_when_refining():
    """k0 = 1e-15 m^2/(Pa s) at 0.5 um/s on day 0: 12 layers cannot carry the flux, the disk can
    (the verdict `mesh`, tests/test_confined.py). A design trial judges the disk, not its mesh,
    when the study refines on capacity (`refine`): it reruns at the named n_thickness."""
    from cgfem.design import _run_trial, _steady_every_day

    cfg = small_config({"material": {"permeability": {"k0_m2_per_Pa_s": 1.0e-15}},
                        "protocol": {"growth": {"days": 0}}, "postgrowth": {"days": []},
                        "output": {"vtu": False, "figures": False}},
                       kind="axisymmetric", n_thickness=12, n_radial=3)
    plain = _run_trial(cfg, {}, 0, 0.5, _steady_every_day)
    assert not plain.feasible and "mesh:" in plain.reason and "n_thickness = 24" in plain.reason
    fine = _run_trial(cfg, {}, 0, 0.5, _steady_every_day, refine=True)
    assert fine.feasible and fine.reason == "" and fine.days_completed == 1
