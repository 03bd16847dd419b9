"""The command line end to end: outputs, figures, JSON, egos chosen the SUMO way."""

import json

import numpy as np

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
    assert capsys.readouterr().out.strip().splitlines()[-1] == f"figure: {png}"
    import matplotlib.image

    assert matplotlib.image.imread(png).shape[:2] == (660, 770)  # 7 x 6 in at 110 dpi


def test_stability_figure_draws_the_routh_hurwitz_boundary(tmp_path):
    """Every vertex of a drawn boundary lies where the linearised loop changes stability:
    within two grid cells there are stable and unstable gains (stable_mask, eq. stab_cond_nec_suff)."""
    import numpy as np

    from sumo_pf.study.plots import plot_stability_region
    from sumo_pf.core.params import Vehicle
    from sumo_pf.core.stability import stable_mask

    veh = Vehicle()
    drawn = plot_stability_region(veh, 20.0, 0.0, str(tmp_path / "r.png"), marks=[("gains", -0.8, 0.02)])
    ax = drawn["axes"]
    assert ax.get_xlabel() == "k1 [-]" and ax.get_ylabel() == "k2 [1/m]"
    assert ax.get_title().startswith("Stable gains (l=2.57 m, d=2 m)")
    assert set(drawn["boundaries"]) == {0.0, veh.kappa_bar / 2, veh.kappa_bar}
    h1, h2 = 8.0 / 400, 3.0 / 400  # grid spacing of k1 in [-4, 4], k2 in [-1.5, 1.5]
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    for k0, paths in drawn["boundaries"].items():
        v = np.vstack(paths)
        assert len(v) > 50
        k1 = v[:, :1] + 2 * h1 * np.cos(ang)
        k2 = v[:, 1:] + 2 * h2 * np.sin(ang)
        m = stable_mask(k1, k2, k0, veh)
        assert np.all(m.any(axis=1) & (~m).any(axis=1)), k0


def test_analyze_prints_plain_numbers_with_units(capsys):
    from sumo_pf.core.params import Gains, Vehicle
    from sumo_pf.core.stability import eigenvalues

    assert main(["analyze"]) == 0
    text = capsys.readouterr().out
    ev = sorted(eigenvalues(Gains(), 0.0, Vehicle(), 20.0), key=lambda z: z.real)
    assert np.all(np.abs(np.imag(ev)) < 1e-12)  # two real eigenvalues on a straight
    assert f"eigenvalues [1/s]: {ev[0].real:.4g}, {ev[1].real:.4g}\n" in text and "+0j" not in text
    assert f"|kappa0| <= {Vehicle().kappa_bar:.4g} 1/m: yes" in text
    assert main(["analyze", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["gamma_max_deg"] == 30.0


def test_paper_table_prints_round_off_as_a_bound(capsys):
    assert main(["paper", "straight", "--duration", "200"]) == 0
    row = capsys.readouterr().out.strip().splitlines()[-1].split()
    assert row[0] == "offset" and row[3:5] == ["<", "1e-12"]  # final |e| ~1e-134 m: converged


def test_paper_log_and_figure(tmp_path, capsys):
    out, png = tmp_path / "v.parquet", tmp_path / "v.png"
    assert main(["paper", "varying", "--compare", "--duration", "10", "--dt", "0.05",
                 "--out", str(out), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "sensor ignored (rear-axle)" in text and "sensor considered (offset)" in text
    table = pq.read_table(out)
    assert tuple(table.column_names) == CORE_COLUMNS + ("case", "controller")
    meta = table.schema.metadata
    assert b"sumo_pf.version" in meta
    params = json.loads(meta[b"sumo_pf.params"])  # JSON values, not Python reprs
    assert params["gains"] == {"k1": -0.8, "k2": 0.02} and params["vehicle"]["d"] == 2.0
    assert params["dt"] == 0.05 and params["scenario_params"]["rho"] == 200.0
    df = table.to_pandas()
    assert set(df.veh_id) == {"ego"} and set(df.controller) == {"rear-axle", "offset"} and len(df) == 2 * 201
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
