//! The colour experiment of seed App. C §3 on direct illumination and on one diffuse
//! interreflection, for the 24 ColorChecker patches.
//!
//! For each lighting condition the reference colour is the full spectral integral
//! (Eq. 1). It is compared with RGB rendering in CIE XYZ, linear sRGB and Sharp RGB:
//! * naive: reflectance RGB from the reflectance under equal-energy light, source RGB
//!   from the source spectrum, multiplied per channel;
//! * prefiltered: reflectances integrated under the dominant illuminant and balanced
//!   (Eq. 2 right half), dominant source neutral, other sources divided by its white.
//!
//! Differences are CIE 1994 ΔE* (graphic-arts weights, as in Table 1) in L*a*b*
//! relative to the total white of the scene's light.

use crate::chromaticity::xyz_to_lab;
use crate::delta_e::DeltaE;
use crate::error::Result;
use crate::illuminant;
use crate::observer::Observer;
use crate::prefilter::Prefilter;
use crate::rgb_space::RgbSpace;
use crate::spectrum::{Grid, Spectrum};
use crate::Xyz;

/// Which light paths are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// Source -> patch -> eye (24 colours).
    Direct,
    /// Source -> patch j -> patch i -> eye (all 576 ordered pairs).
    OneBounce,
}

impl Order {
    /// Short label.
    pub fn label(self) -> &'static str {
        match self {
            Order::Direct => "direct",
            Order::OneBounce => "one-bounce",
        }
    }
}

/// One lighting condition: named sources, each scaled to the given share of luminance.
#[derive(Debug, Clone)]
pub struct Lighting {
    /// Label, e.g. "A" or "A+F2".
    pub name: String,
    /// (name, spectrum scaled to its luminance share).
    pub sources: Vec<(String, Spectrum)>,
}

impl Lighting {
    /// Sources given by illuminant name, each scaled to equal luminance.
    pub fn equal_luminance(names: &[&str]) -> Result<Lighting> {
        let cmfs = Observer::Cie1931TwoDegree.cmfs();
        let mut sources = Vec::new();
        for n in names {
            let s = illuminant::by_name(n)?;
            let y = cmfs.xyz_of(&s)?[1];
            sources.push((n.to_string(), s.scaled(1.0 / y)));
        }
        Ok(Lighting {
            name: names.join("+"),
            sources,
        })
    }

    fn total(&self) -> Spectrum {
        let grid = Grid::new(300.0, 830.0, 1.0).expect("valid grid");
        let mut t = Spectrum::constant(&grid, 0.0);
        for (_, s) in &self.sources {
            t = t.add(s, crate::spectrum::Extrapolation::Constant);
        }
        t
    }
}

/// How RGB values were prepared.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Method {
    /// Naive RGB (equal-energy reflectance colours).
    Naive,
    /// Prefiltered for the named dominant source.
    Prefiltered(String),
}

impl Method {
    /// Label, e.g. "naive" or "prefilt A".
    pub fn label(&self) -> String {
        match self {
            Method::Naive => "naive".into(),
            Method::Prefiltered(d) => format!("prefilt {d}"),
        }
    }
}

/// Statistics of one comparison.
#[derive(Debug, Clone)]
pub struct Row {
    /// Lighting condition label.
    pub lighting: String,
    /// Method label.
    pub method: String,
    /// Rendering space name.
    pub space: String,
    /// Light paths compared.
    pub order: Order,
    /// Median ΔE*94.
    pub median: f64,
    /// 98th percentile ΔE*94.
    pub p98: f64,
    /// Largest ΔE*94.
    pub max: f64,
    /// Number of colours compared.
    pub count: usize,
}

/// Percentile with linear interpolation between order statistics (numpy's default).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = p / 100.0 * (sorted.len() - 1) as f64;
    let i = pos.floor() as usize;
    let f = pos - i as f64;
    if i + 1 < sorted.len() {
        sorted[i] + f * (sorted[i + 1] - sorted[i])
    } else {
        sorted[i]
    }
}

fn mul3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}

fn add3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// RGB colours of one method: per-patch reflectances and per-source emissions, and how
/// to take a rendered value back to scene XYZ.
struct Rendering {
    patches: Vec<[f64; 3]>,
    light: [f64; 3],
    to_xyz: Box<dyn Fn([f64; 3]) -> Xyz>,
}

fn prepare(
    method: &Method,
    space: &RgbSpace,
    lighting: &Lighting,
    patches: &[(String, Spectrum)],
) -> Result<Rendering> {
    let obs = Observer::Cie1931TwoDegree;
    let cmfs = obs.cmfs();
    let total_y = cmfs.xyz_of(&lighting.total())?[1];
    match method {
        Method::Naive => {
            let e = illuminant::cie_e(&Grid::cie_1nm());
            let refl = patches
                .iter()
                .map(|(_, s)| Ok(space.from_xyz(cmfs.xyz_reflective(s, &e)?)))
                .collect::<Result<Vec<_>>>()?;
            let mut light = [0.0; 3];
            for (_, s) in &lighting.sources {
                let xyz = cmfs.xyz_of(s)?.map(|c| c / total_y);
                light = add3(light, space.from_xyz(xyz));
            }
            let sp = space.clone();
            Ok(Rendering {
                patches: refl,
                light,
                to_xyz: Box::new(move |rgb| sp.to_xyz(rgb)),
            })
        }
        Method::Prefiltered(dominant) => {
            let (_, d) = lighting
                .sources
                .iter()
                .find(|(n, _)| n == dominant)
                .expect("dominant source is one of the lighting's sources");
            // Prefilter with the dominant spectrum scaled to the whole scene's luminance,
            // so balanced source colours are shares of the total.
            let d_y = cmfs.xyz_of(d)?[1];
            let p = Prefilter::new(space.clone(), &d.scaled(total_y / d_y), obs)?;
            let refl = patches
                .iter()
                .map(|(_, s)| p.reflectance_rgb(s))
                .collect::<Result<Vec<_>>>()?;
            let mut light = [0.0; 3];
            for (_, s) in &lighting.sources {
                light = add3(light, p.source_rgb(s)?);
            }
            Ok(Rendering {
                patches: refl,
                light,
                to_xyz: Box::new(move |rgb| p.scene_xyz(rgb)),
            })
        }
    }
}

/// Run one comparison and summarise its ΔE*94 distribution.
pub fn compare(
    lighting: &Lighting,
    method: &Method,
    space: &RgbSpace,
    order: Order,
    patches: &[(String, Spectrum)],
) -> Result<Row> {
    let cmfs = Observer::Cie1931TwoDegree.cmfs();
    let total = lighting.total();
    let white = cmfs.white_of(&total)?;
    let r = prepare(method, space, lighting, patches)?;
    let lab = |xyz: Xyz| xyz_to_lab(xyz, white);
    let mut errors = Vec::new();
    match order {
        Order::Direct => {
            for (i, (_, s)) in patches.iter().enumerate() {
                let reference = cmfs.xyz_reflective(s, &total)?;
                let rendered = (r.to_xyz)(mul3(r.light, r.patches[i]));
                errors.push(DeltaE::Cie94.between(lab(reference), lab(rendered)));
            }
        }
        Order::OneBounce => {
            for (j, (_, sj)) in patches.iter().enumerate() {
                let bounced = total.mul(sj, crate::spectrum::Extrapolation::Constant);
                let light_j = mul3(r.light, r.patches[j]);
                for (i, (_, si)) in patches.iter().enumerate() {
                    // Eq. 1 for the product ρ_i ρ_j under the scene light, white Y = 1.
                    let reference = cmfs.xyz_reflective(si, &bounced)?;
                    let scale = cmfs.xyz_of(&bounced)?[1] / cmfs.xyz_of(&total)?[1];
                    let reference = reference.map(|c| c * scale);
                    let rendered = (r.to_xyz)(mul3(light_j, r.patches[i]));
                    errors.push(DeltaE::Cie94.between(lab(reference), lab(rendered)));
                }
            }
        }
    }
    errors.sort_by(|a, b| a.total_cmp(b));
    Ok(Row {
        lighting: lighting.name.clone(),
        method: method.label(),
        space: space.name().to_string(),
        order,
        median: percentile(&errors, 50.0),
        p98: percentile(&errors, 98.0),
        max: *errors.last().unwrap_or(&f64::NAN),
        count: errors.len(),
    })
}

/// The lighting conditions of the demo: A, D65, F2, a 2856 K black body, and A with F2
/// at equal luminance (prefiltered for each in turn, as in Table 1).
pub fn default_lightings() -> Result<Vec<Lighting>> {
    ["A", "D65", "F2", "BB2856"]
        .iter()
        .map(|n| Lighting::equal_luminance(&[n]))
        .chain(std::iter::once(Lighting::equal_luminance(&["A", "F2"])))
        .collect()
}

/// Every (lighting, method) pair of the experiment.
pub fn default_cases() -> Result<Vec<(Lighting, Method)>> {
    let mut cases = Vec::new();
    for l in default_lightings()? {
        cases.push((l.clone(), Method::Naive));
        for (n, _) in &l.sources {
            cases.push((l.clone(), Method::Prefiltered(n.clone())));
        }
    }
    Ok(cases)
}

/// The three rendering spaces of App. C.
pub fn spaces() -> [RgbSpace; 3] {
    [RgbSpace::xyz(), RgbSpace::srgb(), RgbSpace::sharp()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colorchecker::patches;

    #[test]
    fn prefiltered_direct_is_exact_and_naive_is_not() {
        let l = Lighting::equal_luminance(&["A"]).unwrap();
        for space in spaces() {
            let pre = compare(
                &l,
                &Method::Prefiltered("A".into()),
                &space,
                Order::Direct,
                patches(),
            )
            .unwrap();
            assert!(pre.max < 1e-9, "{}: {}", space.name(), pre.max);
            let naive = compare(&l, &Method::Naive, &space, Order::Direct, patches()).unwrap();
            assert!(naive.median > 0.5, "{}: {}", space.name(), naive.median);
        }
    }

    #[test]
    fn sharp_beats_xyz_for_naive_rendering_as_in_table_1() {
        let l = Lighting::equal_luminance(&["A"]).unwrap();
        let xyz = compare(
            &l,
            &Method::Naive,
            &RgbSpace::xyz(),
            Order::Direct,
            patches(),
        )
        .unwrap();
        let sharp = compare(
            &l,
            &Method::Naive,
            &RgbSpace::sharp(),
            Order::Direct,
            patches(),
        )
        .unwrap();
        assert!(
            sharp.median < xyz.median,
            "sharp {} xyz {}",
            sharp.median,
            xyz.median
        );
    }

    #[test]
    fn one_bounce_prefiltered_is_small_but_not_zero() {
        let l = Lighting::equal_luminance(&["F2"]).unwrap();
        let r = compare(
            &l,
            &Method::Prefiltered("F2".into()),
            &RgbSpace::sharp(),
            Order::OneBounce,
            patches(),
        )
        .unwrap();
        assert_eq!(r.count, 576);
        assert!(r.median > 0.0 && r.median < 3.0, "{}", r.median);
    }

    #[test]
    fn percentile_matches_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&v, 50.0), 2.5);
        assert!((percentile(&v, 98.0) - 3.94).abs() < 1e-12);
    }
}
