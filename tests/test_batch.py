"""sumo-pf batch/report: study validation, Dask runs equal local runs, resume, failures."""

from __future__ import annotations

import dataclasses
import os

import pytest

from sumo_pf.study import batch
from sumo_pf.study.batch import StudyError, expand_study, load_results, load_study, parse_study, run_study
from sumo_pf.study.report import report

STUDY = """
name = "tiny"
maps = ["roundabout"]
controllers = ["offset", "stanley"]
seeds = [42]
[grid]
k1 = [-0.8, -1.5]
[settings]
step_length = 0.1
end = 80
"""

METRICS = ["rms_e", "max_abs_e", "p95_abs_e", "max_abs_jerk", "max_gamma_rate", "distance", "end_time"]


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
    yield c
    c.close()


@pytest.fixture(scope="module")
def finished(tmp_path_factory, cluster):
    d = tmp_path_factory.mktemp("study")
    (d / "tiny.toml").write_text(STUDY)
    study = load_study(d / "tiny.toml")
    res = run_study(study, d / "out", scheduler=cluster.scheduler_address, progress=False)
    return study, d / "out", res


def test_batch_on_dask_equals_runs_one_by_one(finished):
    study, out, res = finished
    assert res.total == 4 and len(res.executed) == 4 and not res.failed
    df = load_results(out).set_index("run_id")
    assert (df.status == "ok").all() and df.completed.all()
    # every run ran in one of the cluster's worker processes, none in this test process
    pids = {int(w.rsplit(":", 1)[1]) for w in df.worker}
    assert os.getpid() not in pids and 1 <= len(pids) <= 2
    for spec in expand_study(study, out):
        local = batch.simulate(spec).iloc[0]
        got = df.loc[spec.run_id]
        for m in METRICS:
            assert got[m] == pytest.approx(local[m], rel=0, abs=1e-9), m
        assert got.k1 == spec.param("k1") and got.controller == spec.controller
    assert (df[df.controller == "offset"].rms_e < 0.1).all()


def test_resume_runs_only_the_missing_run(finished, capsys):
    study, out, _ = finished
    ids = sorted(p.name.split("=")[1] for p in (out / "results").iterdir())
    os.remove(out / "results" / f"run_id={ids[1]}" / "part.parquet")
    res = run_study(study, out, inline=True, progress=False)
    assert res.executed == [ids[1]] and len(res.skipped) == 3
    assert len(load_results(out)) == 4
    rep = report(out)
    assert {"summary", "per_controller", "failures"} <= set(rep.tables)
    assert (out / "report" / "summary.csv").exists() and (out / "report" / "stability_offset.png").exists()
    assert len(rep.tables["summary"]) == 4 and rep.tables["summary"].completion_rate.eq(1).all()


def test_failing_runs_are_recorded_and_others_kept(tmp_path, cluster):
    (tmp_path / "f.toml").write_text("""
name = "fails"
maps = ["roundabout", "does/not/exist.sumocfg", {path = "roundabout", name = "ghost", egos = ["nobody"]}]
controllers = ["offset"]
[settings]
end = 25
""")
    res = run_study(load_study(tmp_path / "f.toml"), tmp_path / "out", scheduler=cluster.scheduler_address,
                    progress=False)
    assert len(res.executed) == 3 and len(res.failed) == 2
    df = load_results(tmp_path / "out").set_index("map")
    assert df.loc["roundabout", "status"] == "ok"
    assert "exist.sumocfg" in df.loc["exist", "error"] and df.loc["exist", "status"] == "failed"
    assert "never departed" in df.loc["ghost", "error"]
    # re-running skips failed runs unless asked
    again = run_study(load_study(tmp_path / "f.toml"), tmp_path / "out", inline=True, progress=False)
    assert not again.executed


def test_dead_worker_is_recorded_as_failed(tmp_path, monkeypatch):
    def die(spec, results_dir):  # stands in for a segfault inside SUMO
        os._exit(3)

    monkeypatch.setattr(batch, "execute_run", die)
    study = parse_study({"maps": ["roundabout"], "controllers": ["offset"]}, "t.toml", str(tmp_path))
    res = run_study(study, tmp_path / "out", n_workers=1, progress=False)
    assert len(res.failed) == 1 and "worker process died" in res.failed[0][1]
    df = load_results(tmp_path / "out")
    assert df.status.tolist() == ["failed"]


@pytest.mark.parametrize("data, match", [
    ({"maps": ["urban"], "contollers": ["offset"]}, "unknown key.*'contollers'"),
    ({"maps": ["urban"], "grid": {"k3": [1]}}, r"\[grid\].*'k3'"),
    ({"maps": ["urban"], "settings": {"stepsize": 0.1}}, r"\[settings\].*'stepsize'"),
    ({"maps": ["urban"], "controllers": ["lqr"]}, "unknown controller 'lqr'"),
    ({"maps": []}, "maps must be a non-empty list"),
    ({"maps": ["urban"], "grid": {"k1": [0.0]}}, "k1 = 0"),
    ({"maps": ["urban"], "grid": {"k2": ["x"]}}, "grid.k2: expected a finite number"),
    ({"maps": [{"path": "urban", "egoz": ["a"]}]}, r"maps\[0\].*'egoz'"),
    ({"maps": ["urban"], "settings": {"write_back": "fast"}}, "settings.write_back: must be one of auto, route"),
])
def test_study_validation_names_the_key(data, match):
    with pytest.raises(StudyError, match=match):
        parse_study(data, "s.toml")


def test_yaml_study_and_grid_expansion(tmp_path):
    (tmp_path / "s.yaml").write_text("maps: [urban, roundabout]\ncontrollers: [offset, linear]\nseeds: [1, 2]\n"
                                     "grid:\n  k2: [0.02, 0.05, 0.1]\n  speed: 8\n")
    st = load_study(tmp_path / "s.yaml")
    with pytest.raises(dataclasses.FrozenInstanceError):
        st.name = "changed"  # a validated study cannot be altered afterwards
    specs = expand_study(st, tmp_path)
    assert len(specs) == 2 * 2 * 2 * 3 and len({s.run_id for s in specs}) == len(specs)
    assert all(s.longitudinal == "constant" and s.param("speed") == 8 for s in specs)
    assert all(s.write_back == "auto" for s in specs)
    # a non-default write-back is a different run (its own id), the default keeps its ids
    (tmp_path / "r.yaml").write_text((tmp_path / "s.yaml").read_text() + "settings:\n  write_back: route\n")
    specs_r = expand_study(load_study(tmp_path / "r.yaml"), tmp_path)
    assert all(s.write_back == "route" for s in specs_r)
    assert not {s.run_id for s in specs_r} & {s.run_id for s in specs}
    with pytest.raises(StudyError, match="not valid TOML"):
        (tmp_path / "b.toml").write_text("maps = [")
        load_study(tmp_path / "b.toml")


def test_report_aggregates_are_the_group_statistics():
    """median/mean/max per map x controller (x swept k1); a failed run counts as failed and as not completed."""
    import numpy as np
    import pandas as pd

    from sumo_pf.study.report import aggregate

    rows = []
    rms = {("a", "offset", -0.8): [0.01, 0.03, 0.05], ("a", "offset", -1.5): [0.02, 0.04, np.nan],
           ("a", "stanley", -0.8): [0.2, 0.4, 0.9], ("a", "stanley", -1.5): [0.1, 0.3, 0.5]}
    n = 0
    for (m, c, k1), vals in rms.items():
        for i, v in enumerate(vals):
            failed = np.isnan(v)
            rows.append(dict(run_id=f"r{n}", status="failed" if failed else "ok", error="boom" if failed else "",
                             map=m, route_id=f"q{i}", controller=c, seed=1, k1=k1, k2=0.02,
                             rms_e=v, max_abs_e=3 * v, p95_abs_e=2 * v, rms_lane_lat=v,
                             max_abs_a_lat_filtered=10 * v, max_abs_jerk=100 * v,
                             completed=not failed and i != 1))
            n += 1
    t = aggregate(pd.DataFrame(rows))
    s = t["summary"].set_index(["map", "controller", "k1"])
    assert list(s.index.names) == ["map", "controller", "k1"]  # k1 is swept, k2 is not
    r = s.loc[("a", "offset", -0.8)]
    assert r.runs == 3 and r.failed == 0
    assert r.median_rms_e == pytest.approx(0.03) and r.mean_rms_e == pytest.approx(0.03)
    assert r.max_rms_e == pytest.approx(0.05) and r.max_abs_e == pytest.approx(0.15)
    assert r.median_p95_abs_e == pytest.approx(0.06) and r.max_jerk == pytest.approx(5.0)
    assert r.completion_rate == pytest.approx(2 / 3)
    r = s.loc[("a", "offset", -1.5)]
    assert r.failed == 1 and r.median_rms_e == pytest.approx(0.03) and r.completion_rate == pytest.approx(1 / 3)
    pc = t["per_controller"].set_index(["map", "controller"])
    r = pc.loc[("a", "stanley")]
    assert r.runs == 6 and r.median_rms_e == pytest.approx(0.35) and r.max_rms_e == pytest.approx(0.9)
    assert r.mean_rms_e == pytest.approx(np.mean([0.2, 0.4, 0.9, 0.1, 0.3, 0.5]))
    assert r.completion_rate == pytest.approx(4 / 6)
    assert t["failures"].run_id.tolist() == ["r5"]


def test_sumo_warnings_are_counted_not_printed(tmp_path, capfd):
    """A run's SUMO warnings go to its message log and are counted by kind (issue 10 item 5;
    the batch ran SUMO with --no-warnings, which dropped them uncounted): here SUMO is told to
    see a collision wherever a gap is below 50 x minGap, and each of them is in the tally, none
    on the terminal."""
    from sumo_pf.sumo.safety import WarningTally

    study = parse_study({"name": "warn", "maps": ["roundabout"], "controllers": ["offset"], "seeds": [42],
                         "settings": {"step_length": 0.1, "end": 60}})
    (spec,) = expand_study(study, tmp_path)
    spec = dataclasses.replace(spec, sumo_args=(*spec.sumo_args, "--collision.action", "warn",
                                                "--collision.mingap-factor", "50"))
    tally = WarningTally()
    batch.simulate(spec, warn=lambda m: None, tally=tally)
    assert tally.counts.get("collision", 0) > 0, tally.counts
    assert "collision with vehicle" in tally.worst["collision"][1]
    assert "Warning:" not in capfd.readouterr().err
    out = batch.execute_run(spec, str(tmp_path / "results"))
    assert out["sumo_warnings"]["collision"][0] == tally.counts["collision"]
