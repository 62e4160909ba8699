"""Colour conformance: `candela color batch` (and the `candela color` CLI) against
colour-science 0.4.7 as the referee.

Tolerance contract (unless a test says otherwise): |ours - colour| <= 1e-9 + 1e-6 |colour|
element-wise (``RTOL``/``ATOL``), i.e. 1e-6 relative, or 1e-9 absolute near zero.
Where the two sides follow different but legitimate conventions the test sets both
sides up the same way (same 1 nm data, colour's LinearInterpolator + Constant
Extrapolator, explicit constants) instead of loosening; the few unavoidable exceptions
are commented where they occur and summarised in README.md.

All random inputs come from numpy Generators seeded from ``SEED``; every test sends
its requests to the binary in one subprocess call (fixtures in conftest.py).
"""

from __future__ import annotations

import json
import math
import subprocess

import numpy as np
import pytest

import colour
from colour import SpectralDistribution, SpectralShape
from colour.algebra import Extrapolator, LinearInterpolator
from colour.colorimetry import (
    SDS_BASIS_FUNCTIONS_CIE_ILLUMINANT_D_SERIES,
    SDS_LEFS_PHOTOPIC,
    SDS_LEFS_SCOTOPIC,
    planck_law,
    sd_CIE_illuminant_D_series,
    sd_CIE_standard_illuminant_A,
    sd_ones,
    sd_to_XYZ_integration,
)
from colour.temperature import CCT_to_xy_CIE_D, uv_to_CCT_Robertson1968

SEED = 20261214
RTOL = 1e-6
ATOL = 1e-9

CMFS = {
    "2": colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"],
    "10": colour.MSDS_CMFS["CIE 1964 10 Degree Standard Observer"],
}
CMF_WL = CMFS["2"].wavelengths  # 360..830 nm at 1 nm, both observers
assert CMF_WL[0] == 360 and CMF_WL[-1] == 830 and len(CMF_WL) == 471

# CODATA 2018 exact SI constants. colour's own blackbody defaults are c2 = 1.4388e-2
# (the ITS-90 value) and its CODATA module holds truncated h and k, so the reference
# radiation constants are passed explicitly.
H_PLANCK = 6.62607015e-34
C_LIGHT = 299792458.0
K_BOLTZMANN = 1.380649e-23
C1 = 2 * math.pi * H_PLANCK * C_LIGHT**2  # 2 pi h c^2, colour's c1 (it divides by pi)
C2 = H_PLANCK * C_LIGHT / K_BOLTZMANN

RGB_SPACES = {
    "srgb": "sRGB",
    "rec2020": "ITU-R BT.2020",
    "aces2065-1": "ACES2065-1",
    "acescg": "ACEScg",
    "display-p3": "Display P3",
    "adobe-rgb": "Adobe RGB (1998)",
}
CATS = {
    "sharp": "Sharp",
    "bradford": "Bradford",
    "cat02": "CAT02",
    "cat16": "CAT16",
    "vonkries": "Von Kries",
    "xyz": "XYZ Scaling",
}


def rng_for(k: int) -> np.random.Generator:
    return np.random.default_rng(SEED + k)


def check(record, name, actual, desired, rtol=RTOL, atol=ATOL, inputs=None):
    """Assert |actual - desired| <= atol + rtol |desired| element-wise, report the worst."""
    a = np.asarray(actual, dtype=float)
    d = np.asarray(desired, dtype=float)
    assert a.shape == d.shape, f"{name}: shape {a.shape} != {d.shape}"
    assert np.all(np.isfinite(d)), f"{name}: reference has non-finite values"
    assert np.all(np.isfinite(a)), f"{name}: candela returned non-finite values"
    diff = np.abs(a - d)
    bound = atol + rtol * np.abs(d)
    with np.errstate(divide="ignore", invalid="ignore"):
        excess = np.where(bound > 0, diff / bound, np.where(diff == 0, 0.0, np.inf))
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(d != 0, diff / np.abs(d), np.where(diff == 0, 0.0, np.inf))
    floor = atol / rtol if rtol > 0 else 0.0  # relative error reported where it means something
    record(name, float(np.max(rel[np.abs(d) > floor], initial=0.0)), float(diff.max()),
           float(excess.max()), a.size, rtol, atol)
    if excess.max() > 1.0:
        flat = np.unravel_index(np.argmax(excess), excess.shape)
        row = flat[0] if a.ndim > 1 else flat
        example = ""
        if inputs is not None:
            example = f"\n  input: {str(inputs[row])[:800]}"
        pytest.fail(
            f"{name}: {int((excess > 1).sum())}/{a.size} values outside "
            f"rtol={rtol} atol={atol}; max rel err {rel.max():.3e}, max abs err {diff.max():.3e}; "
            f"worst at {flat}: candela {a[row]!r} vs colour {d[row]!r}{example}"
        )


def spec(wavelengths, values) -> dict:
    return {"wavelengths": [float(w) for w in wavelengths], "values": [float(v) for v in values]}


def linear_resample(wl, values, target, zero: bool) -> np.ndarray:
    """colour's LinearInterpolator with the Constant extrapolator (0 outside if zero)."""
    kw = {"left": 0.0, "right": 0.0} if zero else {}
    return Extrapolator(LinearInterpolator(np.asarray(wl, float), np.asarray(values, float)),
                        method="Constant", **kw)(np.asarray(target, float))


def grid(start, end, step) -> np.ndarray:
    """The wavelengths of candela's Grid::new(start, end, step), computed the same way."""
    n = int(math.floor((end - start) / step + 1e-9)) + 1
    return start + step * np.arange(n, dtype=float)


def random_grid(rng, lo, hi, nmin=2, nmax=80) -> np.ndarray:
    """Strictly increasing random wavelengths in [lo, hi]: uniform or scattered."""
    while True:
        n = int(rng.integers(nmin, nmax + 1))
        if rng.random() < 0.3:
            a = rng.uniform(lo, hi - 1)
            w = np.linspace(a, rng.uniform(a + 1, hi), n)
        else:
            w = np.sort(rng.uniform(lo, hi, n))
        if np.all(np.diff(w) > 1e-6):
            return w


def colour_xyz_unnormalised(values: np.ndarray, observer: str) -> np.ndarray:
    """Sum x̄ S Δλ on the CMF grid with colour.

    colour 0.4.7's ``sd_to_XYZ_integration`` with an explicit ``k`` treats the result as
    a percentage and divides it by 100 (``as_percentage``), so k=1 gives Σ/100."""
    cmfs = CMFS[observer]
    return 100 * sd_to_XYZ_integration(values, cmfs, sd_ones(cmfs.shape), k=1, shape=cmfs.shape)


# ---------------------------------------------------------------------------------
# 1. Spectral integration and resampling
# ---------------------------------------------------------------------------------


@pytest.mark.parametrize("observer", ["2", "10"])
def test_cmf_tables_are_colours(ok, record, observer):
    """A unit triangle at each 1 nm wavelength returns x̄ȳz̄ there: the tables are
    bit-identical to colour's (exported from it), tolerance 0."""
    reqs = [{"op": "spectrum_xyz", "spectrum": spec([w - 1, w, w + 1], [0, 1, 0]), "observer": observer}
            for w in CMF_WL]
    check(record, f"CMF {observer} table", ok(reqs), CMFS[observer].values, rtol=0, atol=0)


@pytest.mark.parametrize("observer", ["2", "10"])
def test_spectrum_xyz_on_cmf_grid(ok, record, observer):
    """Random emission spectra on the 1 nm CMF grid: Σ x̄ S Δλ vs colour's integration
    (k=1, illuminant of ones). Tolerance RTOL/ATOL."""
    rng = rng_for(1 + int(observer))
    S = rng.uniform(0, 2, (1200, CMF_WL.size)) * rng.choice([1e-3, 1, 1e3], (1200, 1))
    S[:100] = np.where(rng.random((100, CMF_WL.size)) < 0.9, 0.0, S[:100])  # sparse lines
    reqs = [{"op": "spectrum_xyz", "spectrum": spec(CMF_WL, s), "observer": observer} for s in S]
    check(record, f"spectrum_xyz {observer}deg 1nm", ok(reqs), colour_xyz_unnormalised(S, observer))


@pytest.mark.parametrize("observer", ["2", "10"])
def test_spectrum_xyz_random_grids(ok, record, observer):
    """Random (non-uniform, partly outside 360..830) grids: candela resamples linearly
    with ZERO extrapolation onto the CMF grid; the reference does the same with colour's
    LinearInterpolator + Constant(0) extrapolator, then integrates. RTOL/ATOL."""
    rng = rng_for(10 + int(observer))
    reqs, resampled = [], []
    for _ in range(600):
        w = random_grid(rng, 300, 900)
        if w[-1] < 361 or w[0] > 829:
            continue
        v = rng.uniform(0, 3, w.size)
        reqs.append({"op": "spectrum_xyz", "spectrum": spec(w, v), "observer": observer})
        resampled.append(linear_resample(w, v, CMF_WL, zero=True))
    check(record, f"spectrum_xyz {observer}deg random grids", ok(reqs),
          colour_xyz_unnormalised(np.array(resampled), observer), inputs=reqs)


@pytest.mark.parametrize("observer", ["2", "10"])
def test_reflective_xyz_random(ok, record, observer):
    """Random reflectance and illuminant on independent random grids (340..850 nm):
    both resampled linearly with CONSTANT extrapolation on both sides; colour's
    integration with k=None normalises the perfect reflector to Y=100, candela to 1."""
    rng = rng_for(20 + int(observer))
    cmfs = CMFS[observer]
    reqs, R, S = [], [], []
    for _ in range(500):
        wr, wi = random_grid(rng, 340, 850), random_grid(rng, 340, 850)
        if min(wr[-1], wi[-1]) < 361 or max(wr[0], wi[0]) > 829:
            continue
        r, s = rng.uniform(0, 1, wr.size), rng.uniform(0.05, 2, wi.size)
        reqs.append({"op": "reflective_xyz", "reflectance": spec(wr, r), "illuminant": spec(wi, s),
                     "observer": observer})
        R.append(linear_resample(wr, r, CMF_WL, zero=False))
        S.append(linear_resample(wi, s, CMF_WL, zero=False))
    ref = np.array([sd_to_XYZ_integration(SpectralDistribution(r, CMF_WL), cmfs,
                                          SpectralDistribution(s, CMF_WL), shape=cmfs.shape) / 100
                    for r, s in zip(R, S)])
    check(record, f"reflective_xyz {observer}deg random", ok(reqs), ref, inputs=reqs)


STANDARD_ILLUMINANTS = ["A", "D50", "D55", "D65", "D75", "E"] + [f"FL{i}" for i in range(1, 13)]


@pytest.mark.parametrize("observer", ["2", "10"])
def test_reflective_xyz_standard_illuminants(ok, record, observer):
    """ColorChecker (Ohta) patches and random 5 nm reflectances under colour's tables
    of A, D50..D75, E, FL1..FL12, via colour.sd_to_XYZ(method='Integration').

    colour would align 5 nm data with its Sprague interpolator; to compare the
    integration (not the interpolator) both spectra are first resampled onto the CMF
    grid with colour's LinearInterpolator + Constant extrapolator, which is candela's
    documented convention. RTOL/ATOL."""
    rng = rng_for(30 + int(observer))
    cmfs = CMFS[observer]
    cc = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
    patches = [(sd.wavelengths, sd.values) for sd in cc.values()]
    w5 = np.arange(380, 781, 5.0)
    patches += [(w5, rng.uniform(0, 1, w5.size)) for _ in range(16)]
    reqs, ref = [], []
    for name in STANDARD_ILLUMINANTS:
        ill = colour.SDS_ILLUMINANTS[name]
        ill_lin = SpectralDistribution(linear_resample(ill.wavelengths, ill.values, CMF_WL, False), CMF_WL)
        for wr, r in patches:
            reqs.append({"op": "reflective_xyz", "reflectance": spec(wr, r),
                         "illuminant": spec(ill.wavelengths, ill.values), "observer": observer})
            sd = SpectralDistribution(linear_resample(wr, r, CMF_WL, False), CMF_WL)
            ref.append(colour.sd_to_XYZ(sd, cmfs, ill_lin, method="Integration", shape=cmfs.shape) / 100)
    check(record, f"reflective_xyz {observer}deg std illuminants", ok(reqs), np.array(ref), inputs=reqs)


def test_resample_linear(ok, record):
    """resample vs colour's LinearInterpolator + Constant extrapolator ('constant'), or
    Constant with left=right=0 ('zero'), on random non-uniform source grids and random
    target grids (same sample count as candela's Grid). RTOL/ATOL."""
    rng = rng_for(40)
    reqs, refs = [], []
    for i in range(1500):
        w = random_grid(rng, 250, 1000, nmin=1 if i % 50 == 0 else 2)
        v = rng.uniform(-1, 3, w.size) * 10 ** rng.uniform(-3, 3)
        start = rng.uniform(200, 700)
        end = start + rng.uniform(0, 500)
        step = rng.choice([1.0, 5.0, rng.uniform(0.2, 25)])
        ex = ["zero", "constant"][i % 2]
        reqs.append({"op": "resample", "spectrum": spec(w, v), "start": start, "end": end,
                     "step": step, "extrapolation": ex})
        g = grid(start, end, step)
        if w.size == 1:  # colour's interpolators need 2 points; one sample is a constant
            inside = np.isclose(g, w[0], rtol=0, atol=0)
            refs.append(np.where(inside | (ex == "constant"), v[0], 0.0))
        else:
            refs.append(linear_resample(w, v, g, zero=(ex == "zero")))
    res = ok(reqs)
    assert [len(r) for r in res] == [len(r) for r in refs], "sample counts differ"
    check(record, "resample", np.concatenate(res), np.concatenate(refs))


# ---------------------------------------------------------------------------------
# 2. Illuminants, daylight, black body
# ---------------------------------------------------------------------------------


def test_illuminant_a_formula(ok, record):
    """A on 300..830 @ 1 nm vs colour.sd_CIE_standard_illuminant_A (same CIE formula,
    c2 = 1.435e-2, T = 2848 K). RTOL/ATOL."""
    (a,) = ok([{"op": "illuminant", "name": "A"}])
    ref = sd_CIE_standard_illuminant_A(SpectralShape(300, 830, 1))
    np.testing.assert_array_equal(a["wavelengths"], ref.wavelengths)
    check(record, "illuminant A formula", a["values"], ref.values)


def test_illuminant_a_table(ok, record):
    """colour.SDS_ILLUMINANTS['A'] is the CIE table, printed to 6 significant figures:
    our formula values rounded to 6 significant figures must equal it exactly (a plain
    1e-6 relative comparison against a 6-figure table would be meaningless)."""
    (a,) = ok([{"op": "illuminant", "name": "A"}])
    table = colour.SDS_ILLUMINANTS["A"]
    ours = dict(zip(a["wavelengths"], a["values"]))
    rounded = np.array([float(f"{ours[w]:.6g}") for w in table.wavelengths])
    np.testing.assert_array_equal(rounded, table.values)
    check(record, "illuminant A vs 6-figure table", [ours[w] for w in table.wavelengths],
          table.values, rtol=5e-6, atol=0)  # half a unit in the 6th figure


@pytest.mark.parametrize("name", ["D50", "D55", "D65", "D75", "E"] + [f"F{i}" for i in range(1, 13)]
                         + ["FL2", "fl11"])
def test_tabulated_illuminants(ok, record, name):
    """Tabulated illuminants are colour's CIE tables: same grid, identical values
    (tolerance 0). E is 100 on candela's 1 nm CMF grid vs colour's 5 nm grid."""
    (r,) = ok([{"op": "illuminant", "name": name}])
    key = name.upper()
    key = "FL" + key.lstrip("FL") if key.startswith("F") else key
    table = colour.SDS_ILLUMINANTS[key]
    w = np.array(r["wavelengths"])
    v = np.array(r["values"])
    if key == "E":
        np.testing.assert_array_equal(w, CMF_WL)
        idx = np.searchsorted(w, table.wavelengths)
        check(record, "illuminant E", v[idx], table.values, rtol=0, atol=0)
    else:
        np.testing.assert_array_equal(w, table.wavelengths)
        check(record, f"illuminant {key}", v, table.values, rtol=0, atol=0)


def d_series_corrected(cct):
    return np.asarray(cct) * 1.4388 / 1.4380


def test_d_series_random(ok, record):
    """d_series(nominal) vs colour.sd_CIE_illuminant_D_series(CCT_to_xy_CIE_D(nominal *
    1.4388/1.4380)) (M1, M2 rounded to 3 decimals on both sides), 2000 random nominal
    CCTs in 4000..25000 K. RTOL/ATOL."""
    rng = rng_for(50)
    T = rng.uniform(4000, 25000, 2000)
    res = ok([{"op": "d_series", "cct": float(t)} for t in T])
    basis_wl = SDS_BASIS_FUNCTIONS_CIE_ILLUMINANT_D_SERIES["S0"].wavelengths
    for r in res:
        np.testing.assert_array_equal(r["wavelengths"], basis_wl)
    ref = [sd_CIE_illuminant_D_series(CCT_to_xy_CIE_D(t * 1.4388 / 1.4380)).values for t in T]
    check(record, "d_series", [r["values"] for r in res], ref, inputs=T)


def test_d_series_accepts_the_whole_nominal_range(batch):
    answers = batch([{"op": "d_series", "cct": 25000.0}, {"op": "illuminant", "name": "D250"},
                     {"op": "d_series", "cct": 24990.0}])
    assert all("ok" in a for a in answers), answers


def test_daylight_xy_random(ok, record):
    """daylight_xy vs colour.temperature.CCT_to_xy_CIE_D, 2000 random CCTs. RTOL/ATOL."""
    T = np.r_[rng_for(51).uniform(4000, 25000, 2000), 4000, 7000, 7000.000001, 25000]
    res = ok([{"op": "daylight_xy", "cct": float(t)} for t in T])
    check(record, "daylight_xy", res, CCT_to_xy_CIE_D(T), inputs=T)


def test_blackbody_random(ok, record):
    """Planck radiance W/(sr m² nm) on random grids and temperatures (1000 K..1e6 K)
    vs colour.colorimetry.planck_law(λ, T, c1, c2) * 1e-9 with the exact CODATA 2018
    c1 = 2πhc², c2 = hc/k (colour's defaults are c2 = 1.4388e-2 and truncated h, k,
    which differ from CODATA 2018 by up to 4e-4 relative here; see README).
    candela's literal constants are CODATA rounded to 10 digits, which moves values
    by < 1e-8 relative on these ranges. RTOL/ATOL."""
    rng = rng_for(52)
    reqs, refs = [], []
    for _ in range(800):
        T = float(np.exp(rng.uniform(np.log(1000), np.log(1e6))))
        start = rng.uniform(200, 700)
        end = start + rng.uniform(0, 800)
        step = float(rng.choice([1.0, 5.0, rng.uniform(0.5, 20)]))
        reqs.append({"op": "blackbody", "temperature": T, "start": start, "end": end, "step": step})
        refs.append(np.atleast_1d(planck_law(grid(start, end, step) * 1e-9, T, C1, C2)) * 1e-9)
    res = ok(reqs)
    assert [len(r) for r in res] == [len(r) for r in refs]
    check(record, "blackbody", np.concatenate(res), np.concatenate(refs))


@pytest.mark.parametrize("name,T", [("BB2856", 2856.0), ("6500K", 6500.0), ("bb1000", 1000.0)])
def test_blackbody_illuminant_names(ok, record, name, T):
    """BB<K> / <K>K illuminants are Planck spectra on 300..830 @ 1 nm: vs
    colour.sd_blackbody(T, shape, c1, c2) with CODATA 2018 constants. RTOL/ATOL."""
    (r,) = ok([{"op": "illuminant", "name": name}])
    ref = colour.sd_blackbody(T, SpectralShape(300, 830, 1), c1=C1, c2=C2)
    np.testing.assert_array_equal(r["wavelengths"], ref.wavelengths)
    check(record, f"illuminant {name}", r["values"], ref.values)


# ---------------------------------------------------------------------------------
# 3. Chromaticity coordinates, CIELAB, CIELUV, LCh
# ---------------------------------------------------------------------------------


def random_xyz(rng, n):
    """Random XYZ with Y spanning 1e-4..2 (dark colours exercise the linear L* segment)."""
    return rng.uniform(0.01, 1, (n, 3)) * np.exp(rng.uniform(np.log(1e-4), np.log(2), (n, 1)))


def random_whites(rng, n):
    """Random whites: chromaticity around the daylight/Planckian region, any Y."""
    xy = rng.uniform([0.25, 0.25], [0.48, 0.42], (n, 2))
    Yn = rng.uniform(0.2, 5, n)
    return xy, Yn, colour.xy_to_XYZ(xy) * Yn[:, None]


def test_xyz_xy_xyy_uv(ok, record):
    """xyz_to_xy, xyz_to_xyy, xyy_to_xyz, xy_to_uv_prime, xyz_to_uv_prime,
    xy_to_uv1960 vs colour.XYZ_to_xy, XYZ_to_xyY, xyY_to_XYZ, xy_to_Luv_uv,
    xy_to_UCS_uv (all RTOL/ATOL). Zero XYZ is excluded: candela maps it to (0, 0)
    where colour returns the D65 chromaticity (a documented convention, see README)."""
    rng = rng_for(60)
    X = random_xyz(rng, 4000)
    xyY = colour.XYZ_to_xyY(X)
    xy = xyY[:, :2]
    reqs = ([{"op": "xyz_to_xy", "xyz": list(x)} for x in X]
            + [{"op": "xyz_to_xyy", "xyz": list(x)} for x in X]
            + [{"op": "xyy_to_xyz", "xyy": list(x)} for x in xyY]
            + [{"op": "xy_to_uv_prime", "xy": list(x)} for x in xy]
            + [{"op": "xyz_to_uv_prime", "xyz": list(x)} for x in X]
            + [{"op": "xy_to_uv1960", "xy": list(x)} for x in xy])
    res = ok(reqs)
    n = len(X)
    parts = [res[i * n:(i + 1) * n] for i in range(6)]
    check(record, "xyz_to_xy", parts[0], colour.XYZ_to_xy(X), inputs=X)
    check(record, "xyz_to_xyy", parts[1], xyY, inputs=X)
    check(record, "xyy_to_xyz", parts[2], colour.xyY_to_XYZ(xyY), inputs=xyY)
    check(record, "xy_to_uv_prime", parts[3], colour.xy_to_Luv_uv(xy), inputs=xy)
    check(record, "xyz_to_uv_prime", parts[4], colour.xy_to_Luv_uv(xy), inputs=X)
    check(record, "xy_to_uv1960", parts[5], colour.xy_to_UCS_uv(xy), inputs=xy)


def test_lab_both_ways_random_whites(ok, record):
    """xyz_to_lab / lab_to_xyz with random whites of any luminance vs colour.XYZ_to_Lab /
    Lab_to_XYZ. colour takes the white as a chromaticity (Yn = 1), so its XYZ input is
    divided by Yn (and its XYZ output multiplied by Yn): L*a*b* depends only on X/Xn,
    Y/Yn, Z/Zn, so this is the same computation, not a loosening. RTOL/ATOL."""
    rng = rng_for(61)
    n = 4000
    X = random_xyz(rng, n)
    wxy, Yn, W = random_whites(rng, n)
    lab_in = np.c_[rng.uniform(0, 100, n), rng.uniform(-160, 160, (n, 2))]
    lab_in[:500, 0] = rng.uniform(0, 8, 500)  # the linear segment below L* = 8
    res = ok([{"op": "xyz_to_lab", "xyz": list(x), "white": list(w)} for x, w in zip(X, W)]
             + [{"op": "lab_to_xyz", "lab": list(l), "white": list(w)} for l, w in zip(lab_in, W)])
    check(record, "xyz_to_lab", res[:n], colour.XYZ_to_Lab(X / Yn[:, None], wxy), inputs=X)
    check(record, "lab_to_xyz", res[n:], colour.Lab_to_XYZ(lab_in, wxy) * Yn[:, None], inputs=lab_in)


def test_luv_both_ways_random_whites(ok, record):
    """xyz_to_luv / luv_to_xyz with random whites vs colour.XYZ_to_Luv / Luv_to_XYZ
    (same Yn scaling as the Lab test; colour's Luv_to_XYZ uses an algebraically
    different but equivalent formula). RTOL/ATOL."""
    rng = rng_for(62)
    n = 4000
    X = random_xyz(rng, n)
    wxy, Yn, W = random_whites(rng, n)
    luv_in = colour.XYZ_to_Luv(random_xyz(rng, n), wxy)
    res = ok([{"op": "xyz_to_luv", "xyz": list(x), "white": list(w)} for x, w in zip(X, W)]
             + [{"op": "luv_to_xyz", "luv": list(l), "white": list(w)} for l, w in zip(luv_in, W)])
    check(record, "xyz_to_luv", res[:n], colour.XYZ_to_Luv(X / Yn[:, None], wxy), inputs=X)
    check(record, "luv_to_xyz", res[n:], colour.Luv_to_XYZ(luv_in, wxy) * Yn[:, None], inputs=luv_in)


def test_lch(ok, record):
    """lab_to_lch vs colour.Lab_to_LCHab and Luv_to_LCHuv (hue in degrees 0..360),
    including the axes and the a* < 0, b* = ±0 cut. RTOL/ATOL."""
    rng = rng_for(63)
    lab = np.c_[rng.uniform(0, 100, 4000), rng.uniform(-150, 150, (4000, 2))]
    lab = np.r_[lab, [[50, 10, 0], [50, 0, 10], [50, -10, 0], [50, 0, -10], [50, -10, 1e-12]]]
    res = ok([{"op": "lab_to_lch", "lab": list(l)} for l in lab])
    check(record, "lab_to_lch", res, colour.Lab_to_LCHab(lab), inputs=lab)
    check(record, "lab_to_lch (Luv)", res, colour.Luv_to_LCHuv(lab), inputs=lab)


# ---------------------------------------------------------------------------------
# 4. CCT and Duv (Robertson 1968)
# ---------------------------------------------------------------------------------


def planckian_uv(T):
    """CIE 1960 uv of black bodies (CODATA 2018 Planck, CIE 1931 CMFs, Σ at 1 nm over
    360..830 nm): the locus candela measures Duv from."""
    T = np.atleast_1d(np.asarray(T, float))
    P = np.reshape(planck_law(CMF_WL * 1e-9, T, C1, C2), (CMF_WL.size, T.size)).T * 1e-9
    XYZ = P @ CMFS["2"].values
    return colour.xy_to_UCS_uv(colour.XYZ_to_xy(XYZ))


def near_locus_points(rng, n):
    """Points at a known perpendicular distance D (|D| < 0.03, + above = toward +v)
    from the Planckian locus at T (1700..20000 K, log-uniform)."""
    T = np.exp(rng.uniform(np.log(1700), np.log(20000), n))
    D = rng.uniform(-0.03, 0.03, n)
    uv0, uv1 = planckian_uv(T), planckian_uv(T * 1.0001)
    t = (uv1 - uv0) / np.linalg.norm(uv1 - uv0, axis=1)[:, None]
    normal = np.c_[-t[:, 1], t[:, 0]]
    normal *= np.sign(normal[:, 1])[:, None]  # pointing to larger v: "above" the locus
    uv = uv0 + D[:, None] * normal
    return T, D, colour.UCS_uv_to_xy(uv)


@pytest.fixture(scope="module")
def cct_data(ok):
    T, D, xy = near_locus_points(rng_for(70), 3000)
    res = np.array(ok([{"op": "cct", "xy": list(p)} for p in xy]))
    ref = uv_to_CCT_Robertson1968(colour.xy_to_UCS_uv(xy))
    return T, D, xy, res, ref


def test_cct_robertson_temperature(cct_data, record):
    """CCT vs colour.temperature.uv_to_CCT_Robertson1968 (the same isotemperature table
    and mired interpolation) for 3000 points near the locus. RTOL/ATOL. (colour 0.4.7's
    xy_to_CCT has no 'Robertson 1968' method; uv_to_CCT(method='Robertson 1968') is the
    same function as used here.)"""
    T, D, xy, res, ref = cct_data
    check(record, "cct T (Robertson)", res[:, 0], ref[:, 0], inputs=xy)
    np.testing.assert_allclose(colour.temperature.uv_to_CCT(colour.xy_to_UCS_uv(xy[:50]),
                                                            method="Robertson 1968"), ref[:50])


def test_cct_duv_sign_convention(ok):
    """Both sides report Duv > 0 above the locus (toward green, larger v) and < 0 below.
    colour's uv_to_CCT_Robertson1968 returns -D where D is measured along its +u
    isotemperature direction, which is the same 'positive above' convention."""
    T = np.array([2000.0, 2856.0, 4000.0, 6500.0, 10000.0, 18000.0])
    uv = planckian_uv(T)
    above = colour.UCS_uv_to_xy(uv + [0, 0.01])
    below = colour.UCS_uv_to_xy(uv - [0, 0.01])
    res = np.array(ok([{"op": "cct", "xy": list(p)} for p in np.r_[above, below]]))
    ref = uv_to_CCT_Robertson1968(colour.xy_to_UCS_uv(np.r_[above, below]))
    n = len(T)
    assert np.all(res[:n, 1] > 0) and np.all(res[n:, 1] < 0), res
    assert np.all(ref[:n, 1] > 0) and np.all(ref[n:, 1] < 0), ref


def test_cct_duv_is_distance_to_planckian(cct_data, record):
    """candela's Duv is the signed Euclidean uv distance from the exact Planckian point
    at the returned CCT (positive when v >= v_P). Reference: that distance computed
    with colour's planck_law (CODATA 2018) and CIE 1931 CMFs. RTOL/ATOL."""
    T, D, xy, res, ref = cct_data
    uv = colour.xy_to_UCS_uv(xy)
    p = planckian_uv(res[:, 0])
    d = np.hypot(*(uv - p).T) * np.where(uv[:, 1] >= p[:, 1], 1.0, -1.0)
    check(record, "cct Duv (exact distance)", res[:, 1], d, inputs=xy)


def test_cct_duv_vs_colour_robertson(cct_data, record):
    """Duv vs colour: a documented METHOD difference, not a bug, so a wider bound.
    colour measures Duv along the linearly interpolated isotemperature line from the
    interpolated table point (Robertson's 5-decimal uv, computed in 1968 with
    c2 = 1.4388e-2); candela measures from the exact Planckian point. Observed
    |difference| <= 1.04e-4 (0.6 % of a 0.017 Duv, e.g. xy (0.32196, 0.30050):
    -0.0172182 vs colour -0.0171148); candela is the closer of the two to the true
    perpendicular offset used to construct the points (max error ~5e-5 vs ~1e-4)."""
    T, D, xy, res, ref = cct_data
    diff = np.abs(res[:, 1] - ref[:, 1])
    record("cct Duv vs colour (method diff)", float(np.max(diff / np.abs(ref[:, 1]))), float(diff.max()),
           float(diff.max() / 1.5e-4), diff.size, 0.0, 1.5e-4)
    assert diff.max() <= 1.5e-4, diff.max()
    sure = np.abs(ref[:, 1]) > 2e-4
    assert np.all(np.sign(res[sure, 1]) == np.sign(ref[sure, 1]))
    assert np.max(np.abs(res[:, 1] - D)) < np.max(np.abs(ref[:, 1] - D))


# ---------------------------------------------------------------------------------
# 5. RGB spaces
# ---------------------------------------------------------------------------------


def derived_space(name):
    """colour's colourspace with matrices derived from primaries + whitepoint."""
    c = colour.RGB_COLOURSPACES[name].copy()
    c.use_derived_matrix_RGB_to_XYZ = True
    c.use_derived_matrix_XYZ_to_RGB = True
    return c


RADIANCE = colour.RGB_Colourspace("radiance", np.array([[0.640, 0.330], [0.290, 0.600], [0.150, 0.060]]),
                                  np.array([1 / 3, 1 / 3]), use_derived_matrix_RGB_to_XYZ=True,
                                  use_derived_matrix_XYZ_to_RGB=True)
XYZ_SPACE = colour.RGB_Colourspace("xyz", np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]),
                                   np.array([1 / 3, 1 / 3]), matrix_RGB_to_XYZ=np.identity(3),
                                   matrix_XYZ_to_RGB=np.identity(3))
REF_SPACES = {**{k: derived_space(v) for k, v in RGB_SPACES.items()}, "radiance": RADIANCE, "xyz": XYZ_SPACE}

# Published (rounded) matrices in colour 0.4.7 vs matrices derived from the primaries:
#   sRGB        RGB->XYZ max |diff| 3.9e-5, XYZ->RGB 3.7e-4 (IEC 61966-2-1, 4 decimals)
#   Adobe RGB   5.0e-6 (5 decimals)        ACES2065-1  4.8e-11 (10 decimals)
#   BT.2020, ACEScg, Display P3: colour derives them (difference 0).
# candela derives all of them from primaries and white, so it is compared to
# colour.normalised_primary_matrix; test_rgb_matrix_rounds_to_published checks that
# our matrices round to the published ones.
PUBLISHED_DECIMALS = {"srgb": 4, "adobe-rgb": 5, "aces2065-1": 10}


def test_rgb_to_xyz_matrices(ok, record):
    """rgb_to_xyz_matrix vs colour.normalised_primary_matrix(primaries, whitepoint) for
    the six standard spaces and Radiance's (CRT primaries, E white); 'sharp' vs the
    inverse of colour's Sharp CAT matrix; 'xyz' is the identity. RTOL/ATOL."""
    names = list(RGB_SPACES) + ["radiance", "sharp", "xyz"]
    res = dict(zip(names, ok([{"op": "rgb_to_xyz_matrix", "space": n} for n in names])))
    for n, cname in RGB_SPACES.items():
        cs = colour.RGB_COLOURSPACES[cname]
        check(record, f"matrix {n}", res[n], colour.normalised_primary_matrix(cs.primaries, cs.whitepoint))
    check(record, "matrix radiance", res["radiance"],
          colour.normalised_primary_matrix(RADIANCE.primaries, RADIANCE.whitepoint))
    check(record, "matrix sharp", res["sharp"],
          np.linalg.inv(colour.adaptation.CHROMATIC_ADAPTATION_TRANSFORMS["Sharp"]))
    check(record, "matrix xyz", res["xyz"], np.identity(3), rtol=0, atol=0)


@pytest.mark.parametrize("space", list(PUBLISHED_DECIMALS))
def test_rgb_matrix_rounds_to_published(ok, space):
    """Where colour ships a published (rounded) matrix, ours rounded to the same number
    of decimals equals it exactly (the difference is only the published rounding)."""
    (m,) = ok([{"op": "rgb_to_xyz_matrix", "space": space}])
    published = colour.RGB_COLOURSPACES[RGB_SPACES[space]].matrix_RGB_to_XYZ
    np.testing.assert_array_equal(np.round(np.array(m), PUBLISHED_DECIMALS[space]), published)


def test_rgb_xyz_both_ways(ok, record):
    """rgb_to_xyz / xyz_to_rgb vs colour.RGB_to_XYZ / XYZ_to_RGB (derived matrices, no
    CAT, no transfer function), 1000 random values per space incl. negatives and >1.
    RTOL/ATOL."""
    rng = rng_for(80)
    for s, cs in REF_SPACES.items():
        rgb = rng.uniform(-0.5, 2, (1000, 3))
        xyz = rng.uniform(-0.1, 1.5, (1000, 3))
        res = ok([{"op": "rgb_to_xyz", "space": s, "rgb": list(v)} for v in rgb]
                 + [{"op": "xyz_to_rgb", "space": s, "xyz": list(v)} for v in xyz])
        check(record, f"rgb_to_xyz {s}", res[:1000], colour.RGB_to_XYZ(rgb, cs), inputs=rgb)
        check(record, f"xyz_to_rgb {s}", res[1000:], colour.XYZ_to_RGB(xyz, cs), inputs=xyz)


def test_rgb_to_rgb_with_cats(ok, record):
    """rgb_to_rgb between random pairs of the six standard spaces, Radiance and XYZ,
    with every CAT or 'none', vs colour.RGB_to_RGB(..., chromatic_adaptation_transform)
    on colourspaces with derived matrices. 3000 cases. RTOL/ATOL."""
    rng = rng_for(81)
    names = list(REF_SPACES)
    cats = list(CATS) + ["none"]
    reqs, ref = [], []
    for i in range(3000):
        a, b = rng.choice(names, 2)
        cat = cats[i % len(cats)]
        rgb = rng.uniform(-0.2, 1.5, 3)
        reqs.append({"op": "rgb_to_rgb", "from": str(a), "to": str(b), "rgb": list(rgb), "cat": cat})
        ref.append(colour.RGB_to_RGB(rgb, REF_SPACES[a], REF_SPACES[b],
                                     chromatic_adaptation_transform=CATS.get(cat)))
    check(record, "rgb_to_rgb", ok(reqs), np.array(ref), inputs=reqs)


def test_rgb_to_rgb_sharp_space_preserves_luminance(ok, record):
    """rgb_to_rgb from/to 'sharp' (defined by the inverse Sharp CAT matrix) vs
    colour.RGB_to_RGB with a colourspace built from that same matrix. RTOL/ATOL."""
    M = colour.adaptation.CHROMATIC_ADAPTATION_TRANSFORMS["Sharp"]
    Minv = np.linalg.inv(M)
    sharp = colour.RGB_Colourspace("sharp", colour.XYZ_to_xy(Minv.T), colour.XYZ_to_xy(Minv @ np.ones(3)),
                                   matrix_RGB_to_XYZ=Minv, matrix_XYZ_to_RGB=M)
    rng = rng_for(82)
    reqs, ref = [], []
    for i in range(300):
        other = list(RGB_SPACES)[i % 6]
        cat = list(CATS)[i % 6]
        rgb = rng.uniform(0, 1, 3)
        for a, b, ca, cb in [("sharp", other, sharp, REF_SPACES[other]), (other, "sharp", REF_SPACES[other], sharp)]:
            reqs.append({"op": "rgb_to_rgb", "from": a, "to": b, "rgb": list(rgb), "cat": cat})
            ref.append(colour.RGB_to_RGB(rgb, ca, cb, chromatic_adaptation_transform=CATS[cat]))
    check(record, "rgb_to_rgb sharp", ok(reqs), np.array(ref), inputs=reqs)


# ---------------------------------------------------------------------------------
# 6. Chromatic adaptation
# ---------------------------------------------------------------------------------


@pytest.mark.parametrize("cat", list(CATS))
def test_chromatic_adaptation(ok, record, cat):
    """adapt vs colour.adaptation.chromatic_adaptation_VonKries(XYZ, XYZ_w, XYZ_wr,
    transform) with random colours and random source/destination whites of any Y
    (whites passed unnormalised to both). RTOL/ATOL."""
    rng = rng_for(90 + list(CATS).index(cat))
    n = 1000
    X = rng.uniform(-0.05, 1.5, (n, 3))
    _, _, W1 = random_whites(rng, n)
    _, _, W2 = random_whites(rng, n)
    W2[:20] = W1[:20]  # identity adaptations
    res = ok([{"op": "adapt", "cat": cat, "xyz": list(x), "from": list(a), "to": list(b)}
              for x, a, b in zip(X, W1, W2)])
    ref = colour.adaptation.chromatic_adaptation_VonKries(X, W1, W2, transform=CATS[cat])
    check(record, f"adapt {cat}", res, ref, inputs=list(zip(X, W1, W2)))


# ---------------------------------------------------------------------------------
# 7. Colour differences
# ---------------------------------------------------------------------------------

# Sharma, Wu & Dalal (2005), Table 1: all 34 CIEDE2000 test pairs (as shipped in
# colour's own test-suite, which skips pair 14 for a numpy arctan2 platform issue;
# candela is checked on all of them).
SHARMA_LAB1 = [
    [50.0000, 2.6772, -79.7751], [50.0000, 3.1571, -77.2803], [50.0000, 2.8361, -74.0200],
    [50.0000, -1.3802, -84.2814], [50.0000, -1.1848, -84.8006], [50.0000, -0.9009, -85.5211],
    [50.0000, 0.0000, 0.0000], [50.0000, -1.0000, 2.0000], [50.0000, 2.4900, -0.0010],
    [50.0000, 2.4900, -0.0010], [50.0000, 2.4900, -0.0010], [50.0000, 2.4900, -0.0010],
    [50.0000, -0.0010, 2.4900], [50.0000, -0.0010, 2.4900], [50.0000, -0.0010, 2.4900],
    [50.0000, 2.5000, 0.0000], [50.0000, 2.5000, 0.0000], [50.0000, 2.5000, 0.0000],
    [50.0000, 2.5000, 0.0000], [50.0000, 2.5000, 0.0000], [50.0000, 2.5000, 0.0000],
    [50.0000, 2.5000, 0.0000], [50.0000, 2.5000, 0.0000], [50.0000, 2.5000, 0.0000],
    [60.2574, -34.0099, 36.2677], [63.0109, -31.0961, -5.8663], [61.2901, 3.7196, -5.3901],
    [35.0831, -44.1164, 3.7933], [22.7233, 20.0904, -46.6940], [36.4612, 47.8580, 18.3852],
    [90.8027, -2.0831, 1.4410], [90.9257, -0.5406, -0.9208], [6.7747, -0.2908, -2.4247],
    [2.0776, 0.0795, -1.1350],
]
SHARMA_LAB2 = [
    [50.0000, 0.0000, -82.7485], [50.0000, 0.0000, -82.7485], [50.0000, 0.0000, -82.7485],
    [50.0000, 0.0000, -82.7485], [50.0000, 0.0000, -82.7485], [50.0000, 0.0000, -82.7485],
    [50.0000, -1.0000, 2.0000], [50.0000, 0.0000, 0.0000], [50.0000, -2.4900, 0.0009],
    [50.0000, -2.4900, 0.0010], [50.0000, -2.4900, 0.0011], [50.0000, -2.4900, 0.0012],
    [50.0000, 0.0009, -2.4900], [50.0000, 0.0010, -2.4900], [50.0000, 0.0011, -2.4900],
    [50.0000, 0.0000, -2.5000], [73.0000, 25.0000, -18.0000], [61.0000, -5.0000, 29.0000],
    [56.0000, -27.0000, -3.0000], [58.0000, 24.0000, 15.0000], [50.0000, 3.1736, 0.5854],
    [50.0000, 3.2972, 0.0000], [50.0000, 1.8634, 0.5757], [50.0000, 3.2592, 0.3350],
    [60.4626, -34.1751, 39.4387], [62.8187, -29.7946, -4.0864], [61.4292, 2.2480, -4.9620],
    [35.0232, -40.0716, 1.5901], [23.0331, 14.9730, -42.5619], [36.2715, 50.5065, 21.2231],
    [91.1528, -1.6435, 0.0447], [88.6381, -0.8985, -0.7239], [5.8714, -0.0985, -2.2286],
    [0.9033, -0.0636, -0.5514],
]
SHARMA_DE00 = [
    2.0425, 2.8615, 3.4412, 1.0000, 1.0000, 1.0000, 2.3669, 2.3669, 7.1792, 7.1792, 7.2195,
    7.2195, 4.8045, 4.8045, 4.7461, 4.3065, 27.1492, 22.8977, 31.9030, 19.4535, 1.0000,
    1.0000, 1.0000, 1.0000, 1.2644, 1.2630, 1.8731, 1.8645, 2.0373, 1.4146, 1.4441, 1.5381,
    0.6377, 0.9082,
]

DELTA_E = {
    "76": {"method": "CIE 1976"},
    "94": {"method": "CIE 1994"},
    "94-textiles": {"method": "CIE 1994", "textiles": True},
    "2000": {"method": "CIE 2000"},
}


def random_lab_pairs(rng, n):
    lab1 = np.c_[rng.uniform(0, 100, n), rng.uniform(-128, 128, (n, 2))]
    scale = rng.choice([0.05, 1.0, 5.0, 40.0], (n, 1))
    lab2 = lab1 + rng.normal(0, 1, (n, 3)) * scale
    # Neutral colours (a* = b* = 0 on one or both sides) and pairs across the hue cut.
    lab1[:100, 1:] = 0
    lab2[50:150, 1:] = 0
    lab1[200:300] = np.c_[rng.uniform(20, 80, 100), -rng.uniform(1, 50, 100), rng.normal(0, 0.5, 100)]
    lab2[200:300] = np.c_[lab1[200:300, 0], lab1[200:300, 1], -lab1[200:300, 2]]
    return np.r_[lab1, SHARMA_LAB1], np.r_[lab2, SHARMA_LAB2]


@pytest.mark.parametrize("formula", list(DELTA_E))
def test_delta_e_random(ok, record, formula):
    """delta_e vs colour.delta_E (methods 'CIE 1976', 'CIE 1994' [textiles], 'CIE 2000')
    on 5000 random pairs plus the Sharma pairs, both orders (CIE 1994 is asymmetric:
    weights use the reference lab1 chroma on both sides). RTOL/ATOL."""
    lab1, lab2 = random_lab_pairs(rng_for(100 + list(DELTA_E).index(formula)), 5000)
    a1, a2 = np.r_[lab1, lab2], np.r_[lab2, lab1]
    res = ok([{"op": "delta_e", "formula": formula, "lab1": list(p), "lab2": list(q)} for p, q in zip(a1, a2)])
    check(record, f"delta_e {formula}", res, colour.delta_E(a1, a2, **DELTA_E[formula]),
          inputs=list(zip(a1, a2)))


def test_delta_e_2000_sharma_table(ok, record):
    """CIEDE2000 on the 34 Sharma (2005) pairs, both orders, rounded to the table's
    4 decimals, equals the published values exactly."""
    a1, a2 = np.r_[SHARMA_LAB1, SHARMA_LAB2], np.r_[SHARMA_LAB2, SHARMA_LAB1]
    res = np.array(ok([{"op": "delta_e", "formula": "2000", "lab1": list(p), "lab2": list(q)}
                       for p, q in zip(a1, a2)]))
    np.testing.assert_array_equal(np.round(res, 4), np.r_[SHARMA_DE00, SHARMA_DE00])
    check(record, "delta_e 2000 Sharma table", res, np.r_[SHARMA_DE00, SHARMA_DE00], rtol=0, atol=5e-5)


# ---------------------------------------------------------------------------------
# 8. Transfer functions
# ---------------------------------------------------------------------------------


def signal_values(rng, lo=-0.2, hi=1.2):
    return np.r_[rng.uniform(lo, hi, 3000), np.exp(rng.uniform(np.log(1e-9), 0, 2000)), 0.0, 1.0]


def test_transfer_srgb(ok, record):
    """sRGB encode/decode vs colour.models.eotf_inverse_sRGB / eotf_sRGB, incl. negative
    values (both use the linear segment there). RTOL/ATOL.
    Convention note: the decode threshold is 0.04045 in candela (IEC 61966-2-1) and
    12.92 * 0.0031308 = 0.040449936 in colour; on that 6.4e-8-wide interval the two
    branches differ by <= 7.5e-7 relative (inside the tolerance), the points are
    included below."""
    x = np.r_[signal_values(rng_for(110)), 0.0031308, 0.04045, 0.0404499, 0.04044995]
    enc, dec = ok([{"op": "encode", "transfer": "srgb", "values": list(x)},
                   {"op": "decode", "transfer": "srgb", "values": list(x)}])
    check(record, "srgb encode", enc, colour.models.eotf_inverse_sRGB(x), inputs=x)
    check(record, "srgb decode", dec, colour.models.eotf_sRGB(x), inputs=x)


@pytest.mark.parametrize("gamma", [1.8, 2.2, 2.4, 563 / 256])
def test_transfer_gamma(ok, record, gamma):
    """gammaN encode (|x|^(1/N)) / decode (|x|^N), sign-preserving, vs
    colour.gamma_function(x, 1/N | N, 'Mirror'). RTOL/ATOL."""
    x = signal_values(rng_for(111), -1.5, 2.0)
    enc, dec = ok([{"op": "encode", "transfer": f"gamma{gamma!r}", "values": list(x)},
                   {"op": "decode", "transfer": f"gamma{gamma!r}", "values": list(x)}])
    check(record, f"gamma{gamma:.4g} encode", enc, colour.gamma_function(x, 1 / gamma, "Mirror"), inputs=x)
    check(record, f"gamma{gamma:.4g} decode", dec, colour.gamma_function(x, gamma, "Mirror"), inputs=x)


def test_transfer_pq(ok, record):
    """PQ encode (linear 1.0 = 10000 cd/m²) vs colour.models.eotf_inverse_ST2084(C * 10000,
    L_p=10000) and decode vs eotf_ST2084(N) / 10000, on 0..1 (log-spread down to 1e-9).
    Negative inputs are not compared: candela clamps them to 0 while colour's spow
    mirrors them (a convention; PQ has no negative light). RTOL/ATOL."""
    x = signal_values(rng_for(112), 0.0, 1.0)
    enc, dec = ok([{"op": "encode", "transfer": "pq", "values": list(x)},
                   {"op": "decode", "transfer": "pq", "values": list(x)}])
    check(record, "pq encode", enc, colour.models.eotf_inverse_ST2084(x * 10000, L_p=10000), inputs=x)
    check(record, "pq decode", dec, colour.models.eotf_ST2084(x, L_p=10000) / 10000, inputs=x)


def test_transfer_hlg(ok, record):
    """HLG encode/decode vs colour.models.oetf_BT2100_HLG / oetf_inverse_BT2100_HLG on
    0..1 incl. the 1/12 and 0.5 joints (negatives not compared: candela clamps, colour
    mirrors). RTOL/ATOL."""
    x = np.r_[signal_values(rng_for(113), 0.0, 1.0), 1 / 12, 0.5]
    enc, dec = ok([{"op": "encode", "transfer": "hlg", "values": list(x)},
                   {"op": "decode", "transfer": "hlg", "values": list(x)}])
    with np.errstate(invalid="ignore"):  # colour evaluates log() on the unused np.where branch
        ref_enc, ref_dec = colour.models.oetf_BT2100_HLG(x), colour.models.oetf_inverse_BT2100_HLG(x)
    check(record, "hlg encode", enc, ref_enc, inputs=x)
    check(record, "hlg decode", dec, ref_dec, inputs=x)


# ---------------------------------------------------------------------------------
# 9. Photometry
# ---------------------------------------------------------------------------------

PHOTOPIC = SDS_LEFS_PHOTOPIC["CIE 1924 Photopic Standard Observer"]  # 360..830 @ 1 nm
SCOTOPIC = SDS_LEFS_SCOTOPIC["CIE 1951 Scotopic Standard Observer"]  # 380..780 @ 1 nm


def photometry_cases(rng, lef, n):
    """Spectra on integer 1 nm sub-ranges of the LEF grid, and on coarse/non-uniform
    grids; each with its zero-padded/linearly resampled version on the LEF grid."""
    lo, hi = int(lef.wavelengths[0]), int(lef.wavelengths[-1])
    cases = []
    for i in range(n):
        if i % 3 == 2:
            w = random_grid(rng, lo - 20, hi + 20, nmin=2, nmax=60)
            if w[-1] < lo or w[0] > hi:
                continue
        else:
            a = int(rng.integers(lo, hi - 10))
            b = int(rng.integers(a + 6, hi + 1)) if i % 3 else hi
            a = lo if i % 3 == 0 else a
            w = np.arange(a, b + 1, 1.0)
        v = rng.uniform(0, 5, w.size)
        cases.append((w, v, linear_resample(w, v, lef.wavelengths, zero=True)))
    return cases


@pytest.mark.parametrize("kind", ["photopic", "scotopic"])
def test_luminous(ok, record, kind):
    """luminous (683 ∫ S V) / scotopic_luminous (1700 ∫ S V') vs colour.luminous_flux(sd,
    lef, K_m) with the CIE 1924 photopic / CIE 1951 scotopic LEFs.

    Convention matched in the setup: candela integrates by the trapezoid rule on the
    LEF's own 1 nm grid with S linearly interpolated and zero outside its range;
    colour integrates np.trapezoid on the sd's grid. The sd handed to colour is
    therefore S resampled onto the LEF grid (LinearInterpolator, 0 outside). For a
    spectrum on the full LEF grid the two coincide without any resampling (first third
    of the cases). RTOL/ATOL.

    Data note: candela's V(λ) is the CIE 1931 ȳ table; colour's CIE 1924 LEF differs
    from it at 8 wavelengths 819..829 nm by up to 8.4e-7 relative, which bounds the
    photopic difference (see test_luminous_with_ybar_lef for the exact check)."""
    lef, K, op = (PHOTOPIC, 683, "luminous") if kind == "photopic" else (SCOTOPIC, 1700, "scotopic_luminous")
    cases = photometry_cases(rng_for(120 + (kind == "scotopic")), lef, 900)
    res = ok([{"op": op, "spectrum": spec(w, v)} for w, v, _ in cases])
    ref = [colour.luminous_flux(SpectralDistribution(full, lef.wavelengths), lef, K) for _, _, full in cases]
    check(record, f"{op}", res, ref, inputs=[(w[0], w[-1], w.size) for w, _, _ in cases])


def test_luminous_with_ybar_lef(ok, record):
    """Same as the photopic case with colour's LEF replaced by the CIE 1931 ȳ (what
    candela uses as V(λ)): agreement to rounding. RTOL 1e-12."""
    ybar = SpectralDistribution(CMFS["2"].values[:, 1], CMF_WL)
    cases = photometry_cases(rng_for(122), ybar, 300)
    res = ok([{"op": "luminous", "spectrum": spec(w, v)} for w, v, _ in cases])
    ref = [colour.luminous_flux(SpectralDistribution(full, CMF_WL), ybar, 683) for _, _, full in cases]
    check(record, "luminous (ybar LEF)", res, ref, rtol=1e-12, atol=1e-12)


def test_luminous_edge_convention(ok, record):
    """Documents the one place the conventions differ. For a 1 nm spectrum on a
    sub-range [a, b] strictly inside 360..830, candela's 'zero outside' trapezoid on
    the LEF grid includes the two 1 nm ramps to zero, i.e. exactly
    colour.luminous_flux(sd on [a, b]) + 683 * (S(a)V(a) + S(b)V(b)) / 2 (equivalently
    the rectangle sum 683 Σ S V Δλ, the CIE 015 summation). Not a bug; the raw
    colour call on the sub-range differs by up to ~20 % for short spectra."""
    rng = rng_for(123)
    ybar = SpectralDistribution(CMFS["2"].values[:, 1], CMF_WL)
    reqs, ref = [], []
    for _ in range(200):
        a = int(rng.integers(361, 800))
        b = int(rng.integers(a + 6, 830))
        w = np.arange(a, b + 1, 1.0)
        v = rng.uniform(0, 5, w.size)
        reqs.append({"op": "luminous", "spectrum": spec(w, v)})
        V = ybar.values[(w - 360).astype(int)]
        raw = colour.luminous_flux(SpectralDistribution(v, w), ybar, 683)
        ref.append(raw + 683 * (v[0] * V[0] + v[-1] * V[-1]) / 2)
    check(record, "luminous sub-range edge convention", ok(reqs), ref, rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------------------
# 10. Error handling: batch protocol and CLI
# ---------------------------------------------------------------------------------

GOOD_SPEC = {"wavelengths": [400.0, 500.0, 600.0], "values": [1.0, 2.0, 1.0]}

BAD_REQUESTS = [
    # unknown names
    {"op": "no_such_op"},
    {"op": "illuminant", "name": "Q7"},
    {"op": "illuminant", "name": "F13"},
    {"op": "illuminant", "name": "F0"},
    {"op": "illuminant", "name": "FL"},
    {"op": "illuminant", "name": "D"},
    {"op": "illuminant", "name": "Dinf"},
    {"op": "illuminant", "name": "BB-5"},
    {"op": "illuminant", "name": "BBnan"},
    {"op": "illuminant", "name": ""},
    {"op": "rgb_to_xyz", "space": "no-such-space", "rgb": [1, 2, 3]},
    {"op": "rgb_to_rgb", "from": "srgb", "to": "bogus", "rgb": [1, 2, 3], "cat": "bradford"},
    {"op": "rgb_to_rgb", "from": "srgb", "to": "rec2020", "rgb": [1, 2, 3], "cat": "bogus"},
    {"op": "adapt", "cat": "bogus", "xyz": [1, 1, 1], "from": [1, 1, 1], "to": [1, 1, 1]},
    {"op": "delta_e", "formula": "1999", "lab1": [1, 2, 3], "lab2": [1, 2, 3]},
    {"op": "encode", "transfer": "bogus", "values": [0.5]},
    {"op": "encode", "transfer": "gamma0", "values": [0.5]},
    {"op": "decode", "transfer": "gamma-2.2", "values": [0.5]},
    {"op": "spectrum_xyz", "spectrum": GOOD_SPEC, "observer": "7"},
    {"op": "resample", "spectrum": GOOD_SPEC, "start": 400, "end": 500, "step": 1, "extrapolation": "linear"},
    # missing fields / wrong counts
    {},
    {"op": "xyz_to_xy"},
    {"op": "xyz_to_xy", "xyz": [1, 2]},
    {"op": "xyz_to_xy", "xyz": [1, 2, 3, 4]},
    {"op": "xy_to_uv_prime", "xy": [0.3]},
    {"op": "cct", "xy": [0.3, 0.3, 0.3]},
    {"op": "xyz_to_lab", "xyz": [1, 1, 1], "white": [1, 1]},
    {"op": "delta_e", "formula": "2000", "lab1": [1, 2, 3], "lab2": [1, 2]},
    {"op": "spectrum_xyz", "spectrum": {"wavelengths": [400, 500], "values": [1]}},
    {"op": "spectrum_xyz", "spectrum": {"wavelengths": [], "values": []}},
    {"op": "spectrum_xyz", "spectrum": {"wavelengths": [400, 500]}},
    {"op": "mgf_cspec", "min": 400, "max": 700, "values": [1]},
    # non-numbers where numbers are due
    {"op": 7},
    {"op": "xyz_to_xy", "xyz": [1, "2", 3]},
    {"op": "xyz_to_xy", "xyz": "1 2 3"},
    {"op": "xyz_to_xy", "xyz": [1, None, 3]},
    {"op": "encode", "transfer": "srgb", "values": [0.5, "x"]},
    {"op": "encode", "transfer": "srgb", "values": 0.5},
    {"op": "daylight_xy", "cct": "6500"},
    {"op": "blackbody", "temperature": None, "start": 400, "end": 500, "step": 1},
    {"op": "illuminant", "name": 65},
    {"op": "spectrum_xyz", "spectrum": {"wavelengths": [400, 500], "values": [1, "a"]}},
    {"op": "spectrum_xyz", "spectrum": [400, 500]},
    # bad wavelengths and grids, spectra outside the CMF range
    {"op": "spectrum_xyz", "spectrum": {"wavelengths": [-5, 400], "values": [1, 1]}},
    {"op": "spectrum_xyz", "spectrum": {"wavelengths": [0, 400], "values": [1, 1]}},
    {"op": "spectrum_xyz", "spectrum": {"wavelengths": [500, 400], "values": [1, 1]}},
    {"op": "spectrum_xyz", "spectrum": {"wavelengths": [400, 400], "values": [1, 1]}},
    {"op": "spectrum_xyz", "spectrum": {"wavelengths": [900, 1000], "values": [1, 1]}},
    {"op": "spectrum_xyz", "spectrum": {"wavelengths": [100, 200], "values": [1, 1]}, "observer": "10"},
    {"op": "reflective_xyz", "reflectance": GOOD_SPEC, "illuminant": {"wavelengths": [900, 1000], "values": [1, 1]}},
    {"op": "reflective_xyz", "reflectance": {"wavelengths": [10, 20], "values": [1, 1]}, "illuminant": GOOD_SPEC},
    {"op": "reflective_xyz", "reflectance": GOOD_SPEC, "illuminant": {"wavelengths": [400, 500], "values": [0, 0]}},
    {"op": "luminous", "spectrum": {"wavelengths": [-400, 500], "values": [1, 1]}},
    {"op": "resample", "spectrum": GOOD_SPEC, "start": 500, "end": 400, "step": 1, "extrapolation": "zero"},
    {"op": "resample", "spectrum": GOOD_SPEC, "start": 400, "end": 500, "step": 0, "extrapolation": "zero"},
    {"op": "resample", "spectrum": GOOD_SPEC, "start": -10, "end": 500, "step": 1, "extrapolation": "zero"},
    {"op": "resample", "spectrum": GOOD_SPEC, "start": 1, "end": 1e12, "step": 1e-3, "extrapolation": "zero"},
    {"op": "blackbody", "temperature": 5000, "start": 400, "end": 300, "step": 1},
    # out-of-domain values
    {"op": "blackbody", "temperature": -5, "start": 400, "end": 500, "step": 1},
    {"op": "blackbody", "temperature": 0, "start": 400, "end": 500, "step": 1},
    {"op": "d_series", "cct": 1000},
    {"op": "daylight_xy", "cct": 30000},
    {"op": "cct", "xy": [0.15, 0.06]},
    {"op": "cct", "xy": [0.7, 0.29]},
    {"op": "cct", "xy": [1.5, 0.0]},
    {"op": "adapt", "cat": "bradford", "xyz": [1, 1, 1], "from": [0, 0, 0], "to": [1, 1, 1]},
    {"op": "mgf_cxy", "x": 2, "y": 0.3},
    {"op": "mgf_cct", "temperature": 10},
]

# Lines that are not valid JSON (NaN and Infinity are not JSON; serde rejects them).
BAD_LINES = [
    '{"op":"xyz_to_xy","xyz":[NaN,1,1]}',
    '{"op":"xyz_to_xy","xyz":[Infinity,1,1]}',
    '{"op":"xyz_to_xy","xyz":[1e999,1,1]}',
    '{"op":"xyz_to_xy","xyz":[1,1,1]',
    "not json at all",
    "[1, 2, 3]",
    '"just a string"',
]


def run_raw(candela_bin, lines):
    proc = subprocess.run([str(candela_bin), "color", "batch"], input="\n".join(lines) + "\n",
                          capture_output=True, text=True, timeout=60)
    return proc


def test_batch_bad_requests_are_errors(batch):
    """Every malformed request answers {"error": message} (non-empty), in order, and
    the process carries on (the good request after them is answered)."""
    answers = batch(BAD_REQUESTS + [{"op": "xyz_to_xy", "xyz": [1, 1, 2]}])
    wrong = [(r, a) for r, a in zip(BAD_REQUESTS, answers) if not (isinstance(a.get("error"), str) and a["error"])]
    assert not wrong, f"{len(wrong)} bad requests not answered with an error: {wrong[:5]}"
    assert answers[-1] == {"ok": [0.25, 0.25]}


def test_batch_invalid_json_lines(candela_bin):
    """Invalid JSON lines (NaN, Infinity, overflow, truncated, non-objects) each get an
    error answer; no panic, exit 0, one answer per non-empty line."""
    lines = BAD_LINES + ['{"op":"xyz_to_xy","xyz":[1,1,2]}']
    proc = run_raw(candela_bin, lines)
    assert "panicked" not in proc.stderr, proc.stderr
    assert proc.returncode == 0, proc.stderr
    answers = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(answers) == len(lines)
    assert all(set(a) == {"error"} and a["error"] for a in answers[:-1]), answers
    assert answers[-1] == {"ok": [0.25, 0.25]}


def test_documented_conventions(ok):
    """Behaviours where candela deliberately differs from colour, pinned so a change is
    noticed: zero XYZ has chromaticity (0, 0) (colour returns D65's); PQ and HLG clamp
    negative light to 0 (colour mirrors the sign); a missing 'cat' means no adaptation."""
    xy, pq, hlg, srgb, same = ok([
        {"op": "xyz_to_xy", "xyz": [0, 0, 0]},
        {"op": "encode", "transfer": "pq", "values": [-0.5, 0.0]},
        {"op": "encode", "transfer": "hlg", "values": [-0.5, 0.0]},
        {"op": "rgb_to_rgb", "from": "srgb", "to": "acescg", "rgb": [0.2, 0.3, 0.4]},
        {"op": "rgb_to_rgb", "from": "srgb", "to": "acescg", "rgb": [0.2, 0.3, 0.4], "cat": "none"},
    ])
    assert xy == [0.0, 0.0]
    assert pq[0] == pq[1] and hlg[0] == hlg[1] == 0.0
    assert srgb == same


def test_luminous_outside_lef_range_is_zero_or_error(batch):
    """A spectrum entirely outside V(λ) (900..1000 nm): candela answers 0 lm, which is
    physically right; an error (as spectrum_xyz gives) would also be acceptable.
    What must not happen is a crash or a non-zero number."""
    answers = batch([{"op": op, "spectrum": {"wavelengths": [900, 1000], "values": [1, 1]}}
                     for op in ("luminous", "scotopic_luminous")])
    for a in answers:
        assert a.get("ok") == 0.0 or isinstance(a.get("error"), str), a


@pytest.mark.parametrize("cat", [5, ["bradford"]], ids=["number", "array"])
def test_batch_rgb_to_rgb_rejects_non_string_cat(batch, cat):
    (a,) = batch([{"op": "rgb_to_rgb", "from": "srgb", "to": "rec2020", "rgb": [0.1, 0.2, 0.3], "cat": cat}])
    assert "error" in a, a


def test_batch_resample_overflowing_grid_is_an_error(batch):
    (a,) = batch([{"op": "resample", "spectrum": GOOD_SPEC, "start": 1, "end": 1e300, "step": 1e-300,
                   "extrapolation": "zero"}])
    assert "error" in a, a


@pytest.mark.parametrize("req", [
    {"op": "xyz_to_lab", "xyz": [0.5, 0.5, 0.5], "white": [0, 0, 0]},
    {"op": "lab_to_xyz", "lab": [1e308, 1e308, 1e308], "white": [0.95, 1, 1.09]},
    {"op": "decode", "transfer": "gamma2.4", "values": [1e308]},
], ids=["lab-zero-white", "lab-overflow", "gamma-overflow"])
def test_batch_non_finite_results_are_errors(batch, req):
    (a,) = batch([req])
    assert "error" in a, a


B = ["color"]
BAD_CLI = {
    "convert unknown space": B + ["convert", "--from", "srgb", "--to", "nope", "1", "2", "3"],
    "convert two values": B + ["convert", "--from", "srgb", "--to", "xyz", "1", "2"],
    "convert four values": B + ["convert", "--from", "srgb", "--to", "xyz", "1", "2", "3", "4"],
    "convert NaN": B + ["convert", "--from", "srgb", "--to", "xyz", "1", "2", "NaN"],
    "convert inf": B + ["convert", "--from", "xyz", "--to", "lab", "inf", "1", "1"],
    "convert non-number": B + ["convert", "--from", "srgb", "--to", "xyz", "1", "x", "3"],
    "convert unknown cat": B + ["convert", "--from", "srgb", "--to", "rec2020", "--cat", "nope", "1", "1", "1"],
    "convert bad white": B + ["convert", "--from", "xyz", "--to", "lab", "--white", "0.3,abc", "1", "1", "1"],
    "convert white y=0": B + ["convert", "--from", "xyz", "--to", "lab", "--white", "0.3,0", "1", "1", "1"],
    "convert unknown white": B + ["convert", "--from", "xyz", "--to", "lab", "--white", "D1", "1", "1", "1"],
    "convert missing --to": B + ["convert", "--from", "srgb", "1", "1", "1"],
    "spectrum unknown illuminant": B + ["spectrum", "--illuminant", "Q9"],
    "spectrum no source": B + ["spectrum", "--to", "xy"],
    "spectrum two sources": B + ["spectrum", "--illuminant", "A", "--blackbody", "3000"],
    "spectrum bad --to": B + ["spectrum", "--illuminant", "A", "--to", "bogus"],
    "spectrum bad rgb space": B + ["spectrum", "--illuminant", "A", "--to", "rgb:nope"],
    "spectrum bad observer": B + ["spectrum", "--illuminant", "A", "--observer", "7"],
    "spectrum negative blackbody": B + ["spectrum", "--blackbody", "-5"],
    "spectrum NaN blackbody": B + ["spectrum", "--blackbody", "NaN"],
    "spectrum mgf cct too low": B + ["spectrum", "--cct", "10"],
    "spectrum missing file": B + ["spectrum", "--file", "/nonexistent/spectrum.csv"],
    "deltae unknown formula": B + ["deltae", "--formula", "1999", "1", "2", "3", "4", "5", "6"],
    "deltae five values": B + ["deltae", "1", "2", "3", "4", "5"],
    "deltae NaN": B + ["deltae", "1", "2", "3", "4", "5", "NaN"],
    "deltae non-number": B + ["deltae", "1", "2", "3", "4", "5", "x"],
}

BAD_CSV = {
    "csv text row": "wavelength,value\n400,1\n500,abc\n",
    "csv header only": "wavelength,value\n",
    "csv decreasing": "500,1\n400,2\n",
    "csv negative wavelength": "-400,1\n500,2\n",
    "csv outside CMF range": "900,1\n1000,1\n",
    "csv one column": "400\n500\n",
    "csv NaN value": "400,1\n500,nan\n",
}

CLI_PREFIXES = ("candela: error:", "error:")


def assert_clean_failure(proc, what):
    """Non-zero exit, nothing on stdout, no panic, and a single error message line:
    exactly one stderr line starts with 'candela: error:' (ours) or 'error:' (clap),
    and it is the first line. Other lines may only be indented details (anyhow's
    '  caused by: ...' chain, clap's list of missing arguments) or clap's
    'Usage:' / 'For more information' hint."""
    err = proc.stderr
    assert proc.returncode != 0, f"{what}: exit 0, stdout {proc.stdout!r}"
    assert proc.returncode != 101 and "panicked" not in err and "stack backtrace" not in err, f"{what}: {err}"
    assert proc.stdout == "", f"{what}: stdout {proc.stdout!r}"
    lines = [line for line in err.splitlines() if line.strip()]
    assert lines and lines[0].startswith(CLI_PREFIXES), f"{what}: stderr {err!r}"
    assert len(lines[0]) > len("candela: error: "), f"{what}: empty message"
    assert sum(line.startswith(CLI_PREFIXES) for line in lines) == 1, f"{what}: {err!r}"
    for line in lines[1:]:
        assert line.startswith((" ", "Usage:", "For more information")), f"{what}: {line!r}"


@pytest.mark.parametrize("what", list(BAD_CLI))
def test_cli_bad_input(candela_bin, what):
    proc = subprocess.run([str(candela_bin), *BAD_CLI[what]], capture_output=True, text=True, timeout=30)
    assert_clean_failure(proc, what)


@pytest.mark.parametrize("what", list(BAD_CSV))
def test_cli_bad_spectrum_file(candela_bin, tmp_path, what):
    path = tmp_path / "s.csv"
    path.write_text(BAD_CSV[what])
    proc = subprocess.run([str(candela_bin), "color", "spectrum", "--file", str(path), "--to", "xy"],
                          capture_output=True, text=True, timeout=30)
    assert_clean_failure(proc, what)


@pytest.mark.parametrize("args", [
    ["convert", "--from", "xyz", "--to", "lab", "--white", "0,0.3", "0.5", "0.5", "0.5"],
    ["convert", "--from", "lab", "--to", "xyz", "1e308", "1e308", "1e308"],
], ids=["white-x0", "overflow"])
def test_cli_convert_non_finite_result_fails(candela_bin, args):
    proc = subprocess.run([str(candela_bin), "color", *args], capture_output=True, text=True, timeout=30)
    assert_clean_failure(proc, " ".join(args))


def test_cli_closed_stdout_does_not_panic(candela_bin, tmp_path):
    path = tmp_path / "big.csv"
    w = np.arange(360, 830, 0.002)
    path.write_text("".join(f"{x:.3f},1\n" for x in w))  # ~4 MB of output, > pipe buffer
    proc = subprocess.Popen([str(candela_bin), "color", "spectrum", "--file", str(path), "--to", "samples"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert "panicked" not in err, err


def test_cli_good_input_agrees(candela_bin):
    """A few CLI happy paths agree with colour at the printed precision (6 decimals)."""
    def run(*args):
        proc = subprocess.run([str(candela_bin), "color", *args], capture_output=True, text=True, timeout=30)
        assert proc.returncode == 0 and proc.stderr == "", proc.stderr
        return np.array([float(t) for t in proc.stdout.split()])

    np.testing.assert_allclose(run("deltae", "--formula", "2000", "50", "2.6772", "-79.7751", "50", "0", "-82.7485"),
                               [colour.delta_E([50, 2.6772, -79.7751], [50, 0, -82.7485])], atol=5e-7)
    srgb = derived_space("sRGB")
    np.testing.assert_allclose(run("convert", "--from", "srgb", "--to", "xyz", "--encoded", "0.2", "0.4", "0.6"),
                               colour.RGB_to_XYZ([0.2, 0.4, 0.6], srgb, apply_cctf_decoding=True), atol=5e-7)
    np.testing.assert_allclose(run("convert", "--from", "xyz", "--to", "lab", "--white", "0.3127,0.3290",
                                   "0.2", "0.3", "0.4"),
                               colour.XYZ_to_Lab([0.2, 0.3, 0.4], [0.3127, 0.3290]), atol=5e-7)
