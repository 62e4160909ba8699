"""Small helpers shared by the map-lit conformance tests (test_envmap.py, test_composite.py)
and bench/envmap.py: Mitsuba 3's RGB variant and float pictures."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest


def set_rgb_variant():
    """Mitsuba 3 in its JIT RGB variant (llvm_ad_rgb) where the JIT works, else scalar_rgb;
    skips the test when neither loads."""
    mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 is optional")
    for variant in ("llvm_ad_rgb", "scalar_rgb"):
        try:
            mi.set_variant(variant)
            if variant.startswith("llvm"):
                import drjit as dr
                dr.eval(dr.llvm.Float([1.0]) + 1)
            return mi, variant
        except Exception:  # noqa: BLE001 - no LLVM: fall back
            continue
    pytest.skip("no RGB Mitsuba variant works here")


def read_pfm(path: Path) -> np.ndarray:
    """A PFM picture as float RGB, top row first."""
    b = Path(path).read_bytes()
    parts = b.split(b"\n", 3)
    w, h = map(int, parts[1].split())
    scale = float(parts[2])
    a = np.frombuffer(parts[3], "<f4" if scale < 0 else ">f4").reshape(h, w, 3)
    return a[::-1].astype(np.float64)


def write_pfm(path: Path, rgb: np.ndarray) -> None:
    """Float RGB (top row first) as a little-endian PFM."""
    h, w, _ = rgb.shape
    Path(path).write_bytes(f"PF\n{w} {h}\n-1.0\n".encode() + np.ascontiguousarray(rgb[::-1], "<f4").tobytes())
