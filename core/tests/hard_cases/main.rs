//! Hard cases stay numerically stable: `cargo test hard_cases` runs exactly this suite.
//! Every case builds a small scene or input in code and asserts no panic, every pixel
//! finite and non-negative, no sample rejected by the film, and where there is one,
//! agreement with an analytic value or the same scene in a benign configuration.
//! docs/TESTING.md lists the cases.

#[path = "../common/mod.rs"]
mod common;

mod hard_cases {
    use super::common::*;
    use glam::Vec3;
    use photonfarm_core::film::TileStats;
    use photonfarm_core::geometry::Ray;
    use photonfarm_core::image_io::{mean, rmse, rmse_clamped};
    use photonfarm_core::math::sample_uniform_sphere;
    use photonfarm_core::photon::kdtree::KdTree;
    use photonfarm_core::photon::record::Photon;
    use photonfarm_core::photon::{shoot_maps, PhotonMaps, PhotonSettings};
    use photonfarm_core::rng::{Domain, Rng};
    use photonfarm_core::scene::format::SceneDesc;
    use photonfarm_core::scene::{parse, Scene};
    use photonfarm_core::Rgb;
    use std::f32::consts::PI;

    struct Out {
        px: Vec<Rgb>,
        stats: TileStats,
        maps: Option<PhotonMaps>,
    }

    fn desc(src: &str) -> SceneDesc {
        parse(src, "hard-case").unwrap_or_else(|e| panic!("{e}"))
    }

    /// Renders through the pipeline, with photon maps (as the analysis decides) or direct
    /// light only, and checks the film's guarantees.
    fn run(d: &SceneDesc, photons: bool) -> Out {
        let d = if photons { d.clone() } else { direct_only(d) };
        let (out, mut prepared, _) = render_pipeline(&d, d.render.spp);
        let px = out.film.pixels();
        assert!(
            px.iter().all(|p| p.is_finite() && p.min_element() >= 0.0),
            "non-finite or negative pixel"
        );
        assert_eq!(out.stats.rejected_samples, 0, "the film rejected samples");
        // The same scene by every other integrator: the film's guarantees hold for each.
        use photonfarm_core::scene::format::IntegratorDesc;
        for (name, integrator) in [
            ("pt", IntegratorDesc::named("pt").unwrap()),
            ("lt", IntegratorDesc::named("lt").unwrap()),
            (
                "ppm",
                IntegratorDesc::new(
                    "ppm",
                    &photonfarm_core::scene::format::PpmDesc {
                        photons: 2000,
                        ..Default::default()
                    },
                ),
            ),
            ("bpt", IntegratorDesc::named("bpt").unwrap()),
            ("bpm", IntegratorDesc::named("bpm").unwrap()),
            ("vcm", IntegratorDesc::named("vcm").unwrap()),
        ] {
            let mut other = d.clone();
            other.render.integrator = integrator;
            let (o, prepared, report) = render_pipeline(&other, other.render.spp);
            assert!(
                o.film
                    .pixels()
                    .iter()
                    .all(|p| p.is_finite() && p.min_element() >= 0.0),
                "{name}: non-finite or negative pixel"
            );
            assert_eq!(
                o.stats.rejected_samples, 0,
                "{name}: the film rejected samples"
            );
            if let Some(v) = report.get::<photonfarm_core::integrators::vcm::VcmReport>() {
                assert_eq!(
                    v.rejected, 0,
                    "{name}: rejected light-tracing contributions"
                );
                assert!(
                    prepared.add_light_image(&mut photonfarm_core::film::Film::new(
                        other.camera.width,
                        other.camera.height
                    ))
                );
            }
            if let Some(lt) = report.get::<photonfarm_core::integrators::lt::LtReport>() {
                assert_eq!(lt.rejected, 0, "lt: rejected light-path contributions");
                assert!(
                    prepared.add_light_image(&mut photonfarm_core::film::Film::new(
                        other.camera.width,
                        other.camera.height
                    ))
                );
            }
        }
        let Some(data) = prepared.data_as_mut::<photonfarm_core::integrators::pm::PmData>() else {
            panic!("not pm data")
        };
        Out {
            px,
            stats: out.stats,
            maps: data.maps.take(),
        }
    }

    fn small_cornell(res: u32) -> SceneDesc {
        let mut d = bundled("cornell-spheres.json", res);
        d.render.spp = 4;
        pm(&mut d).photons = 20_000;
        pm(&mut d).caustic_photons = 10_000;
        pm(&mut d).gather_rays = 4;
        d
    }

    fn max_mean(px: &[Rgb]) -> f64 {
        mean(px).max_element()
    }

    fn assert_same_image(base: &[Rgb], other: &[Rgb], rel: f64, what: &str) {
        let e = rmse(base, other);
        let m = max_mean(base);
        eprintln!("{what}: rmse {e:.6} (mean {m:.4})");
        assert!(e <= rel * m, "{what}: rmse {e:.5} > {rel} × mean {m:.4}");
    }

    mod degenerate_geometry;
    mod estimators;
    mod geometry;
    mod lights;
    mod materials;
    mod photons_and_camera;
    mod settings;
    #[allow(unused_imports)]
    use degenerate_geometry::*;
    #[allow(unused_imports)]
    use estimators::*;
    #[allow(unused_imports)]
    use geometry::*;
    #[allow(unused_imports)]
    use lights::*;
    #[allow(unused_imports)]
    use materials::*;
    #[allow(unused_imports)]
    use photons_and_camera::*;
    #[allow(unused_imports)]
    use settings::*;
}
