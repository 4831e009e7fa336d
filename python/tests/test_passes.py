"""passes(): the same passes and figures as the CLI's `passes --json` and
`--csv`, typed columns, and the fixture's truth."""

import io

import numpy as np
import pandas as pd
import pytest

import crossride
from conftest import DAY, DAY4, DAY4_CATALOG, DAY_CATALOG

FLOATS = ["t_start_s", "t_end_s", "speed_kmh", "speed_gps_kmh", "awz_seat", "aw_floor",
          "vdv_seat", "mtvv_seat", "crest_seat", "alignment_shift_m"]
CATEGORIES = ["kind", "direction", "speed_source", "comfort", "status", "reason"]


@pytest.fixture(scope="module")
def day_passes():
    return crossride.passes(str(DAY), str(DAY_CATALOG))


@pytest.fixture(scope="module")
def day_cli(cli):
    return cli.json("passes", DAY, "--catalog", DAY_CATALOG, "--json")


def test_same_passes_and_figures_as_the_cli_json(day_passes, day_cli):
    df, want = day_passes, day_cli["passes"]
    assert len(df) == len(want) == 101  # fixtures/README.md: 101 passes
    for col in ["capture", "place_id", "kind", "direction", "speed_source", "status"]:
        assert [str(v) for v in df[col]] == [p[col] for p in want], col
    for col in FLOATS:
        got = df[col].to_numpy()
        exp = np.array([np.nan if p[col] is None else p[col] for p in want], dtype=float)
        np.testing.assert_array_equal(got, exp, err_msg=col)  # full precision, bit for bit
    assert [None if pd.isna(v) else v for v in df["comfort"]] == [p["comfort"] for p in want]
    assert [None if pd.isna(v) else v for v in df["reason"]] == [p["reason"] for p in want]
    assert list(df["flags"]) == [";".join(p["flags"]) for p in want]
    # the capture summaries ride along: the GPS latency the CLI estimated
    assert df.attrs["captures"] == day_cli["captures"]
    assert crossride.passes_report(str(DAY), str(DAY_CATALOG)) == day_cli


def test_columns_and_rounding_are_the_clis_csv(cli):
    text = cli.ok("passes", DAY4, "--catalog", DAY4_CATALOG, "--csv")
    csv = pd.read_csv(io.StringIO(text), keep_default_na=False, na_values=[""])
    df = crossride.passes(str(DAY4), str(DAY4_CATALOG))
    # the CSV's columns, then the Parquet file's timestamp
    assert list(df.columns) == crossride.PASS_COLUMNS == list(csv.columns) + ["t_start_utc"]
    # pandas 2 makes it ns, pandas 3 us: either, in UTC
    assert isinstance(df["t_start_utc"].dtype, pd.DatetimeTZDtype) and str(df["t_start_utc"].dt.tz) == "UTC"
    # logger start (the CSV's header line, fixtures/fieldday-4min.accel.csv) + t_start_s
    start = pd.Timestamp(crossride.read_capture(str(DAY4)).metadata["logger_start_utc"])
    got = (df["t_start_utc"] - start).dt.total_seconds().to_numpy()
    np.testing.assert_allclose(got, df["t_start_s"].to_numpy(), atol=1e-3)
    assert len(df) == len(csv) == 11  # fixtures/README.md: 11 passes in 4 minutes
    digits = {"t_start_s": 4, "t_end_s": 4, "speed_kmh": 2, "speed_gps_kmh": 2, "awz_seat": 4,
              "aw_floor": 4, "vdv_seat": 4, "mtvv_seat": 4, "crest_seat": 2, "alignment_shift_m": 3}
    for col, d in digits.items():
        np.testing.assert_allclose(df[col].to_numpy(), csv[col].to_numpy(), atol=0.51 * 10**-d, err_msg=col)
    for col in ["place_id", "kind", "direction", "status", "comfort"]:
        assert [str(v) for v in df[col]] == [str(v) for v in csv[col]], col


def test_columns_are_typed(day_passes):
    df = day_passes
    for col in FLOATS:
        assert df[col].dtype == np.float64, col
    for col in CATEGORIES:
        assert isinstance(df[col].dtype, pd.CategoricalDtype), col
    assert set(df["status"].cat.categories) == {"ok", "rejected"}
    assert list(df["direction"].cat.categories) == ["forward", "backward"]
    # every comfort class is a category, observed or not
    assert len(df["comfort"].cat.categories) == 6
    ok = df[df.status == "ok"]
    assert ok["awz_seat"].notna().all() and (ok["awz_seat"] > 0).all()
    # the class is the paper's class of the a_wz
    assert [crossride.comfort_class(a) for a in ok["awz_seat"]] == list(ok["comfort"])


def test_passes_match_the_truth_of_the_day(truth4):
    df = crossride.passes(str(DAY4), str(DAY4_CATALOG))
    truth = sorted(truth4["passes"], key=lambda p: p["t_entry_s"])
    df = df.sort_values("t_start_s")
    assert list(df["place_id"]) == [p["place_id"] for p in truth]
    # the truth says reverse for what the pass table calls backward
    names = {"forward": "forward", "reverse": "backward"}
    assert [str(d) for d in df["direction"]] == [names[p["direction"]] for p in truth]
    ok = df["status"] == "ok"
    speeds = np.array([p["speed_kmh"] for p in truth])
    # docs/passes.md: speeds held to 1 % (3 sigma)
    np.testing.assert_allclose(df["speed_kmh"][ok].to_numpy(), speeds[ok.to_numpy()], rtol=0.01)


def test_captures_as_paths_objects_and_lists():
    cap = crossride.read_capture(str(DAY4))
    one = crossride.passes(cap, DAY4_CATALOG)
    two = crossride.passes([str(DAY4), cap], DAY4_CATALOG)
    assert len(two) == 2 * len(one) == 22
    pd.testing.assert_frame_equal(two.iloc[11:].reset_index(drop=True), one)
    assert len(two.attrs["captures"]) == 2


def test_a_catalogue_far_from_the_drive_gives_no_passes(tmp_path):
    text = DAY4_CATALOG.read_text()
    import json
    cat = json.loads(text)
    for f in cat["features"]:
        f["geometry"]["coordinates"][1] += 1.0  # 111 km north
    far = tmp_path / "far.geojson"
    far.write_text(json.dumps(cat))
    df = crossride.passes(str(DAY4), str(far))
    assert len(df) == 0 and list(df.columns) == crossride.PASS_COLUMNS
    assert len(df.attrs["unreached"]) == len(cat["features"])
