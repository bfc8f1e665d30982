//! Scale and grazing angles: scaled and translated scenes, grazing rays and lights.

use super::*;

// ---- Scale ----

pub(super) fn scale_case(s: f32, t: Vec3, rel: f64) {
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
pub(super) fn sealed_room(scale: f32) -> SceneDesc {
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
