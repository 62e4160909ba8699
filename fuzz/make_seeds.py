"""Extra image seeds for the fuzz corpora, written by independent encoders (tifffile,
OpenEXR, Pillow) so that the corpora hold layouts and compressions Candela's own writers
never produce. Called by `seeds.sh` with the corpus folder; needs numpy and whichever of
tifffile, OpenEXR and Pillow are installed (each missing one is skipped)."""

import io
import sys
from pathlib import Path

import numpy as np

corpus = Path(sys.argv[1])


def ramp(h, w, c):
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    planes = [(x + 1) * 0.37 * 10 ** ((y % 5) - 2), (x + 1) / w, (y + 1) / h * 3.0]
    return np.stack(planes[:c], axis=-1).astype(np.float32)


def save(target, name, data):
    d = corpus / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data)


def tiff_seeds():
    import tifffile

    img = ramp(6, 9, 3)
    cases = {
        "f32_rgb_le.tif": dict(data=img, byteorder="<"),
        "f32_rgb_be.tif": dict(data=img, byteorder=">"),
        "f32_planar.tif": dict(data=np.moveaxis(img, -1, 0), planarconfig="separate"),
        "f16_rgb.tif": dict(data=img.astype(np.float16)),
        "f32_grey.tif": dict(data=img[..., 0]),
        "u16_rgb.tif": dict(data=(img / img.max() * 65535).astype(np.uint16)),
        "u8_rgb.tif": dict(data=(img / img.max() * 255).astype(np.uint8)),
        "u8_grey.tif": dict(data=(img[..., 1] * 255).astype(np.uint8)),
        "u8_rgba.tif": dict(
            data=np.concatenate([(img / img.max() * 255), np.full((6, 9, 1), 255.0)], -1).astype(
                np.uint8
            )
        ),
        "u16_deflate.tif": dict(
            data=(img / img.max() * 65535).astype(np.uint16), compression="zlib"
        ),
        "u8_lzw.tif": dict(data=(img / img.max() * 255).astype(np.uint8), compression="lzw"),
        "u8_packbits.tif": dict(
            data=(img / img.max() * 255).astype(np.uint8), compression="packbits"
        ),
        "f32_tiled.tif": dict(data=ramp(32, 32, 3), tile=(16, 16)),
        "f32_strips.tif": dict(data=img, rowsperstrip=2),
        "f32_predictor.tif": dict(data=img, compression="zlib", predictor=True),
        "u16_predictor.tif": dict(
            data=(img / img.max() * 65535).astype(np.uint16), compression="lzw", predictor=True
        ),
    }
    for name, kw in cases.items():
        buf = io.BytesIO()
        try:
            data = kw.pop("data")
            photometric = "rgb" if data.ndim == 3 and data.shape[-1] in (3, 4) else None
            if kw.get("planarconfig") == "separate":
                photometric = "rgb"
            tifffile.imwrite(buf, data, photometric=photometric, **kw)
        except Exception as e:  # an option this tifffile lacks
            print(f"skip {name}: {e}", file=sys.stderr)
            continue
        save("decode_tiff", name, buf.getvalue())


def exr_seeds():
    import OpenEXR

    img = ramp(5, 7, 3)
    comps = {
        "none": OpenEXR.NO_COMPRESSION,
        "rle": OpenEXR.RLE_COMPRESSION,
        "zips": OpenEXR.ZIPS_COMPRESSION,
        "zip": OpenEXR.ZIP_COMPRESSION,
        "piz": OpenEXR.PIZ_COMPRESSION,
        "pxr24": OpenEXR.PXR24_COMPRESSION,
        "b44": OpenEXR.B44_COMPRESSION,
        "b44a": OpenEXR.B44A_COMPRESSION,
        "dwaa": OpenEXR.DWAA_COMPRESSION,
        "dwab": OpenEXR.DWAB_COMPRESSION,
    }
    out = corpus / "decode_openexr"
    out.mkdir(parents=True, exist_ok=True)
    for cname, comp in comps.items():
        for pname, arr in (("half", img.astype(np.float16)), ("float", img)):
            header = {"compression": comp, "type": OpenEXR.scanlineimage}
            path = out / f"{pname}_{cname}.exr"
            try:
                OpenEXR.File(header, {"RGB": arr}).write(str(path))
            except Exception as e:
                print(f"skip {path.name}: {e}", file=sys.stderr)
    for name, channels in (
        ("y_only.exr", {"Y": img[..., 0].copy()}),
        ("rgba.exr", {"RGBA": np.concatenate([img, np.ones((5, 7, 1), np.float32)], -1)}),
        ("uint.exr", {"R": (img[..., 0] * 10).astype(np.uint32)}),
    ):
        try:
            OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION}, channels).write(
                str(out / name)
            )
        except Exception as e:
            print(f"skip {name}: {e}", file=sys.stderr)
    try:
        tiles = OpenEXR.TileDescription()
        tiles.xSize, tiles.ySize, tiles.mode = 4, 4, OpenEXR.ONE_LEVEL
        header = {
            "compression": OpenEXR.ZIP_COMPRESSION,
            "type": OpenEXR.tiledimage,
            "tiles": tiles,
        }
        OpenEXR.File(header, {"RGB": ramp(9, 10, 3)}).write(str(out / "tiled.exr"))
    except Exception as e:
        print(f"skip tiled.exr: {e}", file=sys.stderr)


def ldr_seeds():
    from PIL import Image

    img = ramp(7, 11, 3)
    rgb = Image.fromarray((img / img.max() * 255).astype(np.uint8), "RGB")
    for name, im, kw in (
        ("rgb.png", rgb, {}),
        ("grey.png", rgb.convert("L"), {}),
        ("grey_alpha.png", rgb.convert("LA"), {}),
        ("rgba.png", rgb.convert("RGBA"), {}),
        ("palette.png", rgb.convert("P"), {}),
        ("mono.png", rgb.convert("1"), {}),
        ("interlaced.png", rgb, {"interlace": 1}),
        ("i16.png", rgb.convert("I;16"), {}),
    ):
        buf = io.BytesIO()
        try:
            im.save(buf, "PNG", **kw)
        except Exception as e:
            print(f"skip {name}: {e}", file=sys.stderr)
            continue
        save("decode_png", name, buf.getvalue())
    for name, im, kw in (
        ("baseline.jpg", rgb, {"quality": 90}),
        ("progressive.jpg", rgb, {"progressive": True}),
        ("grey.jpg", rgb.convert("L"), {}),
        ("cmyk.jpg", rgb.convert("CMYK"), {}),
        ("sub444.jpg", rgb, {"subsampling": 0}),
        ("restart.jpg", rgb, {"restart_marker_blocks": 1}),
    ):
        buf = io.BytesIO()
        try:
            im.save(buf, "JPEG", **kw)
        except Exception as e:
            print(f"skip {name}: {e}", file=sys.stderr)
            continue
        save("decode_jpeg", name, buf.getvalue())


for make in (tiff_seeds, exr_seeds, ldr_seeds):
    try:
        make()
    except ImportError as e:
        print(f"{make.__name__}: {e}; skipped", file=sys.stderr)
