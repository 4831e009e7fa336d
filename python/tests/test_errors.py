"""Bad input raises the documented exceptions, with the CLI's message, the
file and the place in it."""

import pickle

import numpy as np
import pytest

import crossride
from crossride.errors import CaptureError, CatalogError, CrossrideError, InputError
from conftest import DAY4, DAY4_CATALOG


def test_missing_file(cli, tmp_path):
    path = str(tmp_path / "nowhere.mcap")
    with pytest.raises(CaptureError) as e:
        crossride.read_capture(path)
    assert isinstance(e.value, CrossrideError)
    assert e.value.path == path and e.value.position is None
    assert str(e.value) == e.value.message == cli.error("info", path)


def test_garbage_file(cli, tmp_path):
    path = tmp_path / "garbage.mcap"
    path.write_bytes(bytes(range(256)) * 40)
    with pytest.raises(CaptureError) as e:
        crossride.read_capture(str(path))
    assert e.value.path == str(path)
    assert e.value.message == cli.error("info", path)


def test_malformed_csv_names_its_line(cli, tmp_path):
    lines = (DAY4.parent / "fieldday-4min.accel.csv").read_text().splitlines(keepends=True)[:2000]
    header = [i for i, l in enumerate(lines) if l.startswith("t_s,")][0]
    lines[header] = "t_s,seat_v\n"  # a column missing from the column line
    (tmp_path / "bad.accel.csv").write_text("".join(lines))
    with pytest.raises(CaptureError) as e:
        crossride.read_capture(str(tmp_path / "bad.accel.csv"))
    assert e.value.message == cli.error("info", tmp_path / "bad.accel.csv")
    assert e.value.position == f"line {header + 1}"
    assert e.value.path.endswith("bad.accel.csv")


def test_bad_metadata_is_placed_in_the_metadata(cli, tmp_path):
    text = (DAY4.parent / "fieldday-4min.accel.csv").read_text()[:100_000]
    bad = tmp_path / "meta.accel.csv"
    bad.write_text(text.replace("# sample_rate_hz=1000\n", "# sample_rate_hz=fast\n", 1))
    with pytest.raises(CaptureError) as e:
        crossride.read_capture(str(bad))
    assert e.value.position == "metadata"
    assert e.value.message == cli.error("info", bad)


def test_real_mcap_that_is_cut_and_not_a_capture(cli, realdata):
    # the mcap crate's own damaged test file: a chunk never closed
    path = str(realdata / "mcap" / "chunk_not_closed.mcap")
    with pytest.raises(CaptureError) as e:
        crossride.read_capture(path)
    assert e.value.path == path
    assert e.value.message == cli.error("info", path)
    assert "ends inside a record" in e.value.message


def test_catalogue_that_is_not_json(cli, tmp_path):
    bad = tmp_path / "bad.geojson"
    bad.write_text('{"type": "FeatureCollection",\n "features": [oops]}')
    with pytest.raises(CatalogError) as e:
        crossride.passes(str(DAY4), str(bad))
    assert e.value.path == str(bad)
    assert e.value.position == "line 2, column 15"
    assert e.value.message == cli.error("passes", DAY4, "--catalog", bad)


def test_catalogue_feature_that_breaks_a_rule(cli, tmp_path):
    text = DAY4_CATALOG.read_text().replace('"tracks": 2', '"tracks": 7', 1)
    assert text != DAY4_CATALOG.read_text()
    bad = tmp_path / "tracks.geojson"
    bad.write_text(text)
    with pytest.raises(CatalogError) as e:
        crossride.passes(str(DAY4), str(bad))
    assert e.value.position is not None and e.value.position.endswith("property tracks")
    assert e.value.message == cli.error("passes", DAY4, "--catalog", bad)


def test_missing_catalogue(tmp_path):
    with pytest.raises(CatalogError) as e:
        crossride.survey(str(DAY4), str(tmp_path / "none.geojson"))
    assert e.value.path == str(tmp_path / "none.geojson")


@pytest.mark.parametrize(
    "call",
    [
        lambda: crossride.awz(np.zeros(1000), 1000.0, weighting="Wz"),
        lambda: crossride.awz(np.zeros(1000), 1000.0, method="wavelet"),
        lambda: crossride.awz(np.zeros(1000), -5.0),
        lambda: crossride.awz(np.zeros((10, 100)), 1000.0),
        lambda: crossride.awz(np.r_[np.zeros(500), np.nan, np.zeros(500)], 1000.0),
        lambda: crossride.awz(np.zeros(5), 1000.0),  # shorter than 1/f2
        lambda: crossride.weigh(np.zeros(1000), 10.0),  # rate below the band
        lambda: crossride.read_capture(str(DAY4), device_at="roof"),
        lambda: crossride.read_capture(str(DAY4), columns="t_s"),
        lambda: crossride.passes(str(DAY4), str(DAY4_CATALOG), max_hdop=0.0),
        lambda: crossride.passes([], str(DAY4_CATALOG)),
        lambda: crossride.calibrate(str(DAY4), str(DAY4_CATALOG), runs=2),
        lambda: crossride.calibrate(str(DAY4), str(DAY4_CATALOG), free="K1,spring"),
        lambda: crossride.calibrate(str(DAY4), str(DAY4_CATALOG), curb_weight_kg=90.0),
        lambda: crossride.calibrate(str(DAY4), str(DAY4_CATALOG), quarter_body_kg=300.0, curb_weight_kg=1400.0),
        lambda: crossride.calibrate(str(DAY4), str(DAY4_CATALOG), model={"extension": "warp_drive"}),
        lambda: crossride.survey(str(DAY4), str(DAY4_CATALOG), runs=3),
        lambda: crossride.diagnose(str(DAY4), str(DAY4_CATALOG), calibration=str(DAY4_CATALOG)),
    ],
)
def test_bad_arguments_raise_input_error(call):
    with pytest.raises(InputError) as e:
        call()
    assert isinstance(e.value, ValueError) and e.value.message


def test_nan_sample_is_named():
    x = np.zeros(2000)
    x[1234] = np.nan
    with pytest.raises(InputError) as e:
        crossride.awz(x, 1000.0)
    assert "sample 1234" in e.value.message


def test_exceptions_pickle_with_their_place():
    e = CaptureError("f.mcap: byte 12: bad", "f.mcap", "byte 12")
    back = pickle.loads(pickle.dumps(e))
    assert (type(back), back.message, back.path, back.position) == (CaptureError, e.message, "f.mcap", "byte 12")
