//! The summary of a render: the figures (`--stats-json`, keys in docs/cli.md) and the
//! lines printed after it, for local and loopback-farm renders.

use super::{LocalRender, RenderArgs};
use anyhow::{Context, Result};
use photonfarm_core::image_io;
use serde::Serialize;
use std::path::Path;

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
    /// Instances placed, and the primitives of the groups they share (stored once).
    pub instances: usize,
    pub group_primitives: usize,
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
    /// `--integrator auto`: each candidate's pilot figures and predicted error, and the winner.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub auto: Option<photonfarm_core::integrators::auto::AutoReport>,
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
    pub(super) fn from_report(pass: photonfarm_core::integrators::pm::PmReport) -> Self {
        PhotonStats {
            pass,
            photon_lookups: 0,
            gather_thread_seconds: 0.0,
        }
    }
}

/// `--stats-json` of a render on the loopback farm: the settings, the job's phases and effects
/// as the coordinator recorded them, and the mean of the fetched image.
pub(super) fn write_farm_stats(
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

pub(super) fn print_summary(s: &RenderStats, args: &RenderArgs) {
    let placed = if s.instances > 0 {
        format!(
            " + {} placing {} shared",
            plural(s.instances, "instance"),
            s.group_primitives
        )
    } else {
        String::new()
    };
    println!(
        "scene      {} ({} primitives{placed}, {})",
        s.scene,
        s.primitives,
        plural(s.lights, "light")
    );
    println!(
        "image      {}x{}, {} spp, max depth {}, seed {}, {} tiles, {} threads",
        s.width, s.height, s.spp, s.max_depth, s.seed, s.tiles, s.threads
    );
    println!(
        "load       {:.3} s (BVH build {:.3} s)",
        s.scene_load_seconds, s.bvh_build_seconds
    );
    if let Some(a) = &s.auto {
        print_auto(a);
    }
    if let Some(b) = &s.budget {
        print_budget(b, args.time.unwrap_or(0.0));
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
        print_light_vertices(v, s);
    }
    if let Some(p) = &s.photons {
        print_photons(&p.pass, p.photon_lookups, s.ic_misses);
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

/// The bidirectional family's light pass: paths, vertices, the merge grid.
fn print_light_vertices(v: &photonfarm_core::integrators::vcm::VcmReport, s: &RenderStats) {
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

/// The `auto` lines: the winner, why, and every candidate's prediction.
fn print_auto(a: &photonfarm_core::integrators::auto::AutoReport) {
    if a.candidates.is_empty() {
        println!(
            "auto       chose {} without a pilot: {}",
            a.winner, a.reason
        );
    } else {
        let share = 100.0 * a.pilot_share as f64;
        let took = 100.0 * a.pilot_seconds / a.budget_seconds.max(1e-9);
        // The share is a target: each candidate runs its minimum units whatever they cost.
        let past = if took > share * 1.05 {
            format!(", past its {share:.0}% share: every candidate runs its minimum units")
        } else {
            String::new()
        };
        println!(
            "auto       chose {} after a {:.2} s pilot ({took:.0}% of {:.1} s{past}): {}",
            a.winner, a.pilot_seconds, a.budget_seconds, a.reason
        );
    }
    for p in &a.candidates {
        let e = &p.estimate;
        let spp = match p.render_spp {
            Some(n) => format!(
                "; pilot at {} spp per iteration, the render at {n}",
                p.pilot_spp
            ),
            None => String::new(),
        };
        println!(
            "           {:<4} predicted RMSE[0,1] {:.4} = √({:.4}² noise + {:.4}² {}){} after {:.0} {} of {:.3} s; pilot {} × 2 in {:.2} s{spp}",
            e.integrator,
            p.rmse,
            p.noise_rmse,
            p.bias_rmse,
            if e.tail { "missed tail" } else { "bias" },
            if e.bias_measured { "" } else { " (unbiased)" },
            p.units,
            if e.iterates { "iterations" } else { "passes" },
            e.seconds_per_unit,
            e.pilot_units,
            e.pilot_seconds
        );
    }
    for l in &a.left_out {
        println!("           {:<4} left out: {}", l.integrator, l.reason);
    }
}

/// The `budget` line: what `--time` measured and chose.
fn print_budget(b: &photonfarm_core::integrators::budget::Plan, seconds: f64) {
    let mut gather = if b.gather_rays > 0 {
        format!(" × {} gather rays", b.gather_rays)
    } else {
        String::new()
    };
    if let Some(n) = b.photons {
        gather += &format!(", {n} global photons (64k per second of budget at most)");
    }
    if let Some(n) = b.ic_rays {
        gather += &format!(", {n} rays per irradiance record");
    }
    println!(
        "budget     {:.1} s: chose {} spp{gather} (predicted render {:.1} s; pilot {:.2} s); {}",
        seconds, b.spp, b.predicted_seconds, b.pilot_seconds, b.reason
    );
    if !b.rounds.is_empty() {
        let spp: u32 = b.rounds.iter().map(|r| r.samples).sum();
        let list: Vec<String> = b
            .rounds
            .iter()
            .map(|r| format!("{} in {:.2} s", r.samples, r.seconds))
            .collect();
        println!(
            "           rendered {spp} spp in rounds to the budget's end: {}",
            list.join(", ")
        );
    }
}

/// "1 light", "2 lights".
fn plural(n: usize, word: &str) -> String {
    format!("{n} {word}{}", if n == 1 { "" } else { "s" })
}

/// `pm`'s light pass: the maps, the caustic k's choice, the irradiance cache, subsurface.
fn print_photons(p: &photonfarm_core::integrators::pm::PmReport, lookups: u64, ic_misses: u64) {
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
        p.shoot_seconds, p.kdtree_build_seconds, p.precompute_seconds, p.precomputed_photons, lookups
    );
    if let Some(b) = &p.light_budget {
        // What the prediction covers: the global map's shooting, the trees, the precompute.
        let rest = p.shoot_seconds + p.kdtree_build_seconds + p.precompute_seconds
            - b.probe_seconds
            - b.caustic_seconds;
        println!(
            "           the pass sized to {:.1} s of the budget: a probe map of {} photons took {:.3} s; {} of {} photons fit, predicted {:.3} s, took {:.3} s",
            b.seconds, b.probe_photons, b.probe_seconds, b.photons, b.most_photons, b.predicted_seconds, rest
        );
    }
    // k of a map that was not built means nothing: name only the maps there are.
    let mut ks = Vec::new();
    if p.global_stored > 0 {
        ks.push(format!("k {}", p.global_k));
    }
    if p.caustic_stored > 0 {
        ks.push(format!("caustic k {}", p.caustic_k));
    }
    if ks.is_empty() {
        ks.push("no photon maps".to_string());
    }
    println!(
        "           {}, {} gather rays, precomputed radiance {}",
        ks.join(" / "),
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
            ic_misses
        );
        if let Some(b) = &c.budget {
            println!(
                "           its rays sized to {:.1} s of the budget: a probe at {} rays per record took {:.3} s; predicted {:.3} s for {} rays, took {:.3} s",
                b.seconds,
                b.probe_rays,
                b.probe_seconds,
                b.predicted_seconds,
                b.rays,
                c.seconds
            );
        }
    }
    if p.subsurface_points > 0 {
        println!(
            "           subsurface: {} irradiance points from the global map, {:.3} s",
            p.subsurface_points, p.subsurface_seconds
        );
    }
}

/// The figures of a local render from what it produced.
pub(super) fn render_stats(
    args: &RenderArgs,
    scene: &photonfarm_core::scene::Scene,
    local: LocalRender,
    pixels: &[photonfarm_core::Rgb],
    threads: usize,
    scene_load_seconds: f64,
) -> RenderStats {
    let LocalRender {
        out,
        settings,
        iterations,
        photons,
        light_paths,
        ppm,
        vcm,
        effects,
        budget,
    } = local;
    RenderStats {
        scene: args.scene.display().to_string(),
        width: scene.camera.width,
        height: scene.camera.height,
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
        instances: scene.instances.list.len(),
        group_primitives: scene.instances.groups.iter().map(|g| g.prims.len()).sum(),
        lights: scene.lights.len(),
        camera_rays: out.stats.camera_rays,
        shadow_rays: out.stats.shadow_rays,
        bounce_rays: out.stats.bounce_rays,
        rays: out.stats.rays(),
        rays_per_second: out.stats.rays() as f64 / out.seconds.max(1e-9),
        samples: out.stats.samples,
        rejected_samples: out.stats.rejected_samples,
        ic_misses: out.stats.ic_misses,
        mean_rgb: image_io::mean(pixels).to_array(),
        photons: photons.map(|mut p| {
            p.photon_lookups = out.stats.photon_lookups;
            p.gather_thread_seconds = out.stats.gather_seconds;
            p
        }),
        light_paths,
        iterations,
        ppm,
        light_vertices: vcm,
        effects,
        budget,
        auto: None,
    }
}
