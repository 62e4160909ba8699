"""Render conformance against Mitsuba 3: the seed's App. C test room (bench/appc.py).

The room (both lamps on) is built twice: as MGF for `candela render` (bench/appc.py's
`scene("both")`) and as a Mitsuba 3 scene dict for `mi.load_dict` in a spectral variant
(`llvm_ad_spectral` when its JIT works, else `scalar_spectral`):

* geometry: the six walls as `rectangle`s facing into the room, the two 0.4 x 0.4 m
  ceiling lamps as `rectangle`s facing down (area emitters, front side only, as MGF's `ed`),
  the two `sphere`s;
* materials: `diffuse` with the MGF reflectance spectra at 380..780 nm every 10 nm (MGF's
  `rd` is the luminous reflectance under equal energy, which the appc spectra already have);
  the green plastic sphere as a `blendbsdf` of 0.95 `diffuse` (green) and 0.05 of a perfect
  mirror (`conductor`, material `none`), which is MGF's `rd 0.95 Y(green)` + `rs 0.05 0`
  without Fresnel (Mitsuba's `plastic` would add a Fresnel-weighted coating); the gold sphere
  as a `conductor` with material `none` and `specular_reflectance` = the gold spectrum (MGF
  `rs Y(gold) 0` in the gold colour: a mirror with that reflectance at every angle);
* emitters: `area` with the lamp spectra scaled so that their luminance is MGF's ed / pi
  cd/m^2, i.e. Y = ed / (pi 179) in candela's W/sr/m^2 (Mitsuba's Y is the integral of
  L(lambda) ybar(lambda) over the integral of ybar, 360..830 nm, with L linear between the
  10 nm points);
* camera: `perspective`, `fov` 75 along x (Radiance's -vh is the full angle), 64 x 64
  pixels, box filter; `path` with max_depth 9 (candela's --bounces 8 = 8 scattering events
  after the camera ray; Mitsuba counts the emitter hit as depth 1);
* film: `hdrfilm` in XYZ (CIE 1931, Y in the same units as candela's).

candela renders the MGF file `--spectral` (the reference mode, 81 wavelengths) and in its
default RGB mode (`--space sharp`, prefiltered for the lamps' flux-weighted mix);
both are written as PFM (float, linear sRGB) and taken to XYZ here.

The same room filled with a participating medium (`candela render --medium`) is compared
with Mitsuba's `volpath` integrator and its `homogeneous` medium (`test_fog_matches_volpath`).

Compared: the MEAN colour of each picture, CIE 1994 Delta E* <= 1 against Mitsuba's, in
L*a*b* with the white = mean XYZ of Mitsuba's brightest 1 % of pixels (by Y), scaled to
Y_n = the 99th percentile of Mitsuba's Y (the white bench/appc.py uses for Table 1); the
same comparison must reject candela's naive mode (`--space xyz --illuminant E`) and
candela's spectral picture dimmed by 10 %. The luminance of one lamp seen directly must
agree within 0.5 % (units). Per-8x8-block mean luminance differences are printed in the
summary, not asserted (the blocks on the mirror spheres differ in sampling noise).

Mitsuba is in requirements.txt, so test.sh installs it and CI runs this test (about 2 min on
the 2 cores here: 55 s of candela's spectral render, 30 s of Mitsuba's 4096 samples); where `import mitsuba` fails the
test skips with the reason.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
import appc  # noqa: E402

SIZE = 64
_SCALE = float(os.environ.get("CANDELA_RENDER_SPP_SCALE", "1"))
SPP_CANDELA = int(256 * _SCALE)        # --spectral (27 times the work of an RGB render)
SPP_CANDELA_RGB = int(512 * _SCALE)    # --space sharp and the naive mode
SPP_MITSUBA = 4096    # its mean Y varies by 0.29 % between 1024-sample renders
PARTS = 8
BOUNCES = 8
VIEW = ["-vp", "2", "0.3", "1.5", "-vd", "0", "1", "-0.05", "-vh", "75", "-vv", "75"]
ED = 2000 / 0.16           # lm/m^2 of each lamp (bench/appc.py)
EFFICACY = 179.0
TOL_DE = 1.0
TOL_LAMP = 0.005
TOL_MEAN_Y = 0.003        # mean luminance of the room, or 3 sigma of the two renders' noise
TOL_MEAN_XY = 0.002
TOL_BLOCK_Y = 0.03        # each 8x8 block's mean luminance, or 4 sigma of its noise
MAX_BLOCKS_OUT = 2        # of the 64 blocks
RESULTS: list[str] = []


def _cmf_1nm() -> tuple[np.ndarray, np.ndarray]:
    path = ROOT / "crates/candela-color/data/cie1931_2deg.csv"
    rows = np.array([r.split(",") for r in path.read_text().splitlines()
                     if r and not r.startswith("#") and not r[0].isalpha()], float)
    return rows[:, 0], rows[:, 2]


def mitsuba_y(values: np.ndarray) -> float:
    """Y of a spectrum given at appc.WL, as Mitsuba integrates it (linear between points,
    zero outside, divided by the integral of ybar)."""
    wl, ybar = _cmf_1nm()
    s = np.interp(wl, appc.WL, values, left=0.0, right=0.0)
    return float(np.trapezoid(s * ybar, wl) / np.trapezoid(ybar, wl))


def spectra() -> dict[str, np.ndarray]:
    """The reflectance and emission spectra of bench/appc.py's room at appc.WL."""
    cc = appc.colorchecker()
    nk = np.array(appc.GOLD_NK)
    gwl = np.arange(380, 781, 20)
    n, k = np.interp(appc.WL, gwl, nk[:, 0]), np.interp(appc.WL, gwl, nk[:, 1])
    gold = ((n - 1) ** 2 + k ** 2) / ((n + 1) ** 2 + k ** 2)
    a_spec = 1 / (appc.WL * 1e-9) ** 5 / (np.exp(1.4388e-2 / (appc.WL * 1e-9 * 2856)) - 1)
    target = ED / (np.pi * EFFICACY)
    out = {"neutral": cc["neutral_8"], "red": cc["red"], "blue": cc["blue"],
           "flower": cc["blue_flower"], "green": cc["green"], "gold": gold}
    for name, s in (("tung", a_spec), ("fluor", appc.f2())):
        s = np.clip(s, 0, None)
        out["lamp_" + name] = s * (target / mitsuba_y(s))
    return out


def _spec(values: np.ndarray) -> dict:
    return {"type": "spectrum",
            "value": [(float(w), float(v)) for w, v in zip(appc.WL, values)]}


def _rect(mi, center, u, v, bsdf=None, emit=None) -> dict:
    """Rectangle center +- u/2 +- v/2 facing along u x v."""
    c, u, v = (np.asarray(x, float) for x in (center, u, v))
    n = np.cross(u, v)
    n /= np.linalg.norm(n)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = u / 2, v / 2, n, c
    d = {"type": "rectangle", "to_world": mi.ScalarTransform4f(m.tolist())}
    if bsdf is not None:
        d["bsdf"] = bsdf
    if emit is not None:
        d["emitter"] = {"type": "area", "radiance": _spec(emit)}
    return d


def mitsuba_scene(mi, spp: int, camera=None, size: int = SIZE) -> dict:
    sp = spectra()
    diffuse = {k: {"type": "diffuse", "reflectance": _spec(sp[k])}
               for k in ("neutral", "red", "blue", "flower")}
    mirror = {"type": "conductor", "material": "none"}
    origin, target = (2, 0.3, 1.5), (2, 1.3, 1.45)
    if camera is not None:
        origin, target = camera
    up = (0, 0, 1) if camera is None else (0, 1, 0)
    scene = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": BOUNCES + 1},
        "sensor": {
            "type": "perspective", "fov": 75.0, "fov_axis": "x",
            "to_world": mi.ScalarTransform4f().look_at(origin=origin, target=target, up=up),
            "sampler": {"type": "independent", "sample_count": spp, "seed": 3},
            "film": {"type": "hdrfilm", "width": size, "height": size,
                     "pixel_format": "xyz", "rfilter": {"type": "box"}},
        },
        # Room 4 x 4 x 3 m, normals into the room.
        "floor": _rect(mi, (2, 2, 0), (4, 0, 0), (0, 4, 0), diffuse["neutral"]),
        "ceiling": _rect(mi, (2, 2, 3), (0, 4, 0), (4, 0, 0), diffuse["neutral"]),
        "far": _rect(mi, (2, 4, 1.5), (4, 0, 0), (0, 0, 3), diffuse["neutral"]),
        "near": _rect(mi, (2, 0, 1.5), (0, 0, 3), (4, 0, 0), diffuse["flower"]),
        "left": _rect(mi, (0, 2, 1.5), (0, 4, 0), (0, 0, 3), diffuse["red"]),
        "right": _rect(mi, (4, 2, 1.5), (0, 0, 3), (0, 4, 0), diffuse["blue"]),
        "lamp_tung": _rect(mi, (1.0, 2.0, 2.99), (0, 0.4, 0), (0.4, 0, 0),
                           {"type": "diffuse", "reflectance": 0.0}, sp["lamp_tung"]),
        "lamp_fluor": _rect(mi, (3.0, 2.0, 2.99), (0, 0.4, 0), (0.4, 0, 0),
                            {"type": "diffuse", "reflectance": 0.0}, sp["lamp_fluor"]),
        "green_plastic": {
            "type": "sphere", "center": [1.4, 2.6, 0.6], "radius": 0.6,
            "bsdf": {"type": "blendbsdf", "weight": 0.05,
                     "bsdf_0": {"type": "diffuse", "reflectance": _spec(sp["green"])},
                     "bsdf_1": mirror}},
        "gold": {"type": "sphere", "center": [2.7, 2.4, 0.7], "radius": 0.7,
                 "bsdf": {"type": "conductor", "material": "none",
                          "specular_reflectance": _spec(sp["gold"])}},
    }
    return scene


def set_variant():
    mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 is optional: pip install mitsuba==3.6.4")
    for variant in ("llvm_ad_spectral", "scalar_spectral"):
        try:
            mi.set_variant(variant)
            if variant.startswith("llvm"):
                import drjit as dr
                dr.eval(dr.llvm.Float([1.0]) + 1)   # JIT really works
            return mi, variant
        except Exception:  # noqa: BLE001 - no LLVM: fall back
            continue
    pytest.skip("no spectral Mitsuba variant works here")


def render_mitsuba(mi, scene: dict, spp: int, seed: int = 0) -> np.ndarray:
    img = mi.render(mi.load_dict(scene), spp=spp, seed=seed)
    return np.array(img, dtype=np.float64)[..., :3]


def read_pfm(path: Path) -> np.ndarray:
    b = path.read_bytes()
    parts = b.split(b"\n", 3)
    w, h = map(int, parts[1].split())
    scale = float(parts[2])
    a = np.frombuffer(parts[3], "<f4" if scale < 0 else ">f4").reshape(h, w, 3)
    return a[::-1].astype(np.float64)


def render_candela(bin_path: Path, mgf: Path, out: Path, extra: list[str],
                   view=VIEW, size: int = SIZE, spp: int = SPP_CANDELA,
                   seed: int = 3) -> np.ndarray:
    # A float picture: RGBE would clip the negative sRGB components of saturated
    # colours (render warns about it), which shifts their chromaticity.
    out = out.with_suffix(".pfm")
    cmd = [str(bin_path), "render", str(mgf), "-o", str(out), "-x", str(size), "-y", str(size),
           "--spp", str(spp), "-q", *view, "--bounces", str(BOUNCES), "--seed", str(seed),
           *extra]
    subprocess.run(cmd, check=True)
    # The picture is linear sRGB/D65 (render's output primaries; PFM records none).
    return read_pfm(out) @ rgb_to_xyz(SRGB_CHROMATICITIES).T


# sRGB primaries and D65 white: rx ry gx gy bx by wx wy.
SRGB_CHROMATICITIES = [0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290]


def rgb_to_xyz(primaries) -> np.ndarray:
    """RGB -> XYZ matrix of chromaticities rx ry gx gy bx by wx wy (white at Y = 1)."""
    rx, ry, gx, gy, bx, by, wx, wy = primaries
    m = np.array([[rx / ry, gx / gy, bx / by], [1.0, 1.0, 1.0],
                  [(1 - rx - ry) / ry, (1 - gx - gy) / gy, (1 - bx - by) / by]])
    return m * np.linalg.solve(m, np.array([wx / wy, 1.0, (1 - wx - wy) / wy]))


def white_of(ref: np.ndarray) -> np.ndarray:
    y = ref[..., 1]
    p99 = np.percentile(y, 99)
    w = ref[y >= p99].mean(0)
    return w / w[1] * p99


def mean_de(img: np.ndarray, ref: np.ndarray, white: np.ndarray) -> float:
    a = appc.lab(ref.reshape(-1, 3).mean(0), white)
    b = appc.lab(img.reshape(-1, 3).mean(0), white)
    return float(appc.de94(b, a))


def block_lum(img: np.ndarray, n: int = 8) -> np.ndarray:
    h, w = img.shape[:2]
    return img[..., 1].reshape(h // n, n, w // n, n).mean((1, 3))


@pytest.fixture(scope="module")
def renders(candela_bin):
    mi, variant = set_variant()
    times = {}
    out = {"variant": variant, "times": times}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        mgf = tmp / "room_both.mgf"
        mgf.write_text(appc.scene("both"))
        # Mitsuba: PARTS renders with different seeds; their spread is the noise of the mean.
        t = time.time()
        scene = mitsuba_scene(mi, SPP_MITSUBA // PARTS)
        parts = [render_mitsuba(mi, scene, SPP_MITSUBA // PARTS, seed) for seed in range(PARTS)]
        times["mitsuba"] = time.time() - t
        out["mitsuba"] = np.mean(parts, 0)
        out["mitsuba_parts"] = parts
        # One lamp seen straight up from 1 m below its centre (16 x 16 pixels, 10 degrees).
        cam = ((1.0, 2.0, 1.99), (1.0, 2.0, 3.0))
        lamp = mitsuba_scene(mi, 64, cam, 16)
        lamp["sensor"]["fov"] = 10.0
        out["lamp_mitsuba"] = render_mitsuba(mi, lamp, 64)
        out["lamp_candela"] = render_candela(
            candela_bin, mgf, tmp / "lamp.hdr", ["--spectral"],
            ["-vp", "1", "2", "1.99", "-vd", "0", "0", "1", "-vu", "0", "1", "0",
             "-vh", "10", "-vv", "10"], 16, 4)
        # candela: the spectral reference as PARTS renders of SPP/PARTS (seeds 1.., noise),
        # the default Sharp RGB mode and the naive mode (must fail).
        t = time.time()
        half = [render_candela(candela_bin, mgf, tmp / f"spectral{k}.hdr", ["--spectral"],
                               spp=SPP_CANDELA // PARTS, seed=k) for k in range(1, PARTS + 1)]
        times["spectral"] = time.time() - t
        out["spectral"] = np.mean(half, 0)
        out["spectral_parts"] = half
        for name, extra in (("sharp", ["--space", "sharp"]),
                            ("naive", ["--space", "xyz", "--illuminant", "E"])):
            t = time.time()
            out[name] = render_candela(candela_bin, mgf, tmp / f"{name}.hdr", extra,
                                       spp=SPP_CANDELA_RGB)
            times[name] = time.time() - t
    # Wall times for the summary only (no test on timings; bench/render.sh compares speed).
    RESULTS.append(f"{variant}: " + ", ".join(f"{k} {v:.1f} s" for k, v in times.items()))
    return out


def test_lamp_luminance(renders):
    ym = renders["lamp_mitsuba"][..., 1].mean()
    yc = renders["lamp_candela"][..., 1].mean()
    target = ED / (np.pi * EFFICACY)
    RESULTS.append(f"lamp seen directly: Y candela {yc:.4f}, Mitsuba {ym:.4f}, "
                   f"ed/(pi 179) {target:.4f} W/sr/m^2")
    assert abs(yc / target - 1) < TOL_LAMP
    assert abs(ym / target - 1) < TOL_LAMP


@pytest.mark.parametrize("mode", ["spectral", "sharp"])
def test_mean_colour(renders, mode):
    ref = renders["mitsuba"]
    white = white_of(ref)
    img = renders[mode]
    de = mean_de(img, ref, white)
    mc, mm = img.reshape(-1, 3).mean(0), ref.reshape(-1, 3).mean(0)
    bc, bm = block_lum(img), block_lum(ref)
    rel = (bc - bm) / np.maximum(bm, 1e-3 * bm.mean())
    RESULTS.append(
        f"{mode}: mean XYZ candela {np.round(mc, 4).tolist()} Mitsuba {np.round(mm, 4).tolist()} "
        f"(Y {mc[1] / mm[1] - 1:+.2%}); Delta E94 {de:.2f}; 8x8 blocks: |dY| median "
        f"{np.median(np.abs(rel)):.1%}, max {np.abs(rel).max():.1%}, "
        f"{int((np.abs(rel) > 0.05).sum())}/{rel.size} over 5 %")
    if mode != "spectral":
        RESULTS.append(f"  {mode} against candela --spectral: Delta E94 "
                       f"{mean_de(img, renders['spectral'], white):.2f}")
    noise = max(mean_de(p, ref, white) for p in renders["mitsuba_parts"])
    RESULTS.append(f"  noise: Delta E94 of one Mitsuba quarter-render against the mean "
                   f"(worst of {PARTS}) {noise:.2f}")
    assert de <= TOL_DE, f"{mode}: mean-colour Delta E94 {de:.2f} > {TOL_DE}"


def noise_of_mean(parts: list[np.ndarray]) -> np.ndarray:
    """Standard error of the mean of independent renders (elementwise)."""
    a = np.asarray(parts)
    return a.std(0, ddof=1) / np.sqrt(len(a))


def test_spectral_level_colour_and_blocks(renders):
    """The spectral reference against Mitsuba's: mean Y within 0.3 %, mean xy within
    0.002, the 8x8 blocks' mean Y within 3 % -- or within four standard errors of the
    two renders' noise where that is larger (blocks on the mirror spheres), the noise
    taken from the spread of Mitsuba's seeded parts and of candela's two halves."""
    ref, img = renders["mitsuba"], renders["spectral"]
    ym, yc = ref[..., 1].mean(), img[..., 1].mean()
    sig_m = noise_of_mean([p[..., 1].mean() for p in renders["mitsuba_parts"]]) / ym
    sig_c = noise_of_mean([p[..., 1].mean() for p in renders["spectral_parts"]]) / ym
    sig = np.hypot(sig_m, sig_c)
    tol_y = max(TOL_MEAN_Y, 3 * float(sig))
    mc, mm = img.reshape(-1, 3).mean(0), ref.reshape(-1, 3).mean(0)
    dxy = np.abs(mc[:2] / mc.sum() - mm[:2] / mm.sum()).max()
    bm, bc = block_lum(ref), block_lum(img)
    bsig = np.hypot(noise_of_mean([block_lum(p) for p in renders["mitsuba_parts"]]),
                    noise_of_mean([block_lum(p) for p in renders["spectral_parts"]]))
    btol = np.maximum(TOL_BLOCK_Y * bm, 4 * bsig)
    bad = np.abs(bc - bm) > btol
    RESULTS.append(f"spectral vs Mitsuba: mean Y {yc / ym - 1:+.2%} (allowed {tol_y:.2%}, noise "
                   f"sigma Mitsuba {float(sig_m):.2%}, candela {float(sig_c):.2%}), mean xy {dxy:.4f}, 8x8 blocks outside their bound "
                   f"{int(bad.sum())}/{bad.size} ({int((btol > TOL_BLOCK_Y * bm).sum())} "
                   "bounds widened by noise)")
    assert abs(yc / ym - 1) <= tol_y
    assert dxy <= TOL_MEAN_XY
    detail = [(tuple(ij), round(float(bc[tuple(ij)] / bm[tuple(ij)] - 1), 4),
               round(float(btol[tuple(ij)] / bm[tuple(ij)]), 4)) for ij in np.argwhere(bad)]
    # Caustics off the mirror spheres make the noise heavy-tailed (sparkles on the
    # ceiling even at 2048 samples), which the spread of eight parts underestimates:
    # at most two blocks may lie outside their bound.
    assert bad.sum() <= MAX_BLOCKS_OUT, f"blocks (index, dY, allowed): {detail}"


@pytest.mark.parametrize("wrong", ["naive", "dimmed"])
def test_comparison_has_teeth(renders, wrong):
    ref = renders["mitsuba"]
    white = white_of(ref)
    img = renders["naive"] if wrong == "naive" else renders["spectral"] * 0.9
    de = mean_de(img, ref, white)
    RESULTS.append(f"must fail: {wrong}: Delta E94 {de:.2f}")
    assert de > TOL_DE


def fog_scene(mi, spp: int, medium: tuple[float, float, float]) -> dict:
    """The room filled with Mitsuba's `homogeneous` medium (sigma_t 1/m, albedo, `hg`
    phase with g), seen by `volpath`: the sensor sits in it, every shape has it outside
    (the walls, lamps and spheres all face into the room)."""
    sigma_t, albedo, g = medium
    room = mitsuba_scene(mi, spp)
    room["integrator"] = {"type": "volpath", "max_depth": BOUNCES + 1}
    room["sensor"]["medium"] = {"type": "ref", "id": "fog"}
    for v in room.values():
        if isinstance(v, dict) and v.get("type") in ("rectangle", "sphere"):
            v["exterior"] = {"type": "ref", "id": "fog"}
    # A referenced object must come before its users.
    fog = {"type": "homogeneous", "sigma_t": sigma_t, "albedo": albedo,
           "phase": {"type": "hg", "g": g}}
    return {"type": "scene", "fog": fog, **{k: v for k, v in room.items() if k != "type"}}


FOGS = [(0.3, 0.8, 0.3), (1.0, 0.5, 0.7)]
SPP_FOG_MITSUBA = 512
SPP_FOG_CANDELA = int(512 * _SCALE)


@pytest.mark.parametrize("medium", FOGS, ids=lambda m: "sigma%g-albedo%g-g%g" % m)
def test_fog_matches_volpath(candela_bin, medium, tmp_path):
    """`candela render --medium` against Mitsuba's volumetric path tracer in the same
    room: mean luminance within 2 % and mean colour within Delta E94 1; a wrong albedo
    must fail the same test."""
    mi, _ = set_variant()
    parts = [render_mitsuba(mi, fog_scene(mi, SPP_FOG_MITSUBA // 2, medium),
                            SPP_FOG_MITSUBA // 2, seed) for seed in range(2)]
    ref = np.mean(parts, 0)
    white = white_of(ref)
    mgf = tmp_path / "room_both.mgf"
    mgf.write_text(appc.scene("both"))
    sigma_t, albedo, g = medium

    def ours(a: float) -> np.ndarray:
        flags = ["--space", "sharp", "--medium", str(sigma_t), "--medium-albedo", str(a),
                 "--medium-g", str(g)]
        return render_candela(candela_bin, mgf, tmp_path / "fog.hdr", flags,
                              spp=SPP_FOG_CANDELA)

    img = ours(albedo)
    de = mean_de(img, ref, white)
    dy = img[..., 1].mean() / ref[..., 1].mean() - 1
    wrong = mean_de(ours(albedo * 0.75), ref, white)
    RESULTS.append(f"fog sigma_t {sigma_t}/m albedo {albedo} g {g}: Y {dy:+.2%}, Delta E94 "
                   f"{de:.2f} (albedo x 0.75 must fail: {wrong:.2f}); Mitsuba halves "
                   f"against each other {mean_de(parts[0], parts[1], white):.2f}")
    assert abs(dy) < 0.02 and de <= TOL_DE, f"Y {dy:+.2%}, Delta E94 {de:.2f}"
    assert wrong > TOL_DE


def pytest_terminal_summary_lines() -> list[str]:
    return RESULTS
