"""read_capture: arrays, units, gaps, metadata, fixes and the damage ledger,
against the CLI's `info` and `gps`, the fixture's truth and the documented
volts-to-m/s² rule."""

import shutil

import numpy as np
import pytest

import crossride
from conftest import DAY, DAY4, DAY4_CATALOG

G = 9.80665  # m/s², the capture format's standard gravity


def test_csv_pair_arrays_match_info_and_truth(cli, truth4):
    cap = crossride.read_capture(str(DAY4))
    info = cli.json("info", DAY4, "--json")
    assert cap.samples == info["samples"] == truth4["samples"]
    for a in (cap.t_s, cap.seat, cap.floor):
        assert isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (info["samples"],)
    assert cap.rate_hz == info["sample_rate_hz"] == truth4["sensors"]["sample_rate_hz"]
    # one block, sample i at i / rate
    assert cap.segments == [(0, cap.samples)]
    np.testing.assert_allclose(np.diff(cap.t_s), 1.0 / cap.rate_hz, rtol=1e-9)
    # the static level info reports is the median of the same m/s² series
    levels = {c["name"]: c["static_level_mps2"] for c in info["channels"]}
    assert np.median(cap.seat) == pytest.approx(levels["seat"], rel=1e-12)
    assert np.median(cap.floor) == pytest.approx(levels["floor"], rel=1e-12)
    assert cap.info == info


def test_mps2_is_the_documented_conversion_of_the_stored_volts(truth4):
    # capture-format: a = (v - zero_g_v) / (sensitivity_mv_per_g / 1000) * g,
    # with the truth's sensor constants, on the CSV's own text
    volts = np.loadtxt(f"{DAY4}.accel.csv", delimiter=",", comments="#", skiprows=8, max_rows=5000)
    cap = crossride.read_capture(f"{DAY4}.accel.csv")
    for col, name in ((1, "seat"), (2, "floor")):
        s = truth4["sensors"][name]
        want = (volts[:, col] - s["zero_g_v"]) / (s["sensitivity_mv_per_g"] / 1000.0) * G
        np.testing.assert_allclose(getattr(cap, name)[:5000], want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cap.t_s[:5000], volts[:, 0], atol=1e-9)
    assert cap.metadata["sensors"]["seat"]["sensitivity_mv_per_g"] == truth4["sensors"]["seat"]["sensitivity_mv_per_g"]
    assert cap.metadata["driver_mass_kg"] == 80.0
    assert cap.metadata["curb_weight_kg"] is None  # the bundled car was not weighed
    assert cap.metadata["logger_start_utc"] == truth4["clock"]["logger_start_utc_header"]


def test_mcap_holds_the_csv_pairs_first_four_minutes(cli):
    # fixtures/README.md: the CSV pair is the MCAP's first 4 minutes,
    # identical samples
    day, day4 = crossride.read_capture(str(DAY)), crossride.read_capture(str(DAY4))
    assert day.samples == cli.json("info", DAY, "--json")["samples"]
    n = day4.samples
    np.testing.assert_array_equal(day.seat[:n], day4.seat)
    np.testing.assert_array_equal(day.floor[:n], day4.floor)
    assert day.format == "mcap" and day4.format == "csv"


def test_fixes_are_the_gps_commands(cli):
    cap = crossride.read_capture(str(DAY4))
    want = cli.json("gps", DAY4, "--json")
    df = cap.fixes
    assert len(df) == len(want) > 100
    np.testing.assert_array_equal(df["lat"].to_numpy(), [f["lat"] for f in want])
    np.testing.assert_array_equal(df["lon"].to_numpy(), [f["lon"] for f in want])
    np.testing.assert_array_equal(df["t_s"].to_numpy(), [f.get("t_s", np.nan) for f in want])
    assert list(df["valid"]) == [f["valid"] for f in want]
    assert str(df["utc"].dt.tz) == "UTC"
    assert df["utc"].iloc[-1].isoformat().startswith(want[-1]["utc"][:19])


def test_damage_ledger_of_a_cut_real_bag_is_the_clis(cli, realdata, tmp_path):
    # a real ROS 2 bag (Clearpath Jackal, robot_localization) cut at 60 %
    src = realdata / "ros2" / "robot_localization_test2_jackal_ros2.mcap"
    data = src.read_bytes()
    cut = tmp_path / "jackal-cut.mcap"
    cut.write_bytes(data[: len(data) * 6 // 10])
    cap = crossride.read_capture(str(cut))
    info = cli.json("info", cut, "--json")
    assert info["damage"], "the cut file must have a ledger entry"
    assert cap.damage == info["damage"]
    assert [e["cause"] for e in cap.damage] == ["truncated"]
    assert cap.samples == info["samples"] > 0
    # one accelerometer, taken as the floor: no seat channel
    assert cap.seat is None and cap.floor is not None and len(cap.floor) == cap.samples


def test_truncated_capture_keeps_what_was_read(cli, tmp_path):
    data = DAY.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 3])
    cap = crossride.read_capture(str(cut))
    info = cli.json("info", cut, "--json")
    assert cap.truncated and info["truncated"]
    assert cap.damage == info["damage"] and cap.damage[0]["cause"] == "truncated"
    assert 0 < cap.samples == info["samples"] < crossride.read_capture(str(DAY)).samples
    # the passes over a damaged capture warn, as the CLI's exit 3 says
    with pytest.warns(crossride.CrossrideWarning):
        crossride.passes(cap, DAY4_CATALOG)


def test_a_dropout_shows_in_t_s_and_segments(tmp_path):
    # cut 1000 rows (1 s) out of the CSV pair: the reader keeps two blocks
    lines = (DAY4.parent / "fieldday-4min.accel.csv").read_text().splitlines(keepends=True)
    header = [i for i, l in enumerate(lines) if l.startswith("t_s,")][0]
    gap_at = header + 1 + 50_000
    (tmp_path / "gap.accel.csv").write_text("".join(lines[:gap_at] + lines[gap_at + 1000:]))
    shutil.copy(f"{DAY4}.gps.nmea", tmp_path / "gap.gps.nmea")
    cap = crossride.read_capture(str(tmp_path / "gap"))
    assert cap.segments == [(0, 50_000), (50_000, 239_000)]
    steps = np.diff(cap.t_s)
    assert steps[49_999] == pytest.approx(1.001, abs=1e-9)
    assert np.count_nonzero(steps > 1.5 / cap.rate_hz) == 1
    assert len(cap.seat) == len(cap.t_s) == 239_000
