#!/usr/bin/env bash
# Spectral-to-XYZ conversions per second, candela-color vs colour-science (same data,
# same run). Needs the conformance venv (./test.sh creates it). Prints the ratio.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p candela-color --example spectra_to_xyz
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
    .venv/bin/python -m pip install -q -r conformance/requirements.txt
fi
.venv/bin/python bench/color.py target/release/examples/spectra_to_xyz "${1:-50000}" "${2:-5}"
