//! Rendering tiles and whole images. A tile is a pure function of (scene,
//! estimates, tile rect, settings): pixel (x, y)'s sample s draws from the
//! stream keyed by (seed, Camera, y·width + x, s), whatever thread renders it.

use crate::film::{tiles, Film, PixelAccumulator, Tile, TileRect, TileStats};
use crate::integrator::{li, SurfaceEstimates, Terms};
use crate::rng::{Domain, Rng};
use crate::scene::Scene;
use rayon::prelude::*;
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    pub spp: u32,
    pub max_depth: u32,
    pub seed: u64,
    pub tile_size: u32,
    /// Terms of the estimate to add up; `Terms::ALL` but when measuring one term's error.
    pub terms: Terms,
}

impl RenderSettings {
    pub fn from_scene(scene: &Scene) -> Self {
        let r = &scene.render;
        RenderSettings {
            spp: r.spp,
            max_depth: r.max_depth,
            seed: r.seed,
            tile_size: r.tile_size,
            terms: Terms::ALL,
        }
    }
}

pub fn render_tile(
    scene: &Scene,
    est: &dyn SurfaceEstimates,
    settings: &RenderSettings,
    rect: TileRect,
) -> Tile {
    let t0 = Instant::now();
    let mut stats = TileStats::default();
    let mut sums = Vec::with_capacity(rect.pixel_count());
    let mut weights = Vec::with_capacity(rect.pixel_count());
    let width = scene.camera.width as u64;
    for y in rect.y0..rect.y0 + rect.height {
        for x in rect.x0..rect.x0 + rect.width {
            let pixel = y as u64 * width + x as u64;
            let mut acc = PixelAccumulator::default();
            for s in 0..settings.spp {
                let mut rng = Rng::new(settings.seed, Domain::Camera, pixel, s as u64);
                let ray = scene.camera.generate_ray(x, y, rng.vec2());
                stats.camera_rays += 1;
                let l = li(
                    scene,
                    est,
                    ray,
                    settings.max_depth,
                    settings.terms,
                    &mut rng,
                    &mut stats,
                );
                stats.samples += 1;
                if !acc.add(l) {
                    stats.rejected_samples += 1;
                }
            }
            sums.push(acc.sum());
            weights.push(acc.weight());
        }
    }
    stats.seconds = t0.elapsed().as_secs_f64();
    Tile {
        rect,
        sums,
        weights,
        stats,
    }
}

pub struct RenderOutput {
    pub film: Film,
    pub stats: TileStats,
    pub seconds: f64,
    pub tiles: usize,
}

/// Renders every tile on the current rayon pool; `progress` is called once per finished tile.
pub fn render_image(
    scene: &Scene,
    est: &dyn SurfaceEstimates,
    settings: &RenderSettings,
    progress: &(dyn Fn() + Sync),
) -> RenderOutput {
    let t0 = Instant::now();
    let rects = tiles(scene.camera.width, scene.camera.height, settings.tile_size);
    let rendered: Vec<Tile> = rects
        .par_iter()
        .map(|&r| {
            let t = render_tile(scene, est, settings, r);
            progress();
            t
        })
        .collect();
    let mut film = Film::new(scene.camera.width, scene.camera.height);
    let mut stats = TileStats::default();
    for t in &rendered {
        film.merge(t);
        stats.add(&t.stats);
    }
    RenderOutput {
        film,
        stats,
        seconds: t0.elapsed().as_secs_f64(),
        tiles: rendered.len(),
    }
}
