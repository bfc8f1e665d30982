//! `photonfarm render`: load, validate, render on all cores, write EXR + PNG and a summary.

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use photonfarm_core::image_io;
use photonfarm_core::integrator::NoPhotons;
use photonfarm_core::render::{render_image, RenderSettings};
use photonfarm_core::scene::Scene;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Scene file (JSON, see docs/scene-format.md).
    pub scene: PathBuf,
    /// Output OpenEXR file (linear RGB, 32-bit float).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write a tone-mapped sRGB PNG preview here.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// PNG exposure in stops.
    #[arg(long, default_value_t = 0.0)]
    pub exposure: f32,
    /// Override the image width.
    #[arg(long)]
    pub width: Option<u32>,
    /// Override the image height.
    #[arg(long)]
    pub height: Option<u32>,
    /// Samples per pixel (overrides the scene's render.spp).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Maximum number of scattering events per camera path.
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Random seed (overrides render.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Tile edge in pixels.
    #[arg(long)]
    pub tile: Option<u32>,
    /// Write the summary figures as JSON (keys in docs/cli.md).
    #[arg(long)]
    pub stats_json: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The figures of one render; keys are stable (docs/cli.md).
#[derive(Serialize, Debug)]
pub struct RenderStats {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub max_depth: u32,
    pub seed: u64,
    pub threads: usize,
    pub tiles: usize,
    pub scene_load_seconds: f64,
    pub bvh_build_seconds: f64,
    pub render_seconds: f64,
    pub primitives: usize,
    pub lights: usize,
    pub camera_rays: u64,
    pub shadow_rays: u64,
    pub bounce_rays: u64,
    pub rays: u64,
    pub rays_per_second: f64,
    pub samples: u64,
    pub rejected_samples: u64,
    pub mean_rgb: [f64; 3],
}

pub fn run(args: RenderArgs) -> Result<()> {
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if threads == 0 {
        bail!("--threads must be at least 1");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("creating thread pool")?;

    let t0 = Instant::now();
    let mut desc = {
        let src = std::fs::read_to_string(&args.scene)
            .with_context(|| format!("cannot read scene file {}", args.scene.display()))?;
        photonfarm_core::scene::parse(&src, &args.scene.display().to_string())?
    };
    if let Some(w) = args.width {
        desc.camera.width = w;
    }
    if let Some(h) = args.height {
        desc.camera.height = h;
    }
    let dir = args.scene.parent().map(PathBuf::from).unwrap_or_default();
    let scene: Scene = pool.install(|| {
        photonfarm_core::scene::build(
            &desc,
            &args.scene.display().to_string(),
            &photonfarm_core::scene::DirAssets(dir),
        )
    })?;
    let scene_load_seconds = t0.elapsed().as_secs_f64();

    let mut settings = RenderSettings::from_scene(&scene);
    if let Some(s) = args.spp {
        settings.spp = s;
    }
    if let Some(d) = args.max_depth {
        settings.max_depth = d;
    }
    if let Some(s) = args.seed {
        settings.seed = s;
    }
    if let Some(t) = args.tile {
        settings.tile_size = t;
    }
    if settings.spp == 0 || settings.tile_size == 0 {
        bail!("--spp and --tile must be at least 1");
    }
    let (w, h) = (scene.camera.width, scene.camera.height);
    let n_tiles = photonfarm_core::film::tiles(w, h, settings.tile_size).len();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(n_tiles as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} render [{bar:40}] {pos}/{len} tiles {elapsed} (eta {eta})",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    let out = pool.install(|| render_image(&scene, &NoPhotons, &settings, &|| bar.inc(1)));
    bar.finish_and_clear();

    let pixels = out.film.pixels();
    image_io::write_exr(&args.output, w, h, &pixels)?;
    if let Some(png) = &args.png {
        image_io::write_png(png, w, h, &pixels, args.exposure)?;
    }
    let m = image_io::mean(&pixels);
    let stats = RenderStats {
        scene: args.scene.display().to_string(),
        width: w,
        height: h,
        spp: settings.spp,
        max_depth: settings.max_depth,
        seed: settings.seed,
        threads,
        tiles: out.tiles,
        scene_load_seconds,
        bvh_build_seconds: scene.bvh_build_seconds,
        render_seconds: out.seconds,
        primitives: scene.bvh.prims.len(),
        lights: scene.lights.len(),
        camera_rays: out.stats.camera_rays,
        shadow_rays: out.stats.shadow_rays,
        bounce_rays: out.stats.bounce_rays,
        rays: out.stats.rays(),
        rays_per_second: out.stats.rays() as f64 / out.seconds.max(1e-9),
        samples: out.stats.samples,
        rejected_samples: out.stats.rejected_samples,
        mean_rgb: m.to_array(),
    };
    print_summary(&stats, &args);
    if let Some(path) = &args.stats_json {
        let json = serde_json::to_string_pretty(&stats)?;
        std::fs::write(path, json + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

fn print_summary(s: &RenderStats, args: &RenderArgs) {
    println!(
        "scene      {} ({} primitives, {} lights)",
        s.scene, s.primitives, s.lights
    );
    println!(
        "image      {}x{}, {} spp, max depth {}, seed {}, {} tiles, {} threads",
        s.width, s.height, s.spp, s.max_depth, s.seed, s.tiles, s.threads
    );
    println!(
        "load       {:.3} s (BVH build {:.3} s)",
        s.scene_load_seconds, s.bvh_build_seconds
    );
    println!("render     {:.3} s", s.render_seconds);
    println!(
        "rays       {} ({} camera, {} shadow, {} bounce), {:.2} M rays/s",
        s.rays,
        s.camera_rays,
        s.shadow_rays,
        s.bounce_rays,
        s.rays_per_second / 1e6
    );
    println!(
        "rejected   {} non-finite or negative samples of {}",
        s.rejected_samples, s.samples
    );
    print!("wrote      {}", args.output.display());
    if let Some(p) = &args.png {
        print!(", {}", p.display());
    }
    println!();
}
