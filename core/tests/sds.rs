//! The bundled SDS scene (`scenes/sds-lamp.json`: a small lamp inside a glass globe, a mirror
//! and a glass sphere in a Cornell box): all light leaves the lamp through glass, so every lit
//! path is a caustic, and those seen in the mirror or through the spheres are E S D S L, which
//! no path or bidirectional path tracer samples except by chance. The three integrators that
//! merge — `pm` (caustic map), `ppm` and `vcm` — must agree with each other after long runs:
//! on 8×8 block means of the image clamped to [0, 1] (the lamp seen through the globe is
//! thousands of times brighter than the room and the same E S S L path for all three), every
//! block of every pair within 6 standard errors of the difference (from 8 seeds each: with 7
//! degrees of freedom |t| > 6 has a chance of 5e-4, so about 0.07 for the 144 comparisons).
//! `pt` is printed for comparison: its block standard errors are many times the others'.

mod common;
use common::*;
use glam::DVec3;
use photonfarm_core::integrators::render_progressive;
use photonfarm_core::scene::format::{IntegratorDesc, PpmDesc, SceneDesc};

const RES: u32 = 32;
const B: usize = 8;

fn blocks(px: &[photonfarm_core::Rgb]) -> Vec<DVec3> {
    let n = RES as usize / B;
    let mut out = vec![DVec3::ZERO; n * n];
    for y in 0..RES as usize {
        for x in 0..RES as usize {
            let v = px[y * RES as usize + x]
                .as_dvec3()
                .clamp(DVec3::ZERO, DVec3::ONE);
            out[(y / B) * n + x / B] += v / (B * B) as f64;
        }
    }
    out
}

const SEEDS: u64 = 8;

/// Block means over the seeds and their standard errors.
fn run(desc: &SceneDesc, iterations: u32) -> (Vec<DVec3>, Vec<DVec3>) {
    let per_seed: Vec<Vec<DVec3>> = (0..SEEDS)
        .map(|seed| {
            let mut d = desc.clone();
            d.render.seed = 100 + seed;
            let s = scene(&d);
            let st = settings(&d, &s);
            let p = render_progressive(&s, &st, &|done, _| done >= iterations);
            blocks(&p.output.film.pixels())
        })
        .collect();
    let n = per_seed[0].len();
    let mean: Vec<DVec3> = (0..n)
        .map(|b| per_seed.iter().map(|r| r[b]).sum::<DVec3>() / SEEDS as f64)
        .collect();
    let se = (0..n)
        .map(|b| {
            let var = per_seed
                .iter()
                .map(|r| (r[b] - mean[b]).powf(2.0))
                .sum::<DVec3>()
                / (SEEDS - 1) as f64;
            (var / SEEDS as f64).powf(0.5)
        })
        .collect();
    (mean, se)
}

#[test]
fn merging_integrators_agree_on_the_sds_scene() {
    let base = bundled("sds-lamp.json", RES);
    let mut vcm = base.clone();
    vcm.render.integrator = IntegratorDesc::named("vcm").unwrap();
    vcm.render.spp = 1;
    let mut ppm = base.clone();
    // ppm's default radius (20 photons per disk on average) darkens the box's corners by ~4%
    // at this length of run; vcm's default r₁ (1% of the diagonal) for both.
    ppm.render.integrator = IntegratorDesc::new(
        "ppm",
        &PpmDesc {
            photons: 50_000,
            radius: Some(0.035),
            ..Default::default()
        },
    );
    ppm.render.spp = 4;
    let mut pm = base.clone();
    pm.render.spp = 64;
    let mut pt = base.clone();
    pt.render.integrator = IntegratorDesc::named("pt").unwrap();
    pt.render.spp = 64;
    let results = [
        ("vcm", run(&vcm, 64)),
        ("ppm", run(&ppm, 16)),
        ("pm", run(&pm, 1)),
    ];
    let pt = run(&pt, 1);
    let rel_se = |(m, se): &(Vec<DVec3>, Vec<DVec3>)| {
        se.iter().map(|s| s.element_sum()).sum::<f64>()
            / m.iter().map(|v| v.element_sum()).sum::<f64>()
    };
    for (name, r) in results.iter().chain([&("pt", pt.clone())]) {
        eprintln!(
            "{name}: mean relative standard error of a block {:.4}",
            rel_se(r)
        );
    }
    let mut failures = Vec::new();
    for i in 0..results.len() {
        for j in i + 1..results.len() {
            let ((a, (ma, sa)), (b, (mb, sb))) = (&results[i], &results[j]);
            let mut worst = (0.0f64, 0usize);
            for k in 0..ma.len() {
                let d = (ma[k] - mb[k]).abs();
                let sigma = (sa[k].powf(2.0) + sb[k].powf(2.0)).powf(0.5);
                for c in 0..3 {
                    let z = d[c] / sigma[c].max(1e-6);
                    if z > worst.0 {
                        worst = (z, k);
                    }
                }
            }
            eprintln!(
                "{a} vs {b}: worst z {:.2} at block {} ({} vs {})",
                worst.0, worst.1, ma[worst.1], mb[worst.1]
            );
            failures.extend(
                (worst.0 >= 6.0)
                    .then(|| format!("{a} vs {b}: block {} off by {:.1}σ", worst.1, worst.0)),
            );
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
