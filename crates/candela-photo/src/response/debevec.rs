//! Debevec and Malik, "Recovering high dynamic range radiance maps from photographs",
//! SIGGRAPH 1997: `g = ln f⁻¹` tabulated over 256 codes from
//! `w(Z)(g(Z) − ln E − ln Δt) = 0` plus a second-difference smoothness term `λ`, solved
//! jointly with the sample irradiances.

use rayon::prelude::*;

use super::{
    bin8, normalise_table, samples_max, Calibration, Curve, Method, Model, Response, Samples,
};
use crate::error::{PhotoError, Result};
use crate::linalg::NormalEquations;

/// Debevec–Malik 1997 (see the module notes) with smoothness `lambda` on up to 400 of
/// the samples, hat weights `w(z) = min(z, 255 − z)`, `g(128) = 0`; the table is then
/// normalised to 1 at the top code.
pub fn debevec(samples: &Samples, exposures: &[f64], lambda: f64) -> Result<Calibration> {
    let s = samples.thin(400);
    let nf = s.frames;
    let max = samples_max(&s);
    let np = s.len();
    let w = |z: usize| -> f64 { (z.min(255 - z)) as f64 };
    let curves: Vec<Curve> = (0..3)
        .into_par_iter()
        .map(|ch| {
            let n = 256 + np;
            let mut ne = NormalEquations::new(n);
            for p in 0..np {
                for q in 0..nf {
                    let z = bin8(s.codes[ch][p * nf + q], max);
                    let wz = w(z);
                    if wz == 0.0 {
                        continue;
                    }
                    ne.add_sparse(&[(z, 1.0), (256 + p, -1.0)], exposures[q].ln(), wz * wz);
                }
            }
            ne.add_sparse(&[(128, 1.0)], 0.0, 1.0);
            for z in 1..255 {
                let k = lambda * w(z);
                ne.add_sparse(&[(z - 1, 1.0), (z, -2.0), (z + 1, 1.0)], 0.0, k * k);
            }
            // End codes carry no data; tie them to their neighbours' trend weakly.
            ne.add_sparse(&[(0, 1.0), (1, -2.0), (2, 1.0)], 0.0, lambda * lambda);
            ne.add_sparse(&[(253, 1.0), (254, -2.0), (255, 1.0)], 0.0, lambda * lambda);
            let x = ne.solve().ok_or_else(|| {
                PhotoError::Response(
                    "Debevec-Malik system is singular (a sample never seen unclipped)".into(),
                )
            })?;
            normalise_table(x[..256].iter().map(|g| g.exp()).collect())
        })
        .collect::<Result<_>>()?;
    let [r, g, b]: [Curve; 3] = curves.try_into().expect("three channels");
    Ok(Calibration {
        response: Response {
            curves: [r, g, b],
            method: Method::Debevec,
        },
        exposures: exposures.to_vec(),
        residual: [0.0; 3],
        models: [Model::Table; 3],
    })
}
