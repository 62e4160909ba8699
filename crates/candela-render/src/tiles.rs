//! A picture rendered in pieces and put back together: horizontal strips of rows
//! rendered by separate processes or machines (`candela render --tile I/N`, the Python
//! package's distributed renders), then stitched (`candela stitch`).
//!
//! Every pixel's samples depend only on its position, its sample index and the seed
//! ([`crate::sampler`]), and adaptive sampling decides per pixel, so a strip holds
//! exactly the numbers the same rows of a render of the whole picture hold. Two things
//! are not per pixel and are refused: the denoiser (it filters across strip borders)
//! and a time limit (it stops passes by the clock).
//!
//! Each strip records where it belongs in a `CANDELA_TILE=` header line (index, count,
//! first row, end row, width and height of the whole picture) and the whole picture's
//! view in `CANDELA_TILE_VIEW=` (its own VIEW line would describe the whole frame for a
//! strip of it, so a strip carries none). [`stitch`] checks that the strips come from the
//! same render (same header lines, colorimetry, scale, view) and cover the picture once.

use std::ops::Range;
use std::sync::atomic::AtomicBool;

use candela_image::Image;

use crate::error::{RenderError, Result};
use crate::render::{render_pixels, Progress, RenderOptions, Rendered};
use crate::scene::Scene;

/// Header key of a strip's place in the whole picture.
pub const TILE_KEY: &str = "CANDELA_TILE=";
/// Header key of the whole picture's view, carried by each strip.
pub const TILE_VIEW_KEY: &str = "CANDELA_TILE_VIEW=";

/// Strip `index` (1-based) of `count` equal strips.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tile {
    pub index: u32,
    pub count: u32,
}

impl Tile {
    /// A strip, checked: `1 <= index <= count`.
    pub fn new(index: u32, count: u32) -> Result<Tile> {
        if count == 0 || index == 0 || index > count {
            return Err(RenderError::Options(format!(
                "tile {index}/{count}: expected I/N with 1 <= I <= N"
            )));
        }
        Ok(Tile { index, count })
    }

    /// Parses `I/N`.
    pub fn parse(text: &str) -> Result<Tile> {
        let bad = || {
            RenderError::Options(format!(
                "--tile {text:?}: expected I/N, e.g. 2/4 (strip 2 of 4)"
            ))
        };
        let (i, n) = text.trim().split_once('/').ok_or_else(bad)?;
        let i: u32 = i.trim().parse().map_err(|_| bad())?;
        let n: u32 = n.trim().parse().map_err(|_| bad())?;
        Tile::new(i, n)
    }

    /// The rows of a `height`-row picture this strip covers: strip k of n holds rows
    /// `floor((k-1) h / n) .. floor(k h / n)`, so strips differ by at most one row.
    pub fn rows(&self, height: u32) -> Result<Range<u32>> {
        if self.count > height {
            return Err(RenderError::Options(format!(
                "{} strips of a picture {height} rows high: at most one strip per row",
                self.count
            )));
        }
        let at = |k: u32| ((k as u64 * height as u64) / self.count as u64) as u32;
        Ok(at(self.index - 1)..at(self.index))
    }
}

/// Refuses options whose result for a pixel depends on other pixels or on the clock.
pub fn check_splittable(opts: &RenderOptions) -> Result<()> {
    if opts.denoise {
        return Err(RenderError::Options(
            "a picture rendered in pieces cannot be denoised (the filter reaches across \
             the pieces' borders); render without --denoise"
                .into(),
        ));
    }
    if opts.time_limit.is_some() {
        return Err(RenderError::Options(
            "a picture rendered in pieces cannot have a time limit (each piece would stop \
             at a different sample count); give --spp or --noise instead"
                .into(),
        ));
    }
    Ok(())
}

/// Renders rows `rows` of the picture `opts` describes: the result has `rows.len()`
/// rows of the full width, each pixel equal to the same pixel of a render of the whole
/// picture. Variance and sample counts cover the same rows. The image keeps the
/// whole picture's view in [`Image::view`]; [`mark_tile`] turns it into a strip file's
/// header.
pub fn render_rows(
    scene: &Scene,
    opts: &RenderOptions,
    rows: Range<u32>,
    stop: &AtomicBool,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Rendered> {
    check_splittable(opts)?;
    let (w, h) = (opts.width as usize, opts.height);
    if rows.start >= rows.end || rows.end > h {
        return Err(RenderError::Options(format!(
            "rows {}..{} of a picture {h} rows high",
            rows.start, rows.end
        )));
    }
    let (y0, y1) = (rows.start as usize, rows.end as usize);
    let mut mask = vec![false; w * h as usize];
    mask[y0 * w..y1 * w].fill(true);
    let mut r = render_pixels(scene, opts, Some(&mask), stop, progress)?;
    r.image = crop_rows(&r.image, rows.clone())?;
    r.variance = r.variance[y0 * w..y1 * w].to_vec();
    r.samples = r.samples[y0 * w..y1 * w].to_vec();
    Ok(r)
}

/// Rows `rows` of `img`, with all its metadata.
pub fn crop_rows(img: &Image, rows: Range<u32>) -> Result<Image> {
    if rows.start >= rows.end || rows.end > img.height() {
        return Err(RenderError::Options(format!(
            "rows {}..{} of an image {} rows high",
            rows.start,
            rows.end,
            img.height()
        )));
    }
    let n = img.width() as usize * img.channels().count();
    let data = img.data()[rows.start as usize * n..rows.end as usize * n].to_vec();
    let mut out = Image::from_data(img.width(), rows.end - rows.start, img.channels(), data)?;
    out.colorimetry = img.colorimetry;
    out.photometric_scale = img.photometric_scale;
    out.exposure = img.exposure;
    out.view = img.view.clone();
    out.pixel_aspect = img.pixel_aspect;
    out.header = img.header.clone();
    Ok(out)
}

/// Makes `strip` (rows of a picture `width × height`, as [`render_rows`] returns it)
/// a strip file's image: the `CANDELA_TILE=` line, and the view moved into
/// `CANDELA_TILE_VIEW=`.
pub fn mark_tile(strip: &mut Image, tile: Tile, width: u32, height: u32) -> Result<()> {
    let rows = tile.rows(height)?;
    if strip.width() != width || strip.height() != rows.end - rows.start {
        return Err(RenderError::Options(format!(
            "strip {}/{} of {width} x {height} should be {width} x {}, not {} x {}",
            tile.index,
            tile.count,
            rows.end - rows.start,
            strip.width(),
            strip.height()
        )));
    }
    strip
        .header
        .retain(|l| !l.starts_with(TILE_KEY) && !l.starts_with(TILE_VIEW_KEY));
    strip.header.push(format!(
        "{TILE_KEY} {} {} {} {} {width} {height}",
        tile.index, tile.count, rows.start, rows.end
    ));
    if let Some(v) = strip.view.take() {
        strip.header.push(format!("{TILE_VIEW_KEY} {v}"));
    }
    Ok(())
}

/// Where a strip belongs, from its `CANDELA_TILE=` line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TilePlace {
    pub tile: Tile,
    pub rows: (u32, u32),
    pub width: u32,
    pub height: u32,
}

/// The strip's place from its header; `name` names it in errors.
pub fn tile_place(img: &Image, name: &str) -> Result<TilePlace> {
    let lines: Vec<&String> = img
        .header
        .iter()
        .filter(|l| l.starts_with(TILE_KEY))
        .collect();
    let line = match lines.as_slice() {
        [one] => one,
        [] => {
            return Err(RenderError::Options(format!(
                "{name}: no {TILE_KEY} line; not a strip written by `candela render --tile`"
            )))
        }
        _ => {
            return Err(RenderError::Options(format!(
                "{name}: {} {TILE_KEY} lines",
                lines.len()
            )))
        }
    };
    let bad = || RenderError::Options(format!("{name}: bad header line {line:?}"));
    let v: Vec<u32> = line[TILE_KEY.len()..]
        .split_whitespace()
        .map(str::parse)
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad())?;
    let [index, count, y0, y1, width, height] = v[..] else {
        return Err(bad());
    };
    let tile = Tile::new(index, count).map_err(|_| bad())?;
    if tile.rows(height).map_err(|_| bad())? != (y0..y1) {
        return Err(bad());
    }
    if img.width() != width || img.height() != y1 - y0 {
        return Err(RenderError::Options(format!(
            "{name}: strip {index}/{count} of {width} x {height} holds {} x {} pixels, expected {width} x {}",
            img.width(),
            img.height(),
            y1 - y0
        )));
    }
    Ok(TilePlace {
        tile,
        rows: (y0, y1),
        width,
        height,
    })
}

/// Header lines that must agree between strips of one picture: all but the strip's
/// place and the writer's SOFTWARE= line.
fn shared_lines(img: &Image) -> Vec<&str> {
    img.header
        .iter()
        .map(String::as_str)
        .filter(|l| !l.starts_with(TILE_KEY) && !l.starts_with("SOFTWARE="))
        .collect()
}

/// Puts strips (each with the name it is reported by) back into the whole picture, in
/// any order: all strips of one render, each once. The result has the strips' shared
/// header lines, the view of `CANDELA_TILE_VIEW=` and no strip lines; the caller adds
/// its own provenance line.
pub fn stitch(parts: &[(String, Image)]) -> Result<Image> {
    let Some((first_name, first)) = parts.first() else {
        return Err(RenderError::Options("no strips to stitch".into()));
    };
    let place0 = tile_place(first, first_name)?;
    let count = place0.tile.count;
    let mut slots: Vec<Option<usize>> = vec![None; count as usize];
    for (k, (name, img)) in parts.iter().enumerate() {
        let p = tile_place(img, name)?;
        if (p.tile.count, p.width, p.height) != (count, place0.width, place0.height) {
            return Err(RenderError::Options(format!(
                "{name} is strip {}/{} of a {} x {} picture, but {first_name} is strip {}/{count} of {} x {}: not the same render",
                p.tile.index, p.tile.count, p.width, p.height, place0.tile.index, place0.width, place0.height
            )));
        }
        let mismatch = |what: &str| {
            RenderError::Options(format!(
                "{name} and {first_name} differ in {what}: not strips of the same render"
            ))
        };
        if shared_lines(img) != shared_lines(first) {
            return Err(mismatch(
                "their header lines (command, seed, view or settings)",
            ));
        }
        if !img.colorimetry.approx_eq(&first.colorimetry) {
            return Err(mismatch("their primaries"));
        }
        if img.channels() != first.channels() {
            return Err(mismatch("their channels"));
        }
        if img.photometric_scale != first.photometric_scale
            || img.exposure != first.exposure
            || img.pixel_aspect != first.pixel_aspect
            || img.view != first.view
        {
            return Err(mismatch(
                "exposure, photometric scale, pixel aspect or view",
            ));
        }
        let slot = &mut slots[p.tile.index as usize - 1];
        if let Some(other) = slot {
            return Err(RenderError::Options(format!(
                "{name} and {} are both strip {}/{count}",
                parts[*other].0, p.tile.index
            )));
        }
        *slot = Some(k);
    }
    let missing: Vec<String> = slots
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_none())
        .map(|(i, _)| format!("{}/{count}", i + 1))
        .collect();
    if !missing.is_empty() {
        return Err(RenderError::Options(format!(
            "strip(s) {} missing",
            missing.join(", ")
        )));
    }
    let mut data = Vec::with_capacity(
        place0.width as usize * place0.height as usize * first.channels().count(),
    );
    for k in slots.iter().flatten() {
        data.extend_from_slice(parts[*k].1.data());
    }
    let mut out = Image::from_data(place0.width, place0.height, first.channels(), data)?;
    out.colorimetry = first.colorimetry;
    out.photometric_scale = first.photometric_scale;
    out.exposure = first.exposure;
    out.pixel_aspect = first.pixel_aspect;
    out.view = first.view.clone();
    out.header = Vec::new();
    for line in &first.header {
        if let Some(v) = line.strip_prefix(TILE_VIEW_KEY) {
            out.view = Some(v.trim().to_string());
        } else if !line.starts_with(TILE_KEY) && !line.starts_with("SOFTWARE=") {
            out.header.push(line.clone());
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candela_image::Channels;

    #[test]
    fn strips_cover_every_row_once() {
        for h in [1u32, 2, 7, 480, 481] {
            for n in 1..=h.min(9) {
                let mut next = 0;
                for i in 1..=n {
                    let r = Tile::new(i, n).unwrap().rows(h).unwrap();
                    assert_eq!(r.start, next);
                    assert!(r.end > r.start);
                    next = r.end;
                }
                assert_eq!(next, h);
            }
        }
        assert!(Tile::new(3, 5).unwrap().rows(4).is_err());
        assert!(Tile::parse("0/4").is_err());
        assert!(Tile::parse("5/4").is_err());
        assert!(Tile::parse("x").is_err());
        assert_eq!(Tile::parse(" 2/4 ").unwrap(), Tile { index: 2, count: 4 });
    }

    fn strip(tile: Tile, w: u32, h: u32, header: &str) -> Image {
        let rows = tile.rows(h).unwrap();
        let data: Vec<f32> = (rows.start * w * 3..rows.end * w * 3)
            .map(|v| v as f32)
            .collect();
        let mut img = Image::from_data(w, rows.end - rows.start, Channels::Rgb, data).unwrap();
        img.view = Some("-vtv -vp 0 0 0".into());
        img.header = vec![header.to_string()];
        mark_tile(&mut img, tile, w, h).unwrap();
        img
    }

    #[test]
    fn stitching_restores_the_picture_and_refuses_mismatches() {
        let (w, h) = (5, 7);
        let parts: Vec<(String, Image)> = [3, 1, 2]
            .iter()
            .map(|&i| {
                (
                    format!("p{i}"),
                    strip(Tile::new(i, 3).unwrap(), w, h, "cmd a"),
                )
            })
            .collect();
        let full = stitch(&parts).unwrap();
        assert_eq!((full.width(), full.height()), (w, h));
        let want: Vec<f32> = (0..w * h * 3).map(|v| v as f32).collect();
        assert_eq!(full.data(), &want[..]);
        assert_eq!(full.view.as_deref(), Some("-vtv -vp 0 0 0"));
        assert_eq!(full.header, vec!["cmd a".to_string()]);

        // A strip missing, a strip twice, a strip of another render.
        let e = stitch(&parts[..2]).unwrap_err().to_string();
        assert!(e.contains("2/3 missing"), "{e}");
        let twice = vec![parts[0].clone(), parts[0].clone(), parts[1].clone()];
        assert!(stitch(&twice).unwrap_err().to_string().contains("both"));
        let mut other = parts.clone();
        other[1] = ("q".into(), strip(Tile::new(1, 3).unwrap(), w, h, "cmd b"));
        let e = stitch(&other).unwrap_err().to_string();
        assert!(e.contains("header lines"), "{e}");
        let mut other = parts.clone();
        other[1] = (
            "q".into(),
            strip(Tile::new(1, 3).unwrap(), w, h + 1, "cmd a"),
        );
        assert!(stitch(&other).is_err());
        let mut plain = parts[0].1.clone();
        plain.header.clear();
        assert!(stitch(&[("x".into(), plain)]).is_err());
    }

    #[test]
    fn strips_hold_the_pixels_of_the_whole_render() {
        let text = "m lamp =\n c\n ed 1000\n\
v a =\n p -.5 -.5 3\nv b =\n p .5 -.5 3\nv c =\n p .5 .5 3\nv d =\n p -.5 .5 3\n\
f a d c b\n\
m grey =\n c\n rd .5\n\
v f1 =\n p -9 -9 0\nv f2 =\n p 9 -9 0\nv f3 =\n p 9 9 0\nv f4 =\n p -9 9 0\n\
f f1 f2 f3 f4\nsph a .3\n";
        let mut scene = crate::load_str(
            "t.mgf",
            text,
            &crate::ColourChoice::default(),
            &crate::LoadOptions::default(),
        )
        .unwrap();
        scene.finish();
        let view =
            candela_image::View::from_words("-vtv -vp 0 -4 1.5 -vd 0 1 0 -vh 60 -vv 45", None)
                .unwrap();
        let opts = RenderOptions {
            width: 12,
            height: 9,
            view,
            spp: 24,
            noise: Some(0.2),
            seed: 7,
            first_sample: 0,
            settings: crate::Settings::default(),
            denoise: false,
            irradiance: false,
            time_limit: None,
            max_memory: None,
        };
        let stop = AtomicBool::new(false);
        let whole = crate::render(&scene, &opts, &stop, &|_| {}).unwrap();
        let mut parts = Vec::new();
        for i in 1..=4 {
            let tile = Tile::new(i, 4).unwrap();
            let r = render_rows(&scene, &opts, tile.rows(9).unwrap(), &stop, &|_| {}).unwrap();
            let mut img = r.image;
            mark_tile(&mut img, tile, 12, 9).unwrap();
            parts.push((format!("{i}"), img));
        }
        let full = stitch(&parts).unwrap();
        assert!(whole.image.data().iter().any(|&v| v > 0.0));
        let bits = |d: &[f32]| d.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(full.data()), bits(whole.image.data()));
        assert_eq!(full.view, whole.image.view);
        let denoised = RenderOptions {
            denoise: true,
            ..opts.clone()
        };
        assert!(render_rows(&scene, &denoised, 0..3, &stop, &|_| {}).is_err());
    }
}
