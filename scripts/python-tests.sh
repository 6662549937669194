#!/usr/bin/env bash
# Builds the Python bindings (adapters/python) into a wheel, installs it into a venv with what its
# tests need (numpy, pytest, and pybullet for the test that plans a pybullet world), and runs them.
#
#   bash scripts/python-tests.sh [pytest arguments...]
#
# The wheel is built with cargo's dev profile, which .ci/run's `cargo test` has already compiled
# every dependency for, so only pyo3, numpy and the bindings themselves are compiled here.
set -euo pipefail
cd "$(dirname "$0")/.."

venv=target/py-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q --disable-pip-version-check "maturin==1.16.0" "numpy>=1.21" "pytest>=7" "pybullet==3.2.7"
rm -rf target/wheels
"$venv/bin/maturin" build -q -m adapters/python/Cargo.toml -i "$venv/bin/python" --out target/wheels
"$venv/bin/pip" install -q --disable-pip-version-check --force-reinstall --no-deps target/wheels/curio_planner-*.whl
cd adapters/python
CURIO_REQUIRE_PYBULLET=1 "../../$venv/bin/python" -m pytest -q "$@" tests
