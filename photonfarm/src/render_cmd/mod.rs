//! `photonfarm render`: load, validate, render on all cores, write EXR + PNG and a summary.

use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use photonfarm_core::image_io;
use photonfarm_core::integrators::lt::LtReport;
use photonfarm_core::integrators::pm::{PmReport, PmSettings, Terms};
use photonfarm_core::integrators::ppm::PpmReport;
use photonfarm_core::integrators::rounds::Round;
use photonfarm_core::integrators::vcm::VcmReport;
use photonfarm_core::integrators::{auto, budget};
use photonfarm_core::integrators::{
    render_progressive_with, PrepareReport, Prepared, Progress, RenderOutput, RenderSettings,
};
use photonfarm_core::scene::Scene;
use std::path::PathBuf;

mod summary;

use std::time::Instant;
pub use summary::PhotonStats;
pub(crate) use summary::RenderStats;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Scene file: photonfarm JSON, Mitsuba 3 XML (.xml) or glTF 2.0 (.gltf, .glb); see
    /// docs/scene-format.md.
    pub scene: PathBuf,
    /// Output image: .exr (linear RGB, 32-bit float) or .png (tone-mapped sRGB).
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
    /// Iterations of a progressive render (overrides render.iterations): independent light
    /// passes whose images average. With lt, ppm, bpt, bpm and vcm, --time instead runs
    /// iterations until the budget is crossed (the summary says how many ran).
    #[arg(long, conflicts_with = "time")]
    pub iterations: Option<u32>,
    /// Time budget for the whole render (`15`, `90s`, `2m`, `1h30m`): the global map grows with it (64k
    /// photons per second, unless --photons), a short pilot measures cost and noise, then spp
    /// and gather rays are chosen to fill it (see the summary's `budget` line; `--stats-json`
    /// records the choice, and `--spp`/`--gather-rays`/`--photons` with it repeat the image).
    #[arg(long, value_parser = crate::farm_cmd::parse_duration)]
    pub time: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Render one term of the estimate alone: direct (emission + direct light), caustic or
    /// indirect (final gathering). Local renders only.
    #[arg(long, value_parser = ["direct", "caustic", "indirect"])]
    pub term: Option<String>,
    #[command(flatten)]
    pub edits: crate::scene_edits::SceneEdits,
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
    apply_edits(&mut desc, &args)?;
    check_image_size(&desc)?;
    check_outputs(&args)?;
    if let Some(workers) = args.workers {
        return render_on_farm(&args, &desc, workers, threads);
    }
    let (pixels, stats) = render_local(&args, desc, &pool, t0)?;
    let (w, h) = (stats.width, stats.height);
    image_io::write_image(&args.output, w, h, &pixels, args.exposure)?;
    if let Some(png) = &args.png {
        image_io::write_png(png, w, h, &pixels, args.exposure)?;
    }
    summary::print_summary(&stats, &args);
    if let Some(path) = &args.stats_json {
        let json = serde_json::to_string_pretty(&stats)?;
        std::fs::write(path, json + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// A loaded and edited scene rendered on `pool` as `render` does it locally (`auto`'s choice
/// between the build and the settings, `--time`'s plan): its pixels and figures. `t0` is the
/// command's start, from which `--time` counts.
pub(crate) fn render_local(
    args: &RenderArgs,
    mut desc: photonfarm_core::scene::format::SceneDesc,
    pool: &rayon::ThreadPool,
    t0: Instant,
) -> Result<(Vec<photonfarm_core::Rgb>, RenderStats)> {
    let dir = args.scene.parent().map(PathBuf::from).unwrap_or_default();
    let file = args.scene.display().to_string();
    let assets = photonfarm_core::scene::DirAssets(dir);
    let scene = pool.install(|| photonfarm_core::scene::build(&desc, &file, &assets))?;
    let scene_load_seconds = t0.elapsed().as_secs_f64();
    let auto_report = match args.time.filter(|_| auto::is_auto(&desc)) {
        Some(seconds) => {
            let (report, winner) =
                pool.install(|| auto::choose(&scene, &desc, &file, seconds, t0, 1.0))?;
            desc = winner;
            Some(report)
        }
        None => None,
    };
    let settings = RenderSettings::from_desc(&desc.render, &scene, &file)?;
    let iterates = desc.render.integrator.iterates();
    let local = pool.install(|| render_locally(args, &scene, settings, iterates, t0));
    let pixels = local.out.film.pixels();
    let threads = pool.current_num_threads();
    let mut stats =
        summary::render_stats(args, &scene, local, &pixels, threads, scene_load_seconds);
    stats.auto = auto_report;
    Ok((pixels, stats))
}

/// The command line's edits and the checks that are render's own: `--term` is pm's, and
/// for pm and pt `--time` picks spp.
fn apply_edits(
    desc: &mut photonfarm_core::scene::format::SceneDesc,
    args: &RenderArgs,
) -> Result<()> {
    args.edits
        .apply(desc, args.iterations, args.time.is_some(), &args.scene)?;
    let name = desc.render.integrator.name();
    if name == auto::REGISTRATION.name {
        if args.time.is_none() {
            bail!("{}", auto::NEEDS_BUDGET);
        }
        if args.edits.spp.is_some() {
            bail!("--spp and --integrator auto: the winner's spp comes with it; drop --spp");
        }
    }
    if args.term.is_some() && desc.render.integrator.pm().is_none() {
        bail!("--term is a setting of pm (two-pass photon mapping); this render uses --integrator {name}");
    }
    if args.time.is_some() && args.edits.spp.is_some() && !desc.render.integrator.iterates() {
        bail!("--spp and --time: for pm and pt the budget picks spp; drop one of them");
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

/// Bytes a local render holds per pixel: two films (running sum and the iteration's: f64
/// sums, weights and splats, 56 B each), the iteration's tiles (16 B), the final pixels and
/// the encoder's copy (24 B).
pub const BYTES_PER_PIXEL: u64 = 160;

/// Refuses an image whose render would not fit in the memory this machine has available
/// (`MemAvailable`; on systems without /proc/meminfo, 1 TiB is assumed), before any work.
pub fn check_image_size(desc: &photonfarm_core::scene::format::SceneDesc) -> Result<()> {
    let (w, h) = (desc.camera.width as u64, desc.camera.height as u64);
    let need = w * h * BYTES_PER_PIXEL;
    let available = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|m| {
            m.lines()
                .find_map(|l| l.strip_prefix("MemAvailable:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        })
        .map_or(1 << 40, |kib| kib * 1024);
    if need > available {
        bail!(
            "a {w}x{h} image needs about {:.1} GiB ({BYTES_PER_PIXEL} bytes per pixel) but this machine has {:.1} GiB available; lower --width/--height",
            need as f64 / (1u64 << 30) as f64,
            available as f64 / (1u64 << 30) as f64
        );
    }
    Ok(())
}

/// Output files are checked up front (folders created, writable), for local and farm
/// renders alike.
fn check_outputs(args: &RenderArgs) -> Result<()> {
    for path in [
        Some(&args.output),
        args.png.as_ref(),
        args.stats_json.as_ref(),
    ]
    .into_iter()
    .flatten()
    {
        crate::output_paths::check_writable(path)?;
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
fn pm_settings(
    args: &RenderArgs,
    time_left: Option<f64>,
    settings: &mut RenderSettings,
) -> (Option<u32>, Option<u32>) {
    settings.update_integrator::<PmSettings>(|pm| {
        pm.terms = match args.term.as_deref() {
            Some("direct") => Terms::DIRECT,
            Some("caustic") => Terms::CAUSTIC,
            Some("indirect") => Terms::INDIRECT,
            _ => Terms::ALL,
        };
    });
    let (mut photons, mut ic_rays) = (None, None);
    if let Some(seconds) = time_left {
        settings.update_integrator::<PmSettings>(|pm| {
            if args.edits.photons.is_none() {
                let n = budget::photons_for(seconds, pm.photons.global_photons as u32);
                pm.photons.global_photons = n as usize;
                pm.photons.light_budget_seconds = budget::light_seconds_for(seconds);
                photons = Some(n);
            }
            if args.edits.ic_rays.is_none() {
                let n = budget::ic_rays_for(seconds, pm.photons.ic.rays);
                pm.photons.ic.rays = n;
                pm.photons.ic_budget_seconds = budget::ic_seconds_for(seconds);
                ic_rays = Some(n);
            }
            pm.photons.choose_caustic_k = args.edits.caustic_k.is_none();
        });
    }
    (photons, ic_rays)
}

/// The progress bars and `--time` of a local render, hung on core's progressive driver: a
/// spinner over each light pass, a bar over the first iteration's tiles (after `--time`'s
/// plan for pm and pt), a spinner over the further iterations.
struct LocalProgress<'a> {
    args: &'a RenderArgs,
    name: &'static str,
    t0: Instant,
    /// The progressive integrators spend a time budget on iterations, not on spp.
    iterate_for: Option<f64>,
    iterations: u32,
    bar: ProgressBar,
    budget_photons: Option<u32>,
    budget_ic_rays: Option<u32>,
    budget: Option<budget::Plan>,
    photons: Option<PhotonStats>,
    /// Iteration 0's settings after the plan.
    settings: Option<RenderSettings>,
}

impl Progress for LocalProgress<'_> {
    fn preparing(&mut self, iteration: u32) {
        if iteration == 0 {
            self.bar = spinner(self.args.quiet);
            self.bar.set_message(format!("{}: light pass", self.name));
        }
    }

    fn prepared(&mut self, scene: &Scene, prepared: &mut Prepared, report: &PrepareReport) {
        if prepared.iteration != 0 {
            return;
        }
        self.bar.finish_and_clear();
        self.photons = report
            .get::<PmReport>()
            .cloned()
            .map(PhotonStats::from_report);
        let pm = prepared.settings.integrator_as::<PmSettings>();
        if self.budget_ic_rays.is_some() {
            // The rays the pre-pass's budget gave the records.
            self.budget_ic_rays = pm.map(|pm| pm.photons.ic.rays);
        }
        if self.budget_photons.is_some() {
            // The photons the light pass's budget gave the global map.
            self.budget_photons = pm.map(|pm| pm.photons.global_photons as u32);
        }
        if let Some(seconds) = self.args.time.filter(|_| self.iterate_for.is_none()) {
            let left = seconds - self.t0.elapsed().as_secs_f64();
            let plan = budget::plan(scene, prepared, left, self.args.edits.gather_rays);
            prepared.set_sampling(plan.spp, plan.gather_rays);
            if let Some(p) = &mut self.photons {
                p.pass.gather_rays = plan.gather_rays;
            }
            self.budget = Some(budget::Plan {
                photons: self.budget_photons,
                ic_rays: self.budget_ic_rays,
                ..plan
            });
        }
        if let Some(p) = &self.photons {
            for w in &p.pass.warnings {
                eprintln!("warning: {w}");
            }
        }
        self.settings = Some(prepared.settings.clone());
        self.bar = match self.deadline() {
            // Rounds pass over the tiles more than once: the bar follows the clock instead.
            Some(end) => deadline_bar(self.args.quiet, end - Instant::now()),
            None => tile_bar(self.args.quiet, scene, prepared),
        };
    }

    fn deadline(&self) -> Option<Instant> {
        // pm and pt under `--time`: the plan's spp is rendered in rounds to the budget's end.
        let seconds = self.args.time.filter(|_| self.budget.is_some())?;
        Some(self.t0 + std::time::Duration::from_secs_f64(seconds))
    }

    fn rounds(&mut self, rounds: Vec<Round>) {
        if let Some(plan) = &mut self.budget {
            plan.rounds = rounds;
        }
    }

    fn tile_done(&self) {
        match self.deadline() {
            Some(end) => {
                let left = end.saturating_duration_since(Instant::now()).as_millis() as u64;
                self.bar
                    .set_position(self.bar.length().unwrap_or(0).saturating_sub(left));
            }
            None => self.bar.inc(1),
        }
    }

    fn rendered(&mut self, prepared: Prepared) {
        if prepared.iteration == 0 {
            // The spp a render to the deadline took.
            self.settings = Some(prepared.settings.clone());
        }
    }

    fn stop(&mut self, done: u32, _seconds: f64) -> bool {
        if done == 1 {
            self.bar.finish_and_clear();
            self.bar = spinner(self.args.quiet);
        }
        self.bar.set_message(format!("iteration {}", done + 1));
        let stop = match self.iterate_for {
            Some(seconds) => self.t0.elapsed().as_secs_f64() >= seconds,
            None => done >= self.iterations,
        };
        if stop {
            self.bar.finish_and_clear();
        }
        stop
    }
}

/// The local pipeline on the current pool: core's progressive driver (one iteration, a
/// count, or until `--time` is spent) with [`LocalProgress`], and the light passes'
/// reports gathered for the summary.
fn render_locally(
    args: &RenderArgs,
    scene: &Scene,
    mut settings: RenderSettings,
    iterates: bool,
    t0: Instant,
) -> LocalRender {
    // What `auto`'s pilot left of the budget.
    let time_left = args.time.map(|t| (t - t0.elapsed().as_secs_f64()).max(0.0));
    let (budget_photons, budget_ic_rays) = pm_settings(args, time_left, &mut settings);
    let mut progress = LocalProgress {
        args,
        name: settings.integrator.name(),
        t0,
        iterate_for: args.time.filter(|_| iterates),
        iterations: settings.iterations,
        bar: ProgressBar::hidden(),
        budget_photons,
        budget_ic_rays,
        budget: None,
        photons: None,
        settings: None,
    };
    let p = render_progressive_with(scene, &settings, &mut progress);
    let mut light_paths: Option<LtReport> = None;
    for r in p.reports.iter().filter_map(|r| r.get::<LtReport>()) {
        match &mut light_paths {
            None => light_paths = Some(r.clone()),
            Some(l) => l.add(r),
        }
    }
    let last = |f: fn(&PrepareReport) -> bool| p.reports.iter().rev().find(|r| f(r));
    let ppm = last(|r| r.get::<PpmReport>().is_some()).and_then(|r| r.get::<PpmReport>().cloned());
    let vcm = last(|r| r.get::<VcmReport>().is_some()).and_then(|r| r.get::<VcmReport>().cloned());
    LocalRender {
        out: p.output,
        settings: progress.settings.expect("iteration 0 was prepared"),
        iterations: p.iterations,
        photons: progress.photons,
        light_paths,
        ppm,
        vcm,
        effects: p.reports[0].effects.clone(),
        budget: progress.budget,
    }
}

/// A bar over one iteration's tiles.
fn tile_bar(quiet: bool, scene: &Scene, prepared: &Prepared) -> ProgressBar {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let n_tiles = photonfarm_core::film::tiles(w, h, prepared.settings.tile_size).len();
    let bar = if quiet {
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
    bar
}

/// A bar over the render's time to the budget's end (a render in rounds to a deadline).
fn deadline_bar(quiet: bool, left: std::time::Duration) -> ProgressBar {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(left.as_millis() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} render [{bar:40}] in rounds to the budget's end {elapsed} (eta {eta})",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    bar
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

#[cfg(test)]
mod tests {
    #[test]
    fn render_and_submit_read_durations_alike() {
        use crate::farm_cmd::parse_duration;
        assert_eq!(parse_duration("15"), Ok(15.0));
        assert_eq!(parse_duration("90s"), Ok(90.0));
        assert_eq!(parse_duration("2m"), Ok(120.0));
        assert_eq!(parse_duration("1h30m"), Ok(5400.0));
        assert!(parse_duration("0").is_err());
        assert!(parse_duration("soon").is_err());
    }
}
