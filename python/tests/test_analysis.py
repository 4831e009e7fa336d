"""calibrate, diagnose and survey return the data the CLI writes as JSON,
on the 4-minute fixture (about 40 s for the module, most of it the CLI's
and the package's surveys)."""

import json

import pytest

import crossride
from conftest import DAY4, DAY4_CATALOG


@pytest.fixture(scope="module")
def cal_cli(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("cal") / "calibration.json"
    cli.ok("calibrate", DAY4, "--catalog", DAY4_CATALOG, "--out", out)
    return out, json.loads(out.read_text())


def test_calibrate_is_the_clis_calibration_json(cal_cli):
    got = crossride.calibrate(str(DAY4), str(DAY4_CATALOG))
    assert got == cal_cli[1]
    assert got["vehicle"] and got["roughness"]


def test_calibrate_options_reach_the_library(cli, tmp_path):
    out = tmp_path / "c.json"
    cli.ok("calibrate", DAY4, "--catalog", DAY4_CATALOG, "--out", out,
           "--free", "K1,c1,K2", "--runs", "8", "--bootstrap", "20", "--seed", "7")
    got = crossride.calibrate(crossride.read_capture(str(DAY4)), DAY4_CATALOG,
                              free=["K1", "c1", "K2"], runs=8, bootstrap=20, seed=7)
    assert got == json.loads(out.read_text())
    assert [n for n, e in got["vehicle"].items() if e["free"]] != []


def test_diagnose_with_a_calibration_path_or_dict(cli, cal_cli):
    path, cal = cal_cli
    want = cli.json("diagnose", DAY4, "--catalog", DAY4_CATALOG, "--calibration", path, "--json")
    assert crossride.diagnose(str(DAY4), str(DAY4_CATALOG), calibration=str(path)) == want
    assert crossride.diagnose(str(DAY4), str(DAY4_CATALOG), calibration=cal) == want
    assert want["cause"] in {c["cause"] for c in want["candidates"]} | {"none"}


def test_survey_is_the_clis_report_json(cli, tmp_path):
    out = tmp_path / "report"
    cli.ok("survey", DAY4, "--catalog", DAY4_CATALOG, "--out", out, "--runs", "20", "--quiet")
    want = json.loads((out / "report.json").read_text())
    got = crossride.survey(str(DAY4), str(DAY4_CATALOG), runs=20)
    # the stages' wall-clock times differ from run to run; nothing else may
    assert set(got.pop("timings_s")) == set(want.pop("timings_s"))
    assert got == want
    assert got["format"] == "crossride survey report v1"
    assert len(got["passes"]) == 11 and got["crossings"]


def test_a_survey_of_nothing_readable_is_partial_not_an_error(cli, tmp_path):
    missing = str(tmp_path / "nowhere.mcap")
    out = tmp_path / "report"
    r = cli.run("survey", missing, "--catalog", DAY4_CATALOG, "--out", out, "--runs", "4", "--quiet")
    assert r.returncode == 3, r.stderr  # the CLI's partial result
    want = json.loads((out / "report.json").read_text())
    with pytest.warns(crossride.CrossrideWarning, match="partial survey"):
        got = crossride.survey(missing, DAY4_CATALOG, runs=4)
    assert set(got.pop("timings_s")) == set(want.pop("timings_s"))
    assert got == want and got["complete"] is False
    assert got["captures"][0]["read"] is False and "nowhere.mcap" in got["captures"][0]["error"]
