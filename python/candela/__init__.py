"""Candela from Python: real-number lighting simulation and HDR imaging on numpy arrays.

Images are float32 arrays ``(H, W, C)``, top row first, with the metadata that makes the
numbers physical (primaries and white, photometric scale, exposure, view, header lines).
Every function calls the same Rust library code as the ``candela`` command-line tool; the
package only converts between numpy arrays and the library's types.

>>> import candela
>>> img = candela.read("office.hdr")
>>> img.pixels.shape, img.luminance().max()            # cd/m²
>>> xyz = candela.spectra_to_xyz(reflectances, wavelengths, illuminant="D65")
>>> scene = candela.Scene("office.mgf", sky="clear", date="2026-03-21", hour=10.5,
...                       lat=52.0, lon=4.4, tz=1)
>>> pic = candela.render(scene, "-vtv -vp 2 1 1.5 -vd 0 1 0 -vh 60 -vv 45", x=640, y=480)

Errors of the library raise :class:`CandelaError` (a ``ValueError``) with the library's
message; missing files raise ``FileNotFoundError``; arrays of the wrong dtype raise
``TypeError``; wrong shapes, non-contiguous arrays and NaN raise ``ValueError``.
"""

from __future__ import annotations

import datetime as _dt
import os
import threading
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from . import _candela
from ._candela import (  # noqa: F401  (re-exported: the library's names)
    CandelaError,
    adapt,
    adaptation_matrix,
    cct_robertson,
    cie76,
    ciede2000,
    delta_e,
    illuminant_spectrum,
    lab_to_xyz,
    luminous,
    luv_to_xyz,
    planck_radiance,
    planckian_xy,
    prefilter_reflectances,
    prefilter_sources,
    rgb_to_rgb,
    rgb_to_xyz,
    rgb_to_xyz_matrix,
    spectra_to_xyz,
    tile_rows,
    to_lch,
    transfer_decode,
    transfer_encode,
    uv1960_to_xy,
    uv_prime_to_xy,
    xy_to_uv1960,
    xy_to_uv_prime,
    xy_to_xyz,
    xyy_to_xyz,
    xyz_to_lab,
    xyz_to_luv,
    xyz_to_rgb,
    xyz_to_uv_prime,
    xyz_to_xy,
    xyz_to_xyy,
)

__version__ = _candela.__version__

__all__ = [
    "CandelaError",
    "Image",
    "Scene",
    "read",
    "decode",
    "write",
    "render",
    "trace",
    "irradiance",
    "tonemap",
    "falsecolor",
    "picture_size",
    "tile_rows",
    "space_chromaticities",
    "adapt",
    "adaptation_matrix",
    "cct_robertson",
    "cie76",
    "ciede2000",
    "delta_e",
    "illuminant_spectrum",
    "lab_to_xyz",
    "luminous",
    "luv_to_xyz",
    "planck_radiance",
    "planckian_xy",
    "prefilter_reflectances",
    "prefilter_sources",
    "rgb_to_rgb",
    "rgb_to_xyz",
    "rgb_to_xyz_matrix",
    "spectra_to_xyz",
    "to_lch",
    "transfer_decode",
    "transfer_encode",
    "uv1960_to_xy",
    "uv_prime_to_xy",
    "xy_to_uv1960",
    "xy_to_uv_prime",
    "xy_to_xyz",
    "xyy_to_xyz",
    "xyz_to_lab",
    "xyz_to_luv",
    "xyz_to_rgb",
    "xyz_to_uv_prime",
    "xyz_to_xy",
    "xyz_to_xyy",
]

Chromaticities = tuple[tuple[float, float], tuple[float, float], tuple[float, float]]


def space_chromaticities(name: str) -> tuple[Chromaticities, tuple[float, float]]:
    """The primaries ((x, y) of R, G, B) and the white (x, y) of a named RGB space
    (``radiance``, ``srgb``, ``rec2020``, ``aces2065-1``, ``acescg``, ``display-p3``,
    ``adobe-rgb``, ``sharp``)."""
    p, w = _candela.space_chromaticities(name)
    return (tuple(p[0]), tuple(p[1]), tuple(p[2])), tuple(w)  # type: ignore[return-value]


_META_KEYS = ("primaries", "white", "photometric_scale", "exposure", "view", "pixel_aspect", "header")


class Image:
    """An HDR image: ``pixels`` float32 ``(H, W, C)`` (C = 1 for luminance only, 3 for
    colour, 4 with alpha), top row first, and its metadata.

    Pixel values are as the file holds them: radiance is ``pixels / exposure``; luminance
    in cd/m² is Y × ``photometric_scale`` / ``exposure`` (:meth:`luminance`).

    Attributes:
        pixels: the values, float32, C-contiguous.
        primaries: (x, y) of R, G and B, or None for CIE XYZ channels.
        white: (x, y) of the white, or None for XYZ.
        photometric_scale: cd/m² per unit of Y (179 for Radiance pictures).
        exposure: product of the exposure adjustments applied to the values.
        view: Radiance view string (``-vtv -vp ...``) of a rendering, or None.
        pixel_aspect: pixel height over width.
        header: provenance and other header lines, in order.
        format, encoding, colorimetry_source: what the file was (None when the image
            was not read from a file).
        samples, variance: per-pixel sample counts and luminance variance of a render
            (None otherwise).
    """

    def __init__(
        self,
        pixels: Any,
        *,
        primaries: Chromaticities | str | None = "radiance",
        white: tuple[float, float] | None = None,
        photometric_scale: float = 179.0,
        exposure: float = 1.0,
        view: str | None = None,
        pixel_aspect: float = 1.0,
        header: Iterable[str] = (),
        format: str | None = None,
        encoding: str | None = None,
        colorimetry_source: str | None = None,
    ) -> None:
        a = np.asarray(pixels)
        if a.dtype != np.float32:
            raise TypeError(
                f"pixels: expected dtype float32, got {a.dtype} (convert with .astype(np.float32))"
            )
        if a.ndim == 2:
            a = a[:, :, None]
        if a.ndim != 3 or a.shape[2] not in (1, 3, 4):
            raise ValueError(f"pixels: expected shape (H, W), (H, W, 1), (H, W, 3) or (H, W, 4), got {a.shape}")
        self.pixels: np.ndarray = a
        if isinstance(primaries, str):
            if primaries.lower() == "xyz":
                primaries, white = None, None
            else:
                primaries, white = space_chromaticities(primaries)
        elif primaries is not None and white is None:
            raise ValueError("primaries given without white")
        self.primaries = primaries
        self.white = white
        self.photometric_scale = float(photometric_scale)
        self.exposure = float(exposure)
        self.view = view
        self.pixel_aspect = float(pixel_aspect)
        self.header: list[str] = list(header)
        self.format = format
        self.encoding = encoding
        self.colorimetry_source = colorimetry_source
        self.samples: np.ndarray | None = None
        self.variance: np.ndarray | None = None

    @classmethod
    def _from_parts(cls, pixels: np.ndarray, meta: dict[str, Any]) -> "Image":
        img = cls.__new__(cls)
        img.pixels = pixels
        p = meta.get("primaries")
        img.primaries = None if p is None else (tuple(p[0]), tuple(p[1]), tuple(p[2]))
        w = meta.get("white")
        img.white = None if w is None else tuple(w)
        img.photometric_scale = float(meta.get("photometric_scale", 179.0))
        img.exposure = float(meta.get("exposure", 1.0))
        img.view = meta.get("view")
        img.pixel_aspect = float(meta.get("pixel_aspect", 1.0))
        img.header = list(meta.get("header", []))
        img.format = meta.get("format")
        img.encoding = meta.get("encoding")
        img.colorimetry_source = meta.get("colorimetry_source")
        img.samples = None
        img.variance = None
        return img

    def meta(self) -> dict[str, Any]:
        """The metadata as a dict (what the library's Image carries besides pixels)."""
        return {
            "primaries": self.primaries,
            "white": self.white,
            "photometric_scale": self.photometric_scale,
            "exposure": self.exposure,
            "view": self.view,
            "pixel_aspect": self.pixel_aspect,
            "header": list(self.header),
        }

    @property
    def width(self) -> int:
        return int(self.pixels.shape[1])

    @property
    def height(self) -> int:
        return int(self.pixels.shape[0])

    @property
    def channels(self) -> int:
        return int(self.pixels.shape[2])

    @property
    def is_xyz(self) -> bool:
        """Are the colour channels CIE XYZ (rather than RGB)?"""
        return self.primaries is None

    def luminance(self) -> np.ndarray:
        """Luminance in cd/m² per pixel, float64 ``(H, W)``."""
        return _candela.luminance(self.pixels, self.meta())

    def converted(self, target: str, cat: str = "bradford") -> "Image":
        """A copy with the colour channels in ``target`` (an RGB space name or ``xyz``),
        the white adapted with ``cat`` (``absolute``: the colorimetric conversion)."""
        pixels, meta = _candela.convert_colorimetry(self.pixels, self.meta(), target, cat)
        out = Image._from_parts(pixels, meta)
        return out

    def write(self, path: str | os.PathLike[str], **options: Any) -> None:
        """Writes the image; see :func:`write`."""
        write(path, self, **options)

    def copy(self) -> "Image":
        out = Image._from_parts(self.pixels.copy(), self.meta())
        out.format, out.encoding, out.colorimetry_source = self.format, self.encoding, self.colorimetry_source
        return out

    def __repr__(self) -> str:
        colour = "XYZ" if self.is_xyz else f"RGB white {self.white}"
        src = f" from {self.format}" if self.format else ""
        return f"<candela.Image {self.width}x{self.height}x{self.channels}{src}, {colour}, exposure {self.exposure:g}>"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Image):
            return NotImplemented
        return self.meta() == other.meta() and np.array_equal(self.pixels, other.pixels)

    __hash__ = None  # type: ignore[assignment]


def read(path: str | os.PathLike[str]) -> Image:
    """Reads an image file of any format Candela knows (Radiance RGBE/XYZE, TIFF
    LogLuv/LogL/float/integer, OpenEXR, PFM, PNG, JPEG), detected from its first bytes.

    Raises FileNotFoundError when the file does not exist, CandelaError when it is not
    a valid image (the message names the file and the place)."""
    pixels, meta = _candela.read_image(os.fspath(path))
    return Image._from_parts(pixels, meta)


def decode(data: bytes) -> Image:
    """Decodes the contents of an image file held in memory (any format :func:`read`
    reads)."""
    pixels, meta = _candela.decode_image(data)
    return Image._from_parts(pixels, meta)


def write(
    path: str | os.PathLike[str],
    image: Image | np.ndarray,
    *,
    format: str | None = None,
    compression: str | None = None,
    auto_exposure: bool = False,
    quality: int | None = None,
) -> None:
    """Writes an image (or a float32 array, taken as Radiance RGB with scale 179)
    atomically, in the format of the extension or ``format`` (hdr, tif, exr, pfm, png,
    jpg), with ``compression`` as ``candela convert --compression``: Radiance ``rle``,
    ``flat``, ``old``; TIFF ``logluv`` (default), ``logluv24``, ``logl16``, ``float``,
    ``half``, ``uint16``, ``uint8`` (``float-deflate``, ``float-lzw``, ...); OpenEXR
    ``[float-|half-]zip|piz|rle|zips|none``; PFM ``little``, ``big``; PNG ``8``, ``16``.
    ``auto_exposure`` and ``quality`` apply to PNG/JPEG.

    NaN and infinities are refused except by the float encodings (OpenEXR, PFM, float
    and half TIFF), which keep them."""
    if not isinstance(image, Image):
        image = Image(image)
    _candela.write_image(
        os.fspath(path),
        image.pixels,
        image.meta(),
        format=format,
        compression=compression,
        auto_exposure=auto_exposure,
        quality=quality,
    )


def _date_tuple(date: Any) -> tuple[int, int, int] | None:
    if date is None:
        return None
    if isinstance(date, (_dt.date, _dt.datetime)):
        return (date.year, date.month, date.day)
    if isinstance(date, str):
        try:
            d = _dt.date.fromisoformat(date.strip())
        except ValueError as e:
            raise ValueError(f"date {date!r}: expected YYYY-MM-DD") from e
        return (d.year, d.month, d.day)
    y, m, d = date
    return (int(y), int(m), int(d))


def _hours(hour: Any) -> float | None:
    if hour is None:
        return None
    if isinstance(hour, str):
        h, _, m = hour.strip().partition(":")
        try:
            return float(h) + (float(m) / 60.0 if m else 0.0)
        except ValueError as e:
            raise ValueError(f"hour {hour!r}: expected HH:MM or decimal hours") from e
    if isinstance(hour, _dt.time):
        return hour.hour + hour.minute / 60.0 + hour.second / 3600.0
    return float(hour)


class Scene:
    """An MGF scene (metres), with an optional CIE or Perez sky, loaded once and shared
    by every render and trace.

    ``Scene(path)`` reads a file (includes and ``ies`` paths relative to it);
    ``Scene(text=..., name=..., embedded={"lamp.ies": "..."})`` takes MGF text and the
    files it names. Options are ``candela render``'s: ``space`` (auto, sharp, srgb,
    xyz, radiance), ``illuminant``, ``nqcdivs``, ``facet_curves``,
    ``flatten_includes``; ``sky`` (clear, intermediate, overcast, uniform, perez) with
    ``date`` (YYYY-MM-DD, a date or a tuple), ``hour`` (local standard time, HH:MM or
    decimal), ``lat``, ``lon`` (east), ``tz`` (hours east), ``turbidity``,
    ``ground_reflectance``, and for perez ``direct_normal``, ``diffuse_horizontal``,
    ``sky_lux``.

    A Scene pickles as its source text and options (not its BVH): sent to a Dask worker
    it is loaded there once, on first use, and shared by that worker's tasks. A worker
    reads the file at ``path`` when it has one with the same text (so includes resolve);
    otherwise it loads the text that travelled with the scene.
    """

    def __init__(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        text: str | None = None,
        name: str | None = None,
        embedded: dict[str, str] | None = None,
        **options: Any,
    ) -> None:
        if (path is None) == (text is None):
            raise ValueError("Scene: give either a path or text=")
        self.path = None if path is None else os.fspath(path)
        if self.path is not None:
            try:
                text = Path(self.path).read_text(encoding="utf-8", errors="surrogateescape")
            except FileNotFoundError:
                raise FileNotFoundError(f"{self.path}: no such scene file") from None
        self.text: str = text  # type: ignore[assignment]
        self.name = name or self.path or "scene.mgf"
        self.embedded = dict(embedded or {})
        if "date" in options:
            options["date"] = _date_tuple(options["date"])
        if "hour" in options:
            options["hour"] = _hours(options["hour"])
        self.options = options
        self._lock = threading.Lock()
        self._loaded: Any = None
        self.loaded  # load now: errors belong to the caller's line

    @property
    def loaded(self) -> Any:
        """The library's scene (``candela._candela.LoadedScene``), loaded on first use."""
        if self._loaded is None:
            with self._lock:
                if self._loaded is None:
                    self._loaded = self._load()
        return self._loaded

    def _load(self) -> Any:
        common = dict(embedded=list(self.embedded.items()), **self.options)
        if self.path is not None and os.path.isfile(self.path):
            try:
                same = Path(self.path).read_text(encoding="utf-8", errors="surrogateescape") == self.text
            except OSError:
                same = False
            if same:
                return _candela.load_scene(path=self.path, **common)
        return _candela.load_scene(text=self.text, name=self.name, **common)

    @property
    def stats(self) -> dict[str, int]:
        """Faces, triangles, spheres, cones, rings, instances, emitters, luminaires."""
        return self.loaded.stats

    @property
    def warnings(self) -> list[str]:
        return self.loaded.warnings

    @property
    def has_lights(self) -> bool:
        return self.loaded.has_lights

    @property
    def colour(self) -> dict[str, Any]:
        """Rendering space, dominant illuminant and why the space was chosen."""
        return self.loaded.colour

    def __getstate__(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "text": self.text,
            "name": self.name,
            "embedded": self.embedded,
            "options": self.options,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._lock = threading.Lock()
        self._loaded = None

    def __repr__(self) -> str:
        return f"<candela.Scene {self.name}>"


def _scene_of(scene: Scene | str | os.PathLike[str]) -> Scene:
    return scene if isinstance(scene, Scene) else Scene(scene)


def picture_size(view: str, x: int, y: int) -> tuple[int, int]:
    """The (width, height) of a render of ``view`` at most ``x`` by ``y`` pixels (one
    side shrunk to the view's aspect, as rpict and ``candela render``)."""
    return _candela.picture_size(view, x, y)


def render(
    scene: Scene | str | os.PathLike[str],
    view: str,
    *,
    x: int = 512,
    y: int = 512,
    spp: int = 16,
    noise: float | None = None,
    seed: int = 0,
    bounces: int = 8,
    irradiance: bool = False,
    denoise: bool = False,
    time_limit: float | None = None,
    rows: tuple[int, int] | None = None,
) -> Image:
    """Path-traces ``view`` (Radiance view words, e.g. ``-vtv -vp 2 1 1.5 -vd 0 1 0
    -vh 60 -vv 45``) of a scene: radiance in W/sr/m² (179 lm/W), linear sRGB, as
    ``candela render``. ``noise`` is the adaptive-sampling target, ``irradiance`` makes
    an irradiance picture (rpict ``-i``). With ``rows=(start, end)`` only those rows are
    rendered; they hold exactly the pixels of the whole render (denoise and time_limit
    are then refused). The image has ``samples`` and ``variance`` per pixel."""
    s = _scene_of(scene)
    pixels, meta, samples, variance = _candela.render(
        s.loaded,
        view,
        x=x,
        y=y,
        spp=spp,
        noise=noise,
        seed=seed,
        bounces=bounces,
        irradiance=irradiance,
        denoise=denoise,
        time_limit=time_limit,
        rows=rows,
    )
    img = Image._from_parts(pixels, meta)
    img.samples = samples
    img.variance = variance
    return img


def trace(
    scene: Scene | str | os.PathLike[str],
    rays: Any,
    *,
    spp: int = 1024,
    seed: int = 0,
    bounces: int = 8,
    first: int = 0,
) -> np.ndarray:
    """Radiance (W/sr/m², linear sRGB, float32 ``(N, 3)``) arriving at each ray's
    origin from ``-d``, for rays ``(N, 6)`` ``x y z dx dy dz`` (``candela trace``).
    ``first`` is the index of the first ray in a larger list: each ray's samples depend
    only on its index and ``seed``."""
    return _candela.trace(_scene_of(scene).loaded, rays, spp=spp, seed=seed, bounces=bounces, first=first)


def irradiance(
    scene: Scene | str | os.PathLike[str],
    points_normals: Any,
    *,
    spp: int = 1024,
    seed: int = 0,
    bounces: int = 8,
    first: int = 0,
) -> np.ndarray:
    """Irradiance (W/m², linear sRGB, float32 ``(N, 3)``) on surfaces at points facing
    normals, ``(N, 6)`` ``x y z nx ny nz`` (``candela trace -I``). Illuminance in lux is
    179 × Y: ``candela.rgb_to_xyz(e.astype(np.float64), "srgb")[:, 1] * 179``."""
    return _candela.irradiance(
        _scene_of(scene).loaded, points_normals, spp=spp, seed=seed, bounces=bounces, first=first
    )


def tonemap(
    image: Image,
    *,
    human: bool = False,
    acuity: bool = False,
    veil: bool = False,
    contrast: bool = False,
    colour: bool = False,
    centre_weighted: bool = False,
    linear: bool = False,
    exposure: float | None = None,
    ld_max: float = 100.0,
    ld_dyn: float = 100.0,
    display: str = "srgb",
) -> Image:
    """Histogram adjustment with human visibility (seed App. F; ``candela tonemap``,
    pcond's ``-h -a -v -s -c -w -l -e -u -d``): display-linear values (1 = ``ld_max``
    cd/m²) in the primaries of ``display``. Encode them for a file with
    :func:`transfer_encode`, or write the Image as PNG."""
    pixels, meta = _candela.tonemap(
        image.pixels,
        image.meta(),
        human=human,
        acuity=acuity,
        veil=veil,
        contrast=contrast,
        colour=colour,
        centre_weighted=centre_weighted,
        linear=linear,
        exposure=exposure,
        ld_max=ld_max,
        ld_dyn=ld_dyn,
        display=display,
    )
    return Image._from_parts(pixels, meta)


def falsecolor(
    image: Image,
    *,
    illuminance: bool = False,
    max: float | None = None,
    log: float | None = None,
    divisions: int = 8,
    contours: bool = False,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Luminance (cd/m²; with ``illuminance`` the lux of an irradiance picture) on the
    perceptual false-colour scale of ``candela falsecolor``: ``(rgb, scale)``, rgb uint8
    ``(H, W, 3)`` sRGB, scale a dict of ``ticks`` [(value, position)], ``unit``,
    ``min``, ``max``, ``log``."""
    return _candela.falsecolor(
        image.pixels,
        image.meta(),
        illuminance=illuminance,
        max=max,
        log=log,
        divisions=divisions,
        contours=contours,
    )

