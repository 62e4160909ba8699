#!/usr/bin/env bash
# Run every check of the project: formatting, lints, unit and CLI tests, then the
# conformance suite against the referee implementations (Python venv in .venv).
set -euo pipefail
cd "$(dirname "$0")"

step() { printf '\n==> %s\n' "$*"; }

command -v cargo >/dev/null || { echo "test.sh: cargo not found; install a Rust toolchain (see README.md)" >&2; exit 1; }
PYTHON=${PYTHON:-python3}
command -v "$PYTHON" >/dev/null || { echo "test.sh: $PYTHON not found; the conformance suite needs Python 3.10+" >&2; exit 1; }

step "cargo fmt --check"
cargo fmt --all -- --check
cargo fmt --manifest-path crates/candela-py/Cargo.toml -- --check

step "cargo clippy --workspace -- -D warnings"
cargo clippy --workspace --all-targets --release -- -D warnings
# The Python extension crate is outside the workspace (it does not link as a test binary).
cargo clippy --manifest-path crates/candela-py/Cargo.toml --all-targets --release -- -D warnings

step "cargo test --workspace"
cargo test --workspace --release

step "build the release binary and example drivers for the conformance suite"
cargo build --workspace --release --bins --examples

if ! command -v tiffinfo >/dev/null 2>&1; then
    step "apt-get install libtiff-tools (libtiff referee for the TIFF conformance tests)"
    if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libtiff-tools >/dev/null
    else
        echo "test.sh: tiffinfo not found and cannot install libtiff-tools (needs root and apt-get); the libtiff checks will be skipped" >&2
    fi
fi

step "Python venv with the referees (conformance/requirements.txt)"
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r conformance/requirements.txt

TARGET_DIR=${CARGO_TARGET_DIR:-$PWD/target}

step "Python package: pip install ./python into .venv (maturin), pytest python/tests"
# No build isolation: maturin comes from requirements.txt and cargo reuses the target
# folder (and the dependencies) built above.
CARGO_TARGET_DIR="$TARGET_DIR" PATH="$PWD/.venv/bin:$PATH" \
    .venv/bin/python -m pip install --quiet --disable-pip-version-check --no-build-isolation ./python
CANDELA_BIN="$TARGET_DIR/release/candela" PYTHONDONTWRITEBYTECODE=1 \
    .venv/bin/python -m pytest python/tests -q -p no:cacheprovider

step "pytest conformance/"
set +e
CANDELA_BIN="$TARGET_DIR/release/candela" CANDELA_EXAMPLES="$TARGET_DIR/release/examples" \
    .venv/bin/python -m pytest conformance/ -q
status=$?
set -e
if [ "$status" -eq 5 ]; then
    echo "test.sh: pytest collected no tests in conformance/ — that is a failure" >&2
    exit 1
fi
exit "$status"
