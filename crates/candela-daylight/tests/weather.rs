//! Weather readers: the real files of conformance/weather/ and the typed errors, which
//! must name the file and the line.

mod common;

use candela_daylight::weather::{
    parse_epw, parse_tmy3, parse_wea, parse_weather, read_epw, read_tmy3, read_weather, Coverage,
    Problem, WeatherUnits,
};
use common::*;

#[test]
fn real_tmy3_file() {
    let w = read_tmy3(weather_dir().join("723170TYA.CSV")).unwrap();
    assert_eq!(w.site.name, "GREENSBORO PIEDMONT TRIAD INT");
    assert_eq!(
        (
            w.site.latitude,
            w.site.longitude,
            w.site.time_zone,
            w.site.elevation
        ),
        (36.1, -79.95, -5.0, 273.0)
    );
    assert_eq!(w.records.len(), 8760);
    assert_eq!(w.units, WeatherUnits::Irradiance);
    let r = &w.records[0];
    assert_eq!((r.month, r.day, r.hour, r.line), (1, 1, 0.5, 3));
    assert_eq!(r.year, Some(1988));
    let last = w.records.last().unwrap();
    assert_eq!((last.month, last.day, last.hour), (12, 31, 23.5));
    // Line 14 (01/01/1988 12:00): GHI 261, DNI 3, DHI 260, dry bulb 11.7, dew point 10.6.
    let r = &w.records[11];
    assert_eq!(r.line, 14);
    assert_eq!(
        (r.global_horizontal, r.direct, r.diffuse),
        (Some(261.0), 3.0, 260.0)
    );
    assert_eq!((r.dry_bulb, r.dew_point), (Some(11.7), Some(10.6)));
}

#[test]
fn real_epw_file() {
    let w = read_epw(weather_dir().join("tmy_45.000_8.000_2005_2016.epw")).unwrap();
    assert_eq!(w.site.name, "unknown_unknown");
    assert_eq!(
        (
            w.site.latitude,
            w.site.longitude,
            w.site.time_zone,
            w.site.elevation
        ),
        (45.0, 8.0, 1.0, 250.0)
    );
    assert_eq!(w.records.len(), 8760);
    // Line 4000: 2013,6,16,8 with DNI 625.36 and DHI 160.00 (the file's CR LF endings).
    let r = w.records.iter().find(|r| r.line == 4000).unwrap();
    assert_eq!((r.month, r.day, r.hour), (6, 16, 7.5));
    assert_eq!((r.direct, r.diffuse), (625.36, 160.0));
    assert_eq!(r.dry_bulb, Some(23.35));
    assert_eq!(r.dew_point, Some(18.79));
    // read_weather recognises both formats.
    assert_eq!(
        read_weather(weather_dir().join("723170TYA.CSV"))
            .unwrap()
            .records
            .len(),
        8760
    );
}

#[test]
fn synthetic_files_read_and_agree() {
    let e = parse_epw(&epw_text(|_, _| {}), "syn.epw").unwrap();
    let t = parse_tmy3(&tmy3_text(|_, _| {}), "syn.csv").unwrap();
    let w = parse_wea(&wea_text(|_, _| {}), "syn.wea", Coverage::FullYear).unwrap();
    assert_eq!(t.site.name, "TEST, SITE");
    for x in [&e, &t, &w] {
        assert_eq!(x.records.len(), 8760);
        assert_eq!(
            (x.site.latitude, x.site.longitude, x.site.time_zone),
            (40.0, -105.0, -7.0)
        );
    }
    for ((a, b), c) in e.records.iter().zip(&t.records).zip(&w.records) {
        assert_eq!(
            (a.month, a.day, a.hour, a.direct, a.diffuse),
            (b.month, b.day, b.hour, b.direct, b.diffuse)
        );
        assert_eq!(
            (a.month, a.day, a.hour, a.direct, a.diffuse),
            (c.month, c.day, c.hour, c.direct, c.diffuse)
        );
    }
    // The .wea writer round-trips.
    let back = parse_wea(&e.to_wea(), "back.wea", Coverage::FullYear).unwrap();
    assert_eq!(back.site.longitude, e.site.longitude);
    assert_eq!(back.records.len(), 8760);
    assert!(back
        .records
        .iter()
        .zip(&e.records)
        .all(|(a, b)| a.direct == b.direct && a.hour == b.hour));
}

#[test]
fn leap_year_has_8784_rows() {
    // Insert February 29 (24 rows) after February 28 hour 24 (data row 59·24 − 1).
    let text = epw_text(|_, _| {});
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let feb28_end = 8 + 59 * 24 - 1;
    assert!(lines[feb28_end].starts_with("1999,2,28,24,"));
    let extra: Vec<String> = (1..=24)
        .map(|h| lines[feb28_end].replacen("1999,2,28,24,", &format!("2000,2,29,{h},"), 1))
        .collect();
    lines.splice(feb28_end + 1..feb28_end + 1, extra);
    let w = parse_epw(&lines.join("\n"), "leap.epw").unwrap();
    assert_eq!(w.records.len(), 8784);
    assert_eq!((w.records[59 * 24].month, w.records[59 * 24].day), (2, 29));
}

fn err_text(
    r: Result<candela_daylight::weather::Weather, candela_daylight::weather::WeatherError>,
) -> (String, Problem, usize) {
    let e = r.unwrap_err();
    (
        e.to_string(),
        e.problem().cloned().unwrap(),
        e.line().unwrap(),
    )
}

#[test]
fn missing_hour_names_file_and_line() {
    // Drop data row 100 (file line 109 of the EPW): row 101 comes instead.
    let text: String = epw_text(|_, _| {})
        .lines()
        .enumerate()
        .filter(|&(i, _)| i != 8 + 100)
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    let (msg, p, line) = err_text(parse_epw(&text, "gap.epw"));
    assert_eq!(line, 109, "{msg}");
    assert!(msg.starts_with("gap.epw:109: missing hour"), "{msg}");
    assert!(matches!(p, Problem::MissingHour { found: Some(_), .. }));
    // The same in TMY3 (row 100 is line 103) and .wea (line 107).
    let text: String = tmy3_text(|_, _| {})
        .lines()
        .enumerate()
        .filter(|&(i, _)| i != 2 + 100)
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    let (msg, _, line) = err_text(parse_tmy3(&text, "gap.csv"));
    assert_eq!(line, 103, "{msg}");
    assert!(
        msg.starts_with("gap.csv:103: missing hour: expected 01-05 hour 5"),
        "{msg}"
    );
    let text: String = wea_text(|_, _| {})
        .lines()
        .enumerate()
        .filter(|&(i, _)| i != 6 + 100)
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    let (msg, _, line) = err_text(parse_wea(&text, "gap.wea", Coverage::FullYear));
    assert_eq!(line, 107, "{msg}");
    // Without the full-year check a .wea may skip hours.
    assert!(parse_wea(&text, "gap.wea", Coverage::Increasing).is_ok());
    // A truncated file: the error points past the last row.
    let text: String = epw_text(|_, _| {})
        .lines()
        .take(8 + 8000)
        .map(|l| format!("{l}\n"))
        .collect();
    let (msg, p, line) = err_text(parse_epw(&text, "short.epw"));
    assert_eq!(line, 8 + 8000 + 1, "{msg}");
    assert!(
        matches!(p, Problem::MissingHour { found: None, .. }),
        "{msg}"
    );
    assert!(msg.contains("file ends before 11-30 hour 9"), "{msg}");
}

#[test]
fn duplicated_and_out_of_order_hours() {
    let (msg, p, line) = err_text(parse_epw(
        &epw_text(|i, f| {
            if i == 30 {
                f[3] = "6".into(); // row 30 is hour 7 of Jan 2; repeat hour 6
            }
        }),
        "dup.epw",
    ));
    assert_eq!(line, 39);
    assert!(matches!(p, Problem::Duplicate(_)), "{msg}");
    let (msg, p, line) = err_text(parse_tmy3(
        &tmy3_text(|i, f| {
            if i == 50 {
                f[0] = "01/01/1999".into();
            }
        }),
        "order.csv",
    ));
    assert_eq!(line, 53);
    assert!(matches!(p, Problem::OutOfOrder { .. }), "{msg}");
    let (msg, p, _) = err_text(parse_wea(
        &wea_text(|i, f| {
            if i == 10 {
                f[2] = "9.500".into(); // same as the row before
            }
        }),
        "dup.wea",
        Coverage::Increasing,
    ));
    assert!(matches!(p, Problem::Duplicate(_)), "{msg}");
}

#[test]
fn wrong_columns_names_file_and_line() {
    let (msg, p, line) = err_text(parse_epw(
        &epw_text(|i, f| {
            if i == 7 {
                f.truncate(20);
            }
        }),
        "cols.epw",
    ));
    assert_eq!(line, 16);
    assert!(
        msg.starts_with("cols.epw:16: wrong number of columns"),
        "{msg}"
    );
    assert!(matches!(p, Problem::Columns { found: 20, .. }));
    let (msg, _, line) = err_text(parse_tmy3(
        &tmy3_text(|i, f| {
            if i == 0 {
                f.push("extra".into());
            }
        }),
        "cols.csv",
    ));
    assert_eq!(line, 3);
    assert!(
        msg.starts_with("cols.csv:3: wrong number of columns: expected 15"),
        "{msg}"
    );
    let (msg, _, line) = err_text(parse_wea(
        &wea_text(|i, f| {
            if i == 3 {
                f.pop();
            }
        }),
        "cols.wea",
        Coverage::FullYear,
    ));
    assert_eq!(line, 10);
    assert!(
        msg.starts_with("cols.wea:10: wrong number of columns"),
        "{msg}"
    );
}

#[test]
fn nan_and_bad_numbers_name_file_and_line() {
    for (text, name, line) in [
        (
            epw_text(|i, f| {
                if i == 12 {
                    f[14] = "NaN".into();
                }
            }),
            "nan.epw",
            21,
        ),
        (
            tmy3_text(|i, f| {
                if i == 12 {
                    f[10] = "nan".into();
                }
            }),
            "nan.csv",
            15,
        ),
        (
            wea_text(|i, f| {
                if i == 12 {
                    f[3] = "inf".into();
                }
            }),
            "nan.wea",
            19,
        ),
    ] {
        let (msg, p, l) = err_text(parse_weather(&text, name));
        assert_eq!(l, line, "{msg}");
        assert!(msg.starts_with(&format!("{name}:{line}:")), "{msg}");
        assert!(msg.contains("not a finite number"), "{msg}");
        assert!(matches!(p, Problem::NotFinite { .. }));
    }
    let (msg, p, l) = err_text(parse_epw(
        &epw_text(|i, f| {
            if i == 5 {
                f[15] = "12.5x".into();
            }
        }),
        "bad.epw",
    ));
    assert_eq!(l, 14);
    assert!(matches!(p, Problem::NotANumber { .. }), "{msg}");
}

#[test]
fn negative_and_missing_irradiance() {
    let (msg, p, l) = err_text(parse_tmy3(
        &tmy3_text(|i, f| {
            if i == 9 {
                f[7] = "-9900".into();
            }
        }),
        "neg.csv",
    ));
    assert_eq!(l, 12);
    assert!(matches!(p, Problem::Negative { .. }), "{msg}");
    let (msg, p, l) = err_text(parse_epw(
        &epw_text(|i, f| {
            if i == 9 {
                f[15] = "9999".into();
            }
        }),
        "miss.epw",
    ));
    assert_eq!(l, 18);
    assert!(matches!(p, Problem::MissingValue { .. }), "{msg}");
    // "-0.00" (written by PVGIS) is zero, not negative.
    assert!(parse_epw(
        &epw_text(|i, f| {
            if i == 0 {
                f[14] = "-0.00".into();
            }
        }),
        "zero.epw"
    )
    .is_ok());
}

#[test]
fn header_errors() {
    let e = parse_epw("LOCATION,a,b\n", "h.epw")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("h.epw:1:"), "{e}");
    let e = parse_wea(
        "place x\nlatitude 40\nlongitude abc\ntime_zone 75\n",
        "h.wea",
        Coverage::Increasing,
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("h.wea:3:"), "{e}");
    let e = parse_epw(
        &epw_text(|_, _| {}).replace("DATA PERIODS,1,1,", "DATA PERIODS,1,4,"),
        "sub.epw",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("records per hour"), "{e}");
    let e = parse_tmy3(
        "1,\"x\",ST,-5,36,-80,1\nDate (MM/DD/YYYY),Time (HH:MM)\n",
        "t.csv",
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("t.csv:2:") && e.contains("DNI"), "{e}");
    let e = parse_wea(
        "place x\nlatitude 40\nlongitude 105\ntime_zone 105\nsite_elevation 1\nweather_data_file_units 1\n",
        "empty.wea",
        Coverage::Increasing,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("no data rows"), "{e}");
    let e = read_epw("/nonexistent/x.epw").unwrap_err().to_string();
    assert!(e.starts_with("/nonexistent/x.epw:"), "{e}");
}
