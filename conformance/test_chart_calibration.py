"""Camera colour calibration from a photographed Macbeth ColorChecker: `candela calibrate
chart` against Radiance 6 `macbethcal` (pyradiance wheel) and colour-science.

Synthetic chart photographs: the 24 reference colours (Radiance RGB, equal-energy white)
placed in perspective in a 640 x 480 picture, then "photographed" by a known camera: a
3 x 3 crosstalk matrix, a different power-law response per channel, mild vignetting
(3 % at the picture corners), 1 % Gaussian noise per pixel and, in one case, impulse
noise (0.5 % of the pixels dust-dark or hot). The corrections are judged on a probe
picture holding the noise-free camera value of each patch, corrected by `pcomb -f` and
by `candela convert --calibration`, with CIEDE2000 computed by colour-science.

* Ohta references (the built-in chart colours, recomputed here by colour-science):
  mean CIEDE2000 after correction <= 1.
* macbethcal's own references (read from `macbethcal -m`, given to candela as an xyY
  table so both fit the same targets): candela with macbethcal's method
  (`--macbethcal-curves --iterations 0`) agrees with macbethcal within 1 % (of the
  patch's largest channel) where macbethcal's fit is good (CIEDE2000 < 1.5); the
  default fit's mean CIEDE2000 is reported beside macbethcal's and must not be worse.
* `pcomb -f ours.cal` equals `candela convert --calibration ours.cal` (and the JSON) to
  1 %; `candela tonemap -f ours.cal` matches `pcond -f ours.cal`.
* Bad inputs fail with a message naming the problem and write no file.
* A real photograph (conformance/chart_photos/, PlantCV's source1_img.png), linearised
  by `candela convert`: both tools' corrections, applied by `pcomb -f`, reduce the
  CIEDE2000 against macbethcal's references; candela's default is not worse.
"""

from __future__ import annotations

import json
import os
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

warnings.filterwarnings("ignore")
import colour  # noqa: E402

W, H = 640, 480
# Chart corners (upper left, upper right, lower right, lower left), picture coordinates
# with y down, continuous (pixel centres at +0.5).
QUAD = [(70, 60), (580, 85), (560, 420), (90, 400)]
# Camera channel mixing and per-channel response exponents: a mild and a strong case.
CAMERAS = {
    "mild": (np.array([[0.82, 0.14, 0.04], [0.08, 0.84, 0.08], [0.03, 0.17, 0.80]]),
             np.array([1.08, 1.0, 0.93])),
    "strong": (np.array([[0.70, 0.25, 0.05], [0.15, 0.70, 0.15], [0.05, 0.30, 0.65]]),
               np.array([1.15, 1.0, 0.88])),
}
GAIN = 0.75
RADIANCE_PRIMARIES = np.array([[0.640, 0.330], [0.290, 0.600], [0.150, 0.060]])
WHITE_E = np.array([1 / 3, 1 / 3])
NPM = colour.normalised_primary_matrix(RADIANCE_PRIMARIES, WHITE_E)
RESULTS: dict[str, str] = {}


def radiance_env(radiance_bin):
    env = dict(os.environ)
    env["PATH"] = f"{radiance_bin}:{env.get('PATH', '')}"
    env["RAYPATH"] = str(radiance_bin.parent / "lib")
    return env


def run(cmd, env=None, stdout=None):
    return subprocess.run([str(c) for c in cmd], env=env, stdout=stdout or subprocess.PIPE,
                          stderr=subprocess.PIPE, check=True, text=stdout is None)


def write_hdr(radiance_bin, a, path):
    h, w, _ = a.shape
    raw = path.with_suffix(".f32")
    a.astype("<f4").tofile(raw)
    with open(path, "wb") as f:
        run([radiance_bin / "pvalue", "-r", "-df", "-h", "-H", "-y", h, "+x", w, raw],
            env=radiance_env(radiance_bin), stdout=f)


def read_hdr(radiance_bin, path):
    info = run([radiance_bin / "getinfo", "-d", path]).stdout.split()
    h, w = int(info[-3]), int(info[-1])
    raw = subprocess.run([str(radiance_bin / "pvalue"), "-h", "-H", "-df", str(path)],
                         capture_output=True, check=True).stdout
    return np.frombuffer(raw, dtype=np.float32).reshape(h, w, 3).astype(np.float64)


def homography(src, dst):
    a, b = [], []
    for (s, t), (x, y) in zip(src, dst):
        a.append([s, t, 1, 0, 0, 0, -s * x, -t * x])
        b.append(x)
        a.append([0, 0, 0, s, t, 1, -s * y, -t * y])
        b.append(y)
    h = np.linalg.solve(np.array(a, float), np.array(b, float))
    return np.append(h, 1).reshape(3, 3)


def camera(scene, kind="mild"):
    """The simulated camera: crosstalk, then a power-law response per channel."""
    mix, gamma = CAMERAS[kind]
    return GAIN * np.power(np.clip(scene @ mix.T, 0, None), gamma)


def photograph(refs, noise=0.01, vignetting=0.03, impulses=0.0, exposure=1.0, seed=7,
               kind="mild"):
    inv = np.linalg.inv(homography([(0, 0), (1, 0), (1, 1), (0, 1)], QUAD))
    yy, xx = np.mgrid[0:H, 0:W]
    p = np.stack([xx + 0.5, yy + 0.5, np.ones_like(xx)], -1).astype(float) @ inv.T
    s, t = p[..., 0] / p[..., 2] * 6, p[..., 1] / p[..., 2] * 4
    scene = np.full((H, W, 3), 0.2)
    inside = (s >= 0) & (s < 6) & (t >= 0) & (t < 4)
    col, row = np.clip(s.astype(int), 0, 5), np.clip(t.astype(int), 0, 3)
    fu, fv = s - col, t - row
    patch = inside & (fu > 0.1) & (fu < 0.9) & (fv > 0.1) & (fv < 0.9)
    scene[inside] = 0.02
    scene[patch] = refs[(row * 6 + col)[patch]]
    r2 = ((xx - W / 2) ** 2 + (yy - H / 2) ** 2) / ((W / 2) ** 2 + (H / 2) ** 2)
    scene = scene * (1 - vignetting * r2)[..., None] * exposure
    rng = np.random.default_rng(seed)
    raw = camera(scene, kind) * (1 + noise * rng.standard_normal((H, W, 3)))
    if impulses:
        hit = rng.random((H, W)) < impulses
        raw[hit] = np.where(rng.random((hit.sum(), 1)) < 0.5, 0.0, 4.0 * raw[hit] + 0.5)
    return raw.astype(np.float32)


def corners_arg():
    """macbethcal -p order (ul, ur, ll, lr), y measured from the bottom."""
    ul, ur, lr, ll = QUAD
    flip = lambda q: (q[0], H - 1 - q[1])  # noqa: E731
    return [*flip(ul), *flip(ur), *flip(ll), *flip(lr)]


def lab(rgb):
    return colour.XYZ_to_Lab(np.asarray(rgb) @ NPM.T, illuminant=WHITE_E)


def de2000(a, b):
    return colour.delta_E(lab(a), lab(b), method="CIE 2000")


def ohta_references():
    """The built-in chart colours, recomputed by colour-science: Ohta's reflectances,
    CIE 1931 2 degree observer, illuminant E, Radiance RGB."""
    sds = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    shape = colour.SpectralShape(380, 780, 1)
    ill = colour.sd_constant(1.0, shape)
    xyz = np.array([colour.sd_to_XYZ(sd.copy().align(shape), cmfs.copy().align(shape), ill,
                                     method="Integration") / 100 for sd in sds.values()])
    return xyz @ np.linalg.inv(NPM).T


def calibrate(candela_bin, photo, out, *extra):
    r = subprocess.run([str(candela_bin), "calibrate", "chart", str(photo), "--corners",
                        ",".join(map(str, corners_arg())), "-o", str(out), *map(str, extra)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stderr


def probe(radiance_bin, tmp_path, refs, kind="mild"):
    """A 6 x 4 picture of the noise-free camera value of each patch."""
    path = tmp_path / "probe.hdr"
    write_hdr(radiance_bin, camera(refs, kind).reshape(4, 6, 3).astype(np.float32), path)
    return path


def pcomb(radiance_bin, cal, pic, out):
    with open(out, "wb") as f:
        run([radiance_bin / "pcomb", "-f", cal.resolve(), pic], env=radiance_env(radiance_bin),
            stdout=f)
    return read_hdr(radiance_bin, out).reshape(24, 3)


@pytest.fixture(scope="module")
def macbeth_refs(radiance_bin, tmp_path_factory):
    """macbethcal's reference colours (its `-m` raw correspondence output)."""
    tmp = tmp_path_factory.mktemp("mbrefs")
    pic = tmp / "boot.hdr"
    write_hdr(radiance_bin, photograph(ohta_references(), noise=0, vignetting=0), pic)
    out = tmp / "boot.txt"
    run([radiance_bin / "macbethcal", "-m", "-p", *corners_arg(), pic, out],
        env=radiance_env(radiance_bin))
    rows = [line.split() for line in out.read_text().splitlines() if not line.startswith("#")]
    return np.array([[float(v) for v in r[3:]] for r in rows])


def test_reproduces_ohta_references(radiance_bin, candela_bin, tmp_path):
    refs = ohta_references()
    pic = tmp_path / "chart.hdr"
    write_hdr(radiance_bin, photograph(refs, impulses=0.005), pic)
    cal, js = tmp_path / "camera.cal", tmp_path / "camera.json"
    calibrate(candela_bin, pic, cal, "--json", js, "--check", tmp_path / "check.png")
    doc = json.loads(js.read_text())
    ours_refs = np.array([p["reference"] for p in doc["patches"]])
    assert np.abs(ours_refs - refs).max() < 2e-3, np.abs(ours_refs - refs).max()
    pr = probe(radiance_bin, tmp_path, refs)
    conv = tmp_path / "conv.hdr"
    run([candela_bin, "convert", "--calibration", cal, pr, conv])
    got = read_hdr(radiance_bin, conv).reshape(24, 3)
    d = de2000(refs, got)
    RESULTS["ohta"] = (f"built-in references, impulse noise: mean dE00 {d.mean():.3f}, "
                       f"max {d.max():.3f}; raw (JSON 'before') "
                       f"{doc['mean_delta_e2000_before']:.2f}")
    assert d.mean() <= 1.0, d
    assert (tmp_path / "check.png").stat().st_size > 0


@pytest.mark.parametrize("kind,impulses", [("mild", 0.0), ("mild", 0.005), ("strong", 0.0)],
                         ids=["mild", "mild-impulse-noise", "strong"])
def test_against_macbethcal(radiance_bin, candela_bin, macbeth_refs, tmp_path, kind, impulses):
    refs = macbeth_refs
    pic = tmp_path / "chart.hdr"
    write_hdr(radiance_bin, photograph(refs, impulses=impulses, kind=kind), pic)
    table = tmp_path / "refs.txt"
    np.savetxt(table, colour.XYZ_to_xyY(refs @ NPM.T), fmt="%.7f")
    theirs_cal = tmp_path / "theirs.cal"
    run([radiance_bin / "macbethcal", "-p", *corners_arg(), pic, theirs_cal],
        env=radiance_env(radiance_bin))
    ls_cal, ours_cal = tmp_path / "ls.cal", tmp_path / "ours.cal"
    calibrate(candela_bin, pic, ls_cal, "--reference", table, "--iterations", "0",
              "--macbethcal-curves")
    calibrate(candela_bin, pic, ours_cal, "--reference", table)
    pr = probe(radiance_bin, tmp_path, refs, kind)
    theirs = pcomb(radiance_bin, theirs_cal, pr, tmp_path / "t.hdr")
    ls = pcomb(radiance_bin, ls_cal, pr, tmp_path / "l.hdr")
    ours = pcomb(radiance_bin, ours_cal, pr, tmp_path / "o.hdr")
    d_theirs, d_ls, d_ours = de2000(refs, theirs), de2000(refs, ls), de2000(refs, ours)
    good = d_theirs < 1.5
    rel = np.abs(ls - theirs).max(1) / np.abs(theirs).max(1)
    RESULTS[f"macbethcal {kind}{' impulses' if impulses else ''}"] = (
        f"mean dE00 macbethcal {d_theirs.mean():.3f} (max {d_theirs.max():.2f}), "
        f"ours (macbethcal's method) {d_ls.mean():.3f}, ours {d_ours.mean():.3f} "
        f"(max {d_ours.max():.2f}); macbethcal's method vs macbethcal on {good.sum()} good "
        f"patches: max {100 * rel[good].max():.2f} %")
    if not impulses:
        assert good.sum() >= 18 and rel[good].max() <= 0.01, (rel, d_theirs)
    assert d_ours.mean() <= d_theirs.mean() + 0.02, (d_ours.mean(), d_theirs.mean())
    assert d_ours.mean() <= 1.0


def test_pcomb_and_convert_agree(radiance_bin, candela_bin, macbeth_refs, tmp_path):
    refs = macbeth_refs
    pic = tmp_path / "chart.hdr"
    write_hdr(radiance_bin, photograph(refs), pic)
    cal, js = tmp_path / "ours.cal", tmp_path / "ours.json"
    calibrate(candela_bin, pic, cal, "--json", js)
    # The whole chart photograph, not just the probe: every value range the curves see.
    theirs = read_hdr(radiance_bin, pic)
    with open(tmp_path / "p.hdr", "wb") as f:
        run([radiance_bin / "pcomb", "-f", cal.resolve(), pic], env=radiance_env(radiance_bin),
            stdout=f)
    want = read_hdr(radiance_bin, tmp_path / "p.hdr")
    worst = {}
    for src in (cal, js):
        out = tmp_path / f"c_{src.suffix[1:]}.hdr"
        run([candela_bin, "convert", "--calibration", src, pic, out])
        got = read_hdr(radiance_bin, out)
        rel = np.abs(got - want) / np.maximum(np.abs(want).max(-1, keepdims=True), 0.01)
        worst[src.suffix] = rel.max()
        assert rel.max() <= 0.01, (src, rel.max())
    RESULTS["pcomb vs convert"] = ", ".join(f"{k} max {100 * v:.3f} %" for k, v in worst.items())
    assert theirs.shape == want.shape


def test_tonemap_f_reads_our_file_like_pcond(radiance_bin, candela_bin, macbeth_refs, tmp_path):
    pic = tmp_path / "chart.hdr"
    write_hdr(radiance_bin, photograph(macbeth_refs), pic)
    cal = tmp_path / "ours.cal"
    calibrate(candela_bin, pic, cal)
    theirs = tmp_path / "pcond.hdr"
    with open(theirs, "wb") as f:
        run([radiance_bin / "pcond", "-f", cal.resolve(), pic], env=radiance_env(radiance_bin),
            stdout=f)
    ours = tmp_path / "ours.png"
    run([candela_bin, "tonemap", pic, ours, "-f", cal, "--constants", "radiance"])
    from PIL import Image

    v = np.clip(read_hdr(radiance_bin, theirs), 0, 1)
    ref = np.round(255 * np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055))
    got = np.asarray(Image.open(ours).convert("RGB")).astype(np.float64)
    d = np.abs(got - ref)
    RESULTS["tonemap -f vs pcond -f"] = f"MAE {d.mean():.3f} codes, P99 {np.percentile(d, 99):.1f}"
    assert d.mean() <= 1.0 and np.percentile(d, 99) <= 4.0


@pytest.mark.parametrize("case", ["outside", "small", "clipped", "upside-down"])
def test_bad_inputs_fail_cleanly(radiance_bin, candela_bin, tmp_path, case):
    refs = ohta_references()
    pic = tmp_path / "chart.hdr"
    corners = corners_arg()
    if case == "small":
        write_hdr(radiance_bin, camera(refs).reshape(4, 6, 3).astype(np.float32), pic)
        corners = [0, 3, 5, 3, 0, 0, 5, 0]
        want = "too small"
    else:
        write_hdr(radiance_bin, photograph(refs, exposure=8.0 if case == "clipped" else 1.0), pic)
        want = {"outside": "outside", "clipped": "clipped", "upside-down": "brighter"}[case]
    if case == "outside":
        corners[2] = W + 50
    if case == "clipped":
        extra = ["--clip", "1.0"]
    else:
        extra = []
    if case == "upside-down":
        corners = corners[4:] + corners[:4]
    out = tmp_path / "camera.cal"
    r = subprocess.run([str(candela_bin), "calibrate", "chart", str(pic), "--corners",
                        ",".join(map(str, corners)), "-o", str(out), "--json",
                        str(tmp_path / "c.json"), *extra], capture_output=True, text=True)
    assert r.returncode != 0
    assert want in r.stderr, r.stderr
    assert not out.exists() and not (tmp_path / "c.json").exists()



# A real photograph: PlantCV's tests/testdata/source1_img.png (conformance/chart_photos/
# SOURCES.md), an 8-bit sRGB picture of a classic 24-patch chart standing on its side in
# a phenotyping cabinet (dark skin at the upper right of the picture, white at the upper
# left). Corners from the patch centres (least-squares projective fit, 0.5 px residual),
# in macbethcal -p order, y from the bottom.
REAL_PHOTO = Path(__file__).resolve().parent / "chart_photos" / "plantcv_source1.png"
REAL_CORNERS = [244, 178, 242, 51, 160, 180, 158, 53]


def patch_means(pic, corners, frac=0.4):
    """Mean of the central `frac` x `frac` of each patch (chart order), from the corners
    (macbethcal -p order, y from the bottom) by the projective map of the unit square."""
    h = pic.shape[0]
    ul, ur, ll, lr = (corners[i:i + 2] for i in range(0, 8, 2))
    quad = [(x, h - y) for x, y in (ul, ur, lr, ll)]
    m = homography([(0, 0), (1, 0), (1, 1), (0, 1)], quad)
    inv = np.linalg.inv(m)
    yy, xx = np.mgrid[0:h, 0:pic.shape[1]]
    p = np.stack([xx + 0.5, yy + 0.5, np.ones_like(xx)], -1).astype(float) @ inv.T
    s, t = p[..., 0] / p[..., 2] * 6, p[..., 1] / p[..., 2] * 4
    out = []
    for i in range(24):
        r, c = divmod(i, 6)
        sel = ((np.abs(s - c - 0.5) < frac / 2) & (np.abs(t - r - 0.5) < frac / 2))
        assert sel.sum() >= 16, (i, sel.sum())
        out.append(pic[sel].mean(0))
    return np.array(out)


def test_real_photograph_against_macbethcal(radiance_bin, candela_bin, macbeth_refs, tmp_path):
    """Both tools calibrate from the real photograph (linearised by `candela convert`),
    fitting macbethcal's references; each correction is applied with `pcomb -f` to the
    photograph and the corrected patches are compared with the references (CIEDE2000 by
    colour-science). Both must more than halve the error; candela with macbethcal's
    method must give macbethcal's corrected colours within 4 % where macbethcal's fit is
    good (see below why not 1 %), and candela's default fit must not be worse than
    macbethcal's on the mean."""
    refs = macbeth_refs
    pic = tmp_path / "photo.hdr"
    run([candela_bin, "convert", REAL_PHOTO, pic])
    table = tmp_path / "refs.txt"
    np.savetxt(table, colour.XYZ_to_xyY(refs @ NPM.T), fmt="%.7f")
    corners = ",".join(map(str, REAL_CORNERS))
    theirs_cal = tmp_path / "theirs.cal"
    run([radiance_bin / "macbethcal", "-p", *REAL_CORNERS, pic, theirs_cal],
        env=radiance_env(radiance_bin))
    cals = {}
    for name, extra in (("ls", ["--iterations", "0", "--macbethcal-curves"]), ("ours", [])):
        cals[name] = tmp_path / f"{name}.cal"
        r = subprocess.run([str(candela_bin), "calibrate", "chart", str(pic), "--corners",
                            corners, "-o", str(cals[name]), "--reference", str(table),
                            "--json", str(tmp_path / f"{name}.json"), *extra],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    raw = patch_means(read_hdr(radiance_bin, pic), REAL_CORNERS)
    # Before: the linearised camera values scaled by one factor fitted on the neutral row.
    k = (raw[18:] * refs[18:]).sum() / (raw[18:] ** 2).sum()
    d_before = de2000(refs, k * raw)
    got = {}
    for name, cal in (("macbethcal", theirs_cal), ("ls", cals["ls"]), ("ours", cals["ours"])):
        out = tmp_path / f"corr_{name}.hdr"
        with open(out, "wb") as f:
            run([radiance_bin / "pcomb", "-f", cal.resolve(), pic],
                env=radiance_env(radiance_bin), stdout=f)
        got[name] = patch_means(read_hdr(radiance_bin, out), REAL_CORNERS)
    d = {n: de2000(refs, v) for n, v in got.items()}
    good = d["macbethcal"] < 1.5
    rel = np.abs(got["ls"] - got["macbethcal"]).max(1) / np.abs(got["macbethcal"]).max(1)
    doc = json.loads((tmp_path / "ours.json").read_text())
    RESULTS["real photograph (PlantCV source1_img)"] = (
        f"before mean dE00 {d_before.mean():.2f} (max {d_before.max():.2f}); macbethcal "
        f"{d['macbethcal'].mean():.3f} (max {d['macbethcal'].max():.2f}); ours with "
        f"macbethcal's method {d['ls'].mean():.3f} (max {d['ls'].max():.2f}); ours "
        f"{d['ours'].mean():.3f} (max {d['ours'].max():.2f}); JSON (fit data) "
        f"{doc['mean_delta_e2000_after']:.3f}; macbethcal's method vs macbethcal on "
        f"{good.sum()} good patches: max {100 * rel[good].max():.2f} %, all 24: "
        f"max {100 * rel.max():.2f} %")
    for n in d:
        assert d[n].mean() < 0.5 * d_before.mean(), (n, d[n].mean(), d_before.mean())
    # The two tools sample differently (macbethcal: plain mean of the central 30 %; candela:
    # robust mean of the inner half: up to 1 % on the patches of this 8-bit picture and
    # 3.8 % on the black one, which moves the bottom of the curves; and macbethcal's
    # white patch reads 1.004 (255) in all three channels: 4 % here, not 1 %.
    assert good.sum() >= 12 and rel[good].max() <= 0.04, (rel, d["macbethcal"])
    assert d["ours"].mean() <= d["macbethcal"].mean() + 0.02, (d["ours"], d["macbethcal"])



# Automatic detection (no --corners): the synthetic perspective photograph, the real
# photograph, and a picture without a chart.
def detect(candela_bin, pic, out, *extra):
    return subprocess.run([str(candela_bin), "calibrate", "chart", str(pic), "-o", str(out),
                           "--json", str(out.with_suffix(".json")), *map(str, extra)],
                          capture_output=True, text=True)


def apply_json(doc, rgb):
    """Curves (piecewise linear, extended linearly past both ends), then the matrix."""
    out = np.empty_like(rgb)
    for c in range(3):
        x, y = np.array(doc["curve_x"][c]), np.array(doc["curve_y"][c])
        v = rgb[:, c]
        k = np.clip(np.searchsorted(x, v) - 1, 0, len(x) - 2)
        out[:, c] = y[k] + (v - x[k]) * (y[k + 1] - y[k]) / (x[k + 1] - x[k])
    return out @ np.array(doc["matrix"]).T


def test_detects_the_chart_like_given_corners(radiance_bin, candela_bin, tmp_path):
    refs = ohta_references()
    pic = tmp_path / "chart.hdr"
    write_hdr(radiance_bin, photograph(refs), pic)
    given, found = tmp_path / "given.cal", tmp_path / "found.cal"
    calibrate(candela_bin, pic, given, "--json", given.with_suffix(".json"))
    r = detect(candela_bin, pic, found)
    assert r.returncode == 0 and "detected chart" in r.stderr, r.stderr
    doc = json.loads(found.with_suffix(".json").read_text())
    size = np.hypot(QUAD[1][0] - QUAD[0][0], QUAD[1][1] - QUAD[0][1])
    err = np.hypot(*(np.reshape(doc["corners"], (4, 2)) - np.reshape(corners_arg(), (4, 2))).T)
    assert err.max() <= 0.02 * size, (doc["corners"], corners_arg())
    # Both corrections applied from their JSON (full precision, no RGBE rounding) to the
    # noise-free camera value of each patch.
    outs = [apply_json(json.loads(c.with_suffix(".json").read_text()), camera(refs))
            for c in (given, found)]
    d = de2000(outs[0], outs[1])
    RESULTS["detection, synthetic perspective chart"] = (
        f"corners off by {err.max():.2f} px at most ({100 * err.max() / size:.2f} % of the "
        f"chart width), fits differ by {d.mean():.4f} (max {d.max():.4f}) dE00")
    assert d.max() <= 0.1, d


def test_detects_the_real_photograph(candela_bin, tmp_path):
    hdr = tmp_path / "real.hdr"
    run([str(candela_bin), "convert", str(REAL_PHOTO), str(hdr)])
    out = tmp_path / "real.cal"
    r = detect(candela_bin, hdr, out)
    assert r.returncode == 0 and "detected chart" in r.stderr, r.stderr
    doc = json.loads(out.with_suffix(".json").read_text())
    err = np.hypot(*(np.reshape(doc["corners"], (4, 2)) - np.reshape(REAL_CORNERS, (4, 2))).T)
    RESULTS["detection, real photograph"] = (
        f"corners off by {err.max():.2f} px at most from SOURCES.md's, "
        f"{r.stderr.splitlines()[0]}")
    assert err.max() <= 0.02 * 127, doc["corners"]
    # The PNG itself: found, then refused for its clipped white (default --clip 0.99).
    r = detect(candela_bin, REAL_PHOTO, tmp_path / "png.cal")
    assert r.returncode != 0 and "detected chart" in r.stderr and "clipped" in r.stderr, r.stderr


def test_refuses_a_picture_without_a_chart(radiance_bin, candela_bin, tmp_path):
    rng = np.random.default_rng(3)
    yy, xx = np.mgrid[0:H, 0:W]
    scene = 0.2 + 0.1 * np.sin(xx / 40.0)[..., None] * np.array([1.0, 0.8, 0.6])
    pic = tmp_path / "nochart.hdr"
    write_hdr(radiance_bin, (scene * (1 + 0.01 * rng.standard_normal((H, W, 3))))
              .astype(np.float32), pic)
    out = tmp_path / "x.cal"
    r = detect(candela_bin, pic, out)
    assert r.returncode != 0 and ("no colour chart" in r.stderr or "unsure" in r.stderr), r.stderr
    assert not out.exists()


def test_zz_report():
    """Print the measured numbers (pytest -s shows them)."""
    for k, v in RESULTS.items():
        print(f"chart calibration: {k}: {v}")
