//! `photonfarm render`: load, validate, render on all cores, write EXR + PNG and a summary.

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use photonfarm_core::image_io;
use photonfarm_core::integrators::lt::LtReport;
use photonfarm_core::integrators::pm::{PmDesc, PmReport, PmSettings, Terms};
use photonfarm_core::integrators::ppm::PpmReport;
use photonfarm_core::integrators::vcm::VcmReport;
use photonfarm_core::integrators::{prepare, render_image, RenderSettings};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Scene file (JSON, see docs/scene-format.md).
    pub scene: PathBuf,
    /// Output OpenEXR file (linear RGB, 32-bit float).
    #[arg(short, long)]
    pub output: PathBuf,
    /// A Mitsuba XML scene's parameter, NAME=VALUE (its `$NAME`, over the file's `default`);
    /// repeatable.
    #[arg(short = 'D', long = "define", value_name = "NAME=VALUE")]
    pub define: Vec<String>,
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
    /// Samples per pixel (overrides the scene's render.spp); per iteration for progressive
    /// renders. With --time only for the progressive integrators (for pm and pt the budget
    /// picks spp).
    #[arg(long)]
    pub spp: Option<u32>,
    /// The integrator: pm (photon mapping, the default), pt (path tracing), lt (light
    /// tracing: light paths connected to the camera; spp light paths per pixel), ppm
    /// (progressive photon mapping: a fresh map per iteration, shrinking radius), bpt
    /// (bidirectional path tracing), bpm (bidirectional photon mapping: merging at every
    /// camera vertex) or vcm (vertex connection and merging: bpt and bpm in one MIS).
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(photonfarm_core::integrators::registry::names()))]
    pub integrator: Option<String>,
    /// Iterations of a progressive render (overrides render.iterations): independent light
    /// passes whose images average. With lt, ppm, bpt, bpm and vcm, --time instead runs
    /// iterations until the budget is crossed (the summary says how many ran).
    #[arg(long, conflicts_with = "time")]
    pub iterations: Option<u32>,
    /// ppm, bpm, vcm: the first iteration's merge radius (scene units).
    #[arg(long)]
    pub radius: Option<f32>,
    /// ppm, bpm, vcm: α of the radius schedule rᵢ = r₁ · i^((α−1)/2), in (0, 1).
    #[arg(long)]
    pub alpha: Option<f32>,
    /// Time budget in wall seconds for the whole render: the global map grows with it (64k
    /// photons per second, unless --photons), a short pilot measures cost and noise, then spp
    /// and gather rays are chosen to fill it (see the summary's `budget` line; `--stats-json`
    /// records the choice, and `--spp`/`--gather-rays`/`--photons` with it repeat the image).
    #[arg(long, value_parser = parse_seconds)]
    pub time: Option<f64>,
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
    /// Camera sample numbers: sobol (padded Owen-scrambled Sobol per pixel, the default) or
    /// independent (hash streams).
    #[arg(long, value_parser = ["sobol", "independent"])]
    pub sampler: Option<String>,
    /// Stored photons in the global map (overrides render.photons; 0 disables final gathering).
    #[arg(long, value_parser = parse_count)]
    pub photons: Option<u32>,
    /// Stored photons in the caustic map (overrides render.caustic_photons).
    #[arg(long, value_parser = parse_count)]
    pub caustic_photons: Option<u32>,
    /// Largest search radius of global-map estimates (scene units).
    #[arg(long)]
    pub global_radius: Option<f32>,
    /// Largest search radius of caustic estimates (scene units).
    #[arg(long)]
    pub caustic_radius: Option<f32>,
    /// Nearest photons per global-map estimate.
    #[arg(long)]
    pub k: Option<u32>,
    /// Nearest photons per caustic estimate.
    #[arg(long)]
    pub caustic_k: Option<u32>,
    /// Final-gather rays per camera hit.
    #[arg(long)]
    pub gather_rays: Option<u32>,
    /// Precomputed radiance at gather hits: on or off.
    #[arg(long, value_parser = ["on", "off"])]
    pub precomputed: Option<String>,
    /// Projection maps: emit caustic photons toward specular objects only (on) or everywhere (off).
    #[arg(long, value_parser = ["on", "off"])]
    pub projection: Option<String>,
    /// Irradiance caching of final gathering on Lambertian surfaces: on, off or auto (the
    /// scene analysis decides; today it leaves the cache off unless asked).
    #[arg(long, value_parser = ["on", "off", "auto"])]
    pub irradiance_cache: Option<String>,
    /// Ward's error bound a of the irradiance cache (smaller: more records, less error).
    #[arg(long)]
    pub ic_error: Option<f32>,
    /// Gather rays per irradiance record (default: the scene's, or with --time 64 per second).
    #[arg(long)]
    pub ic_rays: Option<u32>,
    /// Irradiance points over the translucent (subsurface) objects.
    #[arg(long)]
    pub subsurface_points: Option<u32>,
    /// Error bound ε of the subsurface hierarchy (0: sum every point).
    #[arg(long)]
    pub subsurface_error: Option<f32>,
    /// Render one term of the estimate alone: direct (emission + direct light), caustic or
    /// indirect (final gathering). Local renders only.
    #[arg(long, value_parser = ["direct", "caustic", "indirect"])]
    pub term: Option<String>,
    /// Direct and specular light only: no photon maps at all.
    #[arg(long)]
    pub no_photons: bool,
    /// Caustic map: auto (the scene analysis decides), on or off.
    #[arg(long, value_parser = ["auto", "on", "off"])]
    pub caustics: Option<String>,
    /// Final gathering (global map): auto, on or off.
    #[arg(long, value_parser = ["auto", "on", "off"])]
    pub final_gather: Option<String>,
    /// Same as --caustics off.
    #[arg(long)]
    pub no_caustics: bool,
    /// Same as --final-gather off.
    #[arg(long)]
    pub no_final_gather: bool,
    /// Render on a farm of N workers started in this process over loopback (the farm's code path).
    #[arg(long)]
    pub workers: Option<usize>,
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
    /// Thread-seconds of the tile pass in which a thread had no tile to render.
    pub idle_thread_seconds: f64,
    pub integrator: &'static str,
    /// Camera sample numbers: "sobol" or "independent".
    pub sampler: photonfarm_core::rng::SamplerKind,
    pub primitives: usize,
    pub lights: usize,
    pub camera_rays: u64,
    pub shadow_rays: u64,
    pub bounce_rays: u64,
    pub rays: u64,
    pub rays_per_second: f64,
    pub samples: u64,
    pub rejected_samples: u64,
    /// Lambertian camera hits that no irradiance record covered (gathered afresh).
    pub ic_misses: u64,
    pub mean_rgb: [f64; 3],
    pub photons: Option<PhotonStats>,
    /// Iterations that ran (progressive renders; 1 otherwise).
    pub iterations: u32,
    /// `ppm`: the last iteration's light pass (photons, radius).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ppm: Option<photonfarm_core::integrators::ppm::PpmReport>,
    /// `bpt`, `bpm`, `vcm`: the last iteration's light pass (paths, vertices, radius, seconds).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub light_vertices: Option<photonfarm_core::integrators::vcm::VcmReport>,
    /// Light tracing's light pass (`lt`): paths, splats, rays, seconds (all iterations).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub light_paths: Option<photonfarm_core::integrators::lt::LtReport>,
    pub effects: Vec<photonfarm_core::effects::Decision>,
    /// What `--time` measured and chose.
    pub budget: Option<photonfarm_core::integrators::budget::Plan>,
}

/// `pm`'s light-pass figures (keys in docs/cli.md) and what the tile pass adds to them.
#[derive(Serialize, Debug)]
pub struct PhotonStats {
    #[serde(flatten)]
    pub pass: photonfarm_core::integrators::pm::PmReport,
    pub photon_lookups: u64,
    /// Thread-seconds spent in final gathering, summed over tiles.
    pub gather_thread_seconds: f64,
}

impl PhotonStats {
    fn from_report(pass: photonfarm_core::integrators::pm::PmReport) -> Self {
        PhotonStats {
            pass,
            photon_lookups: 0,
            gather_thread_seconds: 0.0,
        }
    }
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

    // Refuse an unknown output format before any work.
    image_io::ImageFormat::from_path(&args.output)?;
    if let Some(png) = &args.png {
        if image_io::ImageFormat::from_path(png)? != image_io::ImageFormat::Png {
            bail!("--png {} must name a .png file", png.display());
        }
    }
    let t0 = Instant::now();
    let mut desc = {
        let params = args
            .define
            .iter()
            .map(|d| match d.split_once('=') {
                Some((k, v)) if !k.is_empty() => Ok((k.to_string(), v.to_string())),
                _ => Err(anyhow::anyhow!("--define {d}: expected NAME=VALUE")),
            })
            .collect::<Result<Vec<_>>>()?;
        let loaded = photonfarm_core::scene::load_file_with(&args.scene, &params)?;
        for w in &loaded.warnings {
            eprintln!("warning: {w}");
        }
        loaded.desc
    };
    use photonfarm_core::integrators::registry;
    use photonfarm_core::scene::format::{PpmDesc, VcmDesc};
    // A scene's spp is meant for its own integrator. bpt, bpm and vcm trace one light path per
    // camera sample and merge against all of an iteration's paths, so an iteration's cost grows
    // with the square of its spp: chosen on the command line, they take 1 spp per iteration
    // unless --spp says otherwise.
    let per_sample = |name: &str| registry::lookup(name).is_some_and(|r| r.light_path_per_sample);
    let switched_to_bidirectional = args
        .integrator
        .as_deref()
        .is_some_and(|n| per_sample(n) && !per_sample(desc.render.integrator.name()));
    if let Some(name) = args.integrator.as_deref() {
        desc.render
            .integrator
            .switch_to(name)
            .map_err(anyhow::Error::msg)?;
    }
    if desc.render.integrator.pm().is_none() {
        let is_ppm = desc.render.integrator.params_as::<PpmDesc>().is_some();
        let pm_only = [
            ("--photons", args.photons.is_some() && !is_ppm),
            ("--caustic-photons", args.caustic_photons.is_some()),
            ("--global-radius", args.global_radius.is_some()),
            ("--caustic-radius", args.caustic_radius.is_some()),
            ("--k", args.k.is_some()),
            ("--caustic-k", args.caustic_k.is_some()),
            ("--gather-rays", args.gather_rays.is_some()),
            ("--precomputed", args.precomputed.is_some()),
            ("--projection", args.projection.is_some()),
            ("--irradiance-cache", args.irradiance_cache.is_some()),
            ("--ic-error", args.ic_error.is_some()),
            ("--ic-rays", args.ic_rays.is_some()),
            ("--subsurface-points", args.subsurface_points.is_some()),
            ("--subsurface-error", args.subsurface_error.is_some()),
            ("--term", args.term.is_some()),
            ("--no-photons", args.no_photons),
        ];
        let name = desc.render.integrator.name();
        if let Some((flag, _)) = pm_only.iter().find(|(_, given)| *given) {
            bail!("{flag} is a setting of pm (two-pass photon mapping); this render uses --integrator {name}");
        }
    }
    let merges = desc.render.integrator.update::<PpmDesc>(|p| {
        if let Some(r) = args.radius {
            p.radius = Some(r);
        }
        if let Some(a) = args.alpha {
            p.alpha = a;
        }
        if let Some(n) = args.photons {
            p.photons = n;
        }
    }) || desc.render.integrator.update::<VcmDesc>(|p| {
        if let Some(r) = args.radius {
            p.radius = Some(r);
        }
        if let Some(a) = args.alpha {
            p.alpha = a;
        }
    });
    if !merges {
        if let Some((flag, _)) = [
            ("--radius", args.radius.is_some()),
            ("--alpha", args.alpha.is_some()),
        ]
        .iter()
        .find(|(_, given)| *given)
        {
            bail!(
                "{flag} is a setting of the merging integrators (ppm, bpm, vcm); this render uses --integrator {}",
                desc.render.integrator.name()
            );
        }
    }
    if let Some(n) = args.iterations {
        desc.render.iterations = n;
    }
    let iterates = desc.render.integrator.iterates();
    if args.time.is_some() && args.spp.is_some() && !iterates {
        bail!("--spp and --time: for pm and pt the budget picks spp; drop one of them");
    }
    if switched_to_bidirectional && args.spp.is_none() {
        desc.render.spp = 1;
    }
    apply_overrides(&mut desc, &args);
    // Output folders are created up front, for local and farm renders alike.
    for path in [
        Some(&args.output),
        args.png.as_ref(),
        args.stats_json.as_ref(),
    ]
    .into_iter()
    .flatten()
    {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create folder {}", dir.display()))?;
        }
    }
    if let Some(workers) = args.workers {
        if args.term.is_some() {
            bail!("--term renders locally only; drop --workers");
        }
        if workers == 0 {
            bail!("--workers must be at least 1");
        }
        if args.time.is_some() && !iterates {
            bail!(
                "--time plans a local pm or pt render; on a farm, pass the --spp, --gather-rays, --photons and --ic-rays it chose (the progressive integrators take --time on a farm too)"
            );
        }
        let budget = photonfarm_coordinator::client::Budget {
            time_seconds: args.time.unwrap_or(0.0),
            ..Default::default()
        };
        let end = crate::farm_cmd::render_on_local_farm(
            &args.scene,
            &desc,
            budget,
            workers,
            threads,
            &args.output,
            args.png.as_deref(),
            args.quiet,
        )?;
        if let Some(path) = &args.stats_json {
            write_farm_stats(path, &args, &desc, workers, threads, &end)?;
        }
        return Ok(());
    }
    let dir = args.scene.parent().map(PathBuf::from).unwrap_or_default();
    let file = args.scene.display().to_string();
    let (scene, mut settings) = pool.install(|| -> Result<_> {
        let scene =
            photonfarm_core::scene::build(&desc, &file, &photonfarm_core::scene::DirAssets(dir))?;
        let settings = RenderSettings::from_desc(&desc.render, &scene, &file)?;
        Ok((scene, settings))
    })?;
    let scene_load_seconds = t0.elapsed().as_secs_f64();
    settings.update_integrator::<PmSettings>(|pm| {
        pm.terms = match args.term.as_deref() {
            Some("direct") => Terms::DIRECT,
            Some("caustic") => Terms::CAUSTIC,
            Some("indirect") => Terms::INDIRECT,
            _ => Terms::ALL,
        };
    });
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new_spinner()
    };
    // A time budget sizes the global map too (unless --photons says otherwise).
    let (mut budget_photons, mut budget_ic_rays) = (None, None);
    let is_pm = settings.integrator_as::<PmSettings>().is_some();
    if let (Some(seconds), true) = (args.time, is_pm) {
        settings.update_integrator::<PmSettings>(|pm| {
            if args.photons.is_none() {
                let n = photonfarm_core::integrators::budget::photons_for(
                    seconds,
                    pm.photons.global_photons as u32,
                );
                pm.photons.global_photons = n as usize;
                budget_photons = Some(n);
            }
            if args.ic_rays.is_none() {
                let n =
                    photonfarm_core::integrators::budget::ic_rays_for(seconds, pm.photons.ic.rays);
                pm.photons.ic.rays = n;
                budget_ic_rays = Some(n);
            }
            // The caustic k from the caustic map itself (photon::bandwidth), unless given.
            pm.photons.choose_caustic_k = args.caustic_k.is_none();
        });
    }
    bar.set_message(format!("{}: light pass", settings.integrator.name()));
    bar.enable_steady_tick(std::time::Duration::from_millis(100));
    let (mut prepared, report) = pool.install(|| prepare(&scene, &settings, 0));
    bar.finish_and_clear();
    let mut photon_stats = report
        .get::<PmReport>()
        .cloned()
        .map(PhotonStats::from_report);
    let mut light_paths = report.get::<LtReport>().cloned();
    // The progressive integrators spend a time budget on iterations (each a fresh light
    // pass), not on spp.
    let iterate_for = args.time.filter(|_| iterates);
    let budget = args.time.filter(|_| iterate_for.is_none()).map(|seconds| {
        let left = seconds - t0.elapsed().as_secs_f64();
        let plan = pool.install(|| {
            photonfarm_core::integrators::budget::plan(
                &scene,
                &mut prepared,
                left,
                args.gather_rays,
            )
        });
        prepared.set_sampling(plan.spp, plan.gather_rays);
        if let Some(p) = &mut photon_stats {
            p.pass.gather_rays = plan.gather_rays;
        }
        photonfarm_core::integrators::budget::Plan {
            photons: budget_photons,
            ic_rays: budget_ic_rays,
            ..plan
        }
    });
    if let Some(p) = &photon_stats {
        for w in &p.pass.warnings {
            eprintln!("warning: {w}");
        }
    }
    let effects = report.effects.clone();
    let (w, h) = (scene.camera.width, scene.camera.height);
    let n_tiles = photonfarm_core::film::tiles(w, h, prepared.settings.tile_size).len();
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
    let mut out = pool.install(|| render_image(&scene, &prepared, &|| bar.inc(1)));
    bar.finish_and_clear();
    // Further iterations of a progressive render: each a fresh light pass, films added in
    // iteration order (render_progressive's loop, continuing from the first iteration above).
    let mut last_ppm = report.get::<PpmReport>().cloned();
    let mut last_vcm = report.get::<VcmReport>().cloned();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new_spinner()
    };
    bar.enable_steady_tick(std::time::Duration::from_millis(100));
    let iterations = pool.install(|| {
        photonfarm_core::integrators::add_iterations(
            &scene,
            &settings,
            &mut out,
            1,
            &|done| {
                bar.set_message(format!("iteration {}", done + 1));
                match iterate_for {
                    Some(seconds) => t0.elapsed().as_secs_f64() >= seconds,
                    None => done >= settings.iterations,
                }
            },
            &mut |r| {
                if let (Some(l), Some(rl)) = (&mut light_paths, r.get::<LtReport>()) {
                    l.add(rl);
                }
                last_ppm = r.get::<PpmReport>().cloned().or(last_ppm.take());
                last_vcm = r.get::<VcmReport>().cloned().or(last_vcm.take());
            },
        )
    });
    bar.finish_and_clear();
    let settings = &prepared.settings;

    let pixels = out.film.pixels();
    image_io::write_image(&args.output, w, h, &pixels, args.exposure)?;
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
        idle_thread_seconds: out.idle_thread_seconds,
        integrator: settings.integrator.name(),
        sampler: settings.sampler,
        primitives: scene.bvh.prims.len(),
        lights: scene.lights.len(),
        camera_rays: out.stats.camera_rays,
        shadow_rays: out.stats.shadow_rays,
        bounce_rays: out.stats.bounce_rays,
        rays: out.stats.rays(),
        rays_per_second: out.stats.rays() as f64 / out.seconds.max(1e-9),
        samples: out.stats.samples,
        rejected_samples: out.stats.rejected_samples,
        ic_misses: out.stats.ic_misses,
        mean_rgb: m.to_array(),
        photons: photon_stats.map(|mut p| {
            p.photon_lookups = out.stats.photon_lookups;
            p.gather_thread_seconds = out.stats.gather_seconds;
            p
        }),
        light_paths,
        iterations,
        ppm: last_ppm,
        light_vertices: last_vcm,
        effects,
        budget,
    };
    print_summary(&stats, &args);
    if let Some(path) = &args.stats_json {
        let json = serde_json::to_string_pretty(&stats)?;
        std::fs::write(path, json + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// `--stats-json` of a render on the loopback farm: the settings, the job's phases and effects
/// as the coordinator recorded them, and the mean of the fetched image.
fn write_farm_stats(
    path: &Path,
    args: &RenderArgs,
    desc: &photonfarm_core::scene::format::SceneDesc,
    workers: usize,
    threads: usize,
    end: &photonfarm_proto::v1::JobInfo,
) -> Result<()> {
    let parse = |what: &str, json: &str| -> Result<serde_json::Value> {
        serde_json::from_str(json).with_context(|| format!("the job's {what} are not JSON"))
    };
    let phases = parse("phase seconds", &end.phase_seconds_json)?;
    let mean = match image_io::ImageFormat::from_path(&args.output)? {
        image_io::ImageFormat::Exr => {
            let (_, _, pixels) = image_io::read_exr(&args.output)?;
            Some(image_io::mean(&pixels).to_array())
        }
        image_io::ImageFormat::Png => None,
    };
    let stats = serde_json::json!({
        "scene": args.scene.display().to_string(),
        "width": desc.camera.width,
        "height": desc.camera.height,
        "spp": desc.render.spp,
        "integrator": desc.render.integrator.name(),
        "max_depth": desc.render.max_depth,
        "seed": desc.render.seed,
        "threads": threads,
        "tiles": end.tiles_total,
        "render_seconds": phases["render"],
        "rejected_samples": phases["rejected_samples"],
        "mean_rgb": mean,
        "effects": parse("effects", &end.effects_json)?,
        "farm": {
            "workers": workers,
            "threads_per_worker": crate::farm_cmd::threads_per_worker(threads, workers),
            "phase_seconds": phases,
        },
    });
    let json = serde_json::to_string_pretty(&stats)?;
    std::fs::write(path, json + "\n").with_context(|| format!("cannot write {}", path.display()))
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
    if let Some(b) = &s.budget {
        let mut gather = if b.gather_rays > 0 {
            format!(" × {} gather rays", b.gather_rays)
        } else {
            String::new()
        };
        if let Some(n) = b.photons {
            gather += &format!(", {n} global photons (64k per second of budget)");
        }
        if let Some(n) = b.ic_rays {
            gather += &format!(", {n} rays per irradiance record");
        }
        println!(
            "budget     {:.1} s: chose {} spp{gather} (predicted render {:.1} s; pilot {:.2} s); {}",
            args.time.unwrap_or(0.0),
            b.spp,
            b.predicted_seconds,
            b.pilot_seconds,
            b.reason
        );
    }
    for d in &s.effects {
        println!(
            "effect     {:<30} {:<3}  ({})",
            d.effect,
            if d.enabled { "on" } else { "off" },
            d.reason
        );
    }
    if s.iterations > 1 {
        println!(
            "iterations {} (each a fresh light pass; the image is their average){}",
            s.iterations,
            match &s.ppm {
                Some(p) => format!(
                    "; last: {} photons, merge radius {:.4}",
                    p.photons, p.radius
                ),
                None => String::new(),
            }
        );
    } else if let Some(p) = &s.ppm {
        println!(
            "photons    {} stored / {} emitted, merge radius {:.4}",
            p.photons, p.emitted, p.radius
        );
    }
    if let Some(l) = &s.light_paths {
        println!(
            "light pass {} light paths in {:.3} s: {} camera connections landed ({} shadow, {} bounce rays); {} rejected as non-finite or negative",
            l.paths, l.seconds, l.splats, l.shadow_rays, l.bounce_rays, l.rejected
        );
    }
    if let Some(v) = &s.light_vertices {
        let merge = if v.build_seconds > 0.0 || s.integrator != "bpt" {
            format!(
                ", merge radius {:.4} (grid {:.3} s)",
                v.radius, v.build_seconds
            )
        } else {
            String::new()
        };
        println!(
            "light pass {}{} light paths, {} vertices ({} KiB) in {:.3} s{merge}; {} camera connections landed, {} rejected",
            if s.iterations > 1 { "(last iteration) " } else { "" },
            v.light_paths,
            v.vertices,
            v.vertices * 92 / 1024,
            v.trace_seconds,
            v.splats,
            v.rejected
        );
    }
    if let Some(p) = s.photons.as_ref().map(|p| &p.pass) {
        println!(
            "photons    global {} stored / {} emitted ({} KiB), caustic {} / {} ({} KiB)",
            p.global_stored,
            p.global_emitted,
            p.global_bytes / 1024,
            p.caustic_stored,
            p.caustic_emitted,
            p.caustic_bytes / 1024
        );
        if p.caustic_emitted > 0 {
            println!(
                "           caustic yield {:.2}% of emitted paths ({})",
                100.0 * p.caustic_yield,
                if p.caustic_projection {
                    "projection maps: emitted toward specular objects only"
                } else {
                    "no projection maps"
                }
            );
        }
        println!(
            "           shoot {:.3} s, kD-trees {:.3} s, precompute {:.3} s ({} radiance photons), {} lookups",
            p.shoot_seconds, p.kdtree_build_seconds, p.precompute_seconds, p.precomputed_photons, s.photons.as_ref().map_or(0, |q| q.photon_lookups)
        );
        println!(
            "           k {} / caustic k {}, {} gather rays, precomputed radiance {}",
            p.global_k,
            p.caustic_k,
            p.gather_rays,
            if p.precomputed_radiance { "on" } else { "off" }
        );
        if let Some(c) = &p.k_choice {
            let list: Vec<String> = c
                .choice
                .candidates
                .iter()
                .map(|e| format!("{} {:.1}%/{:.1}%", e.k, 100.0 * e.bias, 100.0 * e.noise))
                .collect();
            println!(
                "           caustic k {} chosen from the map in {:.3} s: blur/noise by k: {} (smallest √(blur² + noise²) wins; the global k stays, it is seen through gathering)",
                c.choice.k,
                c.seconds,
                list.join(", ")
            );
        }
        if let Some(c) = &p.irradiance_cache {
            println!(
                "           irradiance cache: {} records from {} candidates, {} gather rays, {:.3} s; {} camera hits uncovered",
                c.records,
                c.candidates,
                c.gather_rays,
                c.seconds,
                s.ic_misses
            );
        }
        if p.subsurface_points > 0 {
            println!(
                "           subsurface: {} irradiance points from the global map, {:.3} s",
                p.subsurface_points, p.subsurface_seconds
            );
        }
    }
    println!(
        "render     {:.3} s ({}; {:.2} idle thread-seconds)",
        s.render_seconds, s.integrator, s.idle_thread_seconds
    );
    if let Some(p) = &s.photons {
        println!(
            "gather     {:.3} thread-seconds of final gathering (within the render time)",
            p.gather_thread_seconds
        );
    }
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

/// `photonfarm compare`: error figures of an image against a reference.
pub fn compare(image: &std::path::Path, reference: &std::path::Path) -> Result<()> {
    let (w, h, a) = image_io::read_exr(image)?;
    let (rw, rh, b) = image_io::read_exr(reference)?;
    if (w, h) != (rw, rh) {
        bail!(
            "{} is {w}x{h} but {} is {rw}x{rh}",
            image.display(),
            reference.display()
        );
    }
    let e = image_io::ErrorFigures::new(&a, &b);
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(out, "rmse {:.6}  rmse[0,1] {:.6}  relmse {:.6}  bias [{:.6}, {:.6}, {:.6}]  mean [{:.5}, {:.5}, {:.5}] vs [{:.5}, {:.5}, {:.5}]",
        e.rmse, image_io::rmse_clamped(&a, &b), e.rel_mse, e.bias[0], e.bias[1], e.bias[2], e.mean[0], e.mean[1], e.mean[2], e.ref_mean[0], e.ref_mean[1], e.ref_mean[2]);
    if std::env::var_os("PHOTONFARM_WORST").is_some() {
        let mut idx: Vec<usize> = (0..a.len()).collect();
        idx.sort_by(|&i, &j| (a[j] - b[j]).length().total_cmp(&(a[i] - b[i]).length()));
        for &i in idx.iter().take(10) {
            let _ = writeln!(
                out,
                "  pixel ({}, {}): {} vs {}",
                i as u32 % w,
                i as u32 / w,
                a[i],
                b[i]
            );
        }
    }
    // A closed pipe (`| head`) is the reader's choice, not an error worth a panic.
    match std::io::Write::write_all(&mut std::io::stdout(), out.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

/// A photon count: plain digits, or with a k/M suffix (`200k`, `1.5M`).
fn parse_count(s: &str) -> Result<u32, String> {
    let t = s.trim();
    let (num, mult) = match t.chars().last() {
        Some('k' | 'K') => (&t[..t.len() - 1], 1e3),
        Some('m' | 'M') => (&t[..t.len() - 1], 1e6),
        _ => (t, 1.0),
    };
    let v: f64 = num
        .parse()
        .map_err(|_| format!("`{s}` is not a count (like 200000, 200k or 1.5M)"))?;
    let n = v * mult;
    if !(0.0..=u32::MAX as f64).contains(&n) || n.fract() != 0.0 {
        return Err(format!(
            "`{s}` is not a whole count between 0 and {}",
            u32::MAX
        ));
    }
    Ok(n as u32)
}

/// Command-line overrides go into the scene description itself, so the local renderer
/// and the farm (which receives the description) render exactly the same thing.
fn apply_overrides(d: &mut photonfarm_core::scene::format::SceneDesc, a: &RenderArgs) {
    let r = &mut d.render;
    if let Some(w) = a.width {
        d.camera.width = w;
    }
    if let Some(h) = a.height {
        d.camera.height = h;
    }
    macro_rules! set {
        ($target:expr; $($field:ident = $value:expr),*) => { $(if let Some(v) = $value { $target.$field = v; })* };
    }
    set!(r; spp = a.spp, max_depth = a.max_depth, seed = a.seed, tile_size = a.tile);
    if let Some(s) = &a.sampler {
        use photonfarm_core::rng::SamplerKind;
        r.sampler = if s == "independent" {
            SamplerKind::Independent
        } else {
            SamplerKind::Sobol
        };
    }
    use photonfarm_core::scene::format::Toggle;
    let toggle = |s: &str| match s {
        "on" => Toggle::On,
        "off" => Toggle::Off,
        _ => Toggle::Auto,
    };
    if let Some(c) = &a.caustics {
        r.effects.caustics = toggle(c);
    }
    if let Some(f) = &a.final_gather {
        r.effects.final_gather = toggle(f);
    }
    if a.no_caustics {
        r.effects.caustics = Toggle::Off;
    }
    if a.no_final_gather {
        r.effects.final_gather = Toggle::Off;
    }
    r.integrator.update::<PmDesc>(|pm| {
        set!(pm;
            photons = a.photons,
            caustic_photons = a.caustic_photons,
            global_k = a.k,
            caustic_k = a.caustic_k,
            gather_rays = a.gather_rays
        );
        if a.global_radius.is_some() {
            pm.global_radius = a.global_radius;
        }
        if a.caustic_radius.is_some() {
            pm.caustic_radius = a.caustic_radius;
        }
        if let Some(p) = &a.precomputed {
            pm.precomputed_radiance = p == "on";
        }
        if let Some(p) = &a.projection {
            pm.caustic_projection = p == "on";
        }
        if let Some(c) = &a.irradiance_cache {
            pm.irradiance_cache = toggle(c);
        }
        if let Some(e) = a.ic_error {
            pm.ic_error = e;
        }
        if let Some(n) = a.ic_rays {
            pm.ic_rays = n;
        }
        if let Some(n) = a.subsurface_points {
            pm.subsurface_points = n;
        }
        if let Some(e) = a.subsurface_error {
            pm.subsurface_error = e;
        }
        if a.no_photons {
            pm.photons = 0;
            pm.caustic_photons = 0;
        }
    });
}

/// A duration: seconds, optionally with `s` or `m` (`15`, `90s`, `2m`).
fn parse_seconds(v: &str) -> Result<f64, String> {
    let v = v.trim();
    let (num, scale) = if let Some(n) = v.strip_suffix('m') {
        (n, 60.0)
    } else if let Some(n) = v.strip_suffix('s') {
        (n, 1.0)
    } else {
        (v, 1.0)
    };
    match num.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x * scale),
        _ => Err(format!(
            "`{v}` is not a duration (seconds, or with s / m: 15, 90s, 2m)"
        )),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn counts_take_suffixes() {
        assert_eq!(super::parse_count("200k"), Ok(200_000));
        assert_eq!(super::parse_count("1.5M"), Ok(1_500_000));
        assert_eq!(super::parse_count("12"), Ok(12));
        assert!(super::parse_count("-3").is_err());
        assert!(super::parse_count("1.5").is_err());
        assert!(super::parse_count("lots").is_err());
    }

    #[test]
    fn durations_take_s_and_m() {
        assert_eq!(super::parse_seconds("15"), Ok(15.0));
        assert_eq!(super::parse_seconds("90s"), Ok(90.0));
        assert_eq!(super::parse_seconds("1.5m"), Ok(90.0));
        assert!(super::parse_seconds("0").is_err());
        assert!(super::parse_seconds("soon").is_err());
    }
}
