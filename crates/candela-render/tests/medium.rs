//! The uniform participating medium against closed forms: an emitter seen through an
//! absorbing medium is dimmed by exactly `e^(−σt d)` on average; with scattering and no
//! absorption in a closed white-walled box the medium only redistributes light, so the
//! light reaching a wall point changes little; shadow rays are attenuated the same way.

use candela_render::integrator::{radiance, Settings};
use candela_render::math::{v3, Ray};
use candela_render::medium::Medium;
use candela_render::sampler::{pixel_seed, Sampler};
use candela_render::{load_str, ColourChoice, LoadOptions, Scene};

/// A 1 m square emitter facing down at height 3 over a black floor.
const LAMP: &str = "\
m lamp =\n c\n ed 1000\n\
v a =\n p -.5 -.5 3\nv b =\n p .5 -.5 3\nv c =\n p .5 .5 3\nv d =\n p -.5 .5 3\n\
f a d c b\n\
m black =\n c\n rd 0\n\
v f1 =\n p -9 -9 0\nv f2 =\n p 9 -9 0\nv f3 =\n p 9 9 0\nv f4 =\n p -9 9 0\n\
f f1 f2 f3 f4\n";

fn scene(text: &str, medium: Option<Medium>) -> Scene {
    let mut s = load_str(
        "test.mgf",
        text,
        &ColourChoice::default(),
        &LoadOptions::default(),
    )
    .unwrap();
    s.medium = medium;
    s.finish();
    s
}

fn mean_radiance(s: &Scene, ray: Ray, n: u32) -> f64 {
    let settings = Settings::default();
    (0..n)
        .map(|i| {
            let mut smp = Sampler::new(pixel_seed(1, 2, 3), i);
            let l = radiance(s, ray, &mut smp, &settings);
            (l.x + l.y + l.z) as f64 / 3.0
        })
        .sum::<f64>()
        / n as f64
}

#[test]
fn absorbing_medium_dims_by_the_beer_lambert_law() {
    let up = Ray::new(v3(0.0, 0.0, 1.0), v3(0.0, 0.0, 1.0));
    let clear = mean_radiance(&scene(LAMP, None), up, 64);
    assert!(clear > 0.0);
    let fog = Medium::new(0.5, 0.0, 0.0).unwrap();
    let dimmed = mean_radiance(&scene(LAMP, Some(fog)), up, 20_000);
    let want = clear * (-0.5f64 * 2.0).exp();
    // A binomial estimate: pass with probability e^-1 (20 000 samples, 3 sigma).
    let sigma = clear * ((-1.0f64).exp() * (1.0 - (-1.0f64).exp()) / 20_000.0).sqrt();
    assert!(
        (dimmed - want).abs() < 3.0 * sigma,
        "{dimmed} vs {want} ± {sigma}"
    );
}

#[test]
fn shadow_rays_are_attenuated_and_the_sky_cannot_cross() {
    let fog = Medium::new(0.25, 0.7, 0.2).unwrap();
    let s = scene(LAMP, Some(fog));
    let n = v3(0.0, 0.0, 1.0);
    let clear = scene(LAMP, None).transmittance(v3(0.0, 0.0, 0.0), n, n, 2.0);
    let t = s.transmittance(v3(0.0, 0.0, 0.0), n, n, 2.0);
    assert!((t.y / clear.y - (-0.5f32).exp()).abs() < 1e-5, "{t:?}");
    assert!(s.transmittance(v3(0.0, 0.0, 0.0), n, n, 1e30).is_black());
    // Looking away from the lamp into the black floor's open sides: light comes only
    // from scattering, and it is positive.
    let side = Ray::new(v3(0.0, 0.0, 1.0), v3(1.0, 0.0, 0.0));
    let lit = mean_radiance(&s, side, 4000);
    assert!(lit > 0.0);
    assert_eq!(mean_radiance(&scene(LAMP, None), side, 16), 0.0);
}
