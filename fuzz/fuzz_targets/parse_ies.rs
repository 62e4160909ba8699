//! Any text through the IES LM-63 reader and the candela distribution built from it:
//! `cargo +nightly fuzz run parse_ies`. Bytes after the first NUL are the contents of the
//! file a `TILT=<file>` line names.
#![no_main]

use candela_scene::ies::{dist::Distribution, IesFile};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let (ies, tilt) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], Some(&data[i + 1..])),
        None => (data, None),
    };
    let text = String::from_utf8_lossy(ies);
    let open = |name: &str| match tilt {
        Some(t) => Ok((
            std::path::PathBuf::from(name),
            String::from_utf8_lossy(t).into_owned(),
        )),
        None => Err(format!("cannot open {name}")),
    };
    if let Ok(f) = IesFile::parse_with(&text, "fuzz.ies", &open) {
        let d = Distribution::new(&f);
        let _ = d.total_lumens();
        let _ = d.max_candela();
        for (h, v) in [(0.0, 0.0), (45.0, 30.0), (90.0, 90.0), (200.0, 135.0)] {
            let _ = d.candela(h, v);
        }
        let _ = d.candela_dir([0.3, -0.4, -0.866]);
    }
});
