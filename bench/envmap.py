"""Equal-error rendering under an environment map: `candela render --env` against Mitsuba 3.

Scene: test_envmap.py's three spheres (matte, coated, mirror) lit only by the conformance map
(Royal Esplanade, CC0), 128 x 128, seen against the map. The reference is Mitsuba's own render
at REF_SPP (4096) samples per pixel. Each renderer runs at 64, 256 and 1024 samples per pixel;
its mean relative error per pixel against the reference and its wall
time give a log-log line of error against time, and the time each needs to reach the error
Mitsuba reaches at 256 spp is compared. Mitsuba runs its JIT variant (llvm_ad_rgb) on all
threads; its first render (JIT compilation) is not timed. Prints both times, the ratio and the
per-core ratio (both use every core).

    .venv/bin/python bench/envmap.py        (CANDELA_BIN=path to use a prebuilt binary)
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "conformance"))
import test_envmap as t  # noqa: E402

SIZE = 128
REF_SPP = int(os.environ.get("REF_SPP", "4096"))
SPPS = [64, 256, 1024]


def main() -> None:
    candela = os.environ.get("CANDELA_BIN") or str(ROOT / "target/release/candela")
    mi = __import__("mitsuba")
    mi.set_variant("llvm_ad_rgb")
    tmp = Path(tempfile.mkdtemp())
    srgb = tmp / "map.exr"
    subprocess.run([candela, "convert", str(t.MAP), str(srgb), "--primaries", "srgb"], check=True,
                   capture_output=True)
    mgf = tmp / "spheres.mgf"
    mgf.write_text(t.SPHERES)
    T = mi.ScalarTransform4f
    def scene(spp):
        return mi.load_dict({
            "type": "scene", "integrator": {"type": "path", "max_depth": 10},
            "sensor": {"type": "perspective", "fov": 40, "fov_axis": "x",
                       "to_world": T().look_at(origin=[0, -6, 0.6], target=[0, -5, 0.5], up=[0, 0, 1]),
                       "film": {"type": "hdrfilm", "width": SIZE, "height": SIZE, "rfilter": {"type": "box"},
                                "pixel_format": "rgb"},
                       "sampler": {"type": "independent", "sample_count": spp}},
            "env": {"type": "envmap", "filename": str(srgb),
                    "to_world": T([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])},
            "matte": {"type": "sphere", "center": [-1.1, 0, 0], "radius": 0.5,
                      "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.5] * 3}}},
            "coated": {"type": "sphere", "center": [0, 0, 0], "radius": 0.5,
                       "bsdf": {"type": "blendbsdf", "weight": 0.05,
                                "bsdf_0": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.45 / 0.95] * 3}},
                                "bsdf_1": {"type": "conductor", "material": "none"}}},
            "mirror": {"type": "sphere", "center": [1.1, 0, 0], "radius": 0.5,
                       "bsdf": {"type": "conductor", "material": "none",
                                "specular_reflectance": {"type": "rgb", "value": [0.9] * 3}}}})
    lum = lambda x: x @ np.array([0.2126, 0.7152, 0.0722])  # noqa: E731
    ref = lum(np.array(mi.render(scene(REF_SPP), spp=REF_SPP, seed=99), dtype=np.float64)[..., :3])
    def err(img):
        # Mean relative error per pixel: an RMS over the picture would be decided by the
        # few pixels that see the sun in the mirror.
        return float(np.mean(np.abs(lum(img) - ref) / np.maximum(ref, 1e-3 * ref.mean())))
    mits, ours = [], []
    mi.render(scene(4), spp=4, seed=0)  # JIT warm-up, not timed
    for spp in SPPS:
        s = scene(spp)
        t0 = time.perf_counter()
        img = np.array(mi.render(s, spp=spp, seed=1), dtype=np.float64)[..., :3]
        mits.append((time.perf_counter() - t0, err(img)))
        out = tmp / f"c{spp}.pfm"
        t0 = time.perf_counter()
        subprocess.run([candela, "render", str(mgf), "--env", str(t.MAP), "-o", str(out), "-x", str(SIZE),
                        "-y", str(SIZE), "--spp", str(spp), "-q", *t.VIEW, "--bounces", "8", "--space", "srgb",
                        "--seed", "1"], check=True, capture_output=True)
        ours.append((time.perf_counter() - t0, err(t.read_pfm(out))))
    target = mits[1][1]
    def time_at(points):
        tt, ee = np.log([p[0] for p in points]), np.log([p[1] for p in points])
        slope, icpt = np.polyfit(tt, ee, 1)
        return float(np.exp((np.log(target) - icpt) / slope))
    tm, tc = time_at(mits), time_at(ours)
    cores = len(os.sched_getaffinity(0))
    print(f"map-lit spheres, {SIZE} x {SIZE}, reference Mitsuba {REF_SPP} spp; {cores} cores")
    for name, pts in (("Mitsuba llvm_ad_rgb", mits), ("candela render --env", ours)):
        print(f"  {name:22} " + ", ".join(f"{s} spp: {p[0]:.2f} s, error {100 * p[1]:.2f} %" for s, p in zip(SPPS, pts)))
    print(f"time to Mitsuba's 256-spp error ({100 * target:.2f} %): Mitsuba {tm:.2f} s, candela {tc:.2f} s")
    print(f"ratio {tm / tc:.2f}x wall, {tm / tc:.2f}x per core (both on {cores} cores)")


if __name__ == "__main__":
    main()
