#!/usr/bin/env bash
# The whole test suite, optimised (physics tests integrate many steps),
# behind the quality gates: formatting, and clippy without warnings.
set -euo pipefail
cd "$(dirname "$0")/.."
# The MPI packages too: the suite tests the `mpi` feature; shellcheck for
# the scripts' check.
./tools/setup.sh --mpi --lint
# The gates need rustfmt and clippy; rustup adds them where they are missing.
for tool in rustfmt clippy; do
  if ! cargo "${tool/rustfmt/fmt}" --version >/dev/null 2>&1; then
    if command -v rustup >/dev/null; then
      rustup component add "$tool"
    else
      echo "the quality gates need cargo $tool (rustup component add $tool)" >&2
      exit 1
    fi
  fi
done
cargo fmt --check
cargo clippy --release --locked --all-targets -- -D warnings
cargo clippy --release --locked --features mpi --lib --bins --tests -- -D warnings
cargo build --release --locked --all-targets
# Every script parses, passes shellcheck's errors, and checks its own
# set-up in its dry mode (tools/check-scripts.sh).
./tools/check-scripts.sh
cargo test --release --locked
# The `mpi` feature: silo on 1-4 Open MPI ranks against threads
# (tests/mpi.rs; oversubscribes the cores).
cargo test --release --locked --features mpi --test mpi
./tools/slurm-test.sh
