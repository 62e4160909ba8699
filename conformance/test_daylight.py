"""Annual daylight against Radiance's two-phase method (pyradiance wheel).

Scene: the conformance skylit room (``render_scenes/skylit_room.mgf``: 3 x 4 x 2.7 m, a glazed
window in the south wall), 50 sensors on a 5 x 10 grid at 0.75 m facing up. Weather: the real
EPW file in ``conformance/weather`` (see its SOURCES.md), a full year, through ``epw2wea`` for both
sides.

Radiance: ``mgf2rad``, ``rfluxmtx -I+ -ab 3 -ad 65536 -lw 1e-6`` with a Reinhart MF=1 sky
receiver (``h=r1``) and a ground hemisphere (``h=u``), ``epw2wea``, ``gendaymtx -m 1``,
``dctimestep`` and ``rmtxop -c 47.4 119.9 11.6`` to lux. Candela: ``candela daylight`` with
the same subdivision and bounces.

Noise: both sides are Monte Carlo, and the two-phase method's weak point is the coefficient of
the few patches that hold the sun: reached after a bounce by a small share of the paths, it is
noisy in both tools, and in sunny hours it carries much of the illuminance. The referee's noise
is measured from a second rfluxmtx run at half the rays (independent samples): the spread of the
difference is sqrt(3) times the full run's for noise falling as 1/sqrt(rays); candela's from two
runs with different seeds. Hourly agreement is then judged against 3 % plus three times the
combined noise per sensor (or 10 lx): at least 99 % of all daylit sensor-hours must be within it,
the median difference under 1 %, and each sensor's annual total within 3 %.

Also: the metrics candela reports equal the ones this test computes from candela's own hourly
values by LM-83's rules (numpy), and the daylight factor under gensky's CIE overcast sky is
within 2 % of rtrace's.
"""

from __future__ import annotations

import csv
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import render_reference as rr

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RADIANCE_BIN = ROOT / ".venv/lib/python3.11/site-packages/pyradiance/bin"
RADIANCE_LIB = ROOT / ".venv/lib/python3.11/site-packages/pyradiance/lib"
SCENE = HERE / "render_scenes" / "skylit_room.mgf"
EPW = next((HERE / "weather").glob("*.epw"), None)
BOUNCES = 3
RESULTS: list[str] = []

SKY_RECEIVER = """#@rfluxmtx h=u u=Y
void glow ground_glow 0 0 4 1 1 1 0
ground_glow source ground 0 0 4 0 0 -1 180
#@rfluxmtx h=r1 u=Y
void glow sky_glow 0 0 4 1 1 1 0
sky_glow source sky 0 0 4 0 0 1 180
"""


def tool(name):
    if not (RADIANCE_BIN / name).exists():
        pytest.skip(f"Radiance {name} not installed in .venv (pyradiance)")
    return str(RADIANCE_BIN / name)


def sh(args, cwd, stdin=None, timeout=600):
    p = subprocess.run([str(a) for a in args], cwd=cwd, env=rr.radiance_env(), input=stdin, capture_output=True,
                       timeout=timeout)
    assert p.returncode == 0, f"{args[0]}: {p.stderr.decode(errors='replace')}"
    return p.stdout


def points():
    return [(0.3 + 0.6 * i, 0.2 + 0.4 * j, 0.75) for i in range(5) for j in range(10)]


def read_matrix_rows(text: bytes) -> np.ndarray:
    """Numbers of an ASCII Radiance matrix (header skipped)."""
    body = text.split(b"\n\n", 1)[1] if text.startswith(b"#?RADIANCE") else text
    return np.array(body.split(), dtype=np.float64)


@pytest.fixture(scope="session")
def study(candela_bin, tmp_path_factory):
    if EPW is None:
        pytest.skip("no EPW file in conformance/weather")
    d = tmp_path_factory.mktemp("daylight")
    (d / "room.rad").write_bytes(sh([tool("mgf2rad"), SCENE], d))
    (d / "room.oct").write_bytes(sh([tool("oconv"), "room.rad"], d))
    (d / "sky.rad").write_text(SKY_RECEIVER)
    pts = "".join(f"{x} {y} {z} 0 0 1\n" for x, y, z in points())
    (d / "pts.txt").write_text(pts)
    runs = []
    for rays in (65536, 32768):
        dc = sh([tool("rfluxmtx"), "-ab", BOUNCES, "-ad", rays, "-lw", "1e-6", "-I+", "-y", "50",
                 "-", "sky.rad", "-i", "room.oct"], d, stdin=pts.encode())
        (d / f"dc{rays}.mtx").write_bytes(dc)
        runs.append(f"dc{rays}.mtx")
    sh([tool("epw2wea"), EPW, "site.wea"], d)
    (d / "sky.mtx").write_bytes(sh([tool("gendaymtx"), "-m", "1", "site.wea"], d))
    hourly = []
    for name in runs:
        ill = sh([tool("dctimestep"), name, "sky.mtx"], d)
        (d / "ill.mtx").write_bytes(ill)
        lux = sh([tool("rmtxop"), "-fa", "-c", "47.4", "119.9", "11.6", "ill.mtx"], d)
        hourly.append(read_matrix_rows(lux).reshape(50, -1))
    outs = []
    # The .wea that epw2wea wrote, so that both sides evaluate the same records (gendaymtx
    # reading a .wea takes an 11 C dew point; reading the EPW itself it takes the file's).
    for seed in (1, 2):
        out = d / f"candela{seed}"
        args = [candela_bin, "daylight", SCENE, "--weather", d / "site.wea", "--points", d / "pts.txt",
                "--mf", "1", "--bounces", BOUNCES, "--space", "radiance", "--paths", "65536",
                "--seed", seed, "-o", out]
        # Both seeds: the spread of the two daylight factors is our noise.
        args += ["--daylight-factor", "--df-spp", "65536"]
        p = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=900)
        assert p.returncode == 0, p.stderr
        outs.append(out)
    return d, hourly, outs


def candela_hourly(out: Path):
    with open(out / "hourly.csv") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], np.array(rows[1:], dtype=np.float64)
    assert head[:3] == ["month", "day", "hour"]
    return body[:, :3], body[:, 3:].T  # (steps, 3), (sensors, steps)


def test_hourly_illuminance_agrees_with_the_two_phase_method(study):
    d, (ref, half), outs = study
    _, ours = candela_hourly(outs[0])
    _, ours2 = candela_hourly(outs[1])
    assert ours.shape == ref.shape, (ours.shape, ref.shape)
    day = ref.max(axis=0) > 1.0

    def rel(a, b):
        return np.abs(a[:, day] - b[:, day]) / np.maximum(b[:, day], 10.0)

    noise_ref = np.sqrt(np.mean(rel(half, ref) ** 2, axis=1)) / np.sqrt(3)
    noise_ours = np.sqrt(np.mean(rel(ours2, ours) ** 2, axis=1)) / np.sqrt(2)
    noise = np.sqrt(noise_ref**2 + noise_ours**2)
    err = rel(ours, ref)
    tol = 0.03 + 3 * noise[:, None]
    inside = float(np.mean(err <= tol))
    RESULTS.append(
        f"hourly: {day.sum()} daylit steps x 50 sensors; noise (1 sigma, per sensor) rfluxmtx "
        f"{100 * noise_ref.min():.2f}-{100 * noise_ref.max():.2f} %, candela {100 * noise_ours.min():.2f}-"
        f"{100 * noise_ours.max():.2f} %; |difference| median {100 * np.median(err):.2f} %, "
        f"95th percentile {100 * np.percentile(err, 95):.2f} %, within 3 % {100 * np.mean(err <= 0.03):.1f} %, "
        f"within 3 % + 3 sigma {100 * inside:.2f} %"
    )
    assert np.median(err) < 0.01 and inside >= 0.99, RESULTS[-1]
    annual = np.abs(ours[:, day].sum(axis=1) / ref[:, day].sum(axis=1) - 1)
    RESULTS.append(f"annual totals per sensor: worst {100 * annual.max():.2f} %, mean {100 * annual.mean():.2f} %")
    assert annual.max() < 0.03, RESULTS[-1]


def test_metrics_follow_from_the_hourly_values(study):
    _, _, outs = study
    out = outs[0]
    stamps, ours = candela_hourly(out)
    occupied = (stamps[:, 2] >= 8) & (stamps[:, 2] < 18)
    n = occupied.sum()
    e = ours[:, occupied]
    with open(out / "sensors.csv") as f:
        table = list(csv.DictReader(f))
    summary = json.loads((out / "summary.json").read_text())
    da = (e >= 300).sum(axis=1) / n
    short, over = (e < 100).sum(axis=1) / n, (e > 2000).sum(axis=1) / n
    hours300 = (e >= 300).sum(axis=1)
    # The CSV rounds to 0.001 lx: an hour within that of a threshold may count either way.
    one = 1.0 / n + 1e-4
    for i, row in enumerate(table):
        assert abs(float(row["DA"]) - da[i]) <= one, (i, row["DA"], da[i])
        assert abs(float(row["UDI_short"]) - short[i]) <= one
        assert abs(float(row["UDI_exceeded"]) - over[i]) <= one
        assert abs(float(row["UDI_useful"]) - (1 - short[i] - over[i])) <= 2 * one
        assert abs(int(row["sDA_hours"]) - hours300[i]) <= 1
    sda = float(np.mean(hours300 >= 0.5 * n))
    assert abs(summary["sDA_300_50"] - sda) < 1e-12
    assert summary["occupied_hours"] == n
    RESULTS.append(f"metrics from the hourly values: sDA {100 * sda:.1f} %, mean DA {100 * da.mean():.1f} %, "
                   f"{n} occupied hours")


def test_daylight_factor_agrees_with_rtrace(study):
    d, _, outs = study
    out = outs[0]
    sky = sh([tool("gensky"), "3", "21", "12", "-c", "-a", "45", "-o", "0", "-m", "0", "-g", "0.2"], d).decode()
    sky += ("skyfunc glow sky_glow 0 0 4 1 1 1 0\nsky_glow source sky 0 0 4 0 0 1 180\n"
            "skyfunc glow ground_glow 0 0 4 1 1 1 0\nground_glow source ground 0 0 4 0 0 -1 180\n")
    (d / "overcast.rad").write_text(sky)
    (d / "df.oct").write_bytes(sh([tool("oconv"), "overcast.rad", "room.rad"], d))
    (d / "open.oct").write_bytes(sh([tool("oconv"), "overcast.rad"], d))
    # No ambient super-samples (-as): with them rtrace came out up to 12 % low at the back of
    # the room, where the sky is seen through the window at grazing angles. Two independent
    # runs (-u+, seeded from the clock's second) give the reference's own noise.
    rt = [tool("rtrace"), "-h", "-I", "-u+", "-ab", BOUNCES, "-ad", "65536", "-as", "0", "-aa", "0",
          "-lw", "1e-7"]
    w = np.array([47.4, 119.9, 11.6])
    refs = []
    for _ in range(2):
        rr.new_second()
        inside = read_matrix_rows(sh(rt + ["df.oct"], d, stdin=(d / "pts.txt").read_bytes())).reshape(-1, 3)
        # Exterior: the sky alone on a horizontal plane (ground below the plane does not count).
        outside = read_matrix_rows(sh(rt + ["open.oct"], d, stdin=b"0 0 0 0 0 1\n")).reshape(-1, 3)
        refs.append(100 * (inside @ w) / (outside @ w)[0])
    ref = (refs[0] + refs[1]) / 2
    ref_sig = np.abs(refs[0] - refs[1]) / 2 / ref
    runs = []
    for out in outs[:2]:
        with open(out / "sensors.csv") as f:
            runs.append(np.array([float(r["DF_percent"]) for r in csv.DictReader(f)]))
    ours = (runs[0] + runs[1]) / 2
    ours_sig = np.abs(runs[0] - runs[1]) / 2 / np.maximum(ours, 1e-12)
    rel = np.abs(ours / ref - 1)
    # 2 % plus three times the combined noise of the two means (each estimated from two runs).
    tol = 0.02 + 3 * np.hypot(ref_sig, ours_sig)
    RESULTS.append(f"daylight factor: rtrace {ref.min():.2f}-{ref.max():.2f} %, worst difference {100 * rel.max():.2f} % "
                   f"(mean {100 * rel.mean():.2f} %; median tolerance {100 * np.median(tol):.2f} %)")
    assert np.all((rel < tol) | (np.abs(ours - ref) < 0.05)), RESULTS[-1]


def test_lm83_blinds_lower_sda(study, candela_bin, tmp_path):
    """--blinds-closed: the same room with 8 % glazing transmittance as its closed blinds. The
    shading closes in some occupied hours (the direct-sun rule), and sDA can only fall."""
    d, _, outs = study
    open_sda = json.loads((outs[0] / "summary.json").read_text())["sDA_300_50"]
    closed = tmp_path / "closed.mgf"
    closed.write_text(SCENE.read_text().replace("ts 0.84 0", "ts 0.08 0"))
    assert "ts 0.08 0" in closed.read_text()
    out = tmp_path / "blinds"
    p = subprocess.run([str(candela_bin), "daylight", str(SCENE), "--weather", str(d / "site.wea"), "--points",
                        str(d / "pts.txt"), "--bounces", str(BOUNCES), "--space", "radiance", "--blinds-closed",
                        str(closed), "--hourly", "none", "-o", str(out)], capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    summary = json.loads((out / "summary.json").read_text())
    closed_hours = int(summary["shading"].split(" closed in ")[1].split()[0])
    RESULTS.append(f"LM-83 blinds: closed in {closed_hours} occupied hours, sDA {100 * open_sda:.0f} % -> "
                   f"{100 * summary['sDA_300_50']:.0f} %")
    assert 0 < closed_hours < summary["occupied_hours"]
    assert summary["sDA_300_50"] <= open_sda


def test_bad_inputs_are_refused_with_the_file_and_line(candela_bin, tmp_path):
    pts = tmp_path / "bad.pts"
    pts.write_text("0 0 0.75 0 0 1\n1 1 nan 0 0 1\n")
    p = subprocess.run([str(candela_bin), "daylight", str(SCENE), "--daylight-factor", "--points", str(pts),
                        "-o", str(tmp_path / "o")], capture_output=True, text=True)
    assert p.returncode != 0 and "bad.pts:2" in p.stderr, p.stderr
    epw = tmp_path / "short.epw"
    lines = EPW.read_text(errors="replace").splitlines()
    epw.write_text("\n".join(lines[:8] + lines[9:]) + "\n")  # one hour missing
    p = subprocess.run([str(candela_bin), "daylight", str(SCENE), "--weather", str(epw), "--points",
                        str(tmp_path / "ok.pts"), "-o", str(tmp_path / "o")], capture_output=True, text=True)
    assert p.returncode != 0 and "short.epw" in p.stderr, p.stderr


def test_zz_summary():
    print("\ndaylight conformance (Radiance two-phase vs candela daylight):")
    for line in RESULTS:
        print("  " + line)
