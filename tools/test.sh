#!/usr/bin/env bash
# The whole test suite, optimised (physics tests integrate many steps).
set -euo pipefail
cd "$(dirname "$0")/.."
./tools/setup.sh
cargo build --release --locked --all-targets
cargo test --release --locked
