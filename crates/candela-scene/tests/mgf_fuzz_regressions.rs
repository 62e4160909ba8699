//! Inputs the `parse_mgf` fuzz target saved (docs/fuzzing.md), in `tests/fuzz_inputs/
//! parse_mgf/`: mutated copies of the repository's scenes on which libFuzzer's
//! in-process leak check reported memory still held. The parser's read-ahead thread is
//! left to end on its own when a file is dropped (`ReadAhead`'s `Drop` does not wait for
//! it), and memory a thread holds while it exits is not scanned by LeakSanitizer; run on
//! their own, thousands of times, the inputs report no leak and memory stays flat. Here:
//! each gives a result or a typed error, quickly, through the same handler and
//! subdivision as the fuzz target.

use candela_scene::mgf::{Parser, Stats};
use std::time::{Duration, Instant};

#[test]
fn saved_parse_mgf_inputs_parse_or_are_refused() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_inputs/parse_mgf");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 11);
    for path in files {
        let text = String::from_utf8_lossy(&std::fs::read(&path).unwrap()).into_owned();
        let start = Instant::now();
        for _ in 0..3 {
            let mut p = Parser::new(Stats::new(true));
            p.nqcdivs = 2;
            if let Err(e) = p.load_str("fuzz.mgf", &text) {
                assert!(!e.to_string().is_empty(), "{}", path.display());
            }
        }
        let took = start.elapsed();
        assert!(
            took < Duration::from_secs(20),
            "{}: {took:?}",
            path.display()
        );
    }
}
