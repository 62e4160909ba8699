//! Weather files for climate-based daylight: EnergyPlus EPW, NREL TMY3 CSV and Radiance
//! (DAYSIM) `.wea`.
//!
//! Every reader returns a [`Weather`]: the site from the file header and one
//! [`WeatherRecord`] per time step with the direct and diffuse values the sky needs.
//!
//! **Time convention.** EPW field 4 and TMY3 `Time (HH:MM)` give the *hour ending*: hour
//! `h` (1..24) holds the values measured from `h−1` to `h` o'clock, local standard time (no
//! daylight saving). Radiance's `epw2wea` writes that step as `h − 0.5` (the middle of the
//! hour) and `gendaymtx` puts the sun where it is at that instant; the readers here do the
//! same, so [`WeatherRecord::hour`] is `h − 0.5` for EPW and TMY3 and the hour as written
//! for `.wea`.
//!
//! **Checks** (each a [`WeatherError`] naming the file and the 1-based line):
//! * a year of hourly rows in calendar order: January 1 hour 1 to December 31 hour 24,
//!   8760 rows, or 8784 when February 29 is present; a missing, duplicated or out-of-order
//!   hour is an error (`.wea` files, which gendaymtx reads as any list of time steps, need
//!   only increasing times unless [`Coverage::FullYear`] is asked for);
//! * the number of fields of every data row (EPW: the same count on every row, between 16
//!   and the 35 of the EnergyPlus Auxiliary Programs specification; TMY3: the count of the
//!   column-name row; `.wea`: five);
//! * numbers that do not parse or are not finite (`NaN`, `inf`);
//! * negative irradiance, and the EPW missing-value code 9999 in the irradiance fields.
//!
//! Only hourly files are read (EPW `DATA PERIODS` with one record per hour).

use std::fmt;
use std::path::Path;

use candela_scene::sky::Site;

/// Where the weather was recorded, from the file header.
#[derive(Debug, Clone, PartialEq)]
pub struct WeatherSite {
    /// Station or place name (EPW `city_country` as epw2wea writes it, TMY3 station name,
    /// `.wea` `place`).
    pub name: String,
    /// Degrees north.
    pub latitude: f64,
    /// Degrees east (west negative; `.wea` files store degrees west, converted here).
    pub longitude: f64,
    /// Time zone of the standard-time clock, hours east of Greenwich (−5 for EST; `.wea`
    /// files store the standard meridian in degrees west, converted here).
    pub time_zone: f64,
    /// Metres above sea level.
    pub elevation: f64,
}

impl WeatherSite {
    /// The site as `candela_scene::sky` takes it for [`sun_position`](candela_scene::sky::sun_position).
    pub fn site(&self) -> Site {
        Site {
            latitude: self.latitude,
            longitude: self.longitude,
            time_zone: self.time_zone,
        }
    }
}

/// What the two values of a record are (Radiance `.wea` `weather_data_file_units`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeatherUnits {
    /// Direct normal and diffuse horizontal irradiance, W/m² (`.wea` units 1; EPW, TMY3).
    Irradiance,
    /// Direct *horizontal* and diffuse horizontal irradiance, W/m² (`.wea` units 2;
    /// gendaymtx divides the direct value by the sine of the sun altitude).
    HorizontalIrradiance,
    /// Direct normal and diffuse horizontal illuminance, lux (`.wea` units 3).
    Illuminance,
}

impl WeatherUnits {
    /// The `.wea` header code (1, 2 or 3).
    pub fn wea_code(self) -> u32 {
        match self {
            WeatherUnits::Irradiance => 1,
            WeatherUnits::HorizontalIrradiance => 2,
            WeatherUnits::Illuminance => 3,
        }
    }
}

/// One time step.
#[derive(Debug, Clone, PartialEq)]
pub struct WeatherRecord {
    /// Year written in the row (EPW, TMY3; typical years mix years month by month), if any.
    pub year: Option<i32>,
    /// Month, 1..12.
    pub month: u32,
    /// Day of the month.
    pub day: u32,
    /// Local standard time (hours) at which the sky is evaluated: `h − 0.5` for EPW/TMY3
    /// hour `h` (the middle of the hour ending at `h`, as epw2wea and gendaymtx take it),
    /// the value as written for `.wea`.
    pub hour: f64,
    /// Direct value (see [`Weather::units`]; direct normal irradiance W/m² for EPW/TMY3).
    pub direct: f64,
    /// Diffuse horizontal value (W/m² for EPW/TMY3).
    pub diffuse: f64,
    /// Global horizontal irradiance, W/m² (EPW field 14, TMY3 `GHI`), if the file has it.
    pub global_horizontal: Option<f64>,
    /// Dry-bulb temperature, °C (EPW field 7, TMY3 `Dry-bulb`), if the file has it.
    pub dry_bulb: Option<f64>,
    /// Dew-point temperature, °C (EPW field 8, TMY3 `Dew-point`), if the file has it and
    /// it is not the missing-value code (EPW 99.9, TMY3 −9900).
    pub dew_point: Option<f64>,
    /// 1-based line of the file the record came from.
    pub line: usize,
}

/// Site and time steps of a weather file.
#[derive(Debug, Clone, PartialEq)]
pub struct Weather {
    /// File name as given to the reader (used in error messages).
    pub source: String,
    /// Site from the header.
    pub site: WeatherSite,
    /// What `direct` and `diffuse` hold.
    pub units: WeatherUnits,
    /// The time steps in file order.
    pub records: Vec<WeatherRecord>,
}

/// A date and hour as a file writes it, for error messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stamp {
    /// Month, 1..12.
    pub month: u32,
    /// Day of the month.
    pub day: u32,
    /// Hour as written (hour ending for EPW/TMY3).
    pub hour: f64,
}

impl fmt::Display for Stamp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:02}-{:02} hour {}", self.month, self.day, self.hour)
    }
}

/// What is wrong at a line.
#[derive(Debug, Clone, PartialEq)]
pub enum Problem {
    /// The header is not what the format requires.
    Header(String),
    /// A data row with the wrong number of fields.
    Columns {
        /// What the format or the file's first row asks for.
        expected: String,
        /// Fields in the row.
        found: usize,
    },
    /// A field that is not a number.
    NotANumber {
        /// Which field.
        field: &'static str,
        /// Its text.
        text: String,
    },
    /// A field that parses to NaN or infinity.
    NotFinite {
        /// Which field.
        field: &'static str,
        /// Its text.
        text: String,
    },
    /// Negative irradiance or illuminance.
    Negative {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The EPW missing-value code (9999) where a value is needed.
    MissingValue {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A date or hour that does not exist (month 13, April 31, hour 25).
    BadDate(String),
    /// An hour of the year is not there: `expected` should come next, `found` came instead
    /// (`None`: the file ended).
    MissingHour {
        /// The hour that should come next (hour ending for EPW and TMY3).
        expected: Stamp,
        /// The hour found instead, `None` at the end of the file.
        found: Option<Stamp>,
    },
    /// The same hour twice.
    Duplicate(Stamp),
    /// An hour earlier than the one before it.
    OutOfOrder {
        /// The row before.
        previous: Stamp,
        /// This row.
        found: Stamp,
    },
    /// No data rows at all.
    Empty,
    /// Something this reader does not read (sub-hourly EPW).
    Unsupported(String),
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::Header(s) => write!(f, "bad header: {s}"),
            Problem::Columns { expected, found } => {
                write!(
                    f,
                    "wrong number of columns: expected {expected}, found {found}"
                )
            }
            Problem::NotANumber { field, text } => write!(f, "{field}: '{text}' is not a number"),
            Problem::NotFinite { field, text } => {
                write!(f, "{field}: '{text}' is not a finite number")
            }
            Problem::Negative { field, value } => write!(f, "{field}: negative value {value}"),
            Problem::MissingValue { field, value } => {
                write!(f, "{field}: missing-value code {value}")
            }
            Problem::BadDate(s) => write!(f, "bad date or hour: {s}"),
            Problem::MissingHour { expected, found } => match found {
                Some(s) => write!(f, "missing hour: expected {expected}, found {s}"),
                None => write!(f, "missing hour: file ends before {expected}"),
            },
            Problem::Duplicate(s) => write!(f, "duplicated hour {s}"),
            Problem::OutOfOrder { previous, found } => {
                write!(f, "hour out of order: {found} after {previous}")
            }
            Problem::Empty => write!(f, "no data rows"),
            Problem::Unsupported(s) => write!(f, "unsupported: {s}"),
        }
    }
}

/// Why a weather file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum WeatherError {
    /// The file could not be opened or read.
    #[error("{file}: {source}")]
    Io {
        /// File name as given.
        file: String,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// The contents are wrong at `line` (1-based).
    #[error("{file}:{line}: {problem}")]
    Parse {
        /// File name as given.
        file: String,
        /// 1-based line (the line after the last row when hours are missing at the end).
        line: usize,
        /// What is wrong.
        problem: Problem,
    },
}

impl WeatherError {
    /// The problem, for a parse error.
    pub fn problem(&self) -> Option<&Problem> {
        match self {
            WeatherError::Parse { problem, .. } => Some(problem),
            WeatherError::Io { .. } => None,
        }
    }

    /// The 1-based line, for a parse error.
    pub fn line(&self) -> Option<usize> {
        match self {
            WeatherError::Parse { line, .. } => Some(*line),
            WeatherError::Io { .. } => None,
        }
    }
}

/// How much of the calendar the time steps must cover.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Coverage {
    /// Every hour of one year in order (8760 rows, 8784 with February 29).
    FullYear,
    /// Strictly increasing (month, day, hour); any number of steps (what gendaymtx reads).
    Increasing,
}

/// The file formats read here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeatherFormat {
    /// EnergyPlus weather (EnergyPlus Auxiliary Programs, "EnergyPlus Weather File (EPW)
    /// Data Dictionary").
    Epw,
    /// NREL TMY3 CSV (Wilcox and Marion 2008, NREL/TP-581-43156).
    Tmy3,
    /// Radiance/DAYSIM weather tape, as gendaymtx reads it.
    Wea,
}

impl WeatherFormat {
    /// Guess from the contents: `LOCATION,` starts an EPW file, `place ` a `.wea`, anything
    /// else is taken for TMY3.
    pub fn sniff(text: &str) -> WeatherFormat {
        let t = text.trim_start_matches('\u{feff}').trim_start();
        if t.starts_with("LOCATION,") {
            WeatherFormat::Epw
        } else if t.starts_with("place") {
            WeatherFormat::Wea
        } else {
            WeatherFormat::Tmy3
        }
    }
}

/// Reads a weather file of any of the three formats ([`WeatherFormat::sniff`]), EPW and TMY3
/// with [`Coverage::FullYear`], `.wea` with [`Coverage::Increasing`] as gendaymtx.
pub fn read_weather(path: impl AsRef<Path>) -> Result<Weather, WeatherError> {
    let (name, text) = read_text(path.as_ref())?;
    parse_weather(&text, &name)
}

/// [`read_weather`] on text already in memory; `name` is used in error messages.
pub fn parse_weather(text: &str, name: &str) -> Result<Weather, WeatherError> {
    match WeatherFormat::sniff(text) {
        WeatherFormat::Epw => parse_epw(text, name),
        WeatherFormat::Tmy3 => parse_tmy3(text, name),
        WeatherFormat::Wea => parse_wea(text, name, Coverage::Increasing),
    }
}

/// Reads an EPW file (one record per hour, a full year).
pub fn read_epw(path: impl AsRef<Path>) -> Result<Weather, WeatherError> {
    let (name, text) = read_text(path.as_ref())?;
    parse_epw(&text, &name)
}

/// Reads a TMY3 CSV file (a full year).
pub fn read_tmy3(path: impl AsRef<Path>) -> Result<Weather, WeatherError> {
    let (name, text) = read_text(path.as_ref())?;
    parse_tmy3(&text, &name)
}

/// Reads a Radiance `.wea` weather tape.
pub fn read_wea(path: impl AsRef<Path>, coverage: Coverage) -> Result<Weather, WeatherError> {
    let (name, text) = read_text(path.as_ref())?;
    parse_wea(&text, &name, coverage)
}

fn read_text(path: &Path) -> Result<(String, String), WeatherError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| WeatherError::Io {
        file: name.clone(),
        source,
    })?;
    // Weather files are ASCII; stray Latin-1 bytes in names or comments are kept readable.
    let text = String::from_utf8(bytes)
        .unwrap_or_else(|e| e.into_bytes().iter().map(|&b| b as char).collect());
    Ok((name, text))
}

/// Lines with their 1-based numbers, line ends CR LF, LF or CR.
fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.trim_start_matches('\u{feff}')
        .split('\n')
        .map(|l| l.strip_suffix('\r').unwrap_or(l))
        .enumerate()
        .map(|(i, l)| (i + 1, l))
}

struct Ctx<'a> {
    file: &'a str,
}

impl Ctx<'_> {
    fn err(&self, line: usize, problem: Problem) -> WeatherError {
        WeatherError::Parse {
            file: self.file.to_string(),
            line,
            problem,
        }
    }

    fn number(&self, line: usize, field: &'static str, text: &str) -> Result<f64, WeatherError> {
        let t = text.trim();
        let t = t.strip_prefix('+').unwrap_or(t);
        // Only plain decimal numbers: Rust's parser would also take "inf" and "NaN".
        let plain = !t.is_empty()
            && t.bytes()
                .all(|b| b.is_ascii_digit() || matches!(b, b'.' | b'-' | b'e' | b'E' | b'+'))
            && t.bytes().any(|b| b.is_ascii_digit());
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() && plain => Ok(v),
            Ok(_) => Err(self.err(
                line,
                Problem::NotFinite {
                    field,
                    text: text.trim().to_string(),
                },
            )),
            Err(_) => Err(self.err(
                line,
                Problem::NotANumber {
                    field,
                    text: text.trim().to_string(),
                },
            )),
        }
    }

    fn integer(&self, line: usize, field: &'static str, text: &str) -> Result<i64, WeatherError> {
        let v = self.number(line, field, text)?;
        if v.fract() != 0.0 || v.abs() > 1e9 {
            return Err(self.err(
                line,
                Problem::NotANumber {
                    field,
                    text: text.trim().to_string(),
                },
            ));
        }
        Ok(v as i64)
    }

    fn irradiance(
        &self,
        line: usize,
        field: &'static str,
        text: &str,
        missing_code: Option<f64>,
    ) -> Result<f64, WeatherError> {
        let v = self.number(line, field, text)?;
        if let Some(code) = missing_code {
            if v >= code {
                return Err(self.err(line, Problem::MissingValue { field, value: v }));
            }
        }
        if v < 0.0 {
            return Err(self.err(line, Problem::Negative { field, value: v }));
        }
        Ok(v)
    }

    fn header(&self, line: usize, msg: impl Into<String>) -> WeatherError {
        self.err(line, Problem::Header(msg.into()))
    }
}

/// Days in a month, February with 29 (whether the year is a leap year is decided by the
/// file: February 29 present or not).
fn days_in_month(month: u32) -> u32 {
    match month {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 => 29,
        _ => 0,
    }
}

fn check_date(ctx: &Ctx, line: usize, month: i64, day: i64) -> Result<(u32, u32), WeatherError> {
    if !(1..=12).contains(&month) || day < 1 || day > days_in_month(month as u32) as i64 {
        return Err(ctx.err(line, Problem::BadDate(format!("month {month} day {day}"))));
    }
    Ok((month as u32, day as u32))
}

/// Follows an hourly year: hour-ending stamps (month, day, 1..24) in calendar order.
struct HourlyYear {
    prev: Option<(u32, u32, u32)>,
}

impl HourlyYear {
    fn stamp(t: (u32, u32, u32)) -> Stamp {
        Stamp {
            month: t.0,
            day: t.1,
            hour: t.2 as f64,
        }
    }

    /// The hours that may come after `p` (two after February 28 hour 24).
    fn successors(p: Option<(u32, u32, u32)>) -> [Option<(u32, u32, u32)>; 2] {
        match p {
            None => [Some((1, 1, 1)), None],
            Some((m, d, h)) if h < 24 => [Some((m, d, h + 1)), None],
            Some((2, 28, _)) => [Some((2, 29, 1)), Some((3, 1, 1))],
            Some((12, 31, _)) => [None, None],
            Some((m, d, _)) => {
                let last = if m == 2 { 29 } else { days_in_month(m) };
                if d < last {
                    [Some((m, d + 1, 1)), None]
                } else {
                    [Some((m + 1, 1, 1)), None]
                }
            }
        }
    }

    fn push(&mut self, ctx: &Ctx, line: usize, t: (u32, u32, u32)) -> Result<(), WeatherError> {
        let next = Self::successors(self.prev);
        if next.contains(&Some(t)) {
            self.prev = Some(t);
            return Ok(());
        }
        let found = Self::stamp(t);
        if let Some(p) = self.prev {
            if p == t {
                return Err(ctx.err(line, Problem::Duplicate(found)));
            }
            if t < p {
                return Err(ctx.err(
                    line,
                    Problem::OutOfOrder {
                        previous: Self::stamp(p),
                        found,
                    },
                ));
            }
        }
        // The first candidate is the hour that should have come (after February 28 that is
        // February 29 only if the row is not in March already: then March 1 is missing).
        let expected = match next {
            [Some(a), Some(b)] => {
                if t > b {
                    b
                } else {
                    a
                }
            }
            [Some(a), None] => a,
            _ => {
                return Err(ctx.err(
                    line,
                    Problem::BadDate(format!("{found} after December 31 hour 24")),
                ))
            }
        };
        Err(ctx.err(
            line,
            Problem::MissingHour {
                expected: Self::stamp(expected),
                found: Some(found),
            },
        ))
    }

    fn finish(&self, ctx: &Ctx, end_line: usize) -> Result<(), WeatherError> {
        match Self::successors(self.prev) {
            [None, None] => Ok(()),
            [Some(e), _] | [None, Some(e)] => Err(ctx.err(
                end_line,
                if self.prev.is_none() {
                    Problem::Empty
                } else {
                    Problem::MissingHour {
                        expected: Self::stamp(e),
                        found: None,
                    }
                },
            )),
        }
    }
}

/// Splits one CSV line into fields, honouring double quotes (`"a, b"` is one field).
fn csv_fields(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// Parses EPW text (EnergyPlus Auxiliary Programs, EPW data dictionary): `LOCATION,city,
/// state,country,source,WMO,latitude,longitude,time zone,elevation`, then header lines up to
/// `DATA PERIODS` (the eighth line), then hourly rows whose fields 2–4 are month, day and
/// hour ending, fields 7 and 8 the dry-bulb and dew-point temperatures, fields 14–16 global horizontal, direct
/// normal and diffuse horizontal irradiance (Wh/m² over the hour, read as mean W/m²).
/// The site name is `city_country` as epw2wea writes it.
pub fn parse_epw(text: &str, name: &str) -> Result<Weather, WeatherError> {
    let ctx = Ctx { file: name };
    let mut lines = numbered_lines(text);
    let (l1, loc) = lines.next().unwrap_or((1, ""));
    let f = csv_fields(loc);
    if f.first().map(|s| s.trim()) != Some("LOCATION") {
        return Err(ctx.header(l1, "an EPW file starts with LOCATION"));
    }
    if f.len() < 10 {
        return Err(ctx.err(
            l1,
            Problem::Columns {
                expected: "10 LOCATION fields".into(),
                found: f.len(),
            },
        ));
    }
    let site = WeatherSite {
        name: format!("{}_{}", f[1].trim(), f[3].trim()),
        latitude: ctx.number(l1, "latitude", &f[6])?,
        longitude: ctx.number(l1, "longitude", &f[7])?,
        time_zone: ctx.number(l1, "time zone", &f[8])?,
        elevation: ctx.number(l1, "elevation", &f[9])?,
    };
    check_site(&ctx, l1, &site)?;
    // Header lines up to DATA PERIODS (line 8 in the specification).
    let mut last_header = l1;
    loop {
        let Some((ln, l)) = lines.next() else {
            return Err(ctx.header(last_header + 1, "no DATA PERIODS line"));
        };
        last_header = ln;
        if l.starts_with("DATA PERIODS") {
            let f = csv_fields(l);
            let per_hour = f.get(2).map(|s| s.trim()).unwrap_or("");
            match per_hour.parse::<u32>() {
                Ok(1) => {}
                Ok(n) => {
                    return Err(ctx.err(
                        ln,
                        Problem::Unsupported(format!(
                            "{n} records per hour (only hourly EPW files are read)"
                        )),
                    ))
                }
                Err(_) => return Err(ctx.header(ln, "DATA PERIODS: records per hour")),
            }
            break;
        }
        if ln >= 8 {
            return Err(ctx.header(ln, "line 8 of an EPW file must be DATA PERIODS"));
        }
    }
    let mut records = Vec::with_capacity(8784);
    let mut year = HourlyYear { prev: None };
    let mut ncols = None;
    let mut rows = DataRows::new(lines, last_header + 1);
    while let Some((ln, l)) = rows.next(&ctx)? {
        let f: Vec<&str> = l.split(',').collect();
        let n = *ncols.get_or_insert(f.len());
        if f.len() != n || !(16..=35).contains(&f.len()) {
            return Err(ctx.err(
                ln,
                Problem::Columns {
                    expected: if (16..=35).contains(&n) {
                        format!("{n} (as the first data row)")
                    } else {
                        "16 to 35".into()
                    },
                    found: f.len(),
                },
            ));
        }
        let y = ctx.integer(ln, "year", f[0])?;
        let mo = ctx.integer(ln, "month", f[1])?;
        let da = ctx.integer(ln, "day", f[2])?;
        let hr = ctx.integer(ln, "hour", f[3])?;
        let (month, day) = check_date(&ctx, ln, mo, da)?;
        if !(1..=24).contains(&hr) {
            return Err(ctx.err(ln, Problem::BadDate(format!("hour {hr} (1..24)"))));
        }
        year.push(&ctx, ln, (month, day, hr as u32))?;
        let dry_bulb = ctx.number(ln, "dry bulb temperature", f[6])?;
        let dew_point = Some(ctx.number(ln, "dew point temperature", f[7])?).filter(|&t| t < 99.9);
        let ghi = ctx.irradiance(ln, "global horizontal radiation", f[13], Some(9999.0))?;
        let dni = ctx.irradiance(ln, "direct normal radiation", f[14], Some(9999.0))?;
        let dhi = ctx.irradiance(ln, "diffuse horizontal radiation", f[15], Some(9999.0))?;
        records.push(WeatherRecord {
            year: Some(y as i32),
            month,
            day,
            hour: hr as f64 - 0.5,
            direct: dni,
            diffuse: dhi,
            global_horizontal: Some(ghi),
            dry_bulb: Some(dry_bulb),
            dew_point,
            line: ln,
        });
    }
    year.finish(&ctx, rows.end)?;
    Ok(Weather {
        source: name.to_string(),
        site,
        units: WeatherUnits::Irradiance,
        records,
    })
}

/// The non-blank data lines; blank lines may only trail the last row.
struct DataRows<'a, I: Iterator<Item = (usize, &'a str)>> {
    lines: I,
    blank: Option<usize>,
    /// Line after the last data row (where a missing hour is reported).
    end: usize,
}

impl<'a, I: Iterator<Item = (usize, &'a str)>> DataRows<'a, I> {
    fn new(lines: I, start: usize) -> Self {
        DataRows {
            lines,
            blank: None,
            end: start,
        }
    }

    fn next(&mut self, ctx: &Ctx) -> Result<Option<(usize, &'a str)>, WeatherError> {
        for (ln, l) in self.lines.by_ref() {
            if l.trim().is_empty() {
                self.blank.get_or_insert(ln);
                continue;
            }
            if let Some(b) = self.blank {
                return Err(ctx.header(b, "blank line between data rows"));
            }
            self.end = ln + 1;
            return Ok(Some((ln, l)));
        }
        Ok(None)
    }
}

fn check_site(ctx: &Ctx, line: usize, s: &WeatherSite) -> Result<(), WeatherError> {
    if !(-90.0..=90.0).contains(&s.latitude) {
        return Err(ctx.header(line, format!("latitude {} outside -90..90", s.latitude)));
    }
    if !(-180.0..=180.0).contains(&s.longitude) {
        return Err(ctx.header(line, format!("longitude {} outside -180..180", s.longitude)));
    }
    if !(-14.0..=14.0).contains(&s.time_zone) {
        return Err(ctx.header(line, format!("time zone {} h outside -14..14", s.time_zone)));
    }
    Ok(())
}

/// Parses TMY3 CSV text (NREL/TP-581-43156, Wilcox and Marion 2008): line 1 `USAF,"name",
/// state,time zone,latitude,longitude,elevation`; line 2 the column names; then 8760 rows
/// `MM/DD/YYYY,HH:MM,...` with `HH:MM` the hour ending (01:00..24:00). Columns are found by
/// their names `DNI (W/m^2)`, `DHI (W/m^2)` (required), `GHI (W/m^2)` and `Dry-bulb (C)`;
/// every row must have as many fields as line 2.
pub fn parse_tmy3(text: &str, name: &str) -> Result<Weather, WeatherError> {
    let ctx = Ctx { file: name };
    let mut lines = numbered_lines(text);
    let (l1, head) = lines.next().unwrap_or((1, ""));
    let f = csv_fields(head);
    if f.len() < 7 {
        return Err(ctx.err(
            l1,
            Problem::Columns {
                expected:
                    "7 site fields (USAF, name, state, time zone, latitude, longitude, elevation)"
                        .into(),
                found: f.len(),
            },
        ));
    }
    let site = WeatherSite {
        name: f[1].trim().to_string(),
        time_zone: ctx.number(l1, "time zone", &f[3])?,
        latitude: ctx.number(l1, "latitude", &f[4])?,
        longitude: ctx.number(l1, "longitude", &f[5])?,
        elevation: ctx.number(l1, "elevation", &f[6])?,
    };
    check_site(&ctx, l1, &site)?;
    let Some((l2, cols)) = lines.next() else {
        return Err(ctx.header(l1 + 1, "no column-name line"));
    };
    let names: Vec<String> = csv_fields(cols)
        .into_iter()
        .map(|s| s.trim().to_string())
        .collect();
    let find = |key: &str| names.iter().position(|n| n.eq_ignore_ascii_case(key));
    let need =
        |key: &str| find(key).ok_or_else(|| ctx.header(l2, format!("no column named '{key}'")));
    let c_date = need("Date (MM/DD/YYYY)")?;
    let c_time = need("Time (HH:MM)")?;
    let c_dni = need("DNI (W/m^2)")?;
    let c_dhi = need("DHI (W/m^2)")?;
    let c_ghi = find("GHI (W/m^2)");
    let c_dry = find("Dry-bulb (C)");
    let c_dew = find("Dew-point (C)");
    let mut records = Vec::with_capacity(8784);
    let mut year = HourlyYear { prev: None };
    let mut rows = DataRows::new(lines, l2 + 1);
    while let Some((ln, l)) = rows.next(&ctx)? {
        let f: Vec<&str> = l.split(',').collect();
        if f.len() != names.len() {
            return Err(ctx.err(
                ln,
                Problem::Columns {
                    expected: format!("{} (as the column-name line)", names.len()),
                    found: f.len(),
                },
            ));
        }
        let date: Vec<&str> = f[c_date].trim().split('/').collect();
        if date.len() != 3 {
            return Err(ctx.err(
                ln,
                Problem::BadDate(format!("'{}' is not MM/DD/YYYY", f[c_date].trim())),
            ));
        }
        let mo = ctx.integer(ln, "month", date[0])?;
        let da = ctx.integer(ln, "day", date[1])?;
        let y = ctx.integer(ln, "year", date[2])?;
        let (month, day) = check_date(&ctx, ln, mo, da)?;
        let time: Vec<&str> = f[c_time].trim().split(':').collect();
        if time.len() != 2 || ctx.integer(ln, "minute", time[1])? != 0 {
            return Err(ctx.err(
                ln,
                Problem::BadDate(format!("'{}' is not HH:00", f[c_time].trim())),
            ));
        }
        let hr = ctx.integer(ln, "hour", time[0])?;
        if !(1..=24).contains(&hr) {
            return Err(ctx.err(ln, Problem::BadDate(format!("hour {hr} (01:00..24:00)"))));
        }
        year.push(&ctx, ln, (month, day, hr as u32))?;
        let dni = ctx.irradiance(ln, "DNI", f[c_dni], None)?;
        let dhi = ctx.irradiance(ln, "DHI", f[c_dhi], None)?;
        let ghi = match c_ghi {
            Some(c) => Some(ctx.irradiance(ln, "GHI", f[c], None)?),
            None => None,
        };
        let dry_bulb = match c_dry {
            Some(c) => Some(ctx.number(ln, "Dry-bulb", f[c])?),
            None => None,
        };
        let dew_point = match c_dew {
            Some(c) => Some(ctx.number(ln, "Dew-point", f[c])?).filter(|&t| t > -99.0),
            None => None,
        };
        records.push(WeatherRecord {
            year: Some(y as i32),
            month,
            day,
            hour: hr as f64 - 0.5,
            direct: dni,
            diffuse: dhi,
            global_horizontal: ghi,
            dry_bulb,
            dew_point,
            line: ln,
        });
    }
    year.finish(&ctx, rows.end)?;
    Ok(Weather {
        source: name.to_string(),
        site,
        units: WeatherUnits::Irradiance,
        records,
    })
}

/// Parses a Radiance `.wea` weather tape as gendaymtx reads it (`src/gen/gendaymtx.c`):
/// the six header lines `place NAME`, `latitude DEG_N`, `longitude DEG_W`, `time_zone
/// DEG_W` (the standard meridian), `site_elevation M`, `weather_data_file_units 1|2|3`,
/// then one line per time step `month day hour direct diffuse` (hour in local standard
/// time, as written: epw2wea writes the middle of the hour). With [`Coverage::FullYear`]
/// the hours must be `h − 0.5` for every hour of the year in order.
pub fn parse_wea(text: &str, name: &str, coverage: Coverage) -> Result<Weather, WeatherError> {
    let ctx = Ctx { file: name };
    let mut lines = numbered_lines(text);
    const KEYS: [&str; 6] = [
        "place",
        "latitude",
        "longitude",
        "time_zone",
        "site_elevation",
        "weather_data_file_units",
    ];
    // Each header line is checked as it comes, so the first error in the file is reported.
    let mut vals: Vec<(usize, String)> = Vec::with_capacity(6);
    let mut nums = [0.0f64; 5];
    for (k, key) in KEYS.iter().enumerate() {
        let (ln, l) = lines
            .next()
            .ok_or_else(|| ctx.header(vals.len() + 1, format!("no '{key}' line")))?;
        let rest = l
            .trim_start()
            .strip_prefix(key)
            .filter(|r| r.is_empty() || r.starts_with(char::is_whitespace))
            .ok_or_else(|| ctx.header(ln, format!("expected '{key} ...'")))?;
        let rest = rest.trim().to_string();
        if (1..5).contains(&k) {
            nums[k] = ctx.number(ln, key, &rest)?;
        }
        vals.push((ln, rest));
    }
    let site = WeatherSite {
        name: vals[0].1.clone(),
        latitude: nums[1],
        longitude: -nums[2],
        time_zone: -nums[3] / 15.0,
        elevation: nums[4],
    };
    check_site(&ctx, vals[1].0, &site)?;
    let units = match ctx.integer(vals[5].0, "weather_data_file_units", &vals[5].1)? {
        1 => WeatherUnits::Irradiance,
        2 => WeatherUnits::HorizontalIrradiance,
        3 => WeatherUnits::Illuminance,
        u => {
            return Err(ctx.header(
                vals[5].0,
                format!("weather_data_file_units {u} (1, 2 or 3)"),
            ))
        }
    };
    let (dir_name, dif_name) = match units {
        WeatherUnits::Illuminance => ("direct illuminance", "diffuse illuminance"),
        _ => ("direct irradiance", "diffuse irradiance"),
    };
    let mut records = Vec::new();
    let mut year = HourlyYear { prev: None };
    let mut prev: Option<(u32, u32, f64)> = None;
    let mut rows = DataRows::new(lines, vals[5].0 + 1);
    while let Some((ln, l)) = rows.next(&ctx)? {
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() != 5 {
            return Err(ctx.err(
                ln,
                Problem::Columns {
                    expected: "5 (month day hour direct diffuse)".into(),
                    found: f.len(),
                },
            ));
        }
        let mo = ctx.integer(ln, "month", f[0])?;
        let da = ctx.integer(ln, "day", f[1])?;
        let (month, day) = check_date(&ctx, ln, mo, da)?;
        let hour = ctx.number(ln, "hour", f[2])?;
        if !(0.0..=24.0).contains(&hour) {
            return Err(ctx.err(ln, Problem::BadDate(format!("hour {hour} (0..24)"))));
        }
        let stamp = Stamp { month, day, hour };
        match coverage {
            Coverage::FullYear => {
                let ending = hour + 0.5;
                if (ending - ending.round()).abs() > 1e-6 {
                    return Err(ctx.err(
                        ln,
                        Problem::BadDate(format!("hour {hour} is not the middle of an hour")),
                    ));
                }
                year.push(&ctx, ln, (month, day, ending.round() as u32))?;
            }
            Coverage::Increasing => {
                if let Some(p) = prev {
                    let previous = Stamp {
                        month: p.0,
                        day: p.1,
                        hour: p.2,
                    };
                    if (month, day) == (p.0, p.1) && hour == p.2 {
                        return Err(ctx.err(ln, Problem::Duplicate(stamp)));
                    }
                    if (month, day) < (p.0, p.1) || ((month, day) == (p.0, p.1) && hour < p.2) {
                        return Err(ctx.err(
                            ln,
                            Problem::OutOfOrder {
                                previous,
                                found: stamp,
                            },
                        ));
                    }
                }
                prev = Some((month, day, hour));
            }
        }
        let direct = ctx.irradiance(ln, dir_name, f[3], None)?;
        let diffuse = ctx.irradiance(ln, dif_name, f[4], None)?;
        records.push(WeatherRecord {
            year: None,
            month,
            day,
            hour,
            direct,
            diffuse,
            global_horizontal: None,
            dry_bulb: None,
            dew_point: None,
            line: ln,
        });
    }
    match coverage {
        Coverage::FullYear => year.finish(&ctx, rows.end)?,
        Coverage::Increasing if records.is_empty() => return Err(ctx.err(rows.end, Problem::Empty)),
        Coverage::Increasing => {}
    }
    Ok(Weather {
        source: name.to_string(),
        site,
        units,
        records,
    })
}

impl Weather {
    /// The file as a Radiance `.wea` weather tape (the layout epw2wea writes: longitude and
    /// standard meridian in degrees west, time as [`WeatherRecord::hour`], but values with
    /// all their digits where epw2wea rounds them to whole W/m²), for gendaymtx.
    pub fn to_wea(&self) -> String {
        use std::fmt::Write;
        let s = &self.site;
        let mut out = String::with_capacity(32 * self.records.len() + 200);
        let _ = writeln!(out, "place {}", s.name);
        let _ = writeln!(out, "latitude {}", s.latitude);
        let _ = writeln!(out, "longitude {}", -s.longitude);
        let _ = writeln!(out, "time_zone {}", -15.0 * s.time_zone);
        let _ = writeln!(out, "site_elevation {}", s.elevation);
        let _ = writeln!(out, "weather_data_file_units {}", self.units.wea_code());
        for r in &self.records {
            let _ = writeln!(
                out,
                "{} {} {:.3} {} {}",
                r.month, r.day, r.hour, r.direct, r.diffuse
            );
        }
        out
    }
}
