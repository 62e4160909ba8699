//! No parser panics, whatever the bytes: arbitrary input and random edits of valid files.

mod common;

use candela_daylight::matrix::parse_matrix;
use candela_daylight::weather::{parse_epw, parse_tmy3, parse_wea, parse_weather, Coverage};
use proptest::prelude::*;

fn all_parsers(text: &str) {
    let _ = parse_weather(text, "fuzz");
    let _ = parse_epw(text, "fuzz.epw");
    let _ = parse_tmy3(text, "fuzz.csv");
    let _ = parse_wea(text, "fuzz.wea", Coverage::FullYear);
    let _ = parse_wea(text, "fuzz.wea", Coverage::Increasing);
    let _ = parse_matrix(text.as_bytes(), "fuzz.mtx");
}

/// The first `rows` data rows of a valid file (header included), as a seed to edit.
fn seed(text: String, header: usize, rows: usize) -> String {
    text.lines()
        .take(header + rows)
        .map(|l| format!("{l}\n"))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        all_parsers(&String::from_utf8_lossy(&bytes));
        let _ = parse_matrix(&bytes, "fuzz.mtx");
    }

    #[test]
    fn arbitrary_text_with_weather_words(
        parts in proptest::collection::vec(
            prop_oneof![
                Just("LOCATION,".to_string()), Just("place ".to_string()),
                Just("DATA PERIODS,1,1,".to_string()), Just("\n".to_string()),
                Just(",".to_string()), Just("NaN".to_string()), Just("-".to_string()),
                Just("#?RADIANCE\nNCOLS=1\nFORMAT=ascii\n\n".to_string()),
                "[0-9.eE+-]{1,8}", "[ -~]{0,12}",
            ],
            0..200,
        )
    ) {
        all_parsers(&parts.concat());
    }

    #[test]
    fn edits_of_valid_files(
        which in 0usize..3,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..3), 1..8),
    ) {
        let text = match which {
            0 => seed(common::epw_text(|_, _| {}), 8, 40),
            1 => seed(common::tmy3_text(|_, _| {}), 2, 40),
            _ => seed(common::wea_text(|_, _| {}), 6, 40),
        };
        let mut bytes = text.into_bytes();
        for (at, b, op) in edits {
            if bytes.is_empty() {
                break;
            }
            let i = at.index(bytes.len());
            match op {
                0 => bytes[i] = b,
                1 => { bytes.remove(i); }
                _ => bytes.insert(i, b),
            }
        }
        all_parsers(&String::from_utf8_lossy(&bytes));
    }
}

#[test]
fn huge_counts_in_a_matrix_header_do_not_allocate() {
    let m = b"#?RADIANCE\nNROWS=99999999999\nNCOLS=99999999999\nNCOMP=3\nFORMAT=float\n\n\0\0\0\0";
    assert!(parse_matrix(m, "big.mtx").is_err());
    let m =
        b"#?RADIANCE\nNCOLS=18446744073709551615\nNCOMP=18446744073709551615\nFORMAT=ascii\n\n1\n";
    assert!(parse_matrix(m, "big.mtx").is_err());
}
