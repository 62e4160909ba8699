//! Instanced MGF includes against the same scene with every include expanded: the
//! same surfaces must be found by the same rays, whatever the transforms (rotation,
//! scale, mirror, arrays) and material contexts of the includes.

use candela_render::math::{v3, Ray, V3};
use candela_render::scene::Hit;
use candela_render::{load_file, ColourChoice, LoadOptions, Scene};
use std::path::PathBuf;

fn scene_dir(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("candela-instancing-{name}-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("parts")).unwrap();
    dir
}

/// A chair-like part: a seat box with a smoothed backrest, in its own file, using the
/// material in force where it is included plus one of its own.
const PART: &str = "\
v a = \n p 0 0 0\nv b =\n p .5 0 0\nv c =\n p .5 .5 0\nv d =\n p 0 .5 0\n\
v e =\n p 0 0 .4\nv f =\n p .5 0 .4\nv g =\n p .5 .5 .4\nv h =\n p 0 .5 .4\n\
f a d c b\nf e f g h\nf a b f e\nf b c g f\nf c d h g\nf d a e h\n\
m legs =\n c\n  cxy .4 .4\n rd .3\n\
v n1 =\n p 0 .5 .4\n n -.3 1 .2\nv n2 =\n p .5 .5 .4\n n .3 1 .2\n\
v n3 =\n p .5 .5 1\n n .3 1 -.2\nv n4 =\n p 0 .5 1\n n -.3 1 -.2\n\
f n1 n2 n3 n4\n";

const ROOM: &str = "\
m floor =\n c\n rd .5\n\
v f1 =\n p -5 -5 0\nv f2 =\n p 5 -5 0\nv f3 =\n p 5 5 0\nv f4 =\n p -5 5 0\n\
f f1 f2 f3 f4\n\
m red =\n c\n  cxy .6 .3\n rd .4\n\
i parts/part.mgf\n\
i parts/part.mgf -rz 90 -t 1 0 0\n\
i parts/part.mgf -mx -s 1.5 -t -1 2 0\n\
m blue =\n c\n  cxy .2 .2\n rd .4\n\
i parts/part.mgf -t 0 -2 0 -a 3 -t .8 0 0 -a 2 -t 0 -.9 0\n\
xf -rx 10 -t 0 0 .1\n\
i parts/part.mgf -ry 5 -t 2 2 0\n\
xf\n";

fn load(dir: &std::path::Path, flatten: bool) -> Scene {
    let opts = LoadOptions {
        flatten_includes: flatten,
        ..LoadOptions::default()
    };
    let mut s = load_file(&dir.join("room.mgf"), &ColourChoice::default(), &opts).unwrap();
    s.finish();
    s
}

fn close(a: V3, b: V3, tol: f32) -> bool {
    (a - b).length() <= tol
}

fn same_hit(sa: &Scene, a: &Hit, sb: &Scene, b: &Hit) -> bool {
    let ma = &sa.materials[a.material as usize];
    let mb = &sb.materials[b.material as usize];
    (a.t - b.t).abs() <= 1e-4 * a.t.max(1.0)
        && close(a.ng, b.ng, 1e-4)
        && close(a.ns, b.ns, 1e-3)
        && a.front == b.front
        && ma.name == mb.name
        && (ma.albedo() - mb.albedo()).abs() <= 1e-6
}

#[test]
fn instanced_includes_are_hit_like_expanded_ones() {
    let dir = scene_dir("hits");
    std::fs::write(dir.join("parts/part.mgf"), PART).unwrap();
    std::fs::write(dir.join("room.mgf"), ROOM).unwrap();
    let inst = load(&dir, false);
    let flat = load(&dir, true);
    // 1 + 1 + 1 + 6 + 1 placements. The part leaves its own material `legs` current,
    // as it would expanded, so the includes read in the contexts red, legs, legs, blue,
    // legs: three prototypes.
    assert_eq!(inst.stats.instances, 10);
    assert_eq!(inst.prototypes.len(), 3);
    assert_eq!(flat.stats.instances, 0);
    let part_triangles = inst.prototypes[0].triangles.len() as u64;
    assert!(inst
        .prototypes
        .iter()
        .all(|p| p.triangles.len() as u64 == part_triangles));
    assert_eq!(inst.stats.instanced_triangles, 10 * part_triangles);
    assert_eq!(
        inst.triangles.len() as u64 + inst.stats.instanced_triangles,
        flat.triangles.len() as u64
    );
    assert_eq!(inst.stats.faces, flat.stats.faces);

    // Rays from several eye points over a grid of directions.
    let mut compared = 0;
    let mut hits = 0;
    for eye in [
        v3(0.3, -4.0, 2.0),
        v3(3.0, 3.0, 1.5),
        v3(-3.0, 1.0, 0.7),
        v3(0.2, 0.2, 3.0),
    ] {
        for i in 0..40 {
            for j in 0..40 {
                // Irregular offsets keep rays off the parts' edges, where either of two
                // faces is a right answer.
                let jitter = |k: u32| ((k.wrapping_mul(2_654_435_761) >> 8) % 1000) as f32 * 1e-4;
                let target = v3(
                    -3.0 + 0.15 * i as f32 + jitter(i * 41 + j),
                    -3.0 + 0.15 * j as f32 + jitter(j * 43 + i + 7),
                    0.35 + jitter(i + j * 47 + 3),
                );
                let d = (target - eye).normalized();
                let ray = Ray::new(eye, d);
                let a = inst.intersect(&ray, f32::INFINITY);
                let b = flat.intersect(&ray, f32::INFINITY);
                compared += 1;
                match (a, b) {
                    (Some(a), Some(b)) => {
                        hits += 1;
                        assert!(
                            same_hit(&inst, &a, &flat, &b),
                            "eye {eye:?} d {d:?}: {a:?} vs {b:?}"
                        );
                    }
                    (None, None) => {}
                    (a, b) => panic!("eye {eye:?} d {d:?}: {a:?} vs {b:?}"),
                }
                // Shadow rays agree too.
                let towards = v3(0.0, 0.0, 0.05) - eye;
                let dist = towards.length();
                let n = -towards / dist;
                let ta = inst.transmittance(eye, n, towards / dist, dist);
                let tb = flat.transmittance(eye, n, towards / dist, dist);
                assert_eq!(ta.is_black(), tb.is_black());
            }
        }
    }
    assert!(hits > compared / 2, "{hits} of {compared}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn includes_using_outer_vertices_are_not_reused() {
    let dir = scene_dir("outer");
    // The part's face uses vertex `o`, defined by the including file and moved between
    // the two includes: each include must see its own `o`.
    std::fs::write(
        dir.join("parts/tri.mgf"),
        "v a =\n p 0 0 0\nv b =\n p 1 0 0\nf a b o\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("room.mgf"),
        "m grey =\n c\n rd .5\nv o =\n p 0 1 0\ni parts/tri.mgf\n\
         v o =\n p 0 3 0\ni parts/tri.mgf -t 5 0 0\n",
    )
    .unwrap();
    let inst = load(&dir, false);
    let flat = load(&dir, true);
    assert_eq!(inst.prototypes.len(), 2);
    for x in [0.2f32, 5.2] {
        for y in [0.5f32, 2.0] {
            let ray = Ray::new(v3(x, y, 1.0), v3(0.0, 0.0, -1.0));
            let a = inst.intersect(&ray, f32::INFINITY).map(|h| h.t);
            let b = flat.intersect(&ray, f32::INFINITY).map(|h| h.t);
            assert_eq!(a, b, "at {x} {y}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn includes_that_emit_or_transmit_are_expanded() {
    let dir = scene_dir("lights");
    let lamp = "m glow =\n ed 100\nv a =\n p 0 0 0\nv b =\n p .2 0 0\nv c =\n p .2 .2 0\n\
                f a b c\n";
    std::fs::write(dir.join("parts/lamp.mgf"), lamp).unwrap();
    std::fs::write(
        dir.join("room.mgf"),
        "i parts/lamp.mgf -t 0 0 2\ni parts/lamp.mgf -t 1 0 2 -rz 45\n",
    )
    .unwrap();
    let s = load(&dir, false);
    assert_eq!(s.stats.instances, 0);
    assert_eq!(s.triangles.len(), 2);
    assert_eq!(s.stats.emitters, 2);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn errors_inside_an_include_name_the_include() {
    let dir = scene_dir("errors");
    std::fs::write(dir.join("parts/bad.mgf"), "v a =\n p 0 0 0\nf a b c\n").unwrap();
    std::fs::write(dir.join("room.mgf"), "i parts/bad.mgf -t 1 0 0\n").unwrap();
    let opts = LoadOptions::default();
    let e = load_file(&dir.join("room.mgf"), &ColourChoice::default(), &opts).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("bad.mgf"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
