#!/usr/bin/env bash
# Fill fuzz/corpus/<target>/ with seed inputs: the valid files in the repository (IES and
# EULUMDAT corpus, MGF scenes, rendered reference pictures), every encoding Candela's own
# writers produce from a small test picture, and, when the conformance venv is there,
# files from independent encoders (fuzz/make_seeds.py). The corpora are not in git.
#
#   cargo build --release      # the candela binary converts the test picture
#   fuzz/seeds.sh              # from anywhere in the repository
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
corpus="$root/fuzz/corpus"
candela="${CANDELA:-$root/target/release/candela}"
python="${PYTHON:-$root/.venv/bin/python}"
[ -x "$python" ] || python=python3

mkdir -p "$corpus"
put() { # put TARGET FILE...: copy files into a target's corpus, named by content
    local t=$1
    shift
    mkdir -p "$corpus/$t"
    for f in "$@"; do
        cp "$f" "$corpus/$t/$(sha1sum "$f" | cut -c1-16)-$(basename "$f")"
    done
}

cd "$root"
# Text formats: the files in the repository.
mapfile -t mgf < <(git ls-files '*.mgf' '*.inc')
put parse_mgf "${mgf[@]}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# Small scenes that between them use every entity.
cat >"$tmp/colours.mgf" <<'EOF'
#?MGF 1.1
c warm =
	cct 2856
c red =
	cxy .64 .33
c leaf =
	cspec 400 700 .05 .1 .4 .2 .1
c mix =
	cmix 2 red 1 leaf
m paint =
	c mix
	sides 1
	rd .5
	rs .04 .1
	td .1
	ts .05 .02
	ir 1.52 0
m lamp =
	c warm
	ed 1000
EOF
cat >"$tmp/shapes.mgf" <<'EOF'
v a =
	p 0 0 0
	n 0 0 1
v b =
	p 1 0 0
v c =
	p 1 1 0
v d =
	p 0 1 0
v top =
	p 0 0 2
f a b c d
fh a b c d - a c d
prism a b c .5
sph a .25
cyl a .1 top
cone a .2 top .05
ring a .1 .3
torus a .2 .5
EOF
cat >"$tmp/contexts.mgf" <<'EOF'
o room
xf -t 1 2 3 -rx 30 -ry 15 -rz 5 -s 2 -mx
v p0 =
	p 0 0 0
xf -a 3 -t 1 0 0 -a 2 -t 0 1 0
sph p0 .1
xf
o lamp
ies fitting.ies -m .5 -rz 90 -t 0 0 2.7
i missing.mgf -t 0 0 1
o
xf
o
EOF
put parse_mgf "$tmp/colours.mgf" "$tmp/shapes.mgf" "$tmp/contexts.mgf"
mapfile -t ies < <(git ls-files '*.ies')
put parse_ies "${ies[@]}"
mapfile -t ldt < <(git ls-files '*.ldt')
put parse_eulumdat "${ldt[@]}"

printf 'a.jpg 1/30\nb.jpg 0.125\n# comment\nc.jpg 5e-1\n' >"$tmp/list.txt"
printf 'img_0.png 30\nimg_1.png 8\nimg_2.png 2 # 1/t\n' >"$tmp/inverse.txt"
put parse_exposure_list "$tmp/list.txt" "$tmp/inverse.txt"
printf '3 0.01 0.6 -0.2 0.59\n3 0.02 0.5 0.0 0.48\n2 0 0.8 0.2\n' >"$tmp/rgb.rsp"
printf '# one curve for all channels\n1 0 1\n' >"$tmp/linear.rsp"
printf '5 1e-3 2.1e-1 3.3e-1 -4.1e-1 2.2e-1 6.5e-1\n' >"$tmp/order5.rsp"
put parse_rsp "$tmp/rgb.rsp" "$tmp/linear.rsp" "$tmp/order5.rsp"

# Image formats: the reference pictures (16 KiB each) and every encoding of a small
# picture with values from 1e-3 to 1e3, through Candela's writers.
mapfile -t hdr < <(git ls-files 'conformance/render_ref/*.hdr')
put decode_radiance "${hdr[@]}"
# The HDR corpus of real-world files (conformance/hdr_corpus), those within max_len.
for pair in radiance:decode_radiance tiff:decode_tiff openexr:decode_openexr pfm:decode_pfm; do
    dir=conformance/hdr_corpus/${pair%%:*}
    [ -d "$dir" ] || continue
    mapfile -t files < <(find "$dir" -type f -size -64k)
    [ ${#files[@]} -eq 0 ] || put "${pair#*:}" "${files[@]}"
done
python3 - "$tmp/base.pfm" <<'EOF'
import struct, sys
w, h = 12, 5
rows = []
for y in range(h):
    for x in range(w):
        v = (x + 1) * 0.37 * 10 ** ((y % 5) - 2)
        rows.append((v, v * 0.5, 0.25 if x < w // 2 else v * 2.0))
with open(sys.argv[1], "wb") as f:
    f.write(b"PF\n%d %d\n-1.0\n" % (w, h))
    for p in rows:
        f.write(struct.pack("<3f", *p))
EOF
if [ -x "$candela" ]; then
    conv() { "$candela" convert "$tmp/base.pfm" "$@" >/dev/null; }
    for c in rle flat old; do conv "$tmp/$c.hdr" --compression "$c"; done
    conv "$tmp/picture.xyze"
    put decode_radiance "$tmp"/*.hdr "$tmp/picture.xyze"
    for c in logluv logluv24 logl16 float uint16 uint8; do
        conv "$tmp/$c.tif" --compression "$c"
    done
    put decode_tiff "$tmp"/*.tif
    for c in zip piz rle zips none half-zip half-piz float-rle; do
        conv "$tmp/$c.exr" --compression "$c"
    done
    put decode_openexr "$tmp"/*.exr
    conv "$tmp/little.pfm" --compression little
    conv "$tmp/big.pfm" --compression big
    put decode_pfm "$tmp/base.pfm" "$tmp/little.pfm" "$tmp/big.pfm"
    conv "$tmp/p8.png" --compression 8 --auto-exposure
    conv "$tmp/p16.png" --compression 16 --auto-exposure
    put decode_png "$tmp/p8.png" "$tmp/p16.png"
    conv "$tmp/q90.jpg" --quality 90 --auto-exposure
    conv "$tmp/q20.jpg" --quality 20 --auto-exposure
    put decode_jpeg "$tmp/q90.jpg" "$tmp/q20.jpg"
else
    echo "no $candela (cargo build --release): only the repository's files seed the image targets" >&2
    put decode_pfm "$tmp/base.pfm"
fi

"$python" "$root/fuzz/make_seeds.py" "$corpus" || echo "make_seeds.py failed; skipped" >&2

# decode_image sees every format.
mkdir -p "$corpus/decode_image"
for t in decode_radiance decode_tiff decode_openexr decode_pfm decode_png decode_jpeg; do
    [ -d "$corpus/$t" ] && cp "$corpus/$t"/* "$corpus/decode_image/"
done
# decode_frame sees the exposures a bracket merge reads: 8/16-bit PNG, JPEG and TIFF.
mkdir -p "$corpus/decode_frame"
cp "$corpus"/decode_png/* "$corpus"/decode_jpeg/* "$corpus/decode_frame/" 2>/dev/null || true
cp "$corpus"/decode_tiff/*u8* "$corpus"/decode_tiff/*u16* "$corpus"/decode_tiff/*uint* \
    "$corpus/decode_frame/" 2>/dev/null || true
for t in "$corpus"/*/; do
    echo "$(basename "$t"): $(find "$t" -type f | wc -l) seeds"
done
