//! Exposure of each frame: from Exif (exposure time, f-number, ISO), from a list file
//! (`file seconds` per line, as hdrgen and OpenCV's examples use), or assumed steps
//! (`--stops S`); then sorted from darkest to brightest and checked for consistency.
//!
//! The relative exposure used for merging is `t · (ISO/100) / N²` when every frame has
//! all three Exif values (so brackets that vary aperture or gain merge correctly), else
//! the exposure time `t` in seconds.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::{PhotoError, Result};
use crate::frame::{Codes, Frame};

pub use crate::exif::{exif_segment, read_exif, ExifExposure};

/// Read an exposure list: one `file seconds` line per image; `#` starts a comment; file
/// names are relative to the list's folder. With `inverse`, the number is 1/t (as
/// OpenCV's sample `list.txt` stores it).
pub fn read_list(path: &Path, inverse: bool) -> Result<Vec<(PathBuf, f64)>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| candela_image::ImageError::io(&e).in_file(path))?;
    let base = path.parent().unwrap_or(Path::new(""));
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let syntax = |message: String| PhotoError::Syntax {
            path: path.to_path_buf(),
            line: i + 1,
            message,
        };
        let (name, value) = line
            .rsplit_once(char::is_whitespace)
            .ok_or_else(|| syntax(format!("expected 'file seconds', got '{line}'")))?;
        let v: f64 = parse_time(value.trim())
            .ok_or_else(|| syntax(format!("'{value}' is not an exposure time")))?;
        let t = if inverse { 1.0 / v } else { v };
        if !(t.is_finite() && t > 0.0) {
            return Err(syntax(format!("exposure time {value} is not positive")));
        }
        out.push((base.join(name.trim()), t));
    }
    if out.is_empty() {
        return Err(PhotoError::Syntax {
            path: path.to_path_buf(),
            line: 1,
            message: "no 'file seconds' lines".into(),
        });
    }
    Ok(out)
}

/// `0.01`, `1/250` or `1e-3`.
fn parse_time(s: &str) -> Option<f64> {
    match s.split_once('/') {
        Some((a, b)) => Some(a.trim().parse::<f64>().ok()? / b.trim().parse::<f64>().ok()?),
        None => s.parse().ok(),
    }
}

/// Where the exposures come from.
#[derive(Debug, Clone)]
pub enum Source {
    /// Each frame's Exif block.
    Exif,
    /// Times in seconds by file (from [`read_list`]).
    List(Vec<(PathBuf, f64)>),
    /// Frames `stops` apart, darkest 1 s (order by brightness).
    Stops(f64),
}

/// Set every frame's relative exposure from `source`, sort darkest first, and refuse sets
/// that cannot be merged: fewer than two frames, different sizes, missing or repeated
/// exposures, or an exposure order that contradicts the images' brightness.
pub fn prepare(frames: &mut [Frame], source: &Source) -> Result<()> {
    if frames.len() < 2 {
        return Err(PhotoError::Set(format!(
            "{} exposure given; a bracket needs at least two images of the same scene",
            frames.len()
        )));
    }
    let (w, h) = (frames[0].width, frames[0].height);
    for f in frames.iter() {
        if f.levels != frames[0].levels {
            return Err(PhotoError::Set(format!(
                "{} has {}-bit codes but {} has {}-bit: all exposures must have the same depth",
                f.path.display(),
                if f.levels > 256 { 16 } else { 8 },
                frames[0].path.display(),
                if frames[0].levels > 256 { 16 } else { 8 }
            )));
        }
        if (f.width, f.height) != (w, h) {
            return Err(PhotoError::Set(format!(
                "{} is {} x {} but {} is {w} x {h}: all exposures must have the same size",
                f.path.display(),
                f.width,
                f.height,
                frames[0].path.display()
            )));
        }
    }
    match source {
        Source::Exif => {
            let all_three = frames.iter().all(|f| {
                f.exif
                    .is_some_and(|e| e.time_s.is_some() && e.f_number.is_some() && e.iso.is_some())
            });
            for f in frames.iter_mut() {
                let e = f.exif.unwrap_or_default();
                let t = e.time_s.ok_or_else(|| PhotoError::MissingExposure {
                    path: f.path.clone(),
                    message: "no Exif exposure time; give a list file (--list) with 'file seconds' lines or --stops".into(),
                })?;
                f.exposure = if all_three {
                    let (n, iso) = (e.f_number.unwrap_or(1.0), e.iso.unwrap_or(100.0));
                    t * (iso / 100.0) / (n * n)
                } else {
                    t
                };
            }
        }
        Source::List(list) => {
            let times: HashMap<PathBuf, f64> =
                list.iter().map(|(p, t)| (normalise(p), *t)).collect();
            for f in frames.iter_mut() {
                f.exposure =
                    *times
                        .get(&normalise(&f.path))
                        .ok_or_else(|| PhotoError::MissingExposure {
                            path: f.path.clone(),
                            message: "not in the exposure list".into(),
                        })?;
            }
        }
        Source::Stops(s) => {
            if !(s.is_finite() && *s > 0.0) {
                return Err(PhotoError::Argument(format!(
                    "--stops {s}: the step must be a positive number of stops"
                )));
            }
            let levels: Vec<f64> = frames.iter().map(Frame::mean_level).collect();
            let mut order: Vec<usize> = (0..frames.len()).collect();
            order.sort_by(|&a, &b| levels[a].total_cmp(&levels[b]));
            for (rank, &i) in order.iter().enumerate() {
                frames[i].exposure = 2f64.powf(s * rank as f64);
            }
        }
    }
    frames.sort_by(|a, b| a.exposure.total_cmp(&b.exposure));
    for pair in frames.windows(2) {
        if pair[1].exposure <= pair[0].exposure * (1.0 + 1e-6) {
            return Err(PhotoError::Set(format!(
                "{} and {} have the same exposure ({} s): each image of a bracket needs its own",
                pair[0].path.display(),
                pair[1].path.display(),
                pair[0].exposure
            )));
        }
    }
    check_order(frames)
}

fn normalise(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
}

/// Sums of the codes of `a` and `b` where both lie inside their bands (lo, hi, lo, hi,
/// exclusive), and their count, over every eighth run of 4096 codes (plenty for a
/// consistency check).
fn band_sums<A, B>(a: &[A], b: &[B], (la, ha, lb, hb): (u16, u16, u16, u16)) -> (u64, u64, u64)
where
    A: Copy + Into<u16> + Sync,
    B: Copy + Into<u16> + Sync,
{
    a.par_chunks(1 << 12)
        .zip(b.par_chunks(1 << 12))
        .step_by(8)
        .map(|(ca, cb)| {
            let (mut sa, mut sb, mut n) = (0u64, 0u64, 0u64);
            for (&x, &y) in ca.iter().zip(cb) {
                let (x, y): (u16, u16) = (x.into(), y.into());
                if x > la && x < ha && y > lb && y < hb {
                    sa += x as u64;
                    sb += y as u64;
                    n += 1;
                }
            }
            (sa, sb, n)
        })
        .reduce(|| (0, 0, 0), |p, q| (p.0 + q.0, p.1 + q.1, p.2 + q.2))
}

/// A longer exposure must not be clearly darker than a shorter one (by 2 % of the code
/// range, both in the mean code of the whole frames and over the pixels that are neither
/// black nor clipped in both): otherwise the exposure data belong to other files.
fn check_order(frames: &[Frame]) -> Result<()> {
    let means: Vec<f64> = frames.iter().map(Frame::mean_level).collect();
    for (i, pair) in frames.windows(2).enumerate() {
        let (a, b) = (&pair[0], &pair[1]);
        let (ma, mb) = (a.max_code() as f64, b.max_code() as f64);
        let band = |m: f64| ((0.02 * m) as u16, (0.98 * m).ceil() as u16);
        let ((la, ha), (lb, hb)) = (band(ma), band(mb));
        let bands = (la, ha, lb, hb);
        let (sa, sb, n) = match (&a.codes, &b.codes) {
            (Codes::Eight(x), Codes::Eight(y)) => band_sums(x, y, bands),
            (Codes::Eight(x), Codes::Sixteen(y)) => band_sums(x, y, bands),
            (Codes::Sixteen(x), Codes::Eight(y)) => band_sums(x, y, bands),
            (Codes::Sixteen(x), Codes::Sixteen(y)) => band_sums(x, y, bands),
        };
        let (sa, sb) = (sa as f64 / ma, sb as f64 / mb);
        // Both the whole frames and the pixels usable in both must say so (hand-held
        // frames are shifted, so one measure alone can flip between near-equal frames).
        let few = n < (a.codes.len() as u64 / 100).max(16);
        let whole = means[i + 1] + 0.02 < means[i];
        let darker = whole && (few || sb / (n as f64) + 0.02 < sa / (n as f64));
        if darker {
            return Err(PhotoError::Set(format!(
                "inconsistent exposures: {} ({} s) is darker than {} ({} s); check the exposure list or Exif data",
                b.path.display(),
                b.exposure,
                a.path.display(),
                a.exposure
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(name: &str, level: u16) -> Frame {
        Frame::from_codes(name, 4, 4, 256, vec![level; 48], 0.0).unwrap()
    }

    #[test]
    fn list_files_parse_and_report_lines() {
        let dir = std::env::temp_dir().join(format!("candela-photo-list-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("list.txt");
        std::fs::write(&p, "# bracket\na.jpg 0.25\nb.jpg 1/30\n").unwrap();
        let l = read_list(&p, false).unwrap();
        assert_eq!(l[0], (dir.join("a.jpg"), 0.25));
        assert!((l[1].1 - 1.0 / 30.0).abs() < 1e-12);
        let inv = read_list(&p, true).unwrap();
        assert!((inv[0].1 - 4.0).abs() < 1e-12);
        std::fs::write(&p, "a.jpg\n").unwrap();
        let e = read_list(&p, false).unwrap_err().to_string();
        assert!(e.contains("list.txt:1"), "{e}");
        std::fs::write(&p, "a.jpg -1\n").unwrap();
        assert!(read_list(&p, false).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn stops_order_by_brightness_and_bad_sets_are_refused() {
        let mut f = vec![frame("bright", 200), frame("dark", 20), frame("mid", 90)];
        prepare(&mut f, &Source::Stops(2.0)).unwrap();
        let names: Vec<_> = f
            .iter()
            .map(|f| f.path.to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["dark", "mid", "bright"]);
        assert_eq!(f[2].exposure / f[0].exposure, 16.0);

        let mut one = vec![frame("a", 10)];
        assert!(prepare(&mut one, &Source::Stops(1.0)).is_err());

        let mut sizes = vec![
            frame("a", 10),
            Frame::from_codes("b", 2, 2, 256, vec![0; 12], 0.0).unwrap(),
        ];
        let e = prepare(&mut sizes, &Source::Stops(1.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("same size"), "{e}");

        // The longer exposure is darker: wrong list.
        let mut wrong = vec![frame("a", 200), frame("b", 20)];
        let list = Source::List(vec![("a".into(), 0.1), ("b".into(), 1.0)]);
        let e = prepare(&mut wrong, &list).unwrap_err().to_string();
        assert!(e.contains("inconsistent"), "{e}");

        let mut missing = vec![frame("a", 10), frame("b", 20)];
        let e = prepare(&mut missing, &Source::Exif)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no Exif exposure time"), "{e}");
    }
}
