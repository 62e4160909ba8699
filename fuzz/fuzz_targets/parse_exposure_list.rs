//! Any bytes as a bracket's exposure list (`file seconds` per line), read both ways (times
//! and OpenCV's 1/t): `cargo +nightly fuzz run parse_exposure_list`. The reader takes a
//! path, so each input is written to a scratch file first (put `TMPDIR` on a memory
//! file system for speed) and removed after.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use candela_photo::exposure::read_list;

fn scratch() -> &'static PathBuf {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let dir = std::env::temp_dir().join("candela-fuzz-lists");
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(format!("list-{}.txt", std::process::id()))
    })
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let path = scratch();
    std::fs::write(path, data).unwrap();
    for inverse in [false, true] {
        if let Ok(list) = read_list(path, inverse) {
            assert!(!list.is_empty());
            for (_, t) in list {
                assert!(t.is_finite() && t > 0.0, "accepted exposure time {t}");
            }
        }
    }
    let _ = std::fs::remove_file(path);
});
