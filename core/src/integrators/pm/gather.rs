//! `pm`'s final gathering: rays from a camera hit into the global map, through perfect
//! specular bounces, and the irradiance cache's records computed with the same gather rays.

use crate::film::TileStats;
use crate::materials::TransportMode;
use crate::math::INV_PI;
use crate::path::{walk, Event, Step, Walk};
use crate::photon::irradiance_cache::{
    self, IcReport, IcSettings, IrradianceCache, IrradianceRecord,
};
use crate::photon::PhotonMaps;
use crate::rng::{Domain, Rng};
use crate::scene::Scene;
use crate::shading::Shading;
use crate::Rgb;
use glam::Vec3;

/// Final gathering: BSDF-sampled rays from the camera hit, through at most
/// `gather_specular_bounces` perfect specular bounces, to a non-specular hit whose outgoing
/// radiance comes from the global map, from photons of at most `max_photon_depth` segments
/// (less one per specular bounce of the gather ray).
pub fn final_gather(
    maps: &PhotonMaps,
    scene: &Scene,
    sh: &Shading,
    max_photon_depth: u32,
    rng: &mut Rng,
    stats: &mut TileStats,
) -> Rgb {
    let n = maps.settings.gather_rays;
    let mut sum = Rgb::ZERO;
    for _ in 0..n {
        rng.begin_event();
        let Some(bs) =
            sh.material
                .sample(sh.wo_local, rng.f32(), rng.vec2(), TransportMode::Radiance)
        else {
            continue;
        };
        if bs.delta {
            continue;
        }
        let wi = sh.frame.to_world(bs.wi);
        let f = sh.f_cos(wi);
        if f == Rgb::ZERO {
            continue;
        }
        let (l, _) = gather_ray(maps, scene, sh, wi, max_photon_depth, rng, stats);
        sum += f / bs.pdf * l;
    }
    sum / n.max(1) as f32
}

/// Outgoing radiance at a gather hit: for the Lambertian part of the material, the nearest
/// precomputed irradiance photon with a compatible normal times ρ/π; for the rest (glossy
/// lobes, Fresnel-weighted bases) a k-nearest estimate with the BSDF, since precomputed
/// radiance only holds for diffuse surfaces. Without precomputed radiance, the k-nearest
/// estimate with the whole BSDF. `max_photon_depth` as in `radiance_estimate`; below the
/// map's deepest photon the precomputed irradiance (which counts all) does not hold, so
/// the k-nearest estimate takes over.
pub fn gather_hit_radiance(
    maps: &PhotonMaps,
    sh: &Shading,
    max_photon_depth: u32,
    stats: &mut TileStats,
) -> Rgb {
    if max_photon_depth == 0 {
        return Rgb::ZERO;
    }
    stats.photon_lookups += 1;
    if !maps.settings.precomputed_radiance || max_photon_depth < maps.global_max_depth {
        return maps
            .radiance_estimate(
                &maps.global,
                maps.settings.global_k,
                maps.settings.global_radius,
                sh,
                false,
                max_photon_depth,
            )
            .0;
    }
    let lambertian = sh.material.lambertian();
    let diffuse = if lambertian == Rgb::ZERO {
        Rgb::ZERO
    } else {
        maps.precomputed_lookup(sh, lambertian)
    };
    if sh.material.is_lambertian() {
        return diffuse;
    }
    let rho = lambertian * INV_PI;
    let s = &maps.settings;
    diffuse
        + maps
            .estimate_with(
                &maps.global,
                s.global_k,
                s.global_radius,
                sh,
                false,
                max_photon_depth,
                |wi| {
                    (sh.material.eval(sh.wo_local, wi, TransportMode::Radiance) - rho)
                        .max(Rgb::ZERO)
                },
            )
            .0
}

/// Radiance along one final-gather ray from `sh` in direction `wi` (throughput 1), through
/// at most `gather_specular_bounces` perfect specular bounces to a non-specular hit, whose
/// outgoing radiance comes from the global map (photons of at most `max_photon_depth`
/// segments, less one per specular bounce); gather rays ignore emitters. Also returns the
/// distance to the first hit (∞ if the ray escaped), which irradiance records need.
pub fn gather_ray(
    maps: &PhotonMaps,
    scene: &Scene,
    sh: &Shading,
    wi: Vec3,
    max_photon_depth: u32,
    rng: &mut crate::rng::Rng,
    stats: &mut TileStats,
) -> (Rgb, f32) {
    let cfg = Walk {
        mode: TransportMode::Radiance,
        max_vertices: maps.settings.gather_specular_bounces + 1,
        roulette: false,
        roulette_from: 0,
    };
    let mut l = Rgb::ZERO;
    let mut dist = f32::INFINITY;
    walk(
        scene,
        sh.sp.spawn_ray(wi),
        Rgb::ONE,
        0.0,
        &cfg,
        rng,
        None,
        |ev, _| {
            stats.bounce_rays += 1;
            match ev {
                Event::Escaped { beta, .. } => {
                    l += beta * scene.background;
                    Step::Stop
                }
                Event::Vertex(v) => {
                    if v.bounces == 0 {
                        dist = v.hit.sp.p.distance(sh.sp.p);
                    }
                    match &v.sh {
                        Some(sh2) if !sh2.material.is_traced() => {
                            let limit = max_photon_depth.saturating_sub(v.bounces);
                            l += v.beta * gather_hit_radiance(maps, sh2, limit, stats);
                            // A mixed material's mirror lobe, as in `estimate::li`.
                            if sh2.material.is_mixed() {
                                Step::ScatterDelta
                            } else {
                                Step::Stop
                            }
                        }
                        Some(_) => Step::Scatter,
                        None => Step::Stop,
                    }
                }
            }
        },
    );
    (l, dist)
}

/// The irradiance cache's pre-pass over `maps` (`IrradianceCache::build`), its records
/// gathered with `gather_ray` from photons of at most `max_photon_depth` segments.
pub fn build_irradiance_cache(
    scene: &Scene,
    maps: &PhotonMaps,
    settings: IcSettings,
    seed: u64,
    iteration: u32,
    max_photon_depth: u32,
) -> (IrradianceCache, IcReport) {
    let gather = |sh: &Shading, wi: Vec3, rng: &mut Rng, stats: &mut TileStats| {
        gather_ray(maps, scene, sh, wi, max_photon_depth, rng, stats)
    };
    IrradianceCache::build(scene, settings, seed, iteration, &gather)
}

/// Irradiance at a Lambertian hit by one uncached stratified gather of `ic.rays` rays: what a
/// record would hold (for tests of the gradients against finite differences).
pub fn gather_irradiance(
    maps: &PhotonMaps,
    scene: &Scene,
    sh: &Shading,
    ic: &IcSettings,
    seed: u64,
) -> IrradianceRecord {
    let mut rng = Rng::keyed(seed, Domain::IrradianceCache, 0, u64::MAX, 0);
    let mut stats = TileStats::default();
    let depth = maps.max_depth.saturating_sub(1);
    let gather = |sh: &Shading, wi: Vec3, rng: &mut Rng, stats: &mut TileStats| {
        gather_ray(maps, scene, sh, wi, depth, rng, stats)
    };
    irradiance_cache::record(&gather, scene, sh, ic, &mut rng, &mut stats)
}
