"""Seed App. C reproduced with the renderer: the test room (Macbeth Neutral.8 ceiling,
floor and far wall, red left wall, blue right wall, blue-flower near wall, a green plastic
sphere with 5 % specular, a polished gold sphere; a 2856 K tungsten source on the left and a
cool-white fluorescent (CIE F2) on the right, equal lumens) rendered

* full spectral (`candela render --spectral`, 81 wavelengths 380-780 nm) as the reference,
* in XYZ, sRGB and Sharp RGB, naively (reflectances under equal energy, `--illuminant E`)
  and prefiltered for the dominant source (`--illuminant A` or `F2`),

for tungsten only, fluorescent only and both, and prints the CIE 1994 ΔE* percentiles
(50th, 98th) per case as the seed's Table 1. Every render uses the same seed and so the
same paths, as the seed's did. For the prefiltered cases it also says on which surfaces
the pixels above the 98th percentile lie (each pixel's first hit, traced here through
the room's analytic geometry), and how large the error is with direct light alone
(`--bounces 1`, where prefiltering is exact). The tables go into docs/spectral.md
(between its `appc:begin` and `appc:end` markers) and docs/spectral_table.md.

Usage: .venv/bin/python bench/appc.py [--size N] [--spp N] [--out DIR]
"""
from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CANDELA = os.environ.get("CANDELA_BIN", str(ROOT / "target/release/candela"))
WL = np.arange(380, 781, 10)

# Gold at normal incidence from its complex index (Johnson & Christy 1972 values,
# R = ((n-1)^2 + k^2) / ((n+1)^2 + k^2)), tabulated every 20 nm from 380 nm.
GOLD_NK = [(1.69, 1.87), (1.64, 1.92), (1.52, 1.90), (1.43, 1.86), (1.24, 1.79), (0.85, 1.90),
           (0.47, 2.33), (0.31, 2.69), (0.23, 2.97), (0.19, 3.23), (0.16, 3.45), (0.15, 3.70),
           (0.14, 3.94), (0.13, 4.16), (0.13, 4.38), (0.14, 4.59), (0.16, 4.80), (0.17, 5.00),
           (0.18, 5.20), (0.19, 5.40), (0.20, 5.60)]


def colorchecker() -> dict[str, np.ndarray]:
    path = ROOT / "crates/candela-color/data/colorchecker_ohta.csv"
    rows = [r for r in csv.reader(l for l in open(path) if not l.startswith("#"))]
    head, data = rows[0], np.array(rows[1:], float)
    out = {}
    for j, name in enumerate(head[1:], 1):
        out[name.split("_(")[0]] = np.interp(WL, data[:, 0], data[:, j])
    return out


def cmf() -> np.ndarray:
    path = ROOT / "crates/candela-color/data/cie1931_2deg.csv"
    rows = np.array([r for r in csv.reader(l for l in open(path) if not l.startswith("#")
                                           and not l[0].isalpha())], float)
    return np.stack([np.interp(WL, rows[:, 0], rows[:, k]) for k in (1, 2, 3)], 1)


def f2() -> np.ndarray:
    path = ROOT / "crates/candela-color/data/cie_f_illuminants.csv"
    rows = [r for r in csv.reader(l for l in open(path) if not l.startswith("#"))]
    head, data = rows[0], np.array(rows[1:], float)
    j = [h.upper() for h in head].index("F2")
    return np.interp(WL, data[:, 0], data[:, j])


def cspec(v: np.ndarray) -> str:
    v = np.clip(v, 0, None)
    v = v / v.max()
    return "cspec 380 780 " + " ".join(f"{x:.4f}" for x in v)


def lamp_spectra() -> dict[str, np.ndarray]:
    """The two lamps' spectra at WL as the MGF gives them: 2856 K black body (CIE A)
    and CIE F2, each scaled to a peak of 1 (cspec's form)."""
    a_spec = 1 / (WL * 1e-9) ** 5 / (np.exp(1.4388e-2 / (WL * 1e-9 * 2856)) - 1)
    return {name: s / s.max() for name, s in (("tung", a_spec), ("fluor", f2()))}


def scene(lights: str) -> str:
    cc = colorchecker()
    ybar = cmf()[:, 1]
    lum = lambda r: float((r * ybar).sum() / ybar.sum())   # Y under equal energy
    nk = np.array(GOLD_NK)
    gwl = np.arange(380, 781, 20)
    n, k = np.interp(WL, gwl, nk[:, 0]), np.interp(WL, gwl, nk[:, 1])
    gold = ((n - 1) ** 2 + k ** 2) / ((n + 1) ** 2 + k ** 2)
    mats = {"neutral": cc["neutral_8"], "red": cc["red"], "blue": cc["blue"],
            "flower": cc["blue_flower"], "green": cc["green"]}
    out = ["# App. C test room, 4 x 4 x 3 m, z up; written by bench/appc.py"]
    for name, r in mats.items():
        out += [f"m {name} =", "\tc", f"\t\t{cspec(r)}", f"\trd {lum(r):.4f}"]
    g = cc["green"]
    out += ["m green_plastic =", "\tc", f"\t\t{cspec(g)}", f"\trd {0.95 * lum(g):.4f}",
            "\tc", "\trs 0.05 0"]
    out += ["m gold =", "\tc", f"\t\t{cspec(gold)}", f"\trs {lum(gold):.4f} 0"]
    # Two ceiling lamps of 2000 lm each (0.4 x 0.4 m): tungsten (CIE A as a 2856 K black
    # body) on the left, cool white fluorescent F2 on the right.
    lamp = lamp_spectra()
    ed = 2000 / 0.16
    for name, s in lamp.items():
        on = lights in (name, "both")
        out += [f"m lamp_{name} =", "\tc", f"\t\t{cspec(s)}", f"\ted {ed if on else 0:.1f}",
                "\tc", f"\trd {0.0 if on else 0.8}"]
    pts = {}

    def v(nm, x, y, z):
        pts[nm] = True
        out.extend([f"v {nm} =", f"\tp {x} {y} {z}"])

    for nm, (x, y, z) in {"a": (0, 0, 0), "b": (4, 0, 0), "c": (4, 4, 0), "d": (0, 4, 0),
                          "e": (0, 0, 3), "f": (4, 0, 3), "g": (4, 4, 3), "h": (0, 4, 3)}.items():
        v(nm, x, y, z)
    out += ["m neutral", "f a b c d", "f e h g f", "f c g h d",
            "m red", "f d h e a", "m blue", "f b f g c", "m flower", "f a e f b"]
    for name, x0 in (("tung", 0.8), ("fluor", 2.8)):
        v(f"{name}1", x0, 1.8, 2.99), v(f"{name}2", x0 + 0.4, 1.8, 2.99)
        v(f"{name}3", x0 + 0.4, 2.2, 2.99), v(f"{name}4", x0, 2.2, 2.99)
        out += [f"m lamp_{name}", f"f {name}1 {name}4 {name}3 {name}2"]
    v("s1", 1.4, 2.6, 0.6), v("s2", 2.7, 2.4, 0.7)
    out += ["m green_plastic", "sph s1 0.6", "m gold", "sph s2 0.7"]
    return "\n".join(out) + "\n"


def render(mgf: Path, out: Path, size: int, spp: int, extra: list[str], seed: int = 3,
           bounces: int = 8) -> np.ndarray:
    # XYZ in a float file: RGBE would clip the negative components of saturated colours.
    out = out.with_suffix(".pfm")
    cmd = [CANDELA, "render", str(mgf), "-o", str(out), "--primaries", "xyz",
           "-x", str(size), "-y", str(size),
           "--spp", str(spp), "-q", "-vp", "2", "0.3", "1.5", "-vd", "0", "1", "-0.05",
           "-vh", "75", "-vv", "75", "--bounces", str(bounces), "--seed", str(seed), *extra]
    subprocess.run(cmd, check=True)
    b = out.read_bytes()
    parts = b.split(b"\n", 3)
    w, h = map(int, parts[1].split())
    scale = float(parts[2])
    a = np.frombuffer(parts[3], "<f4" if scale < 0 else ">f4").reshape(h, w, 3)
    return a[::-1].astype(np.float64)


VIEW_POINT = np.array([2.0, 0.3, 1.5])
VIEW_DIR = np.array([0.0, 1.0, -0.05])
DIRECT = 1  # `--bounces 1`: light sampled at the first surface, no further scattering
SPHERES = {"green sphere": (np.array([1.4, 2.6, 0.6]), 0.6),
           "gold sphere": (np.array([2.7, 2.4, 0.7]), 0.7)}


def first_surfaces(size: int) -> np.ndarray:
    """Name of the surface each pixel's central ray meets first (rows top first), for
    the view `render` uses: -vtv, -vh 75, -vv 75, up +z."""
    d = VIEW_DIR / np.linalg.norm(VIEW_DIR)
    h = np.cross(d, [0.0, 0.0, 1.0])
    h /= np.linalg.norm(h)
    v = np.cross(h, d)
    t = np.tan(np.radians(75 / 2))
    c = (np.arange(size) + 0.5) / size * 2 - 1
    x, y = np.meshgrid(c, -c)
    rays = d + x[..., None] * t * h + y[..., None] * t * v
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    best = np.full((size, size), np.inf)
    name = np.full((size, size), "", dtype=object)
    planes = {"red wall": (0, 0.0), "blue wall": (0, 4.0), "near wall": (1, 0.0),
              "far wall": (1, 4.0), "floor": (2, 0.0), "ceiling": (2, 3.0)}
    for nm, (axis, at) in planes.items():
        with np.errstate(divide="ignore", invalid="ignore"):
            dist = (at - VIEW_POINT[axis]) / rays[..., axis]
        hit = (dist > 1e-6) & (dist < best)
        best[hit], name[hit] = dist[hit], nm
    for nm, (centre, r) in SPHERES.items():
        oc = VIEW_POINT - centre
        b = (rays * oc).sum(-1)
        disc = b * b - (oc @ oc - r * r)
        dist = -b - np.sqrt(np.maximum(disc, 0))
        hit = (disc > 0) & (dist > 1e-6) & (dist < best)
        best[hit], name[hit] = dist[hit], nm
    return name


def where(d: np.ndarray, surfaces: np.ndarray) -> str:
    """Shares of the pixels at or above the 98th percentile of `d`, by surface."""
    top = d >= np.percentile(d, 98)
    names, counts = np.unique(surfaces[top], return_counts=True)
    order = np.argsort(-counts)
    return ", ".join(f"{names[i]} {100 * counts[i] / top.sum():.0f} %" for i in order[:3])


def lab(xyz: np.ndarray, white: np.ndarray) -> np.ndarray:
    t = xyz / white
    f = np.where(t > (6 / 29) ** 3, np.cbrt(t), t / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]),
                     200 * (f[..., 1] - f[..., 2])], -1)


def lab_white(ref: np.ndarray) -> np.ndarray:
    """The L*a*b* white: the mean colour of the reference's brightest 1 % of pixels,
    scaled to the 99th percentile of its Y."""
    y = ref[..., 1]
    top = y >= np.percentile(y, 99)
    white = ref[top].mean(0)
    return white / white[1] * np.percentile(y, 99)


def de94(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    dl = a[..., 0] - b[..., 0]
    c1 = np.hypot(a[..., 1], a[..., 2])
    c2 = np.hypot(b[..., 1], b[..., 2])
    dc = c1 - c2
    dh2 = np.maximum((a[..., 1] - b[..., 1]) ** 2 + (a[..., 2] - b[..., 2]) ** 2 - dc ** 2, 0)
    return np.sqrt(dl ** 2 + (dc / (1 + 0.045 * c1)) ** 2 + dh2 / (1 + 0.015 * c1) ** 2)


SEED_TABLE = {("tung", "naive"): [10.4, 45.9, 4.8, 15.4, 0.8, 5.1],
              ("tung", "prefilt"): [2.3, 5.7, 0.6, 1.5, 0.5, 0.9],
              ("fluor", "naive"): [6.1, 32.0, 5.8, 39.2, 1.1, 6.0],
              ("fluor", "prefilt"): [2.0, 6.6, 0.4, 1.2, 0.4, 0.8],
              ("both", "naive"): [5.6, 31.6, 4.5, 21.5, 0.6, 2.8],
              ("both", "prefilt tung"): [4.9, 15.1, 0.5, 2.0, 0.7, 2.2],
              ("both", "prefilt fluor"): [4.8, 55.1, 0.6, 6.5, 0.7, 8.6]}
SPACES = ("xyz", "srgb", "sharp")


def auto_choice(mgf: Path, illum: str) -> str:
    """The line in which `render --space auto` says which space it chose and why."""
    r = subprocess.run([CANDELA, "render", str(mgf), "-o", str(mgf.with_suffix(".auto.hdr")),
                        "-x", "2", "-y", "2", "--spp", "1", "--illuminant", illum],
                       capture_output=True, text=True, check=True)
    return next(l for l in r.stderr.splitlines() if " chosen: " in l).split("colour: ", 1)[1]


def table(size: int, spp: int, out: Path, log=lambda m: None) -> dict:
    """Every case of Table 1 rendered at `size` pixels square and `spp` samples: `rows`
    (lighting, method, [50 %, 98 %] per space), `notes` (per prefiltered case and RGB
    space: where its 98th-percentile pixels lie, its 98th percentile off and on the gold
    sphere, and the direct-only 50th and 98th), `autos` (what `--space auto` chose per
    case) and `gold_share`."""
    out.mkdir(parents=True, exist_ok=True)
    # Prefiltered for the lamps' own spectra as the MGF gives them (10 nm), written as
    # spectrum files: the named CIE tables (A, F2 at 5 nm with its mercury lines) differ
    # slightly, which would make even the direct light inexact.
    lamps = lamp_spectra()
    for name, spd in lamps.items():
        (out / f"{name}.csv").write_text("".join(f"{w},{v:.4f}\n" for w, v in zip(WL, spd)))
    tung, fluor = str(out / "tung.csv"), str(out / "fluor.csv")
    cases = {"tung": [("naive", "E"), ("prefilt", tung)],
             "fluor": [("naive", "E"), ("prefilt", fluor)],
             "both": [("naive", "E"), ("prefilt tung", tung), ("prefilt fluor", fluor)]}
    rows, notes, autos = [], [], []
    surfaces = first_surfaces(size)
    walls = surfaces != "gold sphere"
    for lights, methods in cases.items():
        mgf = out / f"room_{lights}.mgf"
        mgf.write_text(scene(lights))
        log(f"{lights}: spectral reference ...")
        ref = render(mgf, out / f"{lights}_spectral.hdr", size, spp, ["--spectral"])
        white = lab_white(ref)
        lab_ref = lab(ref, white)
        direct_ref = None
        for method, illum in methods:
            cells = []
            for space in SPACES:
                img = render(mgf, out / f"{lights}_{method.replace(' ', '_')}_{space}.hdr",
                             size, spp, ["--space", space, "--illuminant", illum])
                d = de94(lab(img, white), lab_ref)
                cells += [np.percentile(d, 50), np.percentile(d, 98)]
                log(f"  {lights} {method} {space}: {cells[-2]:.1f} {cells[-1]:.1f}")
                if method.startswith("prefilt") and space != "xyz":
                    if direct_ref is None:
                        direct_ref = render(mgf, out / f"{lights}_spectral_direct.hdr", size,
                                            spp, ["--spectral"], bounces=DIRECT)
                    direct = render(mgf, out / f"{lights}_{space}_direct.hdr", size, spp,
                                    ["--space", space, "--illuminant", illum], bounces=DIRECT)
                    dd = de94(lab(direct, white), lab(direct_ref, white))
                    notes.append((lights, method, space, where(d, surfaces),
                                  np.percentile(d[walls], 98), np.percentile(d[~walls], 98),
                                  np.percentile(dd, 50), np.percentile(dd, 98)))
            rows.append((lights, method, cells))
            autos.append((lights, method, auto_choice(mgf, illum)))
    return {"rows": rows, "notes": notes, "autos": autos, "gold_share": float((~walls).mean())}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=96)
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--out", default="out/appc")
    args = ap.parse_args()
    t = table(args.size, args.spp, Path(args.out), lambda m: print(m, file=sys.stderr, flush=True))
    rows, notes = t["rows"], t["notes"]
    avg = np.mean([r[2] for r in rows], 0)
    lines = ["| lighting | method | XYZ 50 % | XYZ 98 % | sRGB 50 % | sRGB 98 % | Sharp 50 % | Sharp 98 % |",
             "|---|---|---|---|---|---|---|---|"]
    for lights, method, cells in rows:
        s = SEED_TABLE[(lights, method)]
        lines.append(f"| {lights} | {method} | " + " | ".join(
            f"{c:.1f} ({t})" for c, t in zip(cells, s)) + " |")
    lines.append("| average | | " + " | ".join(
        f"{c:.1f} ({t})" for c, t in zip(avg, [5.7, 27.4, 2.8, 12.5, 0.7, 3.8])) + " |")
    lines += ["", "Where the prefiltered errors lie: the surfaces under the pixels at or above the "
              "98th percentile (first hit); the 98th percentile over the pixels off and on the gold "
              f"sphere (it covers {100 * t['gold_share']:.0f} % of the picture); "
              "and ΔE*94 with direct light alone (`--bounces 1`, against the spectral render "
              "with direct light alone):", "",
              "| lighting | method | space | 98th-percentile pixels on | 98 % off gold | 98 % on gold "
              "| direct only 50 % | direct only 98 % |",
              "|---|---|---|---|---|---|---|---|"]
    for lights, method, space, at, off, on, d50, d98 in notes:
        lines.append(f"| {lights} | {method} | {space} | {at} | {off:.1f} | {on:.1f} | {d50:.2f} "
                     f"| {d98:.2f} |")
    lines += ["", "What `--space auto` chooses for each case (with the same `--illuminant`), and "
              "why:", "", "| lighting | method | auto |", "|---|---|---|"]
    for lights, method, why in t["autos"]:
        lines.append(f"| {lights} | {method} | {why} |")
    text = "\n".join(lines)
    print(text)
    stamp = f"<!-- bench/appc.py --size {args.size} --spp {args.spp}; seed Table 1 in parentheses -->"
    (ROOT / "docs/spectral_table.md").write_text(stamp + "\n" + text + "\n")
    doc = ROOT / "docs/spectral.md"
    page = doc.read_text()
    begin, end = "<!-- appc:begin -->", "<!-- appc:end -->"
    if begin in page and end in page:
        head, rest = page.split(begin, 1)
        tail = rest.split(end, 1)[1]
        doc.write_text(f"{head}{begin}\n{stamp}\n\n{text}\n{end}{tail}")


if __name__ == "__main__":
    main()
