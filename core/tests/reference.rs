//! Renders against the Mitsuba 3 references in `tests/data/<scene>/` (16384 spp, path
//! tracer with the terms split at the first non-specular vertex, `tools/reference/`).
//!
//! Tolerances come from the noise of both sides, compared on 8×8 block means (a z-test per
//! block and channel):
//! - the reference's: its `.exr.json` records the RMS standard error per pixel of each term;
//!   a block mean of 64 independent pixels has 1/8 of it;
//! - ours: K renders with independent seeds give each pixel's variance; a block's is the sum
//!   of its pixels' over 64², scaled by the ratio `c` of the block means' spread across seeds
//!   to that sum, measured over all blocks (photon maps are shared by the pixels of a render,
//!   so their errors correlate; for direct light alone c ≈ 1).

mod common;
use common::*;
use glam::DVec3;
use photonfarm_core::image_io::read_exr;
use photonfarm_core::scene::format::SceneDesc;
use std::path::Path;

const B: usize = 8;
const RES: u32 = 128;

struct Reference {
    img: Vec<DVec3>,
    /// RMS standard error per pixel and channel.
    stderr: f64,
}

fn reference(scene: &str, term: Option<&str>) -> Reference {
    let file = match term {
        Some(t) => format!("mitsuba-128.{t}.exr"),
        None => "mitsuba-128.exr".to_string(),
    };
    reference_file(scene, &file, "mitsuba-128.exr.json", term)
}

fn reference_file(scene: &str, file: &str, json: &str, term: Option<&str>) -> Reference {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(scene);
    let (w, h, img) = read_exr(&dir.join(file)).unwrap();
    assert_eq!((w, h), (RES, RES));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(json)).unwrap()).unwrap();
    let key = match term {
        Some(t) => format!("{t}_stderr_rms"),
        None => "stderr_rms".to_string(),
    };
    Reference {
        img: img.iter().map(|p| p.as_dvec3()).collect(),
        stderr: json[&key].as_f64().unwrap(),
    }
}

fn block_means(img: &[DVec3]) -> Vec<DVec3> {
    let n = RES as usize / B;
    let mut out = vec![DVec3::ZERO; n * n];
    for y in 0..RES as usize {
        for x in 0..RES as usize {
            out[(y / B) * n + x / B] += img[y * RES as usize + x] / (B * B) as f64;
        }
    }
    out
}

/// Our block means over `seeds` renders and their standard errors.
struct Ours {
    blocks: Vec<DVec3>,
    se: Vec<DVec3>,
    correlation: f64,
}

fn ours(desc: &SceneDesc, spp: u32, seeds: u64) -> Ours {
    let renders: Vec<Vec<DVec3>> = (0..seeds)
        .map(|s| {
            let mut d = desc.clone();
            d.render.seed = 1000 + s;
            let (out, _, _) = render_pipeline(&d, spp);
            let px = out.film.pixels();
            assert!(px.iter().all(|p| p.is_finite() && p.min_element() >= 0.0));
            px.iter().map(|p| p.as_dvec3()).collect()
        })
        .collect();
    let k = seeds as f64;
    let npx = renders[0].len();
    let mean_px: Vec<DVec3> = (0..npx)
        .map(|i| renders.iter().map(|r| r[i]).sum::<DVec3>() / k)
        .collect();
    // Per-pixel variance of one render, pooled into blocks as if pixels were independent.
    let var_px: Vec<DVec3> = (0..npx)
        .map(|i| {
            renders
                .iter()
                .map(|r| (r[i] - mean_px[i]).powf(2.0))
                .sum::<DVec3>()
                / (k - 1.0)
        })
        .collect();
    let indep = block_means(&var_px)
        .into_iter()
        .map(|v| v / (B * B) as f64)
        .collect::<Vec<_>>();
    // The block means' own spread across seeds.
    let per_render: Vec<Vec<DVec3>> = renders.iter().map(|r| block_means(r)).collect();
    let blocks = block_means(&mean_px);
    let spread: Vec<DVec3> = (0..blocks.len())
        .map(|b| {
            per_render
                .iter()
                .map(|r| (r[b] - blocks[b]).powf(2.0))
                .sum::<DVec3>()
                / (k - 1.0)
        })
        .collect();
    let sum = |v: &[DVec3]| v.iter().map(|x| x.element_sum()).sum::<f64>();
    let correlation = (sum(&spread) / sum(&indep).max(1e-300)).max(1.0);
    let se = indep
        .iter()
        .map(|v| (*v * correlation / k).powf(0.5))
        .collect();
    Ours {
        blocks,
        se,
        correlation,
    }
}

/// Per block and channel z = (ours − ref) / σ; every |z| < 5 (chance 6e-7 each,
/// 4e-4 over the 768 of an image) and the mean z² within 5 standard errors of 1.
/// Mean z² over blocks and channels, and the worst z with its block.
fn z_stats(ours: &Ours, reference: &Reference) -> (f64, f64, usize) {
    z_stats_on(ours, reference, &vec![true; ours.blocks.len()]).0
}

/// `z_stats` over the blocks `keep` marks, and how many blocks those are.
fn z_stats_on(ours: &Ours, reference: &Reference, keep: &[bool]) -> ((f64, f64, usize), usize) {
    let refb = block_means(&reference.img);
    let se_ref = reference.stderr / B as f64;
    let (mut z2, mut worst, mut n) = (0.0, (0.0f64, 0usize), 0usize);
    for (b, r) in refb.iter().enumerate() {
        if !keep[b] {
            continue;
        }
        let d = (ours.blocks[b] - *r).abs();
        let sigma = (ours.se[b].powf(2.0) + DVec3::splat(se_ref * se_ref)).powf(0.5);
        for c in 0..3 {
            let z = d[c] / sigma[c];
            z2 += z * z;
            n += 1;
            if z > worst.0 {
                worst = (z, b);
            }
        }
    }
    ((z2 / n as f64, worst.0, worst.1), n / 3)
}

fn assert_matches(name: &str, ours: &Ours, reference: &Reference) {
    assert_matches_on(name, ours, reference, &vec![true; ours.blocks.len()]);
}

/// `assert_matches` on the blocks `keep` marks.
fn assert_matches_on(name: &str, ours: &Ours, reference: &Reference, keep: &[bool]) {
    let refb = block_means(&reference.img);
    let ((mean_z2, wz, wb), blocks) = z_stats_on(ours, reference, keep);
    let n = 3 * blocks;
    eprintln!(
        "{name}: mean z² {mean_z2:.3} over {blocks} blocks, worst z {wz:.2} at block {wb} (ours {} vs ref {}), correlation {:.2}",
        ours.blocks[wb], refb[wb], ours.correlation
    );
    assert!(wz < 5.0, "{name}: block {wb} off by {wz:.1}σ");
    // E[z²] = 1 for normal errors; the standard error of its mean over n is √(2/n).
    assert!(
        mean_z2 < 1.0 + 5.0 * (2.0 / n as f64).sqrt(),
        "{name}: mean z² {mean_z2}"
    );
}

/// Emitted and direct light (E S* L and E S* D L) against the reference's direct term. No
/// photons: this checks the camera paths, the BSDFs, the lights and MIS on their own.
///
/// Samples per pixel: the z-test needs block means close to normal. In cornell-spheres the
/// light is also seen through chains of reflections inside the glass sphere (E S* L): rare,
/// bright samples. At 64 samples per pixel its block (14, 11) reads 0.0093 against the
/// reference's 0.0125 with a spread that hides the tail; at 4096 it reads 0.0131 ± 0.0006. At
/// 512 (8 seeds × 64) the tail is sampled well enough; the diffuse scenes need far fewer.
#[test]
fn direct_term_matches_mitsuba() {
    for (name, spp) in [
        ("cornell-box", 8),
        ("thin-wall", 8),
        ("glossy-floor", 8),
        ("cornell-spheres", 64),
    ] {
        let desc = direct_only(&bundled(&format!("{name}.json"), RES));
        let ours = ours(&desc, spp, 8);
        assert_matches(name, &ours, &reference(name, Some("direct")));
    }
}

/// The full image with photon maps: `pm` is biased (k-nearest estimates blur and darken corners
/// and gradients) but consistent, so its image must converge to the reference as the global
/// map grows. The bias shows as mean z² above 1 (z over our noise and the reference's); from
/// 100k to 1.6M photons the radius of k photons shrinks 4×, and a density estimate's bias falls
/// as r (at edges) to r² (where smooth), the squared bias by 16–256× (`assert_converges`).
///
/// glossy-floor (a rough white conductor floor under a point light) is the case where
/// precomputed radiance treated glossy surfaces as Lambertian at gather hits: there the mean
/// z² was 49.6 at 200k photons and 57.0 at 1.6M, rising with the map (a bias that does not
/// converge; walls lit by the floor's reflection read up to 3× the reference).
#[test]
fn full_image_converges_to_mitsuba() {
    for name in ["thin-wall", "cornell-spheres", "glossy-floor"] {
        let desc = bundled(&format!("{name}.json"), RES);
        assert_converges(name, &desc, &reference(name, None));
    }
}

/// pm's image of `desc` must converge to `reference` as the global map grows from 100k to 1.6M
/// photons: the excess mean z² at least halves, beyond 5 standard errors of a mean z² (√(2/n)).
/// The irradiance cache is off: it adds an interpolation error that no map size removes
/// (tested against uncached gathering in irradiance_cache.rs).
fn assert_converges(name: &str, desc: &SceneDesc, reference: &Reference) {
    let excess = |photons: u32| {
        let mut d = desc.clone();
        pm(&mut d).photons = photons;
        pm(&mut d).irradiance_cache = photonfarm_core::scene::format::Toggle::Off;
        let (m, wz, wb) = z_stats(&ours(&d, 8, 4), reference);
        eprintln!("{name}, {photons} photons: mean z² {m:.2}, worst z {wz:.1} at block {wb}");
        m - 1.0
    };
    let (lo, hi) = (excess(100_000), excess(1_600_000));
    let n = 3.0 * (RES as f64 / B as f64).powi(2);
    assert!(
        hi <= 0.5 * lo.max(0.0) + 5.0 * (2.0 / n).sqrt(),
        "{name}: excess mean z² {lo:.2} at 100k photons, {hi:.2} at 1.6M"
    );
}

/// `max_depth` bounds whole paths, photon paths included: at max_depth 2 (at most three
/// segments: direct light, and one indirect bounce) against Mitsuba's `max_depth` 3. `pt` must
/// match within noise; `pm` must converge as its map grows, as in the test above. Before
/// photon paths were bounded, pm's gather lookups counted photons of any depth: its image was
/// brighter than the reference by all the light of paths longer than three segments (the
/// reference's mean is 19% below the unbounded one), a bias no map size removes.
#[test]
fn max_depth_bounds_photon_paths_as_mitsuba_bounds_its_paths() {
    let reference = reference_file(
        "cornell-box",
        "mitsuba-128-depth2.exr",
        "mitsuba-128-depth2.exr.json",
        None,
    );
    let mut desc = bundled("cornell-box.json", RES);
    desc.render.max_depth = 2;
    let mut pt_desc = desc.clone();
    pt_desc.render.integrator =
        photonfarm_core::scene::format::IntegratorDesc::named("pt").unwrap();
    assert_matches(
        "cornell-box, max_depth 2 (pt)",
        &ours(&pt_desc, 16, 8),
        &reference,
    );
    assert_converges("cornell-box, max_depth 2", &desc, &reference);
}

/// `pt` is unbiased, so its full image must match the reference within the noise alone: every
/// block within 5σ, mean z² within 5 standard errors of 1, at a depth (64) where the
/// truncation of Mitsuba's unbounded paths leaves < 1e-9 of the energy (albedo ≤ 0.89: 0.89⁶⁴).
/// cornell-spheres takes 4096 samples per pixel: its caustics reach pt's camera paths only by
/// rare BSDF samples that hit the light through glass, heavy tails that make typical runs read
/// low (at 1024: mean z² 1.26, every block's z averaging −0.33; at 4096: 0.68 and −0.12).
#[test]
fn pt_matches_mitsuba() {
    for (name, spp) in [
        ("cornell-box", 16),
        ("thin-wall", 16),
        ("glossy-floor", 16),
        ("cornell-spheres", 512),
    ] {
        let mut desc = bundled(&format!("{name}.json"), RES);
        desc.render.integrator =
            photonfarm_core::scene::format::IntegratorDesc::named("pt").unwrap();
        desc.render.max_depth = 64;
        let ours = ours(&desc, spp, 8);
        assert_matches(&format!("{name} (pt)"), &ours, &reference(name, None));
    }
}

/// `lt` is unbiased too: the same z-test against the same references as `pt` (so the two
/// match each other as well). Light tracing connects every light-path vertex to the camera, so
/// it cannot render what the camera sees through a perfect specular surface (E S … L); on
/// cornell-spheres it is compared on the blocks that see no glass or mirror (`blocks_where`),
/// and it must render the caustics on the floor there.
///
/// glossy-floor takes 4096 paths per pixel: its floor near the camera reflects the red wall,
/// and a light path reaches that reflection only when its diffuse bounce off the wall lands
/// in the lobe's small footprint, a rare event whose count per block is too skewed at 8 × 16
/// to be normal (its block (2, 14) read 0.64 of the reference in red at 5.9σ, worst z 3.4
/// at 4096).
#[test]
fn lt_matches_mitsuba() {
    for (name, spp, seeds) in [
        ("cornell-box", 16, 8),
        ("thin-wall", 16, 8),
        ("glossy-floor", 512, 8),
        ("cornell-spheres", 32, 8),
    ] {
        let mut desc = bundled(&format!("{name}.json"), RES);
        desc.render.integrator =
            photonfarm_core::scene::format::IntegratorDesc::named("lt").unwrap();
        desc.render.max_depth = 64;
        let keep = blocks_where(&scene(&desc), |m| !m.is_some_and(|m| m.is_delta()));
        let ours = ours(&desc, spp, seeds);
        assert_matches_on(
            &format!("{name} (lt)"),
            &ours,
            &reference(name, None),
            &keep,
        );
    }
}

/// Blocks all of whose pixels see only what `keep` accepts first (the material hit, None for
/// a miss): 8 × 8 primary rays per pixel, and a pixel that sees anything else also marks its 8
/// neighbours (a sphere's rim can be thinner than the ray grid's spacing). Blocks with a
/// marked pixel are dropped.
fn blocks_where(
    s: &photonfarm_core::scene::Scene,
    keep: impl Fn(Option<&photonfarm_core::materials::Material>) -> bool,
) -> Vec<bool> {
    let n = RES as usize / B;
    let res = RES as usize;
    let mut marked = vec![false; res * res];
    for y in 0..res {
        for x in 0..res {
            marked[y * res + x] = (0..64).any(|i| {
                let u = glam::Vec2::new((i % 8) as f32 + 0.5, (i / 8) as f32 + 0.5) / 8.0;
                let ray = s.camera.generate_ray(x as u32, y as u32, u, u);
                !keep(s.intersect(&ray).map(|hit| s.material(hit.object)))
            });
        }
    }
    let mut blocks = vec![true; n * n];
    for y in 0..res {
        for x in 0..res {
            if marked[y * res + x] {
                for (dx, dy) in (-1i64..=1).flat_map(|dx| (-1i64..=1).map(move |dy| (dx, dy))) {
                    let (px, py) = (x as i64 + dx, y as i64 + dy);
                    if (0..res as i64).contains(&px) && (0..res as i64).contains(&py) {
                        blocks[(py as usize / B) * n + px as usize / B] = false;
                    }
                }
            }
        }
    }
    blocks
}

/// `bpt` is unbiased: the same z-test as `pt` and `lt`, on the same four scenes (so the
/// three match each other too). cornell-spheres takes 1024 samples per pixel: the caustics
/// seen through the glass sphere (E S D S L) reach bpt only by camera paths that hit the light
/// by chance, heavy tails at 8 × 16 samples (its block 197, inside the sphere, read 0.97 of the
/// reference at 6.7σ; at 1024, mean z² 0.56 and worst z 3.4).
#[test]
fn bpt_matches_mitsuba() {
    for (name, spp) in [
        ("cornell-box", 16),
        ("thin-wall", 16),
        ("glossy-floor", 16),
        ("cornell-spheres", 128),
    ] {
        let mut desc = bundled(&format!("{name}.json"), RES);
        desc.render.integrator =
            photonfarm_core::scene::format::IntegratorDesc::named("bpt").unwrap();
        desc.render.max_depth = 64;
        let ours = ours(&desc, spp, 8);
        assert_matches(&format!("{name} (bpt)"), &ours, &reference(name, None));
    }
}

/// `bpt` and `vcm` with a quarter of the light paths (camera sample k connects to light path
/// k mod N, and light tracing counts N samples against the camera's in MIS) stay unbiased:
/// the same z-test, on the two diffuse-and-glossy scenes where bpt converges at 16 spp. vcm's
/// merges are biased, so vcm is checked at a radius small enough to hide it (r₁ = 0.002).
#[test]
fn a_quarter_of_the_light_paths_still_matches_mitsuba() {
    use photonfarm_core::integrators::vcm::{BptDesc, VcmDesc};
    use photonfarm_core::scene::format::IntegratorDesc;
    for (name, integrator) in [
        (
            "cornell-box",
            IntegratorDesc::new(
                "bpt",
                &BptDesc {
                    light_paths: Some(0.25),
                },
            ),
        ),
        (
            "glossy-floor",
            IntegratorDesc::new(
                "bpt",
                &BptDesc {
                    light_paths: Some(0.25),
                },
            ),
        ),
        (
            "cornell-box",
            IntegratorDesc::new(
                "vcm",
                &VcmDesc {
                    light_paths: Some(0.25),
                    radius: Some(0.002),
                    ..VcmDesc::default()
                },
            ),
        ),
    ] {
        let mut desc = bundled(&format!("{name}.json"), RES);
        let label = format!(
            "{name} ({}, a quarter of the light paths)",
            integrator.name()
        );
        desc.render.integrator = integrator;
        desc.render.max_depth = 64;
        let ours = ours(&desc, 16, 8);
        assert_matches(&label, &ours, &reference(name, None));
    }
}

/// A thin lens (aperture radius 0.12, focused 3.6 ahead: between the boxes' fronts and the
/// back wall) against Mitsuba's `thinlens` sensor with the same settings
/// (`mitsuba-128-thinlens.exr`, 16384 spp): pt through `generate_ray`'s lens points, lt through
/// `sample_wi`'s connections to them, and bpt with both in its MIS (mean z² 0.77, 0.73, 0.55).
/// The test sees the lens: the pinhole against this reference reads mean z² 3.4 (worst block
/// 20.7σ), focus at 3.3 instead of 3.6 reads 7.0 (25.9σ).
#[test]
fn thin_lens_matches_mitsuba() {
    use photonfarm_core::scene::format::IntegratorDesc;
    let reference = reference_file(
        "cornell-box",
        "mitsuba-128-thinlens.exr",
        "mitsuba-128-thinlens.exr.json",
        None,
    );
    for (name, integrator) in [
        ("pt", IntegratorDesc::named("pt").unwrap()),
        ("lt", IntegratorDesc::named("lt").unwrap()),
        ("bpt", IntegratorDesc::named("bpt").unwrap()),
    ] {
        let mut desc = bundled("cornell-box.json", RES);
        desc.camera.aperture_radius = 0.12;
        desc.camera.focus_distance = Some(3.6);
        desc.render.integrator = integrator;
        desc.render.max_depth = 64;
        let ours = ours(&desc, 16, 8);
        assert_matches(
            &format!("cornell-box, thin lens ({name})"),
            &ours,
            &reference,
        );
    }
}

/// An equirectangular sky (`tests/data/sky/`: a gradient, a ground and a sun, turned 30° about
/// +Y; made by `tools/reference/make_sky.py`) over a diffuse floor, a diffuse ball and a rough
/// conductor, against Mitsuba's `envmap` with the same file and rotation
/// (`mitsuba-128.exr`, 16384 spp). pt finds the sky by light sampling and escaped rays under
/// MIS, lt only by light paths shot from the scene-covering disk, bpt by all of them. lt
/// cannot see the sky itself, and sees the conductor's reflection of the sun only through
/// rare light paths whose block means are far from normal at 8 × 16 (one read 0.25 of the
/// reference at 13.6σ; at 256 spp the conductor's blocks read 0.5–1.7 of pt's): it is
/// compared where the camera sees diffuse surfaces only (122 of the 256 blocks). The test sees
/// the mapping: the sky turned −30° instead of 30° reads mean z² 56,977 for pt.
#[test]
fn environment_map_matches_mitsuba() {
    use photonfarm_core::scene::format::IntegratorDesc;
    let reference = reference_file("sky", "mitsuba-128.exr", "mitsuba-128.exr.json", None);
    for (name, integrator) in [
        ("pt", IntegratorDesc::named("pt").unwrap()),
        ("lt", IntegratorDesc::named("lt").unwrap()),
        ("bpt", IntegratorDesc::named("bpt").unwrap()),
    ] {
        let mut desc = data_scene("sky");
        desc.render.integrator = integrator;
        let keep = if name == "lt" {
            blocks_where(&scene(&desc), |m| m.is_some_and(|m| m.is_lambertian()))
        } else {
            vec![true; (RES as usize / B).pow(2)]
        };
        let ours = ours(&desc, 16, 8);
        assert_matches_on(&format!("sky ({name})"), &ours, &reference, &keep);
    }
}

/// Mitsuba 3 XML files imported (`scene::mitsuba`) and rendered by pt, against Mitsuba itself
/// rendering the same files (`mi.load_file`, 16384 spp; tools/reference/mitsuba_xml_reference.py):
/// - `xml/cornell-box.xml`: rectangles and cubes placed by rotate/scale/translate, an area
///   light, `ref`s to BSDFs by id, `$spp`/`$res` defaults, a look-at sensor;
/// - `xml/glass-metal.xml`: an `include`d file of BSDFs (dielectric, thindielectric, a GGX rough conductor,
///   a `twosided` diffuse, a uniform spectrum), spheres by centre and by transform, a disk
///   light, a constant sky, a `thinlens` sensor;
/// - `sky/textured.xml`: a bitmap texture (an sRGB PNG checker) on a rectangle floor and on an
///   OBJ quad with `vt`, under the sky map;
/// - `sky/scene.xml`: an OBJ mesh (flat: `face_normals`; without it Mitsuba computes smooth
///   normals for a mesh that has none, and its pyramid read 0.41 of ours at 188σ) and an
///   `envmap` (the test sky, rotated).
///
/// None of them needs a substitute, so the import must give no warning. (This test found that
/// Mitsuba gives an emitter without a BSDF a black one, not its default diffuse 0.5: with 0.5
/// the floor of glass-metal read 0.5% bright, mean z² 2.14 at 64 spp.)
#[test]
fn xml_scenes_match_mitsuba() {
    for (dir, file) in [
        ("xml", "cornell-box"),
        ("xml", "glass-metal"),
        ("sky", "scene"),
        ("sky", "textured"),
    ] {
        let path = data_dir().join(dir).join(format!("{file}.xml"));
        let imported = photonfarm_core::scene::mitsuba::import_file(&path, &[])
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(
            imported.warnings.is_empty(),
            "{file}: {:?}",
            imported.warnings
        );
        let mut desc = imported.desc;
        absolute_assets(&mut desc, &data_dir().join(dir));
        assert_eq!((desc.camera.width, desc.camera.height), (RES, RES));
        desc.render.integrator =
            photonfarm_core::scene::format::IntegratorDesc::named("pt").unwrap();
        let reference = reference_file(
            dir,
            &format!("{file}.mitsuba.exr"),
            &format!("{file}.mitsuba.exr.json"),
            None,
        );
        // The glass sphere's caustic reaches pt only through rare BSDF samples: 64 spp.
        let spp = if file == "glass-metal" { 64 } else { 16 };
        let ours = ours(&desc, spp, 8);
        assert_matches(&format!("{dir}/{file}.xml (pt)"), &ours, &reference);
    }
}

/// A consistent integrator's average over `iterations` must approach the reference: the pixel
/// RMSE and the RMSE of 8×8 block means (where noise averages down and bias stays) both fall
/// from each count to the next, overall by at least `noise_drop` and `bias_drop`. Returns the
/// errors.
fn assert_consistent(
    name: &str,
    desc: &SceneDesc,
    iterations: &[u32],
    (noise_drop, bias_drop): (f64, f64),
) -> Vec<(f64, f64)> {
    use photonfarm_core::integrators::render_progressive;
    let reference = reference(name, None);
    let refb = block_means(&reference.img);
    let s = scene(desc);
    let st = settings(desc, &s);
    let rms = |a: &[DVec3], b: &[DVec3]| {
        (a.iter()
            .zip(b)
            .map(|(x, y)| (*x - *y).length_squared() / 3.0)
            .sum::<f64>()
            / a.len() as f64)
            .sqrt()
    };
    let errors: Vec<(f64, f64)> = iterations
        .iter()
        .map(|&n| {
            let p = render_progressive(&s, &st, &|done, _| done >= n);
            assert_eq!(p.iterations, n);
            let px: Vec<DVec3> = p
                .output
                .film
                .pixels()
                .iter()
                .map(|v| v.as_dvec3())
                .collect();
            (rms(&px, &reference.img), rms(&block_means(&px), &refb))
        })
        .collect();
    let label = desc.render.integrator.name();
    eprintln!("{name} ({label}) at {iterations:?} iterations: (pixel RMSE, block RMSE) {errors:?}");
    for w in errors.windows(2) {
        assert!(w[1].0 < w[0].0 && w[1].1 < w[0].1, "{label}: {errors:?}");
    }
    let (first, last) = (errors[0], errors[errors.len() - 1]);
    assert!(last.0 < noise_drop * first.0, "{label}: {errors:?}");
    assert!(last.1 < bias_drop * first.1, "{label}: {errors:?}");
    errors
}

/// `ppm` is consistent: each iteration is a fresh map merged with a radius that shrinks as
/// i^((α−1)/2), so the average's error against the reference falls with the iterations, and
/// so does its bias part. K&Z predict, at α = 0.75, noise ∝ N^−0.375 and bias ∝ N^−0.25: from
/// 1 to 16 iterations at least a factor 2 and 1.5 (measured: see the eprintln).
#[test]
fn ppm_error_and_bias_fall_as_iterations_grow() {
    use photonfarm_core::scene::format::{IntegratorDesc, PpmDesc};
    let mut desc = bundled("cornell-box.json", RES);
    desc.render.integrator = IntegratorDesc::new(
        "ppm",
        &PpmDesc {
            photons: 50_000,
            ..Default::default()
        },
    );
    desc.render.spp = 4;
    assert_consistent("cornell-box", &desc, &[1, 4, 16], (0.5, 0.67));
}

/// `bpm` and `vcm` are consistent in the same way (their merges shrink as ppm's), on the
/// scene with caustics (where merging matters) and on the plain box. One light path per pixel
/// per iteration.
#[test]
fn bpm_and_vcm_error_and_bias_fall_as_iterations_grow() {
    use photonfarm_core::scene::format::IntegratorDesc;
    for name in ["cornell-spheres", "cornell-box"] {
        for integrator in [
            IntegratorDesc::named("bpm").unwrap(),
            IntegratorDesc::named("vcm").unwrap(),
        ] {
            let mut desc = bundled(&format!("{name}.json"), RES);
            desc.render.integrator = integrator;
            desc.render.max_depth = 64;
            desc.render.spp = 1;
            assert_consistent(name, &desc, &[1, 4, 16], (0.5, 0.67));
        }
    }
}
