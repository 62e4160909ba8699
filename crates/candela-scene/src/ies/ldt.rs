//! EULUMDAT (`.ldt`) luminaire files read into the same model as IES LM-63.
//!
//! The format is line based: 26 header lines (identification, type and symmetry indicator,
//! C-plane and γ-angle counts and spacings, dimensions in mm, flux ratios, conversion
//! factor, tilt), the lamp sets, ten direct ratios, the C and γ angles and the intensities
//! in cd per 1000 lm of lamp flux. The symmetry indicator selects which C planes are stored:
//! 0 all, 1 one (rotational), 2 C0–C180, 3 C90–C270, 4 C0–C90. The result is a type C
//! [`IesFile`] whose multiplier converts cd/klm to candela with the total lamp flux of the
//! first lamp set (times the file's conversion factor).

use super::{IesError, IesErrorKind, IesFile, PhotometricType, Tilt, Units, Version};

struct Lines<'a> {
    name: &'a str,
    lines: Vec<&'a str>,
    pos: usize,
}

impl<'a> Lines<'a> {
    fn err(&self, line: usize, kind: IesErrorKind) -> IesError {
        IesError::Syntax {
            file: self.name.to_string(),
            line,
            kind,
        }
    }
    fn text(&mut self, what: &str) -> Result<&'a str, IesError> {
        let Some(l) = self.lines.get(self.pos) else {
            return Err(self.err(
                self.lines.len().max(1),
                IesErrorKind::Truncated(what.to_string()),
            ));
        };
        self.pos += 1;
        Ok(l.trim())
    }
    fn num(&mut self, what: &str) -> Result<f64, IesError> {
        let t = self.text(what)?;
        let line = self.pos;
        // Some writers use a decimal comma.
        match t.replace(',', ".").parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.err(line, IesErrorKind::BadNumber(t.to_string()))),
        }
    }
    fn count(&mut self, what: &'static str, max: usize) -> Result<usize, IesError> {
        let v = self.num(what)?;
        if v < 0.0 || v.fract() != 0.0 || v > max as f64 {
            return Err(self.err(
                self.pos,
                IesErrorKind::BadValue {
                    what,
                    value: v.to_string(),
                },
            ));
        }
        Ok(v as usize)
    }
}

impl IesFile {
    /// Parses EULUMDAT text.
    pub fn parse_eulumdat(text: &str, name: &str) -> Result<IesFile, IesError> {
        let mut l = Lines {
            name,
            lines: text.lines().collect(),
            pos: 0,
        };
        let company = l.text("company identification")?.to_string();
        let _ityp = l.num("type indicator")?;
        let isym = l.count("symmetry indicator", 4)?;
        let mc = l.count("number of C planes", 100_000)?;
        let _dc = l.num("C plane spacing")?;
        let ng = l.count("number of intensities per C plane", 100_000)?;
        let _dg = l.num("gamma spacing")?;
        let mut keywords = vec![("MANUFAC".to_string(), company)];
        for key in ["TEST", "LUMINAIRE", "LUMCAT", "FILENAME", "DATE"] {
            let v = l.text(key)?.to_string();
            keywords.push((key.to_string(), v));
        }
        let _lum_length = l.num("luminaire length")?;
        let _lum_width = l.num("luminaire width")?;
        let _lum_height = l.num("luminaire height")?;
        let la_length = l.num("luminous area length")?;
        let la_width = l.num("luminous area width")?;
        let mut heights = [0.0; 4];
        for h in &mut heights {
            *h = l.num("luminous area height")?;
        }
        let _dff = l.num("downward flux fraction")?;
        let _lor = l.num("light output ratio")?;
        let conversion = l.num("conversion factor")?;
        let _tilt = l.num("tilt during measurement")?;
        let nsets = l.count("number of lamp sets", 20)?;
        if nsets == 0 {
            return Err(l.err(
                l.pos,
                IesErrorKind::BadValue {
                    what: "number of lamp sets",
                    value: "0".into(),
                },
            ));
        }
        let (mut lamps, mut flux, mut watts) = (0.0, 0.0, 0.0);
        for k in 0..nsets {
            let n = l.num("number of lamps")?;
            let _kind = l.text("lamp type")?;
            let f = l.num("lamp flux")?;
            let _cct = l.text("colour temperature")?;
            let _cri = l.text("colour rendering")?;
            let w = l.num("wattage")?;
            if k == 0 {
                (lamps, flux, watts) = (n, f, w);
            }
        }
        for _ in 0..10 {
            l.num("direct ratio")?;
        }
        let cline = l.pos + 1;
        let c: Vec<f64> = (0..mc)
            .map(|_| l.num("C angle"))
            .collect::<Result<_, _>>()?;
        let gline = l.pos + 1;
        let g: Vec<f64> = (0..ng)
            .map(|_| l.num("gamma angle"))
            .collect::<Result<_, _>>()?;
        if mc == 0 || ng == 0 {
            return Err(l.err(
                cline,
                IesErrorKind::BadValue {
                    what: "angle counts",
                    value: format!("{mc} x {ng}"),
                },
            ));
        }
        if c.windows(2).any(|w| w[1] <= w[0]) {
            return Err(l.err(cline, IesErrorKind::NonMonotonic("C")));
        }
        if g.windows(2).any(|w| w[1] <= w[0]) {
            return Err(l.err(gline, IesErrorKind::NonMonotonic("gamma")));
        }
        // Which planes are stored (indices into c).
        let (first, count) = match isym {
            0 => (0, mc),
            1 => (0, 1),
            2 => (0, mc / 2 + 1),
            3 => (mc / 4, mc / 2 + 1),
            _ => (0, mc / 4 + 1),
        };
        if first + count > mc && isym != 0 {
            return Err(l.err(
                cline,
                IesErrorKind::BadValue {
                    what: "C plane count for the symmetry",
                    value: mc.to_string(),
                },
            ));
        }
        let mut horizontal: Vec<f64> = (first..first + count).map(|i| c[i.min(mc - 1)]).collect();
        let mut candela = Vec::with_capacity(count.min(4096));
        for _ in 0..count {
            let row: Vec<f64> = (0..ng)
                .map(|_| l.num("intensity"))
                .collect::<Result<_, _>>()?;
            if row.iter().any(|v| *v < 0.0) {
                return Err(l.err(
                    l.pos,
                    IesErrorKind::BadValue {
                        what: "intensity",
                        value: "negative".into(),
                    },
                ));
            }
            candela.push(row);
        }
        if isym == 0 {
            // Close the full circle: C360 = C0.
            horizontal.push(360.0);
            candela.push(candela[0].clone());
        }
        if isym == 1 {
            horizontal = vec![0.0];
        }
        let near = |a: f64, b: f64| (a - b).abs() < 1e-6;
        let (h0, h1) = (horizontal[0], horizontal[horizontal.len() - 1]);
        let legal = match isym {
            0 => near(h0, 0.0) && c[mc - 1] < 360.0,
            1 => true,
            2 => near(h0, 0.0) && near(h1, 180.0),
            3 => near(h0, 90.0) && near(h1, 270.0),
            _ => near(h0, 0.0) && near(h1, 90.0),
        };
        if !legal
            || !(near(g[0], 0.0) || near(g[0], 90.0))
            || !(near(g[ng - 1], 90.0) || near(g[ng - 1], 180.0))
        {
            return Err(l.err(
                cline,
                IesErrorKind::BadRange {
                    what: "C/gamma",
                    first: h0,
                    last: h1,
                    ptype: "C (EULUMDAT)",
                },
            ));
        }
        let mm = 0.001;
        let (width, length) = if la_width == 0.0 {
            (-la_length * mm, -la_length * mm)
        } else {
            (la_width * mm, la_length * mm)
        };
        let height = heights[0] * mm;
        let height = if la_width == 0.0 && height == 0.0 {
            0.0
        } else {
            height
        };
        Ok(IesFile {
            version: Version::Eulumdat,
            keywords,
            tilt: Tilt::None,
            lamps: lamps.clamp(0.0, 1e6) as u32,
            lumens_per_lamp: if lamps > 0.0 { flux / lamps } else { flux },
            multiplier: flux / 1000.0 * conversion,
            photometric_type: PhotometricType::C,
            units: Units::Meters,
            width,
            length,
            height,
            ballast_factor: 1.0,
            ballast_lamp_factor: 1.0,
            input_watts: watts,
            vertical_angles: g,
            horizontal_angles: horizontal,
            candela,
        })
    }
}
