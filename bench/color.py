"""Spectral-to-XYZ throughput: candela-color vs colour-science, same data, same run.

N random reflectance spectra on the 1 nm 360..830 nm CMF grid under CIE D65 are
converted to XYZ (Eq. 1, white Y = 1) by
  * colour-science, vectorised: colour.msds_to_XYZ(array, method="Integration"),
  * colour-science, per spectrum: colour.sd_to_XYZ on SpectralDistribution objects
    (a sample of the spectra, scaled to N),
  * candela-color: TristimulusWeights::apply_many (examples/spectra_to_xyz.rs).
Only the conversion is timed (best of REPEATS); results are checked to agree.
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

best = float("inf")
for _ in range(REPEATS):
    clear_caches()
    t = time.perf_counter()
    X_ref = colour.msds_to_XYZ(R, cmfs, ill, method="Integration", shape=shape) / 100.0
    best = min(best, time.perf_counter() - t)
colour_vec = N / best

sample = min(N, 300)
t = time.perf_counter()
for i in range(sample):
    colour.sd_to_XYZ(colour.SpectralDistribution(R[i], wl), cmfs, ill, method="Integration")
colour_loop = sample / (time.perf_counter() - t)

ours, X = run_candela(R)

err = np.max(np.abs(X - X_ref) / np.maximum(np.abs(X_ref), 1e-12))
print(f"A. spectra on the CMF grid: {N} x {wl.size} samples (1 nm), D65, best of {REPEATS}")
print(f"   max relative difference candela vs colour-science: {err:.2e}")
print(f"   colour-science vectorised (msds_to_XYZ): {colour_vec:12.0f} spectra/s")
print(f"   colour-science per spectrum (sd_to_XYZ): {colour_loop:12.0f} spectra/s")
print(f"   candela-color apply_many ({os.cpu_count()} cpus):  {ours:12.0f} spectra/s")
print(f"   ratio vs colour-science vectorised: {ours / colour_vec:.1f}x (target >= 20x)")
print(f"   ratio vs colour-science per spectrum: {ours / colour_loop:.0f}x")
failed = err > 1e-9

# B. Measured data as it usually comes: 5 nm from 380 to 780 nm. colour-science's own
# pipeline interpolates to the 1 nm CMF grid (msds_to_XYZ on a MultiSpectralDistributions,
# Sprague interpolation); candela folds linear interpolation into the weights. The
# check compares against colour-science integrating our linearly interpolated data.
wl5 = np.arange(380, 781, 5.0)
R5 = rng.random((N, wl5.size))
# colour-science needs about a millisecond per spectrum on this path: time a subset.
sample5 = min(N, 2000)
msds = colour.MultiSpectralDistributions(R5[:sample5].T, wl5)
best5 = float("inf")
for _ in range(2):
    clear_caches()
    t = time.perf_counter()
    colour.msds_to_XYZ(msds, cmfs, ill, method="Integration")
    best5 = min(best5, time.perf_counter() - t)
colour5 = sample5 / best5
R5_lin = np.array([np.interp(wl, wl5, r) for r in R5])
X5_ref = colour.msds_to_XYZ(R5_lin, cmfs, ill, method="Integration", shape=shape) / 100.0
ours5, X5 = run_candela(R5, ("380", "5", str(wl5.size)))
err5 = np.max(np.abs(X5 - X5_ref) / np.maximum(np.abs(X5_ref), 1e-12))
print(f"B. measured 5 nm spectra: {N} x {wl5.size} samples (380..780 nm), D65")
print(f"   max relative difference vs colour-science on the same linear interpolation: {err5:.2e}")
print(f"   colour-science msds_to_XYZ (interpolates to 1 nm, {sample5} spectra, caches cleared): {colour5:10.0f} spectra/s")
print(f"   candela-color folded weights:                      {ours5:12.0f} spectra/s")
print(f"   ratio vs colour-science: {ours5 / colour5:.1f}x (target >= 20x)")
failed = failed or err5 > 1e-9
if failed:
    sys.exit("results disagree")
