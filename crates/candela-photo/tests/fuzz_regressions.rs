//! Hostile input to the photography readers: inputs the coverage-guided fuzz targets
//! (`fuzz/`, docs/fuzzing.md) found, and a short deterministic mutation run of the
//! exposure-list and `.rsp` readers (the long runs are the `parse_exposure_list` and
//! `parse_rsp` targets). Every input gives a result or a typed error naming the file and
//! line, never a panic; what is accepted is usable by the merge.

use std::path::Path;

use candela_photo::exposure::read_list;
use candela_photo::{Frame, PhotoError, Response};

/// Exposures whose PNG or JPEG header claims far more pixels than the file holds (an
/// 82-byte PNG claiming 4157 x 139271, a 527-byte JPEG claiming 18505 x 21060): refused
/// before the decoder allocates the picture, with the file named.
#[test]
fn frame_headers_larger_than_their_data_are_refused() {
    for (name, bytes, words) in [
        (
            "huge.png",
            &include_bytes!("fuzz_inputs/png_huge_ihdr.png")[..],
            "4157 x 139271 PNG",
        ),
        (
            "huge.jpg",
            &include_bytes!("fuzz_inputs/jpeg_huge_sof.jpg")[..],
            "18505 x 21060 JPEG",
        ),
    ] {
        let e = Frame::decode(Path::new(name), bytes).unwrap_err();
        assert!(matches!(e, PhotoError::Image(_)), "{e}");
        let text = e.to_string();
        assert!(text.contains(name) && text.contains(words), "{text}");
    }
}

/// Two 738- and 755-byte JPEGs (with an Adobe APP14 segment) on which the
/// `decode_frame` campaign's in-process leak check reported memory still held: the JPEG
/// decoder hands each colour component to a detached worker thread, and memory such a
/// thread holds while it exits is not scanned by LeakSanitizer. Run on their own, 300
/// to 1000 times, they report no leak, and without the sanitizer's quarantine resident
/// memory stays flat. Here: each decodes or fails with a typed error, quickly, many
/// times over.
#[test]
fn jpeg_worker_thread_inputs_decode_or_are_refused() {
    use std::time::{Duration, Instant};
    for (name, bytes) in [
        (
            "a.jpg",
            &include_bytes!("fuzz_inputs/jpeg_adobe_workers_a.jpg")[..],
        ),
        (
            "b.jpg",
            &include_bytes!("fuzz_inputs/jpeg_adobe_workers_b.jpg")[..],
        ),
    ] {
        let start = Instant::now();
        for _ in 0..50 {
            if let Err(e) = Frame::decode(Path::new(name), bytes) {
                assert!(matches!(e, PhotoError::Image(_)), "{e}");
                assert!(e.to_string().contains(name), "{e}");
            }
        }
        assert!(start.elapsed() < Duration::from_secs(20), "{name}");
    }
}

/// xorshift64: a fixed sequence, so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const PIECES: &[&str] = &[
    " ", "\n", "#", "/", "0", "-", "1e308", "-1e308", "1e-320", "nan", "inf", "20", "1/0", "\u{a0}",
];

fn mutate(rng: &mut Rng, src: &str) -> String {
    let mut v: Vec<char> = src.chars().collect();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(v.len() + 1);
        match rng.below(4) {
            0 if at < v.len() => v[at] = char::from(b"0123456789.-+e /#\n"[rng.below(18)]),
            1 if at < v.len() => {
                let n = rng.below(6).min(v.len() - at);
                v.drain(at..at + n);
            }
            2 => {
                let p = PIECES[rng.below(PIECES.len())];
                v.splice(at..at, p.chars());
            }
            _ => v.truncate(at),
        }
    }
    v.into_iter().collect()
}

#[test]
fn mutated_rsp_files_are_usable_or_refused() {
    let corpus = [
        "3 0.01 0.6 -0.2 0.59\n3 0.02 0.5 0.0 0.48\n2 0 0.8 0.2\n",
        "# one curve for all channels\n1 0 1\n",
        "5 1e-3 2.1e-1 3.3e-1 -4.1e-1 2.2e-1 6.5e-1\n",
    ];
    let mut rng = Rng(0x5DEE_CE66_D1CE_4E5B);
    let (mut ok, mut errors) = (0, 0);
    for round in 0..4000 {
        let text = mutate(&mut rng, corpus[round % corpus.len()]);
        match Response::from_rsp(&text, Path::new("m.rsp")) {
            Ok(r) => {
                for c in &r.curves {
                    let (lo, hi) = (c.eval(0.0), c.eval(1.0));
                    assert!(hi > lo && hi > 0.0 && hi.is_finite(), "{text:?}");
                }
                assert!(
                    r.lut(256).iter().flatten().all(|v| v.is_finite()),
                    "{text:?}"
                );
                ok += 1;
            }
            Err(e) => {
                assert!(matches!(e, PhotoError::Syntax { .. }), "{text:?}: {e}");
                assert!(e.to_string().starts_with("m.rsp:"), "{e}");
                errors += 1;
            }
        }
    }
    assert!(ok > 100 && errors > 100, "ok {ok} errors {errors}");
}

#[test]
fn mutated_exposure_lists_are_usable_or_refused() {
    let corpus = [
        "a.jpg 1/30\nb.jpg 0.125\n# comment\nc.jpg 5e-1\n",
        "img_0.png 30\nimg_1.png 8\nimg_2.png 2 # 1/t\n",
    ];
    let dir = std::env::temp_dir().join(format!("candela-list-mutations-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("list.txt");
    let mut rng = Rng(0x2545_F491_4F6C_DD1D);
    let (mut ok, mut errors) = (0, 0);
    for round in 0..1500 {
        let text = mutate(&mut rng, corpus[round % corpus.len()]);
        std::fs::write(&path, &text).unwrap();
        for inverse in [false, true] {
            match read_list(&path, inverse) {
                Ok(list) => {
                    assert!(!list.is_empty());
                    assert!(
                        list.iter().all(|(_, t)| t.is_finite() && *t > 0.0),
                        "{text:?}"
                    );
                    ok += 1;
                }
                Err(e) => {
                    assert!(matches!(e, PhotoError::Syntax { .. }), "{text:?}: {e}");
                    assert!(e.to_string().contains("list.txt:"), "{e}");
                    errors += 1;
                }
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(ok > 100 && errors > 100, "ok {ok} errors {errors}");
}
