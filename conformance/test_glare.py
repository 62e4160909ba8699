"""Glare evaluation against Radiance's evalglare (3.06, in the pyradiance wheel).

The same fisheye pictures go to ``evalglare -d`` and to ``candela glare --json``, with the same
threshold settings, and the results must agree: DGP within 0.01, UGR within 0.5, the vertical
illuminance within 1 % (the issue's bounds), and the number of glare sources equal.

Pictures (built once per session in a temporary folder):

* ``photo``: evalglare's own test picture ``conformance/glare/testimage.hdr``, a calibrated HDR
  photograph of an office through a 182-degree angular fisheye (Radiance's source tree, see
  ``conformance/glare/SOURCES.md``);
* ``rpict_vta`` / ``rpict_vth``: the conformance skylit room (``render_scenes/skylit_room.mgf``
  through ``mgf2rad``) under gensky's clear winter noon sky, the sun in view through the window,
  rendered by rpict as angular and as hemispherical fisheyes;
* ``candela_vta`` / ``candela_vth``: the same room and sky rendered by ``candela render``;
* ``night``: ``scenes/night.rad`` (a room lit by three bare bulbs: a dim interior with tiny, very
  bright sources) rendered by rpict, hemispherical;
* ``merged_photo`` and ``merged_sun``: brackets of eight 8-bit exposures simulated from the
  photograph and from the sunny rpict picture (gamma 2.2 camera, 2-stop steps, 1/8000 s to 1 s),
  merged by ``candela merge`` and calibrated with ``--calibrate`` at one pixel of known luminance.
  Merged pictures carry no VIEW line, so the view goes on both command lines.

Also: evalglare's task-area threshold (``-t``, 5 x task luminance), a ``-b`` multiple of the mean
luminance, and peak extraction turned off (``-x``), on the photograph; a picture without a view
is refused with a message that names it; and a DGP computed by hand for one known source.
"""

from __future__ import annotations

import json
import math
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

import render_reference as rr

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RADIANCE_BIN = ROOT / ".venv/lib/python3.11/site-packages/pyradiance/bin"
RADIANCE_LIB = ROOT / ".venv/lib/python3.11/site-packages/pyradiance/lib"
PHOTO = HERE / "glare" / "testimage.hdr"
PHOTO_VIEW = ["-vta", "-vv", "182", "-vh", "182", "-vp", "0", "0", "0", "-vd", "0", "0", "1", "-vu", "0", "1", "0"]
ROOM_VIEW = ["-vp", "1.5", "3.0", "1.2", "-vd", "0", "-1", "0", "-vu", "0", "0", "1", "-vh", "180", "-vv", "180"]
SIZE = 300
RESULTS: list[str] = []


def tool(name):
    path = RADIANCE_BIN / name
    if not path.exists():
        pytest.skip(f"Radiance {name} not installed in .venv (pyradiance)")
    return str(path)


def sh(args, cwd, stdout=None, timeout=300):
    p = subprocess.run([str(a) for a in args], cwd=cwd, env=rr.radiance_env(), stdout=stdout or subprocess.PIPE,
                       stderr=subprocess.PIPE, timeout=timeout)
    assert p.returncode == 0, f"{args[0]}: {p.stderr.decode(errors='replace')}"
    return p


def to_file(args, path: Path, cwd):
    with open(path, "wb") as f:
        sh(args, cwd, stdout=f)


def read_rgbe_pixels(path: Path) -> np.ndarray:
    """Radiance picture -> float RGB (H, W, 3) via pvalue (the referee's own reader)."""
    p = sh([tool("pvalue"), "-h", "-H", "-df", "-o", path], path.parent)
    header = sh([tool("getinfo"), "-d", path], path.parent).stdout.decode().split()
    h, w = int(header[-3]), int(header[-1])
    return np.frombuffer(p.stdout, dtype="<f4").reshape(h, w, 3).astype(np.float64)


def write_png(path: Path, rgb8: np.ndarray):
    import cv2

    cv2.imwrite(str(path), rgb8[..., ::-1])


def merged_photograph(candela_bin, source: Path, name: str, d: Path, view_words):
    """Simulate a bracket from an HDR picture, merge it with candela, calibrate at one pixel."""
    rgb = read_rgbe_pixels(source) * 179.0  # cd/m^2-like units per channel
    lum = rgb @ np.array([0.265, 0.670, 0.065])
    times = [1 / 8000 * 4.0**k for k in range(8)]  # 1/8000 s .. 2 s, 2 stops apart
    full_well = 2000.0  # cd/m^2 s that saturate
    folder = d / name
    folder.mkdir()
    lines = []
    for q, t in enumerate(times):
        s = np.clip(rgb * t / full_well, 0, 1)
        codes = np.round(np.power(s, 1 / 2.2) * 255).astype(np.uint8)
        write_png(folder / f"f{q}.png", codes)
        lines.append(f"f{q}.png {t!r}")
    (folder / "list.txt").write_text("\n".join(lines) + "\n")
    # Calibrate at the median-luminance pixel, where several exposures are well exposed.
    flat = np.argsort(lum.ravel())[lum.size // 2]
    y, x = divmod(int(flat), lum.shape[1])
    out = d / f"{name}.hdr"
    args = [candela_bin, "merge", "--list", folder / "list.txt", "--no-align", "-o", out,
            "--primaries", "radiance", "--calibrate", f"{x},{y},{lum[y, x]:.6g}"]
    p = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return out, view_words


@pytest.fixture(scope="session")
def pictures(candela_bin, tmp_path_factory):
    d = tmp_path_factory.mktemp("glare")
    evalglare = tool("evalglare")
    del evalglare
    room_rad = d / "room.rad"
    to_file([tool("mgf2rad"), HERE / "render_scenes" / "skylit_room.mgf"], room_rad, d)
    sky = sh([tool("gensky"), "12", "21", "12", "+s", "-a", "52", "-o", "-4.4", "-m", "-15"], d).stdout.decode()
    sky += (
        "skyfunc glow sky_glow 0 0 4 .9 .9 1.15 0\nsky_glow source sky 0 0 4 0 0 1 180\n"
        "skyfunc glow ground_glow 0 0 4 1.4 .9 .6 0\nground_glow source ground 0 0 4 0 0 -1 180\n"
    )
    (d / "sky.rad").write_text(sky)
    to_file([tool("oconv"), "sky.rad", "room.rad"], d / "room.oct", d)
    rp = [tool("rpict"), "-x", SIZE, "-y", SIZE, "-ab", "1", "-ad", "256", "-as", "64", "-aa", ".15", "-ar", "64"]
    out = {}
    for kind in ("a", "h"):
        path = d / f"rpict_vt{kind}.hdr"
        to_file(rp + [f"-vt{kind}", *ROOM_VIEW, "room.oct"], path, d)
        out[f"rpict_vt{kind}"] = (path, [])
        path = d / f"candela_vt{kind}.hdr"
        args = [candela_bin, "render", HERE / "render_scenes" / "skylit_room.mgf", "--sky", "clear",
                "--date", "2026-12-21", "--time", "12:00", "--lat", "52", "--lon", "4.4", "--tz", "1",
                "-x", SIZE, "-y", SIZE, "--spp", "16", f"-vt{kind}", *ROOM_VIEW, "-o", path]
        p = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, p.stderr
        out[f"candela_vt{kind}"] = (path, [])
    to_file([tool("oconv"), HERE / "scenes" / "night.rad"], d / "night.oct", d)
    night = d / "night.hdr"
    to_file(rp + ["-vth", "-vp", "3", ".5", "1.5", "-vd", "0", "1", "0", "-vu", "0", "0", "1", "-vh", "180",
                  "-vv", "180", "night.oct"], night, d)
    out["night"] = (night, [])
    out["photo"] = (PHOTO, [])
    out["merged_photo"] = merged_photograph(candela_bin, PHOTO, "merged_photo", d, PHOTO_VIEW)
    sunny_view = ["-vta", *ROOM_VIEW]
    out["merged_sun"] = merged_photograph(candela_bin, d / "rpict_vta.hdr", "merged_sun", d, sunny_view)
    return out


def evalglare_result(path: Path, view_words, extra=()):
    """evalglare -d: the source count and the final line's named values."""
    p = sh([tool("evalglare"), *extra, "-d", *view_words, path], path.parent)
    lines = p.stdout.decode().strip().splitlines()
    names, values = lines[-1].split(":", 1)
    result = dict(zip(names.split(","), map(float, values.split())))
    count_line = next(line for line in lines if "No pixels" in line)
    result["sources"] = int(count_line.split()[0])
    return result


def candela_result(candela_bin, path: Path, view_words, extra=()):
    # Beside nothing of the source tree: the photograph lives in conformance/glare.
    out = Path(tempfile.mkdtemp(prefix="glare_")) / "report.json"
    args = [candela_bin, "glare", *extra, *view_words, "--json", out, path]
    p = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300)
    assert "panicked" not in p.stderr, p.stderr
    assert p.returncode == 0, p.stderr
    return json.loads(out.read_text())[0]


def compare(name, ours, theirs):
    i = ours["indices"]
    ev_rel = ours["vertical_illuminance"] / theirs["E_v"] - 1.0
    d_dgp = i["dgp"] - theirs["dgp"]
    d_ugr = i["ugr"] - theirs["ugr"]
    RESULTS.append(
        f"{name:<24} Ev {theirs['E_v']:>10.1f} lx ({ev_rel:+.2e})  DGP {theirs['dgp']:.4f} ({d_dgp:+.4f})  "
        f"UGR {theirs['ugr']:>7.2f} ({d_ugr:+.3f})  sources {theirs['sources']}/{len(ours['sources'])}"
    )
    assert abs(ev_rel) < 0.01, f"{name}: Ev {ours['vertical_illuminance']} vs {theirs['E_v']}"
    assert abs(d_dgp) <= 0.01, f"{name}: DGP {i['dgp']} vs {theirs['dgp']}"
    assert abs(d_ugr) <= 0.5, f"{name}: UGR {i['ugr']} vs {theirs['ugr']}"
    assert len(ours["sources"]) == theirs["sources"], name
    for key, ref in (("dgi", "dgi"), ("cgi", "cgi")):
        if theirs["sources"] > 0:
            assert abs(i[key] - theirs[ref]) <= 0.5, f"{name}: {key} {i[key]} vs {theirs[ref]}"
    if theirs["vcp"] not in (0.0, 100.0):
        assert abs(i["vcp"] - theirs["vcp"]) <= 1.0, f"{name}: VCP {i['vcp']} vs {theirs['vcp']}"


NAMES = ["photo", "rpict_vta", "rpict_vth", "candela_vta", "candela_vth", "night", "merged_photo", "merged_sun"]


@pytest.mark.parametrize("name", NAMES)
def test_agrees_with_evalglare(candela_bin, pictures, name):
    path, view = pictures[name]
    compare(name, candela_result(candela_bin, path, view), evalglare_result(path, view))


@pytest.mark.parametrize(
    "label,theirs,ours",
    [
        ("task 5x", ["-t", "400", "380", "0.5"], ["--task", f"400,{786 - 1 - 380},0.5"]),
        ("-b 4 x mean", ["-b", "4"], ["-b", "4"]),
        ("no peaks", ["-x", "-b", "1500"], ["--no-peaks", "-b", "1500"]),
        ("search 0.4", ["-r", "0.4"], ["-r", "0.4"]),
    ],
)
def test_threshold_modes_on_the_photograph(candela_bin, label, theirs, ours):
    compare(f"photo, {label}", candela_result(candela_bin, PHOTO, [], ours), evalglare_result(PHOTO, [], theirs))


def test_sun_in_view_is_its_own_source(candela_bin, pictures):
    path, view = pictures["rpict_vta"]
    ours = candela_result(candela_bin, path, view)
    peaks = [s for s in ours["sources"] if s["peak"]]
    assert peaks and max(s["luminance"] for s in peaks) > 1e6


def test_low_light_factor_matches_evalglare(candela_bin, pictures):
    path, view = pictures["night"]
    theirs = evalglare_result(path, view, ["-C", "l+"])
    ours = candela_result(candela_bin, path, view, ["--low-light"])
    assert ours["vertical_illuminance"] < 1000
    assert abs(ours["indices"]["dgp"] - theirs["dgp"]) <= 0.01


def test_picture_without_view_is_refused(candela_bin, pictures, tmp_path):
    path, _ = pictures["merged_photo"]
    p = subprocess.run([str(candela_bin), "glare", path], capture_output=True, text=True)
    assert p.returncode != 0
    assert path.name in p.stderr and "VIEW" in p.stderr and "-vta" in p.stderr


def test_several_pictures_print_a_table(candela_bin, pictures):
    paths = [pictures[n][0] for n in ("rpict_vta", "rpict_vth", "night")]
    p = subprocess.run([str(candela_bin), "glare", *paths], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    rows = [line for line in p.stdout.splitlines() if line.strip()]
    assert rows[0].split()[:3] == ["picture", "Ev", "lx"] and len(rows) == 4


def test_hand_computed_dgp_for_one_source(candela_bin, tmp_path):
    """A uniform 100 cd/m^2 field with a 5-degree disc of 20,000 cd/m^2 on the line of sight."""
    n = 600
    j, i = np.mgrid[0:n, 0:n]
    u, v = (i + 0.5) / n - 0.5, 0.5 - (j + 0.5) / n
    r = np.hypot(u, v)
    theta = math.pi * r  # angular fisheye, 180 degrees
    alpha = math.radians(5.0)
    lum = np.where(theta <= alpha, 20000.0, 100.0)
    rgb = np.repeat((lum / 179.0)[..., None], 3, -1).astype(np.float32)
    pfm = tmp_path / "disc.pfm"
    with open(pfm, "wb") as f:
        f.write(f"PF\n{n} {n}\n-1.0\n".encode())
        f.write(rgb[::-1].tobytes())
    hdr = tmp_path / "disc.hdr"
    subprocess.run([str(candela_bin), "convert", pfm, hdr, "--primaries", "radiance"], check=True,
                   capture_output=True)
    ours = candela_result(candela_bin, hdr, ["-vta", "-vh", "180", "-vv", "180"])
    # Closed forms: a cap of half-angle a gives solid angle 2 pi (1 - cos a) and
    # cosine-weighted solid angle pi sin^2 a.
    omega = 2 * math.pi * (1 - math.cos(alpha))
    ev = 100.0 * math.pi + (20000.0 - 100.0) * math.pi * math.sin(alpha) ** 2
    dgp = 5.87e-5 * ev + 0.092 * math.log10(1 + 20000.0**2 * omega / ev**1.87) + 0.159
    assert len(ours["sources"]) == 1
    s = ours["sources"][0]
    assert abs(s["solid_angle"] / omega - 1) < 0.01
    assert abs(ours["vertical_illuminance"] / ev - 1) < 0.005
    assert abs(ours["indices"]["dgp"] - dgp) < 0.002, (ours["indices"]["dgp"], dgp)
    RESULTS.append(f"hand-computed disc: DGP {dgp:.4f}, candela {ours['indices']['dgp']:.4f}")


def test_zz_summary():
    print("\nglare conformance (evalglare 3.06 -d vs candela glare):")
    for line in RESULTS:
        print("  " + line)
