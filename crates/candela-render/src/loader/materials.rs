//! MGF materials as the renderer's: colours prefiltered into the rendering space (seed
//! App. C), `ed` as the radiance of a diffuse emitter, and mgf2rad's rule for what is
//! glass (a dielectric, or a thin pane when two-sided).

use super::WHITE_EFFICACY;
use crate::colour::ColourSetup;
use crate::material::{Interface, Material};
use crate::math::V3;
use candela_color::{MgfColor, Spectrum};

/// Reflectance spectrum of an MGF colour with luminous reflectance `value` (its Y
/// under equal energy, as mgf2rad's `cvtcolor` takes it).
fn scaled_spectrum(c: &MgfColor, value: f64) -> Spectrum {
    let s = c.spectrum();
    let y = crate::colour::y_equal_energy(&s);
    let k = if y > 0.0 { value / y } else { 0.0 };
    Spectrum::new(
        s.wavelengths().to_vec(),
        s.values().iter().map(|v| v * k).collect(),
    )
    .expect("same grid")
}

fn reflectance(c: &MgfColor, value: f64, setup: &ColourSetup) -> V3 {
    if value <= 0.0 {
        return V3::ZERO;
    }
    let rgb = setup.reflectance_rgb(&scaled_spectrum(c, value));
    V3::from_f64(rgb.map(|x| x.max(0.0)))
}

/// The reflectance spectra of a material's diffuse and specular reflection (those
/// present), for choosing the rendering space; emitters are left out.
pub(super) fn reflectance_spectra(m: &candela_scene::mgf::Material) -> Vec<Spectrum> {
    if m.ed > 0.0 {
        return Vec::new();
    }
    [(&m.rd_c, m.rd), (&m.rs_c, m.rs)]
        .into_iter()
        .filter(|(_, v)| *v > 0.0)
        .map(|(c, v)| scaled_spectrum(c, v))
        .collect()
}

pub(super) fn convert_material(
    name: &str,
    m: &candela_scene::mgf::Material,
    setup: &ColourSetup,
) -> Material {
    let emission = if m.ed > 0.0 {
        let rgb = setup.unit_luminance_rgb(&m.ed_c.spectrum());
        V3::from_f64(rgb) * (m.ed / (std::f64::consts::PI * WHITE_EFFICACY)) as f32
    } else {
        V3::ZERO
    };
    // mgf2rad's rule for glass and dielectrics.
    let glassy = m.nr > 1.1
        && m.ts > 0.25
        && m.rs <= 0.125
        && m.td <= 0.01
        && m.rd <= 0.01
        && m.rs_a <= 0.01
        && m.ts_a <= 0.01;
    let interface = if glassy && !m.two_sided {
        Interface::Dielectric { ior: m.nr as f32 }
    } else if glassy {
        Interface::ThinPane { ior: m.nr as f32 }
    } else if m.ts > 0.0 && m.ts_a <= 0.0 {
        Interface::ThinPane { ior: 0.0 }
    } else {
        Interface::Surface
    };
    Material::new(
        name,
        reflectance(&m.rd_c, m.rd, setup),
        reflectance(&m.td_c, m.td, setup),
        reflectance(&m.rs_c, m.rs, setup),
        m.rs_a as f32,
        reflectance(&m.ts_c, m.ts, setup),
        m.ts_a as f32,
        interface,
        emission,
    )
    .with_scalar_weights([m.rd, m.td, m.rs, m.ts].map(|v| v as f32))
}
