"""Environment maps as light (`render --env`, `trace --env`) against Radiance and Mitsuba 3.

Map: ``conformance/envmaps/royal_esplanade_1k.hdr`` (a real CC0 Poly Haven panorama, see
``SOURCES.md``), in candela's latitude-longitude convention: x east, y north, z up; azimuth from
north towards east across the picture (the left edge north, the middle south), the top row
the zenith.

* Irradiance at the origin of an empty scene facing up, north, east, south and west:
  ``candela trace -I --env`` within 1 % of a direct quadrature of the map's pixels (numpy) and
  within 2 % of ``rtrace -I -ab 1 -aa 0 -ad 262144`` with the map as a ``colorpict`` glow through
  a ``.cal`` file that applies the same convention.
* Rendering: three spheres (matte grey, grey with a 5 % mirror coat, a 90 % mirror) lit only by
  the map and seen against it, rendered by candela and by Mitsuba 3 (``envmap`` emitter,
  ``path`` integrator, RGB variant): mean colour within Delta E94 1 and 8 x 8 blocks within 5 %.
  Mitsuba's envmap reads direction (x, y, z) at u = atan2(x, -z) / 2 pi, v = acos(y) / pi in its
  local frame; candela's (X east, Y north, Z up) at u = atan2(X, Y) / 2 pi, v = acos(Z) / pi, so
  the envmap's ``to_world`` is the rotation taking local (x, y, z) to world (x, -z, y). Mitsuba's
  RGB mode is linear sRGB, so it gets the map converted to sRGB primaries by candela (the same
  conversion candela applies when it reads the map).
* Bad maps (NaN, negative, not 2:1) are refused with the file named.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

import render_reference as rr

from pictures import read_pfm, set_rgb_variant

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
MAP = HERE / "envmaps" / "royal_esplanade_1k.hdr"
RADIANCE_BIN = ROOT / ".venv/lib/python3.11/site-packages/pyradiance/bin"
RADIANCE_LIB = ROOT / ".venv/lib/python3.11/site-packages/pyradiance/lib"
NORMALS = [(0, 0, 1), (0, 1, 0), (1, 0, 0), (0, -1, 0), (-1, 0, 0)]
RESULTS: list[str] = []

LATLONG_CAL = """{ candela's latitude-longitude convention: azimuth from north (+y) towards east
  (+x), top row the zenith; Radiance picture coordinates have v up and a 2:1 picture
  spans 0..2 in u. }
map_u = mod(atan2(Dx, Dy) / PI + 2, 2);
map_v = 1 - acos(Dz) / PI;
"""

SPHERES = """# Three spheres lit by an environment map alone.
m matte =
\tc
\trd 0.5
m coated =
\tc
\trd 0.45
\trs 0.05 0
m mirror =
\tc
\trs 0.9 0
v a =
\tp -1.1 0 0
v b =
\tp 0 0 0
v c =
\tp 1.1 0 0
m matte
sph a 0.5
m coated
sph b 0.5
m mirror
sph c 0.5
"""
VIEW = ["-vtv", "-vp", "0", "-6", "0.6", "-vd", "0", "1", "-0.1", "-vu", "0", "0", "1", "-vh", "40", "-vv", "40"]
SIZE = 64


def tool(name):
    if not (RADIANCE_BIN / name).exists():
        pytest.skip(f"Radiance {name} not installed in .venv (pyradiance)")
    return str(RADIANCE_BIN / name)


def map_luminance():
    p = subprocess.run([tool("pvalue"), "-h", "-H", "-df", "-o", str(MAP)], capture_output=True, check=True)
    h, w = 512, 1024
    rgb = np.frombuffer(p.stdout, "<f4").reshape(h, w, 3).astype(np.float64)
    return rgb @ np.array([0.265, 0.670, 0.065]) * 179.0


def quadrature(normal):
    lum = map_luminance()
    h, w = lum.shape
    j, i = np.mgrid[0:h, 0:w]
    phi = 2 * np.pi * (i + 0.5) / w
    th = np.pi * (j + 0.5) / h
    omega = (np.cos(np.pi * j / h) - np.cos(np.pi * (j + 1) / h)) * 2 * np.pi / w
    d = np.stack([np.sin(th) * np.sin(phi), np.sin(th) * np.cos(phi), np.cos(th)], -1)
    return float((lum * np.maximum(d @ np.array(normal, float), 0) * omega).sum())


@pytest.fixture(scope="module")
def irradiance(candela_bin, tmp_path_factory):
    d = tmp_path_factory.mktemp("envmap")
    (d / "latlong.cal").write_text(LATLONG_CAL)
    (d / "env.rad").write_text(
        f"void colorpict envmap\n7 red green blue {MAP} latlong.cal map_u map_v\n0\n0\n"
        "envmap glow env_glow\n0\n0\n4 1 1 1 0\nenv_glow source sky\n0\n0\n4 0 0 1 360\n")
    octree = subprocess.run([tool("oconv"), "env.rad"], cwd=d, env=rr.radiance_env(), capture_output=True, check=True).stdout
    (d / "env.oct").write_bytes(octree)
    rays = "".join(f"0 0 0 {x} {y} {z}\n" for x, y, z in NORMALS)
    p = subprocess.run([tool("rtrace"), "-h", "-I", "-ab", "1", "-aa", "0", "-ad", "262144", "-lw", "1e-8",
                        "env.oct"], cwd=d, env=rr.radiance_env(), input=rays.encode(), capture_output=True, check=True)
    rad = np.array(p.stdout.split(), float).reshape(-1, 3) @ np.array([47.435, 119.93, 11.635])
    (d / "empty.mgf").write_text("# nothing but the environment\n")
    p = subprocess.run([str(candela_bin), "trace", str(d / "empty.mgf"), "--env", str(MAP), "-I", "--lux",
                        "--spp", "65536", "--space", "radiance"], input=rays, capture_output=True, text=True,
                       check=True)
    ours = np.array(p.stdout.split(), float)
    return ours, rad, np.array([quadrature(n) for n in NORMALS])


def test_irradiance_matches_quadrature_and_rtrace(irradiance):
    ours, rad, quad = irradiance
    for n, o, r, q in zip(NORMALS, ours, rad, quad):
        RESULTS.append(f"irradiance facing {n}: quadrature {q:.1f} lx, candela {o / q - 1:+.2%}, rtrace {r / q - 1:+.2%}")
    assert np.all(np.abs(ours / quad - 1) < 0.01), RESULTS[-5:]
    assert np.all(np.abs(ours / rad - 1) < 0.02), RESULTS[-5:]


def lab(xyz, white):
    f = lambda t: np.where(t > (6 / 29) ** 3, np.cbrt(t), t / (3 * (6 / 29) ** 2) + 4 / 29)  # noqa: E731
    x, y, z = (f(xyz[..., k] / white[k]) for k in range(3))
    return np.stack([116 * y - 16, 500 * (x - y), 200 * (y - z)], -1)


def de94(a, b):
    dl = a[0] - b[0]
    c1, c2 = np.hypot(a[1], a[2]), np.hypot(b[1], b[2])
    dc = c1 - c2
    dh2 = max((a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2 - dc**2, 0.0)
    return float(np.sqrt(dl**2 + (dc / (1 + 0.045 * c1)) ** 2 + dh2 / (1 + 0.015 * c1) ** 2))


SRGB_TO_XYZ = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])


def test_map_lit_spheres_match_mitsuba(candela_bin, tmp_path):
    mi, variant = set_rgb_variant()
    srgb_map = tmp_path / "map_srgb.exr"
    subprocess.run([str(candela_bin), "convert", str(MAP), str(srgb_map), "--primaries", "srgb"], check=True,
                   capture_output=True)
    mgf = tmp_path / "spheres.mgf"
    mgf.write_text(SPHERES)
    out = tmp_path / "ours.pfm"
    subprocess.run([str(candela_bin), "render", str(mgf), "--env", str(MAP), "-o", str(out), "-x", str(SIZE),
                    "-y", str(SIZE), "--spp", "1024", "-q", *VIEW, "--bounces", "8", "--space", "srgb"],
                   check=True, capture_output=True)
    ours = read_pfm(out)
    T = mi.ScalarTransform4f
    to_world = T([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
    camera_target = [0, -6 + 1.0, 0.6 - 0.1]
    scene = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 10},
        "sensor": {
            "type": "perspective", "fov": 40, "fov_axis": "x",
            "to_world": T().look_at(origin=[0, -6, 0.6], target=camera_target, up=[0, 0, 1]),
            "film": {"type": "hdrfilm", "width": SIZE, "height": SIZE, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": 1024},
        },
        "env": {"type": "envmap", "filename": str(srgb_map), "to_world": to_world},
        "matte": {"type": "sphere", "center": [-1.1, 0, 0], "radius": 0.5,
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.5, 0.5, 0.5]}}},
        "coated": {"type": "sphere", "center": [0, 0, 0], "radius": 0.5,
                   "bsdf": {"type": "blendbsdf", "weight": 0.05,
                            "bsdf_0": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.45 / 0.95] * 3}},
                            "bsdf_1": {"type": "conductor", "material": "none"}}},
        "mirror": {"type": "sphere", "center": [1.1, 0, 0], "radius": 0.5,
                   "bsdf": {"type": "conductor", "material": "none",
                            "specular_reflectance": {"type": "rgb", "value": [0.9, 0.9, 0.9]}}},
    }
    theirs = np.array(mi.render(mi.load_dict(scene), spp=1024), dtype=np.float64)[..., :3]
    assert ours.shape == theirs.shape
    xyz_t = theirs @ SRGB_TO_XYZ.T
    xyz_o = ours @ SRGB_TO_XYZ.T
    white = xyz_t.reshape(-1, 3).mean(0) / xyz_t[..., 1].mean() * np.percentile(xyz_t[..., 1], 99)
    de = de94(lab(xyz_o.reshape(-1, 3).mean(0), white), lab(xyz_t.reshape(-1, 3).mean(0), white))
    bo = xyz_o[..., 1].reshape(8, 8, 8, 8).mean((1, 3))
    bt = xyz_t[..., 1].reshape(8, 8, 8, 8).mean((1, 3))
    blocks = np.abs(bo / bt - 1)
    RESULTS.append(f"spheres vs Mitsuba 3 ({variant}): mean colour dE94 {de:.3f}, "
                   f"8x8 blocks worst {100 * blocks.max():.2f} %, median {100 * np.median(blocks):.2f} %")
    assert de <= 1.0 and blocks.max() <= 0.05, RESULTS[-1]


@pytest.mark.parametrize("case", ["nan", "negative", "square"])
def test_bad_maps_are_refused(candela_bin, tmp_path, case):
    w, h = (8, 8) if case == "square" else (8, 4)
    rgb = np.full((h, w, 3), 0.5, np.float32)
    if case == "nan":
        rgb[1, 2, 0] = np.nan
    if case == "negative":
        rgb[2, 3, 1] = -1.0
    pfm = tmp_path / f"{case}.pfm"
    pfm.write_bytes(f"PF\n{w} {h}\n-1.0\n".encode() + rgb[::-1].tobytes())
    (tmp_path / "empty.mgf").write_text("#\n")
    p = subprocess.run([str(candela_bin), "trace", str(tmp_path / "empty.mgf"), "--env", str(pfm), "-I"],
                       input="0 0 0 0 0 1\n", capture_output=True, text=True)
    assert p.returncode != 0 and f"{case}.pfm" in p.stderr, p.stderr
    assert "panicked" not in p.stderr


def test_zz_summary():
    print("\nenvironment map conformance:")
    for line in RESULTS:
        print("  " + line)
