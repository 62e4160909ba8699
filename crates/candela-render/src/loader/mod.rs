//! Builds a [`Scene`] from MGF (seed App. B) through the candela-scene parser: faces
//! become triangles (concave ones by ear clipping), spheres, cylinders, cones and rings
//! stay analytic (emitters among them; panes, tori and prisms arrive reduced to faces,
//! and all curves with `facet_curves`), `ies` entities become luminaires with their
//! luminous openings, and every colour is prefiltered (seed App. C) into the rendering
//! space for the scene's dominant illuminant.
//!
//! One module a job: [`collector`] takes what the parser delivers, [`curves`] places
//! cones and rings, [`includes`] instances or flattens included files, [`materials`]
//! converts materials and [`luminaires`] places IES luminaires; this module assembles
//! the scene.

mod collector;
mod curves;
mod includes;
mod luminaires;
mod materials;
#[cfg(test)]
mod tests;

use crate::colour::ColourSetup;
use crate::emitter_shape::EmitterShape;
use crate::error::{RenderError, Result};
use crate::light::{Emitter, Profile, Shape};
use crate::scene::Scene;
use candela_color::Spectrum;
use candela_scene::mgf::Parser;
use collector::Collector;
use std::path::Path;

/// Radiance's luminous efficacy of its white, lm/W (`WHTEFFICACY`).
pub const WHITE_EFFICACY: f64 = 179.0;

/// Options for loading.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// Subdivisions per quarter circle for reduced curved entities (0: the default 5).
    pub nqcdivs: usize,
    /// Files the scene may refer to by name (`ies` paths) without touching the disk.
    pub embedded: Vec<(String, String)>,
    /// Expand every include into world-space triangles instead of instancing it.
    pub flatten_includes: bool,
    /// Reduce cones, cylinders and rings to faces (as the MGF parser does for
    /// handlers without them) instead of keeping them analytic.
    pub facet_curves: bool,
}

/// Loads an MGF file.
pub fn load_file(path: &Path, colour: &ColourChoice, opts: &LoadOptions) -> Result<Scene> {
    let mut parser = new_parser(opts);
    parser.load(path).map_err(RenderError::Mgf)?;
    build(parser.handler, colour)
}

/// Loads MGF text (includes and `ies` paths relative to the current directory unless
/// embedded).
pub fn load_str(
    name: &str,
    text: &str,
    colour: &ColourChoice,
    opts: &LoadOptions,
) -> Result<Scene> {
    let mut parser = new_parser(opts);
    parser.load_str(name, text).map_err(RenderError::Mgf)?;
    build(parser.handler, colour)
}

fn new_parser(opts: &LoadOptions) -> Parser<Collector> {
    let c = Collector {
        embedded: opts.embedded.iter().cloned().collect(),
        instancing: !opts.flatten_includes,
        nqcdivs: opts.nqcdivs,
        facet_curves: opts.facet_curves,
        ..Collector::default()
    };
    let mut p = Parser::new(c);
    if opts.nqcdivs > 0 {
        p.nqcdivs = opts.nqcdivs;
    }
    p
}

/// How colours are handled: rendering space, dominant illuminant, environment.
#[derive(Debug, Clone)]
pub struct ColourChoice {
    /// `auto` (chosen per scene, [`crate::colour::ColourSetup::new`]), `srgb`, `sharp`
    /// or `xyz`.
    pub space: String,
    /// Dominant illuminant name (candela-color `illuminant::by_name`), or `None` to
    /// derive it from the emitters (daylight D65 when a sky is given).
    pub illuminant: Option<String>,
    /// Will a sky be added (its D65 colour then dominates unless overridden)?
    pub daylight: bool,
    /// Spectral band mode: render spectral values at these three wavelengths (nm)
    /// instead of RGB ([`crate::colour::ColourSetup::with_bands`]).
    pub bands: Option<[f64; 3]>,
}

impl Default for ColourChoice {
    fn default() -> Self {
        ColourChoice {
            space: "auto".into(),
            illuminant: None,
            daylight: false,
            bands: None,
        }
    }
}

fn build(mut c: Collector, choice: &ColourChoice) -> Result<Scene> {
    let (prototypes, instances, instanced_triangles) = includes::place_includes(&mut c);
    // The dominant illuminant: the flux-weighted mix of the emitters' spectra.
    let mut parts: Vec<(f64, Spectrum)> = Vec::new();
    let mut area = vec![0f64; c.materials.len()];
    for t in &c.triangles {
        area[t.material as usize] += t.area() as f64;
    }
    for s in &c.spheres {
        area[s.material as usize] += EmitterShape::area(s) as f64;
    }
    for k in &c.cones {
        area[k.material as usize] += EmitterShape::area(k) as f64;
    }
    for g in &c.rings {
        area[g.material as usize] += EmitterShape::area(g) as f64;
    }
    for (k, (_, m)) in c.materials.iter().enumerate() {
        if m.ed > 0.0 && area[k] > 0.0 {
            parts.push((m.ed * area[k], m.ed_c.spectrum()));
        }
    }
    for l in &c.luminaires {
        parts.push((l.dist.total_lumens() * l.multiplier, l.colour.spectrum()));
    }
    let space = if choice.bands.is_some() {
        // Band mode renders spectral values; the space does not matter.
        "sharp"
    } else {
        &choice.space
    };
    let reflectances: Vec<Spectrum> = if space.eq_ignore_ascii_case("auto") {
        c.materials
            .iter()
            .flat_map(|(_, m)| materials::reflectance_spectra(m))
            .collect()
    } else {
        Vec::new()
    };
    let setup = ColourSetup::new(
        space,
        choice.illuminant.as_deref(),
        choice.daylight,
        &parts,
        &reflectances,
    )?;
    let setup = match choice.bands {
        Some(b) => setup.with_bands(b),
        None => setup,
    };
    let mut scene = Scene::default();
    scene.stats = crate::scene::SceneStats {
        faces: c.faces,
        degenerate_faces: c.degenerate,
        spheres: c.spheres.len() as u64,
        warnings: c.warnings,
        ..Default::default()
    };
    for (name, m) in &c.materials {
        scene
            .materials
            .push(materials::convert_material(name, m, &setup));
    }
    scene.triangles = c.triangles;
    scene.spheres = c.spheres;
    scene.stats.cones = c.cones.len() as u64;
    scene.stats.rings = c.rings.len() as u64;
    scene.cones = c.cones;
    scene.rings = c.rings;
    scene.stats.instances = instances.len() as u64;
    scene.stats.instanced_triangles = instanced_triangles;
    scene.prototypes = prototypes;
    scene.instances = instances;
    // Emitted flux per unit area in Radiance watts (ed / 179), by material.
    let raw_ed: Vec<f32> = c
        .materials
        .iter()
        .map(|(_, m)| (m.ed.max(0.0) / WHITE_EFFICACY) as f32)
        .collect();
    // Emitting primitives.
    for (i, t) in scene.triangles.iter().enumerate() {
        let m = &scene.materials[t.material as usize];
        if !m.emission.is_black() {
            scene.emitters.push(Emitter {
                shape: Shape::Triangle(i as u32),
                profile: Profile::Uniform(m.emission),
                // Luminous power (colour-independent, so band renders pick alike).
                power: raw_ed[t.material as usize] * t.area(),
            });
        }
    }
    let curved = scene
        .spheres
        .iter()
        .enumerate()
        .map(|(i, s)| (Shape::Sphere(i as u32), s.material, EmitterShape::area(s)))
        .chain(
            scene
                .cones
                .iter()
                .enumerate()
                .map(|(i, k)| (Shape::Cone(i as u32), k.material, EmitterShape::area(k))),
        )
        .chain(
            scene
                .rings
                .iter()
                .enumerate()
                .map(|(i, g)| (Shape::Ring(i as u32), g.material, EmitterShape::area(g))),
        );
    let mut curved_emitters = Vec::new();
    for (shape, material, area) in curved {
        let m = &scene.materials[material as usize];
        if !m.emission.is_black() {
            curved_emitters.push(Emitter {
                shape,
                profile: Profile::Uniform(m.emission),
                power: area * raw_ed[material as usize],
            });
        }
    }
    scene.emitters.extend(curved_emitters);
    for raw in &c.luminaires {
        luminaires::add_luminaire(&mut scene, raw, &setup);
    }
    scene.stats.triangles = scene.triangles.len() as u64;
    scene.stats.emitters = scene.emitters.len() as u64;
    scene.stats.luminaires = scene.luminaires.len() as u64;
    scene.colour = Some(setup);
    Ok(scene)
}
