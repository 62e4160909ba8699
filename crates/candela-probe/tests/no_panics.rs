//! Property test: no layout or ball function panics on arbitrary input, and whatever
//! they return is finite.

use candela_image::{Channels, Image};
use candela_probe::{Ball, BallMapping, Camera, EnvMap, Frame, Geometry, Layout};
use proptest::prelude::*;

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e3f64..1e3,
        -2.0f64..2.0,
        Just(0.0),
        Just(-0.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        any::<f64>(),
    ]
}

fn layout() -> impl Strategy<Value = Layout> {
    prop_oneof![
        Just(Layout::LatLong),
        Just(Layout::Angular),
        Just(Layout::Cube),
        Just(Layout::Octahedral),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn layout_functions_never_panic(
        layout in layout(),
        w in 0u32..40,
        h in 0u32..250,
        u in any_f64(),
        v in any_f64(),
        d in [any_f64(), any_f64(), any_f64()],
        i in any::<u32>(),
        j in any::<u32>(),
        di in -3i32..4,
        dj in -3i32..4,
    ) {
        let _ = Geometry::new(layout, w, h);
        let _ = Geometry::with_width(layout, w);
        let _ = layout.width_for_detail(u);
        if let Ok(g) = Geometry::with_width(layout, w.max(2)) {
            if let Some(dir) = g.pixel_to_direction(u, v) {
                prop_assert!(dir.iter().all(|c| c.is_finite()));
            }
            if let Some([a, b]) = g.direction_to_pixel(d) {
                prop_assert!(a.is_finite() && b.is_finite());
                prop_assert!((0.0..=g.width() as f64).contains(&a));
                prop_assert!((0.0..=g.height() as f64).contains(&b));
            }
            let (lo, hi) = g.density(d);
            prop_assert!(lo.is_finite() && hi.is_finite() && lo <= hi * (1.0 + 1e-9));
            let (ii, jj) = (i % (g.width() + 2), j % (g.height() + 2));
            let o = g.pixel_solid_angle(ii, jj);
            prop_assert!(o.is_finite() && o >= 0.0);
            let _ = g.is_valid(i, j);
            if let Some((a, b)) = g.neighbour(ii, jj, di, dj) {
                prop_assert!(a < g.width() && b < g.height());
            }
            let _ = g.neighbour(i, j, di, dj);
            let n = (g.width() * g.height()) as usize;
            let img = Image::from_data(g.width(), g.height(), Channels::Y, vec![1.0; n]).unwrap();
            let map = EnvMap::new(img, layout).unwrap();
            let mut out = [0.0; 4];
            if map.sample(d, &mut out) {
                prop_assert!((out[0] - 1.0).abs() < 1e-9, "{out:?}");
            }
        }
    }

    #[test]
    fn ball_functions_never_panic(
        x in any_f64(), y in any_f64(), r in any_f64(),
        dist in any_f64(), fov in any_f64(),
        px in any_f64(), py in any_f64(),
        d in [any_f64(), any_f64(), any_f64()],
        text in ".{0,20}",
    ) {
        let _ = text.parse::<Ball>();
        let _ = Camera::from_fov(fov, 100, r);
        let ball = Ball { x, y, radius: r };
        for camera in [Camera::Orthographic, Camera::Perspective { distance: dist }] {
            if let Ok(m) = BallMapping::new(ball, camera, Frame::default(), 200, 200) {
                if let Some(v) = m.reflect(px, py) {
                    prop_assert!(v.iter().all(|c| c.is_finite()));
                }
                if let Some([a, b]) = m.locate(d) {
                    prop_assert!(a.is_finite() && b.is_finite());
                }
                prop_assert!(m.density(d).is_finite());
                prop_assert!(m.camera_angle(d).is_finite());
            }
        }
    }
}
