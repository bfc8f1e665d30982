//! `photonfarm sweep`: what accuracy costs in time. Renders every combination of the
//! given settings, times each phase, measures the error against a reference image, and
//! writes a CSV, a Markdown table, an SVG plot of error against time with the Pareto
//! front, each run's image and a false-colour error image.

use anyhow::{bail, Context, Result};
use clap::Args;
use photonfarm_core::image_io::{self, ErrorFigures};
use photonfarm_core::integrators::pm::Terms;
use photonfarm_core::integrators::{render_image, Prepared};
use photonfarm_core::scene::DirAssets;
use photonfarm_core::Rgb;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

mod grid;
mod output;
mod render;

use grid::*;
use output::*;
use render::*;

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
    /// Integrators, comma-separated (any of `render --integrator`'s; default the scene's). The
    /// pm axes apply to pm only (`--photons` also to ppm, per iteration).
    #[arg(long, value_delimiter = ',', value_parser = clap::builder::PossibleValuesParser::new(photonfarm_core::integrators::registry::names()))]
    pub integrator: Vec<String>,
    /// Iterations, comma-separated (each a fresh light pass; local only above 1).
    #[arg(long, value_delimiter = ',')]
    pub iterations: Vec<u32>,
    /// Time budgets of `auto`'s rows, comma-separated (`2`, `90s`, `1m`): one row each, run as
    /// `render --integrator auto --time S` runs (pilot, choice, render), once (its choice
    /// depends on measured time: repeat a budget to repeat it). The other integrators render
    /// at fixed effort. Default: one row at the median time of the other rows.
    #[arg(long, value_delimiter = ',', value_parser = crate::farm_cmd::parse_duration)]
    pub time: Vec<f64>,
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
    /// The budget of auto's rows and of its candidates' equal-time rows, in seconds (NaN
    /// until the median of the fixed-effort rows is known); 0 for the fixed-effort rows.
    time_budget: f64,
}

impl Config {
    fn is_auto(&self) -> bool {
        self.integrator == photonfarm_core::integrators::auto::REGISTRATION.name
    }

    /// Rendered for a time budget (`render --time`), not at fixed effort.
    fn is_timed(&self) -> bool {
        self.time_budget != 0.0
    }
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
    /// `auto`'s pilot, in seconds (0 for the fixed-effort rows).
    pilot: f64,
    /// What a row with a time budget ran (auto's choice).
    ran: Option<Ran>,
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

/// The scene of one configuration: the sweep's scene with the configuration's settings.
fn config_desc(
    desc: &photonfarm_core::scene::format::SceneDesc,
    cfg: &Config,
) -> Result<photonfarm_core::scene::format::SceneDesc> {
    use photonfarm_core::integrators::{Overrides, PmOverrides};
    use photonfarm_core::scene::format::Toggle;
    let mut d = desc.clone();
    if cfg.is_timed() {
        // auto, and each candidate as auto would render it if it won: their own settings,
        // the budget from the render.
        use photonfarm_core::integrators::auto;
        let a = auto::switched(desc, auto::REGISTRATION.name).map_err(anyhow::Error::msg)?;
        if cfg.is_auto() {
            return Ok(a);
        }
        return auto::switched(&a, &cfg.integrator).map_err(anyhow::Error::msg);
    }
    let overrides = Overrides {
        integrator: Some(cfg.integrator.clone()),
        spp: Some(cfg.spp),
        iterations: Some(cfg.iterations),
        photons: Some(cfg.photons),
        pm: PmOverrides {
            caustic_photons: Some(cfg.caustic_photons),
            k: Some(cfg.k),
            caustic_k: Some(cfg.k),
            gather_rays: Some(cfg.gather_rays),
            precomputed: Some(cfg.precomputed),
            irradiance_cache: Some(if cfg.irradiance_cache {
                Toggle::On
            } else {
                Toggle::Off
            }),
            ic_error: Some(cfg.ic_error),
            ..Default::default()
        },
        ..Default::default()
    };
    // A grid point carries every axis; those of other integrators do not apply to it.
    let _unused = overrides.apply(&mut d).map_err(anyhow::Error::msg)?;
    Ok(d)
}

/// The caustic and indirect terms of a local render alone, against the reference's terms.
fn term_errors_of(mut local: Local, ref_terms: &[Option<Vec<Rgb>>; 2]) -> [Option<TermError>; 2] {
    let mut errors = [None, None];
    for ((slot, r), terms) in errors
        .iter_mut()
        .zip(ref_terms)
        .zip([Terms::CAUSTIC, Terms::INDIRECT])
    {
        if let Some(r) = r {
            local.prepared.set_terms(terms);
            let t = render_image(&local.scene, &local.prepared, &|| {})
                .film
                .pixels();
            *slot = Some(TermError::new(&t, r));
        }
    }
    errors
}

/// A pm run's caustic and indirect terms against the reference's. Terms render locally (the
/// farm renders whole images), from the run's own maps or, after a farm run, the same maps
/// made again (same seeds).
fn terms_of_run(
    local: Option<Local>,
    d: &photonfarm_core::scene::format::SceneDesc,
    name: &str,
    dir: &Path,
    ref_terms: &[Option<Vec<Rgb>>; 2],
) -> Result<[Option<TermError>; 2]> {
    let local = match local {
        Some(l) => l,
        None => render_config(d, name, dir)?
            .local
            .expect("a local render keeps its maps"),
    };
    Ok(term_errors_of(local, ref_terms))
}

/// Whether a run's terms are rendered: pm at fixed effort. A budget's pm row chose its maps
/// and spp for the time, and no fixed-effort render repeats them.
fn has_terms(cfg: &Config) -> bool {
    cfg.integrator == "pm" && !cfg.is_timed()
}

fn thread_pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("creating thread pool")
}

/// The reference image (its size the render's, unless --width/--height say otherwise; then
/// they must agree) and its caustic and indirect terms where they are beside it.
#[allow(clippy::type_complexity)]
fn load_reference(
    a: &SweepArgs,
    desc: &mut photonfarm_core::scene::format::SceneDesc,
    name: &str,
) -> Result<(u32, u32, Vec<Rgb>, [Option<Vec<Rgb>>; 2])> {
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
    Ok((rw, rh, reference, ref_terms))
}

/// A run's image and its false-colour error image.
fn write_run_images(
    dir: &Path,
    ci: usize,
    (rw, rh): (u32, u32),
    px: &[Rgb],
    reference: &[Rgb],
) -> Result<()> {
    let stem = format!("run{ci:03}");
    image_io::write_exr(&dir.join(format!("{stem}.exr")), rw, rh, px)?;
    let fc = false_colour(px, reference, 0.1);
    image_io::write_png(&dir.join(format!("{stem}-error.png")), rw, rh, &fc, 0.0)?;
    Ok(())
}

/// auto's candidates, when the sweep has auto's rows (`--integrator auto`, or a scene that
/// asks for auto and no `--integrator`): each also renders for auto's budgets.
fn auto_candidates(
    a: &SweepArgs,
    desc: &photonfarm_core::scene::format::SceneDesc,
    name: &str,
) -> Result<Vec<String>> {
    use photonfarm_core::integrators::auto;
    let has_auto = if a.integrator.is_empty() {
        auto::is_auto(desc)
    } else {
        a.integrator.iter().any(|i| i == auto::REGISTRATION.name)
    };
    if !has_auto {
        return Ok(Vec::new());
    }
    let d = auto::switched(desc, auto::REGISTRATION.name).map_err(anyhow::Error::msg)?;
    Ok(auto::params(&d, name)?.candidates)
}

/// `auto`'s rows need a budget: `--time`, or other rows whose median time sets it.
fn check_auto(a: &SweepArgs, configs: &[Config]) -> Result<()> {
    let autos = configs.iter().filter(|c| c.is_auto()).count();
    if autos == 0 && !a.time.is_empty() {
        bail!("--time sets the budgets of auto's rows: add auto to --integrator (the other integrators render at fixed effort)");
    }
    if configs.iter().all(Config::is_timed) && a.time.is_empty() {
        bail!("auto renders for a time budget: give --time S[,S...], or other integrators whose median time sets it");
    }
    if let Some(t) = a.time.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
        bail!("--time takes positive durations, not {t}");
    }
    Ok(())
}

/// The median total time of the fixed-effort rows so far: auto's default budget.
fn median_total(runs: &[Run]) -> f64 {
    let mut t: Vec<f64> = runs
        .iter()
        .filter(|r| !r.cfg.is_timed())
        .map(|r| r.total)
        .collect();
    t.sort_by(f64::total_cmp);
    t.get(t.len() / 2).copied().unwrap_or(1.0)
}

pub fn run(a: SweepArgs) -> Result<()> {
    let name = a.scene.display().to_string();
    let mut desc = photonfarm_core::scene::load_file(&a.scene)?.desc;
    let (rw, rh, reference, ref_terms) = load_reference(&a, &mut desc, &name)?;
    let configs = grid(&a, &desc.render, &auto_candidates(&a, &desc, &name)?)?;
    check_auto(&a, &configs)?;
    std::fs::create_dir_all(&a.output)
        .with_context(|| format!("cannot create {}", a.output.display()))?;
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = thread_pool(threads)?;
    let mut farm = a.workers.map(|n| Farm::start(n, threads)).transpose()?;
    let dir = a.scene.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut runs = Vec::new();
    let n = configs.len();
    eprintln!("sweep: {n} configurations × {} repeats", a.repeat.max(1));
    let mut default_budget = None;
    for (ci, cfg) in configs.iter().enumerate() {
        let mut cfg = cfg.clone();
        if cfg.time_budget.is_nan() {
            cfg.time_budget = *default_budget.get_or_insert_with(|| median_total(&runs));
        }
        let cfg = &cfg;
        let mut term_errors = [None, None];
        // The first render also pays for page faults and the thread pool's start: it is done
        // once more, untimed, before the timed runs.
        // (Not for a budget's row: that runs cold, as the command would.)
        let warmup = u32::from(ci == 0 && !cfg.is_timed());
        if cfg.iterations > 1 && farm.is_some() {
            bail!("--iterations above 1 renders locally only (the farm runs one iteration); drop --workers");
        }
        let d = config_desc(&desc, cfg)?;
        let repeats = if cfg.is_timed() { 1 } else { a.repeat.max(1) };
        for pass_index in 0..repeats + warmup {
            let timed = match (&mut farm, cfg.is_timed()) {
                (Some(f), _) => f.render(&a.scene, &d, &a.output, cfg.time_budget)?,
                (None, true) => render_timed(&d, &a.scene, cfg.time_budget, &pool)?,
                (None, false) => pool.install(|| render_config(&d, &name, &dir))?,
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
                pilot,
                ref ran,
                ..
            } = timed;
            let err = ErrorFigures::new(&px, &reference);
            let rmse_clamped = image_io::rmse_clamped(&px, &reference);
            let block_rmse = image_io::block_rmse_clamped(&px, &reference, rw as usize, 8);
            // Images are identical across repeats (determinism): terms are measured once.
            if rep == 0 && has_terms(cfg) && ref_terms.iter().any(Option::is_some) {
                let local = timed.local;
                term_errors = pool.install(|| terms_of_run(local, &d, &name, &dir, &ref_terms))?;
            }
            if rep == 0 {
                write_run_images(&a.output, ci, (rw, rh), &px, &reference)?;
            }
            log_run(ci, rep, cfg, ran.as_ref(), total, err.rmse);
            // A budget's row records what it ran (auto: what the winner ran).
            let mut recorded = cfg.clone();
            if let Some(c) = ran {
                (recorded.iterations, recorded.spp) = (c.iterations, c.spp);
            }
            runs.push(Run {
                config_index: ci,
                cfg: recorded,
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
                pilot,
                ran: ran.clone(),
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
