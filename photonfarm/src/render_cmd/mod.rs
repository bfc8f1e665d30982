//! `photonfarm render`: load, validate, render on all cores, write EXR + PNG and a summary.

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use photonfarm_core::image_io;
use photonfarm_core::integrators::budget;
use photonfarm_core::integrators::lt::LtReport;
use photonfarm_core::integrators::pm::{PmReport, PmSettings, Terms};
use photonfarm_core::integrators::ppm::PpmReport;
use photonfarm_core::integrators::vcm::VcmReport;
use photonfarm_core::integrators::{
    add_iterations, prepare, render_image, RenderOutput, RenderSettings,
};
use std::path::PathBuf;

mod overrides;
mod summary;

use std::time::Instant;
pub use summary::PhotonStats;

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
    check_output_formats(&args)?;
    let t0 = Instant::now();
    let mut desc = load_scene(&args)?;
    overrides::apply_integrator_flags(&mut desc, &args)?;
    overrides::apply_overrides(&mut desc, &args);
    create_output_folders(&args)?;
    if let Some(workers) = args.workers {
        return render_on_farm(&args, &desc, workers, threads);
    }
    let dir = args.scene.parent().map(PathBuf::from).unwrap_or_default();
    let file = args.scene.display().to_string();
    let assets = photonfarm_core::scene::DirAssets(dir);
    let (scene, settings) =
        pool.install(|| photonfarm_core::integrators::job(&desc, &file, &assets))?;
    let scene_load_seconds = t0.elapsed().as_secs_f64();
    let iterates = desc.render.integrator.iterates();
    let local = pool.install(|| render_locally(&args, &scene, settings, iterates, t0));
    let (w, h) = (scene.camera.width, scene.camera.height);
    let pixels = local.out.film.pixels();
    image_io::write_image(&args.output, w, h, &pixels, args.exposure)?;
    if let Some(png) = &args.png {
        image_io::write_png(png, w, h, &pixels, args.exposure)?;
    }
    let stats = summary::render_stats(&args, &scene, local, &pixels, threads, scene_load_seconds);
    summary::print_summary(&stats, &args);
    if let Some(path) = &args.stats_json {
        let json = serde_json::to_string_pretty(&stats)?;
        std::fs::write(path, json + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// Refuses an unknown output format before any work.
fn check_output_formats(args: &RenderArgs) -> Result<()> {
    image_io::ImageFormat::from_path(&args.output)?;
    if let Some(png) = &args.png {
        if image_io::ImageFormat::from_path(png)? != image_io::ImageFormat::Png {
            bail!("--png {} must name a .png file", png.display());
        }
    }
    Ok(())
}

/// The scene file (JSON, Mitsuba XML with its `--define`s, glTF) as a scene description.
fn load_scene(args: &RenderArgs) -> Result<photonfarm_core::scene::format::SceneDesc> {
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
    Ok(loaded.desc)
}

/// Output folders are created up front, for local and farm renders alike.
fn create_output_folders(args: &RenderArgs) -> Result<()> {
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
    Ok(())
}

/// `--workers N`: the same render on a farm of N workers in this process over loopback.
fn render_on_farm(
    args: &RenderArgs,
    desc: &photonfarm_core::scene::format::SceneDesc,
    workers: usize,
    threads: usize,
) -> Result<()> {
    if args.term.is_some() {
        bail!("--term renders locally only; drop --workers");
    }
    if workers == 0 {
        bail!("--workers must be at least 1");
    }
    if args.time.is_some() && !desc.render.integrator.iterates() {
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
        desc,
        budget,
        workers,
        threads,
        &args.output,
        args.png.as_deref(),
        args.quiet,
    )?;
    if let Some(path) = &args.stats_json {
        summary::write_farm_stats(path, args, desc, workers, threads, &end)?;
    }
    Ok(())
}

/// What a local render produced, beside its film: the light passes' reports and the budget.
pub(crate) struct LocalRender {
    pub out: RenderOutput,
    pub settings: RenderSettings,
    pub iterations: u32,
    pub photons: Option<PhotonStats>,
    pub light_paths: Option<LtReport>,
    pub ppm: Option<PpmReport>,
    pub vcm: Option<VcmReport>,
    pub effects: Vec<photonfarm_core::effects::Decision>,
    pub budget: Option<budget::Plan>,
}

fn spinner(quiet: bool) -> ProgressBar {
    if quiet {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::new_spinner();
        bar.enable_steady_tick(std::time::Duration::from_millis(100));
        bar
    }
}

/// `pm` with `--term` renders one term alone; with `--time` the global map and the
/// irradiance cache's rays grow with the budget (unless given), and the caustic k comes from
/// the caustic map itself (photon::bandwidth). Returns the photons and rays the budget chose.
fn pm_settings(args: &RenderArgs, settings: &mut RenderSettings) -> (Option<u32>, Option<u32>) {
    settings.update_integrator::<PmSettings>(|pm| {
        pm.terms = match args.term.as_deref() {
            Some("direct") => Terms::DIRECT,
            Some("caustic") => Terms::CAUSTIC,
            Some("indirect") => Terms::INDIRECT,
            _ => Terms::ALL,
        };
    });
    let (mut photons, mut ic_rays) = (None, None);
    if let Some(seconds) = args.time {
        settings.update_integrator::<PmSettings>(|pm| {
            if args.photons.is_none() {
                let n = budget::photons_for(seconds, pm.photons.global_photons as u32);
                pm.photons.global_photons = n as usize;
                photons = Some(n);
            }
            if args.ic_rays.is_none() {
                let n = budget::ic_rays_for(seconds, pm.photons.ic.rays);
                pm.photons.ic.rays = n;
                ic_rays = Some(n);
            }
            pm.photons.choose_caustic_k = args.caustic_k.is_none();
        });
    }
    (photons, ic_rays)
}

/// The local pipeline on the current pool: the first light pass, `--time`'s plan (pm and pt),
/// the first iteration's tiles with a progress bar, then the further iterations of a
/// progressive render (a count, or until `--time` is spent), films added in iteration order.
fn render_locally(
    args: &RenderArgs,
    scene: &photonfarm_core::scene::Scene,
    mut settings: RenderSettings,
    iterates: bool,
    t0: Instant,
) -> LocalRender {
    let (budget_photons, budget_ic_rays) = pm_settings(args, &mut settings);
    let bar = spinner(args.quiet);
    bar.set_message(format!("{}: light pass", settings.integrator.name()));
    let (mut prepared, report) = prepare(scene, &settings, 0);
    bar.finish_and_clear();
    let mut photons = report
        .get::<PmReport>()
        .cloned()
        .map(PhotonStats::from_report);
    // The progressive integrators spend a time budget on iterations (each a fresh light
    // pass), not on spp.
    let iterate_for = args.time.filter(|_| iterates);
    let budget = args.time.filter(|_| !iterates).map(|seconds| {
        let left = seconds - t0.elapsed().as_secs_f64();
        let plan = budget::plan(scene, &mut prepared, left, args.gather_rays);
        prepared.set_sampling(plan.spp, plan.gather_rays);
        if let Some(p) = &mut photons {
            p.pass.gather_rays = plan.gather_rays;
        }
        budget::Plan {
            photons: budget_photons,
            ic_rays: budget_ic_rays,
            ..plan
        }
    });
    if let Some(p) = &photons {
        for w in &p.pass.warnings {
            eprintln!("warning: {w}");
        }
    }
    let mut out = render_first_iteration(args, scene, &prepared);
    let mut light_paths = report.get::<LtReport>().cloned();
    let mut ppm = report.get::<PpmReport>().cloned();
    let mut vcm = report.get::<VcmReport>().cloned();
    let bar = spinner(args.quiet);
    let iterations = add_iterations(
        scene,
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
            ppm = r.get::<PpmReport>().cloned().or(ppm.take());
            vcm = r.get::<VcmReport>().cloned().or(vcm.take());
        },
    );
    bar.finish_and_clear();
    LocalRender {
        out,
        settings: prepared.settings.clone(),
        iterations,
        photons,
        light_paths,
        ppm,
        vcm,
        effects: report.effects.clone(),
        budget,
    }
}

/// The first iteration's tiles, with a progress bar over them.
fn render_first_iteration(
    args: &RenderArgs,
    scene: &photonfarm_core::scene::Scene,
    prepared: &photonfarm_core::integrators::Prepared,
) -> RenderOutput {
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
    let out = render_image(scene, prepared, &|| bar.inc(1));
    bar.finish_and_clear();
    out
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
