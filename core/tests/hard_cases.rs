//! Hard cases stay numerically stable: `cargo test hard_cases` runs exactly this suite.
//! Every case builds a small scene or input in code and asserts no panic, every pixel
//! finite and non-negative, no sample rejected by the film, and where there is one,
//! agreement with an analytic value or the same scene in a benign configuration.
//! docs/TESTING.md lists the cases.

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

    // ---- Scale ----

    fn scale_case(s: f32, t: Vec3, rel: f64) {
        let base = small_cornell(24);
        let reference = run(&base, true).px;
        let moved = run(&base.scaled(s, t), true).px;
        assert_same_image(
            &reference,
            &moved,
            rel,
            &format!("scale {s}, translate {t}"),
        );
    }

    #[test]
    fn scale_1e_minus_4() {
        scale_case(1e-4, Vec3::ZERO, 0.02);
    }

    #[test]
    fn scale_1e4() {
        scale_case(1e4, Vec3::ZERO, 0.02);
    }

    #[test]
    fn translated_1e5_from_origin() {
        // Camera-relative rendering keeps full precision: the image is the same to rounding.
        scale_case(1.0, Vec3::new(1e5, 0.0, 0.0), 1e-3);
    }

    /// A closed one-sided room lit only from outside: nothing may leak in at its junctions.
    fn sealed_room(scale: f32) -> SceneDesc {
        let mut d = desc(
            r#"{
          "camera": { "eye": [0, 0, 0.8], "target": [0, 0, 0], "fov_deg": 100, "width": 16, "height": 16 },
          "render": { "spp": 4, "integrator": { "pm": { "photons": 20000, "caustic_photons": 0, "gather_rays": 4 } } },
          "materials": { "w": { "diffuse": { "albedo": [0.8, 0.8, 0.8] } } },
          "objects": [ { "shape": { "box": {} }, "material": "w", "transform": { "scale": [-1, 1, 1] } },
                       { "shape": { "quad": { "corners": [[-0.5, 1.5, -0.5], [0.5, 1.5, -0.5], [0.5, 1.5, 0.5], [-0.5, 1.5, 0.5]] } },
                         "material": "w", "emission": [50, 50, 50], "two_sided": true } ],
          "lights": [ { "point": { "position": [0, 0, 1.0001], "intensity": [100, 100, 100] } } ]
        }"#,
        );
        if scale != 1.0 {
            d = d.scaled(scale, Vec3::ZERO);
        }
        d
    }

    #[test]
    fn no_light_leaks_at_wall_junctions() {
        // The box is mirrored (scale -1 on x) so its faces wind inward: one-sided walls facing in.
        for s in [1e-4f32, 1.0, 1e4] {
            let out = run(&sealed_room(s), true);
            assert_eq!(
                max_mean(&out.px),
                0.0,
                "light leaked into the sealed room at scale {s}"
            );
            // Outside faces are back sides: no photon may land anywhere, inside least of all.
            assert!(
                out.maps.unwrap().global.is_empty(),
                "photons got into the sealed room at scale {s}"
            );
        }
    }

    // ---- Grazing ----

    #[test]
    fn grazing_light_and_camera() {
        // Point light and camera at 89.9° from the normal of a large plane.
        let theta = 89.9f32.to_radians();
        let (lx, lz) = (theta.sin() * 2.0, theta.cos() * 2.0);
        let src = format!(
            r#"{{
          "camera": {{ "eye": [-{lx}, 0, {lz}], "target": [0, 0, 0], "up": [0, 0, 1], "fov_deg": 0.01, "width": 2, "height": 2 }},
          "render": {{ "spp": 8, "max_depth": 1 }},
          "materials": {{ "g": {{ "diffuse": {{ "albedo": [0.5, 0.5, 0.5] }} }} }},
          "objects": [ {{ "shape": {{ "quad": {{ "corners": [[-100, -100, 0], [100, -100, 0], [100, 100, 0], [-100, 100, 0]] }} }}, "material": "g" }} ],
          "lights": [ {{ "point": {{ "position": [{lx}, 0, {lz}], "intensity": [1000, 1000, 1000] }} }} ]
        }}"#
        );
        let out = run(&desc(&src), false);
        // L = ρ/π · I cos θ / d²
        let expect = 0.5 / PI * 1000.0 * theta.cos() / 4.0;
        let got = mean(&out.px).x as f32;
        assert!(
            (got - expect).abs() < 0.02 * expect,
            "grazing: {got} vs {expect}"
        );
    }

    #[test]
    fn rays_along_edges_and_through_vertices_hit_closed_mesh() {
        let d = desc(
            r#"{
          "camera": { "eye": [0, 0, 5], "target": [0, 0, 0], "fov_deg": 30, "width": 1, "height": 1 },
          "materials": { "w": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } } },
          "objects": [ { "shape": { "box": {} }, "material": "w", "transform": { "rotate": { "axis": [1, 1, 0], "angle_deg": 33 } } } ]
        }"#,
        );
        let s = scene(&d);
        // Rays through the shared diagonal of each face's two triangles, and through points a hair
        // inside the box's corners and edges (exactly on the silhouette a miss would be legitimate).
        let mut centre = Vec3::ZERO;
        for prim in &s.bvh.prims {
            if let photonfarm_core::geometry::Shape::Triangle { p, .. } = prim.shape {
                centre += (p[0] + p[1] + p[2]) / (3.0 * s.bvh.prims.len() as f32);
            }
        }
        let mut rng = Rng::new(1, Domain::Test, 0, 0);
        let mut shot = 0;
        for prim in &s.bvh.prims {
            let photonfarm_core::geometry::Shape::Triangle { p, .. } = prim.shape else {
                continue;
            };
            let inward = |v: Vec3| v + (centre - v) * 1e-5;
            let mut targets = vec![inward(p[0]), inward(p[1]), inward(p[2])];
            // A square face's two triangles share its diagonal, each triangle's longest edge.
            let edges = [(p[0], p[1]), (p[1], p[2]), (p[2], p[0])];
            let (a, b) = edges
                .into_iter()
                .max_by(|x, y| (x.0 - x.1).length().total_cmp(&(y.0 - y.1).length()))
                .unwrap();
            for k in 1..10 {
                targets.push(a.lerp(b, k as f32 / 10.0));
            }
            for target in targets {
                for _ in 0..20 {
                    let dir = sample_uniform_sphere(rng.vec2());
                    let ray = Ray::new(target - dir * 4.0, dir);
                    assert!(
                        s.intersect(&ray).is_some(),
                        "ray toward {target} from {} slipped through",
                        ray.o
                    );
                    shot += 1;
                }
            }
        }
        assert_eq!(shot, 12 * 12 * 20);

        // A disk is a fan of triangles around one shared vertex: rays through that vertex and
        // along the shared spokes hit.
        let d = desc(
            r#"{
          "camera": { "eye": [0, 0, 5], "target": [0, 0, 0], "fov_deg": 30, "width": 1, "height": 1 },
          "materials": { "w": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } } },
          "objects": [ { "shape": { "disk": { "center": [0.3, 0.1, 0], "normal": [0.2, 0.3, 1], "radius": 1, "segments": 32 } }, "material": "w" } ]
        }"#,
        );
        let s = scene(&d);
        let photonfarm_core::geometry::Shape::Triangle { p, .. } = s.bvh.prims[0].shape else {
            unreachable!()
        };
        let hub = p[0];
        for prim in &s.bvh.prims {
            let photonfarm_core::geometry::Shape::Triangle { p, .. } = prim.shape else {
                continue;
            };
            for k in 0..10 {
                let target = hub.lerp(p[1], k as f32 / 10.0);
                for _ in 0..20 {
                    let dir = sample_uniform_sphere(rng.vec2());
                    let ray = Ray::new(target - dir * 4.0, dir);
                    assert!(
                        s.intersect(&ray).is_some(),
                        "ray toward spoke point {target} along {dir:?} slipped through"
                    );
                }
            }
        }
    }

    // ---- Degenerate geometry ----

    #[test]
    fn degenerate_triangles_render_cleanly() {
        let d = desc(
            r#"{
          "camera": { "eye": [0, 0, 3], "target": [0, 0, 0], "fov_deg": 50, "width": 12, "height": 12 },
          "render": { "spp": 4, "integrator": { "pm": { "photons": 5000, "caustic_photons": 0, "gather_rays": 2 } } },
          "materials": { "w": { "diffuse": { "albedo": [0.7, 0.7, 0.7] } } },
          "objects": [
            { "shape": { "triangle": { "vertices": [[0, 0, 0], [1, 1, 0], [2, 2, 0]] } }, "material": "w" },
            { "shape": { "triangle": { "vertices": [[0, 0, 0], [0, 0, 0], [0, 0, 0]] } }, "material": "w" },
            { "shape": { "triangle": { "vertices": [[-1, -1, 0], [1, -1, 0], [0, -0.999999, 0]] } }, "material": "w" },
            { "shape": { "quad": { "corners": [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]] } }, "material": "w" },
            { "shape": { "quad": { "corners": [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]] } }, "material": "w" }
          ],
          "lights": [ { "point": { "position": [0, 0, 2], "intensity": [5, 5, 5] } } ]
        }"#,
        );
        let s = scene(&d);
        // The zero-area triangles are dropped at load; the sliver and the duplicates stay.
        assert_eq!(s.bvh.prims.len(), 1 + 2 + 2);
        let out = run(&d, true);
        assert!(max_mean(&out.px) > 0.0);
    }

    #[test]
    fn nan_and_huge_mesh_coordinates_are_rejected() {
        let dir = std::env::temp_dir().join(format!("pf-hard-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (name, v) in [("nan.obj", "nan"), ("inf.obj", "inf"), ("huge.obj", "1e30")] {
            std::fs::write(
                dir.join(name),
                format!("v 0 0 0\nv {v} 0 0\nv 0 1 0\nf 1 2 3\n"),
            )
            .unwrap();
            let src = format!(
                r#"{{ "camera": {{ "eye": [0, 0, 3], "target": [0, 0, 0], "fov_deg": 50, "width": 4, "height": 4 }},
                   "materials": {{ "w": {{ "diffuse": {{ "albedo": [0.5, 0.5, 0.5] }} }} }},
                   "objects": [ {{ "shape": {{ "mesh": {{ "file": "{name}" }} }}, "material": "w" }} ] }}"#
            );
            let path = dir.join("s.json");
            std::fs::write(&path, src).unwrap();
            let e = Scene::load(&path)
                .err()
                .unwrap_or_else(|| panic!("{name} must be rejected"));
            assert_eq!(e.field, "objects[0].shape.mesh.file", "{e}");
            assert!(e.message.contains(name), "{e}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn inverted_normals_are_black_unless_two_sided() {
        let src = |two_sided: bool| {
            format!(
                r#"{{ "camera": {{ "eye": [0, 0, 3], "target": [0, 0, 0], "fov_deg": 0.5, "width": 4, "height": 4 }},
                   "render": {{ "spp": 2, "max_depth": 1 }},
                   "materials": {{ "w": {{ "diffuse": {{ "albedo": [0.5, 0.5, 0.5] }} }} }},
                   "objects": [ {{ "shape": {{ "quad": {{ "corners": [[-1, -1, 0], [-1, 1, 0], [1, 1, 0], [1, -1, 0]] }} }},
                                  "material": "w", "two_sided": {two_sided} }} ],
                   "lights": [ {{ "point": {{ "position": [0, 0, 2], "intensity": [4, 4, 4] }} }} ] }}"#
            )
        };
        let one = run(&desc(&src(false)), false);
        assert_eq!(
            max_mean(&one.px),
            0.0,
            "back of a one-sided surface must be black"
        );
        let two = run(&desc(&src(true)), false);
        let expect = 0.5 / PI * 4.0 / 4.0;
        assert!(
            (mean(&two.px).x as f32 - expect).abs() < 1e-3,
            "two-sided: {}",
            mean(&two.px)
        );
    }

    #[test]
    fn open_mesh_renders_from_inside_and_outside() {
        // A floor and one wall, both two-sided, open everywhere else; a point light above.
        let mut d = desc(
            r#"{
          "camera": { "eye": [0, 3, 0.0001], "target": [0, -1, 0], "fov_deg": 0.5, "width": 4, "height": 4 },
          "render": { "spp": 16, "integrator": { "pm": { "photons": 10000, "caustic_photons": 0, "gather_rays": 4 } } },
          "materials": { "w": { "diffuse": { "albedo": [0.7, 0.7, 0.7] } } },
          "objects": [
            { "shape": { "quad": { "corners": [[-1, -1, -1], [1, -1, -1], [1, -1, 1], [-1, -1, 1]] } }, "material": "w", "two_sided": true },
            { "shape": { "quad": { "corners": [[-1, -1, -1], [-1, 1, -1], [1, 1, -1], [1, -1, -1]] } }, "material": "w", "two_sided": true }
          ],
          "lights": [ { "point": { "position": [0, 2, 0], "intensity": [5, 5, 5] } } ]
        }"#,
        );
        d.render.max_depth = 1;
        // Inside: the floor under the light has L = ρ/π · I / h² (h = 3); the 0.5° view varies
        // cos³ by < 1e-4, and a point light has no sampling noise.
        let inside = mean(&run(&d, false).px).x;
        let expect = 0.7 / std::f64::consts::PI * 5.0 / 9.0;
        assert!(
            (inside - expect).abs() < 1e-3 * expect,
            "{inside} vs {expect}"
        );
        // Outside, under the floor: its two-sided back faces away from the light and must
        // stay black (the shadow ray crosses the floor itself).
        d.camera.eye = Vec3::new(0.0, -3.0, 0.0001);
        assert_eq!(mean(&run(&d, false).px).max_element(), 0.0);
        // Photons land on the two quads only, and on both.
        d.render.max_depth = 8;
        let maps = run(&d, true).maps.unwrap();
        let origin = scene(&d).world_origin.as_vec3();
        let (mut floor, mut wall) = (0, 0);
        for p in &maps.global.photons {
            let q = p.position() + origin;
            if (q.y + 1.0).abs() < 1e-4 {
                floor += 1;
            } else if (q.z + 1.0).abs() < 1e-4 {
                wall += 1;
            } else {
                panic!("photon off the mesh at {q}");
            }
        }
        assert!(floor > 0 && wall > 0, "floor {floor}, wall {wall}");
    }

    // ---- Lights ----

    #[test]
    fn light_inside_closed_glass_sphere() {
        let mut d = small_cornell(16);
        d.objects
            .retain(|o| o.name.as_deref() != Some("light") && o.material != "glass");
        d.objects.push(
            serde_json::from_str(r#"{ "shape": { "sphere": { "center": [0, 0, 0], "radius": 0.3 } }, "material": "glass" }"#)
                .unwrap(),
        );
        d.lights.push(
            serde_json::from_str(
                r#"{ "point": { "position": [0, 0, 0], "intensity": [2, 2, 2] } }"#,
            )
            .unwrap(),
        );
        let out = run(&d, true);
        let maps = out.maps.unwrap();
        // Every photon leaves through the glass: all light reaching diffuse surfaces first is caustic.
        assert!(
            maps.caustic.len() > 1000,
            "caustic photons: {}",
            maps.caustic.len()
        );
        assert!(max_mean(&out.px) > 0.0);
    }

    fn room_with(light: &str, extra: &str) -> SceneDesc {
        desc(&format!(
            r#"{{
          "camera": {{ "eye": [0, 0, 0.9], "target": [0, 0, 0], "fov_deg": 90, "width": 12, "height": 12 }},
          "render": {{ "spp": 4, "integrator": {{ "pm": {{ "photons": 10000, "caustic_photons": 0, "gather_rays": 4 }} }} }},
          "materials": {{ "w": {{ "diffuse": {{ "albedo": [0.6, 0.6, 0.6] }} }}, "black": {{ "diffuse": {{ "albedo": [0, 0, 0] }} }} }},
          "objects": [ {{ "shape": {{ "box": {{}} }}, "material": "w", "transform": {{ "scale": [-1, 1, 1] }} }} {extra} ],
          "lights": [ {light} ]
        }}"#
        ))
    }

    /// Looks straight down at the floor's centre (0, −1, 0) with a 0.5° view, direct light only.
    fn look_at_floor_centre(d: &mut SceneDesc, spp: u32) {
        d.render.max_depth = 1;
        d.render.spp = spp;
        d.camera.eye = Vec3::new(0.0, 0.0, 0.0);
        d.camera.target = Vec3::new(0.0, -1.0, 0.0);
        d.camera.up = Vec3::Z;
        d.camera.fov_deg = 0.5;
        d.camera.width = 4;
        d.camera.height = 4;
    }

    #[test]
    fn light_touching_a_wall() {
        // A 0.4 × 0.4 two-sided emitter 1e-7 below the ceiling.
        let extra = r#", { "shape": { "quad": { "corners": [[-0.2, 0.9999999, -0.2], [0.2, 0.9999999, -0.2], [0.2, 0.9999999, 0.2], [-0.2, 0.9999999, 0.2]] } },
                          "material": "black", "emission": [10, 10, 10], "two_sided": true }"#;
        let mut d = room_with("", extra).clone_without_lights();
        let out = run(&d, true);
        assert!(max_mean(&out.px) > 0.0);
        // The floor below it (h = 2) gets E = π L F, with F the form factor of four 0.2 × 0.2
        // corner rectangles: F = 4/(2π) · 2 X/√(1+X²) atan(X/√(1+X²)), X = 0.1.
        look_at_floor_centre(&mut d, 256);
        let x = 0.1f64;
        let r = (1.0 + x * x).sqrt();
        let f = 4.0 / (2.0 * std::f64::consts::PI) * 2.0 * x / r * (x / r).atan();
        let expect = 0.6 / std::f64::consts::PI * std::f64::consts::PI * 10.0 * f;
        let got = mean(&run(&d, false).px).x;
        // Area sampling of a small square 2 away: cos²/d² varies by < 6% over it, so 4096
        // samples leave < 0.1% noise; the 1e-7 gap to the ceiling must not lose light.
        assert!((got - expect).abs() < 5e-3 * expect, "{got} vs {expect}");
    }

    #[test]
    fn point_light_exactly_on_a_surface() {
        // On the one-sided ceiling: photons leaving upward meet its back and die, so exactly
        // half the power Φ = 4πI enters, and a closed room of albedo ρ stores Φ/2 · 1/(1 − ρ).
        let mut d = room_with(
            r#"{ "point": { "position": [0, 1, 0], "intensity": [3, 3, 3] } }"#,
            "",
        );
        pm(&mut d).photons = 40_000;
        let out = run(&d, true);
        let maps = out.maps.unwrap();
        let stored: f64 = maps.global.photons.iter().map(|p| p.flux().x as f64).sum();
        let rho = 0.6f64;
        let expect = 4.0 * std::f64::consts::PI * 3.0 / 2.0 / (1.0 - rho);
        // Per emitted path the stores are B·K: B ~ Bernoulli(1/2) (enters), K geometric with
        // mean 1/(1−ρ) and variance ρ/(1−ρ)², so the relative variance per path is 1 + 2ρ and
        // N ≈ stored · 2(1−ρ) paths were emitted: 4σ = 4 √((1 + 2ρ)/N) ≈ 3.3% here; a light
        // whose whole power entered would be off by 100%.
        let paths = maps.global.photons.len() as f64 * 2.0 * (1.0 - rho);
        let tol = 4.0 * ((1.0 + 2.0 * rho) / paths).sqrt();
        assert!(
            (stored / expect - 1.0).abs() < tol,
            "stored {stored} vs {expect} (tol {tol:.4})"
        );
        // The floor straight below: L = ρ/π · I / h², h = 2.
        look_at_floor_centre(&mut d, 16);
        let got = mean(&run(&d, false).px).x;
        let expect = rho / std::f64::consts::PI * 3.0 / 4.0;
        assert!((got - expect).abs() < 1e-3 * expect, "{got} vs {expect}");
    }

    #[test]
    fn zero_power_light_renders_black_without_hanging() {
        let out = run(
            &room_with(
                r#"{ "point": { "position": [0, 0, 0], "intensity": [0, 0, 0] } }"#,
                "",
            ),
            true,
        );
        assert_eq!(max_mean(&out.px), 0.0);
        // No light has power: the analysis turns every photon pass off.
        assert!(out.maps.is_none());
    }

    #[test]
    fn light_power_ratio_of_1e9() {
        let both = r#"{ "point": { "position": [0, 0.5, 0], "intensity": [1e4, 1e4, 1e4] } },
                      { "point": { "position": [0.5, 0, 0], "intensity": [1e-5, 1e-5, 1e-5] } }"#;
        let strong = r#"{ "point": { "position": [0, 0.5, 0], "intensity": [1e4, 1e4, 1e4] } }"#;
        let a = run(&room_with(both, ""), true);
        let b = run(&room_with(strong, ""), true);
        // The weak light is invisible next to the strong one; the image must not be disturbed.
        let m = max_mean(&b.px);
        assert!(m > 0.0);
        assert!(
            (max_mean(&a.px) - m).abs() < 0.05 * m,
            "{} vs {m}",
            max_mean(&a.px)
        );
    }

    #[test]
    fn tiny_area_light_of_huge_radiance_matches_point_light() {
        // A 1e-3 × 1e-3 two-sided quad (1e-6 of a wall) emitting L has Φ = 2πAL; a point light
        // of equal power has I = Φ/(4π). Direct light on the floor agrees at this distance.
        let side = 1e-3f32;
        let l = 1e6f32;
        let phi = 2.0 * PI * side * side * l;
        let i = phi / (4.0 * PI);
        let h = side / 2.0;
        let quad = format!(
            r#", {{ "shape": {{ "quad": {{ "corners": [[-{h}, 0.5, -{h}], [{h}, 0.5, -{h}], [{h}, 0.5, {h}], [-{h}, 0.5, {h}]] }} }},
                  "material": "black", "emission": [{l}, {l}, {l}], "two_sided": true }}"#
        );
        let mut a = room_with("", &quad).clone_without_lights();
        let mut b = room_with(
            &format!(
                r#"{{ "point": {{ "position": [0, 0.5, 0], "intensity": [{i}, {i}, {i}] }} }}"#
            ),
            "",
        );
        // Look straight down at the floor point below the light: there the quad's intensity per
        // side is L·A (cos θ = 1) = Φ/(2π), twice the point light's Φ/(4π), so the floor is exactly
        // twice as bright (to within the quad's 1e-3 extent and the sample noise).
        for d in [&mut a, &mut b] {
            d.render.max_depth = 1;
            d.render.spp = 16;
            d.camera.eye = Vec3::new(0.0, 0.3, 0.0);
            d.camera.target = Vec3::new(0.0, -1.0, 0.0);
            d.camera.up = Vec3::Z;
            d.camera.fov_deg = 0.5;
        }
        let (ma, mb) = (max_mean(&run(&a, false).px), max_mean(&run(&b, false).px));
        assert!(mb > 0.0);
        assert!(
            (ma / mb - 2.0).abs() < 0.02,
            "tiny area light {ma} vs point light {mb}: ratio {}",
            ma / mb
        );
    }

    // ---- Materials ----

    fn sphere_room(material: &str) -> SceneDesc {
        let mut d = small_cornell(16);
        d.materials
            .insert("test".into(), serde_json::from_str(material).unwrap());
        for o in &mut d.objects {
            if o.material == "glass" || o.material == "mirror" {
                o.material = "test".into();
            }
        }
        d
    }

    #[test]
    fn ior_1_glass_is_invisible() {
        // Index-1 glass bends nothing; the shadow its shadow rays still cast (they stop at any
        // primitive) is filled by the caustic map, whose photons pass straight through.
        let mut glass = sphere_room(r#"{ "dielectric": { "ior": 1.0 } }"#);
        let mut empty = small_cornell(16);
        empty
            .objects
            .retain(|o| o.material != "glass" && o.material != "mirror");
        glass.render.spp = 256;
        empty.render.spp = 256;
        let reseed = |d: &SceneDesc| {
            let mut d = d.clone();
            d.render.seed = 1;
            d
        };
        // Clamped to [0, 1]: the light's own edge pixels (radiance ≫ 1) would dominate.
        let (g0, g1) = (run(&glass, true).px, run(&reseed(&glass), true).px);
        let (e0, e1) = (run(&empty, true).px, run(&reseed(&empty), true).px);
        // Seed-to-seed RMSE is √2 σ of one image; if glass is invisible, glass − empty has
        // variance σ_g² + σ_e² at most (less where they share random numbers). The RMSE of
        // 768 values is itself uncertain by ~2.5%: 1.2 leaves 4σ of that and the caustic
        // estimate's blur at the shadow's edge.
        let (ng, ne) = (rmse_clamped(&g0, &g1), rmse_clamped(&e0, &e1));
        let bound = 1.2 * ((ng * ng + ne * ne) / 2.0).sqrt();
        let e = rmse_clamped(&g0, &e0);
        let shadowed = rmse_clamped(&run(&glass, false).px, &run(&empty, false).px);
        eprintln!("ior 1: rmse {e:.5}, bound {bound:.5}, without the caustic map {shadowed:.5}");
        assert!(e < bound, "ior 1: rmse {e:.5} > {bound:.5}");
        assert!(
            shadowed > 2.0 * bound,
            "the shadow must show without the caustic map"
        );
    }

    #[test]
    fn ior_3_glass() {
        let out = run(&sphere_room(r#"{ "dielectric": { "ior": 3.0 } }"#), true);
        assert!(!out.maps.unwrap().caustic.is_empty());
    }

    #[test]
    fn total_internal_reflection_loop_terminates() {
        // A point light inside a glass slab: most photons are trapped by TIR and must still end.
        let d = room_with(
            r#"{ "point": { "position": [0, -0.5, 0], "intensity": [1, 1, 1] } }"#,
            r#", { "shape": { "box": { "min": [-0.8, -0.55, -0.8], "max": [0.8, -0.45, 0.8] } }, "material": "glass" }"#,
        );
        let mut d = d;
        d.materials.insert(
            "glass".into(),
            serde_json::from_str(r#"{ "dielectric": { "ior": 2.4 } }"#).unwrap(),
        );
        pm(&mut d).caustic_photons = 5000;
        let t = std::time::Instant::now();
        let out = run(&d, true);
        assert!(t.elapsed().as_secs() < 60);
        assert!(!out.maps.unwrap().caustic.is_empty());
    }

    /// A sphere of `material` (radius 0.3) inside a uniform two-sided emitter of radiance 1 and
    /// albedo 0, seen head-on through a 0.5° view: the image is the directional albedo a(n).
    fn furnace_sphere(material: &str, spp: u32) -> SceneDesc {
        desc(&format!(
            r#"{{
          "camera": {{ "eye": [0, 0, 1.5], "target": [0, 0, 0], "fov_deg": 0.5, "width": 4, "height": 4 }},
          "render": {{ "spp": {spp}, "integrator": {{ "pm": {{ "photons": 2000, "caustic_photons": 2000, "gather_rays": 2 }} }} }},
          "materials": {{ "m": {material}, "black": {{ "diffuse": {{ "albedo": [0, 0, 0] }} }} }},
          "objects": [ {{ "shape": {{ "sphere": {{ "radius": 0.3 }} }}, "material": "m" }},
                       {{ "shape": {{ "sphere": {{ "radius": 3 }} }}, "material": "black", "emission": [1, 1, 1], "two_sided": true }} ]
        }}"#
        ))
    }

    /// ∫ f(n, wi) cos θi dωi by stratified quadrature over the hemisphere.
    fn directional_albedo(f: impl Fn(Vec3) -> f32) -> f64 {
        let k = 1500;
        let mut sum = 0.0f64;
        for i in 0..k {
            for j in 0..k {
                let u = glam::Vec2::new((i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32);
                let wi = sample_uniform_sphere(u);
                if wi.z > 0.0 {
                    sum += (f(wi) * wi.z) as f64;
                }
            }
        }
        sum * 4.0 * PI as f64 / (k * k) as f64
    }

    #[test]
    fn glossy_roughness_0_and_1() {
        use photonfarm_core::materials::{
            fresnel_dielectric, Conductor, Material, Plastic, TransportMode,
        };
        let n = Vec3::Z;
        let plastic = |alpha: f32| {
            Material::Plastic(Plastic {
                diffuse: Rgb::splat(0.5),
                specular: Rgb::ONE,
                ior: 1.5,
                alpha,
            })
        };
        // Roughness 0 is clamped to α = 1e-3, a lobe too narrow for quadrature: its specular
        // albedo is F(1) · G ≈ F(1) (G = 1 − O(α²)); the diffuse part is smooth.
        let f0 = ((1.5f64 - 1.0) / 2.5).powi(2);
        let plastic_diffuse = directional_albedo(|wi| {
            0.5 / PI * (1.0 - fresnel_dielectric(1.0, 1.5)) * (1.0 - fresnel_dielectric(wi.z, 1.5))
        });
        let cases = [
            (
                r#"{ "conductor": { "f0": [1, 1, 1], "roughness": 0 } }"#.to_string(),
                1.0,
            ),
            (
                r#"{ "conductor": { "f0": [1, 1, 1], "roughness": 1 } }"#.to_string(),
                directional_albedo(|wi| {
                    Material::Conductor(Conductor {
                        f0: Rgb::ONE,
                        alpha: 1.0,
                    })
                    .eval(n, wi, TransportMode::Radiance)
                    .x
                }),
            ),
            (
                r#"{ "plastic": { "diffuse": [0.5, 0.5, 0.5], "roughness": 0 } }"#.to_string(),
                f0 + plastic_diffuse,
            ),
            (
                r#"{ "plastic": { "diffuse": [0.5, 0.5, 0.5], "roughness": 1 } }"#.to_string(),
                directional_albedo(|wi| plastic(1.0).eval(n, wi, TransportMode::Radiance).x),
            ),
        ];
        for (m, expect) in cases {
            let out = run(&furnace_sphere(&m, 256), true);
            let px: Vec<f64> = out.px.iter().map(|p| p.x as f64).collect();
            let got = px.iter().sum::<f64>() / px.len() as f64;
            // 4σ of the mean of 16 pixels, from their spread, plus 1e-3 for the quadrature and
            // the O(α²) of the clamped lobe.
            let var = px.iter().map(|v| (v - got).powi(2)).sum::<f64>() / (px.len() - 1) as f64;
            let tol = 4.0 * (var / px.len() as f64).sqrt() + 1e-3;
            assert!(
                (got - expect).abs() < tol,
                "{m}: {got} vs {expect} (tol {tol:.4})"
            );
        }
    }

    #[test]
    fn albedo_1_furnace_does_not_blow_up() {
        // Closed white room, albedo 1: Russian roulette never ends a path, the bounce cap does;
        // every stored photon still carries exactly Φ / emitted (no flux growth along a path).
        let mut d = room_with(
            r#"{ "point": { "position": [0, 0, 0], "intensity": [1, 1, 1] } }"#,
            "",
        );
        d.materials.insert(
            "w".into(),
            serde_json::from_str(r#"{ "diffuse": { "albedo": [1, 1, 1] } }"#).unwrap(),
        );
        pm(&mut d).photons = 20_000;
        let s = scene(&d);
        let ps = PhotonSettings::from_desc(&pm(&mut d), &s);
        let t = std::time::Instant::now();
        let pass = shoot_maps(&s, &ps, 0, d.render.max_depth);
        assert!(
            t.elapsed().as_secs() < 30,
            "photon pass did not terminate promptly"
        );
        // The budget is met with whole paths: at most one path (≤ 4096 bounces) over it.
        assert!(
            (20_000..20_000 + 4096).contains(&pass.global.len()),
            "{}",
            pass.global.len()
        );
        let expect = 4.0 * PI / pass.global_stats.emitted as f32;
        for p in &pass.global {
            assert!(
                (p.flux().x - expect).abs() <= expect / 128.0,
                "{} vs {expect}",
                p.flux().x
            );
        }
        let out = run(&d, true);
        assert!(max_mean(&out.px) > 0.0);
    }

    #[test]
    fn albedo_0_reflects_nothing() {
        let mut d = room_with(
            r#"{ "point": { "position": [0, 0, 0], "intensity": [1, 1, 1] } }"#,
            "",
        );
        d.materials.insert(
            "w".into(),
            serde_json::from_str(r#"{ "diffuse": { "albedo": [0, 0, 0] } }"#).unwrap(),
        );
        let out = run(&d, true);
        assert_eq!(max_mean(&out.px), 0.0);
    }

    // ---- Photon maps ----

    fn photons_at(points: &[Vec3], flux: f32) -> Vec<Photon> {
        points
            .iter()
            .map(|&p| Photon::new(p, Vec3::Y, Vec3::splat(flux), Vec3::Y).unwrap())
            .collect()
    }

    fn maps_of(global: Vec<Photon>, radius: f32) -> PhotonMaps {
        let ps = PhotonSettings {
            global_photons: 0,
            caustic_photons: 0,
            global_k: 50,
            caustic_k: 50,
            global_radius: radius,
            caustic_radius: radius,
            gather_rays: 4,
            precomputed_radiance: true,
            gather_specular_bounces: 2,
            caustic_projection: false,
            ic: Default::default(),
            choose_caustic_k: false,
            subsurface_points: 0,
            subsurface_error: 0.0,
        };
        PhotonMaps::build(global, Vec::new(), ps, 8)
    }

    #[test]
    fn all_photons_at_one_point() {
        let m = maps_of(photons_at(&[Vec3::ZERO; 1000], 0.5), 0.1);
        // k = 50 photons all at distance 0: r is 0, the estimate must be 0, not NaN or Inf.
        let e = m.irradiance(Vec3::ZERO, Vec3::Y);
        assert!(e.is_finite());
        let e = m.irradiance(Vec3::new(0.05, 0.0, 0.0), Vec3::Y);
        // 49: the 50th photon set the radius and is left out (k/(k−1) bias otherwise).
        let expect = 49.0 * 0.5 / (PI * 0.05 * 0.05);
        assert!((e.x - expect).abs() < 0.01 * expect, "{e} vs {expect}");
    }

    #[test]
    fn k_larger_than_map_and_one_photon_map() {
        let m = maps_of(photons_at(&[Vec3::ZERO, Vec3::X * 0.01], 1.0), 0.1);
        // Fewer than k photons: the radius is the max radius.
        let e = m.irradiance(Vec3::ZERO, Vec3::Y);
        let expect = 2.0 / (PI * 0.01);
        assert!((e.x - expect).abs() < 0.01 * expect, "{e} vs {expect}");
        let one = maps_of(photons_at(&[Vec3::ZERO], 1.0), 0.1);
        assert!((one.irradiance(Vec3::ZERO, Vec3::Y).x - 1.0 / (PI * 0.01)).abs() < 0.5);
    }

    #[test]
    fn empty_map_and_far_query() {
        let empty = maps_of(Vec::new(), 0.1);
        assert_eq!(empty.irradiance(Vec3::ZERO, Vec3::Y), Rgb::ZERO);
        let m = maps_of(photons_at(&[Vec3::ZERO], 1.0), 0.1);
        assert_eq!(m.irradiance(Vec3::splat(1e6), Vec3::Y), Rgb::ZERO);
    }

    #[test]
    fn flux_at_rgbe_limits() {
        for flux in [1e-30f32, 1e30] {
            let pts: Vec<Vec3> = (0..100)
                .map(|i| Vec3::new(i as f32 * 1e-3, 0.0, 0.0))
                .collect();
            let m = maps_of(photons_at(&pts, flux), 1.0);
            let e = m.irradiance(Vec3::ZERO, Vec3::Y);
            assert!(e.is_finite() && e.x > 0.0, "flux {flux}: {e}");
            let r = 49e-3f32; // the 50th nearest is at 49 mm
            let expect = 49.0 * flux / (PI * r * r); // the 50th sets r and is left out
            assert!(
                ((e.x - expect) / expect).abs() < 0.02,
                "flux {flux}: {e} vs {expect}"
            );
        }
    }

    #[test]
    fn zero_max_radius() {
        let m = maps_of(photons_at(&[Vec3::ZERO; 10], 1.0), 0.0);
        assert_eq!(m.irradiance(Vec3::ZERO, Vec3::Y), Rgb::ZERO);
        let tree = KdTree::build(photons_at(&[Vec3::ZERO; 10], 1.0));
        let mut out = Vec::new();
        tree.knn(Vec3::ZERO, 5, 0.0, &mut out);
        assert_eq!(
            out.len(),
            5,
            "photons exactly at the query are within radius 0"
        );
    }

    // ---- Camera ----

    #[test]
    fn camera_inside_an_object() {
        let mut d = small_cornell(12);
        d.camera.eye = Vec3::new(-0.42, -0.65, -0.35); // centre of the mirror sphere
        d.camera.target = Vec3::new(0.0, -0.65, -0.35);
        let out = run(&d, true);
        // From inside a reflector, every ray sees its black back side.
        assert_eq!(max_mean(&out.px), 0.0);
    }

    #[test]
    fn camera_inside_glass_sphere() {
        // At the centre of a glass sphere in a uniform emitter every ray meets the surface
        // head-on; reflections keep weight 1 and the way out multiplies radiance by η², so the
        // image is exactly η² (radiance L/η² is invariant), at zero variance.
        let mut d = furnace_sphere(r#"{ "dielectric": { "ior": 1.5 } }"#, 4);
        d.camera.eye = Vec3::ZERO;
        d.camera.target = Vec3::new(0.3, 0.2, -1.0);
        d.camera.fov_deg = 90.0;
        d.camera.width = 8;
        d.camera.height = 8;
        d.render.max_depth = 32;
        let out = run(&d, true);
        for p in &out.px {
            assert!((p.x - 2.25).abs() < 1e-4, "{p} vs η² = 2.25");
        }
    }

    #[test]
    fn glass_and_mirror_spheres_in_a_furnace() {
        // Seen from outside, glass in a uniform emitter is invisible (exactly 1: the η² in and
        // out cancel); a mirror of reflectance 0.7 shows 0.7.
        for (m, expect) in [
            (r#"{ "dielectric": { "ior": 1.5 } }"#, 1.0f32),
            (r#"{ "mirror": { "reflectance": [0.7, 0.7, 0.7] } }"#, 0.7),
        ] {
            let mut d = furnace_sphere(m, 4);
            d.render.max_depth = 32;
            let out = run(&d, true);
            for p in &out.px {
                assert!((p.x - expect).abs() < 1e-4, "{m}: {p} vs {expect}");
            }
        }
    }

    #[test]
    fn fov_1_and_170_degrees() {
        // A headlight (point light at the eye) on a plane at distance 1: a ray θ off the axis
        // sees L = ρ/π · I cos³θ. Each pixel's expected value is that averaged over the pixel,
        // by quadrature through the camera's raster → direction map written out here.
        for fov in [1.0f32, 170.0] {
            let spp = 64;
            let mut d = desc(
                r#"{
              "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "fov_deg": 60, "width": 12, "height": 12 },
              "render": { "spp": 64, "max_depth": 1 },
              "materials": { "w": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } } },
              "objects": [ { "shape": { "quad": { "corners": [[-100, -100, -1], [100, -100, -1], [100, 100, -1], [-100, 100, -1]] } }, "material": "w" } ],
              "lights": [ { "point": { "position": [0, 0, 0], "intensity": [1, 1, 1] } } ]
            }"#,
            );
            d.camera.fov_deg = fov;
            let out = run(&d, false);
            let t = (fov.to_radians() * 0.5).tan() as f64;
            let q = 32;
            for y in 0..12 {
                for x in 0..12 {
                    let (mut m, mut m2) = (0.0f64, 0.0f64);
                    for i in 0..q {
                        for j in 0..q {
                            let sx =
                                (2.0 * (x as f64 + (i as f64 + 0.5) / q as f64) / 12.0 - 1.0) * t;
                            let sy =
                                (1.0 - 2.0 * (y as f64 + (j as f64 + 0.5) / q as f64) / 12.0) * t;
                            let cos = 1.0 / (1.0 + sx * sx + sy * sy).sqrt();
                            let l = 0.5 / std::f64::consts::PI * cos.powi(3);
                            m += l;
                            m2 += l * l;
                        }
                    }
                    let n = (q * q) as f64;
                    let (m, var) = (m / n, (m2 / n - (m / n).powi(2)).max(0.0));
                    // 4σ of a 64-sample mean of the jittered pixel, plus f32 rounding.
                    let tol = 4.0 * (var / spp as f64).sqrt() + 1e-5 * m + 1e-7;
                    let got = out.px[y * 12 + x].x as f64;
                    assert!(
                        (got - m).abs() < tol,
                        "fov {fov} pixel ({x}, {y}): {got} vs {m} ± {tol}"
                    );
                }
            }
        }
    }

    #[test]
    fn resolution_1x1_and_1x4096() {
        for (w, h) in [(1, 1), (1, 4096)] {
            let mut d = small_cornell(1);
            d.camera.width = w;
            d.camera.height = h;
            d.render.spp = 1;
            let out = run(&d, true);
            assert_eq!(out.px.len(), (w * h) as usize);
            assert_eq!(out.stats.samples, (w * h) as u64);
        }
    }

    // ---- Estimators ----

    /// Irradiance-cache records where every gather ray escapes (a lone floor under a black sky:
    /// E = 0, no hit distance, so no harmonic mean) and in the furnace (every ray hits, at the
    /// same distance): finite records, finite radii, no NaN in the image.
    #[test]
    fn irradiance_cache_degenerate_gathers() {
        let lone = r#"{
          "camera": { "eye": [0, 2, 2], "target": [0, 0, 0], "fov_deg": 50, "width": 16, "height": 16 },
          "render": { "spp": 2, "integrator": { "pm": { "photons": 5000, "caustic_photons": 0, "irradiance_cache": "on" } } },
          "materials": { "w": { "diffuse": { "albedo": [0.8, 0.8, 0.8] } } },
          "objects": [ { "shape": { "quad": { "corners": [[-1, 0, 1], [1, 0, 1], [1, 0, -1], [-1, 0, -1]] } }, "material": "w" } ],
          "lights": [ { "point": { "position": [0, 1, 0], "intensity": [1, 1, 1] } } ]
        }"#;
        let furnace = r#"{
          "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "fov_deg": 60, "width": 8, "height": 8 },
          "render": { "spp": 2, "integrator": { "pm": { "photons": 20000, "caustic_photons": 0, "irradiance_cache": "on" } } },
          "materials": { "m": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } } },
          "objects": [ { "shape": { "sphere": { "radius": 1 } }, "material": "m", "emission": [1, 1, 1], "two_sided": true } ]
        }"#;
        for (name, src) in [("lone floor", lone), ("furnace", furnace)] {
            let out = run(&desc(src), true);
            let cache = out.maps.as_ref().and_then(|m| m.cache.as_ref());
            let cache = cache.unwrap_or_else(|| panic!("{name}: no cache"));
            assert!(!cache.records.is_empty(), "{name}: no records");
            for r in &cache.records {
                assert!(r.r.is_finite() && r.r > 0.0, "{name}: radius {}", r.r);
                let all: &[f32] = bytemuck::cast_slice(std::slice::from_ref(r));
                assert!(all.iter().all(|x| x.is_finite()), "{name}: {r:?}");
            }
            if name == "lone floor" {
                assert!(
                    cache.records.iter().all(|r| r.e == [0.0; 3]),
                    "light from nowhere"
                );
            }
        }
    }

    #[test]
    fn furnace_at_albedo_0_99() {
        let src = r#"{
          "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "fov_deg": 60, "width": 8, "height": 8 },
          "render": { "spp": 4, "max_depth": 4096, "integrator": { "pm": { "photons": 1000000, "caustic_photons": 0, "gather_rays": 16, "global_k": 100 } } },
          "materials": { "m": { "diffuse": { "albedo": [0.99, 0.99, 0.99] } } },
          "objects": [ { "shape": { "sphere": { "radius": 1 } }, "material": "m", "emission": [1, 1, 1], "two_sided": true } ]
        }"#;
        let out = run(&desc(src), true);
        let got = mean(&out.px).x;
        // L = Le / (1 − ρ) = 100. Bias from truncated paths would show as a shortfall: max_depth
        // bounds photon paths too, and 64 would give Σ_{n≤65} ρⁿ = 48; at 4096, ρ^4096 ≈ 1e-18. A path
        // stores ~100 photons here, so 1M photons are ~10k paths: the map's total flux has ~1%
        // noise (geometric path lengths); 100k photons (1k paths) gave ±3% and could not tell.
        assert!((got - 100.0).abs() < 4.0, "furnace ρ=0.99: {got} vs 100");
    }

    /// Every integrator (`base`'s pm settings for pm; ppm with 20k photons per iteration)
    /// and whether it is only consistent (its merge disks add an O(r²) bias).
    fn every_integrator(
        base: &SceneDesc,
    ) -> Vec<(
        &'static str,
        photonfarm_core::scene::format::IntegratorDesc,
        bool,
    )> {
        use photonfarm_core::scene::format::{IntegratorDesc, PpmDesc};
        vec![
            ("pm", base.render.integrator.clone(), true),
            ("pt", IntegratorDesc::named("pt").unwrap(), false),
            ("lt", IntegratorDesc::named("lt").unwrap(), false),
            (
                "ppm",
                IntegratorDesc::new(
                    "ppm",
                    &PpmDesc {
                        photons: 20_000,
                        ..Default::default()
                    },
                ),
                true,
            ),
            ("bpt", IntegratorDesc::named("bpt").unwrap(), false),
            ("bpm", IntegratorDesc::named("bpm").unwrap(), true),
            ("vcm", IntegratorDesc::named("vcm").unwrap(), true),
        ]
    }

    /// The furnace for every integrator: inside a closed sphere that emits Le = 1 and reflects
    /// diffusely with ρ = 0.5, radiance is Le / (1 − ρ) = 2 everywhere (max_depth 64 leaves
    /// ρ⁶⁵ ≈ 3e-20 out). Each integrator's image mean over 4 seeds must be within 4 standard
    /// errors of 2 (the seeds' spread) plus 0.5% for the consistent ones (their merge disks lie
    /// on a curved surface: the disk's area is off by O(r²) of the sphere's radius). Through
    /// a pinhole and through a thin lens.
    #[test]
    fn furnace_for_every_integrator() {
        use photonfarm_core::integrators::render_progressive;
        let src = r#"{
          "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "fov_deg": 60, "width": 16, "height": 16 },
          "render": { "spp": 16, "max_depth": 64, "integrator": { "pm": { "photons": 100000, "caustic_photons": 0 } } },
          "materials": { "m": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } } },
          "objects": [ { "shape": { "sphere": { "radius": 1 } }, "material": "m", "emission": [1, 1, 1], "two_sided": true } ]
        }"#;
        let base = desc(src);
        for (name, integrator, consistent, lens) in every_integrator(&base)
            .into_iter()
            .flat_map(|c| [(c.clone(), 0.0), (c, 0.3)])
            .map(|((name, i, c), lens)| (format!("{name}, lens radius {lens}"), i, c, lens))
        {
            let means: Vec<f64> = (0..4u64)
                .map(|seed| {
                    let mut d = base.clone();
                    // A thin lens focused at 0.5 sees the same uniform radiance.
                    d.camera.aperture_radius = lens;
                    d.camera.focus_distance = Some(0.5);
                    d.render.integrator = integrator.clone();
                    d.render.seed = seed;
                    let s = scene(&d);
                    let st = settings(&d, &s);
                    let p = render_progressive(&s, &st, &|done, _| done >= 8);
                    let px = p.output.film.pixels();
                    assert!(px.iter().all(|v| v.is_finite()), "{name}: non-finite pixel");
                    mean(&px).x as f64
                })
                .collect();
            let m = means.iter().sum::<f64>() / 4.0;
            let var = means.iter().map(|v| (v - m).powi(2)).sum::<f64>() / 3.0;
            let tol = 4.0 * (var / 4.0).sqrt() + if consistent { 0.01 } else { 0.0 } + 1e-4;
            eprintln!("furnace {name}: {m:.5} (seeds {means:.4?}), tolerance {tol:.4}");
            assert!(
                (m - 2.0).abs() < tol,
                "furnace {name}: {m} vs 2 (tol {tol:.4})"
            );
        }
    }

    /// A diffuse sphere (ρ = 0.6) under a constant environment L = 1.5 and nothing else: a
    /// convex surface sees only the sky, so its radiance is ρ L everywhere, and rays that miss
    /// it read L. Every integrator, through its own use of the environment: light sampling and
    /// escaped rays with MIS (pt, pm, bpt, vcm), photons shot from the scene-covering disk
    /// (ppm, bpm, vcm's merges) and light paths connected to the camera (lt, which cannot see
    /// the sky itself: its misses read 0). Means over the pixels wholly on or off the sphere,
    /// 4 seeds, within 4 standard errors plus 1% for the consistent ones (merge disks on a
    /// curved surface).
    #[test]
    fn sphere_under_a_constant_sky_for_every_integrator() {
        use photonfarm_core::integrators::render_progressive;
        let src = r#"{
          "camera": { "eye": [0, 0, 3], "target": [0, 0, 0], "fov_deg": 30, "width": 16, "height": 16 },
          "render": { "spp": 16, "max_depth": 64, "integrator": { "pm": { "photons": 50000, "caustic_photons": 0 } } },
          "materials": { "m": { "diffuse": { "albedo": [0.6, 0.6, 0.6] } } },
          "objects": [ { "shape": { "sphere": { "radius": 0.5 } }, "material": "m" } ],
          "lights": [ { "environment": { "radiance": [1.5, 1.5, 1.5] } } ]
        }"#;
        let base = desc(src);
        let s0 = scene(&base);
        // Pixels whose four corners all hit (or all miss) the sphere.
        let cam = &s0.camera;
        let corners = |x: u32, y: u32| {
            [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)].map(|(u, v)| {
                let ray = cam.generate_ray(x, y, glam::Vec2::new(u, v), glam::Vec2::ZERO);
                s0.intersect(&ray).is_some()
            })
        };
        let class: Vec<Option<bool>> = (0..16 * 16)
            .map(|i| {
                let c = corners(i % 16, i / 16);
                if c.iter().all(|&h| h) {
                    Some(true)
                } else if c.iter().all(|&h| !h) {
                    Some(false)
                } else {
                    None
                }
            })
            .collect();
        assert!(class.iter().filter(|c| **c == Some(true)).count() > 20);
        // pm is exact here (no indirect light reaches a convex sphere): no merge-disk allowance.
        for (name, integrator, consistent) in every_integrator(&base)
            .into_iter()
            .map(|(n, i, c)| (n, i, c && n != "pm"))
        {
            let runs: Vec<(f64, f64)> = (0..4u64)
                .map(|seed| {
                    let mut d = base.clone();
                    d.render.integrator = integrator.clone();
                    d.render.seed = seed;
                    let s = scene(&d);
                    let st = settings(&d, &s);
                    let p = render_progressive(&s, &st, &|done, _| done >= 4);
                    let px = p.output.film.pixels();
                    assert!(px.iter().all(|v| v.is_finite()), "{name}: non-finite pixel");
                    let avg = |on: bool| {
                        let v: Vec<f64> = px
                            .iter()
                            .zip(&class)
                            .filter(|(_, c)| **c == Some(on))
                            .map(|(p, _)| p.x as f64)
                            .collect();
                        v.iter().sum::<f64>() / v.len() as f64
                    };
                    (avg(true), avg(false))
                })
                .collect();
            for (what, want, pick) in [
                ("sphere", 0.6 * 1.5, 0usize),
                ("sky", if name == "lt" { 0.0 } else { 1.5 }, 1),
            ] {
                let v: Vec<f64> = runs
                    .iter()
                    .map(|r| if pick == 0 { r.0 } else { r.1 })
                    .collect();
                let m = v.iter().sum::<f64>() / 4.0;
                let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 3.0;
                let tol =
                    4.0 * (var / 4.0).sqrt() + if consistent { 0.01 * want } else { 0.0 } + 1e-4;
                eprintln!("constant sky, {name}, {what}: {m:.5} (seeds {v:.4?}), want {want}, tolerance {tol:.4}");
                assert!(
                    (m - want).abs() < tol,
                    "{name} {what}: {m} vs {want} (tol {tol:.4})"
                );
            }
        }
    }

    // ---- Degenerate settings and inputs ----

    #[test]
    fn max_depth_0_shows_emitters_only() {
        // Depth 0: emission seen directly, nothing else. The uniform emitter is 1 everywhere
        // around the sphere, and the diffuse sphere in front of it is black.
        let mut d = furnace_sphere(r#"{ "diffuse": { "albedo": [0.8, 0.8, 0.8] } }"#, 4);
        d.render.max_depth = 0;
        d.camera.fov_deg = 60.0;
        d.camera.width = 16;
        d.camera.height = 16;
        let out = run(&d, true);
        // Pixels on the sphere's silhouette are partly covered: between 0 and 1.
        assert!(out.px.iter().all(|p| (0.0..=1.0).contains(&p.x)));
        assert!(out.px[0].x == 1.0 && out.px[8 * 16 + 8].x == 0.0);
    }

    #[test]
    fn tile_larger_than_the_image_gives_the_same_image() {
        let mut d = small_cornell(12);
        d.render.tile_size = 5;
        let small = run(&d, true).px;
        d.render.tile_size = 4096;
        assert_eq!(small, run(&d, true).px);
    }

    #[test]
    fn zero_area_emitter_renders_black() {
        // A degenerate (collinear) emitting triangle has no area and no power.
        let extra = r#", { "shape": { "triangle": { "vertices": [[0, 0.5, 0], [0.1, 0.5, 0], [0.2, 0.5, 0]] } },
                          "material": "black", "emission": [1e6, 1e6, 1e6] }"#;
        let out = run(&room_with("", extra).clone_without_lights(), true);
        assert_eq!(max_mean(&out.px), 0.0);
    }

    #[test]
    fn directional_light_parallel_to_the_floor() {
        // Light travelling exactly along the floor: cos θ = 0 on it, so the floor stays black;
        // the wall facing the light is lit.
        let mut d = room_with(
            r#"{ "directional": { "direction": [1, 0, 0], "irradiance": [2, 2, 2] } }"#,
            "",
        );
        d.objects.clear();
        d.objects.push(
            serde_json::from_str(r#"{ "shape": { "quad": { "corners": [[-1, -1, 1], [1, -1, 1], [1, -1, -1], [-1, -1, -1]] } }, "material": "w" }"#)
                .unwrap(),
        );
        look_at_floor_centre(&mut d, 4);
        assert_eq!(max_mean(&run(&d, true).px), 0.0);
    }

    #[test]
    fn spot_light_of_a_tiny_cone() {
        // A 0.5° spot aimed at the floor's centre: Φ ≈ I · π θ² is tiny but direct light on
        // its axis is the full I / h². (Below ~0.03° cos θ rounds to 1 in f32 and the cone
        // closes: a known limit of the cosine form.)
        let mut d = room_with(
            r#"{ "spot": { "position": [0, 1, 0], "target": [0, -1, 0], "intensity": [3, 3, 3], "cone_deg": 0.5, "falloff_start_deg": 0.25 } }"#,
            "",
        );
        let out = run(&d, true);
        assert!(out.px.iter().all(|p| p.is_finite()));
        look_at_floor_centre(&mut d, 4);
        d.camera.fov_deg = 1e-4;
        let got = mean(&run(&d, false).px).x;
        let expect = 0.6 / std::f64::consts::PI * 3.0 / 4.0;
        assert!((got - expect).abs() < 1e-3 * expect, "{got} vs {expect}");
    }

    #[test]
    fn sphere_of_radius_1e_minus_6() {
        // A sphere far below a pixel's footprint: hit rarely, and never with a NaN normal.
        let mut d = small_cornell(12);
        d.objects.push(
            serde_json::from_str(r#"{ "shape": { "sphere": { "center": [0, 0, 0], "radius": 1e-6 } }, "material": "glass" }"#)
                .unwrap(),
        );
        let with = run(&d, true);
        assert!(max_mean(&with.px) > 0.0);
    }

    #[test]
    fn prepared_data_of_a_hard_scene_round_trips() {
        // The TIR slab (long photon paths) through bytes: the worker's rebuilt copy renders the
        // same tile as the original.
        use photonfarm_core::integrators::{prepare, render_tile, Prepared};
        let mut d = room_with(
            r#"{ "point": { "position": [0, -0.5, 0], "intensity": [1, 1, 1] } }"#,
            r#", { "shape": { "box": { "min": [-0.8, -0.55, -0.8], "max": [0.8, -0.45, 0.8] } }, "material": "glass" }"#,
        );
        d.materials.insert(
            "glass".into(),
            serde_json::from_str(r#"{ "dielectric": { "ior": 2.4 } }"#).unwrap(),
        );
        pm(&mut d).caustic_photons = 3000;
        let s = scene(&d);
        let (p, _) = prepare(&s, &settings(&d, &s), 0);
        let q = Prepared::from_bytes(&p.to_bytes()).unwrap();
        let rect = photonfarm_core::film::TileRect {
            x0: 0,
            y0: 0,
            width: 12,
            height: 12,
        };
        assert_eq!(
            render_tile(&s, &p, rect).sums,
            render_tile(&s, &q, rect).sums
        );
    }

    trait WithoutLights {
        fn clone_without_lights(&self) -> SceneDesc;
    }

    impl WithoutLights for SceneDesc {
        fn clone_without_lights(&self) -> SceneDesc {
            let mut d = self.clone();
            d.lights.clear();
            d
        }
    }
}
