#!/usr/bin/env bash
# Regenerates adapters/ffi/include/curio.h from the curio-ffi sources with cbindgen
# (`cargo install cbindgen --version 0.29.4` once). tests/header.rs checks the committed header.
set -euo pipefail
cd "$(dirname "$0")/../adapters/ffi"
cbindgen --config cbindgen.toml --lang c src/lib.rs --output include/curio.h
echo "wrote adapters/ffi/include/curio.h"
