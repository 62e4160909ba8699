# Shared by the bench scripts (sourced, not run).

# best CMD...: the best wall time in seconds of three runs of a command.
best() {
    local b=999
    for _ in 1 2 3; do
        local s e
        s=$(date +%s.%N); "$@" >/dev/null 2>&1; e=$(date +%s.%N)
        b=$(echo "$s $e $b" | awk '{t=$2-$1; print (t<$3)?t:$3}')
    done
    echo "$b"
}

# test_picture PYTHON OUT.f32: the 4096 x 4096 benchmark picture (smooth gradients plus
# a noisy quarter) as raw little-endian float RGB, top row first.
test_picture() {
    "$1" - "$2" <<'PY'
import sys
import numpy as np
w = h = 4096
rng = np.random.default_rng(1)
y, x = np.mgrid[0:h, 0:w].astype(np.float32)
img = np.stack([(x / w) * 10, (y / h) * 5, np.full_like(x, 0.5)], -1)
img[h // 2:, : w // 2] *= rng.uniform(0.5, 2, (h // 2, w // 2, 1)).astype(np.float32)
img.astype("<f4").tofile(sys.argv[1])
PY
}

# bench_env: the preamble of the scripts that time candela against Radiance: builds
# candela unless CANDELA_BIN names one, creates the conformance venv if missing, puts the
# pyradiance binaries on PATH (with RAYPATH), and sets PY, CANDELA and CONF.
bench_env() {
    if [ -z "${CANDELA_BIN:-}" ]; then
        cargo build --release -q -p candela-cli --bin candela
    fi
    if [ ! -x .venv/bin/python ]; then
        python3 -m venv .venv
        .venv/bin/python -m pip install -q -r conformance/requirements.txt
    fi
    PY=$PWD/.venv/bin/python
    local rad
    rad=$("$PY" -c 'import pyradiance,os;print(os.path.dirname(pyradiance.__file__))')/bin
    export PATH="$rad:$PATH" RAYPATH="$rad/../lib"
    CANDELA=$(realpath "${CANDELA_BIN:-${CARGO_TARGET_DIR:-$PWD/target}/release/candela}")
    CONF=$PWD/conformance
}
