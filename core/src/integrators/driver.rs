//! The driver around the pipeline: tiles, one image on all cores, and progressive renders
//! that add iterations in order. No integrator is named here.

use super::registry::PixelContext;
use super::rounds::{render_until, Round};
use super::{prepare, PrepareReport, Prepared, RenderSettings};
use crate::film::{tiles, Film, PixelAccumulator, Tile, TileRect, TileStats};
use crate::scene::format::SceneDesc;
use crate::scene::{AssetSource, Scene, SceneError};
use rayon::prelude::*;
use std::ops::Range;
use std::time::Instant;

/// Steps 1 and 2 for every caller (the CLI's render and sweep, the worker, the coordinator,
/// the tests): a scene description built into the render-ready scene and its `render`
/// section resolved into settings.
pub fn job(
    desc: &SceneDesc,
    file: &str,
    assets: &dyn AssetSource,
) -> Result<(Scene, RenderSettings), SceneError> {
    let scene = crate::scene::build(desc, file, assets)?;
    let settings = RenderSettings::from_desc(&desc.render, &scene, file)?;
    Ok((scene, settings))
}

/// Step 3: one tile, a pure function of (scene, prepared, rect). Pixel (x, y)'s sample s
/// draws from [`Rng::camera`](crate::rng::Rng::camera) of (sampler, seed, iteration,
/// y·width + x, s).
pub fn render_tile(scene: &Scene, prepared: &Prepared, rect: TileRect) -> Tile {
    let t0 = Instant::now();
    let mut stats = TileStats::default();
    let mut accs = vec![PixelAccumulator::default(); rect.pixel_count()];
    render_pixels(
        scene,
        prepared,
        rect,
        0..prepared.settings.spp,
        &mut accs,
        &mut stats,
    );
    stats.seconds = t0.elapsed().as_secs_f64();
    tile_of(rect, &accs, stats)
}

/// Samples `samples` of every pixel of `rect` (row by row), each continuing its accumulator.
pub(super) fn render_pixels(
    scene: &Scene,
    prepared: &Prepared,
    rect: TileRect,
    samples: Range<u32>,
    accs: &mut [PixelAccumulator],
    stats: &mut TileStats,
) {
    let width = scene.camera.width as u64;
    let pixels = (rect.y0..rect.y0 + rect.height)
        .flat_map(|y| (rect.x0..rect.x0 + rect.width).map(move |x| (x, y)));
    for ((x, y), acc) in pixels.zip(accs.iter_mut()) {
        let px = PixelContext {
            settings: &prepared.settings,
            iteration: prepared.iteration,
            x,
            y,
            pixel: y as u64 * width + x as u64,
            samples: samples.clone(),
            start: *acc,
        };
        *acc = prepared.data.render_pixel(scene, &px, stats);
    }
}

/// A tile from its pixels' accumulators (row by row).
pub(super) fn tile_of(rect: TileRect, accs: &[PixelAccumulator], stats: TileStats) -> Tile {
    Tile {
        rect,
        sums: accs.iter().map(|a| a.sum()).collect(),
        weights: accs.iter().map(|a| a.weight()).collect(),
        stats,
    }
}

pub struct RenderOutput {
    pub film: Film,
    pub stats: TileStats,
    pub seconds: f64,
    pub tiles: usize,
    /// Thread-seconds the pool's threads spent without a tile while others still rendered.
    pub idle_thread_seconds: f64,
}

/// Renders every tile of `prepared` on the current rayon pool, one tile per task so idle
/// threads steal single tiles; `progress` is called once per finished tile. Tiles merge in
/// tile order.
pub fn render_image(
    scene: &Scene,
    prepared: &Prepared,
    progress: &(dyn Fn() + Sync),
) -> RenderOutput {
    let t0 = Instant::now();
    let rects = tiles(
        scene.camera.width,
        scene.camera.height,
        prepared.settings.tile_size,
    );
    let rendered: Vec<Tile> = rects
        .par_iter()
        .with_max_len(1)
        .map(|&r| {
            let t = render_tile(scene, prepared, r);
            progress();
            t
        })
        .collect();
    RenderOutput::of_tiles(scene, prepared, rendered, t0.elapsed().as_secs_f64())
}

impl RenderOutput {
    /// The output of an iteration's tiles (in tile order) rendered in `seconds` of wall time
    /// on the current pool.
    pub fn of_tiles(scene: &Scene, prepared: &Prepared, rendered: Vec<Tile>, seconds: f64) -> Self {
        let mut stats = TileStats::default();
        for t in &rendered {
            stats.add(&t.stats);
        }
        let film = iteration_film(
            scene.camera.width,
            scene.camera.height,
            prepared,
            rendered.iter().enumerate(),
        );
        let threads = rayon::current_num_threads() as f64;
        RenderOutput {
            film,
            stats,
            seconds,
            tiles: rendered.len(),
            idle_thread_seconds: (threads * seconds - stats.seconds).max(0.0),
        }
    }
}

/// One iteration's film: its tiles merged in tile order (keyed (iteration, tile index), so
/// arrival order does not matter) and its light pass's image. Local renders and the
/// coordinator's assembly both make it here.
pub fn iteration_film<'t>(
    width: u32,
    height: u32,
    prepared: &Prepared,
    tiles: impl IntoIterator<Item = (usize, &'t Tile)>,
) -> Film {
    let iteration = prepared.iteration;
    let mut film = Film::from_tiles(
        width,
        height,
        tiles.into_iter().map(|(i, t)| ((iteration, i), t)),
    );
    prepared.add_light_image(&mut film);
    film
}

/// The running sum of a progressive render after `iterations` iterations: `film` (the last
/// one's) added to the sum of those before (None for the first), splats scaled for
/// spp × iterations light paths per pixel.
pub fn accumulate(running: Option<Film>, film: Film, iterations: u32, spp: u32) -> Film {
    let mut total = match running {
        None => film,
        Some(mut r) => {
            r.add_film(&film);
            r
        }
    };
    total.set_splat_scale(spp as f64 * iterations as f64);
    total
}

/// What a progressive render did.
pub struct Progressive {
    /// The film of all iterations, added in iteration order; stats and seconds summed.
    pub output: RenderOutput,
    pub iterations: u32,
    /// Each iteration's light pass.
    pub reports: Vec<PrepareReport>,
}

/// What a caller hangs on the progressive driver: progress display and a time budget's
/// plan. Only `stop` is required.
pub trait Progress: Sync {
    /// Before iteration `iteration`'s light pass.
    fn preparing(&mut self, _iteration: u32) {}
    /// After the light pass, before the tiles: the caller may change the iteration's
    /// sampling (`--time`'s plan for pm and pt does, on iteration 0).
    fn prepared(&mut self, _scene: &Scene, _prepared: &mut Prepared, _report: &PrepareReport) {}
    /// When iteration 0's samples must end: the driver then renders them in rounds to that
    /// instant, and its spp becomes what fit ([`render_until`]; for integrators whose
    /// samples can be cut, `IterationData::sample_span`). None renders the planned spp.
    fn deadline(&self) -> Option<Instant> {
        None
    }
    /// The rounds of a render to a deadline, once it is done.
    fn rounds(&mut self, _rounds: Vec<Round>) {}
    /// After each tile (of each round), from the pool's threads.
    fn tile_done(&self) {}
    /// The iteration's prepared data once its tiles are done; dropped unless kept here.
    fn rendered(&mut self, _prepared: Prepared) {}
    /// After each iteration (so at least one runs): `iterations` done, `seconds` since the
    /// render started.
    fn stop(&mut self, iterations: u32, seconds: f64) -> bool;
}

struct Until<'f>(&'f (dyn Fn(u32, f64) -> bool + Sync));

impl Progress for Until<'_> {
    fn stop(&mut self, iterations: u32, seconds: f64) -> bool {
        (self.0)(iterations, seconds)
    }
}

/// [`render_progressive_with`] with nothing but a stopping rule.
pub fn render_progressive(
    scene: &Scene,
    settings: &RenderSettings,
    stop: &(dyn Fn(u32, f64) -> bool + Sync),
) -> Progressive {
    render_progressive_with(scene, settings, &mut Until(stop))
}

/// The progressive pipeline, the one driver of local renders: iterations 0, 1, … each
/// prepared (a fresh light pass) and rendered, their films added in iteration order, until
/// `progress.stop` says so. Pixels average over every iteration's samples; splats (light
/// tracing) count once per spp × iterations. The image depends only on the number of
/// iterations that ran (and on what `progress.prepared` changed).
pub fn render_progressive_with(
    scene: &Scene,
    settings: &RenderSettings,
    progress: &mut dyn Progress,
) -> Progressive {
    let t0 = Instant::now();
    let mut output: Option<RenderOutput> = None;
    let mut reports = Vec::new();
    let mut done = 0;
    loop {
        progress.preparing(done);
        let (mut prepared, report) = prepare(scene, settings, done);
        progress.prepared(scene, &mut prepared, &report);
        reports.push(report);
        let progress_ref: &dyn Progress = progress;
        let tile_done = || progress_ref.tile_done();
        let until = progress_ref
            .deadline()
            .and_then(|d| render_until(scene, &mut prepared, d, &tile_done));
        let o = match until {
            Some((o, rounds)) => {
                progress.rounds(rounds);
                o
            }
            None => render_image(scene, &prepared, &tile_done),
        };
        match &mut output {
            None => output = Some(o),
            Some(out) => {
                out.film.add_film(&o.film);
                out.stats.add(&o.stats);
                out.seconds += o.seconds;
                out.idle_thread_seconds += o.idle_thread_seconds;
                out.tiles += o.tiles;
            }
        }
        progress.rendered(prepared);
        done += 1;
        if progress.stop(done, t0.elapsed().as_secs_f64()) {
            break;
        }
    }
    let mut output = output.expect("at least one iteration ran");
    output
        .film
        .set_splat_scale(settings.spp as f64 * done as f64);
    Progressive {
        output,
        iterations: done,
        reports,
    }
}

/// The whole pipeline on the current rayon pool: settings, prepare, render (one iteration).
pub fn render_scene(scene: &Scene, settings: &RenderSettings) -> (RenderOutput, PrepareReport) {
    let (prepared, report) = prepare(scene, settings, 0);
    (render_image(scene, &prepared, &|| {}), report)
}
