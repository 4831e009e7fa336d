"""The package itself: the GIL is released in long calls, the stubs name
what the native module has, the version is the workspace's."""

import ast
import threading
import time
from pathlib import Path

import crossride
from crossride import _crossride
from conftest import DAY, DAY_CATALOG, ROOT


def test_long_calls_release_the_gil():
    # while passes() runs on another thread, this one must keep running:
    # with the GIL held it would stall for the whole call
    done = threading.Event()
    took = []

    def work():
        t0 = time.perf_counter()
        crossride.passes(str(DAY), str(DAY_CATALOG))
        took.append(time.perf_counter() - t0)
        done.set()

    th = threading.Thread(target=work)
    th.start()
    last, worst, ticks = time.perf_counter(), 0.0, 0
    while not done.is_set():
        now = time.perf_counter()
        worst, last, ticks = max(worst, now - last), now, ticks + 1
        time.sleep(0.001)
    th.join()
    # held, the GIL would stall this thread for about the whole call; the
    # bound leaves room for a busy machine's scheduling
    assert took[0] > 0.5, "the call is too short to tell"
    assert worst < took[0] / 4, f"this thread stalled {worst:.3f} s during a {took[0]:.2f} s call"
    assert ticks > 50


def test_stubs_name_every_native_function_and_class():
    stub = ast.parse((Path(crossride.__file__).parent / "_crossride.pyi").read_text())
    stubbed = {n.name for n in stub.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    stubbed |= {n.target.id for n in stub.body if isinstance(n, ast.AnnAssign)}
    native = {n for n in dir(_crossride) if not n.startswith("_")} | {"__version__"}
    assert stubbed == native
    methods = {n.name for n in next(c for c in stub.body if getattr(c, "name", "") == "NativeCapture").body}
    assert methods == {n for n in dir(_crossride.NativeCapture) if not n.startswith("_")}
    assert (Path(crossride.__file__).parent / "py.typed").is_file()
    for name in crossride.__all__:
        assert hasattr(crossride, name), name


def test_version_is_the_workspaces():
    text = (ROOT / "Cargo.toml").read_text()
    line = next(l for l in text.splitlines() if l.startswith("version = "))
    assert crossride.__version__ == line.split('"')[1]
