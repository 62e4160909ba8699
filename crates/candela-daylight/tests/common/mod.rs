//! Helpers shared by the integration tests: small weather files written here.

#![allow(dead_code)]

use std::path::PathBuf;

/// The real weather files of the conformance suite (`conformance/weather/`).
pub fn weather_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../conformance/weather")
}

pub const DAYS: [u32; 12] = [31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31];

/// (month, day, hour ending) of every hour of a 365-day year.
pub fn year_hours() -> Vec<(u32, u32, u32)> {
    let mut v = Vec::with_capacity(8760);
    for (m, &n) in DAYS.iter().enumerate() {
        for d in 1..=n {
            for h in 1..=24 {
                v.push((m as u32 + 1, d, h));
            }
        }
    }
    v
}

/// A synthetic direct normal and diffuse horizontal irradiance for an hour ending `h`.
pub fn fake_irradiance(h: u32) -> (f64, f64) {
    if (7..=18).contains(&h) {
        (100.0 + 30.0 * h as f64, 50.0 + 3.0 * h as f64)
    } else {
        (0.0, 0.0)
    }
}

/// An EPW file of one year; `edit(line_index, fields)` may change the data rows (0-based
/// index among data rows; the file line is index + 9).
pub fn epw_text(mut edit: impl FnMut(usize, &mut Vec<String>)) -> String {
    let mut s = String::from(
        "LOCATION,Testville,ST,XYZ,Synthetic,000000,40.00,-105.00,-7.0,1600\n\
         DESIGN CONDITIONS,0\nTYPICAL/EXTREME PERIODS,0\nGROUND TEMPERATURES,0\n\
         HOLIDAYS/DAYLIGHT SAVINGS,No,0,0,0\nCOMMENTS 1,synthetic\nCOMMENTS 2,none\n\
         DATA PERIODS,1,1,Data,Sunday, 1/ 1,12/31\n",
    );
    for (i, (m, d, h)) in year_hours().into_iter().enumerate() {
        let (dn, dh) = fake_irradiance(h);
        let mut f: Vec<String> = vec![
            "1999".into(),
            m.to_string(),
            d.to_string(),
            h.to_string(),
            "60".into(),
            "?9?9?9?9E0?9?9?9?9?9?9?9?9?9?9?9?9?9?9?9*9*9?9?9?9".into(),
            "12.5".into(),
            "3.5".into(),
            "50".into(),
            "83000".into(),
            "0".into(),
            "1415".into(),
            "300".into(),
            format!("{}", dh + dn * 0.5),
            format!("{dn}"),
            format!("{dh}"),
        ];
        f.extend((16..35).map(|_| "0".to_string()));
        edit(i, &mut f);
        s.push_str(&f.join(","));
        s.push('\n');
    }
    s
}

/// A TMY3 CSV file of one year; `edit` as for [`epw_text`] (file line = index + 3).
pub fn tmy3_text(mut edit: impl FnMut(usize, &mut Vec<String>)) -> String {
    let mut s = String::from(
        "999999,\"TEST, SITE\",ST,-7.0,40.000,-105.000,1600\n\
         Date (MM/DD/YYYY),Time (HH:MM),ETR (W/m^2),ETRN (W/m^2),GHI (W/m^2),GHI source,GHI uncert (%),DNI (W/m^2),DNI source,DNI uncert (%),DHI (W/m^2),DHI source,DHI uncert (%),Dry-bulb (C),Dew-point (C)\n",
    );
    for (i, (m, d, h)) in year_hours().into_iter().enumerate() {
        let (dn, dh) = fake_irradiance(h);
        let mut f: Vec<String> = vec![
            format!("{m:02}/{d:02}/1999"),
            format!("{h:02}:00"),
            "0".into(),
            "0".into(),
            format!("{}", dh + dn * 0.5),
            "1".into(),
            "0".into(),
            format!("{dn}"),
            "1".into(),
            "0".into(),
            format!("{dh}"),
            "1".into(),
            "0".into(),
            "12.5".into(),
            "3.5".into(),
        ];
        edit(i, &mut f);
        s.push_str(&f.join(","));
        s.push('\n');
    }
    s
}

/// A `.wea` file of one year (middle-of-hour times); `edit` as above (line = index + 7).
pub fn wea_text(mut edit: impl FnMut(usize, &mut Vec<String>)) -> String {
    let mut s = String::from(
        "place Testville_XYZ\nlatitude 40.00\nlongitude 105.00\ntime_zone 105\n\
         site_elevation 1600\nweather_data_file_units 1\n",
    );
    for (i, (m, d, h)) in year_hours().into_iter().enumerate() {
        let (dn, dh) = fake_irradiance(h);
        let mut f: Vec<String> = vec![
            m.to_string(),
            d.to_string(),
            format!("{:.3}", h as f64 - 0.5),
            format!("{dn}"),
            format!("{dh}"),
        ];
        edit(i, &mut f);
        s.push_str(&f.join(" "));
        s.push('\n');
    }
    s
}
