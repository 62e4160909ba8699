"""Spectral-to-XYZ throughput: candela-color vs colour-science, same data, same run.

N random reflectance spectra on the 1 nm 360..830 nm CMF grid under CIE D65 are
converted to XYZ (Eq. 1, white Y = 1) by
  * colour-science, vectorised: colour.msds_to_XYZ(array, method="Integration"),
  * colour-science, per spectrum: colour.sd_to_XYZ on SpectralDistribution objects
    (the first 300 spectra),
  * candela-color: TristimulusWeights::apply_many (examples/spectra_to_xyz.rs).
Only the conversion is timed, best of REPEATS on every side; the results of the timed
calls are the ones checked to agree.
Usage: python bench/color.py CANDELA_EXAMPLE [N] [REPEATS]
"""

import os
import subprocess
import sys
import tempfile
import time
import warnings

warnings.filterwarnings("ignore")

import numpy as np  # noqa: E402
import colour  # noqa: E402

example = sys.argv[1]
N = int(sys.argv[2]) if len(sys.argv) > 2 else 50000
REPEATS = int(sys.argv[3]) if len(sys.argv) > 3 else 5

shape = colour.SpectralShape(360, 830, 1)
cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
# D65 on the CMF grid, linearly interpolated with constant extrapolation (the same
# array goes to both sides, so neither side's interpolation matters).
d65 = colour.SDS_ILLUMINANTS["D65"]
wl = np.arange(360, 831, 1.0)
ill_values = np.interp(wl, d65.wavelengths, d65.values)
ill = colour.SpectralDistribution(ill_values, wl)

rng = np.random.default_rng(20261214)
R = rng.random((N, wl.size))



def run_candela(spectra, extra_args=()):
    """Time candela on `spectra` (rows) under D65; returns (spectra/s, XYZ rows)."""
    with tempfile.TemporaryDirectory() as d:
        fs, fi, fo = (os.path.join(d, n) for n in ("spectra.f64", "ill.f64", "xyz.f64"))
        spectra.astype("<f8").tofile(fs)
        ill_values.astype("<f8").tofile(fi)
        out = subprocess.run([example, fs, fi, fo, str(REPEATS), *extra_args],
                             check=True, capture_output=True, text=True)
        count, seconds = out.stdout.split()
        return int(count) / float(seconds), np.fromfile(fo, dtype="<f8").reshape(len(spectra), 3)


# colour-science memoises interpolations; clear its caches before every timed call so
# each timing is a real conversion, not a cache hit.
clear_caches = colour.utilities.CACHE_REGISTRY.clear_all_caches

THREADS = os.cpu_count()


def timed_best(fn):
    """(best wall seconds of REPEATS calls, the last result)."""
    best, out = float("inf"), None
    for _ in range(REPEATS):
        clear_caches()
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def ratios(ours, theirs):
    """Wall ratio, and per core: colour-science runs on one core (numpy's integration is
    not threaded), candela on THREADS."""
    return f"{ours / theirs:.1f}x wall, {ours / theirs / THREADS:.1f}x per core"


def worst_rel(a, b):
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-12)))


print(f"both sides: the same spectra, illuminant and grid; best of {REPEATS} runs each; "
      f"colour-science {colour.__version__} single-threaded, candela on {THREADS} threads")
t_vec, X_ref = timed_best(
    lambda: colour.msds_to_XYZ(R, cmfs, ill, method="Integration", shape=shape) / 100.0)
colour_vec = N / t_vec

sample = min(N, 300)
t_loop, X_loop = timed_best(lambda: np.array([
    colour.sd_to_XYZ(colour.SpectralDistribution(R[i], wl), cmfs, ill, method="Integration")
    for i in range(sample)]) / 100.0)
colour_loop = sample / t_loop

ours, X = run_candela(R)

err = worst_rel(X, X_ref)
err_loop = worst_rel(X[:sample], X_loop)
print(f"A. spectra on the CMF grid: {N} x {wl.size} samples (1 nm), D65")
print(f"   max relative difference vs colour-science: vectorised {err:.2e}, per spectrum {err_loop:.2e}")
print(f"   colour-science vectorised (msds_to_XYZ, {N} spectra): {colour_vec:12.0f} spectra/s")
print(f"   colour-science per spectrum (sd_to_XYZ, {sample} spectra): {colour_loop:12.0f} spectra/s")
print(f"   candela-color apply_many ({N} spectra):              {ours:12.0f} spectra/s")
print(f"   ratio vs colour-science vectorised: {ratios(ours, colour_vec)} (target >= 20x wall)")
print(f"   ratio vs colour-science per spectrum: {ratios(ours, colour_loop)}")
failed = err > 1e-9 or err_loop > 1e-9

# B. Measured data as it usually comes: 5 nm from 380 to 780 nm, linearly interpolated
# to the 1 nm CMF grid with constant extrapolation on both sides: colour-science aligns
# a MultiSpectralDistributions with its LinearInterpolator and integrates; candela folds
# the same interpolation into its weights. The timed colour-science call is the one
# compared. colour-science needs about a millisecond per spectrum on this path, so both
# sides convert the same smaller set.
wl5 = np.arange(380, 781, 5.0)
N5 = min(N, 5000)
R5 = rng.random((N5, wl5.size))


def colour_5nm():
    m = colour.MultiSpectralDistributions(R5.T, wl5)
    m = m.align(shape, interpolator=colour.LinearInterpolator,
                extrapolator_kwargs={"method": "Constant", "left": None, "right": None})
    return colour.msds_to_XYZ(m.values.T, cmfs, ill, method="Integration", shape=shape) / 100.0


t5, X5_ref = timed_best(colour_5nm)
colour5 = N5 / t5
ours5, X5 = run_candela(R5, ("380", "5", str(wl5.size)))
err5 = worst_rel(X5, X5_ref)
print(f"B. measured 5 nm spectra: {N5} x {wl5.size} samples (380..780 nm), D65, linear interpolation")
print(f"   max relative difference vs colour-science: {err5:.2e}")
print(f"   colour-science align(LinearInterpolator) + msds_to_XYZ: {colour5:10.0f} spectra/s")
print(f"   candela-color folded weights:                          {ours5:10.0f} spectra/s")
print(f"   ratio vs colour-science: {ratios(ours5, colour5)} (target >= 20x wall)")
failed = failed or err5 > 1e-9
if failed:
    sys.exit("results disagree")
