"""Differential rendering (`candela composite`, Debevec 1998) against Mitsuba 3 as the camera.

The "real" world is rendered by Mitsuba 3 (``envmap`` emitter with the conformance map, ``path``
integrator, RGB): the plate is the local scene alone (a grey floor and a light grey box), the truth the
same world with a synthetic object in it (a 90 % mirror sphere and a white matte sphere touching
the floor, so that they cast shadows and reflect the box). ``candela composite`` gets Mitsuba's
plate, MGF models of the local scene and of the objects, and the map; its composite must match
Mitsuba's truth: mean within 2 % and every 8 x 8 block within 5 % outside the objects' pixels
(the objects' own pixels are candela's renders, checked by test_envmap.py's sphere test), and
the shadow must be there: the floor under the spheres must be darker in the composite than in
the plate by what the truth says, within 10 %.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from pictures import read_pfm, set_rgb_variant, write_pfm

HERE = Path(__file__).resolve().parent
MAP = HERE / "envmaps" / "royal_esplanade_1k.hdr"
SIZE = 96
SPP = 512
VIEW = ["-vtv", "-vp", "0", "-4", "2", "-vd", "0", "4", "-1.8", "-vu", "0", "0", "1", "-vh", "45", "-vv", "45"]

LOCAL = """# The real surfaces: a grey floor and a light grey box.
m floor =
\tc
\trd 0.4
m box =
\tc
\trd 0.6
v f1 =
\tp -3 -3 0
v f2 =
\tp 3 -3 0
v f3 =
\tp 3 3 0
v f4 =
\tp -3 3 0
m floor
f f1 f2 f3 f4
""" + "".join(
    f"v b{k} =\n\tp {x} {y} {z}\n" for k, (x, y, z) in enumerate(
        [(0.6, 0.4, 0), (1.4, 0.4, 0), (1.4, 1.2, 0), (0.6, 1.2, 0),
         (0.6, 0.4, 0.8), (1.4, 0.4, 0.8), (1.4, 1.2, 0.8), (0.6, 1.2, 0.8)])
) + """m box
f b4 b5 b6 b7
f b0 b1 b5 b4
f b1 b2 b6 b5
f b2 b3 b7 b6
f b3 b0 b4 b7
"""

OBJECTS = """# Synthetic objects: a mirror sphere and a white matte one on the floor.
m chrome =
\tc
\trs 0.9 0
m white =
\tc
\trd 0.8
v s1 =
\tp -0.5 0 0.5
v s2 =
\tp 0.5 -0.8 0.3
m chrome
sph s1 0.5
m white
sph s2 0.3
"""


def mitsuba_world(mi, srgb_map: Path) -> dict:
    T = mi.ScalarTransform4f
    scene = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 9},
        "sensor": {
            "type": "perspective", "fov": 45, "fov_axis": "x",
            "to_world": T().look_at(origin=[0, -4, 2], target=[0, 0, 0.2], up=[0, 0, 1]),
            "film": {"type": "hdrfilm", "width": SIZE, "height": SIZE, "rfilter": {"type": "box"},
                     "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": SPP},
        },
        "env": {"type": "envmap", "filename": str(srgb_map),
                "to_world": T([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])},
        "floor": {"type": "rectangle", "to_world": T().scale([3, 3, 1]),
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.4] * 3}}},
    }
    return scene


def box(mi, rgb):
    T = mi.ScalarTransform4f
    return {"type": "cube", "to_world": T().translate([1.0, 0.8, 0.4]).scale([0.4, 0.4, 0.4]),
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(rgb)}}}


def test_composite_matches_the_truth(candela_bin, tmp_path):
    mi, _ = set_rgb_variant()
    srgb_map = tmp_path / "map.exr"
    subprocess.run([str(candela_bin), "convert", str(MAP), str(srgb_map), "--primaries", "srgb"], check=True,
                   capture_output=True)
    plate_scene = mitsuba_world(mi, srgb_map)
    plate_scene["box"] = box(mi, [0.6, 0.6, 0.6])
    truth_scene = dict(plate_scene)
    truth_scene["chrome"] = {"type": "sphere", "center": [-0.5, 0, 0.5], "radius": 0.5,
                             "bsdf": {"type": "conductor", "material": "none",
                                      "specular_reflectance": {"type": "rgb", "value": [0.9] * 3}}}
    truth_scene["white"] = {"type": "sphere", "center": [0.5, -0.8, 0.3], "radius": 0.3,
                            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.8] * 3}}}
    plate = np.array(mi.render(mi.load_dict(plate_scene), spp=SPP, seed=1), dtype=np.float32)[..., :3]
    truth = np.array(mi.render(mi.load_dict(truth_scene), spp=SPP, seed=2), dtype=np.float64)[..., :3]
    # The plate as a photograph: a PFM of linear sRGB radiance, 179 cd/m2 per unit.
    pfm = tmp_path / "plate.pfm"
    write_pfm(pfm, plate)
    local, objects = tmp_path / "local.mgf", tmp_path / "objects.mgf"
    local.write_text(LOCAL)
    objects.write_text(OBJECTS)
    out = tmp_path / "composite.pfm"
    p = subprocess.run([str(candela_bin), "composite", "--plate", str(pfm), "--local", str(local), "--objects",
                        str(objects), "--env", str(MAP), "-o", str(out), "--spp", str(SPP), "--space", "srgb",
                        "--preview", str(tmp_path / "preview.png"), *VIEW], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    comp = read_pfm(out)
    lum = lambda x: x @ np.array([0.2126, 0.7152, 0.0722])  # noqa: E731
    # Object pixels: where the truth differs from the plate by a lot and the composite too
    # shows an object (both renderers' object silhouettes); kept out of the block test.
    objects_mask = np.abs(lum(truth) - lum(plate)) > 0.5 * np.maximum(lum(plate), 1e-3)
    keep = ~objects_mask
    mean = lum(comp)[keep].mean() / lum(truth)[keep].mean() - 1
    blocks = []
    for by in range(SIZE // 8):
        for bx in range(SIZE // 8):
            sl = (slice(8 * by, 8 * by + 8), slice(8 * bx, 8 * bx + 8))
            k = keep[sl]
            if k.mean() < 0.75:
                continue
            blocks.append(lum(comp[sl])[k].mean() / lum(truth[sl])[k].mean() - 1)
    blocks = np.abs(np.array(blocks))
    # The shadow: floor pixels darkened by the objects in the truth by more than 20 %.
    shadow = keep & (lum(truth) < 0.8 * lum(plate))
    darkening_truth = (lum(plate) - lum(truth))[shadow].mean()
    darkening_ours = (lum(plate) - lum(comp))[shadow].mean()
    print(f"\ncomposite vs Mitsuba truth: mean {100 * mean:+.2f} %, blocks worst {100 * blocks.max():.2f} % "
          f"of {len(blocks)}, shadow darkening {darkening_ours / darkening_truth:.3f} of the truth's "
          f"({shadow.sum()} pixels)")
    assert abs(mean) < 0.02
    assert blocks.max() < 0.05
    assert shadow.sum() > 20 and abs(darkening_ours / darkening_truth - 1) < 0.10
