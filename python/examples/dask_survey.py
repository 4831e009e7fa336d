"""A survey split across a Dask cluster: the map step (``crossride.extract``)
as one task per capture, the reduce (``crossride.survey_from_extracts``) as
one task on the extracts the map tasks returned.

Captures are independent until the calibration pools their passes, so each
map task needs only its capture and the catalogue; the extracts (about 40 %
of a capture's bytes on the bundled day, less on a sparser drive) travel
from the map workers to the reduce worker through Dask, with no shared
folder to write into. The report is the one-process survey's
(``python/tests/test_cluster.py`` checks it on a local two-worker cluster).

    python dask_survey.py CAPTURE... --catalog CAT [--scheduler ADDRESS | --workers N]
                          [--extracts DIR] [--out report.json]

Without ``--scheduler`` it starts a local cluster of ``--workers`` processes
(one thread each: the library uses its own threads inside a call). The
captures and the catalogue must be readable by every worker at the same
paths (a shared file system, or the same checkout on each machine).
"""

import argparse
import json
import os
import sys
from typing import Any, Dict, List, Optional, Sequence, Tuple

import crossride


def survey_on_cluster(
    client: Any,
    captures: Sequence[str],
    catalog: str,
    *,
    runs: int = 200,
    seed: int = 2021,
    extracts_dir: Optional[str] = None,
) -> Tuple[Dict[str, Any], List[str]]:
    """The survey of ``captures`` on ``client``'s cluster: the report (the
    dict ``report.json`` holds) and, per capture, the address of the worker
    that ran its map task (from the scheduler's task stream)."""
    captures = [os.path.abspath(c) for c in captures]
    catalog = os.path.abspath(catalog)
    # The tasks are the package's own functions, which every worker imports
    # (the package must be installed there), so nothing of this file needs
    # to travel. pure=False: a capture rewritten between two surveys is
    # read again.
    from dask.distributed import get_task_stream

    with get_task_stream(client) as stream:
        mapped = client.map(crossride.extract, captures, catalog=catalog, pure=False)
        # the futures go to the reduce task as they are: Dask moves the
        # extracts' bytes from the map workers to the reduce worker
        report = client.submit(
            crossride.survey_from_extracts, mapped, catalog, runs=runs, seed=seed, pure=False
        )
        result = report.result()
    ran = {t["key"]: t["worker"] for t in stream.data}
    where = [ran.get(m.key, "?") for m in mapped]
    if extracts_dir is not None:
        os.makedirs(extracts_dir, exist_ok=True)
        for c, data in zip(captures, client.gather(mapped)):
            name = os.path.basename(c).rsplit(".", 1)[0] + ".extract.mcap"
            with open(os.path.join(extracts_dir, name), "xb") as f:
                f.write(data)
    return result, where


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("captures", nargs="+")
    ap.add_argument("--catalog", required=True)
    ap.add_argument("--scheduler", help="address of a running Dask scheduler")
    ap.add_argument("--workers", type=int, default=2, help="local worker processes")
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--seed", type=int, default=2021)
    ap.add_argument("--extracts", help="also keep the extracts in this folder")
    ap.add_argument("--out", help="write the report's JSON here (never over a file)")
    a = ap.parse_args(argv)
    from dask.distributed import Client, LocalCluster

    if a.scheduler:
        client = Client(a.scheduler)
    else:
        cluster = LocalCluster(
            n_workers=a.workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
    with client:
        report, where = survey_on_cluster(
            client, a.captures, a.catalog, runs=a.runs, seed=a.seed, extracts_dir=a.extracts
        )
    for c, w in zip(a.captures, where):
        print(f"{c}: mapped on {w}", file=sys.stderr)
    text = json.dumps(report, indent=2)
    if a.out:
        with open(a.out, "x") as f:
            f.write(text + "\n")
    else:
        print(text)
    return 0 if report.get("complete") else 3


if __name__ == "__main__":
    sys.exit(main())
