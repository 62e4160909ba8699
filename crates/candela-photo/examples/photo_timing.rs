//! Stage timings of the merge pipeline on a list file (for profiling the benchmark):
//! `photo_timing LIST`.

use std::time::Instant;

use candela_photo::align::{align, AlignOptions};
use candela_photo::exposure::{self, Source};
use candela_photo::response::{recover, Method};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let list = std::env::args().nth(1).ok_or("usage: photo_timing LIST")?;
    let t = Instant::now();
    let entries = exposure::read_list(list.as_ref(), false)?;
    let paths: Vec<_> = entries.iter().map(|e| e.0.clone()).collect();
    let mut frames = candela_photo::frame::load_all(&paths)?;
    let t_load = t.elapsed();
    exposure::prepare(&mut frames, &Source::List(entries))?;
    let t_prep = t.elapsed();
    let shifts = align(&frames, &AlignOptions::default());
    let t_align = t.elapsed();
    let cal = recover(&frames, &shifts, Method::MitsunagaNayar, false)?;
    let t_resp = t.elapsed();
    let img = candela_photo::merge::merge(&frames, &shifts, &cal.response, &cal.exposures)?;
    let t_merge = t.elapsed();
    eprintln!(
        "{} x {}: load {:.3} s, prepare {:.3} s, align {:.3} s, response {:.3} s, merge {:.3} s",
        img.width(),
        img.height(),
        t_load.as_secs_f64(),
        (t_prep - t_load).as_secs_f64(),
        (t_align - t_prep).as_secs_f64(),
        (t_resp - t_align).as_secs_f64(),
        (t_merge - t_resp).as_secs_f64()
    );
    Ok(())
}
