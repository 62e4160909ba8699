"""Light probes (``candela probe``) against Radiance 6 (rpict, rtrace; the pyradiance wheel) and numpy.

Two real CC0 Poly Haven maps (``conformance/probe_maps/``, see SOURCES.md) are lights in a Radiance
scene: a ``colorpict`` glow environment through ``probe_env.cal`` below, which maps a ray's direction
to the map in Candela's convention (azimuth from north towards east, the left edge north, the top
row the zenith). Then:

(a) a ``mirror`` sphere (reflectance 0.8) in that environment is rendered by ``rpict -vtl``
    (orthographic) and by ``rpict -vtv`` (a pinhole 4 ball radii away); ``candela probe unwrap``
    turns each picture back into a latlong map, which must match the map (reduced 2 x 2 to the
    unwrap's 512 x 256) with a median relative luminance error of at most 2 % over the directions
    within 135 degrees of the camera (the excluded cone of 45 degrees round the direction straight
    behind the ball is the rim region, where the ball squeezes directions into a few pixels). The
    ball is given, and found automatically (within 1.5 px);
(b) two orthographic views 90 degrees apart, the first with a black "photographer" standing
    between camera and ball (hidden from the camera by rpict's fore clipping plane ``-vo``, seen
    in the reflection): the merged unwrap shows the environment where the single view shows the
    photographer;
(c) latlong -> angular / cube / octahedral -> latlong round trips of a smooth real map (the map
    reduced 4 x 4 and brought back with cubic splines) keep PSNR >= 40 dB with the peak taken as
    the 99th percentile (stricter than the maximum, which a sun would inflate); ``--rotate`` turns
    the map counter-clockwise seen from above (a quarter of the width to the left for 90 degrees);
    and each cube face and the angular map match rpict's -vtv -vh 90 and -vta -vh 360 views of the
    same environment (the layout conventions, 2 % median);
(d) ``candela probe info``'s horizontal illuminance agrees with ``rtrace -I -ab 1 -aa 0 -ad 65536``
    at an upward normal in a scene holding only the map as glow (1 %), and with a numpy quadrature of
    the map (0.5 %, all five planes), also read from the other layouts (1 %);
(e) bad inputs (NaN pixels, a 1 x 1 map, a 3:2 "latlong" map, a ball reaching outside the picture,
    a picture without a ball) give one-line errors naming the file.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RADIANCE_BIN = ROOT / ".venv/lib/python3.11/site-packages/pyradiance/bin"
RADIANCE_LIB = ROOT / ".venv/lib/python3.11/site-packages/pyradiance/lib"
MAPS = HERE / "probe_maps"
SUNSET = MAPS / "venice_sunset_1k.hdr"
OVERPASS = MAPS / "pedestrian_overpass_1k.hdr"
# Radiance's luminance weights for its standard primaries (neither map has a PRIMARIES line).
Y_RGB = np.array([0.265, 0.670, 0.065])

ENV_CAL = """{ Latitude-longitude map in Candela's convention: azimuth from north (+y) towards
  east (+x) across from the left edge, polar angle from the zenith down from the top row.
  colorpict's picture coordinates run 0..2 across and 0..1 up for a 2:1 picture. }
map_phi = atan2(Dx, Dy);
map_u = if(map_phi, map_phi, map_phi + 2*PI) / PI;
map_v = 1 - acos(bound(-1, Dz, 1)) / PI;
"""

ENV_RAD = """void colorpict envpat
7 red green blue map.hdr probe_env.cal map_u map_v
0
0

envpat glow envglow
0
0
4 1 1 1 0

envglow source sky
0
0
4 0 0 1 360
"""

BALL_RAD = """void mirror chrome
0
0
3 0.8 0.8 0.8

chrome sphere ball
0
0
4 0 0 0 1
"""

PHOTOGRAPHER_RAD = """void plastic black
0
0
5 0 0 0 0 0

black sphere photographer
0
0
4 0 -10 0 1.5
"""

SIZE = 1024
ORTHO_VH = 2.2
PERSP_D = 4.0
PERSP_VH = 32.0


def radiance_env():
    env = dict(os.environ)
    env["PATH"] = f"{RADIANCE_BIN}:{env.get('PATH', '')}"
    env["RAYPATH"] = f".:{RADIANCE_LIB}"
    return env


def tool(name):
    path = RADIANCE_BIN / name
    if not path.exists():
        pytest.skip(f"Radiance {name} not installed in .venv (pyradiance)")
    return str(path)


def sh(args, cwd, stdin=None, timeout=120):
    p = subprocess.run([str(a) for a in args], cwd=cwd, env=radiance_env(), input=stdin,
                       capture_output=True, timeout=timeout)
    assert p.returncode == 0, f"{args[0]}: {p.stderr.decode(errors='replace')}"
    return p.stdout


def to_file(args, path: Path, cwd):
    path.write_bytes(sh(args, cwd))


def candela(bin_path, *args, ok=True, cwd=None):
    p = subprocess.run([str(bin_path), *map(str, args)], capture_output=True, text=True, cwd=cwd,
                       timeout=120)
    assert "panicked" not in p.stderr, p.stderr
    if ok:
        assert p.returncode == 0, f"candela {' '.join(map(str, args))}:\n{p.stderr}"
    return p


def read_hdr(path: Path) -> np.ndarray:
    """Radiance picture -> float RGB (H, W, 3) through pvalue, the referee's own reader."""
    raw = sh([tool("pvalue"), "-h", "-H", "-df", "-o", path], path.parent)
    words = sh([tool("getinfo"), "-d", path], path.parent).decode().split()
    h, w = int(words[-3]), int(words[-1])
    return np.frombuffer(raw, dtype=np.float32).reshape(h, w, 3).astype(np.float64)


def write_hdr(path: Path, a: np.ndarray):
    h, w, _ = a.shape
    raw = np.ascontiguousarray(a, dtype=np.float32).tobytes()
    path.write_bytes(sh([tool("pvalue"), "-r", "-h", "-df", "-y", h, "+x", w], path.parent, stdin=raw))


def write_pfm(path: Path, a: np.ndarray):
    h, w = a.shape[:2]
    with open(path, "wb") as f:
        f.write(f"PF\n{w} {h}\n-1.0\n".encode())
        f.write(np.ascontiguousarray(a[::-1], dtype="<f4").tobytes())


def latlong_directions(w: int, h: int) -> np.ndarray:
    phi = 2 * np.pi * (np.arange(w) + 0.5) / w
    th = np.pi * (np.arange(h) + 0.5) / h
    st, ct = np.sin(th)[:, None], np.cos(th)[:, None]
    return np.stack([st * np.sin(phi), st * np.cos(phi), ct * np.ones(w)], -1)


def latlong_solid_angles(w: int, h: int) -> np.ndarray:
    edges = np.pi * np.arange(h + 1) / h
    return (2 * np.pi / w * (np.cos(edges[:-1]) - np.cos(edges[1:])))[:, None] * np.ones(w)


def reduce(a: np.ndarray, f: int) -> np.ndarray:
    h, w = a.shape[0] // f, a.shape[1] // f
    return a.reshape(h, f, w, f, -1).mean(axis=(1, 3))


def luminance(a):
    return a @ Y_RGB


def median_error_near(got: np.ndarray, ref: np.ndarray, camera, max_angle=135.0):
    """Median relative luminance error over latlong directions within max_angle of camera."""
    h, w, _ = got.shape
    d = latlong_directions(w, h)
    gamma = np.degrees(np.arccos(np.clip(d @ np.asarray(camera, float), -1, 1)))
    m = gamma <= max_angle
    rel = np.abs(luminance(got) / luminance(ref) - 1)
    return float(np.median(rel[m])), rel, gamma


def psnr(ref: np.ndarray, got: np.ndarray, peak: float) -> float:
    return float(10 * np.log10(peak ** 2 / np.mean((ref - got) ** 2)))


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """Renders of the mirror ball in the sunset map (a folder with the pictures)."""
    tool("rpict")
    d = tmp_path_factory.mktemp("probe")
    shutil.copy(SUNSET, d / "map.hdr")
    (d / "probe_env.cal").write_text(ENV_CAL)
    (d / "env.rad").write_text(ENV_RAD)
    (d / "ball.rad").write_text(BALL_RAD)
    (d / "photographer.rad").write_text(PHOTOGRAPHER_RAD)
    to_file([tool("oconv"), "env.rad"], d / "env.oct", d)
    to_file([tool("oconv"), "env.rad", "ball.rad"], d / "ball.oct", d)
    to_file([tool("oconv"), "env.rad", "ball.rad", "photographer.rad"], d / "occluded.oct", d)
    common = ["-x", SIZE, "-y", SIZE, "-ps", 1, "-pj", 0, "-av", 0, 0, 0, "-ab", 0]
    to_file([tool("rpict"), "-vtl", "-vp", 0, -5, 0, "-vd", 0, 1, 0, "-vu", 0, 0, 1,
             "-vh", ORTHO_VH, "-vv", ORTHO_VH, *common, "ball.oct"], d / "ortho.hdr", d)
    to_file([tool("rpict"), "-vtv", "-vp", 0, -PERSP_D, 0, "-vd", 0, 1, 0, "-vu", 0, 0, 1,
             "-vh", PERSP_VH, "-vv", PERSP_VH, *common, "ball.oct"], d / "persp.hdr", d)
    # Two views 90 degrees apart: the first from the south (looking north) with the
    # photographer 10 radii south of the ball, clipped out of the camera's own view by -vo;
    # the second from the east, looking west.
    to_file([tool("rpict"), "-vtl", "-vp", 0, -20, 0, "-vo", 15, "-vd", 0, 1, 0, "-vu", 0, 0, 1,
             "-vh", ORTHO_VH, "-vv", ORTHO_VH, *common, "occluded.oct"], d / "view1.hdr", d)
    to_file([tool("rpict"), "-vtl", "-vp", 20, 0, 0, "-vo", 15, "-vd", -1, 0, 0, "-vu", 0, 0, 1,
             "-vh", ORTHO_VH, "-vv", ORTHO_VH, *common, "ball.oct"], d / "view2.hdr", d)
    return d


def ortho_ball():
    r = SIZE / ORTHO_VH
    return SIZE / 2, SIZE / 2, r


def persp_ball():
    f = SIZE / 2 / np.tan(np.radians(PERSP_VH / 2))
    return SIZE / 2, SIZE / 2, f * np.tan(np.arcsin(1 / PERSP_D))


def test_orthographic_ball_unwraps_to_the_map(candela_bin, scene):
    ref = reduce(read_hdr(scene / "map.hdr"), 2)
    x, y, r = ortho_ball()
    out = scene / "ortho_env.hdr"
    candela(candela_bin, "probe", "unwrap", scene / "ortho.hdr", "-o", out, "--to", "latlong",
            "--ball", f"{x},{y},{r}", "--reflectance", 0.8, "--size", 512)
    med, rel, gamma = median_error_near(read_hdr(out), ref, [0, -1, 0])
    print(f"orthographic, ball given: median relative error {100 * med:.2f} % within 135 deg")
    assert med <= 0.02
    # The rim region is worse, as expected: that is why it is excluded.
    assert np.median(rel[gamma > 165]) > med
    # Found automatically: the same circle within 1.5 px, and the same agreement.
    p = candela(candela_bin, "probe", "unwrap", scene / "ortho.hdr", "-o", scene / "ortho_auto.hdr",
                "--reflectance", 0.8, "--size", 512)
    found = [float(v) for v in p.stderr.split("found the ball at ")[1].split(" (")[0]
             .replace(" radius ", ",").split(",")]
    assert np.allclose(found, [x, y, r], atol=1.5), found
    med_auto, _, _ = median_error_near(read_hdr(scene / "ortho_auto.hdr"), ref, [0, -1, 0])
    print(f"orthographic, ball found at {found}: median relative error {100 * med_auto:.2f} %")
    assert med_auto <= 0.02


def test_perspective_ball_unwraps_to_the_map(candela_bin, scene):
    ref = reduce(read_hdr(scene / "map.hdr"), 2)
    x, y, r = persp_ball()
    results = {}
    for name, extra in [("distance", ["--perspective", PERSP_D]),
                        ("view line", []),
                        ("orthographic model", ["--view", "-vtl"])]:
        out = scene / f"persp_{name.replace(' ', '_')}.hdr"
        candela(candela_bin, "probe", "unwrap", scene / "persp.hdr", "-o", out, "--ball", f"{x},{y},{r}",
                "--reflectance", 0.8, "--size", 512, *extra)
        results[name], _, _ = median_error_near(read_hdr(out), ref, [0, -1, 0])
        print(f"perspective ball, {name}: median relative error {100 * results[name]:.2f} %")
    assert results["distance"] <= 0.02
    assert results["view line"] <= 0.02
    # The camera model matters: the orthographic mapping of this picture is clearly off.
    assert results["orthographic model"] > 3 * results["distance"]


def test_two_views_remove_the_photographer(candela_bin, scene):
    ref = reduce(read_hdr(scene / "map.hdr"), 2)
    ball = ",".join(str(v) for v in ortho_ball())
    single = scene / "single.hdr"
    merged = scene / "merged.hdr"
    candela(candela_bin, "probe", "unwrap", scene / "view1.hdr", "-o", single, "--ball", ball,
            "--reflectance", 0.8, "--size", 512)
    candela(candela_bin, "probe", "unwrap", scene / "view1.hdr", "-o", merged, "--ball", ball,
            "--reflectance", 0.8, "--size", 512, "--second", scene / "view2.hdr", "--angle", 90,
            "--second-ball", ball)
    s = read_hdr(single)
    m = read_hdr(merged)
    _, rel_s, gamma = median_error_near(s, ref, [0, -1, 0])
    _, rel_m, _ = median_error_near(m, ref, [0, -1, 0])
    near_photographer = gamma < 6
    print(f"within 6 deg of the first camera: single view median error "
          f"{100 * np.median(rel_s[near_photographer]):.1f} %, merged "
          f"{100 * np.median(rel_m[near_photographer]):.2f} %")
    assert np.median(rel_s[near_photographer]) > 0.5, "the photographer shows in the single view"
    assert np.median(rel_m[near_photographer]) <= 0.03
    # The merge also fills the first view's rim (straight north, behind the ball) from the
    # second view (that region of the map is busy with buildings: 3.1 % is what the second
    # view alone gives there), and everywhere stays within 2 % median.
    behind = gamma > 165
    print(f"behind the first ball: single {100 * np.median(rel_s[behind]):.1f} %, merged "
          f"{100 * np.median(rel_m[behind]):.2f} %; all directions merged {100 * np.median(rel_m):.2f} %")
    assert np.median(rel_m[behind]) < 0.5 * np.median(rel_s[behind])
    assert np.median(rel_m[behind]) <= 0.05
    assert np.median(rel_m) <= 0.02


@pytest.fixture(scope="module")
def smooth_map(tmp_path_factory):
    from scipy import ndimage

    d = tmp_path_factory.mktemp("probe_smooth")
    small = reduce(read_hdr(OVERPASS), 4)
    up = np.stack([ndimage.zoom(small[..., c], 4, order=3, mode="grid-wrap") for c in range(3)], -1)
    path = d / "smooth.hdr"
    write_hdr(path, np.maximum(up, 0))
    return path


@pytest.mark.parametrize("layout", ["angular", "cube", "octahedral"])
def test_round_trips_keep_the_map(candela_bin, smooth_map, layout, tmp_path):
    mid = tmp_path / f"mid_{layout}.hdr"
    back = tmp_path / "back.hdr"
    candela(candela_bin, "probe", "convert", smooth_map, "-o", mid, "--to", layout)
    p = candela(candela_bin, "probe", "convert", mid, "-o", back, "--to", "latlong", "--size", 1024)
    assert f"{layout} " in p.stderr and "inferred" in p.stderr, p.stderr
    ref = read_hdr(smooth_map)
    got = read_hdr(back)
    value = psnr(ref, got, np.percentile(ref, 99))
    print(f"latlong -> {layout} -> latlong: PSNR {value:.1f} dB (peak = 99th percentile)")
    assert value >= 40.0
    # The raw 1k photograph, with the usual peak (its maximum).
    candela(candela_bin, "probe", "convert", OVERPASS, "-o", mid, "--to", layout)
    candela(candela_bin, "probe", "convert", mid, "-o", back, "--to", "latlong", "--size", 1024)
    raw = read_hdr(OVERPASS)
    value = psnr(raw, read_hdr(back), raw.max())
    print(f"raw map latlong -> {layout} -> latlong: PSNR {value:.1f} dB (peak = maximum)")
    assert value >= 40.0


CUBE_VIEWS = [("+x", (1, 0, 0), (0, 0, 1)), ("-x", (-1, 0, 0), (0, 0, 1)), ("+y", (0, 1, 0), (0, 0, 1)),
              ("-y", (0, -1, 0), (0, 0, 1)), ("+z", (0, 0, 1), (0, -1, 0)), ("-z", (0, 0, -1), (0, 1, 0))]


def test_layouts_are_the_radiance_views(candela_bin, smooth_map, tmp_path):
    """Each cube face is rpict's -vtv -vh 90 -vv 90 view and the angular map rpict's -vta -vh 360
    -vv 360 -vd 0 1 0 -vu 0 0 1 picture of the same environment."""
    tool("rpict")
    shutil.copy(smooth_map, tmp_path / "map.hdr")
    (tmp_path / "probe_env.cal").write_text(ENV_CAL)
    (tmp_path / "env.rad").write_text(ENV_RAD)
    to_file([tool("oconv"), "env.rad"], tmp_path / "env.oct", tmp_path)
    n = 96

    def pixels(size):
        return ["-x", size, "-y", size, "-ps", 1, "-pj", 0, "-av", 0, 0, 0, "-ab", 0, "env.oct"]

    candela(candela_bin, "probe", "convert", smooth_map, "-o", tmp_path / "cube.hdr", "--to", "cube",
            "--size", n)
    cube = read_hdr(tmp_path / "cube.hdr")
    for f, (name, vd, vu) in enumerate(CUBE_VIEWS):
        to_file([tool("rpict"), "-vtv", "-vd", *vd, "-vu", *vu, "-vh", 90, "-vv", 90, *pixels(n)],
                tmp_path / "face.hdr", tmp_path)
        ref = read_hdr(tmp_path / "face.hdr")
        rel = np.abs(luminance(cube[f * n:(f + 1) * n]) / luminance(ref) - 1)
        print(f"cube face {name} against rpict: median relative error {100 * np.median(rel):.2f} %")
        assert np.median(rel) <= 0.02, name
    m = 2 * n
    candela(candela_bin, "probe", "convert", smooth_map, "-o", tmp_path / "ang.hdr", "--to", "angular",
            "--size", m)
    to_file([tool("rpict"), "-vta", "-vd", 0, 1, 0, "-vu", 0, 0, 1, "-vh", 360, "-vv", 360,
             *pixels(m)], tmp_path / "ang_ref.hdr", tmp_path)
    ang, ref = read_hdr(tmp_path / "ang.hdr"), read_hdr(tmp_path / "ang_ref.hdr")
    x = (np.arange(m) + 0.5) / m * 2 - 1
    r = np.hypot(x[None, :], x[:, None])
    inside = r < 0.9  # the last tenth of the radius squeezes the directions behind into a ring
    rel = np.abs(luminance(ang) / np.maximum(luminance(ref), 1e-9) - 1)
    print(f"angular map against rpict -vta: median relative error {100 * np.median(rel[inside]):.2f} %")
    assert np.median(rel[inside]) <= 0.02
    assert np.all(luminance(ang)[r > 1.0 + 1.0 / m] == 0), "black outside the circle, as rpict"


def test_rotation_turns_counter_clockwise_seen_from_above(candela_bin, smooth_map, tmp_path):
    ref = read_hdr(smooth_map)
    turned = tmp_path / "turned.hdr"
    candela(candela_bin, "probe", "convert", smooth_map, "-o", turned, "--to", "latlong", "--rotate", 90)
    # +90 degrees: what was north is now west, so the map moves a quarter width left.
    want = np.roll(ref, -ref.shape[1] // 4, axis=1)
    value = psnr(want, read_hdr(turned), np.percentile(ref, 99))
    print(f"--rotate 90 against a quarter-width shift: PSNR {value:.1f} dB")
    assert value >= 40.0
    back = tmp_path / "back.hdr"
    candela(candela_bin, "probe", "convert", turned, "-o", back, "--to", "latlong", "--rotate", -90)
    assert psnr(ref, read_hdr(back), np.percentile(ref, 99)) >= 40.0


def numpy_illuminance(a: np.ndarray) -> dict:
    h, w, _ = a.shape
    d = latlong_directions(w, h)
    lw = 179.0 * luminance(a) * latlong_solid_angles(w, h)
    return {
        "up": float(np.sum(lw * np.maximum(d[..., 2], 0))),
        "north": float(np.sum(lw * np.maximum(d[..., 1], 0))),
        "east": float(np.sum(lw * np.maximum(d[..., 0], 0))),
        "south": float(np.sum(lw * np.maximum(-d[..., 1], 0))),
        "west": float(np.sum(lw * np.maximum(-d[..., 0], 0))),
    }


@pytest.mark.parametrize("source", [SUNSET, OVERPASS], ids=["sunset", "overpass"])
def test_info_illuminance_matches_rtrace_and_quadrature(candela_bin, source, tmp_path):
    tool("rtrace")
    shutil.copy(source, tmp_path / "map.hdr")
    (tmp_path / "probe_env.cal").write_text(ENV_CAL)
    (tmp_path / "env.rad").write_text(ENV_RAD)
    to_file([tool("oconv"), "env.rad"], tmp_path / "env.oct", tmp_path)
    out = sh([tool("rtrace"), "-I", "-h", "-ab", 1, "-aa", 0, "-ad", 65536, "-as", 0, "-lw", 1e-6,
              "env.oct"], tmp_path, stdin=b"0 0 0 0 0 1\n").decode().split()
    e_rtrace = 179.0 * float(np.dot([float(v) for v in out[:3]], Y_RGB))
    info = json.loads(candela(candela_bin, "probe", "info", source, "--json").stdout)
    e = info["illuminance"]
    # Both 1k copies have their low sun clipped (SOURCES.md): the warning must say so.
    assert any("clipped" in wline for wline in info["warnings"]), info["warnings"]
    assert 200 < info["brightest"]["azimuth_deg"] < 240 and info["brightest"]["elevation_deg"] < 6
    quad = numpy_illuminance(read_hdr(source))
    print(f"{source.name}: candela {e['up']:.2f} lx, rtrace {e_rtrace:.2f} lx, numpy {quad['up']:.2f} lx")
    assert abs(e["up"] / e_rtrace - 1) <= 0.01
    for plane in ("up", "north", "east", "south", "west"):
        assert abs(e[plane] / quad[plane] - 1) <= 0.005, (plane, e[plane], quad[plane])
    # The same map in the other layouts gives the same illuminance.
    for layout in ("angular", "cube", "octahedral"):
        conv = tmp_path / f"{layout}.hdr"
        candela(candela_bin, "probe", "convert", source, "-o", conv, "--to", layout)
        other = json.loads(candela(candela_bin, "probe", "info", conv, "--json").stdout)
        assert other["layout"] == layout
        for plane in ("up", "north", "east", "south", "west"):
            assert abs(other["illuminance"][plane] / quad[plane] - 1) <= 0.01, (layout, plane)


def test_info_flags_a_clipped_sun(candela_bin, tmp_path):
    a = read_hdr(OVERPASS)
    h, w, _ = a.shape
    d = latlong_directions(w, h)
    sun = np.array([0.5, -0.6, 0.62])
    sun /= np.linalg.norm(sun)
    disc = np.degrees(np.arccos(np.clip(d @ sun, -1, 1))) < 1.0
    clipped = a.copy()
    clipped[disc] = a.max() * 3  # a sun at a plateau, well under a real sun's luminance
    path = tmp_path / "clipped.hdr"
    write_hdr(path, clipped)
    info = json.loads(candela(candela_bin, "probe", "info", path, "--json").stdout)
    r = info["brightest"]
    assert abs(r["elevation_deg"] - np.degrees(np.arcsin(sun[2]))) < 1.0
    assert any("clipped" in wline for wline in info["warnings"]), info["warnings"]


def test_bad_inputs_name_the_file(candela_bin, scene, tmp_path):
    def fails(*args, words=()):
        p = candela(candela_bin, *args, ok=False)
        assert p.returncode == 2, p.stderr
        line = p.stderr.strip().splitlines()[0]
        for w in words:
            assert w in line, line
        return line

    nan = np.ones((8, 16, 3), np.float32)
    nan[3, 5, 1] = np.nan
    write_pfm(tmp_path / "nan.pfm", nan)
    fails("probe", "info", tmp_path / "nan.pfm", words=("nan.pfm", "NaN", "x = 5, y = 3"))
    inf = np.ones((8, 16, 3), np.float32)
    inf[0, 0, 0] = np.inf
    write_pfm(tmp_path / "inf.pfm", inf)
    fails("probe", "convert", tmp_path / "inf.pfm", "-o", tmp_path / "x.hdr", "--to", "angular",
          words=("inf.pfm", "infinite"))
    write_pfm(tmp_path / "dot.pfm", np.ones((1, 1, 3), np.float32))
    fails("probe", "info", tmp_path / "dot.pfm", words=("dot.pfm", "too small"))
    write_pfm(tmp_path / "wide.pfm", np.ones((200, 300, 3), np.float32))
    fails("probe", "info", tmp_path / "wide.pfm", "--from", "latlong", words=("wide.pfm", "1.500:1"))
    fails("probe", "info", tmp_path / "wide.pfm", words=("wide.pfm", "cannot tell the layout"))
    fails("probe", "unwrap", scene / "ortho.hdr", "-o", tmp_path / "x.hdr", "--ball", "900,512,300",
          words=("ortho.hdr", "right edge"))
    fails("probe", "unwrap", SUNSET, "-o", tmp_path / "x.hdr",
          words=(SUNSET.name, "cannot find the mirror ball"))
    assert not (tmp_path / "x.hdr").exists()
    # Negative values are clamped to zero with a warning, not refused.
    neg = np.ones((8, 16, 3), np.float32)
    neg[2, 2, 0] = -1.0
    write_pfm(tmp_path / "neg.pfm", neg)
    p = candela(candela_bin, "probe", "info", tmp_path / "neg.pfm")
    assert "negative" in p.stderr
