"""Bad input: one-line errors naming the culprit and the fix, exit code 2, no traceback."""

import pytest

from sumo_pf.app.cli import main


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("argv, needle", [
    (["paper", "circle", "--l", "-1"], "wheelbase l must be > 0"),
    (["paper", "circle", "--gamma-max", "95"], "gamma_max must be in (0, 90) deg"),
    (["paper", "circle", "--a-lat-max", "0"], "a_lat_max must be > 0"),
    (["paper", "circle", "--dt", "-0.1"], "--dt must be > 0"),
    (["paper", "circle", "--speed", "0"], "speed must be > 0"),
    (["paper", "circle", "--k1", "0"], "k1 = 0 switches the feedback off"),
    (["paper", "circle", "--out", "/nonexistent-dir/x.csv"], "does not exist"),
    (["paper", "circle", "--out", "x.txt"], "use a .csv or .parquet"),
    (["analyze", "--kappa0", "1"], "exceeds what the vehicle can follow"),
    (["run", "no_such_file.sumocfg"], "does not exist"),
    (["run", "no_such_bundled_map"], "choose one of"),
    (["run", "urban", "--speed", "-1"], "must be > 0 m/s"),
    (["run", "urban", "--longitudinal", "constant"], "needs --speed"),
    (["run", "--routes", "x.rou.xml"], "--routes needs --net"),
])
def test_bad_input_is_one_line_error(capsys, argv, needle):
    code, out, err = _run(capsys, *argv)
    assert code == 2
    assert needle in err, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err


def test_non_numeric_option_is_rejected_by_the_parser(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["paper", "circle", "--k1", "abc"])
    assert exc.value.code == 2
    assert "invalid float value: 'abc'" in capsys.readouterr().err


def test_unstable_gains_warn_with_condition_and_suggestion(capsys):
    code, out, err = _run(capsys, "paper", "straight", "--k2", "-0.6", "--duration", "1")
    assert code == 0
    assert "stab_cond_nec_suff" in err and "Try k1=" in err


def test_debug_shows_the_traceback():
    from sumo_pf.core.params import ParameterError

    with pytest.raises(ParameterError):
        main(["paper", "circle", "--l", "-1", "--debug"])


def test_malformed_network_named(tmp_path, capsys):
    net = tmp_path / "bad.net.xml"
    net.write_text("<net><edge id='a'>")
    routes = tmp_path / "r.rou.xml"
    routes.write_text("<routes/>")
    code, out, err = _run(capsys, "run", "--net", str(net), "--routes", str(routes))
    assert code == 2 and "bad.net.xml" in err and "cannot read network" in err


@pytest.mark.sumo
def test_unknown_ego_named_after_the_run(capsys):
    code, out, err = _run(capsys, "run", "urban", "--ego", "nosuch", "--end", "5", "--no-param-egos")
    assert code == 2 and "nosuch" in err and "never departed" in err
