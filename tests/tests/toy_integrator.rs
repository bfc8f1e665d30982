//! Adding an integrator touches one file and one registry line: this file defines ambient
//! occlusion (`ao`) completely — its parameters, their check, a light pass that ships data to
//! the workers as a named section, the per-pixel estimate — registers it with one line, and
//! renders it locally and on a two-worker farm. The scene parser, the settings, the prepared
//! data's wire format, the coordinator and the workers find it through the registry alone.
//!
//! Physics check: between two parallel planes a distance h apart, a floor point's occlusion
//! within distance D > h is known in closed form. With cosine-weighted directions sin²θ is
//! uniform, and a ray escapes the ceiling within D iff h / cos θ > D, so
//! AO = P(cos θ < h/D) = P(cos² θ < (h/D)²) = (h/D)².

use photonfarm_coordinator::client;
use photonfarm_core::film::{PixelAccumulator, TileStats};
use photonfarm_core::integrators::registry::{
    self, Integrator, IterationData, ParamError, PixelContext, Prepare, Registration,
};
use photonfarm_core::integrators::sections::{SectionReader, SectionWriter};
use photonfarm_core::integrators::RenderSettings;
use photonfarm_core::math::{sample_cosine_hemisphere, Frame};
use photonfarm_core::rng::{Domain, Rng};
use photonfarm_core::scene::Scene;
use photonfarm_core::Rgb;
use photonfarm_local::LocalFarm;
use photonfarm_tests::*;
use serde::{Deserialize, Serialize};
use std::any::Any;
use std::sync::Arc;
use std::time::Duration;

/// `{"ao": {"distance": D, "points": N}}`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
struct AoDesc {
    /// Occluders farther than this do not count.
    distance: f32,
    /// Sample points the light pass ships per iteration.
    points: u32,
}

impl Default for AoDesc {
    fn default() -> Self {
        AoDesc {
            distance: 1.0,
            points: 64,
        }
    }
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct Ao {
    distance: f32,
    points: u32,
}

static AO: Registration = Registration {
    name: "ao",
    summary: "ambient occlusion (a test's toy integrator)",
    iterates: true,
    light_path_per_sample: false,
    connects_to_camera: false,
    unbiased: false,
    subsurface_profile: false,
    parse: registry::parse_params::<AoDesc>,
    defaults: registry::default_params::<AoDesc>,
    resolve: |params, _scene| {
        let d: AoDesc = registry::typed_params(params)?;
        if !(d.distance.is_finite() && d.distance > 0.0) {
            return Err(ParamError::new("distance", "must be finite and > 0"));
        }
        if d.points == 0 {
            return Err(ParamError::new("points", "must be ≥ 1"));
        }
        Ok(Arc::new(Ao {
            distance: d.distance,
            points: d.points,
        }))
    },
    from_settings: registry::typed_settings::<Ao>,
};

/// One iteration's sample points in [0, 1)², which every camera sample offsets by its own
/// random shift (Cranley–Patterson), so that each direction it uses is uniformly distributed.
struct AoData {
    distance: f32,
    points: Vec<[f32; 2]>,
}

const POINTS: &str = "points";

impl Integrator for Ao {
    fn name(&self) -> &'static str {
        AO.name
    }
    fn settings_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap()
    }
    fn prepare(&self, _: &Scene, render: &RenderSettings, iteration: u32) -> Prepare {
        let points = (0..self.points as u64)
            .map(|i| {
                let mut rng = Rng::keyed(render.seed, Domain::GlobalPhotons, iteration, i, 0);
                rng.vec2().to_array()
            })
            .collect();
        Prepare {
            integrator: Arc::new(*self),
            data: Box::new(AoData {
                distance: self.distance,
                points,
            }),
            effects: Vec::new(),
            report: None,
        }
    }
    fn decode(
        &self,
        _: &RenderSettings,
        _: u32,
        sections: &mut SectionReader,
    ) -> Result<Box<dyn IterationData>, String> {
        let points: Vec<[f32; 2]> = sections.take(POINTS)?;
        if points.is_empty() || points.iter().flatten().any(|x| !(0.0..1.0).contains(x)) {
            return Err("sample points must lie in [0, 1)²".into());
        }
        Ok(Box::new(AoData {
            distance: self.distance,
            points,
        }))
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

impl IterationData for AoData {
    fn render_pixel(
        &self,
        scene: &Scene,
        px: &PixelContext,
        stats: &mut TileStats,
    ) -> PixelAccumulator {
        px.samples(scene, stats, |ray, rng, _, stats| {
            let Some(hit) = scene.intersect(&ray) else {
                return Rgb::ZERO;
            };
            let sp = hit.sp;
            let n = if sp.ns.dot(ray.d) < 0.0 {
                sp.ns
            } else {
                -sp.ns
            };
            let i = ((rng.f32() * self.points.len() as f32) as usize).min(self.points.len() - 1);
            let shift = rng.vec2();
            let u = (glam::Vec2::from(self.points[i]) + shift).fract();
            let w = Frame::from_z(n).to_world(sample_cosine_hemisphere(u));
            let mut r = sp.spawn_ray(w);
            r.t_max = self.distance;
            stats.shadow_rays += 1;
            if scene.occluded(&r) {
                Rgb::ZERO
            } else {
                Rgb::ONE
            }
        })
    }
    fn encode(&self, out: &mut SectionWriter, _: bool) {
        out.put(POINTS, &self.points);
    }
    fn records(&self) -> (&'static str, usize) {
        ("sample points", self.points.len())
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// A flat room (200 × 2 × 200, walls far away) seen from inside, looking down at the floor's
/// middle: floor and ceiling h = 2 apart.
fn room(distance: f32, res: u32, spp: u32) -> String {
    format!(
        r#"{{ "camera": {{ "eye": [0, 0.5, 0], "target": [0, -1, 0.001], "fov_deg": 30, "width": {res}, "height": {res} }},
  "render": {{ "spp": {spp}, "tile_size": 8, "integrator": {{ "ao": {{ "distance": {distance} }} }} }},
  "materials": {{ "w": {{ "diffuse": {{ "albedo": [0.5, 0.5, 0.5] }} }} }},
  "objects": [ {{ "shape": {{ "box": {{}} }}, "material": "w", "transform": {{ "scale": [-100, 1, 100] }} }} ],
  "lights": [ {{ "point": {{ "position": [0, 0.5, 0], "intensity": [1, 1, 1] }} }} ] }}"#
    )
}

fn register() {
    assert!(registry::register(&AO));
}

#[test]
fn ao_parses_checks_and_matches_its_closed_form() {
    register();
    // Its parameters are typed: an unknown one is refused with its line and field.
    let bad = room(4.0, 8, 1).replace(r#""distance": 4"#, "\"distanse\": 4");
    let e = photonfarm_core::scene::parse(&bad, "room.json").unwrap_err();
    assert_eq!(e.line, Some(2), "{e}");
    assert!(e.to_string().contains("distanse"), "{e}");
    // Its check names the field.
    let d = photonfarm_core::scene::parse(&room(-1.0, 8, 1), "room.json").unwrap();
    let s = photonfarm_core::scene::build(
        &d,
        "room.json",
        &photonfarm_core::scene::DirAssets(".".into()),
    )
    .unwrap();
    let e = RenderSettings::from_desc(&d.render, &s, "room.json").unwrap_err();
    assert_eq!(e.field, "render.integrator.ao.distance", "{e}");

    for (distance, expect) in [(4.0f32, 0.25f64), (8.0, 0.0625)] {
        let b = bundle_of(
            &photonfarm_core::scene::parse(&room(distance, 32, 16), "room.json").unwrap(),
        );
        let (_, _, px) = reference_render(&b);
        let n = px.len() as f64 * 16.0;
        let mean = px.iter().map(|p| p.x as f64).sum::<f64>() / px.len() as f64;
        let sigma = (expect * (1.0 - expect) / n).sqrt();
        assert!(
            (mean - expect).abs() < 4.0 * sigma,
            "D = {distance}: AO {mean:.4}, expected (h/D)² = {expect} ± {sigma:.4}"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn ao_renders_on_a_two_worker_farm_as_locally() {
    register();
    let desc = photonfarm_core::scene::parse(&room(4.0, 32, 4), "room.json").unwrap();
    let b = bundle_of(&desc);
    let expect = reference_render(&b);
    let dir = temp_dir("toy-ao");
    let farm = LocalFarm::start(2, 1, Some("secret".into()), &dir)
        .await
        .unwrap();
    let mut c = client::connect(&farm.coordinator.addr.to_string(), Some("secret"))
        .await
        .unwrap();
    let job = client::submit(&mut c, &b, 0).await.unwrap();
    assert_eq!(job.state, "queued", "{}", job.error);
    let end = tokio::time::timeout(
        Duration::from_secs(120),
        client::wait(&mut c, &job.id, |_| {}),
    )
    .await
    .unwrap()
    .unwrap();
    assert_eq!(end.state, "done", "{}", end.error);
    assert_eq!(end.integrator, "ao");
    let exr = client::fetch(&mut c, &job.id, "exr").await.unwrap();
    assert_eq!(
        decode_exr(&exr, &dir),
        expect,
        "the farm's image differs from the local one"
    );
    farm.stop().await;
}
