//! Any text as an hdrgen `.rsp` camera response, then the lookup table a merge builds
//! from it: `cargo +nightly fuzz run parse_rsp`. A response the reader accepts must rise
//! to a positive, finite `f(1)` and give a finite table, as the merge needs.
#![no_main]

use std::path::Path;

use candela_photo::Response;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(r) = Response::from_rsp(&text, Path::new("fuzz.rsp")) {
        for c in &r.curves {
            let (lo, hi) = (c.eval(0.0), c.eval(1.0));
            assert!(
                lo.is_finite() && hi.is_finite() && hi > lo && hi > 0.0,
                "accepted a response with f(0) = {lo:e}, f(1) = {hi:e}"
            );
        }
        for table in r.lut(256) {
            assert!(
                table.iter().all(|v| v.is_finite()),
                "accepted a response whose table is not finite"
            );
        }
        let _ = r.to_rsp();
    }
});
