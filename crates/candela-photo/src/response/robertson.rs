//! Robertson, Borman and Stevenson, "Estimation-theoretic approach to dynamic range
//! enhancement using multiple exposures", J. Electronic Imaging 12(2), 2003: alternating
//! maximum-likelihood estimates of the sample irradiances and of the inverse response
//! table (each code's value the mean of the exposures times irradiances that produced
//! it), with Gaussian weights.

use rayon::prelude::*;

use super::{
    bin8, normalise_table, samples_max, Calibration, Curve, Method, Model, Response, Samples,
};
use crate::error::{PhotoError, Result};

/// Robertson et al. 2003 (see the module notes): Gaussian weights
/// `exp(−4 (z − 127.5)² / 127.5²)`, clipped codes (0, 255) left out of the irradiance
/// estimate, `iterations` rounds; codes without data are interpolated and the top code
/// extrapolated from its neighbours before normalising to 1.
pub fn robertson(samples: &Samples, exposures: &[f64], iterations: usize) -> Result<Calibration> {
    let nf = samples.frames;
    let max = samples_max(samples);
    let np = samples.len();
    let w: Vec<f64> = (0..256)
        .map(|z| {
            if z == 0 || z == 255 {
                0.0
            } else {
                let d = (z as f64 - 127.5) / 127.5;
                (-4.0 * d * d).exp()
            }
        })
        .collect();
    let curves: Vec<Curve> = (0..3)
        .into_par_iter()
        .map(|ch| {
            let z: Vec<usize> = samples.codes[ch].iter().map(|&c| bin8(c, max)).collect();
            let mut inv: Vec<f64> = (0..256).map(|i| (i as f64 / 255.0).powf(2.2)).collect();
            let mut x = vec![0.0; np];
            for _ in 0..iterations.max(1) {
                for (p, xp) in x.iter_mut().enumerate() {
                    let (mut num, mut den) = (0.0, 0.0);
                    for q in 0..nf {
                        let zz = z[p * nf + q];
                        num += w[zz] * exposures[q] * inv[zz];
                        den += w[zz] * exposures[q] * exposures[q];
                    }
                    *xp = if den > 0.0 { num / den } else { -1.0 };
                }
                let mut sum = vec![0.0; 256];
                let mut cnt = vec![0usize; 256];
                for p in 0..np {
                    if x[p] < 0.0 {
                        continue;
                    }
                    for q in 0..nf {
                        let zz = z[p * nf + q];
                        sum[zz] += exposures[q] * x[p];
                        cnt[zz] += 1;
                    }
                }
                let known: Vec<usize> = (1..255).filter(|&i| cnt[i] > 0).collect();
                if known.len() < 4 {
                    return Err(PhotoError::Response(
                        "too few unclipped samples for Robertson's method".into(),
                    ));
                }
                for i in 0..256 {
                    inv[i] = if (1..255).contains(&i) && cnt[i] > 0 {
                        sum[i] / cnt[i] as f64
                    } else {
                        f64::NAN
                    };
                }
                fill_gaps(&mut inv, &known);
                let mid = inv[128];
                if mid > 0.0 {
                    inv.iter_mut().for_each(|v| *v /= mid);
                }
            }
            normalise_table(inv)
        })
        .collect::<Result<_>>()?;
    let [r, g, b]: [Curve; 3] = curves.try_into().expect("three channels");
    Ok(Calibration {
        response: Response {
            curves: [r, g, b],
            method: Method::Robertson,
        },
        exposures: exposures.to_vec(),
        residual: [0.0; 3],
        models: [Model::Table; 3],
    })
}

/// Interpolate NaN entries between known ones; extrapolate the ends linearly from the
/// two nearest known entries; keep the table non-decreasing.
fn fill_gaps(t: &mut [f64], known: &[usize]) {
    let n = t.len();
    let (first, last) = (known[0], known[known.len() - 1]);
    for pair in known.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        for i in a + 1..b {
            let f = (i - a) as f64 / (b - a) as f64;
            t[i] = t[a] * (1.0 - f) + t[b] * f;
        }
    }
    let (k0, k1) = (known[1], first);
    let slope = (t[k0] - t[k1]) / (k0 - k1) as f64;
    for i in 0..first {
        t[i] = (t[first] - slope * (first - i) as f64).max(0.0);
    }
    let k2 = known[known.len() - 2];
    let slope = (t[last] - t[k2]) / (last - k2) as f64;
    for i in last + 1..n {
        t[i] = t[last] + slope * (i - last) as f64;
    }
    for i in 1..n {
        if t[i] < t[i - 1] {
            t[i] = t[i - 1];
        }
    }
}
