//! Degenerate geometry: zero-area triangles, coincident and tiny shapes.

use super::*;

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
