"""Tone mapping conformance: `candela tonemap` (histogram adjustment, seed App. F)
against Radiance 6 `pcond` from the pyradiance wheel.

Nine pictures of different character. Rendered here with rpict from the scenes in
`scenes/`: a sunlit office with a window, a room at night with bare bulbs, a mesopic
street, a hemispherical fisheye of a sunny sky; derived from them: the office dimmed
300x into the mesopic range, the office as an XYZE picture, which takes pcond's CIE
path, and the office "photographed" (seven noisy 8-bit exposures merged by `candela
merge`); and from `bench/inputs/`: a real HDR photograph of a night sky (Poly Haven's
"Moonless Golf", reduced to 256 x 128 with pfilt; half its pixels mesopic) and a hall
lit by saturated coloured tubes, rendered and taken as Rec. 2020 RGB (about 14 % of its
pixels outside the sRGB gamut). Each is mapped by pcond and by candela with the same
switches, both to sRGB primaries (`pcond -p` with the sRGB chromaticities) and both
written as RGBE, and the 8-bit sRGB-encoded results are compared: mean absolute
difference <= 1 code, 99th percentile <= 4 codes.

One case is a known failure of the referee, expected as such and nothing wider: Radiance
6.0a pcond dies (SIGSEGV) when it applies colour loss (-c) to an XYZE picture with a
pixel whose X is 0 and adds no veil and maps by histogram (not -l or -e). Its scotopic
luminance `cielum()` is then Y (1.33 (1 + (Y + Z) / X) - 1.68) = 0 * inf = NaN, and
`mapscan()` turns the NaN luminance into an index of its cumulative table far out of
bounds. With the veil added first every X is above 0, and the linear mapping reads no
table, so those cases run (and are compared). candela's run is required to succeed
in every case.

The comparison uses `--constants radiance`, the constants in which pcond departs from
the paper (veil share 0.08 instead of 0.087, pcond's RGB scotopic fit, 16 random
single-pixel samples per foveal sample in the histogram). With the paper's constants
(the default) the differences are those the documented departures cause; they are
bounded by the measured table PAPER_DIFFERENCES (docs/tonemap.md).
"""

import os
import shutil
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

SCENES = Path(__file__).parent / "scenes"
BENCH_INPUTS = Path(__file__).resolve().parent.parent / "bench" / "inputs"
REC2020_PRIMARIES = "0.708 0.292 0.170 0.797 0.131 0.046 0.3127 0.3290"
SRGB_PRIMARIES = "0.64 0.33 0.30 0.60 0.15 0.06 0.3127 0.3290".split()
FLAG_SETS = [[], ["-h"], ["-a"], ["-v"], ["-s"], ["-c"], ["-l"], ["-w"], ["-h", "-w"],
             ["-v", "-s", "-c"], ["-e", "+1"], ["-h", "-u", "300", "-d", "30"]]
RESULTS = {}


def radiance_env(radiance_bin):
    env = dict(os.environ)
    env["PATH"] = f"{radiance_bin}:{env.get('PATH', '')}"
    env["RAYPATH"] = str(radiance_bin.parent / "lib")
    return env


def run(cmd, env=None, stdout=None, cwd=None):
    return subprocess.run([str(c) for c in cmd], env=env, stdout=stdout, check=True,
                          cwd=cwd, stderr=subprocess.PIPE)


@pytest.fixture(scope="session")
def pictures(radiance_bin, candela_bin, tmp_path_factory):
    """Render (once per session) the six test pictures."""
    out = tmp_path_factory.mktemp("tonemap")
    env = radiance_env(radiance_bin)
    work = out / "scenes"
    shutil.copytree(SCENES, work)
    pics = {}
    for name in ["office", "night", "street", "sky"]:
        octree = out / f"{name}.oct"
        with open(octree, "wb") as f:
            run([radiance_bin / "oconv", f"{name}.rad"], env=env, stdout=f, cwd=work)
        pic = out / f"{name}.hdr"
        with open(pic, "wb") as f:
            run([radiance_bin / "rpict", "-vf", f"{name}.vf", "-x", "320", "-y", "240",
                 "-ab", "1", "-ad", "256", "-aa", ".2", "-ar", "32", "-ps", "2", "-dj", ".5",
                 octree], env=env, stdout=f, cwd=work)
        pics[name] = pic
    dim = out / "office_dim.hdr"
    with open(dim, "wb") as f:
        run([radiance_bin / "pcomb", "-s", "0.0033", pics["office"]], env=env, stdout=f)
    pics["office_dim"] = dim
    xyz = out / "office_xyze.hdr"
    run([radiance_bin / "ra_xyze", pics["office"], xyz], env=env)
    pics["office_xyze"] = xyz
    pics["office_photo"] = photographed(radiance_bin, candela_bin, pics["office"], out)
    night = out / "night_photo.hdr"
    with open(night, "wb") as f:
        run([radiance_bin / "pfilt", "-1", "-x", "256", "-y", "128",
             BENCH_INPUTS / "moonless_golf_1k.hdr"], env=env, stdout=f)
    pics["night_photo"] = night
    shutil.copy(BENCH_INPUTS / "neon.rad", work)
    with open(out / "neon.oct", "wb") as f:
        run([radiance_bin / "oconv", "neon.rad"], env=env, stdout=f, cwd=work)
    rendered = out / "neon_rendered.hdr"
    with open(rendered, "wb") as f:
        run([radiance_bin / "rpict", "-vf", BENCH_INPUTS / "neon.vf", "-x", "240", "-y", "120",
             "-pa", "0", "-ab", "1", "-ad", "128", "-as", "32", "-aa", ".25", "-ar", "16",
             "-ps", "2", "-dj", ".5", out / "neon.oct"], env=env, stdout=f, cwd=work)
    neon = out / "neon.hdr"
    with open(rendered, "rb") as src, open(neon, "wb") as f:
        subprocess.run([str(radiance_bin / "getinfo"), "-a", f"PRIMARIES= {REC2020_PRIMARIES}"],
                       stdin=src, stdout=f, check=True)
    pics["neon"] = neon
    return pics


def photographed(radiance_bin, candela_bin, pic, out):
    """The office as an HDR photograph: seven 8-bit sRGB exposures two stops apart,
    with photon-like noise, merged by `candela merge` (camera response recovery,
    quantisation and merge errors included, as in a bracketed photograph)."""
    rgb = read_radiance(radiance_bin, pic).astype(np.float64)
    rng = np.random.default_rng(7)
    lines = []
    for k in range(7):
        t = 2.0 ** (2 * k - 10)
        v = rgb * t * 4.0
        v = v + rng.normal(0.0, 1.0, v.shape) * np.sqrt(np.maximum(v, 0.0) / 4000.0)
        code = np.round(srgb8(v)).astype(np.uint8)
        name = out / f"bracket{k}.png"
        Image.fromarray(code).save(name)
        lines.append(f"{name} {t}")
    (out / "list.txt").write_text("\n".join(lines) + "\n")
    merged = out / "office_photo.hdr"
    run([candela_bin, "merge", "--list", out / "list.txt", "--no-align", "-o", merged])
    return merged


def read_radiance(radiance_bin, path):
    """Raw pixel values (exposure not undone), top row first."""
    info = subprocess.run([str(radiance_bin / "getinfo"), "-d", str(path)],
                          capture_output=True, text=True, check=True).stdout.split()
    h, w = int(info[-3]), int(info[-1])
    raw = subprocess.run([str(radiance_bin / "pvalue"), "-h", "-H", "-df", str(path)],
                         capture_output=True, check=True).stdout
    return np.frombuffer(raw, dtype=np.float32).reshape(h, w, 3)


def srgb8(v):
    v = np.clip(v, 0.0, 1.0)
    e = np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)
    return np.round(e * 255.0)


def pcond_colour_crash(radiance_bin, pic, flags):
    """Whether Radiance 6.0a pcond dies on this case (module docstring): colour loss on
    an XYZE picture with a pixel of X = 0, no veil, a histogram (not linear) mapping."""
    header = open(pic, "rb").read(4096).split(b"\n\n")[0]
    colour = "-c" in flags or "-h" in flags
    veil = "-v" in flags or "-h" in flags
    linear = "-l" in flags or "-e" in flags
    if b"FORMAT=32-bit_rle_xyze" not in header or not colour or veil or linear:
        return False
    return bool((read_radiance(radiance_bin, pic)[..., 0] == 0).any())


def compare(radiance_bin, candela_bin, pic, flags, constants, tmp_path):
    """8-bit sRGB codes of candela's and pcond's results: (mean, 99th percentile) of the
    absolute difference. Both write RGBE (display values for sRGB primaries) and both
    files are decoded the same way: RGBE's mantissa, shared by the three channels, steps
    the weak channels of saturated colours by up to 6 codes after the sRGB curve, which
    is the format's rounding, the same on both sides, and not the operator's."""
    env = radiance_env(radiance_bin)
    theirs = tmp_path / "pcond.hdr"
    ours = tmp_path / "ours.hdr"
    run([candela_bin, "tonemap", pic, ours, *flags, "--constants", constants])
    with open(theirs, "wb") as f:
        r = subprocess.run([str(c) for c in [radiance_bin / "pcond", *flags, "-p", *SRGB_PRIMARIES, pic]],
                           env=env, stdout=f, stderr=subprocess.PIPE)
    if pcond_colour_crash(radiance_bin, pic, flags):
        assert r.returncode == -signal.SIGSEGV, f"pcond was expected to crash: {r.returncode}"
        pytest.xfail("Radiance 6.0a pcond -c on XYZE with X = 0 pixels and no veil: NaN "
                     "scotopic luminance indexes its cumulative table out of bounds")
    assert r.returncode == 0, r.stderr
    ref = srgb8(read_radiance(radiance_bin, theirs))
    got = srgb8(read_radiance(radiance_bin, ours))
    assert got.shape == ref.shape
    d = np.abs(got - ref)
    return float(d.mean()), float(np.percentile(d, 99))


@pytest.mark.parametrize("flags", FLAG_SETS, ids=lambda f: " ".join(f) or "default")
@pytest.mark.parametrize("scene", ["office", "night", "street", "sky", "office_dim", "office_xyze",
                                   "office_photo", "night_photo", "neon"])
def test_matches_pcond(pictures, radiance_bin, candela_bin, scene, flags, tmp_path):
    mae, p99 = compare(radiance_bin, candela_bin, pictures[scene], flags, "radiance", tmp_path)
    RESULTS[("radiance", scene, " ".join(flags) or "-")] = (mae, p99)
    assert mae <= 1.0 and p99 <= 4.0, f"{scene} {flags}: MAE {mae:.3f}, P99 {p99:.1f}"


# With the paper's constants: the measured difference from pcond (MAE, P99 in codes) of
# each picture and switch set. It comes from the documented departures (the histogram
# without random pixel samples the largest: in the dimmed office pcond falls back to a
# linear map, the paper's histogram is adjusted); docs/tonemap.md has the table. The
# test allows what the radiance-mode comparison shows as the operator's own numerical
# distance from pcond (MAE under 0.4, P99 1 code) on top: 0.5 and 2 codes.
PAPER_DIFFERENCES = {
    "office": {"-": (3.02, 5), "-h": (5.89, 13), "-v": (2.26, 9), "-c": (3.04, 5)},
    "night": {"-": (8.23, 26), "-h": (3.30, 14), "-v": (3.18, 11), "-c": (8.44, 26)},
    "street": {"-": (4.63, 23), "-h": (9.02, 46), "-v": (9.21, 15), "-c": (4.58, 16)},
    "sky": {"-": (12.33, 45), "-h": (6.13, 19), "-v": (4.45, 37), "-c": (12.33, 45)},
    "office_dim": {"-": (4.18, 7), "-h": (60.25, 76), "-v": (5.13, 14), "-c": (10.52, 17)},
    "office_photo": {"-": (8.80, 22), "-h": (5.59, 14), "-v": (12.35, 21), "-c": (8.80, 22)},
    "night_photo": {"-": (3.01, 7), "-h": (5.47, 17), "-v": (7.09, 16), "-c": (4.71, 10)},
    "neon": {"-": (2.24, 14), "-h": (5.05, 16), "-v": (4.88, 14), "-c": (2.24, 14)},
}


@pytest.mark.parametrize("flags", [[], ["-h"], ["-v"], ["-c"]], ids=lambda f: " ".join(f) or "default")
@pytest.mark.parametrize("scene", list(PAPER_DIFFERENCES))
def test_paper_constants_against_pcond(pictures, radiance_bin, candela_bin, scene, flags, tmp_path):
    """With the paper's constants the output differs from pcond by what the documented
    differences cause, and by no more than was measured (PAPER_DIFFERENCES)."""
    mae, p99 = compare(radiance_bin, candela_bin, pictures[scene], flags, "paper", tmp_path)
    key = " ".join(flags) or "-"
    RESULTS[("paper", scene, key)] = (mae, p99)
    want_mae, want_p99 = PAPER_DIFFERENCES[scene][key]
    assert mae <= want_mae + 0.5 and p99 <= want_p99 + 2, (
        f"{scene} {flags}: MAE {mae:.3f} (measured {want_mae}), P99 {p99:.1f} (measured {want_p99})")


def test_macbethcal_correction_matches_pcond_f(pictures, radiance_bin, candela_bin, tmp_path):
    """pcond -f: a device correction file made by Radiance's own macbethcal from a
    chart picture whose patches went through a known distortion."""
    env = radiance_env(radiance_bin)
    patches = np.array([
        [.18, .11, .08], [.56, .36, .28], [.16, .21, .34], [.12, .15, .08], [.27, .23, .43],
        [.19, .47, .41], [.62, .26, .06], [.10, .11, .38], [.53, .12, .14], [.13, .06, .15],
        [.39, .51, .09], [.69, .40, .05], [.05, .05, .28], [.09, .29, .09], [.44, .04, .05],
        [.81, .60, .02], [.51, .12, .31], [.00, .22, .38], [.87, .87, .86], [.58, .59, .59],
        [.36, .36, .36], [.19, .19, .19], [.09, .09, .09], [.03, .03, .03]])
    shown = 0.8 * np.power(patches, 1.15) * np.array([1.05, 1.0, 0.9])
    chart = np.zeros((400, 600, 3), np.float32)
    for i, c in enumerate(shown):
        r, k = divmod(i, 6)
        chart[r * 100 + 10:r * 100 + 90, k * 100 + 10:k * 100 + 90] = c
    raw = tmp_path / "chart.f32"
    chart.astype("<f4").tofile(raw)
    pic = tmp_path / "chart.hdr"
    with open(pic, "wb") as f:
        run([radiance_bin / "pvalue", "-r", "-df", "-h", "-H", "-y", "400", "+x", "600", raw],
            env=env, stdout=f)
    cal = tmp_path / "chart.cal"
    run([radiance_bin / "macbethcal", "-p", "0", "399", "599", "399", "0", "0", "599", "0", pic, cal],
        env=env)
    for flags in [[], ["-h"]]:
        theirs = tmp_path / "pcond.hdr"
        with open(theirs, "wb") as f:
            run([radiance_bin / "pcond", *flags, "-f", cal, pictures["office"]], env=env, stdout=f)
        ours = tmp_path / "ours.png"
        run([candela_bin, "tonemap", pictures["office"], ours, *flags, "-f", cal,
             "--constants", "radiance"])
        ref = srgb8(read_radiance(radiance_bin, theirs))
        got = np.asarray(Image.open(ours).convert("RGB")).astype(np.float64)
        d = np.abs(got - ref)
        RESULTS[("radiance", "office -f", " ".join(flags) or "-")] = (d.mean(), np.percentile(d, 99))
        assert d.mean() <= 1.0 and np.percentile(d, 99) <= 4.0


def test_mapping_file_and_verbose_report(pictures, candela_bin, tmp_path):
    mapping = tmp_path / "map.txt"
    r = subprocess.run([str(candela_bin), "tonemap", str(pictures["office"]), str(tmp_path / "o.png"),
                        "-h", "-x", str(mapping), "--verbose"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "foveal image 66x" in r.stderr and "histogram adjustment" in r.stderr
    rows = np.loadtxt(mapping)
    assert rows.shape == (100, 2)
    assert np.all(np.diff(rows[:, 0]) > 0) and np.all(np.diff(rows[:, 1]) >= 0)
    assert rows[:, 1].min() >= 1.0 - 1e-9 and rows[:, 1].max() <= 100.0 + 1e-9


def pytest_terminal_summary_lines():
    lines = [f"{'constants':9} {'picture':12} {'flags':14} {'MAE':>6} {'P99':>5}"]
    for (c, s, f), (m, p) in sorted(RESULTS.items()):
        lines.append(f"{c:9} {s:12} {f:14} {m:6.3f} {p:5.1f}")
    return lines
