"""Writes the two computed IES LM-63-2002 files used by the render scenes.

  crates/candela-cli/src/demo_scene/troffer.ies   recessed parabolic troffer, 0.6 x 1.2 m
  conformance/render_scenes/spot.ies              narrow round spot, 20 deg FWHM

Both distributions are made up (smooth, plausible shapes), normalised to a luminaire flux
(trapezoid integration over the tabulated angles): troffer 2100 lm (70 % of 3000 lamp lumens),
spot 800 lm. Run from the repository root: python conformance/render_scenes/make_ies.py
"""
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def smooth(a, b, x):
    t = np.clip((x - a) / (b - a), 0, 1)
    return t * t * (3 - 2 * t)


def flux_quadrant(I, V, H):
    """Lumens of a type C table over 0..90 deg horizontal with quadrant symmetry."""
    v, h = np.radians(V), np.radians(H)
    per_h = np.trapezoid(I * np.sin(v)[None, :], v, axis=1)
    return 4 * np.trapezoid(per_h, h)


def fmt(vals, per=10):
    return "\n".join(" ".join(f"{x:.1f}" for x in vals[i:i + per]) for i in range(0, len(vals), per))


def troffer():
    V = np.arange(0, 91, 5.0)
    H = np.array([0, 22.5, 45, 67.5, 90])
    g = np.radians(V)
    along = np.cos(g) ** 1.0 * (1 - smooth(60, 85, V))    # 0-180 plane, along the lamps
    across = np.cos(g) ** 1.4 * (1 - smooth(50, 70, V))   # 90-270 plane, louvre cut-off
    I = np.array([np.cos(np.radians(h)) ** 2 * along + np.sin(np.radians(h)) ** 2 * across for h in H])
    I *= 0.70 * 3000 / flux_quadrant(I, V, H)
    head = f"""IESNA:LM-63-2002
[TEST] CANDELA-PT-0612-0001 (computed distribution, not a measurement)
[TESTLAB] Candela project
[ISSUEDATE] 2026-12-14
[MANUFAC] Candela
[LUMCAT] CDL-PT-0612-3L
[LUMINAIRE] Recessed parabolic louvre troffer, 0.6 m x 1.2 m, specular louvre
[LAMP] Linear LED module, 3000 lm total (one lamp entry)
[BALLAST] Electronic
[DISTRIBUTION] Direct, quadrant symmetric
[OTHER] Luminaire efficiency 70 % (2100 lm out of 3000 lm lamp lumens)
[OTHER] Luminous opening 0.6 m wide (90-270 deg plane) x 1.2 m long (0-180 deg plane), metres
[MORE] Written for the Candela demo office; plausible, not of any real product
TILT=NONE
1 3000 1 {len(V)} {len(H)} 1 2 0.6 1.2 0
1.0 1.0 28
"""
    body = fmt(V) + "\n" + fmt(H) + "\n" + "\n".join(fmt(r) for r in I) + "\n"
    (ROOT / "crates/candela-cli/src/demo_scene/troffer.ies").write_text(head + body)
    return I[0, 0], flux_quadrant(I, V, H)


def spot():
    V = np.arange(0, 90.1, 2.5)
    I = np.exp(-np.log(2) * (V / 10.0) ** 2) + 0.002 * np.cos(np.radians(V))
    I[V >= 88] = 0
    v = np.radians(V)
    I *= 800 / (2 * np.pi * np.trapezoid(I * np.sin(v), v))
    head = f"""IESNA:LM-63-2002
[TEST] CANDELA-SP-20-0001 (computed distribution, not a measurement)
[TESTLAB] Candela project
[ISSUEDATE] 2026-12-14
[MANUFAC] Candela
[LUMCAT] CDL-SP-20
[LUMINAIRE] Narrow-beam spot, 20 deg beam (FWHM), 0.1 m round opening
[LAMP] LED module, 1000 lm
[OTHER] Luminaire efficiency 80 % (800 lm out), rotationally symmetric
TILT=NONE
1 1000 1 {len(V)} 1 1 2 -0.1 -0.1 0
1.0 1.0 12
"""
    body = fmt(V) + "\n0\n" + fmt(I) + "\n"
    (ROOT / "conformance/render_scenes/spot.ies").write_text(head + body)
    return I[0], 2 * np.pi * np.trapezoid(I * np.sin(v), v)


if __name__ == "__main__":
    print("troffer: I(0) = %.1f cd, %.0f lm" % troffer())
    print("spot:    I(0) = %.1f cd, %.0f lm" % spot())
