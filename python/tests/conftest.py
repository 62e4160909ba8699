"""Fixtures of the Python package's tests: the referees' tools (Radiance from the
pyradiance wheel), the `candela` binary for the CLI checks, and the repository's test data
(read only; every test writes into its own temporary folder)."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
CORPUS = ROOT / "conformance" / "hdr_corpus"
SCENES = ROOT / "conformance" / "render_scenes"


@pytest.fixture(scope="session")
def radiance_bin() -> Path:
    import pyradiance

    return Path(pyradiance.__file__).parent / "bin"


@pytest.fixture(scope="session")
def radiance_env() -> dict[str, str]:
    import pyradiance

    env = dict(os.environ)
    env["RAYPATH"] = os.pathsep.join([".", str(Path(pyradiance.__file__).parent / "lib")])
    return env


@pytest.fixture(scope="session")
def candela_bin() -> Path:
    """The release binary: $CANDELA_BIN, else target/release/candela under
    $CARGO_TARGET_DIR or the repository."""
    env = os.environ.get("CANDELA_BIN")
    if env:
        path = Path(env)
    else:
        target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
        path = target / "release" / "candela"
    if not path.is_file():
        pytest.fail(f"{path} not found: build it (cargo build --release) or set CANDELA_BIN")
    return path


def from_file_order(scan: np.ndarray, x_major: bool, major_pos: bool, minor_pos: bool) -> np.ndarray:
    """Scanlines in file order (as pvalue prints them) -> top-down (h, w, 3)."""
    if not x_major:
        rows = scan if minor_pos else scan[:, ::-1]
        return rows if not major_pos else rows[::-1]
    cols = scan[:, ::-1] if minor_pos else scan
    cols = cols if major_pos else cols[::-1]
    return np.transpose(cols, (1, 0, 2))


def pvalue_pixels(radiance_bin: Path, env: dict[str, str], path: Path) -> np.ndarray | None:
    """Radiance's own decoding of a picture (`pvalue -h -H -df`, the stored floats, and
    `getinfo -d` for the orientation), top-down float32 (h, w, 3); None when Radiance
    refuses the file."""
    info = subprocess.run([str(radiance_bin / "getinfo"), "-d", str(path)], capture_output=True, text=True, env=env)
    px = subprocess.run([str(radiance_bin / "pvalue"), "-h", "-H", "-df", str(path)], capture_output=True, env=env)
    if info.returncode or px.returncode or "bad header" in info.stdout:
        return None
    m = re.search(r"([-+])([XY])\s+(\d+)\s+([-+])([XY])\s+(\d+)", info.stdout)
    if not m:
        return None
    major_sign, major, n_major, minor_sign, _, n_minor = m.groups()
    x_major = major == "X"
    w, h = (int(n_major), int(n_minor)) if x_major else (int(n_minor), int(n_major))
    raw = np.frombuffer(px.stdout, dtype=np.float32)
    if raw.size != w * h * 3:
        return None
    scan = raw.reshape((w, h, 3) if x_major else (h, w, 3))
    return from_file_order(scan, x_major, major_sign == "+", minor_sign == "+")
