"""Annual sky matrices against Radiance's gendaymtx, and daylight-coefficient time steps
against dctimestep (Radiance 6 in the pyradiance wheel).

Weather files: ``weather/tmy_45.000_8.000_2005_2016.epw`` (PVGIS EPW) and
``weather/723170TYA.CSV`` (NREL TMY3), see ``weather/SOURCES.md``. Our side is the
``skymtx`` and ``timestep`` example drivers of candela-daylight (``CANDELA_EXAMPLES``,
set by ./test.sh, or built here).

* EPW read directly: gendaymtx (6.0, it reads EPW since 2025, dew point from the file)
  refuses this PVGIS file's header (``HOLIDAYS/DAYLIGHT SAVING`` without the S, ``COMMENTS 2``
  without its comma), so it is given a copy with those two header lines mended; we read
  the original. Options: default, -m 4, -d, -s -O1, -r/-c/-g, -u, -m 2 -i 60, -A.
* EPW through epw2wea: both read epw2wea's .wea (values rounded to whole W/m², dew point
  11 degrees C).
* EPW and TMY3 with every digit: gendaymtx reads a .wea written here from the file's
  columns (hour h -> h - 0.5), we read the EPW / TMY3 file itself with ``--dew-point 11``
  (a .wea has no dew point), which checks our readers and time convention.
* Suns (``-D``): the same solar directions (6 decimals) and radiances (4 digits).
* dctimestep: rfluxmtx daylight coefficients of a small side-lit room (ascii and float
  files) times a gendaymtx sky; dctimestep reading our sky matrices (ascii and float);
  and the illuminance against rmtxop's RGB weights.

Tolerance. Both programs keep the matrix in single precision; gendaymtx also keeps patch
altitudes, azimuths and solid angles in single precision where we use double, which moves
values by a few 1e-6 relative. Each value must be within 1e-4 of itself plus 1e-6 of its
hour's total (sum of |value| over patches and channels), and the worst difference of an
hour must be below 1 % of that hour's total (the target). The worst numbers go to the
"observed agreement" table at the end of the run.
"""

from __future__ import annotations

import csv
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
WEATHER = ROOT / "conformance" / "weather"
EPW = WEATHER / "tmy_45.000_8.000_2005_2016.epw"
TMY3 = WEATHER / "723170TYA.CSV"

RTOL = 1e-4  # of the value
HTOL = 1e-6  # of the hour's total, per value
HOUR_TARGET = 0.01  # worst difference of an hour / the hour's total


def daylight_example(name: str) -> Path:
    env_dir = os.environ.get("CANDELA_EXAMPLES")
    if env_dir:
        path = Path(env_dir) / name
        assert path.is_file(), f"CANDELA_EXAMPLES has no {name}"
        return path
    proc = subprocess.run(["cargo", "build", "--release", "-q", "-p", "candela-daylight", "--example", name],
                          cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.fail(f"cargo build of example {name} failed:\n{proc.stderr}")
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    return target / "release" / "examples" / name


@pytest.fixture(scope="module")
def tools(radiance_bin):
    env = {**os.environ, "RAYPATH": str(radiance_bin.parent / "lib")}
    for t in ("gendaymtx", "epw2wea", "dctimestep", "rfluxmtx", "rmtxop"):
        if not (radiance_bin / t).exists():
            pytest.skip(f"no Radiance {t} in {radiance_bin}")
    return {"bin": radiance_bin, "env": env, "skymtx": daylight_example("skymtx"),
            "timestep": daylight_example("timestep")}


def run(args, env=None, **kw) -> bytes:
    proc = subprocess.run([str(a) for a in args], capture_output=True, env=env, timeout=120, **kw)
    assert b"panicked" not in proc.stderr, proc.stderr.decode(errors="replace")
    assert proc.returncode == 0, f"{args[0]} exited {proc.returncode}: {proc.stderr.decode(errors='replace')[-2000:]}"
    return proc.stdout


def read_matrix(data: bytes):
    """Header dict and values (rows, cols, comps) of a Radiance matrix."""
    end = data.index(b"\n\n")
    head = {}
    for line in data[:end].decode().splitlines()[1:]:
        if "=" in line:
            k, v = line.split("=", 1)
            head[k.strip()] = v.strip()
    rows, cols, comps = int(head["NROWS"]), int(head["NCOLS"]), int(head.get("NCOMP", 3))
    body = data[end + 2:]
    fmt = head["FORMAT"]
    if fmt == "ascii":
        vals = np.array(body.split(), dtype=np.float32)
    else:
        order = ">" if head.get("BigEndian", "0").startswith("1") else "<"
        vals = np.frombuffer(body, dtype=order + ("f4" if fmt == "float" else "f8")).astype(np.float32)
    assert vals.size == rows * cols * comps, (vals.size, rows, cols, comps)
    return head, vals.reshape(rows, cols, comps)


def compare(name, ours, ref, record, axis_hour=1):
    """Asserts the agreement described in the module notes; returns (worst hour fraction,
    worst per-value tolerance use)."""
    assert ours.shape == ref.shape, (ours.shape, ref.shape)
    other = tuple(a for a in range(ours.ndim) if a != axis_hour)
    aref = np.abs(ref)
    total = aref.sum(axis=other, dtype=np.float64)  # per hour
    diff = np.abs(ours - ref)
    worst_hour = diff.max(axis=other).astype(np.float64)
    dark = total == 0
    assert np.all(worst_hour[dark] == 0), f"{name}: values where gendaymtx has none"
    frac = np.where(dark, 0.0, worst_hour / np.where(dark, 1.0, total))
    shape = [1] * ours.ndim
    shape[axis_hour] = -1
    htot = total.astype(np.float32).reshape(shape)
    limit = RTOL * aref + HTOL * htot
    used = np.divide(diff, limit, out=np.zeros_like(diff), where=limit > 0)
    rel = np.divide(diff, aref, out=np.zeros_like(diff), where=aref > 1e-3 * htot)
    record(f"daylight: {name}", float(rel.max()), float(diff.max()), float(used.max()), int(ref.size), RTOL, HTOL)
    print(f"{name}: {ref.shape}, worst |diff| / hour total {frac.max():.2e}, worst relative {rel.max():.2e}, "
          f"tolerance used {used.max():.3f}")
    assert frac.max() < HOUR_TARGET, f"{name}: {frac.max()} of an hour's total (hour {frac.argmax()})"
    bad = np.argwhere(used > 1)
    assert bad.size == 0, f"{name}: {len(bad)} values off, first {bad[0]}: ours {ours[tuple(bad[0])]} ref {ref[tuple(bad[0])]}"
    return frac.max(), used.max()


def mended_epw(tmp_path: Path) -> Path:
    """The EPW with the two header lines gendaymtx's loadEPW.c insists on."""
    lines = EPW.read_bytes().decode().split("\r\n")
    assert lines[4].startswith("HOLIDAYS/DAYLIGHT SAVING,") and lines[6] == "COMMENTS 2"
    lines[4] = lines[4].replace("HOLIDAYS/DAYLIGHT SAVING,", "HOLIDAYS/DAYLIGHT SAVINGS,", 1)
    lines[6] = "COMMENTS 2,"
    out = tmp_path / "mended.epw"
    out.write_bytes("\r\n".join(lines).encode())
    return out


def wea_from_columns(path: Path, out: Path) -> Path:
    """A .wea with every digit of the file's DNI and DHI, hour h written as h - 0.5."""
    rows = list(csv.reader(path.read_text(errors="replace").splitlines()))
    if path.suffix.lower() == ".epw":
        loc = rows[0]
        place, lat, lon, tz, elev = f"{loc[1]}_{loc[3]}", loc[6], float(loc[7]), float(loc[8]), loc[9]
        data = [(int(r[1]), int(r[2]), int(r[3]), r[14], r[15]) for r in rows[8:] if r]
    else:
        site, names = rows[0], rows[1]
        place, lat, lon, tz, elev = site[1], site[4], float(site[5]), float(site[3]), site[6]
        dni, dhi = names.index("DNI (W/m^2)"), names.index("DHI (W/m^2)")
        data = []
        for r in rows[2:]:
            m, d, _ = r[0].split("/")
            data.append((int(m), int(d), int(r[1].split(":")[0]), r[dni], r[dhi]))
    lines = [f"place {place}", f"latitude {lat}", f"longitude {-lon}", f"time_zone {-15 * tz}",
             f"site_elevation {elev}", "weather_data_file_units 1"]
    lines += [f"{m} {d} {h - 0.5:.3f} {dn} {dh}" for m, d, h, dn, dh in data]
    assert len(data) == 8760
    out.write_text("\n".join(lines) + "\n")
    return out


EPW_OPTIONS = ["", "-m 4", "-d", "-s -O1", "-r 30 -c 1 1 1 -g 0.1 0.2 0.3", "-u", "-m 2 -i 60", "-A -m 3"]


@pytest.mark.parametrize("opts", EPW_OPTIONS)
def test_epw_against_gendaymtx_reading_epw(opts, tools, tmp_path, record):
    mended = mended_epw(tmp_path)
    ref_h, ref = read_matrix(run([tools["bin"] / "gendaymtx", "-of", *opts.split(), mended], env=tools["env"]))
    our_h, ours = read_matrix(run([tools["skymtx"], "-of", *opts.split(), EPW]))
    assert our_h["LATLONG"] == ref_h["LATLONG"]
    if "-A" in opts:
        assert our_h["NAVERAGED"] == ref_h["NAVERAGED"]
    compare(f"EPW gendaymtx {opts or '(defaults)'}", ours, ref, record)


@pytest.mark.parametrize("opts", ["", "-m 2 -O1"])
def test_epw_through_epw2wea(opts, tools, tmp_path, record):
    wea = tmp_path / "epw2wea.wea"
    run([tools["bin"] / "epw2wea", EPW, wea], env=tools["env"])
    _, ref = read_matrix(run([tools["bin"] / "gendaymtx", "-of", *opts.split(), wea], env=tools["env"]))
    _, ours = read_matrix(run([tools["skymtx"], "-of", *opts.split(), wea]))
    compare(f"epw2wea .wea {opts or '(defaults)'}", ours, ref, record)


@pytest.mark.parametrize("path,opts", [(EPW, ""), (TMY3, ""), (TMY3, "-m 2 -d")], ids=["epw", "tmy3", "tmy3-m2-d"])
def test_weather_readers_against_a_wea_written_here(path, opts, tools, tmp_path, record):
    wea = wea_from_columns(path, tmp_path / "columns.wea")
    _, ref = read_matrix(run([tools["bin"] / "gendaymtx", "-of", *opts.split(), wea], env=tools["env"]))
    _, ours = read_matrix(run([tools["skymtx"], "-of", "--dew-point", "11", *opts.split(), path]))
    compare(f"{path.suffix.lstrip('.').upper()} file vs .wea {opts or '(defaults)'}", ours, ref, record)


def read_suns(path: Path):
    toks = [l for l in path.read_text().splitlines() if not l.startswith("#")]
    suns = []
    for i, line in enumerate(toks):
        if line.startswith("void light solar"):
            rad = float(toks[i + 3].split()[1])
            name = line.split()[2]
            src = toks[i + 5].split()
            assert src[0] == name and src[1] == "source"
            d = [float(v) for v in toks[i + 8].split()[1:4]]
            suns.append((name, rad, d))
    return suns


def test_sun_descriptions(tools, tmp_path, record):
    mended = mended_epw(tmp_path)
    run([tools["bin"] / "gendaymtx", "-n", "-D", tmp_path / "ref.rad", mended], env=tools["env"])
    run([tools["skymtx"], "-D", tmp_path / "ours.rad", EPW])
    ref, ours = read_suns(tmp_path / "ref.rad"), read_suns(tmp_path / "ours.rad")
    assert len(ref) > 4000 and [s[0] for s in ours] == [s[0] for s in ref]
    dirs = np.abs(np.array([s[2] for s in ours]) - np.array([s[2] for s in ref])).max()
    r_ours, r_ref = np.array([s[1] for s in ours]), np.array([s[1] for s in ref])
    assert np.all((r_ours == 0) == (r_ref == 0))
    lit = r_ref > 0
    rel = np.abs(r_ours[lit] / r_ref[lit] - 1).max()
    record("daylight: gendaymtx -D suns (radiance)", float(rel), float(np.abs(r_ours - r_ref).max()), float(rel / 1e-3),
           int(lit.sum()), 1e-3, 0.0)
    print(f"suns: {len(ref)}, direction within {dirs:.1e}, radiance within {rel:.1e}")
    assert dirs <= 1.5e-6  # six decimals on both sides
    assert rel < 1e-3  # four significant digits


ROOM = """void plastic wall 0 0 5 0.5 0.5 0.5 0 0
void glass clear 0 0 3 0.86 0.86 0.86
wall polygon floor 0 0 12 0 0 0  0 4 0  4 4 0  4 0 0
wall polygon ceiling 0 0 12 0 0 3  4 0 3  4 4 3  0 4 3
wall polygon north 0 0 12 0 4 0  0 4 3  4 4 3  4 4 0
wall polygon east 0 0 12 4 0 0  4 4 0  4 4 3  4 0 3
wall polygon west 0 0 12 0 0 0  0 0 3  0 4 3  0 4 0
wall polygon sill 0 0 12 0 0 0  4 0 0  4 0 1  0 0 1
wall polygon head 0 0 12 0 0 2.5  4 0 2.5  4 0 3  0 0 3
wall polygon jamb1 0 0 12 0 0 1  0.5 0 1  0.5 0 2.5  0 0 2.5
wall polygon jamb2 0 0 12 3.5 0 1  4 0 1  4 0 2.5  3.5 0 2.5
clear polygon window 0 0 12 0.5 0 1  3.5 0 1  3.5 0 2.5  0.5 0 2.5
"""

SKY = """#@rfluxmtx h=u u=Y
void glow groundglow 0 0 4 1 1 1 0
groundglow source ground 0 0 4 0 0 -1 180
#@rfluxmtx h=r1 u=Y
void glow skyglow 0 0 4 1 1 1 0
skyglow source skydome 0 0 4 0 0 1 180
"""


def test_timestep_against_dctimestep(tools, tmp_path, record):
    (tmp_path / "room.rad").write_text(ROOM)
    (tmp_path / "sky.rad").write_text(SKY)
    pts = "".join(f"{0.5 + i} {0.7 + 1.2 * j} 0.8 0 0 1\n" for i in range(4) for j in range(3))
    env = tools["env"]
    for fmt in ("a", "f"):
        dc = run([tools["bin"] / "rfluxmtx", "-I+", "-ab", "2", "-ad", "1000", "-lw", "1e-3", f"-fa{fmt}", "-y", "12",
                  "-", "sky.rad", "room.rad"], env=env, input=pts.encode(), cwd=tmp_path)
        (tmp_path / f"dc_{fmt}.mtx").write_bytes(dc)
    mended = mended_epw(tmp_path)
    (tmp_path / "sky.mtx").write_bytes(run([tools["bin"] / "gendaymtx", "-of", mended], env=env))
    _, ref = read_matrix(run([tools["bin"] / "dctimestep", "-of", tmp_path / "dc_f.mtx", tmp_path / "sky.mtx"], env=env))
    assert ref.shape == (12, 8760, 3)
    for fmt in ("a", "f"):
        _, ours = read_matrix(run([tools["timestep"], "-of", tmp_path / f"dc_{fmt}.mtx", tmp_path / "sky.mtx"]))
        # The ascii file holds the coefficients to 7 digits (rcontrib's %e), dctimestep read the float one.
        compare(f"dctimestep, rfluxmtx {'ascii' if fmt == 'a' else 'float'} DC", ours, ref, record)
    # dctimestep reads the matrices our writer makes (ascii with gendaymtx's layout, float
    # with BigEndian=0).
    for fmt in ("a", "f"):
        (tmp_path / f"ours_{fmt}.mtx").write_bytes(run([tools["skymtx"], f"-o{fmt}", EPW]))
        _, res = read_matrix(run([tools["bin"] / "dctimestep", "-of", tmp_path / "dc_f.mtx",
                                  tmp_path / f"ours_{fmt}.mtx"], env=env))
        compare(f"dctimestep on skymtx -o{fmt} output", res, ref, record)
    (tmp_path / "res.mtx").write_bytes(run([tools["bin"] / "dctimestep", "-of", tmp_path / "dc_f.mtx",
                                            tmp_path / "sky.mtx"], env=env))
    _, lux_ref = read_matrix(run([tools["bin"] / "rmtxop", "-ff", "-c", "47.435", "119.93", "11.635",
                                  tmp_path / "res.mtx"], env=env))
    _, lux = read_matrix(run([tools["timestep"], "-of", "--lux", tmp_path / "dc_f.mtx", tmp_path / "sky.mtx"]))
    compare("dctimestep + rmtxop -c 47.435 119.93 11.635 (lux)", lux, lux_ref, record)
