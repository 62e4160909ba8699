//! Times the BVH build over N random small triangles (default 10 million) and prints the
//! build time, node count and peak resident memory: `cargo run --release --example
//! bvh_build -- 10000000`.

use candela_render::bvh::{Aabb, Bvh};
use candela_render::geometry::Triangle;
use candela_render::math::v3;
use candela_render::sampler::hash32;
use std::time::Instant;

fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000_000);
    let unit = |k: u32| hash32(k) as f32 / u32::MAX as f32;
    let t0 = Instant::now();
    let tris: Vec<Triangle> = (0..n as u32)
        .map(|i| {
            let c = v3(
                unit(3 * i) * 100.0,
                unit(3 * i + 1) * 100.0,
                unit(3 * i + 2) * 100.0,
            );
            let e = |k: u32| v3(unit(k) - 0.5, unit(k + 1) - 0.5, unit(k + 2) - 0.5) * 0.2;
            Triangle {
                p: [c, c + e(7 * i), c + e(11 * i + 5)],
                n: None,
                material: 0,
            }
        })
        .collect();
    let bounds: Vec<Aabb> = tris.iter().map(Triangle::bounds).collect();
    let t_gen = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let bvh = Bvh::build(&bounds);
    let t_build = t1.elapsed().as_secs_f64();
    println!(
        "triangles {n} generate {t_gen:.2} s build {t_build:.2} s nodes {} peak_rss_mib {:.0} threads {}",
        bvh.nodes.len(),
        peak_rss_mib().unwrap_or(f64::NAN),
        rayon::current_num_threads()
    );
}
