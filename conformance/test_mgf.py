"""MGF entity reduction against Radiance's mgfilt (pyradiance wheel).

Both sides reduce a corpus of MGF files to faces; a small evaluator here resolves vertex
contexts and applies `xf` transforms (the wheel's mgfilt keeps `xf` entities unapplied, so
its output is transformed here; ours applies them itself when `xf` is not kept). Faces must
be the same, in the same order, with vertices within 1e-6.
"""

import math
import random
import subprocess

import numpy as np
import pytest

TOL = 1e-6


def xf_matrix(args):
    m = np.eye(4)
    i = 0
    while i < len(args):
        a = args[i]
        op = np.eye(4)
        if a == "-t":
            op[:3, 3] = [float(x) for x in args[i + 1:i + 4]]
            i += 4
        elif a in ("-rx", "-ry", "-rz"):
            th = math.radians(float(args[i + 1]))
            c, s = math.cos(th), math.sin(th)
            ax = "xyz".index(a[2])
            p, q = [(1, 2), (2, 0), (0, 1)][ax]
            op[p, p], op[p, q], op[q, p], op[q, q] = c, -s, s, c
            i += 2
        elif a == "-s":
            op[:3, :3] *= float(args[i + 1])
            i += 2
        elif a in ("-mx", "-my", "-mz"):
            op["xyz".index(a[2]), "xyz".index(a[2])] = -1
            i += 1
        else:
            raise ValueError(f"evaluator does not handle xf {a}")
        m = op @ m
    return m


def faces_of(text):
    """World-space faces of MGF text with only v, p, n, f, xf (and ignorable context lines)."""
    verts, cur = {}, None
    stack = [np.eye(4)]
    faces = []
    for line in text.splitlines():
        t = line.split()
        if not t or t[0].startswith("#"):
            continue
        k = t[0]
        if k == "v":
            if len(t) == 2:
                cur = t[1]
            else:
                verts[t[1]] = list(verts[t[3]]) if len(t) == 4 else [np.zeros(3), np.zeros(3)]
                cur = t[1]
        elif k == "p":
            verts[cur][0] = np.array([float(x) for x in t[1:4]])
        elif k == "n":
            verts[cur][1] = np.array([float(x) for x in t[1:4]])
        elif k == "xf":
            if len(t) == 1:
                stack.pop()
            else:
                stack.append(stack[-1] @ xf_matrix(t[1:]))
        elif k == "f":
            m = stack[-1]
            pts = [m[:3, :3] @ verts[n][0] + m[:3, 3] for n in t[1:]]
            if np.linalg.det(m[:3, :3]) < 0:
                pts.reverse()
            faces.append(np.array(pts))
        elif k in ("o", "m", "c", "cxy", "rd", "ed", "sides"):
            continue
        else:
            raise ValueError(f"unexpected entity {k} in reduced output")
    return faces


def run(cmd):
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, f"{cmd}: {p.stderr}"
    return p.stdout


def compare(candela_bin, radiance_bin, path, ours_keep="f,v,p"):
    ref = faces_of(run([radiance_bin / "mgfilt", "f,v,p,xf", path]))
    got = faces_of(run([candela_bin, "mgf", "filter", ours_keep, path]))
    assert len(got) == len(ref), f"{len(got)} faces vs mgfilt {len(ref)}"
    for i, (a, b) in enumerate(zip(got, ref)):
        assert a.shape == b.shape, f"face {i}: {a.shape} vs {b.shape}"
        assert np.max(np.abs(a - b)) <= TOL, f"face {i}: {a} vs {b}"
    return len(ref)


CENTER = "v c =\n\tp 0.1 -0.2 0.3\n\tn 0.2 0.3 0.9\nv t =\n\tp 1 2 3\n"
SQUARE = "".join(f"v q{i} =\n\tp {x} {y} 0\n" for i, (x, y) in enumerate([(0, 0), (1, 0), (1, 1), (0, 1)]))
HOLE = "".join(f"v h{i} =\n\tp {x} {y} 0\n" for i, (x, y) in enumerate([(.2, .2), (.4, .2), (.3, .4)]))

CASES = {
    "sph": CENTER + "sph c 1.5\n",
    "cyl": CENTER + "cyl c 0.5 t\n",
    "cone": CENTER + "cone c 1 t 0.25\n",
    "cone_apex": CENTER + "cone c 0 t 0.7\n",
    "cone_apex_swapped": CENTER + "cone c 0.7 t 0\n",
    "cone_inward": CENTER + "cone c -1 t -0.5\n",
    "ring_disc": CENTER + "ring c 0 2\n",
    "ring_open": CENTER + "ring c 0.5 2\n",
    "torus": CENTER + "torus c 0.5 2\n",
    "torus_inward": CENTER + "torus c -0.5 -2\n",
    "prism": SQUARE + "prism q0 q1 q2 q3 0.75\n",
    "prism_normals": SQUARE + "v q0\n\tn 0 0 1\nprism q0 q1 q2 q3 -0.5\n",
    "face": SQUARE + "f q0 q1 q2 q3\n",
    "face_holes": SQUARE + HOLE + "fh q0 q1 q2 q3 - h0 h2 h1\n",
    "contexts": SQUARE + "v q4 = q2\n\tp 2 2 0\nf q0 q1 q4\nv q4 =\nf q0 q1 q4\n",
    "xf_nested": CENTER + "xf -t 1 0 0 -rz 30\nsph c 1\nxf -s 2 -rx 45\ncyl c 0.5 t\nxf\nxf\n",
    "xf_mirror": SQUARE + "xf -mx -ry 20\nf q0 q1 q2 q3\nprism q0 q1 q2 q3 1\nxf\n",
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_reduction_matches_mgfilt(candela_bin, radiance_bin, tmp_path, name):
    path = tmp_path / f"{name}.mgf"
    path.write_text(CASES[name])
    assert compare(candela_bin, radiance_bin, path) > 0


def random_scene(seed):
    rnd = random.Random(seed)
    out = []
    for i in range(12):
        x, y, z = (rnd.uniform(-5, 5) for _ in range(3))
        nx, ny, nz = (rnd.uniform(-1, 1) for _ in range(3))
        out.append(f"v a{i} =\n\tp {x:.6f} {y:.6f} {z:.6f}\n\tn {nx:.6f} {ny:.6f} {nz:.6f}\n")
        out.append(f"v b{i} =\n\tp {x + rnd.uniform(.5, 2):.6f} {y:.6f} {z + rnd.uniform(.5, 2):.6f}\n")
        if rnd.random() < 0.3:
            out.append(f"xf -t {rnd.uniform(-3, 3):.4f} 0 1 -rz {rnd.uniform(0, 360):.3f} -s {rnd.uniform(.5, 2):.3f}\n")
            close = True
        else:
            close = False
        kind = rnd.choice(["sph", "cyl", "cone", "ring", "torus"])
        r1, r2 = sorted([rnd.uniform(.1, 1), rnd.uniform(1.1, 2)])
        line = {
            "sph": f"sph a{i} {r2:.5f}",
            "cyl": f"cyl a{i} {r1:.5f} b{i}",
            "cone": f"cone a{i} {r1:.5f} b{i} {r2:.5f}",
            "ring": f"ring a{i} {r1:.5f} {r2:.5f}",
            "torus": f"torus a{i} {r1:.5f} {r2:.5f}",
        }[kind]
        out.append(line + "\n")
        if close:
            out.append("xf\n")
    return "".join(out)


@pytest.mark.parametrize("seed", range(8))
def test_random_scenes_match_mgfilt(candela_bin, radiance_bin, tmp_path, seed):
    path = tmp_path / f"r{seed}.mgf"
    path.write_text(random_scene(seed))
    assert compare(candela_bin, radiance_bin, path) > 0


# MGF text as other tools write it: tabs and runs of blanks between words, a comment
# whose trailing backslash continues it over the next line (which is then comment too),
# continued entity lines, vertices re-defined after use and by reference.
FOREIGN = (SQUARE
           + "# exported by another tool \\\nf q0 q1 q2\n"
           + "f\tq0  q1\t\tq2 \\\n   q3\n"
           + "#\tempty continued comment \\\n\\\nf q3 q2 q1\n"
           + "v q2 =\n\tp 2 2 0\nf q0 q1 q2\n"
           + "v q1 = q3\nf q0 q1 q2\n"
           + "v q1 =\n\tp 5 5 5\n\tn 0 0 1\nf q0 q1 q2\n")


def test_text_written_elsewhere_matches_mgfilt(candela_bin, radiance_bin, tmp_path):
    path = tmp_path / "foreign.mgf"
    path.write_text(FOREIGN)
    assert compare(candela_bin, radiance_bin, path) == 4


def test_crlf_text_reads_as_its_lf_form(candela_bin, radiance_bin, tmp_path):
    """CRLF line ends, continuations included. Radiance's parser only joins a line whose
    backslash comes right before the LF, so on CRLF text it keeps a continued comment's
    next line and passes a continued face's backslash on as a vertex name; we read CRLF
    text as the same text with LF ends (what its writer meant), checked against
    mgfilt on the LF form."""
    lf, crlf = tmp_path / "lf.mgf", tmp_path / "crlf.mgf"
    lf.write_text(FOREIGN)
    crlf.write_bytes(FOREIGN.replace("\n", "\r\n").encode())
    ref = faces_of(run([radiance_bin / "mgfilt", "f,v,p,xf", lf]))
    got = faces_of(run([candela_bin, "mgf", "filter", "f,v,p", crlf]))
    assert len(got) == len(ref) == 4
    for a, b in zip(got, ref):
        assert a.shape == b.shape and np.max(np.abs(a - b)) <= TOL


def test_passthrough_with_xf_matches_mgfilt(candela_bin, radiance_bin, tmp_path):
    """Keeping xf (no transforms applied) must give mgfilt's faces too."""
    path = tmp_path / "x.mgf"
    path.write_text(CASES["xf_nested"])
    assert compare(candela_bin, radiance_bin, path, ours_keep="f,v,p,xf") > 0


COLORS = (
    "c r =\n\tcxy .6 .3\nc g =\n\tcxy .3 .6\nc mx =\n\tcmix 1 r 2 g\n"
    "c s =\n\tcspec 400 700 1 2 3 4 5 4 3\nc w =\n\tcct 5000\nc t =\n\tcct 2700\n"
    "c m2 =\n\tcmix 1 s 2 w\nc m3 =\n\tcmix .3 t .7 s\n"
)


def chromaticities(text):
    out = {}
    name = None
    for line in text.splitlines():
        t = line.split()
        if t[:1] == ["c"] and len(t) >= 2:
            name = t[1]
        elif t[:1] == ["cxy"]:
            out[name] = (float(t[1]), float(t[2]))
    return out


def test_colors_reduce_to_cxy_like_mgfilt(candela_bin, radiance_bin, tmp_path):
    """cct, cspec and cmix (of xy colours, of spectral colours) reduced to cxy: xy within
    1e-4 plus the 4-decimal rounding both sides print."""
    path = tmp_path / "colors.mgf"
    path.write_text(COLORS)
    ref = chromaticities(run([radiance_bin / "mgfilt", "c,cxy", path]))
    got = chromaticities(run([candela_bin, "mgf", "filter", "c,cxy", path]))
    assert set(got) == set(ref) == {"r", "g", "mx", "s", "w", "t", "m2", "m3"}
    for k in ref:
        assert abs(got[k][0] - ref[k][0]) <= 1.5e-4 and abs(got[k][1] - ref[k][1]) <= 1.5e-4, (k, got[k], ref[k])


@pytest.mark.xfail(reason="cmix of an xy-defined with a spectral colour: candela-color's spectrum "
                          "for an xy colour is not the parser library's (c_ccvt) one", strict=True)
def test_cmix_of_xy_and_spectral_like_mgfilt(candela_bin, radiance_bin, tmp_path):
    path = tmp_path / "mixed.mgf"
    path.write_text("c r =\n\tcxy .6 .3\nc s =\n\tcspec 400 700 1 2 3 4 5 4 3\nc m =\n\tcmix 1 r 2 s\n")
    ref = chromaticities(run([radiance_bin / "mgfilt", "c,cxy", path]))["m"]
    got = chromaticities(run([candela_bin, "mgf", "filter", "c,cxy", path]))["m"]
    assert abs(got[0] - ref[0]) <= 1.5e-4 and abs(got[1] - ref[1]) <= 1.5e-4, (got, ref)
