"""Export the CIE and ColorChecker tables that candela-color ships.

The numbers are public standard data (CIE 015:2004, CIE S 014, CIE 1951
scotopic V'(lambda), N. Ohta's ColorChecker reflectances); colour-science
(https://www.colour-science.org) is used here only as a convenient,
checked source of those tables. Re-run with
`python tools/export_color_data.py crates/candela-color/data` to regenerate.
"""

import sys
from pathlib import Path

import colour

OUT = Path(sys.argv[1] if len(sys.argv) > 1 else "crates/candela-color/data")


def fmt(v):
    return repr(float(v))


def write_table(name, source, columns, wavelengths, rows):
    path = OUT / name
    with path.open("w") as f:
        f.write(f"# {source}\n")
        f.write(f"# exported from colour-science {colour.__version__}\n")
        f.write("wavelength_nm," + ",".join(columns) + "\n")
        for i, wl in enumerate(wavelengths):
            f.write(fmt(wl) + "," + ",".join(fmt(r[i]) for r in rows) + "\n")
    print("wrote", path)


def cmfs(key, name, source):
    c = colour.MSDS_CMFS[key]
    write_table(name, source, ["x_bar", "y_bar", "z_bar"], c.wavelengths,
                [c.values[:, 0], c.values[:, 1], c.values[:, 2]])


cmfs("CIE 1931 2 Degree Standard Observer", "cie1931_2deg.csv",
     "CIE 1931 2-degree standard observer colour matching functions, CIE 015:2004 Table T.4 (1 nm)")
cmfs("CIE 1964 10 Degree Standard Observer", "cie1964_10deg.csv",
     "CIE 1964 10-degree standard observer colour matching functions, CIE 015:2004 Table T.5 (1 nm)")

v = colour.SDS_LEFS["CIE 1951 Scotopic Standard Observer"]
write_table("cie1951_scotopic.csv", "CIE 1951 scotopic luminous efficiency function V'(lambda), CIE 015:2004 (1 nm)",
            ["v_prime"], v.wavelengths, [v.values])

b = colour.colorimetry.SDS_BASIS_FUNCTIONS_CIE_ILLUMINANT_D_SERIES
write_table("cie_daylight_basis.csv", "CIE daylight basis functions S0, S1, S2, CIE 015:2004 Table T.2 (5 nm)",
            ["S0", "S1", "S2"], b["S0"].wavelengths, [b["S0"].values, b["S1"].values, b["S2"].values])

ill = colour.SDS_ILLUMINANTS
d = ["D50", "D55", "D65", "D75"]
write_table("cie_d_illuminants.csv", "CIE standard illuminant D65 and illuminants D50, D55, D75, CIE 015:2004 Table T.1 (5 nm)",
            d, ill["D65"].wavelengths, [ill[k].values for k in d])

f = [f"FL{i}" for i in range(1, 13)]
write_table("cie_f_illuminants.csv", "CIE fluorescent illuminants F1-F12, CIE 015:2004 Table T.6 (5 nm)",
            [k.replace("FL", "F") for k in f], ill["FL1"].wavelengths, [ill[k].values for k in f])

cc = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
names = list(cc.keys())
write_table("colorchecker_ohta.csv",
            "Macbeth ColorChecker spectral reflectances (24 patches, 380-780 nm at 5 nm), "
            "N. Ohta, The Basis of Color Reproduction Engineering (1997)",
            [n.replace(" ", "_") for n in names], cc[names[0]].wavelengths, [cc[n].values for n in names])
