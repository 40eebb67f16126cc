#!/usr/bin/env bash
# The Python package's tests (python/tests, pytest): builds the `fusebot` command and the
# package (`pip install ./python`, maturin from PyPI as the build backend) into a virtual
# environment under the Cargo target directory, then checks the package's numpy results
# against the command's outputs on the same scans, byte for byte.
#
#   bash scripts/python-tests.sh            # every test
#   bash scripts/python-tests.sh -k plan    # extra arguments go to pytest
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
python="${PYTHON:-python3}"
venv="$CARGO_TARGET_DIR/py-venv"
if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
fi
# The command is the one the workspace's `cargo test` builds (after `cargo test --workspace`
# this compiles nothing; `cargo build -p fusebot-cli` would resolve other features and build
# the simulator again). The package is built in the same dev profile, so their numbers agree
# byte for byte.
cargo test --workspace --no-run --quiet
MATURIN_PEP517_ARGS="--profile dev" \
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check ./python pytest numpy mypy
FUSEBOT_BIN="$CARGO_TARGET_DIR/debug/fusebot" "$venv/bin/python" -m pytest -q python/tests "$@"
