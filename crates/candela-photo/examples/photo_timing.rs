//! Wall and CPU time per stage of the merge pipeline on a list file, timed inside the
//! process (no start-up, no argument parsing): `photo_timing LIST [OUT.hdr]`. With an
//! output file the merged image is written too (the same job as `candela merge --list
//! LIST -o OUT.hdr`). The last line is machine-readable for `bench/photo.sh`:
//! `total_wall_s=… total_cpu_s=… threads=…`.

use std::time::Instant;

use candela_image::io::WriteSpec;
use candela_photo::align::{align, AlignOptions};
use candela_photo::exposure::{self, Source};
use candela_photo::response::{recover, Method};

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

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let list = args.next().ok_or("usage: photo_timing LIST [OUT.hdr]")?;
    let out = args.next();
    let spec = out
        .as_deref()
        .map(|o| WriteSpec::for_path(o.as_ref(), None, None))
        .transpose()?;
    let t = Instant::now();
    let c0 = cpu();
    let mut stages: Vec<(&str, f64, f64)> = Vec::new();
    let mark = |name: &'static str, stages: &mut Vec<(&str, f64, f64)>| {
        stages.push((name, t.elapsed().as_secs_f64(), cpu() - c0));
    };
    let entries = exposure::read_list(list.as_ref(), false)?;
    let paths: Vec<_> = entries.iter().map(|e| e.0.clone()).collect();
    let mut frames = candela_photo::frame::load_all(&paths)?;
    mark("load", &mut stages);
    exposure::prepare(&mut frames, &Source::List(entries))?;
    mark("prepare", &mut stages);
    let shifts = align(&frames, &AlignOptions::default());
    mark("align", &mut stages);
    let cal = recover(&frames, &shifts, Method::Auto, false)?;
    mark("response", &mut stages);
    let img = candela_photo::merge::merge(&frames, &shifts, &cal.response, &cal.exposures)?;
    mark("merge", &mut stages);
    if let (Some(o), Some(spec)) = (&out, &spec) {
        candela_image::io::write(o.as_ref(), &img, spec)?;
        mark("write", &mut stages);
    }
    let mut prev = (0.0, 0.0);
    let parts: Vec<String> = stages
        .iter()
        .map(|&(name, wall, cpu)| {
            let s = format!("{name} {:.3} s ({:.2} CPU s)", wall - prev.0, cpu - prev.1);
            prev = (wall, cpu);
            s
        })
        .collect();
    eprintln!(
        "{} x {}, response {}: {}",
        img.width(),
        img.height(),
        cal.describe(),
        parts.join(", ")
    );
    println!(
        "total_wall_s={:.4} total_cpu_s={:.4} threads={}",
        prev.0,
        prev.1,
        rayon::current_num_threads()
    );
    Ok(())
}
