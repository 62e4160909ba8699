//! Stage timings (wall and CPU) of the merge pipeline on a list file (for profiling the
//! benchmark):
//! `photo_timing LIST`.

use std::time::Instant;

/// CPU seconds used by this process so far (user + system, from /proc; 0 elsewhere).
fn cpu() -> f64 {
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            let rest = s.rsplit_once(')')?.1.to_string();
            let f: Vec<&str> = rest.split_whitespace().collect();
            Some((f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?) / 100.0)
        })
        .unwrap_or(0.0)
}

use candela_photo::align::{align, AlignOptions};
use candela_photo::exposure::{self, Source};
use candela_photo::response::{recover, Method};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let list = std::env::args().nth(1).ok_or("usage: photo_timing LIST")?;
    let t = Instant::now();
    let mut c = vec![cpu()];
    let entries = exposure::read_list(list.as_ref(), false)?;
    let paths: Vec<_> = entries.iter().map(|e| e.0.clone()).collect();
    let mut frames = candela_photo::frame::load_all(&paths)?;
    let t_load = t.elapsed();
    c.push(cpu());
    exposure::prepare(&mut frames, &Source::List(entries))?;
    let t_prep = t.elapsed();
    c.push(cpu());
    let shifts = align(&frames, &AlignOptions::default());
    let t_align = t.elapsed();
    c.push(cpu());
    let cal = recover(&frames, &shifts, Method::MitsunagaNayar, false)?;
    let t_resp = t.elapsed();
    c.push(cpu());
    let img = candela_photo::merge::merge(&frames, &shifts, &cal.response, &cal.exposures)?;
    let t_merge = t.elapsed();
    c.push(cpu());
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
    let d: Vec<String> = c
        .windows(2)
        .map(|w| format!("{:.2}", w[1] - w[0]))
        .collect();
    eprintln!(
        "CPU seconds per stage (load, prepare, align, response, merge): {}",
        d.join(", ")
    );
    Ok(())
}
