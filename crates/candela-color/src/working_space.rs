//! Choosing the rendering space of a scene (seed App. C §3–4): the space whose
//! prefiltered per-channel products come closest to the spectral colours of the scene's
//! own light paths.
//!
//! Prefiltering makes the direct light of the dominant source exact in every space; the
//! spaces differ in how well a product of two reflectances (an interreflection, or a
//! surface seen in a coloured mirror) and the light of the other sources come out. The
//! seed measured Sharp RGB best in most of its cases and sRGB close behind or ahead in
//! some; which wins depends on the scene's spectra. So for each candidate space the
//! error is predicted from the scene itself: every reflectance alone and every pair of
//! reflectances, lit by each emitter spectrum (weighted by its share of the flux),
//! rendered as per-channel products and compared with the spectral product in CIE 1994
//! ΔE* (white: the emitter's colour). The space with the smallest mean wins; Sharp RGB
//! keeps ties, as the seed recommends it.

use crate::chromaticity::xyz_to_lab;
use crate::delta_e::DeltaE;
use crate::error::Result;
use crate::observer::Observer;
use crate::prefilter::Prefilter;
use crate::rgb_space::RgbSpace;
use crate::spectrum::{Extrapolation, Spectrum};

/// The candidate spaces, in the order ties are decided.
pub const CANDIDATES: [&str; 3] = ["sharp", "srgb", "xyz"];

/// Most reflectances considered (the first ones given): the pairs grow as their square.
pub const MOST_REFLECTANCES: usize = 96;

/// Differences below this (ΔE*94) are ties.
const TIE: f64 = 0.02;

/// The predicted error of each candidate space and the one chosen.
#[derive(Debug, Clone)]
pub struct SpaceRanking {
    /// Mean predicted ΔE*94 per space, in the order of [`CANDIDATES`].
    pub errors: Vec<(&'static str, f64)>,
    /// The chosen space's name.
    pub chosen: &'static str,
    /// Distinct reflectances the prediction used.
    pub reflectances: usize,
    /// Emitter spectra the prediction used.
    pub sources: usize,
}

impl SpaceRanking {
    /// One line saying what was chosen and why.
    pub fn reason(&self) -> String {
        let errs: Vec<String> = self
            .errors
            .iter()
            .map(|(n, e)| format!("{n} {e:.2}"))
            .collect();
        format!(
            "{} chosen: smallest predicted error of the scene's light paths (mean ΔE*94 of \
             single and paired reflections of its {} reflectances under its {} emitter \
             spectra: {})",
            self.chosen,
            self.reflectances,
            self.sources,
            errs.join(", ")
        )
    }
}

/// Mean predicted ΔE*94 of rendering in `space` prefiltered for `dominant`: every
/// reflectance and every pair of reflectances under each of `sources` (weight, spectrum).
pub fn predicted_error(
    space: RgbSpace,
    dominant: &Spectrum,
    sources: &[(f64, Spectrum)],
    reflectances: &[Spectrum],
) -> Result<f64> {
    let observer = Observer::Cie1931TwoDegree;
    let cmfs = observer.cmfs();
    let p = Prefilter::new(space, dominant, observer)?;
    let rgb: Vec<[f64; 3]> = reflectances
        .iter()
        .map(|r| p.reflectance_rgb(r))
        .collect::<Result<_>>()?;
    let total_weight: f64 = sources.iter().map(|(w, _)| w.max(0.0)).sum();
    let mut sum = 0.0;
    for (w, light) in sources {
        if *w <= 0.0 || total_weight <= 0.0 {
            continue;
        }
        let light_rgb = p.unit_source_rgb(light)?;
        let white = cmfs.xyz_reflective(&flat_like(light), light)?;
        let lab = |x| xyz_to_lab(x, white);
        let mut err = 0.0;
        let mut n = 0usize;
        for i in 0..reflectances.len() {
            for j in i..=reflectances.len() {
                // j == len: the reflectance alone (direct light).
                let (spec, prod) = if j == reflectances.len() {
                    (reflectances[i].clone(), rgb[i])
                } else {
                    (
                        reflectances[i].mul(&reflectances[j], Extrapolation::Constant),
                        [0, 1, 2].map(|k| rgb[i][k] * rgb[j][k]),
                    )
                };
                let want = cmfs.xyz_reflective(&spec, light)?;
                let got = p.scene_xyz([0, 1, 2].map(|k| prod[k] * light_rgb[k]));
                err += DeltaE::Cie94.between(lab(got), lab(want));
                n += 1;
            }
        }
        if n > 0 {
            sum += w / total_weight * err / n as f64;
        }
    }
    Ok(sum)
}

/// A perfect reflector on `light`'s grid.
fn flat_like(light: &Spectrum) -> Spectrum {
    Spectrum::new(light.wavelengths().to_vec(), vec![1.0; light.len()]).expect("same grid")
}

/// Ranks [`CANDIDATES`] for a scene: `dominant` is the illuminant the colours are
/// prefiltered for, `sources` the emitters' spectra with their luminous flux (the
/// dominant alone when empty), `reflectances` the materials' reflectance spectra (the
/// first [`MOST_REFLECTANCES`] distinct ones are used).
pub fn rank_spaces(
    dominant: &Spectrum,
    sources: &[(f64, Spectrum)],
    reflectances: &[Spectrum],
) -> Result<SpaceRanking> {
    let mut distinct: Vec<Spectrum> = Vec::new();
    for r in reflectances {
        if distinct.len() >= MOST_REFLECTANCES {
            break;
        }
        if !distinct.iter().any(|d| d == r) {
            distinct.push(r.clone());
        }
    }
    let own;
    let sources = if sources.iter().any(|(w, _)| *w > 0.0) {
        sources
    } else {
        own = [(1.0, dominant.clone())];
        &own[..]
    };
    let mut errors = Vec::new();
    for name in CANDIDATES {
        let e = predicted_error(RgbSpace::by_name(name)?, dominant, sources, &distinct)?;
        errors.push((name, e));
    }
    let mut chosen = errors[0];
    for &(n, e) in &errors[1..] {
        if e < chosen.1 - TIE {
            chosen = (n, e);
        }
    }
    Ok(SpaceRanking {
        errors,
        chosen: chosen.0,
        reflectances: distinct.len(),
        sources: sources.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::illuminant;

    fn patches(names: &[usize]) -> Vec<Spectrum> {
        let all = crate::colorchecker::patches();
        names.iter().map(|&i| all[i].1.clone()).collect()
    }

    #[test]
    fn neutral_scenes_tie_and_keep_sharp() {
        let a = illuminant::by_name("A").unwrap();
        let greys = patches(&[18, 19, 20, 21]);
        let r = rank_spaces(&a, &[], &greys).unwrap();
        assert_eq!(r.chosen, "sharp", "{r:?}");
        assert!(r.errors.iter().all(|(_, e)| *e < 0.5), "{r:?}");
    }

    #[test]
    fn saturated_pairs_under_tungsten_rank_sharp_first() {
        // The seed's Table 1: Sharp RGB is the best space for interreflections under a
        // single tungsten source.
        let a = illuminant::by_name("A").unwrap();
        let colours = patches(&[12, 13, 14, 15, 16, 18]);
        let r = rank_spaces(&a, &[], &colours).unwrap();
        let err = |n| r.errors.iter().find(|(m, _)| *m == n).unwrap().1;
        assert_eq!(r.chosen, "sharp", "{r:?}");
        assert!(
            err("srgb") > 1.3 * err("sharp") && err("xyz") > 1.3 * err("sharp"),
            "{r:?}"
        );
        assert!(r.reason().starts_with("sharp chosen"));
    }

    #[test]
    fn a_second_source_adds_its_direct_error() {
        let a = illuminant::by_name("A").unwrap();
        let f2 = illuminant::by_name("F2").unwrap();
        let colours = patches(&[12, 13, 14]);
        let one = predicted_error(RgbSpace::sharp(), &a, &[(1.0, a.clone())], &colours).unwrap();
        let two = predicted_error(
            RgbSpace::sharp(),
            &a,
            &[(1.0, a.clone()), (1.0, f2)],
            &colours,
        )
        .unwrap();
        assert!(two > one, "{one} {two}");
    }
}
