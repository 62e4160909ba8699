//! The ambient file (Radiance's `-af`): cached records kept between runs of the same
//! scene with the same settings, so that other views and later runs start from them
//! and add to them.
//!
//! Format, version 1 (little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 16 | magic `CANDELA-AMBIENT\n` |
//! | 4 | version (1) |
//! | 8 | scene key: FNV-1a 64 of geometry, materials, lights and sky |
//! | 8 | settings key: FNV-1a 64 of `-aa -ad -as -ar -ab -av` |
//! | 8 | record count n |
//! | 112 n | records: position, normal, irradiance, radius, rotational and translational gradients (28 `f32`) |
//! | 8 | FNV-1a 64 of everything before it |
//!
//! Files are replaced atomically (written beside the target, synced, renamed), under an
//! exclusive lock on `FILE.lock`, and merged with whatever another run wrote in the
//! meantime, so concurrent runs never corrupt the file or lose each other's records.

use super::{fnv1a, AmbientCache, AmbientParams, AmbientRecord, FNV_OFFSET};
use crate::math::V3;
use crate::scene::Scene;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 16] = b"CANDELA-AMBIENT\n";
const VERSION: u32 = 1;
const HEADER: usize = 16 + 4 + 8 + 8 + 8;
const RECORD: usize = 28 * 4;

/// Why an ambient file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum AmbientFileError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a Candela ambient file (no CANDELA-AMBIENT header at byte 0)")]
    NotAmbient { path: PathBuf },
    #[error("{path}: ambient file version {found}; this build reads version {VERSION}")]
    Version { path: PathBuf, found: u32 },
    #[error(
        "{path}: the ambient file was made for another scene (geometry, materials or lights differ); \
         delete it or name another file"
    )]
    OtherScene { path: PathBuf },
    #[error(
        "{path}: the ambient file was made with other ambient settings (-aa -ad -as -ar -ab -av); \
         use the same settings or another file"
    )]
    OtherSettings { path: PathBuf },
    #[error("{path}: truncated or damaged at byte {at}: {why}; the file is not used")]
    Damaged {
        path: PathBuf,
        at: usize,
        why: String,
    },
}

/// A stable key of everything that changes the light in a scene: geometry,
/// materials, emitters, luminaires, the sky or environment map, and the medium.
pub fn scene_key(scene: &Scene) -> u64 {
    let mut h = FNV_OFFSET;
    let mut f = |x: f32, h: &mut u64| *h = fnv1a(&x.to_bits().to_le_bytes(), *h);
    let v = |p: V3, h: &mut u64, f: &mut dyn FnMut(f32, &mut u64)| {
        f(p.x, h);
        f(p.y, h);
        f(p.z, h);
    };
    let tris = |ts: &[crate::geometry::Triangle], h: &mut u64, f: &mut dyn FnMut(f32, &mut u64)| {
        *h = fnv1a(&(ts.len() as u64).to_le_bytes(), *h);
        for t in ts {
            for p in t.p {
                v(p, h, f);
            }
            if let Some(ns) = t.n {
                for n in ns {
                    v(n, h, f);
                }
            }
            *h = fnv1a(&t.material.to_le_bytes(), *h);
        }
    };
    tris(&scene.triangles, &mut h, &mut f);
    for p in &scene.prototypes {
        tris(&p.triangles, &mut h, &mut f);
    }
    // The few larger objects by their printed form (exact: Rust prints the shortest
    // representation that reads back to the same float).
    let text = |s: String, h: &mut u64| *h = fnv1a(s.as_bytes(), *h);
    text(format!("{:?}", scene.spheres), &mut h);
    text(format!("{:?}", scene.cones), &mut h);
    text(format!("{:?}", scene.rings), &mut h);
    for i in &scene.instances {
        text(
            format!("{} {:?} {:?}", i.prototype, i.to_world.m, i.to_world.t),
            &mut h,
        );
    }
    for m in &scene.materials {
        text(format!("{m:?}"), &mut h);
    }
    for e in &scene.emitters {
        text(format!("{e:?}"), &mut h);
    }
    for l in &scene.luminaires {
        text(format!("{l:?}"), &mut h);
    }
    if let Some(env) = &scene.environment {
        text(
            format!("{:?} {:?} {:?}", env.sky, env.colour, env.sun),
            &mut h,
        );
        if let Some(map) = &env.map {
            h = map.content_hash(h);
        }
    }
    text(format!("{:?}", scene.medium), &mut h);
    h
}

/// The key of a cache's settings.
pub fn settings_key(p: &AmbientParams) -> u64 {
    fnv1a(&p.key_bytes(), FNV_OFFSET)
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> AmbientFileError + '_ {
    move |source| AmbientFileError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Reads the records of `path` made for `scene_key` and `settings`; `Ok(None)` when
/// the file does not exist.
pub fn read(
    path: &Path,
    scene_key: u64,
    settings: &AmbientParams,
) -> Result<Option<Vec<AmbientRecord>>, AmbientFileError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io(path)(e)),
    };
    decode(path, &bytes, scene_key, settings).map(Some)
}

/// Decodes a file's bytes (see the module documentation).
pub fn decode(
    path: &Path,
    bytes: &[u8],
    scene_key: u64,
    settings: &AmbientParams,
) -> Result<Vec<AmbientRecord>, AmbientFileError> {
    let p = || path.to_path_buf();
    if bytes.len() < 16 || &bytes[..16] != MAGIC {
        return Err(AmbientFileError::NotAmbient { path: p() });
    }
    let damaged = |at: usize, why: &str| AmbientFileError::Damaged {
        path: p(),
        at,
        why: why.to_string(),
    };
    if bytes.len() < HEADER + 8 {
        return Err(damaged(bytes.len(), "the header is incomplete"));
    }
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes"));
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().expect("8 bytes"));
    let version = u32_at(16);
    if version != VERSION {
        return Err(AmbientFileError::Version {
            path: p(),
            found: version,
        });
    }
    let count = u64_at(36);
    let expected = (count as u128) * RECORD as u128 + (HEADER + 8) as u128;
    if expected != bytes.len() as u128 {
        return Err(damaged(
            bytes
                .len()
                .min(HEADER + (count as usize).saturating_mul(RECORD)),
            &format!(
                "the header announces {count} records ({expected} bytes) but the file has {} bytes",
                bytes.len()
            ),
        ));
    }
    let body = bytes.len() - 8;
    if fnv1a(&bytes[..body], FNV_OFFSET) != u64_at(body) {
        return Err(damaged(body, "the checksum does not match the contents"));
    }
    if u64_at(20) != scene_key {
        return Err(AmbientFileError::OtherScene { path: p() });
    }
    if u64_at(28) != settings_key(settings) {
        return Err(AmbientFileError::OtherSettings { path: p() });
    }
    let mut records = Vec::with_capacity(count as usize);
    for (i, chunk) in bytes[HEADER..body].chunks_exact(RECORD).enumerate() {
        let f: Vec<f32> = chunk
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().expect("4 bytes")))
            .collect();
        if f.iter().any(|x| !x.is_finite()) || f[9] <= 0.0 {
            return Err(damaged(
                HEADER + i * RECORD,
                "a record holds a value that is not finite or a radius that is not positive",
            ));
        }
        let v = |k: usize| V3 {
            x: f[k],
            y: f[k + 1],
            z: f[k + 2],
        };
        records.push(AmbientRecord {
            p: v(0),
            n: v(3),
            e: v(6),
            radius: f[9],
            rotational: [v(10), v(13), v(16)],
            translational: [v(19), v(22), v(25)],
        });
    }
    Ok(records)
}

/// The bytes of a file holding `records`.
pub fn encode(records: &[AmbientRecord], scene_key: u64, settings: &AmbientParams) -> Vec<u8> {
    let mut b = Vec::with_capacity(HEADER + records.len() * RECORD + 8);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&scene_key.to_le_bytes());
    b.extend_from_slice(&settings_key(settings).to_le_bytes());
    b.extend_from_slice(&(records.len() as u64).to_le_bytes());
    for r in records {
        let mut put = |v: V3| {
            for x in [v.x, v.y, v.z] {
                b.extend_from_slice(&x.to_le_bytes());
            }
        };
        put(r.p);
        put(r.n);
        put(r.e);
        b.extend_from_slice(&r.radius.to_le_bytes());
        for g in r.rotational.iter().chain(&r.translational) {
            for x in [g.x, g.y, g.z] {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    let sum = fnv1a(&b, FNV_OFFSET);
    b.extend_from_slice(&sum.to_le_bytes());
    b
}

/// An exclusive lock on `FILE.lock`, released when dropped.
struct Lock(File);

impl Lock {
    fn take(path: &Path) -> Result<Lock, AmbientFileError> {
        let lock_path = sibling(path, ".lock");
        let f = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(io(&lock_path))?;
        f.lock().map_err(io(&lock_path))?;
        Ok(Lock(f))
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = self.0.unlock();
    }
}

fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let mut s = path.as_os_str().to_os_string();
    s.push(suffix);
    PathBuf::from(s)
}

/// Loads the file into `cache` (when it exists); returns the number of records read.
/// The read happens under the lock, so a concurrent writer is never seen half-way.
pub fn load_into(
    path: &Path,
    scene_key: u64,
    cache: &mut AmbientCache,
) -> Result<usize, AmbientFileError> {
    let _lock = Lock::take(path)?;
    let Some(records) = read(path, scene_key, &cache.params)? else {
        return Ok(0);
    };
    let n = records.len();
    for r in records {
        cache.insert(r);
    }
    Ok(n)
}

/// Writes the records of `cache` after its first `loaded` (those read from the file)
/// to `path`, merged with the file's current contents: records another run added in
/// the meantime are kept, and ours are added after them unless one of theirs already
/// covers them. Returns the number of records the file holds afterwards.
pub fn save(
    path: &Path,
    scene_key: u64,
    cache: &AmbientCache,
    loaded: usize,
) -> Result<usize, AmbientFileError> {
    let _lock = Lock::take(path)?;
    let current = read(path, scene_key, &cache.params)?.unwrap_or_default();
    let mut merged = AmbientCache::new(cache.params, 1.0);
    merged.min_radius = cache.min_radius;
    merged.max_radius = cache.max_radius;
    for r in &current {
        merged.insert(*r);
    }
    let ours = &cache.records()[loaded.min(cache.len())..];
    let mut records = current;
    for r in ours {
        if !merged.covers(r.p, r.n) {
            merged.insert(*r);
            records.push(*r);
        }
    }
    let bytes = encode(&records, scene_key, &cache.params);
    let tmp = sibling(path, &format!(".tmp{}", std::process::id()));
    let write = || -> std::io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    if let Err(e) = write() {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(path)(e));
    }
    Ok(records.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::v3;

    fn records(n: usize) -> Vec<AmbientRecord> {
        (0..n)
            .map(|i| AmbientRecord {
                p: v3(i as f32, 0.5, 2.0),
                n: v3(0.0, 0.0, 1.0),
                e: v3(1.0, 2.0, 3.0 + i as f32),
                radius: 0.25,
                rotational: [v3(0.1, 0.2, 0.3); 3],
                translational: [v3(-0.1, 0.0, 0.4); 3],
            })
            .collect()
    }

    #[test]
    fn round_trip_and_every_kind_of_refusal() {
        let s = AmbientParams::default();
        let path = Path::new("amb.amb");
        let bytes = encode(&records(5), 42, &s);
        assert_eq!(decode(path, &bytes, 42, &s).unwrap(), records(5));
        assert!(matches!(
            decode(path, &bytes, 43, &s),
            Err(AmbientFileError::OtherScene { .. })
        ));
        let other = AmbientParams { accuracy: 0.2, ..s };
        assert!(matches!(
            decode(path, &bytes, 42, &other),
            Err(AmbientFileError::OtherSettings { .. })
        ));
        // Every truncation is detected.
        for cut in [
            0,
            10,
            20,
            HEADER,
            HEADER + 7,
            bytes.len() - 130,
            bytes.len() - 1,
        ] {
            assert!(decode(path, &bytes[..cut], 42, &s).is_err(), "cut at {cut}");
        }
        // A flipped bit in a record.
        let mut bad = bytes.clone();
        bad[HEADER + 30] ^= 4;
        let e = decode(path, &bad, 42, &s).unwrap_err().to_string();
        assert!(e.contains("checksum"), "{e}");
        let mut wrong = bytes.clone();
        wrong[0] = b'X';
        assert!(matches!(
            decode(path, &wrong, 42, &s),
            Err(AmbientFileError::NotAmbient { .. })
        ));
        // A huge count does not allocate.
        let mut huge = bytes.clone();
        huge[36..44].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(decode(path, &huge, 42, &s).is_err());
    }

    #[test]
    fn saves_merge_with_records_written_in_the_meantime() {
        let dir = std::env::temp_dir().join(format!("candela-amb-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("scene.amb");
        let _ = std::fs::remove_file(&path);
        let s = AmbientParams::default();
        // Run A and run B both start from an empty file.
        let mut a = AmbientCache::new(s, 10.0);
        for r in records(3) {
            a.insert(r);
        }
        let mut b = AmbientCache::new(s, 10.0);
        for r in records(6).into_iter().skip(2) {
            b.insert(r);
        }
        assert_eq!(save(&path, 7, &a, 0).unwrap(), 3);
        // B's record at x = 2 is covered by A's; x = 3, 4, 5 are new.
        assert_eq!(save(&path, 7, &b, 0).unwrap(), 6);
        let mut c = AmbientCache::new(s, 10.0);
        assert_eq!(load_into(&path, 7, &mut c).unwrap(), 6);
        assert!(!dir.read_dir().unwrap().any(|e| e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains(".tmp")));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
