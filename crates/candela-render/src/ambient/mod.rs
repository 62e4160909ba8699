//! Irradiance caching (seed: course notes "Global Illumination" / "Indirect
//! Calculation"; Ward, Rubinstein & Clear 1988; Ward & Heckbert 1992): diffuse
//! indirect irradiance is computed by sampling the hemisphere at sparse points, cached
//! with a validity radius and gradients, and interpolated everywhere else; direct
//! light, specular and glossy paths stay path traced.
//!
//! * [`hemisphere`]: stratified hemisphere sampling, harmonic mean distance, `-as`
//!   supersampling, rotational and translational gradients;
//! * [`cache`]: records, Ward's error and weight, lookup, neighbour clamping;
//! * [`placement`]: where records go, deterministically (coarse-to-fine pixel grids,
//!   records computed in parallel and added in a fixed order);
//! * [`file`]: the persistent ambient file (Radiance's `-af`).

pub mod cache;
pub mod file;
pub mod hemisphere;
pub mod placement;
pub mod sensors;

pub use cache::{AmbientCache, AmbientRecord};

/// Settings of the irradiance cache, with Radiance's option names.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AmbientParams {
    /// `-aa`: accuracy, the largest error ε a record may be used at (Radiance default
    /// 0.1; 0 turns the cache off).
    pub accuracy: f32,
    /// `-ad`: hemisphere samples per record (Radiance default 1024).
    pub divisions: u32,
    /// `-as`: extra samples in the cells that differ most from their neighbours
    /// (Radiance default 512).
    pub supersamples: u32,
    /// `-ar`: ambient resolution; records are at least scene size × `-aa` / `-ar`
    /// apart (0: no bound; Radiance default 256).
    pub resolution: u32,
    /// `-ab`: bounces of indirect light behind a record (Radiance default 0 there; 1
    /// and more are what the cache is for).
    pub bounces: u32,
    /// `-av`: radiance (RGB, W/sr/m²) assumed to arrive from every direction once the
    /// bounces are spent (Radiance default 0).
    pub value: [f32; 3],
}

impl Default for AmbientParams {
    fn default() -> Self {
        AmbientParams {
            accuracy: 0.1,
            divisions: 1024,
            supersamples: 512,
            resolution: 256,
            bounces: 2,
            value: [0.0; 3],
        }
    }
}

impl AmbientParams {
    /// Checks the values, with messages that name the option.
    pub fn validate(&self) -> Result<(), String> {
        if !self.accuracy.is_finite() || self.accuracy < 0.0 {
            return Err(format!(
                "-aa {}: the ambient accuracy must be a number of at least 0 (0.1 to 0.3 is usual)",
                self.accuracy
            ));
        }
        if self.accuracy > 1.0 {
            return Err(format!(
                "-aa {}: an ambient accuracy above 1 would reuse records across whole surfaces; use 0.05 to 0.3",
                self.accuracy
            ));
        }
        if self.divisions == 0 {
            return Err(
                "-ad 0: a record needs at least one hemisphere sample (512 to 4096 is usual)"
                    .into(),
            );
        }
        if self.divisions > 1 << 20 {
            return Err(format!(
                "-ad {}: more than 1048576 hemisphere samples per record",
                self.divisions
            ));
        }
        if self.supersamples > self.divisions {
            return Err(format!(
                "-as {}: more supersamples than hemisphere divisions (-ad {})",
                self.supersamples, self.divisions
            ));
        }
        if self.resolution > 1 << 20 {
            return Err(format!(
                "-ar {}: an ambient resolution above 1048576 is not meaningful (32 to 1024 is usual)",
                self.resolution
            ));
        }
        if self.bounces > 64 {
            return Err(format!("-ab {}: at most 64 ambient bounces", self.bounces));
        }
        if self.value.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(format!(
                "-av {} {} {}: the ambient value must be three radiances of at least 0",
                self.value[0], self.value[1], self.value[2]
            ));
        }
        Ok(())
    }

    /// The values that make records of one run usable in another (the file's key).
    pub fn key_bytes(&self) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend_from_slice(&self.accuracy.to_le_bytes());
        b.extend_from_slice(&self.divisions.to_le_bytes());
        b.extend_from_slice(&self.supersamples.to_le_bytes());
        b.extend_from_slice(&self.resolution.to_le_bytes());
        b.extend_from_slice(&self.bounces.to_le_bytes());
        for v in self.value {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b
    }
}

/// FNV-1a, 64 bits: a stable hash for the ambient file's scene and settings keys
/// (std's hasher is not specified to stay the same between releases, and the keys
/// must).
pub fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// FNV-1a's offset basis.
pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_settings_are_refused_with_the_option_named() {
        let bad = [
            AmbientParams {
                accuracy: -0.1,
                ..Default::default()
            },
            AmbientParams {
                accuracy: f32::NAN,
                ..Default::default()
            },
            AmbientParams {
                divisions: 0,
                ..Default::default()
            },
            AmbientParams {
                resolution: u32::MAX,
                ..Default::default()
            },
            AmbientParams {
                supersamples: 5000,
                divisions: 100,
                ..Default::default()
            },
            AmbientParams {
                value: [0.0, -1.0, 0.0],
                ..Default::default()
            },
        ];
        let names = ["-aa", "-aa", "-ad", "-ar", "-as", "-av"];
        for (p, name) in bad.iter().zip(names) {
            let e = p.validate().unwrap_err();
            assert!(e.starts_with(name), "{e}");
        }
        assert!(AmbientParams::default().validate().is_ok());
    }

    #[test]
    fn fnv_matches_the_published_test_vector() {
        // FNV-1a 64 of "a" (Fowler–Noll–Vo reference vectors).
        assert_eq!(fnv1a(b"a", FNV_OFFSET), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a(b"", FNV_OFFSET), FNV_OFFSET);
    }
}
