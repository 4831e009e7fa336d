"""Shared fixtures: the repository's paths, and the ``crossride`` binary
whose outputs the package's results are compared with.

The binary is ``target/release/crossride`` (tools/python-test.sh builds it)
or the one ``CROSSRIDE_BIN`` names; a missing binary fails the tests that
need it rather than skipping them, so that a CI run cannot pass by
comparing nothing.
"""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "fixtures"


def _shared() -> Path:
    """The shared folder, found as the Rust tests find it (tests/common):
    ``$CROSSRIDE_SHARED``, else ``shared/`` beside the checkout, else
    ``/work/shared``."""
    env = os.environ.get("CROSSRIDE_SHARED")
    candidates = [Path(env)] if env else [ROOT.parent / "shared", Path("/work/shared")]
    for c in candidates:
        if (c / "samples").is_dir():
            return c
    return candidates[0]


REALDATA = Path(os.environ.get("CROSSRIDE_REALDATA", _shared() / "realdata"))

DAY = FIXTURES / "fieldday.mcap"
DAY_CATALOG = FIXTURES / "fieldday.catalog.geojson"
# the CSV pair, by its stem (NAME.accel.csv + NAME.gps.nmea)
DAY4 = FIXTURES / "fieldday-4min"
DAY4_CATALOG = FIXTURES / "fieldday-4min.catalog.geojson"
DAY4_TRUTH = FIXTURES / "fieldday-4min.truth.json"


def _binary() -> Path:
    return Path(os.environ.get("CROSSRIDE_BIN", ROOT / "target" / "release" / "crossride"))


class Cli:
    """Runs the crossride binary."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def run(self, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [str(self.path), *map(str, args)], capture_output=True, text=True, timeout=300
        )

    def ok(self, *args: str) -> str:
        r = self.run(*args)
        assert r.returncode == 0, f"crossride {' '.join(map(str, args))}: exit {r.returncode}: {r.stderr}"
        return r.stdout

    def json(self, *args: str):
        return json.loads(self.ok(*args))

    def error(self, *args: str) -> str:
        """The message of a command that must fail with exit 2 (unusable
        input): its stderr line without the ``crossride: `` prefix."""
        r = self.run(*args)
        assert r.returncode == 2, f"expected exit 2, got {r.returncode}: {r.stderr}"
        line = r.stderr.strip().splitlines()[-1]
        assert line.startswith("crossride: "), line
        return line[len("crossride: "):]


@pytest.fixture(scope="session")
def cli() -> Cli:
    path = _binary()
    if not path.is_file():
        pytest.fail(f"{path} not found: build it with `cargo build --release --bin crossride` or set CROSSRIDE_BIN")
    return Cli(path)


@pytest.fixture(scope="session")
def realdata() -> Path:
    # a failure, not a skip: a run without the real files must not pass
    # for having compared nothing
    if not REALDATA.is_dir():
        pytest.fail(f"{REALDATA} not present: put shared/ beside the checkout or set CROSSRIDE_SHARED")
    return REALDATA


@pytest.fixture(scope="session")
def truth4() -> dict:
    return json.loads(DAY4_TRUTH.read_text())
