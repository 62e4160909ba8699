//! Embedded CIE and ColorChecker tables (`data/*.csv`, sources named in each file's header).

use crate::error::{ColorError, Result};
use crate::spectrum::Spectrum;

/// A parsed CSV table: a wavelength column and named value columns.
#[derive(Debug, Clone)]
pub struct Table {
    /// Column names after the wavelength column.
    pub columns: Vec<String>,
    /// Wavelengths in nm.
    pub wavelengths: Vec<f64>,
    /// One vector per column.
    pub values: Vec<Vec<f64>>,
    /// The source line of the file (its first comment).
    pub source: String,
}

impl Table {
    /// Parse `text` (comment lines start with `#`, then a header, then numbers).
    pub fn parse(name: &'static str, text: &str) -> Result<Table> {
        let err = |line: usize, message: String| ColorError::Data {
            table: name,
            line,
            message,
        };
        let mut source = String::new();
        let mut columns: Option<Vec<String>> = None;
        let mut wavelengths = Vec::new();
        let mut values: Vec<Vec<f64>> = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            if let Some(c) = line.strip_prefix('#') {
                if source.is_empty() {
                    source = c.trim().to_string();
                }
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            match &columns {
                None => {
                    let cols: Vec<String> = fields[1..].iter().map(|s| s.to_string()).collect();
                    values = vec![Vec::new(); cols.len()];
                    columns = Some(cols);
                }
                Some(cols) => {
                    if fields.len() != cols.len() + 1 {
                        return Err(err(i + 1, format!("expected {} fields", cols.len() + 1)));
                    }
                    let num = |s: &str| {
                        s.parse::<f64>()
                            .map_err(|e| err(i + 1, format!("'{s}': {e}")))
                    };
                    wavelengths.push(num(fields[0])?);
                    for (col, f) in values.iter_mut().zip(&fields[1..]) {
                        col.push(num(f)?);
                    }
                }
            }
        }
        let columns = columns.ok_or_else(|| err(0, "no header".into()))?;
        Ok(Table {
            columns,
            wavelengths,
            values,
            source,
        })
    }

    /// Column `name` as a spectrum.
    pub fn spectrum(&self, name: &str) -> Option<Spectrum> {
        let i = self
            .columns
            .iter()
            .position(|c| c.eq_ignore_ascii_case(name))?;
        Spectrum::new(self.wavelengths.clone(), self.values[i].clone()).ok()
    }
}

macro_rules! table {
    ($fn_name:ident, $file:literal) => {
        #[doc = concat!("The embedded table `data/", $file, "`.")]
        pub fn $fn_name() -> &'static Table {
            static CELL: std::sync::OnceLock<Table> = std::sync::OnceLock::new();
            CELL.get_or_init(|| {
                Table::parse($file, include_str!(concat!("../data/", $file)))
                    .expect("embedded table is valid (checked by unit tests)")
            })
        }
    };
}

table!(cie1931_2deg, "cie1931_2deg.csv");
table!(cie1964_10deg, "cie1964_10deg.csv");
table!(cie1951_scotopic, "cie1951_scotopic.csv");
table!(cie_daylight_basis, "cie_daylight_basis.csv");
table!(cie_d_illuminants, "cie_d_illuminants.csv");
table!(cie_f_illuminants, "cie_f_illuminants.csv");
table!(colorchecker_ohta, "colorchecker_ohta.csv");
table!(mgf_cxy_basis, "mgf_cxy_basis.csv");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_tables_parse_with_expected_shapes() {
        let t = cie1931_2deg();
        assert_eq!(t.wavelengths.len(), 471);
        assert_eq!(t.columns.len(), 3);
        assert_eq!(cie1964_10deg().wavelengths.len(), 471);
        assert_eq!(cie1951_scotopic().wavelengths.len(), 401);
        assert_eq!(cie_daylight_basis().columns, ["S0", "S1", "S2"]);
        assert_eq!(cie_d_illuminants().columns.len(), 4);
        assert_eq!(cie_f_illuminants().columns.len(), 12);
        assert_eq!(colorchecker_ohta().columns.len(), 24);
        assert!(colorchecker_ohta().source.contains("Ohta"));
    }

    #[test]
    fn bad_tables_are_errors_not_panics() {
        assert!(Table::parse("t", "wl,a\n400,x\n").is_err());
        assert!(Table::parse("t", "wl,a\n400,1,2\n").is_err());
        assert!(Table::parse("t", "# only comments\n").is_err());
    }

    proptest::proptest! {
        #[test]
        fn table_parser_never_panics(text in "\\PC{0,300}") {
            let _ = Table::parse("fuzz", &text);
        }
    }
}
