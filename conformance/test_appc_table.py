"""Seed App. C Table 1, small: the test room of bench/appc.py rendered at 32 x 32 pixels
and 64 samples in every case of the table (three lightings; naive and prefiltered; XYZ,
sRGB and Sharp RGB), each against candela's own spectral render of the same paths (the
spectral mode itself is checked against Mitsuba 3 in test_mitsuba.py and against
colour-science's integrals in test_spectral_direct.py).

What is asserted, from the seed's text and table:

* prefiltering makes direct light exact: with direct light alone (`--bounces 1`) and one
  lamp, the 98th percentile of CIE 1994 ΔE* is under 0.25;
* under one lamp, prefiltering beats the naive equal-energy colours in every space, at
  the median and at the 98th percentile, and brings the median under 0.6 (the seed's
  sRGB and Sharp medians are 0.4–0.6);
* averaged over the seven cases, the 98th percentiles order Sharp < sRGB < XYZ, as the
  seed's averages do (3.8, 12.5, 27.4);
* every cell is at most the seed's value plus a stated allowance: 3.0 at the 98th
  percentile (the gold sphere covers 18 % of this view and holds most of those pixels;
  the seed's view and sphere sizes are not given) and 1.5 at the median, 2.0 for the
  mixed lighting prefiltered for the fluorescent lamp (its tungsten light, interreflected
  off the red wall, is the error the seed also finds largest there). The median
  allowance is set by the naive Sharp renders (1.9 under tungsten against the seed's
  0.8): naive Sharp direct light on the red, blue and green walls under A is itself
  ΔE94 2.7–3.4 from the spectra (white = the lamp), so the seed's 0.8 implies a brighter
  L*a*b* white than the 99th percentile used here.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
import appc  # noqa: E402

SIZE, SPP = 32, 64


@pytest.fixture(scope="module")
def table(candela_bin, tmp_path_factory):
    appc.CANDELA = str(candela_bin)
    return appc.table(SIZE, SPP, tmp_path_factory.mktemp("appc"))


def cells(table, lights, method):
    for l, m, c in table["rows"]:
        if (l, m) == (lights, method):
            return dict(zip([f"{s} {q}" for s in appc.SPACES for q in (50, 98)], c))
    raise KeyError((lights, method))


def test_direct_light_is_exact_under_one_lamp(table):
    for lights, method, space, _, _, _, d50, d98 in table["notes"]:
        if lights != "both":
            assert d98 < 0.25, (lights, method, space, d50, d98)


@pytest.mark.parametrize("lights", ["tung", "fluor"])
def test_prefiltering_beats_naive_under_one_lamp(table, lights):
    naive, pre = cells(table, lights, "naive"), cells(table, lights, "prefilt")
    for key in naive:
        assert pre[key] < naive[key], (lights, key, pre[key], naive[key])
    for space in appc.SPACES:
        assert pre[f"{space} 50"] < 0.6, (lights, space, pre)


def test_average_98th_percentiles_order_sharp_srgb_xyz(table):
    avg = np.mean([c for _, _, c in table["rows"]], 0)
    xyz98, srgb98, sharp98 = avg[1], avg[3], avg[5]
    assert sharp98 < srgb98 < xyz98, avg


def test_every_cell_within_the_allowance_of_the_seed(table):
    for lights, method, got in table["rows"]:
        seed = appc.SEED_TABLE[(lights, method)]
        median_allowance = 2.0 if (lights, method) == ("both", "prefilt fluor") else 1.5
        for k, (g, s) in enumerate(zip(got, seed)):
            allowance = median_allowance if k % 2 == 0 else 3.0
            assert g <= s + allowance, (lights, method, appc.SPACES[k // 2],
                                        "50" if k % 2 == 0 else "98", g, s)


def test_auto_says_why(table):
    for lights, method, why in table["autos"]:
        assert " chosen: " in why and "sharp" in why and "srgb" in why, why
