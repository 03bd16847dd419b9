"""The command line end to end: outputs, figures, JSON, egos chosen the SUMO way."""

import json

import pandas as pd
import pyarrow.parquet as pq
import pytest

from sumo_pf.app.cli import main
from sumo_pf.log import CORE_COLUMNS, SUMO_COLUMNS
from sumo_pf.sumo.scenario import bundled_networks_dir


def test_analyze_json_has_the_promised_keys(capsys):
    assert main(["analyze", "--json", "--kappa0", "0.005"]) == 0
    res = json.loads(capsys.readouterr().out)
    for key in ("eigenvalues", "stable", "conditions", "M_max", "omega_m", "k1_recommended"):
        assert key in res
    assert res["stable"] is True
    assert all(len(ev) == 2 for ev in res["eigenvalues"])
    assert res["k1_recommended"] == pytest.approx(-2.57 / 2.0)


def test_analyze_plot(tmp_path, capsys):
    png = tmp_path / "region.png"
    assert main(["analyze", "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000


def test_paper_log_and_figure(tmp_path, capsys):
    out, png = tmp_path / "v.parquet", tmp_path / "v.png"
    assert main(["paper", "varying", "--compare", "--duration", "10", "--dt", "0.05",
                 "--out", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "sensor ignored (rear-axle)" in text and "sensor considered (offset)" in text
    table = pq.read_table(out)
    assert tuple(table.column_names) == CORE_COLUMNS
    meta = table.schema.metadata
    assert b"sumo_pf.version" in meta and b"sumo_pf.params" in meta
    df = table.to_pandas()
    assert set(df.veh_id) == {"rear-axle", "offset"} and len(df) == 2 * 201
    assert df.e.iloc[0] == pytest.approx(-10.0)
    assert png.stat().st_size > 20_000


@pytest.mark.sumo
def test_egos_and_parameters_from_route_file_params(tmp_path, capsys):
    routes = tmp_path / "r.rou.xml"
    routes.write_text("""<routes>
<vType id="gps_car" vClass="passenger" length="4.6" speedDev="0">
  <param key="sumo_pf.controller" value="linear"/><param key="sumo_pf.d" value="1.0"/>
</vType>
<vType id="plain" vClass="passenger" length="4.5" speedDev="0"/>
<vehicle id="a" type="gps_car" depart="0" departLane="3" departSpeed="15"><route edges="path"/></vehicle>
<vehicle id="b" type="plain" depart="0" departLane="1" departSpeed="15"><route edges="path"/></vehicle>
<vehicle id="c" type="plain" depart="1" departLane="2" departSpeed="15"><route edges="path"/>
  <param key="sumo_pf.controller" value="stanley"/></vehicle>
</routes>""")
    out = tmp_path / "log.csv"
    code = main(["run", "--net", str(bundled_networks_dir() / "paper" / "straight.net.xml"),
                 "--routes", str(routes), "--step-length", "0.1", "--end", "20", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0
    df = pd.read_csv(out)
    assert tuple(df.columns) == SUMO_COLUMNS
    assert set(df.veh_id) == {"a", "c"}  # b has no sumo_pf param: SUMO drives it
    lines = {ln.split()[0]: ln for ln in text.splitlines() if ln.split() and ln.split()[0] in ("a", "c")}
    assert "linear" in lines["a"] and "stanley" in lines["c"]
    meta = json.loads((tmp_path / "log.csv.meta.json").read_text())
    assert "network.sha256" in meta and meta["sumo.version"] == _sumo_binary_version()


def _sumo_binary_version() -> str:
    """What the SUMO binary itself says ("Eclipse SUMO sumo 1.28.0")."""
    import subprocess

    from sumo_pf.sumo.backend import sumo_binary

    first = subprocess.run([sumo_binary(), "--version"], capture_output=True, text=True, check=True).stdout
    return first.splitlines()[0].split()[-1]
