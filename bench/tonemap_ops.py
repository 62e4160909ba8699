#!/usr/bin/env python3
"""Classic tone-mapping operators: `candela tonemap --op X` against pfstmo (Debian pfstools).

Renders the scenes in bench/scenes/ with Radiance rpict (from the pyradiance wheel), runs
every operator of candela and its pfstmo counterpart on each picture, encodes both
results with the same sRGB curve to 8 bits, and prints per operator the mean absolute
difference (all channels, and on luma), the 99th percentile, and the timing ratio
(pfstmo pipeline time / candela time, best of 3, each a whole read-map-write run on
the same machine in the same run). With --doc it rewrites the referee section of
docs/tonemap_operators.md.

Both tools read the same file with sRGB primaries declared in its header (pfstools
takes RGBE as sRGB; candela would otherwise white-balance the Radiance primaries), and
both write linear float PFM, so the only differences are the operators themselves.

Usage: python3 bench/tonemap_ops.py [--candela PATH] [--doc] [--size WxH]
Needs: pfstools (apt-get install pfstools), pyradiance, numpy. Not part of test.sh.
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENES = ["interior", "night", "street"]
SRGB_PRIMARIES = "PRIMARIES= 0.640 0.330 0.300 0.600 0.150 0.060 0.3127 0.3290"

# (candela op, candela extra args, pfstmo command, label). pfstmo reads RGBE as relative
# values (no 179 lm/W): Pattanaik, which needs cd/m2, gets --mul 179.
CASES = [
    ("ward94", [], None, "ward94 (no pfstmo counterpart)"),
    ("ferwerda", [], None, "ferwerda (no pfstmo counterpart)"),
    ("ashikhmin", [], None, "ashikhmin (not in the Debian pfstools build)"),
    ("reinhard", [], ["pfstmo_reinhard02"], "reinhard, defaults"),
    ("reinhard-local", [], ["pfstmo_reinhard02", "--scales"], "reinhard-local, defaults"),
    ("reinhard-local", [], ["pfstmo_reinhard02", "--scales", "--phi", "8"],
     "reinhard-local, pfstmo --phi 8"),
    ("drago", [], ["pfstmo_drago03"], "drago, defaults"),
    ("durand", [], ["pfstmo_durand02"], "durand, defaults"),
    ("durand", ["--sigma-s", "40"], ["pfstmo_durand02", "-g"],
     "durand, candela --sigma-s 40, pfstmo -g (original)"),
    ("fattal", [], ["pfstmo_fattal02"], "fattal, defaults"),
    ("fattal", [], ["pfstmo_fattal02", "-a", "0.1", "-b", "0.85", "-g", "1", "-s", "0.5", "-d", "0"],
     "fattal, pfstmo -a .1 -b .85 -g 1 -s .5 -d 0"),
    ("pattanaik", [], ["pfstmo_pattanaik00", "--mul", "179"], "pattanaik, defaults"),
    # pfstmo_mantiuk08 needs cd/m2 (pfsabsolute 179 1) and writes display codes through
    # its own display model, gamma 2.2 (undone below); candela gets pfstmo's default
    # display (lcd: 200 cd/m2 peak, 0.8 black, 60 lux, reflectivity 0.01).
    ("mantiuk08", ["-u", "200", "--black", "0.8", "--ambient", "60"],
     ["pfsabsolute", "179", "1", "|", "pfstmo_mantiuk08"],
     "mantiuk08, pfstmo's lcd display"),
    ("mantiuk08", ["-u", "200", "--black", "0.8", "--ambient", "60", "--adaptation", "1000"],
     ["pfsabsolute", "179", "1", "|", "pfstmo_mantiuk08"],
     "mantiuk08, lcd display, candela --adaptation 1000"),
    ("mantiuk08", ["-u", "200", "--black", "0.8", "--ambient", "60", "--adaptation", "1000",
                   "--saturation", "0.7"],
     ["pfsabsolute", "179", "1", "|", "pfstmo_mantiuk08"],
     "mantiuk08, lcd, candela --adaptation 1000 --saturation 0.7"),
]

# pfstmo commands whose output is display codes with this gamma instead of linear values.
PFS_GAMMA = {"pfstmo_mantiuk08": 2.2}


def radiance_bin():
    py = ROOT.parent / "main" / ".venv" / "bin" / "python"
    py = str(py) if py.exists() else sys.executable
    out = subprocess.run(
        [py, "-c", "import pyradiance,os;print(os.path.dirname(pyradiance.__file__))"],
        capture_output=True, text=True, check=True).stdout.strip()
    return Path(out)


def read_pfm(path):
    with open(path, "rb") as f:
        kind = f.readline().strip()
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    c = 3 if kind == b"PF" else 1
    img = data[: w * h * c].reshape(h, w, c)[::-1].astype(np.float64)
    return np.repeat(img, 3, axis=2) if c == 1 else img


def srgb8(lin):
    v = np.clip(np.nan_to_num(lin), 0, 1)
    s = np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)
    return np.round(s * 255)


def best(cmd, shell=False):
    t = 1e9
    for _ in range(3):
        s = time.perf_counter()
        subprocess.run(cmd, shell=shell, check=True, capture_output=True)
        t = min(t, time.perf_counter() - s)
    return t


def render(work, rb, size):
    env = dict(os.environ, PATH=f"{rb / 'bin'}:{os.environ['PATH']}", RAYPATH=str(rb / "lib"))
    x, y = size
    pics = {}
    for s in SCENES:
        oct_ = work / f"{s}.oct"
        with open(oct_, "wb") as f:
            subprocess.run(["oconv", str(ROOT / "bench/scenes" / f"{s}.rad")], stdout=f,
                           env=env, check=True, cwd=ROOT / "bench/scenes")
        raw = work / f"{s}.raw.hdr"
        with open(raw, "wb") as f:
            subprocess.run(["rpict", "-vf", str(ROOT / "bench/scenes" / f"{s}.vf"),
                            "-x", str(x), "-y", str(y), "-ab", "1", "-ad", "512",
                            "-as", "256", "-aa", ".1", "-ar", "256", str(oct_)],
                           stdout=f, env=env, check=True)
        # Declare sRGB primaries so both tools read the same colours.
        data = raw.read_bytes()
        head, _, body = data.partition(b"\n\n")
        out = work / f"{s}.hdr"
        out.write_bytes(head + b"\n" + SRGB_PRIMARIES.encode() + b"\n\n" + body)
        pics[s] = out
    return pics


def luma(img8):
    return img8 @ np.array([0.2126, 0.7152, 0.0722])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--candela", default=None)
    ap.add_argument("--doc", action="store_true")
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--only", default=None,
                    help="run only the cases of these candela operators (comma-separated)")
    ap.add_argument("--keep", default=None,
                    help="keep side-by-side PNGs (candela left, pfstmo right) in this folder")
    a = ap.parse_args()
    tdir = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    candela = a.candela or str(Path(tdir) / "release" / "candela")
    if not shutil.which("pfsin"):
        sys.exit("pfstools is missing: apt-get install -y pfstools")
    size = tuple(int(v) for v in a.size.split("x"))
    work = Path(tempfile.mkdtemp(prefix="tmo-bench-"))
    pics = render(work, radiance_bin(), size)
    rows = []
    for case, (op, extra, pfs, label) in enumerate(CASES):
        if a.only and op not in a.only.split(","):
            continue
        maes, lmaes, p99s, t_c, t_p = [], [], [], 0.0, 0.0
        for s, pic in pics.items():
            ours = work / f"{s}.{op}.pfm"
            cmd = [candela, "tonemap", str(pic), str(ours), "--op", op, *extra]
            t_c += best(cmd)
            if pfs is None:
                continue
            theirs = work / f"{s}.{op}.pfs.pfm"
            pipe = f"pfsin {pic} | {' '.join(pfs)} | pfsout {theirs}"
            t_p += best(pipe, shell=True)
            lin = read_pfm(theirs)
            g = next((v for k, v in PFS_GAMMA.items() if k in pfs), None)
            if g is not None:
                lin = np.power(np.clip(lin, 0, 1), g)
            A, B = srgb8(read_pfm(ours)), srgb8(lin)
            if A.shape != B.shape:
                sys.exit(f"{s} {op}: sizes differ {A.shape} {B.shape}")
            d = np.abs(A - B)
            maes.append(d.mean())
            lmaes.append(np.abs(luma(A) - luma(B)).mean())
            p99s.append(np.percentile(d, 99))
            if a.keep:
                from PIL import Image
                k = Path(a.keep)
                k.mkdir(parents=True, exist_ok=True)
                side = np.concatenate([A, B], axis=1).astype(np.uint8)
                Image.fromarray(side).save(k / f"{s}-{case:02d}-{op}.png", optimize=True)
        n = len(pics)
        row = {
            "label": label,
            "mae": np.mean(maes) if maes else None,
            "lmae": np.mean(lmaes) if lmaes else None,
            "p99": np.max(p99s) if p99s else None,
            "per_scene": maes,
            "t_candela": t_c / n,
            "ratio": (t_p / t_c) if pfs else None,
        }
        rows.append(row)
        f = lambda v, fmt: "-" if v is None else fmt.format(v)
        print(f"{label:45s} MAE {f(row['mae'], '{:6.2f}')}  luma MAE {f(row['lmae'], '{:6.2f}')}"
              f"  p99 max {f(row['p99'], '{:5.0f}')}  candela {row['t_candela']*1000:7.1f} ms"
              f"  pfstmo/candela {f(row['ratio'], '{:5.2f}')}"
              f"  per scene {' '.join(f'{v:.1f}' for v in maes)}")
    if a.doc:
        write_doc(rows, size)
    shutil.rmtree(work, ignore_errors=True)


BEGIN = "<!-- BEGIN tonemap_ops.py -->"
END = "<!-- END tonemap_ops.py -->"


def write_doc(rows, size):
    path = ROOT / "docs" / "tonemap_operators.md"
    text = path.read_text() if path.exists() else ""
    lines = [BEGIN, "",
             f"Scenes {', '.join(SCENES)} rendered at {size[0]}x{size[1]} (`bench/scenes/`), "
             "8-bit sRGB codes. MAE: mean absolute difference over all channels, averaged "
             "over the scenes (per scene in brackets); luma MAE on Rec. 709 luma; p99: "
             "the largest 99th percentile over the scenes; time: candela's whole run per "
             "picture; ratio: pfstmo pipeline time over candela's (above 1: candela is faster).",
             "",
             "| case | MAE (per scene) | luma MAE | p99 | candela ms | pfstmo / candela |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        per = ", ".join(f"{v:.1f}" for v in r["per_scene"])
        mae = "-" if r["mae"] is None else f"{r['mae']:.2f} ({per})"
        lm = "-" if r["lmae"] is None else f"{r['lmae']:.2f}"
        p99 = "-" if r["p99"] is None else f"{r['p99']:.0f}"
        ratio = "-" if r["ratio"] is None else f"{r['ratio']:.2f}"
        lines.append(f"| {r['label']} | {mae} | {lm} | {p99} | {r['t_candela']*1000:.0f} | {ratio} |")
    lines += ["", END]
    block = "\n".join(lines)
    if BEGIN in text and END in text:
        pre = text.split(BEGIN)[0]
        post = text.split(END)[1]
        text = pre + block + post
    else:
        text = text + "\n" + block + "\n"
    path.write_text(text)


if __name__ == "__main__":
    main()
