"""The survey on a real Dask cluster: a local cluster of two worker
processes runs the map step over four synthesized captures and the reduce
on the extracts the workers returned; the report equals the one-process
``crossride.survey`` of the same captures, and the map tasks ran in both
worker processes, not in this one."""

import importlib.util
import os
import subprocess

import pytest

import crossride
from conftest import DAY_CATALOG, ROOT

from dask.distributed import Client, LocalCluster

RUNS = 24


def _example():
    path = ROOT / "python" / "examples" / "dask_survey.py"
    spec = importlib.util.spec_from_file_location("dask_survey", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _synth() -> str:
    bin_dir = os.path.dirname(os.environ.get("CROSSRIDE_BIN", str(ROOT / "target" / "release" / "crossride")))
    return os.path.join(bin_dir, "crossride-synth")


@pytest.fixture(scope="module")
def captures(tmp_path_factory):
    """Four 4-minute captures of the bundled day's route (its seed, so its
    catalogue), each starting five minutes later into the drive."""
    d = tmp_path_factory.mktemp("caps")
    out = []
    for i in range(4):
        name = f"c{i}"
        subprocess.run(
            [_synth(), "--seed", "2024", "--minutes", "4", "--late-start", str(300 * i),
             "--format", "mcap", "--name", name, "--out", str(d)],
            check=True, capture_output=True, timeout=300,
        )
        assert (d / f"{name}.catalog.geojson").read_bytes() == DAY_CATALOG.read_bytes()
        out.append(str(d / f"{name}.mcap"))
    return out


def _without_timings(report):
    return {k: v for k, v in report.items() if k != "timings_s"}


def test_a_two_worker_cluster_gives_the_one_process_survey(captures):
    one = crossride.survey(captures, DAY_CATALOG, runs=RUNS)
    assert one["complete"] or one["missing"], "a survey that says what it is"
    assert len(one["passes"]) > 20, len(one["passes"])
    example = _example()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        with Client(cluster) as client:
            client.wait_for_workers(2, timeout=120)
            workers = client.run(os.getpid)  # address -> the worker process's pid
            report, where = example.survey_on_cluster(client, captures, str(DAY_CATALOG), runs=RUNS)
    finally:
        cluster.close()
    assert all(w in workers for w in where), (where, workers)
    assert len(set(where)) == 2, f"both workers mapped: {where}"
    assert os.getpid() not in workers.values(), "the workers are processes of their own"
    assert _without_timings(report) == _without_timings(one)


def test_extract_bytes_files_and_errors(captures, tmp_path):
    data = crossride.extract(captures[0], DAY_CATALOG)
    assert data[:8] == b"\x89MCAP0\r\n", "an MCAP file"
    path = crossride.extract(captures[0], DAY_CATALOG, out=tmp_path / "c0.extract.mcap")
    assert open(path, "rb").read() == data, "the same extract, as a file"
    with pytest.raises(crossride.InputError, match="exists"):
        crossride.extract(captures[0], DAY_CATALOG, out=tmp_path / "c0.extract.mcap")
    # bytes and paths mix; the reduce of one extract is the survey of one capture
    by_file = crossride.survey_from_extracts([path], DAY_CATALOG, runs=RUNS)
    assert _without_timings(by_file) == _without_timings(crossride.survey([captures[0]], DAY_CATALOG, runs=RUNS))
    with pytest.raises(crossride.InputError) as e:
        crossride.survey_from_extracts([data[: len(data) // 2]], DAY_CATALOG, runs=RUNS)
    assert e.value.path == "extracts[0]" and e.value.position, (e.value.path, e.value.position)
    other = tmp_path / "other.geojson"
    other.write_bytes(DAY_CATALOG.read_bytes() + b"\n")
    with pytest.raises(crossride.InputError, match="another catalogue"):
        crossride.survey_from_extracts([data], other, runs=RUNS)
