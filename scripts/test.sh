#!/usr/bin/env bash
# THE test command (README.md, "Tests"): the cargo tests, then the Python package built into a
# virtual environment (.venv, created when absent; Python 3.10+) and its pytest suite.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check \
    "maturin==1.16.0" "pytest==9.2.0" "numpy==2.4.6" "pymoo==0.6.2" "pandas==3.1.1" \
    "dask==2026.8.0" "distributed==2026.8.0"
cargo test --profile ci
.venv/bin/python -m pip install --quiet --disable-pip-version-check ./python
.venv/bin/python -m pytest python/tests -q
