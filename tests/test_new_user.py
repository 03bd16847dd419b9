"""What a new user hits (issue 15 item 3): bad selectors and output paths are one-line errors."""

import pytest

from sumo_pf.app.cli import main


@pytest.mark.sumo
def test_ego_type_that_matches_nothing_names_the_vtypes(capsys):
    assert main(["run", "roundabout", "--ego-type", "nosuchtype", "--step-length", "0.1", "--end", "30"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == ("sumo-pf run: error: --ego-type nosuchtype: no such vType in this scenario; "
                   "its vTypes are car, ego_car")


@pytest.mark.parametrize("argv", [["run", "urban"], ["paper", "circle"], ["analyze"]])
def test_figure_path_is_checked_before_any_work(argv, capsys, tmp_path):
    bad = str(tmp_path / "nodir" / "x.png")
    assert main([*argv, "--plot", bad]) == 2
    assert capsys.readouterr().err.strip() == (f"sumo-pf {argv[0]}: error: --plot {bad}: folder "
                                               f"{tmp_path / 'nodir'} does not exist (create it first)")
    assert main([*argv, "--plot", str(tmp_path / "x.txt")]) == 2
    assert "use a .png, .pdf, .svg file name" in capsys.readouterr().err


@pytest.mark.sumo
def test_config_end_time_stops_the_run_and_the_command_line_wins(tmp_path, capsys):
    from sumo_pf.sumo.scenario import bundled_networks_dir

    paper = bundled_networks_dir() / "paper"
    cfg = tmp_path / "ring.sumocfg"
    cfg.write_text(f"""<configuration><input><net-file value="{paper / 'circle.net.xml'}"/>
<route-files value="{paper / 'circle.rou.xml'}"/></input>
<time><begin value="0"/><end value="20"/><step-length value="0.1"/></time></configuration>""")
    assert main(["run", str(cfg)]) == 0  # the ego's 12 quarter circles take 377 s: the config's end stops it
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith("200 steps of 0.1 s, 20.00 s simulated"), last
    assert main(["run", str(cfg), "--end", "7.5"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith("75 steps of 0.1 s, 7.50 s simulated"), last


def test_printed_study_tables_carry_units():
    import pandas as pd

    from sumo_pf.app.commands_study import with_units

    t = with_units(pd.DataFrame(columns=["net", "controller", "runs", "median_rms_e", "max_abs_e", "max_a_lat",
                                         "max_abs_jerk", "completion_rate", "k2"]))
    assert list(t.columns) == ["net", "controller", "runs", "median_rms_e [m]", "max_abs_e [m]",
                               "max_a_lat [m/s2]", "max_abs_jerk [m/s3]", "completion_rate [0-1]", "k2 [1/m]"]
