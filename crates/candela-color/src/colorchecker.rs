//! The 24 Macbeth ColorChecker spectral reflectances (N. Ohta's measurements,
//! `data/colorchecker_ohta.csv`, 380..780 nm at 5 nm), used by App. C's experiment.

use std::sync::OnceLock;

use crate::data;
use crate::spectrum::Spectrum;

/// The patches in chart order (dark skin .. black), named as on the chart.
pub fn patches() -> &'static [(String, Spectrum)] {
    static CELL: OnceLock<Vec<(String, Spectrum)>> = OnceLock::new();
    CELL.get_or_init(|| {
        let t = data::colorchecker_ohta();
        t.columns
            .iter()
            .map(|c| (c.replace('_', " "), t.spectrum(c).expect("column exists")))
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chromaticity::{xyz_to_lab, xyz_to_xy};
    use crate::illuminant;
    use crate::observer::Observer;

    #[test]
    fn twenty_four_patches_with_plausible_colours() {
        let p = patches();
        assert_eq!(p.len(), 24);
        assert_eq!(p[0].0, "dark skin");
        let d65 = illuminant::by_name("D65").unwrap();
        let cmfs = Observer::Cie1931TwoDegree.cmfs();
        let white = cmfs.white_of(&d65).unwrap();
        // Patch 19 (white 9.5) has L* near 96 and is nearly neutral.
        let w = xyz_to_lab(cmfs.xyz_reflective(&p[18].1, &d65).unwrap(), white);
        assert!(w[0] > 94.0 && w[1].abs() < 3.0 && w[2].abs() < 4.0, "{w:?}");
        // Patch 15 (red) is red: x well above white.
        let xy = xyz_to_xy(cmfs.xyz_reflective(&p[14].1, &d65).unwrap());
        assert!(xy[0] > 0.5, "{xy:?}");
    }
}
