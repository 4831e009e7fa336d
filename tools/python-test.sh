#!/usr/bin/env bash
# Build the Python package and run its tests, on a machine with only the
# Rust toolchain and CPython (3.9 or later) with pip:
#
#   1. a venv in target/pyenv (reused when it exists; PYENV_DIR moves it,
#      CARGO_TARGET_DIR moves it with the builds),
#   2. maturin, numpy, pandas, pytest and dask[distributed] (the cluster
#      test) installed into it,
#   3. the crossride binary built (the tests compare with its outputs),
#   4. the package built by maturin (release, abi3 wheel) and installed,
#   5. pytest on python/tests.
#
# Exits non-zero when any step fails, and when pytest collects no test
# (its exit code 5), so that a run that tested nothing cannot pass.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
python=${PYTHON:-python3}
target=${CARGO_TARGET_DIR:-$root/target}
venv=${PYENV_DIR:-$target/pyenv}

if [ ! -x "$venv/bin/python" ]; then
    if ! "$python" -m venv "$venv"; then
        # Debian's python3 keeps venv in a package of its own; install it
        # as root on a Debian machine, as .ci/run does for chromium
        if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
            rm -rf "$venv"
            DEBIAN_FRONTEND=noninteractive apt-get install -y python3-venv ||
                { apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y python3-venv; }
            "$python" -m venv "$venv"
        else
            echo "python-test: $python -m venv failed (on Debian: apt-get install python3-venv)" >&2
            exit 1
        fi
    fi
fi
py="$venv/bin/python"
# lower bounds as in python/pyproject.toml; maturin 1.9.4 is the first to
# set PYO3_BUILD_EXTENSION_MODULE, which PyO3 0.30 needs
"$py" -m pip install --quiet --disable-pip-version-check \
    "maturin>=1.9.4,<2" "numpy>=1.23" "pandas>=1.5" "pytest>=7" \
    "dask[distributed]>=2023.1"

# the tests compare with the CLI's outputs; the cluster test synthesizes captures
cargo build --release --locked --bin crossride --bin crossride-synth

# `maturin build` then pip: the wheel users get, installed as they would
# install it (maturin develop would need the venv activated)
rm -rf "$target/wheels/crossride-"*.whl
(cd python && "$venv/bin/maturin" build --release --locked --interpreter "$py" --out "$target/wheels")
"$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps \
    "$target"/wheels/crossride-*.whl

export CROSSRIDE_BIN="$target/release/crossride"
status=0
# from the tests' folder, so that `import crossride` finds the installed
# package, not python/crossride without its native module
(cd python/tests && "$py" -m pytest -q -p no:cacheprovider "$@") || status=$?
if [ "$status" -eq 5 ]; then
    echo "python-test: pytest collected no tests" >&2
    exit 1
fi
exit "$status"
