"""Writes the render-conformance scenes and the demo office (MGF 1.1, metres, z up).

  crates/candela-cli/src/demo_scene/office.mgf, office.vf, workplane.pts
  conformance/render_scenes/{cornell,ies_spot,skylit_room,glossy_metal}.mgf and .vf

The MGF files are this script's output, kept in the repository; edit here and re-run
(`python conformance/render_scenes/make_scenes.py` from the repository root). Colours are
Macbeth ColorChecker patches (N. Ohta's spectral reflectances, crates/candela-color/data/
colorchecker_ohta.csv) written as `cspec 380 780` with the 10 nm samples; each material's
`rd` is the patch's luminous reflectance Y (CIE 1931 2 deg, equal-energy weighting), which is
what MGF's rd means for a coloured diffuse material.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
CSV = ROOT / "crates/candela-color/data/colorchecker_ohta.csv"
CMF = ROOT / "crates/candela-color/data"


def load_patches():
    rows = [l for l in CSV.read_text().splitlines() if l and not l.startswith("#")]
    names = rows[0].split(",")[1:]
    data = np.array([[float(x) for x in r.split(",")] for r in rows[1:]])
    wl = data[:, 0]
    # CIE 1931 y-bar at 380..780 nm step 5 (from colour-science), for Y of each patch.
    import colour  # referee-side dependency, only needed to regenerate
    cmf = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    ybar = np.array([cmf[w][1] for w in wl])
    out = {}
    for i, n in enumerate(names):
        s = data[:, i + 1]
        short = n.split("_(")[0]
        out[short] = (s[::2], float((s * ybar).sum() / ybar.sum()))
    return out


PATCHES = None


class Mgf:
    def __init__(self, title):
        self.lines = [f"# {title}", "# Written by conformance/render_scenes/make_scenes.py; MGF 1.1, metres, z up.", ""]
        self.nv = 0
        self.faces = 0

    def w(self, s=""):
        self.lines.append(s)

    def color(self, patch):
        spec, y = PATCHES[patch]
        self.w(f"# ColorChecker {patch}, Y = {y:.3f}")
        self.w("\tc")
        self.w("\t\tcspec 380 780 " + " ".join(f"{v:.3f}" for v in spec))
        return y

    def diffuse(self, name, patch, rs=None, scale=1.0):
        self.w(f"m {name} =")
        y = self.color(patch)
        self.w(f"\trd {y * scale:.4f}")
        if rs:
            self.w("\tc")
            self.w(f"\trs {rs[0]} {rs[1]}")
        self.w()

    def vert(self, p, prefix="v"):
        self.nv += 1
        name = f"{prefix}{self.nv}"
        self.w(f"v {name} =\n\tp {p[0]:.4g} {p[1]:.4g} {p[2]:.4g}")
        return name

    def face(self, pts, normal, holes=()):
        """Polygon with the given outward normal (vertex order fixed to match), holes
        ordered the other way, as fh wants."""
        pts = orient(pts, normal)
        names = [self.vert(p) for p in pts]
        if not holes:
            self.w("f " + " ".join(names))
        else:
            parts = [" ".join(names)]
            for h in holes:
                h = orient(h, [-c for c in normal])
                parts.append(" ".join(self.vert(p) for p in h))
            self.w("fh " + " - ".join(parts))
        self.faces += 1

    def box(self, x0, y0, z0, x1, y1, z1):
        """Closed axis-aligned box as a prism (bottom face extruded upward)."""
        bottom = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0)]
        bottom = orient(bottom, (0, 0, -1))  # normal down: extruded opposite, i.e. up
        names = [self.vert(p) for p in bottom]
        self.w("prism " + " ".join(names) + f" {z1 - z0:.4g}")
        self.faces += 6

    def cyl(self, c0, c1, r, caps=True):
        a, b = self.vert(c0), self.vert(c1)
        self.w(f"cyl {a} {r} {b}")
        if caps:
            self.nv += 1
            # rings need normals: top cap faces +axis, bottom cap -axis
            ax = np.subtract(c1, c0)
            ax = ax / np.linalg.norm(ax)
            for c, n in ((c1, ax), (c0, -ax)):
                self.nv += 1
                name = f"v{self.nv}"
                self.w(f"v {name} =\n\tp {c[0]:.4g} {c[1]:.4g} {c[2]:.4g}\n\tn {n[0]:.4g} {n[1]:.4g} {n[2]:.4g}")
                self.w(f"ring {name} 0 {r}")

    def sph(self, c, r):
        a = self.vert(c)
        self.w(f"sph {a} {r}")

    def write(self, path):
        Path(path).write_text("\n".join(self.lines) + "\n")


def orient(pts, normal):
    p = np.array(pts, float)
    n = np.zeros(3)
    for i in range(len(p)):
        n += np.cross(p[i], p[(i + 1) % len(p)])
    if np.dot(n, normal) < 0:
        return list(reversed(pts))
    return list(pts)


def rect_x(x, y0, y1, z0, z1):
    return [(x, y0, z0), (x, y1, z0), (x, y1, z1), (x, y0, z1)]


def rect_y(y, x0, x1, z0, z1):
    return [(x0, y, z0), (x1, y, z0), (x1, y, z1), (x0, y, z1)]


def rect_z(z, x0, x1, y0, y1):
    return [(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)]


GLASS = "m glass =\n\tsides 2\n\tc\n\tir 1.52 0\n\trs 0.08 0\n\tts 0.84 0\n"


def room(m, X, Y, Z, window=None, ceiling_hole=None):
    """Inward-facing room shell; window = (x0, x1, z0, z1) hole in the south wall (y = 0)."""
    m.w("o floor\nm floor")
    m.face(rect_z(0, 0, X, 0, Y), (0, 0, 1))
    m.w("o\no ceiling\nm ceiling")
    m.face(rect_z(Z, 0, X, 0, Y), (0, 0, -1), holes=[ceiling_hole] if ceiling_hole else ())
    m.w("o\no walls\nm wall")
    if window:
        x0, x1, z0, z1 = window
        m.face(rect_y(0, 0, X, 0, Z), (0, 1, 0), holes=[rect_y(0, x0, x1, z0, z1)])
    else:
        m.face(rect_y(0, 0, X, 0, Z), (0, 1, 0))
    m.face(rect_y(Y, 0, X, 0, Z), (0, -1, 0))
    m.face(rect_x(0, 0, Y, 0, Z), (1, 0, 0))
    m.face(rect_x(X, 0, Y, 0, Z), (-1, 0, 0))
    m.w("o")
    if window:
        x0, x1, z0, z1 = window
        m.w("o window\nm glass")
        m.face(rect_y(0, x0, x1, z0, z1), (0, 1, 0))
        m.w("o")


def view(path, vp, target, vh, vv, vt="v"):
    d = np.subtract(target, vp)
    d = d / np.linalg.norm(d)
    Path(path).write_text(
        f"rview -vt{vt} -vp {vp[0]:g} {vp[1]:g} {vp[2]:g} -vd {d[0]:.4f} {d[1]:.4f} {d[2]:.4f} "
        f"-vu 0 0 1 -vh {vh:g} -vv {vv:g} -vs 0 -vl 0\n")


def vv_for(vh, aspect):
    """Vertical angle of a perspective view with square pixels at width/height = aspect."""
    return math.degrees(2 * math.atan(math.tan(math.radians(vh / 2)) / aspect))


def office():
    m = Mgf("Candela demo office: daylit private office, 4.0 x 5.0 x 2.8 m, window in the south wall (y = 0)")
    m.w("# x east, y north. Daylight is not in the file (MGF has no sky): give it on the command line.")
    m.w("# Troffer: troffer.ies (0.6 x 1.2 m opening, 2100 lm) recessed in the ceiling centre.\n")
    m.diffuse("wall", "neutral_8")
    m.diffuse("ceiling", "white_9.5")
    m.diffuse("floor", "light_skin")
    m.diffuse("desk", "dark_skin", rs=(0.03, 0.1))
    m.diffuse("metal_grey", "neutral_5")
    m.diffuse("chair", "neutral_3.5")
    m.diffuse("seat", "purplish_blue")
    m.diffuse("shelf", "neutral_6.5")
    m.diffuse("door", "orange")
    m.diffuse("pot", "moderate_red")
    m.diffuse("plant", "foliage")
    for b in ("blue", "red", "green", "yellow", "cyan", "magenta", "orange_yellow", "purple", "bluish_green"):
        m.diffuse("book_" + b, b)
    m.w(GLASS)
    X, Y, Z = 4.0, 5.0, 2.8
    tx0, tx1, ty0, ty1 = 1.4, 2.6, 2.2, 2.8  # troffer opening, 1.2 m along x, 0.6 m along y
    room(m, X, Y, Z, window=(0.8, 3.2, 0.9, 2.3), ceiling_hole=rect_z(Z, tx0, tx1, ty0, ty1))
    m.w("# window sill")
    m.w("o sill\nm ceiling")
    m.box(0.8, 0.0, 0.86, 3.2, 0.18, 0.9)
    m.w("o\n# recess housing above the troffer opening (inward-facing)")
    m.w("o troffer_housing\nm ceiling")
    H = Z + 0.12
    m.face(rect_z(H, tx0, tx1, ty0, ty1), (0, 0, -1))
    m.face(rect_x(tx0, ty0, ty1, Z, H), (1, 0, 0))
    m.face(rect_x(tx1, ty0, ty1, Z, H), (-1, 0, 0))
    m.face(rect_y(ty0, tx0, tx1, Z, H), (0, 1, 0))
    m.face(rect_y(ty1, tx0, tx1, Z, H), (0, -1, 0))
    m.w("o")
    m.w("# luminous opening of the troffer at the ceiling plane, facing down (ies2rad puts the")
    m.w("# 1.2 m length along x, the 0.6 m width along y, just below z = 0)")
    m.w("# (placed by an enclosing xf: a leading -t in the ies entity's own arguments is read as")
    m.w("# a thickness by some parsers and as a translation by mgf2rad)")
    m.w(f"xf -t {(tx0 + tx1) / 2:g} {(ty0 + ty1) / 2:g} {Z:g}\nies troffer.ies\nxf\n")
    m.w("o desk\nm desk")
    m.box(1.2, 0.9, 0.69, 2.8, 1.7, 0.72)
    m.w("m metal_grey")
    m.box(1.22, 0.95, 0.0, 1.25, 1.65, 0.69)
    m.box(2.75, 0.95, 0.0, 2.78, 1.65, 0.69)
    m.box(1.25, 1.6, 0.3, 2.75, 1.62, 0.69)
    m.w("o\no desk_chair\nm chair")
    cx, cy = 2.0, 2.15
    m.cyl((cx, cy, 0.02), (cx, cy, 0.07), 0.3)
    m.cyl((cx, cy, 0.07), (cx, cy, 0.42), 0.025, caps=False)
    m.w("m seat")
    m.box(cx - 0.23, cy - 0.23, 0.42, cx + 0.23, cy + 0.23, 0.48)
    m.box(cx - 0.22, cy + 0.2, 0.55, cx + 0.22, cy + 0.26, 0.98)
    m.w("m chair")
    m.box(cx - 0.03, cy + 0.2, 0.48, cx + 0.03, cy + 0.24, 0.55)
    m.w("o\no visitor_chair\nm chair")
    vx, vy = 3.35, 2.6
    for dx in (-0.2, 0.2):
        for dy in (-0.2, 0.2):
            m.cyl((vx + dx, vy + dy, 0.0), (vx + dx, vy + dy, 0.44), 0.015, caps=False)
    m.w("m seat")
    m.box(vx - 0.23, vy - 0.23, 0.44, vx + 0.23, vy + 0.23, 0.49)
    m.box(vx + 0.2, vy - 0.22, 0.52, vx + 0.25, vy + 0.22, 0.9)
    m.w("m chair")
    m.box(vx + 0.21, vy - 0.2, 0.49, vx + 0.24, vy - 0.16, 0.52)
    m.box(vx + 0.21, vy + 0.16, 0.49, vx + 0.24, vy + 0.2, 0.52)
    m.w("o\no bookshelf\nm shelf")
    sx0, sx1, sy0, sy1, sz = 0.02, 0.36, 2.6, 4.1, 2.0
    m.box(sx0, sy0, 0, sx1, sy0 + 0.02, sz)
    m.box(sx0, sy1 - 0.02, 0, sx1, sy1, sz)
    m.box(sx0, sy0 + 0.02, 0, sx0 + 0.01, sy1 - 0.02, sz)
    boards = [0.0, 0.42, 0.82, 1.22, 1.62, 1.98]
    for z in boards:
        m.box(sx0 + 0.01, sy0 + 0.02, z, sx1, sy1 - 0.02, z + 0.02)
    m.w("o\no books")
    rng = np.random.default_rng(6)
    books = ["blue", "red", "green", "yellow", "cyan", "magenta", "orange_yellow", "purple", "bluish_green"]
    k = 0
    for z in boards[1:4]:
        y = sy0 + 0.05
        while y < sy1 - 0.35:
            wdt = float(rng.uniform(0.025, 0.06))
            hgt = float(rng.uniform(0.22, 0.33))
            dep = float(rng.uniform(0.18, 0.26))
            m.w(f"m book_{books[k % len(books)]}")
            m.box(sx0 + 0.02, y, z + 0.02, sx0 + 0.02 + dep, y + wdt, z + 0.02 + hgt)
            k += 1
            y += wdt + 0.003
    m.w("o\no door\nm door")
    m.face(rect_y(Y - 0.005, 2.6, 3.5, 0.0, 2.1), (0, -1, 0))
    m.w("o\no plant\nm pot")
    m.box(0.05, 0.05, 0.0, 0.35, 0.35, 0.35)
    m.w("m plant")
    m.sph((0.21, 0.21, 0.55), 0.19)
    m.w("o")
    d = ROOT / "crates/candela-cli/src/demo_scene"
    m.write(d / "office.mgf")
    # Square pixels at 4:3 (640 x 480): vv from vh.
    view(d / "office.vf", (3.6, 4.7, 1.6), (0.8, 1.6, 0.8), 70, round(vv_for(70, 4 / 3), 3))
    pts = []
    for x in np.arange(0.5, X - 0.5 + 1e-9, 0.5):
        for y in np.arange(0.5, Y - 0.5 + 1e-9, 0.5):
            pts.append(f"{x:g} {y:g} 0.75 0 0 1")
    (d / "workplane.pts").write_text("\n".join(pts) + "\n")


def cornell():
    m = Mgf("Cornell-box-like closed room, 2 x 2 x 2 m: red west wall, green east wall, ceiling emitter, two boxes")
    m.diffuse("floor", "neutral_8")
    m.diffuse("ceiling", "neutral_8")
    m.diffuse("wall", "neutral_8")
    m.diffuse("red", "red")
    m.diffuse("green", "green")
    m.diffuse("box", "white_9.5", scale=0.8)
    m.w("# ceiling lamp: 0.5 x 0.5 m diffuse emitter, 4000 lm/m^2 (1000 lm), equal-energy white")
    m.w("m lamp =\n\tc\n\tcxy 0.3333 0.3333\n\ted 4000\n")
    S = 2.0
    m.w("o floor\nm floor")
    m.face(rect_z(0, 0, S, 0, S), (0, 0, 1))
    m.w("o\no ceiling\nm ceiling")
    m.face(rect_z(S, 0, S, 0, S), (0, 0, -1))
    m.w("o\no walls\nm wall")
    m.face(rect_y(S, 0, S, 0, S), (0, -1, 0))
    m.face(rect_y(0, 0, S, 0, S), (0, 1, 0))
    m.w("m red")
    m.face(rect_x(0, 0, S, 0, S), (1, 0, 0))
    m.w("m green")
    m.face(rect_x(S, 0, S, 0, S), (-1, 0, 0))
    m.w("o\no lamp\nm lamp")
    m.face(rect_z(S - 0.001, 0.75, 1.25, 0.75, 1.25), (0, 0, -1))
    m.w("o\no boxes\nm box")
    m.w("xf -rz 18 -t 1.35 1.15 0")
    m.box(-0.25, -0.25, 0, 0.25, 0.25, 0.5)
    m.w("xf\nxf -rz -20 -t 0.68 1.5 0")
    m.box(-0.25, -0.25, 0, 0.25, 0.25, 1.0)
    m.w("xf\no")
    m.write(ROOT / "conformance/render_scenes/cornell.mgf")
    view(ROOT / "conformance/render_scenes/cornell.vf", (1.0, 0.05, 1.0), (1.0, 2.0, 1.0), 70, 70)


def ies_spot():
    m = Mgf("Sphere on a large plane lit by a narrow IES spot (spot.ies, 800 lm, 20 deg FWHM), no walls")
    m.diffuse("ground", "neutral_6.5")
    m.diffuse("ball", "orange")
    m.w("o ground\nm ground")
    m.face(rect_z(0, -4, 4, -4, 4), (0, 0, 1))
    m.w("o\no ball\nm ball")
    m.sph((0, 0, 0.3), 0.3)
    m.w("o")
    m.w("# the spot at (0.9, 0, 2.5), aimed 20 deg off nadir toward -x (at the ball)")
    m.w("xf -ry 20 -t 0.9 0 2.5\nies spot.ies\nxf")
    m.write(ROOT / "conformance/render_scenes/ies_spot.mgf")
    view(ROOT / "conformance/render_scenes/ies_spot.vf", (0.0, -3.2, 1.6), (0.0, 0.0, 0.3), 45, 45)


def skylit_room():
    m = Mgf("Simple room 3 x 4 x 2.7 m, window hole in the south wall (y = 0) with a glass pane; sky on the command line")
    m.diffuse("floor", "neutral_5")
    m.diffuse("ceiling", "white_9.5")
    m.diffuse("wall", "neutral_8")
    m.diffuse("block", "blue_sky")
    m.w(GLASS)
    room(m, 3.0, 4.0, 2.7, window=(0.7, 2.3, 0.8, 2.2))
    m.w("o block\nm block")
    m.box(1.1, 1.6, 0, 1.9, 2.2, 0.7)
    m.w("o")
    m.write(ROOT / "conformance/render_scenes/skylit_room.mgf")
    view(ROOT / "conformance/render_scenes/skylit_room.vf", (1.5, 3.85, 1.4), (1.5, 0.0, 1.1), 75, 75)


def glossy_metal():
    m = Mgf("Closed room 3 x 3 x 2.5 m with a coloured metal sphere, a glossy plastic cube and a ceiling emitter")
    m.diffuse("floor", "neutral_6.5")
    m.diffuse("ceiling", "neutral_8")
    m.diffuse("wall", "neutral_8")
    m.diffuse("backwall", "blue_sky")
    m.w("# gold-coloured metal: coloured specular reflectance 0.7, roughness 0.05 (at 0.9 a clearly\n# coloured metal needs a red reflectance above 1)")
    m.w("m gold =\n\tc\n\t\tcxy 0.40 0.38\n\trs 0.7 0.05\n")
    m.w("# glossy plastic: diffuse 0.4 (ColorChecker red) plus uncoloured specular 0.05, roughness 0.1")
    m.w("m glossy_red =")
    m.color("red")
    m.w("\trd 0.4\n\tc\n\trs 0.05 0.1\n")
    m.w("m lamp =\n\tc\n\tcxy 0.3333 0.3333\n\ted 6000\n")
    X, Y, Z = 3.0, 3.0, 2.5
    m.w("o floor\nm floor")
    m.face(rect_z(0, 0, X, 0, Y), (0, 0, 1))
    m.w("o\no ceiling\nm ceiling")
    m.face(rect_z(Z, 0, X, 0, Y), (0, 0, -1))
    m.w("o\no walls\nm wall")
    m.face(rect_y(0, 0, X, 0, Z), (0, 1, 0))
    m.face(rect_x(0, 0, Y, 0, Z), (1, 0, 0))
    m.face(rect_x(X, 0, Y, 0, Z), (-1, 0, 0))
    m.w("m backwall")
    m.face(rect_y(Y, 0, X, 0, Z), (0, -1, 0))
    m.w("o\no lamp\nm lamp")
    m.face(rect_z(Z - 0.001, 1.1, 1.9, 1.1, 1.9), (0, 0, -1))
    m.w("o\no sphere\nm gold")
    m.sph((1.0, 1.7, 0.45), 0.45)
    m.w("o\no cube\nm glossy_red")
    m.w("xf -rz 30 -t 2.05 1.35 0")
    m.box(-0.3, -0.3, 0, 0.3, 0.3, 0.6)
    m.w("xf\no")
    m.write(ROOT / "conformance/render_scenes/glossy_metal.mgf")
    view(ROOT / "conformance/render_scenes/glossy_metal.vf", (1.5, 0.1, 1.3), (1.5, 1.6, 0.5), 60, 60)


if __name__ == "__main__":
    PATCHES = load_patches()
    office()
    cornell()
    ies_spot()
    skylit_room()
    glossy_metal()
