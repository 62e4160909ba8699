//! The irradiance-cache options of `render` and `trace`, with Radiance's names
//! (`-aa -ad -as -ar -ab -av -af`), and the steps around a cached render: loading the
//! ambient file, placing records with progress, saving, reporting.

use anyhow::{bail, Context, Result};
use candela_render::ambient::placement::{
    place_sites, PlacementProgress, PlacementStats, RecordSite,
};
use candela_render::ambient::{file, AmbientCache, AmbientParams};
use candela_render::integrator::{CachedIndirect, Settings};
use candela_render::math::v3;
use candela_render::Scene;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Irradiance caching (Ward 1988; Ward & Heckbert 1992), as Radiance's ambient
/// calculation: diffuse indirect light from records placed sparsely and interpolated.
#[derive(Debug, Args, Clone, Default)]
pub struct AmbientArgs {
    /// Take diffuse indirect light from an irradiance cache (also turned on by -aa
    /// above 0). Direct light, specular and glossy paths stay path traced.
    #[arg(long)]
    pub ambient_cache: bool,
    /// -aa: ambient accuracy, the largest interpolation error a record may be used at
    /// (default 0.1; smaller is denser and slower; 0 turns the cache off).
    #[arg(
        long = "ambient-accuracy",
        value_name = "A",
        allow_negative_numbers = true
    )]
    pub ambient_accuracy: Option<f32>,
    /// -ad: hemisphere samples per record (default 1024).
    #[arg(long = "ambient-divisions", value_name = "N")]
    pub ambient_divisions: Option<u32>,
    /// -as: extra samples in the hemisphere cells that differ most from their
    /// neighbours (default 512).
    #[arg(long = "ambient-supersamples", value_name = "N")]
    pub ambient_supersamples: Option<u32>,
    /// -ar: ambient resolution; records are at least scene size × A / N apart (default
    /// 256; 0 for no bound).
    #[arg(long = "ambient-resolution", value_name = "N")]
    pub ambient_resolution: Option<u32>,
    /// -ab: bounces of light behind a record (default: --bounces − 1). Replaces
    /// --bounces when given.
    #[arg(long = "ambient-bounces", value_name = "N")]
    pub ambient_bounces: Option<u32>,
    /// -av R G B: radiance (W/sr/m², linear sRGB) assumed to arrive from everywhere
    /// once the bounces are spent (default 0 0 0).
    #[arg(long = "ambient-value", num_args = 3, value_names = ["R", "G", "B"], allow_negative_numbers = true)]
    pub ambient_value: Option<Vec<f32>>,
    /// -af FILE: keep the records in FILE across runs and views of the same scene with
    /// the same ambient settings (read at the start, merged and written back at the end;
    /// a file for another scene or other settings is refused).
    #[arg(long = "ambient-file", value_name = "FILE")]
    pub ambient_file: Option<PathBuf>,
}

/// Radiance's short ambient options and the long options they stand for.
const SHORT: [(&str, &str, usize); 7] = [
    ("-aa", "--ambient-accuracy", 1),
    ("-ad", "--ambient-divisions", 1),
    ("-as", "--ambient-supersamples", 1),
    ("-ar", "--ambient-resolution", 1),
    ("-ab", "--ambient-bounces", 1),
    ("-av", "--ambient-value", 3),
    ("-af", "--ambient-file", 1),
];

/// Rewrites Radiance's `-aa 0.1`-style options of `render` and `trace` into their long
/// forms (clap takes only one-letter short options).
pub fn gather(args: Vec<String>) -> Vec<String> {
    if !matches!(args.get(1).map(String::as_str), Some("render" | "trace")) {
        return args;
    }
    args.into_iter()
        .map(|w| match SHORT.iter().find(|(s, _, _)| *s == w) {
            Some((_, long, _)) => long.to_string(),
            None => w,
        })
        .collect()
}

impl AmbientArgs {
    /// Is the cache asked for?
    pub fn enabled(&self) -> bool {
        match self.ambient_accuracy {
            Some(a) => a != 0.0 || self.ambient_cache,
            None => self.ambient_cache || self.ambient_file.is_some(),
        }
    }

    /// The settings, checked.
    pub fn params(&self, bounces: u32) -> Result<AmbientParams> {
        let d = AmbientParams::default();
        let value = match &self.ambient_value {
            Some(v) => [v[0], v[1], v[2]],
            None => d.value,
        };
        let p = AmbientParams {
            accuracy: self.ambient_accuracy.unwrap_or(d.accuracy),
            divisions: self.ambient_divisions.unwrap_or(d.divisions),
            supersamples: self.ambient_supersamples.unwrap_or(
                d.supersamples
                    .min(self.ambient_divisions.unwrap_or(d.divisions)),
            ),
            resolution: self.ambient_resolution.unwrap_or(d.resolution),
            bounces: self.ambient_bounces.unwrap_or(bounces.saturating_sub(1)),
            value,
        };
        p.validate().map_err(anyhow::Error::msg)?;
        if self.ambient_cache && p.accuracy == 0.0 {
            bail!("--ambient-cache with -aa 0: an accuracy of 0 turns the cache off; give -aa above 0");
        }
        if p.bounces == 0 {
            bail!("-ab 0 leaves no indirect light to cache; give -ab 1 or more (or leave out the ambient options)");
        }
        Ok(p)
    }

    /// The path-tracing settings a cached run uses: -ab bounces behind the cached
    /// vertex (our bounce count includes that vertex), -av as the ambient value.
    pub fn settings(&self, scene: &Scene, p: &AmbientParams) -> Settings {
        let m = scene.output_to_render();
        let v = p.value;
        let av = v3(
            m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
        );
        Settings {
            max_bounces: p.bounces + 1,
            ambient_value: av,
            ..Settings::default()
        }
    }
}

/// A cache being filled for one run.
pub struct AmbientRun {
    pub cache: AmbientCache,
    pub params: AmbientParams,
    scene_key: u64,
    file: Option<PathBuf>,
    /// Records read from the file.
    pub loaded: usize,
    pub stats: PlacementStats,
    pub seconds: f64,
}

impl AmbientRun {
    /// An empty cache for `scene`, or the records of the ambient file.
    pub fn start(
        a: &AmbientArgs,
        scene: &Scene,
        params: AmbientParams,
        quiet: bool,
    ) -> Result<AmbientRun> {
        if scene.medium.is_some() {
            bail!("the irradiance cache does not handle participating media; leave out --medium or the ambient options");
        }
        let size = scene
            .bounds()
            .map(|b| {
                let e = b.max - b.min;
                e.x.max(e.y).max(e.z)
            })
            .unwrap_or(1.0);
        let mut cache = AmbientCache::new(params, size);
        let scene_key = file::scene_key(scene);
        let mut loaded = 0;
        if let Some(path) = &a.ambient_file {
            loaded = file::load_into(path, scene_key, &mut cache)?;
            if !quiet && loaded > 0 {
                eprintln!("ambient file {}: {loaded} records read", path.display());
            }
        }
        Ok(AmbientRun {
            cache,
            params,
            scene_key,
            file: a.ambient_file.clone(),
            loaded,
            stats: PlacementStats::default(),
            seconds: 0.0,
        })
    }

    /// Places records at `levels` of sites, with a progress bar.
    pub fn place(
        &mut self,
        scene: &Scene,
        levels: &[Vec<RecordSite>],
        settings: &Settings,
        stop: &AtomicBool,
        quiet: bool,
    ) {
        let t0 = Instant::now();
        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(levels.len() as u64)
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] ambient records {bar:30} level {pos}/{len} {msg}",
            )
            .expect("valid template"),
        );
        let progress = |p: PlacementProgress| {
            bar.set_position(p.level as u64 + 1);
            bar.set_message(format!("{} records", p.records));
        };
        self.stats = place_sites(scene, levels, &mut self.cache, settings, stop, &progress);
        bar.finish_and_clear();
        self.seconds = t0.elapsed().as_secs_f64();
    }

    /// The shading context for rendering with the cache.
    pub fn context(&self, scene: &Scene, seed: u32) -> CachedIndirect<'_> {
        CachedIndirect::new(scene, &self.cache, seed)
    }

    /// Writes the ambient file (when one was named); returns its record count.
    pub fn save(&self) -> Result<Option<usize>> {
        match &self.file {
            Some(path) => Ok(Some(
                file::save(path, self.scene_key, &self.cache, self.loaded)
                    .with_context(|| format!("writing the ambient file {}", path.display()))?,
            )),
            None => Ok(None),
        }
    }

    /// The ambient settings as a header line of the picture.
    pub fn header_line(&self) -> String {
        let p = &self.params;
        format!(
            "candela ambient cache: -aa {} -ad {} -as {} -ar {} -ab {} -av {} {} {}",
            p.accuracy,
            p.divisions,
            p.supersamples,
            p.resolution,
            p.bounces,
            p.value[0],
            p.value[1],
            p.value[2]
        )
    }

    /// One line of what the cache did.
    pub fn summary(&self, misses: u64) -> String {
        format!(
            "ambient cache: {} records ({} from the file, {} new of {} computed), {:.1} s, {:.1} M hemisphere rays, {:.1} MiB, {} lookups computed on the spot",
            self.cache.len(),
            self.loaded,
            self.stats.added,
            self.stats.computed,
            self.seconds,
            self.stats.rays as f64 / 1e6,
            self.cache.memory_bytes() as f64 / (1 << 20) as f64,
            misses
        )
    }
}
