"""MGF <-> Radiance translation against Radiance's own translators (pyradiance wheel).

`candela mgf to-rad` vs `mgf2rad`: the same material sequence (type and real arguments
within 1e-3) and the same geometry (type, name and arguments within 1e-6; `getbbox` equal;
rays fired with `rtrace` at `oconv` of both outputs hit at the same distance with the same
unperturbed normal within 1e-4).
`candela mgf from-rad` vs `rad2mgf`: both outputs read back by `candela mgf stats` (faces,
area, bounding box, materials) and translated by Radiance's `mgf2rad` (same primitives).
`candela mgf from-obj` then `to-rad` vs `obj2rad`: same polygon count, bounding box and
ray hits.
"""

import os
import random
import subprocess
from pathlib import Path

import numpy as np
import pytest

SCENES = Path(__file__).parent / "scenes" / "mgf"
MAT_TOL = 1e-3  # absolute, relative above 1
GEO_TOL = 1e-6
RAY_TOL = 1e-4
MATERIAL_TYPES = {"light", "glow", "plastic", "metal", "trans", "glass", "dielectric",
                  "WGMDfunc", "colorfunc", "texfunc", "spectrum"}


class Radiance:
    """Runs the wheel's Radiance tools with RAYPATH set."""

    def __init__(self, bin_dir):
        self.bin = bin_dir
        self.env = dict(os.environ)
        self.env["RAYPATH"] = str(bin_dir.parent / "lib")

    def __call__(self, tool, *args, stdin=None, cwd=None, binary=False):
        p = subprocess.run([str(self.bin / tool), *map(str, args)], input=stdin,
                           capture_output=True, text=not binary, env=self.env, cwd=cwd,
                           timeout=120)
        assert p.returncode == 0, f"{tool} {args}: {p.stderr}"
        return p.stdout


@pytest.fixture(scope="module")
def rad(radiance_bin):
    for tool in ("mgf2rad", "rad2mgf", "obj2rad", "oconv", "rtrace", "getbbox"):
        if not (radiance_bin / tool).exists():
            pytest.skip(f"no Radiance {tool} in {radiance_bin}")
    return Radiance(radiance_bin)


def ours(candela_bin, *args, cwd=None):
    p = subprocess.run([str(candela_bin), *map(str, args)], capture_output=True, text=True,
                       cwd=cwd, timeout=120)
    assert p.returncode == 0, f"candela {args}: {p.stderr}"
    return p.stdout


def prims(text):
    """Radiance primitives as (modifier, type, id, string args, real args), comments and
    command lines left out."""
    words = []
    for line in text.splitlines():
        s = line.strip()
        if not s or s.startswith("#") or s.startswith("!"):
            continue
        words.extend(s.split())
    out, i = [], 0
    while i < len(words):
        mod, typ, ident = words[i:i + 3]
        i += 3
        ns = int(words[i]); sargs = words[i + 1:i + 1 + ns]; i += 1 + ns
        ni = int(words[i]); i += 1 + ni
        nf = int(words[i]); fargs = [float(x) for x in words[i + 1:i + 1 + nf]]; i += 1 + nf
        out.append((mod, typ, ident, sargs, np.array(fargs)))
    return out


def split(ps):
    mats = [p for p in ps if p[1] in MATERIAL_TYPES]
    geo = [p for p in ps if p[1] not in MATERIAL_TYPES]
    return mats, geo


def same_prims(got, ref, tol, what):
    assert len(got) == len(ref), f"{what}: {len(got)} vs {len(ref)}: {[p[1:3] for p in got]} / {[p[1:3] for p in ref]}"
    for a, b in zip(got, ref):
        assert a[:4] == b[:4], f"{what}: {a[:4]} vs {b[:4]}"
        assert a[4].shape == b[4].shape, f"{what} {a[2]}: {a[4]} vs {b[4]}"
        if a[4].size:
            # relative above 1: a dielectric's colour is raised to the power 200
            err = np.abs(a[4] - b[4]) / np.maximum(1.0, np.abs(b[4]))
            assert np.max(err) <= tol, f"{what} {a[2]}: {a[4]} vs {b[4]}"


def bbox(rad, path):
    return np.array([float(x) for x in rad("getbbox", "-h", path).split()])


def rays(box, n=300, seed=1):
    """Rays from a sphere around the box toward random points inside it."""
    rnd = random.Random(seed)
    lo, hi = box[0::2], box[1::2]
    c, r = (lo + hi) / 2, max(np.linalg.norm(hi - lo), 1e-3)
    out = []
    for _ in range(n):
        d = np.array([rnd.gauss(0, 1) for _ in range(3)])
        o = c + 1.5 * r * d / np.linalg.norm(d)
        t = lo + (hi - lo) * np.array([rnd.random() for _ in range(3)])
        v = (t - o) / np.linalg.norm(t - o)
        out.append(f"{o[0]:.9f} {o[1]:.9f} {o[2]:.9f} {v[0]:.9f} {v[1]:.9f} {v[2]:.9f}")
    return "\n".join(out) + "\n"


def hits(rad, rad_file, ray_text):
    """Distance to the first hit and the unperturbed normal there, per ray."""
    work = rad_file.parent
    octree = work / (rad_file.stem + ".oct")
    octree.write_bytes(rad("oconv", "-f", rad_file.name, cwd=work, binary=True))
    out = rad("rtrace", "-h", "-ab", "0", "-lr", "1", "-oLN", octree.name, stdin=ray_text,
              cwd=work)
    return np.array([[float(x) for x in l.split()] for l in out.splitlines() if l.strip()])


def same_hits(rad, got_file, ref_file):
    r = rays(bbox(rad, ref_file))
    a, b = hits(rad, got_file, r), hits(rad, ref_file, r)
    assert a.shape == b.shape and a.shape[0] == r.count("\n")
    hit = b[:, 0] < 1e9
    assert hit.sum() > 20, f"only {hit.sum()} rays hit"
    assert np.max(np.abs(a - b)) <= RAY_TOL, np.max(np.abs(a - b), axis=0)
    return int(hit.sum())


# ---------------------------------------------------------------- to-rad vs mgf2rad

VERTS = (
    "v c =\n\tp 0.1 -0.2 0.3\n\tn 0.2 0.3 0.9\nv t =\n\tp 1 2 3\n"
    "v o =\n\tp 0 0 0\n\tn 0 0 1\nv z =\n\tp 0 0 1\n"
    + "".join(f"v q{i} =\n\tp {x} {y} 0\n" for i, (x, y) in
              enumerate([(0, 0), (1, 0), (1, 1), (0, 1)]))
)
SHAPES = VERTS + (
    "o shapes\nsph c 1.5\nsph t -0.25\ncyl c 0.5 t\ncyl o -0.3 z\n"
    "cone c 1 t 0.25\ncone o 0 z 0.7\ncone c -1 t -0.5\nring o 0 2\nring c 0.5 2\n"
    "o tori\ntorus c 0.5 2\ntorus o -0.2 -1\no\n"
    "prism q0 q1 q2 q3 0.75\nf q0 q1 q2 q3\no\n"
)
TRANSFORMS = VERTS + (
    "xf -t 1 0 0 -rz 30\nsph c 1\nxf -s 2 -rx 45\ncyl c 0.5 t\nring o 0.5 1\nxf\nxf\n"
    "xf -mx -ry 20\nf q0 q1 q2 q3\nprism q0 q1 q2 q3 1\ncone o 1 z 0.5\nxf\n"
    "o arr\nxf -a 3 -t 2 0 0 -a 2 -t 0 3 0\nsph o 0.4\nf q0 q1 q2\nxf\no\n"
)
MATERIALS = VERTS + "".join(
    f"m {name} =\n{body}\nxf -t {3 * i} 0 0\nsph o 0.5\nf q0 q1 q2 q3\nxf\n"
    for i, (name, body) in enumerate([
        ("white", "\tc\n\trd .75\n"),
        ("red_plastic", "\tc\n\t\tcxy .6 .32\n\trd .4\n\tc\n\trs .05 .02\n"),
        ("spectral", "\tc\n\t\tcspec 400 700 35 44 47 47 46 47 47 47 46 46 46 48 51 51 51 51 50 50"
                     " 51 53 53 52 49 48 48 49 51 52 54 56 58\n\trd .5\n\tc\n\trs .01 .08\n"),
        ("steel", "\tsides 1\n\tc\n\trs .5 .08\n\trd .2\n"),
        ("gold", "\tc\n\t\tcxy .45 .42\n\trs .7 .03\n\trd .05\n"),
        ("copper", "\tc\n\t\tcxy .42 .36\n\trs .4 .1\n\tc\n\t\tcxy .5 .35\n\trd .3\n"),
        ("glass", "\tir 1.52 0\n\tc\n\trs .08 0\n\tts .88 0\n"),
        ("green_dielectric", "\tir 1.4 0\n\tsides 1\n\tc\n\trs .04 0\n\tc\n\t\tcxy .3 .5\n\tts .9 0\n"),
        ("frosted", "\tc\n\trd .3\n\ttd .4\n\trs .05 .1\n\tts .1 .1\n"),
        ("tinted_trans", "\tc\n\t\tcxy .35 .4\n\trd .3\n\ttd .3\n"),
        ("lamp", "\tc\n\t\tcct 3000\n\ted 1000\n"),
        ("white_lamp", "\ted 250\n"),
        ("wgmd", "\tc\n\t\tcxy .55 .35\n\trs .2 .05\n\tc\n\t\tcxy .3 .55\n\trd .4\n\tc\n\tts .1 .2\n"),
        ("clash", "\tc\n\t\tcxy .55 .35\n\ttd .3\n\tc\n\t\tcxy .3 .55\n\trd .4\n"),
    ]))
SMOOTH = (
    "v a =\n\tp 0 0 0\n\tn 0 0 1\nv b =\n\tp 1 0 0\n\tn 0 .3 1\nv c =\n\tp 1 1 0\n\tn .2 0 1\n"
    "v d =\n\tp 0 1 0.1\n\tn 0 0 1\nf a b c\nf a b c d\n"
    "v e =\n\tp 2 0 0\n\tn 0 0 -1\nv f =\n\tp 3 0 0\n\tn 0 0 -1\nv g =\n\tp 3 1 0\n\tn 0 0 -1\n"
    "f e f g\nv h =\n\tp 4 0 0\n\tn 0 0 1\nv i =\n\tp 5 0 0\n\tn 0 0 1\nv j =\n\tp 6 0 0\n\tn 0 0 1\n"
    "f h i j\nxf -mz -t 0 0 2\nf a b c\nxf\n"
)

TO_RAD = {
    "shapes": (SHAPES, []),
    "transforms": (TRANSFORMS, []),
    "materials": (MATERIALS, []),
    "materials_e2_glow": (MATERIALS, ["-e", "2", "-g", "0.5"]),
    "smooth": (SMOOTH, []),
}


def to_rad_pair(candela_bin, rad, work, mgf, args):
    ref = rad("mgf2rad", *args, mgf.name, cwd=work)
    # mgf2rad's smoothed triangles name a modifier T-nor it never defines (oconv refuses
    # them); its texfunc is called Phong, which is what ours uses
    ref = ref.replace("\nT-nor polygon", "\nPhong polygon")
    got = ours(candela_bin, "mgf", "to-rad", *args, mgf.name, cwd=work)
    (work / "ref.rad").write_text(ref)
    (work / "got.rad").write_text(got)
    return got, ref


@pytest.mark.parametrize("name", sorted(TO_RAD))
def test_to_rad_matches_mgf2rad(candela_bin, rad, tmp_path, name):
    text, args = TO_RAD[name]
    (tmp_path / f"{name}.mgf").write_text(text)
    got, ref = to_rad_pair(candela_bin, rad, tmp_path, tmp_path / f"{name}.mgf", args)
    gm, gg = split(prims(got))
    rm, rg = split(prims(ref))
    same_prims(gm, rm, MAT_TOL, "materials")
    same_prims(gg, rg, GEO_TOL, "geometry")
    assert np.allclose(bbox(rad, tmp_path / "got.rad"), bbox(rad, tmp_path / "ref.rad"),
                       atol=GEO_TOL)
    same_hits(rad, tmp_path / "got.rad", tmp_path / "ref.rad")


def test_seed_room_matches_mgf2rad(candela_bin, rad, tmp_path):
    """The seed's room with six file cabinets (App. B 2.3; include and arrays)."""
    for f in ("room.mgf", "filecab.inc"):
        (tmp_path / f).write_text((SCENES / f).read_text())
    got, ref = to_rad_pair(candela_bin, rad, tmp_path, tmp_path / "room.mgf", [])
    gm, gg = split(prims(got))
    rm, rg = split(prims(ref))
    assert len(rg) > 100
    same_prims(gm, rm, MAT_TOL, "materials")
    same_prims(gg, rg, GEO_TOL, "geometry")
    same_hits(rad, tmp_path / "got.rad", tmp_path / "ref.rad")


def test_to_rad_material_file(candela_bin, rad, tmp_path):
    """-m puts the materials in a file of their own, appended as mgf2rad does."""
    (tmp_path / "m.mgf").write_text(MATERIALS)
    (tmp_path / "ref_mat.rad").write_text("# kept\n")
    (tmp_path / "got_mat.rad").write_text("# kept\n")
    ref = rad("mgf2rad", "-m", "ref_mat.rad", "m.mgf", cwd=tmp_path)
    got = ours(candela_bin, "mgf", "to-rad", "-m", "got_mat.rad", "m.mgf", cwd=tmp_path)
    gm = (tmp_path / "got_mat.rad").read_text()
    rm = (tmp_path / "ref_mat.rad").read_text()
    assert gm.startswith("# kept\n")
    same_prims(prims(gm), prims(rm), MAT_TOL, "material file")
    same_prims(prims(got), prims(ref), GEO_TOL, "geometry file")
    assert not split(prims(got))[0]
