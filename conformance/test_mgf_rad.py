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
        # oconv runs `!xform` lines through the shell
        self.env["PATH"] = f"{bin_dir}:{self.env.get('PATH', '')}"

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


def same_prims(got, ref, tol, what, dielectric_gain=1.0):
    """Same primitives in the same order. `dielectric_gain` widens the tolerance of
    dielectric colours, which mgf2rad raises to the power 200: after a round trip through
    MGF's 6-decimal chromaticities a last-digit difference grows that much."""
    assert len(got) == len(ref), f"{what}: {len(got)} vs {len(ref)}: {[p[1:3] for p in got]} / {[p[1:3] for p in ref]}"
    for a, b in zip(got, ref):
        assert a[:4] == b[:4], f"{what}: {a[:4]} vs {b[:4]}"
        assert a[4].shape == b[4].shape, f"{what} {a[2]}: {a[4]} vs {b[4]}"
        if a[4].size:
            # relative above 1: a dielectric's colour is raised to the power 200
            err = np.abs(a[4] - b[4]) / np.maximum(1.0, np.abs(b[4]))
            t = tol * (dielectric_gain if a[1] == "dielectric" else 1.0)
            assert np.max(err) <= t, f"{what} {a[2]}: {a[4]} vs {b[4]}"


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
MATERIAL_LIST = [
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
]
# the materials that mgf2rad writes as WGMDfunc, which rad2mgf cannot read back
WGMD = {"copper", "wgmd", "clash"}


def material_scene(items):
    return VERTS + "".join(
        f"m {name} =\n{body}\nxf -t {3 * i} 0 0\nsph o 0.5\nf q0 q1 q2 q3\nxf\n"
        for i, (name, body) in enumerate(items))


MATERIALS = material_scene(MATERIAL_LIST)
SMOOTH = (
    "v a =\n\tp 0 0 0\n\tn 0 0 1\nv b =\n\tp 1 0 0\n\tn 0 .3 1\nv c =\n\tp 1 1 0\n\tn .2 0 1\n"
    "v d =\n\tp 0 1 0.1\n\tn 0 0 1\nf a b c\nf a b c d\n"
    "v e =\n\tp 2 0 0\n\tn 0 0 -1\nv f =\n\tp 3 0 0\n\tn 0 0 -1\nv g =\n\tp 3 1 0\n\tn 0 0 -1\n"
    "f e f g\nv h =\n\tp 4 0 0\n\tn 0 0 1\nv i =\n\tp 5 0 0\n\tn 0 0 1\nv j =\n\tp 6 0 0\n\tn 0 0 1\n"
    "f h i j\nxf -mz -t 0 0 2\nf a b c\nxf\n"
)

# the seed's 3x4x5 array of spheres moved to (15, 30, 45) (App. B, xf)
SEED_ARRAY = ("v v0 =\n\tp 0 0 0\nm glow =\n\ted 100\n"
              "xf -a 3 -t 1 0 0 -a 4 -t 0 1 0 -a 5 -t 0 0 1 -i 1 -t 15 30 45\nsph v0 0.1\nxf\n")

TO_RAD = {
    "seed_sphere_array": (SEED_ARRAY, []),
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


# what `ies2rad hlrs2gna.ies` would have left beside the scene: a stand-in luminaire
FIXTURE = ("void light fixture_lamp\n0\n0\n3 40 40 40\n"
           "fixture_lamp polygon lens\n0\n0\n12 -.3 -.6 0 -.3 .6 0 .3 .6 0 .3 -.6 0\n")


def test_seed_room_matches_mgf2rad(candela_bin, rad, tmp_path):
    """The seed's room with six file cabinets and ten IES fixtures (App. B 2.3; include,
    arrays, and `ies` placed with `!xform` when ies2rad's output is there)."""
    for f in ("room.mgf", "filecab.inc"):
        (tmp_path / f).write_text((SCENES / f).read_text())
    (tmp_path / "hlrs2gna.rad").write_text(FIXTURE)
    got, ref = to_rad_pair(candela_bin, rad, tmp_path, tmp_path / "room.mgf", [])
    gx = [l for l in got.splitlines() if l.startswith("!xform")]
    rx = [l for l in ref.splitlines() if l.startswith("!xform")]
    assert gx == rx and len(gx) == 1, (gx, rx)
    gm, gg = split(prims(got))
    rm, rg = split(prims(ref))
    assert len(rg) > 100
    same_prims(gm, rm, MAT_TOL, "materials")
    same_prims(gg, rg, GEO_TOL, "geometry")
    same_hits(rad, tmp_path / "got.rad", tmp_path / "ref.rad")


def test_ies_xform_lines_match_mgf2rad(candela_bin, rad, tmp_path):
    """`ies` with its own and enclosing transforms (arrays too) when ies2rad's output is
    there: the same `!xform` lines as mgf2rad's (without `-m`, which mgf2rad passes on to
    xform, where it means a modifier)."""
    (tmp_path / "lamp.rad").write_text(FIXTURE)
    (tmp_path / "i.mgf").write_text(
        "o room\nxf -t 1 0 0 -rz 30\nies lamp.ies -t 0 0 3 -a 2 -t 1 0 0\nxf\n"
        "xf -a 2 -t 0 5 0 -a 3 -t 2 0 0 -i 1 -s 2\no fix\nies sub/lamp.ies -rz 90\no\nxf\n"
        "ies lamp.ies\no\n")
    got, ref = to_rad_pair(candela_bin, rad, tmp_path, tmp_path / "i.mgf", [])
    gx = [l for l in got.splitlines() if l.startswith("!xform")]
    rx = [l for l in ref.splitlines() if l.startswith("!xform")]
    assert gx == rx and len(gx) == 8, (gx, rx)
    assert np.allclose(bbox(rad, tmp_path / "got.rad"), bbox(rad, tmp_path / "ref.rad"))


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


# ---------------------------------------------------------------- from-rad vs rad2mgf

RAD_SCENE = """# materials of every kind rad2mgf converts
void plastic red
0
0
5 .6 .2 .1 .04 .05
void plastic2 aniso
4 0 0 1 .
0
6 .3 .3 .5 .03 .02 .06
void metal brass
0
0
5 .6 .5 .2 .8 .03
void metal2 brushed
4 0 1 0 .
0
6 .5 .5 .5 .9 .1 .2
void trans shade
0
0
7 .7 .7 .6 .02 .05 .5 .2
void trans2 shade2
4 0 0 1 .
0
8 .7 .6 .6 .03 .05 .1 .4 .3
void glass window
0
0
3 .86 .9 .88
void glass flint
0
0
4 .9 .9 .9 1.62
void dielectric water
0
0
5 .98 .99 .995 1.33 0
void mirror silver
0
0
3 .9 .9 .9
void light bulb
0
0
3 50 45 30
void glow neon
0
0
4 2 .5 .5 0
void spotlight spot
0
0
7 100 100 100 30 0 0 -1
void illum window_light
1 window
0
3 1 1 1
void brightfunc dirt
2 dirt dirt.cal
0
0
dirt alias grime red
red polygon floor.1
0
0
12 0 0 0  4 0 0  4 3 0  0 3 0
brass sphere knob
0
0
4 1 1 1 .5
aniso bubble hollow
0
0
4 3 2 1 .3
brushed cylinder post
0
0
7 2 2 0 2 2 2 .1
shade tube pipe
0
0
7 0 0 2 4 0 2 .05
window cone shade.1
0
0
8 1 2 2.5 1 2 2 .2 .6
flint cup lamp.shade
0
0
8 3 1 2.5 3 1 2 .3 .1
water ring disc
0
0
8 2 1 .01 0 0 1 0 .8
shade2 ring washer
0
0
8 2 1 .5 0 .6 .8 .9 .3
silver polygon mirror.1
0
0
9 0 3 0  4 3 0  4 3 2
bulb sphere bulb.1
0
0
4 1 1 2.8 .1
neon cylinder tube.1
0
0
7 0 0 2.9 4 0 2.9 .02
spot ring spot.1
0
0
8 3 2 2.99 0 0 -1 0 .1
window_light polygon skylight.1
0
0
12 1 1 3  2 1 3  2 2 3  1 2 3
grime polygon 9patch
0
0
9 0 0 .001 1 0 .001 1 1 .001
"""


def stats_of(candela_bin, path):
    """`candela mgf stats`: the summary lines (text, numbers) and the material table."""
    text = ours(candela_bin, "mgf", "stats", path)
    keep = []
    for l in text.splitlines():
        if l.startswith("  ") or "entities" in l:
            continue
        words = l.replace("[", " ").replace("]", " ").replace("(", " ").split()
        nums = []
        for w in words:
            try:
                nums.append(float(w))
            except ValueError:
                pass
        keep.append((l.split(":")[0], np.array(nums)))
    mats = {l.split()[0]: [float(x) for x in l.split()[1:]] for l in text.splitlines()
            if l.startswith("  ") and len(l.split()) == 5}
    return keep, mats


def same_stats(a, b):
    """Same summary: counts and box exact to 1e-6, area and flux to 1e-3 relative
    (rad2mgf writes ed with 4 digits)."""
    assert [k for k, _ in a] == [k for k, _ in b]
    for (k, x), (_, y) in zip(a, b):
        assert x.shape == y.shape and np.allclose(x, y, rtol=1e-3, atol=1e-6), (k, x, y)


@pytest.mark.parametrize("unit", ["m", "c"])
def test_from_rad_matches_rad2mgf(candela_bin, rad, tmp_path, unit):
    (tmp_path / "scene.rad").write_text(RAD_SCENE)
    ref = rad("rad2mgf", f"-d{unit}", "scene.rad", cwd=tmp_path)
    got = ours(candela_bin, "mgf", "from-rad", "-d", unit, "scene.rad", cwd=tmp_path)
    (tmp_path / "ref.mgf").write_text(ref)
    (tmp_path / "got.mgf").write_text(got)
    # read back by our parser: same faces, area, bounding box and materials
    gs, gmats = stats_of(candela_bin, tmp_path / "got.mgf")
    rs, rmats = stats_of(candela_bin, tmp_path / "ref.mgf")
    same_stats(gs, rs)
    assert gmats.keys() == rmats.keys() and len(gmats) >= 10
    for k in gmats:
        assert np.allclose(gmats[k], rmats[k], rtol=1e-3, atol=1e-4), (k, gmats[k], rmats[k])
    # and by Radiance's mgf2rad: the same primitives
    gp = prims(rad("mgf2rad", "got.mgf", cwd=tmp_path))
    rp = prims(rad("mgf2rad", "ref.mgf", cwd=tmp_path))
    gm, gg = split(gp)
    rm, rg = split(rp)
    assert len(gg) == 15
    same_prims(gm, rm, MAT_TOL, "materials", dielectric_gain=200)
    same_prims(gg, rg, GEO_TOL, "geometry")


def test_from_rad_round_trip_of_to_rad(candela_bin, rad, tmp_path):
    """Shapes through to-rad then from-rad, against mgf2rad then rad2mgf."""
    (tmp_path / "s.mgf").write_text(
        SHAPES + material_scene([m for m in MATERIAL_LIST if m[0] not in WGMD]))
    (tmp_path / "s.rad").write_text(rad("mgf2rad", "s.mgf", cwd=tmp_path))
    ref = rad("rad2mgf", "s.rad", cwd=tmp_path)
    got = ours(candela_bin, "mgf", "from-rad", "s.rad", cwd=tmp_path)
    (tmp_path / "ref.mgf").write_text(ref)
    (tmp_path / "got.mgf").write_text(got)
    same_stats(stats_of(candela_bin, tmp_path / "got.mgf")[0],
               stats_of(candela_bin, tmp_path / "ref.mgf")[0])
    gm, gg = split(prims(rad("mgf2rad", "got.mgf", cwd=tmp_path)))
    rm, rg = split(prims(rad("mgf2rad", "ref.mgf", cwd=tmp_path)))
    same_prims(gm, rm, MAT_TOL, "materials", dielectric_gain=200)
    same_prims(gg, rg, GEO_TOL, "geometry")


# ---------------------------------------------------------------- from-obj vs obj2rad

FLAT_OBJ = """# faces without normals: obj2rad writes each as one polygon, as ours does
o box
v 0 0 0
v 2 0 0
v 2 1 0
v 0 1 0
v 0 0 1
v 2 0 1
v 2 1 1
v 0 1 1
vt 0 0
vt 1 0
vt 1 1
g base
usemtl grey
f 1 4 3 2
f 5/1 6/2 7/3 8/1
g walls
f 1 2 6 5
f 2 3 7 6
f 3/1/ 4/2/ 8/3/ 7/1/
f -4 -8 -5 -1
o hex
v 3 0 0
v 4 0 0
v 4.5 0.8 0
v 4 1.6 0
v 3 1.6 0
v 2.5 0.8 0
usemtl grey
f -6 -5 -4 -3 -2 -1
"""


def obj_pair(candela_bin, rad, work, obj):
    ref = rad("obj2rad", obj.name, cwd=work)
    mgf = ours(candela_bin, "mgf", "from-obj", obj.name, cwd=work)
    (work / "got.mgf").write_text(mgf)
    got = ours(candela_bin, "mgf", "to-rad", "got.mgf", cwd=work)
    # obj2rad names modifiers it leaves to the user to define
    mats = "".join(f"void plastic {m}\n0\n0\n5 .5 .5 .5 0 0\n"
                   for m in sorted({p[0] for p in prims(ref)} - {"Phong", "void"}))
    (work / "ref.rad").write_text(mats + ref)
    (work / "got.rad").write_text(got)
    return prims(got), prims(ref)


def test_from_obj_flat_matches_obj2rad(candela_bin, rad, tmp_path):
    (tmp_path / "flat.obj").write_text(FLAT_OBJ)
    got, ref = obj_pair(candela_bin, rad, tmp_path, tmp_path / "flat.obj")
    gpoly = [p for p in got if p[1] == "polygon"]
    rpoly = [p for p in ref if p[1] == "polygon"]
    assert len(gpoly) == len(rpoly) == 7
    for a, b in zip(gpoly, rpoly):
        assert a[4].shape == b[4].shape and np.allclose(a[4], b[4], atol=GEO_TOL)
    assert np.allclose(bbox(rad, tmp_path / "got.rad"), bbox(rad, tmp_path / "ref.rad"))
    same_hits(rad, tmp_path / "got.rad", tmp_path / "ref.rad")


def test_from_obj_with_normals_and_mtl(candela_bin, rad, tmp_path):
    """Normals, negative indices, groups and MTL materials. obj2rad splits every face with
    normals into triangles; ours keeps a face whose normals are its own as one polygon
    (as mgf2rad does), so surfaces, not polygon counts, are compared, and the smoothed
    triangles (Phong texfunc) must agree."""
    for f in ("model.obj", "model.mtl"):
        (tmp_path / f).write_text((SCENES / f).read_text())
    got, ref = obj_pair(candela_bin, rad, tmp_path, tmp_path / "model.obj")
    gt = [p for p in got if p[1] == "texfunc"]
    rt = [p for p in ref if p[1] == "texfunc"]
    assert len(gt) == len(rt) == 1
    assert np.allclose(gt[0][4], rt[0][4], atol=1e-6)
    assert np.allclose(bbox(rad, tmp_path / "got.rad"), bbox(rad, tmp_path / "ref.rad"))
    same_hits(rad, tmp_path / "got.rad", tmp_path / "ref.rad")
    # the MTL mapping: Kd -> plastic colour, Ks/Ns -> specularity and roughness,
    # Ke -> light, d/Ni -> glass
    types = {p[2]: (p[1], p[4]) for p in got if p[1] in MATERIAL_TYPES}
    assert types["red"][0] == "plastic"
    assert abs(types["red"][1][4] - (2 / 50) ** 0.5) < 1e-6
    assert types["shiny"][0] == "metal"
    assert types["lamp"][0] == "light"
    assert types["glassy"][0] == "glass" and abs(types["glassy"][1][3] - 1.5) < 1e-6


def random_material(rnd, i):
    """A random legal MGF material (reflectance plus transmittance at most 1)."""
    lines = [f"m rm{i} ="]
    if rnd.random() < 0.3:
        lines.append("\tsides 1")
    if rnd.random() < 0.4:
        lines.append(f"\tir {rnd.uniform(1.0, 1.8):.3f} 0")
    parts = {k: rnd.random() if rnd.random() < 0.6 else 0.0 for k in ("rd", "td", "rs", "ts")}
    total = sum(parts.values())
    scale = rnd.uniform(0.3, 0.99) / total if total > 0 else 0.0
    for k in ("rd", "td", "rs", "ts"):
        v = parts[k] * scale
        if v <= 0:
            continue
        lines.append("\tc")
        if rnd.random() < 0.5:
            x, y = rnd.uniform(0.25, 0.45), rnd.uniform(0.25, 0.45)
            lines.append(f"\t\tcxy {x:.4f} {y:.4f}")
        rough = f" {rnd.choice([0, 0.005, 0.05, 0.2]):g}" if k in ("rs", "ts") else ""
        lines.append(f"\t{k} {v:.4f}{rough}")
    if rnd.random() < 0.15:
        lines.append("\tc\n\t\tcct " + str(rnd.randint(2000, 9000)))
        lines.append(f"\ted {rnd.uniform(1, 2000):.2f}")
    return "\n".join(lines) + "\n"


def random_to_rad_scene(seed):
    rnd = random.Random(seed)
    out = [VERTS]
    for i in range(14):
        out.append(random_material(rnd, i))
        x, y, z = (rnd.uniform(-5, 5) for _ in range(3))
        nx, ny, nz = (rnd.uniform(-1, 1) for _ in range(3))
        out.append(f"v a{i} =\n\tp {x:.5f} {y:.5f} {z:.5f}\n\tn {nx:.5f} {ny:.5f} {nz:.5f}\n")
        out.append(f"v b{i} =\n\tp {x + rnd.uniform(.5, 2):.5f} {y:.5f} {z + rnd.uniform(.5, 2):.5f}\n")
        close = rnd.random() < 0.4
        if close:
            mirror = rnd.choice(["", " -mx", " -my"])
            out.append(f"xf -rz {rnd.uniform(0, 360):.3f}{mirror} -s {rnd.uniform(.5, 2):.3f}"
                       f" -t {rnd.uniform(-3, 3):.4f} 0 1\n")
        r1, r2 = sorted([rnd.uniform(.1, 1), rnd.uniform(1.1, 2)])
        out.append(rnd.choice([
            f"sph a{i} {r2:.5f}\n", f"cyl a{i} {r1:.5f} b{i}\n", f"cone a{i} {r1:.5f} b{i} {r2:.5f}\n",
            f"ring a{i} {r1:.5f} {r2:.5f}\n", f"torus a{i} {r1:.5f} {r2:.5f}\n",
            "f q0 q1 q2 q3\n", "prism q0 q1 q2 q3 0.5\n", f"sph a{i} -{r1:.5f}\n",
        ]))
        if close:
            out.append("xf\n")
    return "".join(out)


@pytest.mark.parametrize("seed", range(6))
def test_random_scenes_match_mgf2rad(candela_bin, rad, tmp_path, seed):
    """Random materials (every mgf2rad branch) on random transformed shapes."""
    (tmp_path / "r.mgf").write_text(random_to_rad_scene(seed))
    got, ref = to_rad_pair(candela_bin, rad, tmp_path, tmp_path / "r.mgf", [])
    gm, gg = split(prims(got))
    rm, rg = split(prims(ref))
    same_prims(gm, rm, MAT_TOL, "materials")
    same_prims(gg, rg, GEO_TOL, "geometry")
    same_hits(rad, tmp_path / "got.rad", tmp_path / "ref.rad")
