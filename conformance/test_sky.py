"""Sun position and CIE skies against Radiance's gensky (pyradiance wheel).

gensky is always given `-y YEAR` (without it gensky uses its older, rougher solar
position). Sun direction: the skyfunc's A5..A7 (six decimals) must match ours within
0.05 degrees for many dates and places. Sky radiance: gensky's sky description evaluated
with rcalc on skybright.cal (its printed arguments, four significant digits) in 1000
directions per sky must match `candela sky --eval` within 1 %.
"""

from __future__ import annotations

import math
import os
import subprocess

import numpy as np
import pytest

PLACES = [(37.8, -122.2, -8), (51.5, -0.1, 0), (-33.9, 151.2, 10), (64.1, -21.9, 0), (1.3, 103.8, 8),
          (-54.8, -68.3, -3), (40.7, -74.0, -5), (35.7, 139.7, 9)]


def gensky(radiance_bin, y, m, d, hour, lat, lon, tz, flag):
    args = [str(radiance_bin / "gensky"), str(m), str(d), f"{hour:.4f}", "-y", str(y), flag,
            "-a", str(lat), "-o", str(-lon), "-m", str(-15 * tz)]
    proc = subprocess.run(args, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def skyfunc_args(text):
    toks = text.split("skybright.cal")[1].split()
    assert toks[0] == "0"
    n = int(toks[1])
    return [float(t) for t in toks[2:2 + n]]


def candela_sky(candela_bin, y, m, d, hour, lat, lon, tz, kind, stdin=None, json_out=False):
    args = [str(candela_bin), "sky", "--date", f"{y:04d}-{m:02d}-{d:02d}", "--time", f"{hour:.4f}",
            "--lat", str(lat), "--lon", str(lon), "--tz", str(tz), "--type", kind]
    args += ["--eval"] if stdin is not None else ["--json"]
    proc = subprocess.run(args, input=stdin, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_sun_direction_vs_gensky(candela_bin, radiance_bin):
    import json

    rng = np.random.default_rng(3)
    worst = 0.0
    n = 0
    for k in range(160):
        lat, lon, tz = PLACES[k % len(PLACES)]
        y = int(rng.integers(1960, 2040))
        m = int(rng.integers(1, 13))
        d = int(rng.integers(1, 29))
        hour = float(rng.uniform(0, 24))
        out = gensky(radiance_bin, y, m, d, hour, lat, lon, tz, "-s")
        if "reducing altitude" in out:
            continue
        ref = np.array(skyfunc_args(out)[4:7])
        ours = np.array(json.loads(candela_sky(candela_bin, y, m, d, hour, lat, lon, tz, "clear"))["direction"])
        ang = math.degrees(math.acos(min(1.0, float(np.dot(ref, ours) / np.linalg.norm(ref)))))
        worst = max(worst, ang)
        n += 1
        assert ang < 0.05, f"{y}-{m}-{d} {hour} at {lat},{lon}: {ang} deg"
    assert n > 140
    print(f"sun direction: {n} cases, worst {worst:.5f} deg")


RCALC_ACOS = "Acos(x)=acos(if(x-1,1,if(-1-x,-1,x)))"


@pytest.mark.parametrize("kind,flag", [("clear", "+s"), ("intermediate", "-i"), ("overcast", "-c"),
                                       ("uniform", "-u")])
@pytest.mark.parametrize("case", [(2026, 6, 21, 12.0, 37.8, -122.2, -8), (2026, 12, 21, 9.25, 51.5, -0.1, 0),
                                  (2031, 3, 5, 16.5, -33.9, 151.2, 10)])
def test_sky_radiance_vs_skybright(kind, flag, case, candela_bin, radiance_bin):
    y, m, d, hour, lat, lon, tz = case
    out = gensky(radiance_bin, y, m, d, hour, lat, lon, tz, flag)
    a = skyfunc_args(out)
    rng = np.random.default_rng(11)
    v = rng.normal(size=(1000, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    v[:, 2] = np.abs(v[:, 2]) * np.where(np.arange(1000) < 900, 1, -1)  # mostly sky, some ground
    inp = "".join(f"{x!r} {yy!r} {z!r}\n" for x, yy, z in v)
    ours = np.array([float(t) for t in candela_sky(candela_bin, y, m, d, hour, lat, lon, tz, kind, stdin=inp).split()])
    defs = ";".join(f"A{i + 1}={val!r}" for i, val in enumerate(a))
    lib = radiance_bin.parent / "lib"
    proc = subprocess.run([str(radiance_bin / "rcalc"), "-f", str(lib / "skybright.cal"), "-e", RCALC_ACOS,
                           "-e", defs, "-e", "Dx=$1;Dy=$2;Dz=$3;$1=skybr"],
                          input=inp, capture_output=True, text=True, env={**os.environ, "RAYPATH": str(lib)})
    assert proc.returncode == 0, proc.stderr
    ref = np.array([float(t) for t in proc.stdout.split()])
    assert len(ref) == 1000
    rel = np.abs(ours / ref - 1)
    assert rel.max() < 0.01, f"{kind} {case}: worst {rel.max():.2e} at {v[rel.argmax()]}"
    print(f"{kind} {case}: worst rel {rel.max():.2e}")


@pytest.mark.parametrize("kind,flag", [("clear", "+s"), ("intermediate", "+i"), ("overcast", "-c"),
                                       ("uniform", "-u")])
def test_zenith_ground_and_normalisation_vs_gensky(kind, flag, candela_bin, radiance_bin):
    """gensky's skyfunc arguments A2 (zenith), A3 (ground) and A4 (normalisation), and the
    solar radiance of `void light solar`, for 40 daytime cases per sky type."""
    import json

    rng = np.random.default_rng(5)
    n = worst = 0
    while n < 40:
        lat, lon, tz = PLACES[int(rng.integers(len(PLACES)))]
        y, m, d = int(rng.integers(1970, 2035)), int(rng.integers(1, 13)), int(rng.integers(1, 29))
        hour = float(rng.uniform(6, 18))
        out = gensky(radiance_bin, y, m, d, hour, lat, lon, tz, flag)
        a = skyfunc_args(out)
        ours = json.loads(candela_sky(candela_bin, y, m, d, hour, lat, lon, tz, kind))
        if ours["altitude"] < 2 or "reducing altitude" in out:
            continue
        pairs = [(ours["zenith_radiance"], a[1]), (ours["ground_radiance"], a[2])]
        if len(a) > 3:
            pairs.append((ours["normalization"], a[3]))
        if "void light solar" in out:
            solar = float(out.split("void light solar")[1].split()[3])
            pairs.append((ours["solar_radiance"], solar))
        for o, r in pairs:
            rel = abs(o / r - 1)
            worst = max(worst, rel)
            assert rel < 0.01, f"{kind} {y}-{m}-{d} {hour:.3f} {lat},{lon}: ours {o} gensky {r}\n{out}"
        n += 1
    print(f"{kind}: zenith/ground/norm/solar worst rel {worst:.2e}")


# --- Perez all-weather sky against gendaylit -------------------------------------------

PEREZ_CASES = [
    # (y, m, d, hour, lat, lon, tz, direct normal, diffuse horizontal, lux?)
    (2026, 6, 21, 12.0, 37.8, -122.2, -8, 800.0, 100.0, False),   # clear, high sun
    (2026, 12, 21, 11.0, 51.5, -0.1, 0, 300.0, 120.0, False),     # low winter sun
    (2031, 3, 5, 16.5, -33.9, 151.2, 10, 150.0, 250.0, False),    # intermediate
    (2024, 9, 12, 9.5, 40.7, -74.0, -5, 0.0, 180.0, False),       # overcast (eps = 1)
    (2027, 4, 18, 14.25, 35.7, 139.7, 9, 40.0, 300.0, False),     # bright cloudy
    (2025, 7, 30, 7.5, 64.1, -21.9, 0, 550.0, 60.0, False),       # low sun, clear
    (2029, 1, 15, 13.0, 1.3, 103.8, 8, 600.0, 200.0, False),      # tropics
    (2026, 3, 20, 13.1, 1.3, 103.8, 8, 700.0, 150.0, False),      # sun above 87 deg (capped)
    (2026, 6, 21, 12.0, 37.8, -122.2, -8, 70000.0, 15000.0, True),  # gendaylit -L
    (2030, 10, 2, 10.0, -54.8, -68.3, -3, 20000.0, 25000.0, True),
]


def gendaylit(radiance_bin, y, m, d, hour, lat, lon, tz, dn, dh, lux):
    args = [str(radiance_bin / "gendaylit"), str(m), str(d), f"{hour:.4f}", "-y", str(y),
            "-a", str(lat), "-o", str(-lon), "-m", str(-15 * tz), "-L" if lux else "-W", str(dn), str(dh)]
    proc = subprocess.run(args, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def candela_perez(candela_bin, y, m, d, hour, lat, lon, tz, dn, dh, lux, stdin=None):
    args = [str(candela_bin), "sky", "--date", f"{y:04d}-{m:02d}-{d:02d}", "--time", f"{hour:.4f}",
            "--lat", str(lat), "--lon", str(lon), "--tz", str(tz), "--type", "perez",
            "--direct-normal", str(dn), "--diffuse-horizontal", str(dh)] + (["--lux"] if lux else [])
    args += ["--eval"] if stdin is not None else ["--json"]
    proc = subprocess.run(args, input=stdin, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def perezlum_args(text):
    toks = text.split("perezlum.cal")[1].split()
    assert toks[0] == "0"
    n = int(toks[1])
    return [float(t) for t in toks[2:2 + n]]


@pytest.mark.parametrize("case", PEREZ_CASES)
def test_perez_sky_vs_gendaylit(case, candela_bin, radiance_bin):
    """gendaylit's sky description (perezlum.cal with its printed arguments, evaluated by
    rcalc) against `candela sky --type perez --eval` in 1000 directions (900 sky, 100
    ground), within 1 %; the `solar` light's radiance and the header's epsilon and delta."""
    import json

    out = gendaylit(radiance_bin, *case)
    a = perezlum_args(out)
    ours = json.loads(candela_perez(candela_bin, *case))
    eps, delta = (float(t) for t in out.split("precipitable water content :")[1].split()[:2])
    assert abs(ours["epsilon"] - eps) < 1e-3 * eps + 1e-4, (ours["epsilon"], eps)
    assert abs(ours["delta"] - delta) < 1e-3 * delta + 1e-4, (ours["delta"], delta)
    sun, mine_sun = np.array(a[7:10]), np.array(ours["sky_sun_direction"])
    ang = math.degrees(math.atan2(np.linalg.norm(np.cross(sun, mine_sun)), float(np.dot(sun, mine_sun))))
    assert ang < 0.05, ang
    solar = float(out.split("void light solar")[1].split()[3])
    if solar > 0:
        assert abs(ours["solar_radiance"] / solar - 1) < 0.01, (ours["solar_radiance"], solar)
    else:
        assert ours["solar_radiance"] == 0
    rng = np.random.default_rng(17)
    v = rng.normal(size=(1000, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    v[:, 2] = np.abs(v[:, 2]) * np.where(np.arange(1000) < 900, 1, -1)
    inp = "".join(f"{x!r} {yy!r} {z!r}\n" for x, yy, z in v)
    mine = np.array([float(t) for t in candela_perez(candela_bin, *case, stdin=inp).split()])
    defs = ";".join(f"A{i + 1}={val!r}" for i, val in enumerate(a))
    lib = radiance_bin.parent / "lib"
    proc = subprocess.run([str(radiance_bin / "rcalc"), "-f", str(lib / "perezlum.cal"), "-e", RCALC_ACOS,
                           "-e", "Exp(x)=if(-x-100,0,exp(x))", "-e", defs,
                           "-e", "Dx=$1;Dy=$2;Dz=$3;$1=skybright"],
                          input=inp, capture_output=True, text=True, env={**os.environ, "RAYPATH": str(lib)})
    assert proc.returncode == 0, proc.stderr
    ref = np.array([float(t) for t in proc.stdout.split()])
    assert len(ref) == 1000
    rel = np.abs(mine / ref - 1)
    assert rel.max() < 0.01, f"{case}: worst {rel.max():.2e} at {v[rel.argmax()]}\n{out}"
    print(f"perez {case}: eps {eps} delta {delta} worst rel {rel.max():.2e}, solar {solar:.4g}")


def test_perez_numbers_vs_gendaylit_random(candela_bin, radiance_bin):
    """60 random daytime cases (-W and -L, all eight places, clear to overcast): gendaylit's
    epsilon and delta (header, four decimals), skyfunc A1 (normalisation), A2 (ground), the
    five coefficients and the solar radiance, within 1 % (coefficients within 1e-3 + 0.5 %)."""
    import json

    rng = np.random.default_rng(23)
    n = worst = 0
    while n < 60:
        lat, lon, tz = PLACES[int(rng.integers(len(PLACES)))]
        y, m, d = int(rng.integers(1970, 2035)), int(rng.integers(1, 13)), int(rng.integers(1, 29))
        hour = float(rng.uniform(6, 18))
        lux = bool(rng.integers(2))
        dh = float(rng.uniform(20, 400)) * (110 if lux else 1)
        dn = float(rng.uniform(0, 900)) * (100 if lux else 1) * float(rng.integers(2))
        case = (y, m, d, hour, lat, lon, tz, dn, dh, lux)
        ours = json.loads(candela_perez(candela_bin, *case))
        if ours["altitude"] < 2:
            continue
        out = gendaylit(radiance_bin, *case)
        assert ours["dark"] is None and "perezlum.cal" in out, out
        a = perezlum_args(out)
        eps, delta = (float(t) for t in out.split("precipitable water content :")[1].split()[:2])
        assert abs(ours["epsilon"] - eps) < 1e-3 * eps + 1e-4, (case, ours["epsilon"], eps)
        assert abs(ours["delta"] - delta) < 1e-3 * delta + 1e-4, (case, ours["delta"], delta)
        k = ours["coefficients"]
        for o, r in zip([k[c] for c in "abcde"], a[2:7]):
            assert abs(o - r) < 1e-3 + 5e-3 * abs(r), (case, o, r, out)
        solar = float(out.split("void light solar")[1].split()[3])
        pairs = [(ours["diffuse_normalization"], a[0]), (ours["ground_radiance"], a[1])]
        if solar > 0:
            pairs.append((ours["solar_radiance"], solar))
        for o, r in pairs:
            rel = abs(o / r - 1)
            worst = max(worst, rel)
            assert rel < 0.01, f"{case}: ours {o} gendaylit {r}\n{out}"
        n += 1
    print(f"perez: A1/A2/solar worst rel {worst:.2e} over {n} cases")
