//! `photonfarm sweep`: what accuracy costs in time. Renders every combination of the
//! given settings, times each phase, measures the error against a reference image, and
//! writes a CSV, a Markdown table, an SVG plot of error against time with the Pareto
//! front, each run's image and a false-colour error image.

use anyhow::{bail, Context, Result};
use clap::Args;
use photonfarm_core::image_io::{self, ErrorFigures};
use photonfarm_core::integrators::pm::Terms;
use photonfarm_core::integrators::{prepare, render_image, Prepared, RenderSettings};
use photonfarm_core::scene::{build, DirAssets};
use photonfarm_core::Rgb;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Scene file (JSON).
    pub scene: PathBuf,
    /// Reference image (linear EXR of the same resolution).
    #[arg(long)]
    pub reference: PathBuf,
    /// Output folder.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Global photon counts, comma-separated (1e5 and 100k both work).
    #[arg(long, value_delimiter = ',')]
    pub photons: Vec<String>,
    /// Caustic photon counts, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub caustic_photons: Vec<String>,
    /// Nearest photons per estimate (both maps).
    #[arg(long, value_delimiter = ',')]
    pub k: Vec<u32>,
    /// Final-gather rays per camera hit, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub gather_rays: Vec<u32>,
    /// on, off or both.
    #[arg(long, value_delimiter = ',')]
    pub precomputed: Vec<String>,
    /// Samples per pixel, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub spp: Vec<u32>,
    /// Irradiance cache: on, off or both.
    #[arg(long, value_delimiter = ',')]
    pub irradiance_cache: Vec<String>,
    /// Irradiance-cache error bounds a, comma-separated (with the cache on).
    #[arg(long, value_delimiter = ',')]
    pub ic_error: Vec<f32>,
    /// Runs per combination (timings are averaged; images are identical by determinism).
    #[arg(long, default_value_t = 1)]
    pub repeat: u32,
    /// Override the resolution (must match the reference).
    #[arg(long)]
    pub width: Option<u32>,
    /// Override the resolution (must match the reference).
    #[arg(long)]
    pub height: Option<u32>,
    /// Skip the per-term errors even when the reference has its terms
    /// (REF.caustic.exr, REF.indirect.exr beside REF.exr, as tools/reference/ writes them).
    #[arg(long)]
    pub no_terms: bool,
    /// Render every configuration on an in-process loopback farm of N workers (the farm's code
    /// path); times are then the job's phases as the coordinator records them.
    #[arg(long)]
    pub workers: Option<usize>,
    /// Threads in all (default: all cores); shared among the workers with --workers.
    #[arg(long)]
    pub threads: Option<usize>,
    /// A named grid instead of the lists: `quick` or `photons`.
    #[arg(long)]
    pub preset: Option<String>,
    /// Integrators, comma-separated (pm, pt, lt, ppm, bpt, bpm, vcm; default the scene's). The
    /// pm axes apply to pm only (`--photons` also to ppm, per iteration).
    #[arg(long, value_delimiter = ',', value_parser = ["pm", "pt", "lt", "ppm", "bpt", "bpm", "vcm"])]
    pub integrator: Vec<String>,
    /// Iterations, comma-separated (each a fresh light pass; local only above 1).
    #[arg(long, value_delimiter = ',')]
    pub iterations: Vec<u32>,
}

#[derive(Clone, Debug)]
struct Config {
    integrator: String,
    iterations: u32,
    photons: u32,
    caustic_photons: u32,
    k: u32,
    gather_rays: u32,
    precomputed: bool,
    spp: u32,
    irradiance_cache: bool,
    ic_error: f32,
}

#[derive(Clone, Debug)]
pub struct Run {
    config_index: usize,
    cfg: Config,
    shoot: f64,
    build: f64,
    ship: f64,
    gather: f64,
    render: f64,
    total: f64,
    err: ErrorFigures,
    rmse_clamped: f64,
    /// RMSE of 8×8 block means (clamped): the bias part of the error.
    block_rmse: f64,
    /// Irradiance-cache records the light pass made (0 without the cache, or on the farm).
    ic_records: u64,
    caustic: Option<TermError>,
    indirect: Option<TermError>,
}

/// One term rendered alone against the reference's same term.
#[derive(Clone, Copy, Debug)]
struct TermError {
    rmse: f64,
    /// mean(term) / mean(reference term) − 1, on luminance.
    rel_bias: f64,
}

impl TermError {
    fn new(image: &[Rgb], reference: &[Rgb]) -> TermError {
        let e = ErrorFigures::new(image, reference);
        let lum = |m: [f64; 3]| 0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2];
        let r = lum(e.ref_mean);
        TermError {
            rmse: e.rmse,
            rel_bias: if r > 0.0 {
                lum(e.mean) / r - 1.0
            } else {
                f64::NAN
            },
        }
    }
}

/// The reference's terms, if present beside it: REF.caustic.exr and REF.indirect.exr.
fn reference_terms(reference: &Path, w: u32, h: u32) -> Result<[Option<Vec<Rgb>>; 2]> {
    let stem = reference.with_extension("");
    let mut out = [None, None];
    for (slot, term) in out.iter_mut().zip(["caustic", "indirect"]) {
        let p = PathBuf::from(format!("{}.{term}.exr", stem.display()));
        if p.exists() {
            let (tw, th, px) = image_io::read_exr(&p)?;
            if (tw, th) != (w, h) {
                bail!("{} is {tw}x{th}, the reference {w}x{h}", p.display());
            }
            // A black term (no caustics in the scene) has no error to measure.
            if px.iter().any(|c| c.max_element() > 0.0) {
                *slot = Some(px);
            }
        }
    }
    Ok(out)
}

/// The values of an on/off axis: each of `on`, `off`, `both` (on, then off).
fn on_off_both(flag: &str, values: &[String]) -> Result<Vec<bool>> {
    let mut out = Vec::new();
    for v in values {
        match v.as_str() {
            "on" => out.push(true),
            "off" => out.push(false),
            "both" => out.extend([true, false]),
            other => bail!("{flag} takes on, off or both, not `{other}`"),
        }
    }
    Ok(out)
}

fn count(s: &str) -> Result<u32> {
    let t = s.trim().to_ascii_lowercase();
    let (num, mult) = if let Some(n) = t.strip_suffix('k') {
        (n.to_string(), 1e3)
    } else if let Some(n) = t.strip_suffix('m') {
        (n.to_string(), 1e6)
    } else {
        (t.clone(), 1.0)
    };
    let v: f64 = num
        .parse()
        .with_context(|| format!("`{s}` is not a count"))?;
    let n = v * mult;
    if !(0.0..=u32::MAX as f64).contains(&n) || n.fract() != 0.0 {
        bail!("`{s}` is not a whole count");
    }
    Ok(n as u32)
}

fn grid(a: &SweepArgs, render: &photonfarm_core::scene::format::RenderDesc) -> Result<Vec<Config>> {
    use photonfarm_core::scene::format::PpmDesc;
    let base = &render.integrator.pm().unwrap_or_default();
    let integrators = if a.integrator.is_empty() {
        vec![render.integrator.name().to_string()]
    } else {
        a.integrator.clone()
    };
    let mut iterations = a.iterations.clone();
    if iterations.contains(&0) {
        bail!("--iterations takes counts of at least 1");
    }
    if iterations.is_empty() {
        iterations.push(render.iterations);
    }
    let (mut photons, mut caustic, mut ks, mut gathers, mut pre, mut spps) = (
        a.photons
            .iter()
            .map(|s| count(s))
            .collect::<Result<Vec<_>>>()?,
        a.caustic_photons
            .iter()
            .map(|s| count(s))
            .collect::<Result<Vec<_>>>()?,
        a.k.clone(),
        a.gather_rays.clone(),
        on_off_both("--precomputed", &a.precomputed)?,
        a.spp.clone(),
    );
    match a.preset.as_deref() {
        None => {}
        Some("quick") => {
            photons = vec![10_000, 100_000];
            gathers = vec![2, 8];
            pre = vec![true, false];
        }
        Some("photons") => {
            photons = vec![10_000, 30_000, 100_000, 300_000, 1_000_000];
        }
        Some(other) => bail!("unknown preset `{other}` (quick, photons)"),
    }
    let or = |v: &mut Vec<u32>, d: u32| {
        if v.is_empty() {
            v.push(d)
        }
    };
    or(&mut photons, base.photons);
    or(&mut caustic, base.caustic_photons);
    or(&mut ks, base.global_k);
    or(&mut gathers, base.gather_rays);
    or(&mut spps, render.spp);
    if pre.is_empty() {
        pre.push(base.precomputed_radiance);
    }
    let mut caches = on_off_both("--irradiance-cache", &a.irradiance_cache)?;
    if caches.is_empty() {
        caches.push(base.irradiance_cache != photonfarm_core::scene::format::Toggle::Off);
    }
    let mut errors = a.ic_error.clone();
    if let Some(e) = errors.iter().find(|e| !(e.is_finite() && **e > 0.0)) {
        bail!("--ic-error takes positive bounds, not {e}");
    }
    if errors.is_empty() {
        errors.push(base.ic_error);
    }
    // (irradiance cache, error) pairs: the error only varies with the cache on.
    let ic: Vec<(bool, f32)> = caches
        .iter()
        .flat_map(|&on| {
            if on {
                errors.iter().map(|&e| (true, e)).collect::<Vec<_>>()
            } else {
                vec![(false, base.ic_error)]
            }
        })
        .collect();
    let ppm_photons = render
        .integrator
        .params_as::<PpmDesc>()
        .unwrap_or_default()
        .photons;
    let mut out = Vec::new();
    for integrator in &integrators {
        for &n in &iterations {
            if integrator != "pm" {
                // The pm axes do not apply; ppm takes --photons per iteration.
                let ps: Vec<u32> = if integrator == "ppm" {
                    if a.photons.is_empty() {
                        vec![ppm_photons]
                    } else {
                        photons.clone()
                    }
                } else {
                    vec![0]
                };
                for &p in &ps {
                    for &s in &spps {
                        out.push(Config {
                            integrator: integrator.clone(),
                            iterations: n,
                            photons: p,
                            caustic_photons: 0,
                            k: 0,
                            gather_rays: 0,
                            precomputed: false,
                            spp: s,
                            irradiance_cache: false,
                            ic_error: 0.0,
                        });
                    }
                }
                continue;
            }
            for &p in &photons {
                for &c in &caustic {
                    for &k in &ks {
                        for &g in &gathers {
                            for &pr in &pre {
                                for &s in &spps {
                                    for &(on, e) in &ic {
                                        out.push(Config {
                                            integrator: integrator.clone(),
                                            iterations: n,
                                            photons: p,
                                            caustic_photons: c,
                                            k,
                                            gather_rays: g,
                                            precomputed: pr,
                                            spp: s,
                                            irradiance_cache: on,
                                            ic_error: e,
                                        });
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    Ok(out)
}

/// A false-colour map of |a − b| (luminance), 0 black → `scale` and above white, through blue, red, yellow.
fn false_colour(a: &[Rgb], b: &[Rgb], scale: f32) -> Vec<Rgb> {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let e = (photonfarm_core::math::luminance((*x - *y).abs()) / scale).clamp(0.0, 1.0);
            let stops = [
                Rgb::ZERO,
                Rgb::new(0.0, 0.0, 1.0),
                Rgb::new(1.0, 0.0, 0.0),
                Rgb::new(1.0, 1.0, 0.0),
                Rgb::ONE,
            ];
            let t = e * 4.0;
            let i = (t.floor() as usize).min(3);
            stops[i].lerp(stops[i + 1], t - i as f32)
        })
        .collect()
}

/// REF.exr.json: the settings tools/reference/ records beside a reference.
fn settings_path(reference: &Path) -> PathBuf {
    let mut p = reference.as_os_str().to_owned();
    p.push(".json");
    PathBuf::from(p)
}

/// The scene the reference's settings name, when its file name is not the sweep's scene's.
fn reference_scene_mismatch(reference: &Path, scene: &Path) -> Option<String> {
    let text = std::fs::read_to_string(settings_path(reference)).ok()?;
    let json: serde_json::Value = serde_json::from_str(&text).ok()?;
    let recorded = json.get("scene")?.as_str()?;
    (Path::new(recorded).file_name() != scene.file_name()).then(|| recorded.to_string())
}

pub fn run(a: SweepArgs) -> Result<()> {
    let name = a.scene.display().to_string();
    let mut desc = photonfarm_core::scene::load_file(&a.scene)?.desc;
    let (rw, rh, reference) = image_io::read_exr(&a.reference)?;
    // The reference's resolution, unless told otherwise; then they must agree.
    desc.camera.width = a.width.unwrap_or(rw);
    desc.camera.height = a.height.unwrap_or(rh);
    if (rw, rh) != (desc.camera.width, desc.camera.height) {
        bail!(
            "the reference is {rw}x{rh} but --width/--height ask for {}x{}",
            desc.camera.width,
            desc.camera.height
        );
    }
    if let Some(other) = reference_scene_mismatch(&a.reference, &a.scene) {
        eprintln!(
            "warning: {} says it was rendered from {other}, not {name}",
            settings_path(&a.reference).display()
        );
    }
    let ref_terms = if a.no_terms {
        [None, None]
    } else {
        reference_terms(&a.reference, rw, rh)?
    };
    if ref_terms.iter().any(Option::is_some) {
        eprintln!("sweep: the reference has its terms; caustic and indirect terms are rendered alone too (untimed)");
    }
    let configs = grid(&a, &desc.render)?;
    std::fs::create_dir_all(&a.output)
        .with_context(|| format!("cannot create {}", a.output.display()))?;
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("creating thread pool")?;
    let mut farm = a.workers.map(|n| Farm::start(n, threads)).transpose()?;
    let dir = a.scene.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut runs = Vec::new();
    eprintln!(
        "sweep: {} configurations × {} repeats",
        configs.len(),
        a.repeat.max(1)
    );
    for (ci, cfg) in configs.iter().enumerate() {
        let mut term_errors = [None, None];
        // The first render also pays for page faults and the thread pool's start: it is done
        // once more, untimed, before the timed runs.
        let warmup = u32::from(ci == 0);
        let mut d = desc.clone();
        d.render.spp = cfg.spp;
        d.render.iterations = cfg.iterations;
        if cfg.iterations > 1 && farm.is_some() {
            bail!("--iterations above 1 renders locally only (the farm runs one iteration); drop --workers");
        }
        d.render
            .integrator
            .switch_to(&cfg.integrator)
            .map_err(anyhow::Error::msg)?;
        d.render
            .integrator
            .update::<photonfarm_core::scene::format::PpmDesc>(|p| p.photons = cfg.photons);
        d.render
            .integrator
            .update::<photonfarm_core::scene::format::PmDesc>(|r| {
                r.photons = cfg.photons;
                r.caustic_photons = cfg.caustic_photons;
                r.global_k = cfg.k;
                r.caustic_k = cfg.k;
                r.gather_rays = cfg.gather_rays;
                r.precomputed_radiance = cfg.precomputed;
                r.irradiance_cache = if cfg.irradiance_cache {
                    photonfarm_core::scene::format::Toggle::On
                } else {
                    photonfarm_core::scene::format::Toggle::Off
                };
                r.ic_error = cfg.ic_error;
            });
        for pass_index in 0..a.repeat.max(1) + warmup {
            let timed = match &mut farm {
                Some(f) => f.render(&a.scene, &d, &a.output)?,
                None => pool.install(|| render_config(&d, &name, &dir))?,
            };
            let Some(rep) = pass_index.checked_sub(warmup) else {
                continue;
            };
            let Timed {
                px,
                ic_records,
                shoot,
                build: build_s,
                ship,
                gather,
                render,
                total,
                ..
            } = timed;
            let err = ErrorFigures::new(&px, &reference);
            let rmse_clamped = image_io::rmse_clamped(&px, &reference);
            let block_rmse = image_io::block_rmse_clamped(&px, &reference, rw as usize, 8);
            // Images are identical across repeats (determinism): terms are measured once.
            if rep == 0 && cfg.integrator == "pm" && ref_terms.iter().any(Option::is_some) {
                // Terms render locally (the farm renders whole images); same maps, same seeds.
                let mut local = match timed.local {
                    Some(l) => l,
                    None => pool
                        .install(|| render_config(&d, &name, &dir))?
                        .local
                        .expect("a local render keeps its maps"),
                };
                term_errors = [None, None];
                for ((slot, r), terms) in term_errors
                    .iter_mut()
                    .zip(&ref_terms)
                    .zip([Terms::CAUSTIC, Terms::INDIRECT])
                {
                    if let Some(r) = r {
                        local.prepared.set_terms(terms);
                        let t = pool
                            .install(|| render_image(&local.scene, &local.prepared, &|| {}))
                            .film
                            .pixels();
                        *slot = Some(TermError::new(&t, r));
                    }
                }
            }
            if rep == 0 {
                let stem = format!("run{ci:03}");
                image_io::write_exr(&a.output.join(format!("{stem}.exr")), rw, rh, &px)?;
                let fc = false_colour(&px, &reference, 0.1);
                image_io::write_png(
                    &a.output.join(format!("{stem}-error.png")),
                    rw,
                    rh,
                    &fc,
                    0.0,
                )?;
            }
            eprintln!(
                "  run {ci:3}.{rep}: {:<3} × {:>3} photons {:>8} k {:>4} gather {:>4} pre {:<3} cache {:<3} spp {:>4}: {:.3} s, rmse {:.5}",
                cfg.integrator, cfg.iterations, cfg.photons, cfg.k, cfg.gather_rays, if cfg.precomputed { "on" } else { "off" },
                if cfg.irradiance_cache { format!("{}", cfg.ic_error) } else { "off".into() }, cfg.spp, total, err.rmse
            );
            runs.push(Run {
                config_index: ci,
                cfg: cfg.clone(),
                shoot,
                build: build_s,
                ship,
                gather,
                render,
                total,
                err,
                rmse_clamped,
                block_rmse,
                ic_records,
                caustic: term_errors[0],
                indirect: term_errors[1],
            });
        }
    }
    write_outputs(&a.output, &runs)?;
    eprintln!(
        "wrote {}/{{sweep.csv, sweep.md, sweep.svg, run*.exr, run*-error.png}}",
        a.output.display()
    );
    Ok(())
}

/// One configuration rendered from scratch, with its phase times.
struct Timed {
    px: Vec<Rgb>,
    /// The photon pass: locally the shooting alone; on the farm the coordinator's whole
    /// light pass (shooting and precomputed irradiance).
    shoot: f64,
    /// kD-trees and precomputed irradiance (local only; on the farm workers build while
    /// the maps ship).
    build: f64,
    /// Shipping the maps to the workers, their kD-trees included (farm only).
    ship: f64,
    /// Thread-seconds of final gathering (local only; 0 on the farm).
    gather: f64,
    render: f64,
    total: f64,
    /// What a local render keeps, to render terms alone with the same maps.
    local: Option<Local>,
    /// Irradiance-cache records (local only).
    ic_records: u64,
}

struct Local {
    scene: photonfarm_core::scene::Scene,
    prepared: Prepared,
}

fn render_config(
    d: &photonfarm_core::scene::format::SceneDesc,
    name: &str,
    dir: &Path,
) -> Result<Timed> {
    let t0 = Instant::now();
    let scene = build(d, name, &DirAssets(dir.to_path_buf()))?;
    let settings = RenderSettings::from_desc(&d.render, &scene, name)?;
    let (prepared, report) = prepare(&scene, &settings, 0);
    let pm_report = report.get::<photonfarm_core::integrators::pm::PmReport>();
    let ic_records = pm_report
        .and_then(|p| p.irradiance_cache.as_ref())
        .map_or(0, |c| c.records);
    let (mut shoot, build) = pm_report.map_or((report.seconds, 0.0), |p| {
        (
            p.shoot_seconds,
            p.kdtree_build_seconds + p.precompute_seconds,
        )
    });
    let mut out = render_image(&scene, &prepared, &|| {});
    // Further iterations: each a fresh light pass (its time counted as shooting).
    photonfarm_core::integrators::add_iterations(
        &scene,
        &settings,
        &mut out,
        1,
        &|done| done >= settings.iterations,
        &mut |r| shoot += r.seconds,
    );
    Ok(Timed {
        px: out.film.pixels(),
        shoot,
        build,
        ship: 0.0,
        gather: out.stats.gather_seconds,
        render: out.seconds,
        total: t0.elapsed().as_secs_f64(),
        local: Some(Local { scene, prepared }),
        ic_records,
    })
}

/// `--workers N`: a loopback farm started once for the whole sweep.
struct Farm {
    rt: tokio::runtime::Runtime,
    farm: Option<photonfarm_local::LocalFarm>,
    client: photonfarm_coordinator::client::Client,
    dir: PathBuf,
}

impl Farm {
    fn start(workers: usize, threads: usize) -> Result<Farm> {
        if workers == 0 {
            bail!("--workers must be at least 1");
        }
        let rt = crate::farm_cmd::runtime()?;
        let dir = std::env::temp_dir().join(format!("photonfarm-sweep-{}", std::process::id()));
        let threads_each = crate::farm_cmd::threads_per_worker(threads, workers);
        let (farm, client) = rt.block_on(async {
            let farm = photonfarm_local::LocalFarm::start(workers, threads_each, None, &dir)
                .await
                .map_err(|e| anyhow::anyhow!(e))?;
            let client =
                photonfarm_coordinator::client::connect(&farm.coordinator.addr.to_string(), None)
                    .await
                    .map_err(|e| anyhow::anyhow!(e))?;
            anyhow::Ok((farm, client))
        })?;
        eprintln!("sweep: on a loopback farm of {workers} workers × {threads_each} threads");
        Ok(Farm {
            rt,
            farm: Some(farm),
            client,
            dir,
        })
    }

    fn render(
        &mut self,
        scene: &Path,
        d: &photonfarm_core::scene::format::SceneDesc,
        out_dir: &Path,
    ) -> Result<Timed> {
        use photonfarm_coordinator::client;
        let dir = scene.parent().map(Path::to_path_buf).unwrap_or_default();
        let bundle = client::bundle(d, &scene.display().to_string(), &dir)
            .map_err(|e| anyhow::anyhow!(e))?;
        let c = &mut self.client;
        let (job, bytes) = self.rt.block_on(async {
            let job = client::submit(c, &bundle, 0)
                .await
                .map_err(|e| anyhow::anyhow!(e))?;
            let end = client::wait(c, &job.id, |_| {})
                .await
                .map_err(|e| anyhow::anyhow!(e))?;
            if end.state != "done" {
                bail!("job {} ended {}: {}", end.id, end.state, end.error);
            }
            let bytes = client::fetch(c, &job.id, "exr")
                .await
                .map_err(|e| anyhow::anyhow!(e))?;
            anyhow::Ok((end, bytes))
        })?;
        let tmp = out_dir.join(".farm-image.exr");
        std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
        let (_, _, px) = image_io::read_exr(&tmp)?;
        let _ = std::fs::remove_file(&tmp);
        let phases: serde_json::Value = serde_json::from_str(&job.phase_seconds_json)
            .with_context(|| format!("job {} has no phase times", job.id))?;
        let phase = |k: &str| phases[k].as_f64().unwrap_or(0.0);
        Ok(Timed {
            px,
            shoot: phase("prepare"),
            build: 0.0,
            ship: phase("ship"),
            gather: 0.0,
            render: phase("render"),
            total: phase("total"),
            local: None,
            ic_records: 0,
        })
    }
}

impl Drop for Farm {
    fn drop(&mut self) {
        if let Some(f) = self.farm.take() {
            self.rt.block_on(f.stop());
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Per-configuration means over repeats.
fn summarise(runs: &[Run]) -> Vec<Run> {
    let mut out: Vec<Run> = Vec::new();
    let mut counts: Vec<f64> = Vec::new();
    for r in runs {
        match out.iter().position(|o| o.config_index == r.config_index) {
            Some(i) => {
                let o = &mut out[i];
                o.shoot += r.shoot;
                o.build += r.build;
                o.ship += r.ship;
                o.gather += r.gather;
                o.render += r.render;
                o.total += r.total;
                counts[i] += 1.0;
            }
            None => {
                out.push(r.clone());
                counts.push(1.0);
            }
        }
    }
    for (o, n) in out.iter_mut().zip(counts) {
        o.shoot /= n;
        o.build /= n;
        o.ship /= n;
        o.gather /= n;
        o.render /= n;
        o.total /= n;
    }
    out
}

/// The error the plot and the Pareto front use: RMSE of images clamped to [0, 1], which the
/// noise of the emitters' edge pixels (radiance ≫ 1) does not dominate.
fn plotted_error(r: &Run) -> f64 {
    r.rmse_clamped
}

/// Indices of runs that no other run beats in both time and error.
fn pareto(runs: &[Run]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..runs.len()).collect();
    idx.sort_by(|&a, &b| runs[a].total.total_cmp(&runs[b].total));
    let mut best = f64::INFINITY;
    let mut front = Vec::new();
    for i in idx {
        if plotted_error(&runs[i]) < best {
            best = plotted_error(&runs[i]);
            front.push(i);
        }
    }
    front
}

pub fn write_outputs(dir: &Path, runs: &[Run]) -> Result<()> {
    let mut csv = String::from(
        "config,photons,caustic_photons,k,gather_rays,precomputed,spp,shoot_s,build_s,ship_s,gather_thread_s,render_s,total_s,rmse,rmse_clamped,rel_mse,bias_r,bias_g,bias_b,caustic_rmse,caustic_rel_bias,indirect_rmse,indirect_rel_bias,irradiance_cache,ic_error,integrator,iterations,block_rmse,ic_records\n",
    );
    for r in runs {
        let c = &r.cfg;
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{},{},{},{},{},{:.6},{}",
            r.config_index, c.photons, c.caustic_photons, c.k, c.gather_rays, c.precomputed, c.spp, r.shoot, r.build, r.ship,
            r.gather, r.render, r.total, r.err.rmse, r.rmse_clamped, r.err.rel_mse, r.err.bias[0], r.err.bias[1], r.err.bias[2],
            term_csv(r.caustic), term_csv(r.indirect), c.irradiance_cache, c.ic_error, c.integrator, c.iterations, r.block_rmse, r.ic_records
        );
    }
    std::fs::write(dir.join("sweep.csv"), csv)?;
    let s = summarise(runs);
    let front = pareto(&s);
    let mut md = String::from(
        "| run | integrator × iterations | photons | caustic (requested) | k | gather | precomputed | cache (a) | spp | shoot s | build s | ship s | render s | total s | RMSE | RMSE [0,1] | relMSE | bias (R,G,B) | caustic RMSE (bias) | indirect RMSE (bias) | Pareto |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (i, r) in s.iter().enumerate() {
        let c = &r.cfg;
        let _ = writeln!(
            md,
            "| {} | {} × {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.5} | {:.5} | {:.5} | {:+.4}, {:+.4}, {:+.4} | {} | {} | {} |",
            r.config_index, c.integrator, c.iterations, c.photons, c.caustic_photons, c.k, c.gather_rays, if c.precomputed { "on" } else { "off" },
            if c.irradiance_cache { format!("on ({}, {} records)", c.ic_error, r.ic_records) } else { "off".into() }, c.spp,
            r.shoot, r.build, r.ship, r.render, r.total, r.err.rmse, r.rmse_clamped, r.err.rel_mse, r.err.bias[0], r.err.bias[1], r.err.bias[2],
            term_md(r.caustic), term_md(r.indirect),
            if front.contains(&i) { "★" } else { "" }
        );
    }
    std::fs::write(dir.join("sweep.md"), md)?;
    std::fs::write(dir.join("sweep.svg"), svg(&s, &front))?;
    Ok(())
}

fn term_csv(t: Option<TermError>) -> String {
    t.map_or_else(
        || ",".into(),
        |t| format!("{:.6},{:.6}", t.rmse, t.rel_bias),
    )
}

fn term_md(t: Option<TermError>) -> String {
    t.map_or_else(
        || "–".into(),
        |t| format!("{:.5} ({:+.1}%)", t.rmse, 100.0 * t.rel_bias),
    )
}

/// Error (clamped RMSE, log) against total time (log), Pareto front as a line. Plain SVG, no fonts shipped.
fn svg(runs: &[Run], front: &[usize]) -> String {
    let (w, h, m) = (640.0, 420.0, 60.0);
    let xs: Vec<f64> = runs.iter().map(|r| r.total.max(1e-6).log10()).collect();
    let ys: Vec<f64> = runs
        .iter()
        .map(|r| plotted_error(r).max(1e-9).log10())
        .collect();
    let (x0, x1) = bounds(&xs);
    let (y0, y1) = bounds(&ys);
    let px = |x: f64| m + (x - x0) / (x1 - x0) * (w - 1.5 * m);
    let py = |y: f64| h - m - (y - y0) / (y1 - y0) * (h - 1.5 * m);
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="11">
<rect width="100%" height="100%" fill="white"/>
<line x1="{m}" y1="{b}" x2="{r}" y2="{b}" stroke="black"/><line x1="{m}" y1="{b}" x2="{m}" y2="{t}" stroke="black"/>
<text x="{cx}" y="{lx}" text-anchor="middle">total time (s, log)</text>
<text x="14" y="{cy}" text-anchor="middle" transform="rotate(-90 14 {cy})">RMSE of [0,1]-clamped images vs reference (log)</text>
"#,
        b = h - m,
        r = w - m / 2.0,
        t = m / 2.0,
        cx = w / 2.0,
        lx = h - 15.0,
        cy = h / 2.0
    );
    for (v, horizontal) in [(x0, true), (x1, true), (y0, false), (y1, false)] {
        let label = format!("{:.3}", 10f64.powf(v));
        if horizontal {
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}" text-anchor="middle">{label}</text>"#,
                px(v),
                h - m + 16.0
            );
        } else {
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}" text-anchor="end">{label}</text>"#,
                m - 4.0,
                py(v) + 4.0
            );
        }
    }
    let mut pts: Vec<usize> = front.to_vec();
    pts.sort_by(|&a, &b| xs[a].total_cmp(&xs[b]));
    let line: Vec<String> = pts
        .iter()
        .map(|&i| format!("{:.1},{:.1}", px(xs[i]), py(ys[i])))
        .collect();
    let _ = writeln!(
        s,
        r#"<polyline points="{}" fill="none" stroke="crimson" stroke-width="1.5"/>"#,
        line.join(" ")
    );
    for (i, r) in runs.iter().enumerate() {
        let colour = if front.contains(&i) {
            "crimson"
        } else {
            "steelblue"
        };
        let _ = writeln!(
            s,
            r#"<circle cx="{:.1}" cy="{:.1}" r="4" fill="{colour}"/>"#,
            px(xs[i]),
            py(ys[i])
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" fill="dimgray">{}</text>"#,
            px(xs[i]) + 6.0,
            py(ys[i]) - 6.0,
            r.config_index
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="20" fill="crimson">— Pareto front</text></svg>"#,
        w - 160.0
    );
    s
}

fn bounds(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if hi.is_nan() || lo.is_nan() || hi <= lo {
        (lo - 0.5, lo + 0.5)
    } else {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }
}
