#!/usr/bin/env bash
# Reference fixtures in CI: install the pinned Python tools (verify/refs/setup.sh), regenerate every fixture into
# a scratch directory, fail if it drifts from the committed one (verify/refs/check_drift.py), then run the Rust
# comparisons against the regenerated set too, so neither the scripts nor the tracer can rot unseen.
# About 5 minutes on 2 cores. Needs ../shared/data (or $NSR_DATA) for the lego camera pose.
set -euo pipefail
cd "$(dirname "$0")/.."
verify/refs/setup.sh
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
verify/refs/.venv/bin/python verify/refs/make_fixtures.py --out "$out"
verify/refs/.venv/bin/python verify/refs/check_drift.py verify/fixtures "$out"
NSR_VERIFY_FIXTURES="$out" cargo test -p nsr-verify --test references
