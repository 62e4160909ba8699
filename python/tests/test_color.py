"""The vectorised colour functions against colour-science 0.4.7 at the tolerances of
conformance/test_color.py (|ours - colour| <= 1e-9 + 1e-6 |colour|), set up the same way
(1 nm grids, linear interpolation with constant extrapolation, derived matrices), and
against `candela color batch` exactly (the same library code); bad arrays raise."""

from __future__ import annotations

import json
import subprocess
import warnings

import numpy as np
import pytest

import candela

warnings.filterwarnings("ignore", module="colour")
colour = pytest.importorskip("colour")
from colour.algebra import Extrapolator, LinearInterpolator  # noqa: E402

RTOL, ATOL = 1e-6, 1e-9
CMFS = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
CMF_WL = CMFS.wavelengths


def close(ours, ref, rtol=RTOL, atol=ATOL):
    np.testing.assert_allclose(ours, ref, rtol=rtol, atol=atol)


def rng(k):
    return np.random.default_rng(20260423 + k)


def resample(wl, values, target):
    """colour's LinearInterpolator with the Constant extrapolator, along the last axis."""
    values = np.atleast_2d(values)
    return np.array([Extrapolator(LinearInterpolator(wl, v), method="Constant")(target) for v in values])


def test_reflectances_to_xyz_under_an_illuminant():
    r = rng(1)
    wl = np.arange(380.0, 781.0, 5.0)
    refl = r.uniform(0, 1, (300, wl.size))
    d65 = colour.SDS_ILLUMINANTS["D65"]
    ill_1nm = resample(d65.wavelengths, d65.values, CMF_WL)[0]
    ours = candela.spectra_to_xyz(refl, wl, illuminant=(d65.wavelengths.astype(float), d65.values.astype(float)))
    msds = colour.MultiSpectralDistributions(resample(wl, refl, CMF_WL).T, CMF_WL)
    ref = colour.colorimetry.msds_to_XYZ_integration(
        msds, CMFS, colour.SpectralDistribution(ill_1nm, CMF_WL), shape=CMFS.shape) / 100
    close(ours, ref)
    # A named illuminant gives the library's table (the same CIE D65 data).
    close(candela.spectra_to_xyz(refl, wl, illuminant="D65"), ref)


def test_emission_spectra_to_xyz():
    r = rng(2)
    s = r.uniform(0, 2, (200, CMF_WL.size))
    ours = candela.spectra_to_xyz(s, CMF_WL.astype(float))
    ref = 100 * colour.colorimetry.sd_to_XYZ_integration(
        s, CMFS, colour.colorimetry.sd_ones(CMFS.shape), k=1, shape=CMFS.shape)
    close(ours, ref)
    # Leading axes are kept.
    assert candela.spectra_to_xyz(s.reshape(20, 10, -1), CMF_WL.astype(float)).shape == (20, 10, 3)


def test_chromaticity_and_uniform_spaces():
    r = rng(3)
    xyz = r.uniform(0.01, 1.2, (1000, 3))
    white_xy = np.array([0.3127, 0.3290])
    white = colour.xy_to_XYZ(white_xy)
    close(candela.xyz_to_xy(xyz), colour.XYZ_to_xy(xyz))
    close(candela.xyz_to_xyy(xyz), colour.XYZ_to_xyY(xyz))
    close(candela.xyy_to_xyz(colour.XYZ_to_xyY(xyz)), xyz)
    close(candela.xyz_to_uv_prime(xyz), colour.xy_to_Luv_uv(colour.XYZ_to_xy(xyz)))
    xy = np.ascontiguousarray(colour.XYZ_to_xy(xyz))
    close(candela.xy_to_uv1960(xy), colour.xy_to_UCS_uv(xy))
    close(candela.xy_to_uv_prime(xy), colour.xy_to_Luv_uv(xy))
    close(candela.uv_prime_to_xy(candela.xy_to_uv_prime(xy)), xy)
    close(candela.uv1960_to_xy(candela.xy_to_uv1960(xy)), xy)
    lab = candela.xyz_to_lab(xyz, white)
    close(lab, colour.XYZ_to_Lab(xyz, white_xy))
    close(candela.lab_to_xyz(lab, white), xyz)
    close(candela.xyz_to_luv(xyz, white), colour.XYZ_to_Luv(xyz, white_xy))
    lch = candela.to_lch(lab)
    close(lch, colour.Lab_to_LCHab(lab))


@pytest.mark.parametrize("formula,kwargs", [
    ("76", {"method": "CIE 1976"}),
    ("94", {"method": "CIE 1994"}),
    ("94-textiles", {"method": "CIE 1994", "textiles": True}),
    ("2000", {"method": "CIE 2000"}),
])
def test_delta_e(formula, kwargs):
    r = rng(4)
    lab1 = np.c_[r.uniform(0, 100, 3000), r.uniform(-100, 100, (3000, 2))]
    lab2 = lab1 + r.normal(0, 5, lab1.shape)
    close(candela.delta_e(lab1, lab2, formula), colour.delta_E(lab1, lab2, **kwargs))
    if formula == "2000":
        np.testing.assert_array_equal(candela.ciede2000(lab1, lab2), candela.delta_e(lab1, lab2, "2000"))
    if formula == "76":
        np.testing.assert_array_equal(candela.cie76(lab1, lab2), candela.delta_e(lab1, lab2, "76"))


def test_cct_robertson_and_planckian():
    from colour.temperature import uv_to_CCT_Robertson1968

    t = np.exp(rng(5).uniform(np.log(1700), np.log(20000), 500))
    xy = candela.planckian_xy(t)
    assert xy.shape == (500, 2)
    ours = candela.cct_robertson(xy)
    ref = uv_to_CCT_Robertson1968(colour.xy_to_UCS_uv(xy))
    close(ours[:, 0], ref[:, 0])
    # Points on the locus: CCT is the temperature within Robertson's interpolation
    # error (under 0.1 %), Duv 0.
    close(ours[:, 0], t, rtol=1e-3)
    assert np.all(np.abs(ours[:, 1]) < 1e-4)


@pytest.mark.parametrize("cat,name", [("bradford", "Bradford"), ("cat02", "CAT02"), ("vonkries", "Von Kries"),
                                      ("xyz", "XYZ Scaling"), ("cat16", "CAT16")])
def test_chromatic_adaptation(cat, name):
    r = rng(6)
    xyz = r.uniform(0.01, 1, (500, 3))
    w1 = colour.xy_to_XYZ([0.44757, 0.40745])
    w2 = colour.xy_to_XYZ([0.3127, 0.3290])
    ref = colour.adaptation.chromatic_adaptation_VonKries(xyz, w1, w2, transform=name)
    close(candela.adapt(xyz, w1, w2, cat), ref)
    close(candela.adaptation_matrix(cat, w1, w2), colour.adaptation.matrix_chromatic_adaptation_VonKries(w1, w2, name))


@pytest.mark.parametrize("space,name", [("srgb", "sRGB"), ("rec2020", "ITU-R BT.2020"), ("acescg", "ACEScg"),
                                        ("display-p3", "Display P3"), ("adobe-rgb", "Adobe RGB (1998)")])
def test_rgb_spaces(space, name):
    cs = colour.RGB_COLOURSPACES[name]
    npm = colour.normalised_primary_matrix(cs.primaries, cs.whitepoint)
    rgb = rng(7).uniform(-0.1, 1.2, (500, 3))
    close(candela.rgb_to_xyz_matrix(space), npm)
    close(candela.rgb_to_xyz(rgb, space), rgb @ npm.T)
    close(candela.xyz_to_rgb(rgb @ npm.T, space), rgb)
    # Between spaces with Bradford adaptation of the whites.
    dst = colour.RGB_COLOURSPACES["ACES2065-1"]
    dst_npm = colour.normalised_primary_matrix(dst.primaries, dst.whitepoint)
    adapt = colour.adaptation.matrix_chromatic_adaptation_VonKries(
        colour.xy_to_XYZ(cs.whitepoint), colour.xy_to_XYZ(dst.whitepoint), "Bradford")
    ref = rgb @ (np.linalg.inv(dst_npm) @ adapt @ npm).T
    close(candela.rgb_to_rgb(rgb, space, "aces2065-1", "bradford"), ref)


def test_transfer_functions():
    v = np.linspace(0, 1, 1001)
    close(candela.transfer_encode(v, "srgb"), colour.cctf_encoding(v, "sRGB"))
    close(candela.transfer_decode(colour.cctf_encoding(v, "sRGB"), "srgb"), v)


def test_prefiltered_reflectances_are_balanced_rgb():
    """Seed App. C Eq. 2 for Sharp RGB: diag(1/RGB_w) M_S XYZ, XYZ under the dominant
    illuminant (white Y = 1)."""
    wl = np.arange(380.0, 781.0, 10.0)
    refl = rng(8).uniform(0, 1, (50, wl.size))
    a = colour.SDS_ILLUMINANTS["A"]
    ill = (a.wavelengths.astype(float), a.values.astype(float))
    xyz = candela.spectra_to_xyz(refl, wl, illuminant=ill)
    # Sharp RGB: the Sharp adaptation transform's cone space (Süsstrunk et al.).
    m = colour.adaptation.CAT_SHARP
    white = candela.spectra_to_xyz(np.ones((1, wl.size)), wl, illuminant=ill)[0]
    ref = (xyz @ m.T) / (m @ white)
    close(candela.prefilter_reflectances(refl, wl, space="sharp", illuminant=ill), ref)


def test_agrees_exactly_with_the_cli(candela_bin):
    """The same numbers as the library behind `candela color batch`. Inputs are
    multiples of 2^-6 (exact decimals of at most 10 digits), so that the JSON parsing sees
    exactly the binary values the arrays hold."""
    r = rng(9)
    q = lambda a: np.round(a * 64) / 64  # noqa: E731
    lab1 = q(np.c_[r.uniform(0, 100, 50), r.uniform(-80, 80, (50, 2))])
    lab2 = q(lab1 + r.normal(0, 3, lab1.shape))
    xy = q(candela.planckian_xy(np.linspace(2000, 15000, 50)) + r.normal(0, 0.003, (50, 2)))
    reqs = [{"op": "delta_e", "formula": "2000", "lab1": list(p), "lab2": list(q)} for p, q in zip(lab1, lab2)]
    reqs += [{"op": "cct", "xy": list(p)} for p in xy]
    out = subprocess.run([str(candela_bin), "color", "batch"], input="\n".join(map(json.dumps, reqs)),
                         capture_output=True, text=True, check=True).stdout.splitlines()
    answers = [json.loads(line)["ok"] for line in out]
    np.testing.assert_array_equal(candela.delta_e(lab1, lab2, "2000"), np.array(answers[:50], dtype=float))
    cli_cct = np.array([a if not isinstance(a, dict) else [a["cct"], a["duv"]] for a in answers[50:]], dtype=float)
    np.testing.assert_array_equal(candela.cct_robertson(xy), cli_cct)


def test_bad_arrays():
    with pytest.raises(TypeError, match="float64"):
        candela.xyz_to_xy(np.ones((4, 3), np.float32))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3\)"):
        candela.xyz_to_xy(np.ones((4, 2)))
    with pytest.raises(ValueError, match="C-contiguous"):
        candela.xyz_to_xy(np.ones((4, 6))[:, ::2])
    bad = np.ones((4, 3))
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"\[2, 1\] is NaN"):
        candela.xyz_to_lab(bad, [0.95, 1, 1.09])
    with pytest.raises(ValueError, match="white"):
        candela.xyz_to_lab(np.ones((4, 3)), [0.95, 1])
    with pytest.raises(candela.CandelaError, match="Delta E formula"):
        candela.delta_e(np.ones((2, 3)), np.ones((2, 3)), "1999")
    with pytest.raises(ValueError, match="same"):
        candela.delta_e(np.ones((2, 3)), np.ones((3, 3)))
    with pytest.raises(candela.CandelaError, match="row 1"):
        candela.cct_robertson(np.array([[0.3127, 0.329], [0.1, 0.8]]))
    with pytest.raises(candela.CandelaError):
        candela.spectra_to_xyz(np.ones((2, 3)), np.array([500.0, 400.0, 600.0]))
    with pytest.raises(candela.CandelaError, match="illuminant"):
        candela.spectra_to_xyz(np.ones((2, 3)), np.array([400.0, 500.0, 600.0]), illuminant="D99x")
    # Lists are taken as float64 arrays.
    close(candela.xyz_to_xy([[0.2, 0.3, 0.5]]), [[0.2, 0.3]])
