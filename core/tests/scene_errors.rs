//! Every class of scene error names the file, the field and (from the parser) the line.

use photonfarm_core::scene::{build, parse, DirAssets, Scene, SceneError};
use std::path::Path;

const GOOD: &str = r#"{
  "camera": { "eye": [0, 0, 3], "target": [0, 0, 0], "fov_deg": 40, "width": 8, "height": 8 },
  "materials": { "white": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } } },
  "objects": [
    { "shape": { "sphere": { "radius": 1 } }, "material": "white" }
  ],
  "lights": [ { "point": { "position": [0, 2, 2], "intensity": [1, 1, 1] } } ]
}"#;

fn load(src: &str) -> Result<Scene, SceneError> {
    let desc = parse(src, "test.json")?;
    build(&desc, "test.json", &DirAssets(std::env::temp_dir()))
}

fn err(src: &str) -> SceneError {
    match load(src) {
        Ok(_) => panic!("scene should have been rejected:\n{src}"),
        Err(e) => e,
    }
}

#[test]
fn good_scene_loads() {
    let s = load(GOOD).unwrap();
    assert_eq!(s.lights.len(), 1);
    assert_eq!(s.bvh.prims.len(), 1);
}

#[test]
fn misspelled_key_names_line_and_field() {
    let e = err(&GOOD.replace("\"albedo\"", "\"albedoo\""));
    assert_eq!(e.file, "test.json");
    assert_eq!(e.line, Some(3));
    assert!(e.field.starts_with("materials.white.diffuse"), "{e}");
    assert!(e.message.contains("albedoo"), "{e}");
    let shown = e.to_string();
    assert!(shown.starts_with("test.json:3:"), "{shown}");
}

#[test]
fn unknown_variant_is_rejected() {
    let e = err(&GOOD.replace("\"diffuse\"", "\"difuse\""));
    assert!(
        e.message.contains("difuse") && e.message.contains("diffuse"),
        "{e}"
    );
    assert_eq!(e.line, Some(3));
}

#[test]
fn syntax_error_has_line_and_column() {
    let e = err(&GOOD.replace("\"fov_deg\": 40,", "\"fov_deg\": 40"));
    assert_eq!(e.line, Some(2));
    assert!(e.column.is_some());
}

#[test]
fn negative_radius_names_field() {
    let e = err(&GOOD.replace("\"radius\": 1", "\"radius\": -1"));
    assert_eq!(e.field, "objects[0].shape.sphere.radius");
    assert!(
        e.message.contains("radius") && e.message.contains("-1"),
        "{e}"
    );
}

#[test]
fn ior_must_be_positive() {
    for ior in ["0", "-1.5"] {
        let src = GOOD.replace(
            r#""white": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } }"#,
            &format!(r#""white": {{ "dielectric": {{ "ior": {ior} }} }}"#),
        );
        let e = err(&src);
        assert_eq!(e.field, "materials.white.dielectric.ior", "{e}");
    }
}

#[test]
fn missing_mesh_file_names_field_and_path() {
    let src = GOOD.replace(
        r#"{ "sphere": { "radius": 1 } }"#,
        r#"{ "mesh": { "file": "no-such-mesh.obj" } }"#,
    );
    let e = err(&src);
    assert_eq!(e.field, "objects[0].shape.mesh.file");
    assert!(e.message.contains("no-such-mesh.obj"), "{e}");
}

#[test]
fn non_finite_vector_is_rejected() {
    // JSON has no NaN literal; a value beyond f32's range becomes infinite and must be caught.
    let e = err(&GOOD.replace("\"eye\": [0, 0, 3]", "\"eye\": [0, 1e39, 3]"));
    assert_eq!(e.field, "camera.eye");
    assert!(e.message.contains("not finite"), "{e}");
}

#[test]
fn unknown_material_lists_defined_ones() {
    let e = err(&GOOD.replace("\"material\": \"white\"", "\"material\": \"whte\""));
    assert_eq!(e.field, "objects[0].material");
    assert!(
        e.message.contains("whte") && e.message.contains("white"),
        "{e}"
    );
}

#[test]
fn reflectance_above_one_is_rejected() {
    let e = err(&GOOD.replace("[0.5, 0.5, 0.5]", "[1.5, 0.5, 0.5]"));
    assert_eq!(e.field, "materials.white.diffuse.albedo");
}

#[test]
fn degenerate_camera_is_rejected() {
    let e = err(&GOOD.replace("\"target\": [0, 0, 0]", "\"target\": [0, 0, 3]"));
    assert_eq!(e.field, "camera.target");
    let e = err(&GOOD.replace("\"fov_deg\": 40", "\"fov_deg\": 180"));
    assert_eq!(e.field, "camera.fov_deg");
    let e = err(&GOOD.replace(
        "\"fov_deg\": 40",
        "\"fov_deg\": 40, \"aperture_radius\": -0.1",
    ));
    assert_eq!(e.field, "camera.aperture_radius");
    let e = err(&GOOD.replace("\"fov_deg\": 40", "\"fov_deg\": 40, \"focus_distance\": 0"));
    assert_eq!(e.field, "camera.focus_distance");
}

#[test]
fn obj_mesh_loads_and_bad_obj_is_rejected() {
    let dir = std::env::temp_dir().join(format!("pf-scene-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("tri.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nf 1//1 2//2 3//3\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("nan.obj"),
        "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let src = GOOD.replace(
        r#"{ "sphere": { "radius": 1 } }"#,
        r#"{ "mesh": { "file": "tri.obj" } }"#,
    );
    let path = dir.join("scene.json");
    std::fs::write(&path, &src).unwrap();
    let s = Scene::load(&path).unwrap();
    assert_eq!(s.bvh.prims.len(), 1);
    std::fs::write(&path, src.replace("tri.obj", "nan.obj")).unwrap();
    let e = Scene::load(&path)
        .err()
        .expect("NaN vertex must be rejected");
    assert!(e.message.contains("not finite"), "{e}");
    assert!(e.file.ends_with("scene.json"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bundled_scenes_load() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    for f in ["cornell-box.json", "cornell-spheres.json"] {
        Scene::load(&root.join(f)).unwrap_or_else(|e| panic!("{e}"));
    }
}

/// An octahedron with smooth normals, as OBJ and as PLY in its three formats (quads where PLY
/// allows, fanned by the reader): the four scenes render the same image bit for bit, and a
/// damaged PLY is refused naming the file and what is wrong.
#[test]
fn ply_meshes_render_as_their_obj_twins_and_bad_ply_is_rejected() {
    use photonfarm_core::integrators::{render_scene, RenderSettings};
    let dir = std::env::temp_dir().join(format!("pf-ply-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let v: [[f32; 3]; 6] = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    let faces: [[u32; 3]; 8] = [
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    let mut obj = String::new();
    for p in v {
        obj += &format!(
            "v {} {} {}\nvn {} {} {}\n",
            p[0], p[1], p[2], p[0], p[1], p[2]
        );
    }
    for f in faces {
        let (a, b, c) = (f[0] + 1, f[1] + 1, f[2] + 1);
        obj += &format!("f {a}//{a} {b}//{b} {c}//{c}\n");
    }
    std::fs::write(dir.join("octa.obj"), obj).unwrap();
    for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
        let mut ply = format!("ply\nformat {format} 1.0\nelement vertex 6\nproperty double x\nproperty double y\nproperty double z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face 8\nproperty list uchar uint vertex_indices\nend_header\n").into_bytes();
        let be = format == "binary_big_endian";
        for p in v {
            if format == "ascii" {
                ply.extend(format!("{0} {1} {2} {0} {1} {2}\n", p[0], p[1], p[2]).bytes());
            } else {
                for c in p {
                    let d = c as f64;
                    ply.extend(if be { d.to_be_bytes() } else { d.to_le_bytes() });
                }
                for c in p {
                    ply.extend(if be { c.to_be_bytes() } else { c.to_le_bytes() });
                }
            }
        }
        for f in faces {
            if format == "ascii" {
                ply.extend(format!("3 {} {} {}\n", f[0], f[1], f[2]).bytes());
            } else {
                ply.push(3);
                for i in f {
                    ply.extend(if be { i.to_be_bytes() } else { i.to_le_bytes() });
                }
            }
        }
        std::fs::write(dir.join(format!("octa-{format}.ply")), ply).unwrap();
    }
    let render = |mesh: &str| {
        let src = GOOD
            .replace(
                r#"{ "sphere": { "radius": 1 } }"#,
                &format!(r#"{{ "mesh": {{ "file": "{mesh}" }} }}"#),
            )
            .replace(
                r#""width": 8, "height": 8 },"#,
                r#""width": 16, "height": 16 },
                   "render": { "spp": 2, "integrator": { "pt": {} } },"#,
            );
        let desc = parse(&src, "test.json").unwrap();
        let scene = build(&desc, "test.json", &DirAssets(dir.clone())).unwrap();
        assert_eq!(scene.bvh.prims.len(), 8, "{mesh}");
        let settings = RenderSettings::from_desc(&desc.render, &scene, "test.json").unwrap();
        render_scene(&scene, &settings).0.film.pixels()
    };
    let obj_image = render("octa.obj");
    assert!(obj_image.iter().any(|p| p.max_element() > 0.0));
    for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
        assert!(
            render(&format!("octa-{format}.ply")) == obj_image,
            "the {format} PLY renders differently from the OBJ"
        );
    }
    // Damaged: a face naming a vertex the file does not have.
    let bad = std::fs::read_to_string(dir.join("octa-ascii.ply"))
        .unwrap()
        .replace("3 0 3 5", "3 0 3 7");
    std::fs::write(dir.join("bad.ply"), bad).unwrap();
    let src = GOOD.replace(
        r#"{ "sphere": { "radius": 1 } }"#,
        r#"{ "mesh": { "file": "bad.ply" } }"#,
    );
    let desc = parse(&src, "test.json").unwrap();
    let e = build(&desc, "test.json", &DirAssets(dir.clone()))
        .err()
        .expect("a face with a missing vertex must be rejected");
    assert_eq!(e.field, "objects[0].shape.mesh.file");
    assert!(
        e.message.contains("bad.ply") && e.message.contains("vertex index 7"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_environment_lights_are_refused_with_the_reason() {
    let dir = std::env::temp_dir().join(format!("pf-env-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("notes.exr"), "this is not an image").unwrap();
    let sky = dir.join("sky.exr");
    photonfarm_core::image_io::write_exr(&sky, 4, 2, &[photonfarm_core::Rgb::ONE; 8]).unwrap();
    let with = |light: &str| {
        GOOD.replace(
            r#"{ "point": { "position": [0, 2, 2], "intensity": [1, 1, 1] } }"#,
            light,
        )
    };
    let build_in = |src: &str| {
        let desc = parse(src, "test.json").unwrap();
        build(&desc, "test.json", &DirAssets(dir.clone()))
    };
    assert!(build_in(&with(r#"{ "environment": { "map": "sky.exr" } }"#)).is_ok());
    let e = build_in(&with(r#"{ "environment": { "map": "notes.exr" } }"#))
        .err()
        .unwrap();
    assert_eq!(e.field, "lights[0].environment.map");
    assert!(
        e.message.contains("notes.exr") && e.message.contains("not"),
        "{e}"
    );
    let e = build_in(&with(r#"{ "environment": { "map": "missing.hdr" } }"#))
        .err()
        .unwrap();
    assert!(e.message.contains("missing.hdr"), "{e}");
    let e = build_in(&with(r#"{ "environment": { } }"#)).err().unwrap();
    assert!(e.message.contains("exactly one"), "{e}");
    let e = build_in(&with(
        r#"{ "environment": { "radiance": [1, 1, 1], "transform": { "scale": [2, 2, 2] } } }"#,
    ))
    .err()
    .unwrap();
    assert_eq!(e.field, "lights[0].environment.transform");
    let two = r#"{ "environment": { "radiance": [1, 1, 1] } }, { "environment": { "radiance": [1, 1, 1] } }"#;
    let e = build_in(&with(two)).err().unwrap();
    assert!(e.message.contains("more than one environment"), "{e}");
    let e = build_in(
        &with(r#"{ "environment": { "radiance": [1, 1, 1] } }"#)
            .replace("\"materials\"", "\"background\": [1, 1, 1], \"materials\""),
    )
    .err()
    .unwrap();
    assert_eq!(e.field, "background");
}

/// Mitsuba XML: each kind of bad input is one line naming the file, the line and the element.
#[test]
fn bad_mitsuba_xml_is_refused_with_file_line_and_element() {
    use photonfarm_core::scene::mitsuba::import_str;
    let dir = std::env::temp_dir();
    let scene = |body: &str| {
        format!(
            "<scene version=\"3.0.0\">\n<sensor type=\"perspective\"><float name=\"fov\" value=\"40\"/></sensor>\n{body}\n</scene>\n"
        )
    };
    let err = |src: &str| match import_str(src, "bad.xml", &dir, &[]) {
        Ok(_) => panic!("should have been refused:\n{src}"),
        Err(e) => e,
    };
    // Not well-formed.
    let e = err("<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n</scene>");
    assert_eq!((e.file.as_str(), e.line), ("bad.xml", Some(3)), "{e}");
    assert!(e.message.contains("not well-formed"), "{e}");
    // An unknown plugin, on its line.
    let e = err(&scene("<shape type=\"hair\"/>"));
    assert_eq!(e.line, Some(3));
    assert!(
        e.field.contains("<shape type=\"hair\">") && e.message.contains("not supported"),
        "{e}"
    );
    let e = err(&scene("<bsdf type=\"measured\" id=\"p\"/>"));
    assert!(
        e.message.contains("measured") && e.message.contains("not supported"),
        "{e}"
    );
    // Anisotropic roughness wants both of alpha_u and alpha_v; roughplastic is isotropic.
    let e = err(&scene(
        "<bsdf type=\"roughconductor\" id=\"c\"><float name=\"alpha_u\" value=\"0.2\"/></bsdf>",
    ));
    assert!(
        e.message.contains("`alpha_u` and `alpha_v` go together"),
        "{e}"
    );
    let e = err(&scene(
        "<bsdf type=\"roughplastic\" id=\"c\"><float name=\"alpha_u\" value=\"0.2\"/><float name=\"alpha_v\" value=\"0.1\"/></bsdf>",
    ));
    assert!(e.message.contains("isotropic"), "{e}");
    // A shapegroup holds no emitters and no groups; an instance names a group defined before.
    let e = err(&scene(
        "<shape type=\"shapegroup\" id=\"g\">\n<shape type=\"sphere\"><emitter type=\"area\"/></shape></shape>",
    ));
    assert_eq!(e.line, Some(4));
    assert!(e.message.contains("cannot hold emitters"), "{e}");
    let e = err(&scene(
        "<shape type=\"shapegroup\" id=\"g\"><shape type=\"shapegroup\" id=\"h\"/></shape>",
    ));
    assert!(e.message.contains("inside a shapegroup"), "{e}");
    let e = err(&scene("<shape type=\"instance\"><ref id=\"g\"/></shape>"));
    assert!(e.message.contains("no shapegroup with id `g`"), "{e}");
    // A texture (not yet).
    let e = err(&scene("<shape type=\"sphere\"><bsdf type=\"diffuse\"><texture type=\"bitmap\" name=\"reflectance\"/></bsdf></shape>"));
    assert!(e.message.contains("needs a `filename`"), "{e}");
    let e = err(&scene("<shape type=\"sphere\"><bsdf type=\"diffuse\"><texture type=\"voronoi\" name=\"reflectance\"/></bsdf></shape>"));
    assert!(e.message.contains("`voronoi` is not supported"), "{e}");
    let e = err(&scene("<shape type=\"sphere\"><bsdf type=\"diffuse\"><texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"a.png\"/><string name=\"wrap_mode\" value=\"wobble\"/></texture></bsdf></shape>"));
    assert!(e.message.contains("wrap_mode `wobble`"), "{e}");
    // A normal map without its texture, a bump map with two, either without a nested BSDF.
    let e = err(&scene(
        "<shape type=\"sphere\"><bsdf type=\"normalmap\"><bsdf type=\"diffuse\"/></bsdf></shape>",
    ));
    assert!(e.message.contains("needs a `normalmap` texture"), "{e}");
    let bitmap = "<texture type=\"bitmap\"><string name=\"filename\" value=\"h.png\"/></texture>";
    let e = err(&scene(&format!("<shape type=\"sphere\"><bsdf type=\"bumpmap\">{bitmap}{bitmap}<bsdf type=\"diffuse\"/></bsdf></shape>")));
    assert!(e.message.contains("exactly one texture"), "{e}");
    let e = err(&scene(&format!(
        "<shape type=\"sphere\"><bsdf type=\"bumpmap\">{bitmap}</bsdf></shape>"
    )));
    assert!(
        e.message.contains("bumpmap needs exactly one nested BSDF"),
        "{e}"
    );
    // A parameter without a value, a reference to nothing, a bad number.
    let e = err(&scene(
        "<shape type=\"sphere\"><float name=\"radius\" value=\"$r\"/></shape>",
    ));
    assert!(e.message.contains("`$r` has no value"), "{e}");
    let e = err(&scene(
        "<shape type=\"sphere\"><ref id=\"nothing\"/></shape>",
    ));
    assert!(e.message.contains("no BSDF with id `nothing`"), "{e}");
    let e = err(&scene(
        "<shape type=\"sphere\"><float name=\"radius\" value=\"one\"/></shape>",
    ));
    assert!(e.message.contains("`one` is not a finite number"), "{e}");
    // A missing include, and a mirrored camera.
    let e = err(&scene("<include filename=\"no-such-file.xml\"/>"));
    assert!(e.message.contains("no-such-file.xml"), "{e}");
    let e = err("<scene version=\"3.0.0\"><sensor type=\"perspective\"><transform name=\"to_world\"><scale x=\"-1\"/></transform></sensor></scene>");
    assert!(e.message.contains("mirrors"), "{e}");
    // No camera at all.
    let e = err("<scene version=\"3.0.0\"><shape type=\"sphere\"/></scene>");
    assert!(e.message.contains("no <sensor>"), "{e}");
    // Every message is one line.
    assert!(!e.to_string().contains('\n'));
    // A missing mesh is found when the imported scene is built, naming the file.
    let im = import_str(
        &scene("<shape type=\"obj\"><string name=\"filename\" value=\"gone.obj\"/><boolean name=\"face_normals\" value=\"true\"/></shape>"),
        "bad.xml",
        &dir,
        &[],
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let e = build(&im.desc, "bad.xml", &DirAssets(dir.clone()))
        .err()
        .unwrap();
    assert!(e.message.contains("gone.obj"), "{e}");
    // Substitutes are warnings, not errors (a Mitchell filter, below); Beckmann roughness,
    // Mitsuba's default, is rendered as such, without one.
    let im = import_str(
        &scene("<shape type=\"sphere\"><bsdf type=\"roughconductor\"/></shape>"),
        "ok.xml",
        &dir,
        &[],
    )
    .unwrap();
    assert!(im.warnings.is_empty(), "{:?}", im.warnings);
    // A sensor without a film gets Mitsuba's default film and its Gaussian, as they are.
    assert_eq!(
        im.desc.camera.filter,
        photonfarm_core::scene::format::FilterDesc::Gaussian { stddev: 0.5 }
    );
    let mitchell = scene("").replace(
        "</sensor>",
        "<film type=\"hdrfilm\"><rfilter type=\"mitchell\"/></film></sensor>",
    );
    assert!(
        mitchell.contains("mitchell"),
        "the helper's sensor has a closing tag"
    );
    let im = import_str(&mitchell, "ok.xml", &dir, &[]).unwrap();
    assert!(
        im.warnings
            .iter()
            .any(|w| w.contains("`mitchell` filter") && w.contains("Gaussian")),
        "{:?}",
        im.warnings
    );
}

/// Microfacet distributions, complex indices and textured α as Mitsuba takes them: an
/// unknown distribution, `eta` beside a named `material`, a textured `alpha` beside a
/// textured `alpha_u`.
#[test]
fn bad_mitsuba_microfacet_parameters_are_refused() {
    use photonfarm_core::scene::mitsuba::import_str;
    let dir = std::env::temp_dir();
    let err = |bsdf: &str| {
        let src = format!(
            "<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n{bsdf}\n</scene>\n"
        );
        match import_str(&src, "bad.xml", &dir, &[]) {
            Ok(_) => panic!("should have been refused:\n{src}"),
            Err(e) => {
                assert_eq!(e.line, Some(3), "{e}");
                e.message
            }
        }
    };
    let m = err("<bsdf type=\"roughconductor\" id=\"c\"><string name=\"distribution\" value=\"phong\"/></bsdf>");
    assert!(
        m.contains("unknown distribution `phong` (beckmann, ggx)"),
        "{m}"
    );
    let m = err("<bsdf type=\"conductor\" id=\"c\"><string name=\"material\" value=\"Au\"/><rgb name=\"eta\" value=\"0.2, 0.3, 0.4\"/></bsdf>");
    assert!(m.contains("not both"), "{m}");
    let m = err("<bsdf type=\"roughdielectric\" id=\"d\"><texture type=\"checkerboard\" name=\"alpha\"/><texture type=\"checkerboard\" name=\"alpha_u\"/><float name=\"alpha_v\" value=\"0.2\"/></bsdf>");
    assert!(
        m.contains("give either `alpha` or `alpha_u` and `alpha_v`"),
        "{m}"
    );
}

#[test]
fn back_materials_must_exist_and_reflect() {
    let with_back = |back: &str, extra: &str| {
        GOOD.replace(
            r#""material": "white" }"#,
            &format!(r#""material": "white", "back_material": "{back}" }}"#),
        )
        .replace(
            r#""white": { "diffuse""#,
            &format!(r#"{extra}"white": {{ "diffuse""#),
        )
    };
    let s = load(&with_back("white", "")).unwrap();
    assert_eq!(s.objects.len(), 2, "the back side is its own object");
    assert_eq!(s.objects[0].back, Some(1));
    assert!(s.objects[0].two_sided && s.objects[1].two_sided);
    let e = err(&with_back("black", ""));
    assert_eq!(e.field, "objects[0].back_material");
    assert!(e.message.contains("unknown material `black`"), "{e}");
    let e = err(&with_back(
        "glass",
        r#""glass": { "dielectric": { "ior": 1.5 } }, "#,
    ));
    assert_eq!(e.field, "objects[0].back_material");
    assert!(e.message.contains("transmits"), "{e}");
}

/// Groups and instances: an unknown group, an emitting member, and a sphere placed by a
/// non-uniform scale are refused with the field that says so.
#[test]
fn bad_groups_and_instances_are_refused() {
    let with = |groups: &str, instances: &str| {
        GOOD.replacen(
            "\"objects\"",
            &format!("\"groups\": {groups}, \"instances\": {instances}, \"objects\""),
            1,
        )
    };
    let ball = r#"{ "g": [ { "shape": { "sphere": { "radius": 1 } }, "material": "white" } ] }"#;
    let e = err(&with(ball, r#"[ { "group": "h" } ]"#));
    assert_eq!(e.field, "instances[0].group");
    assert!(e.message.contains("unknown group `h` (defined: g)"), "{e}");
    let e = err(&with(
        ball,
        r#"[ { "group": "g", "transform": { "scale": [1, 2, 1] } } ]"#,
    ));
    assert_eq!(e.field, "instances[0]");
    assert!(e.message.contains("holds a sphere"), "{e}");
    let lit = ball.replace(
        "\"material\": \"white\"",
        "\"material\": \"white\", \"emission\": [1, 1, 1]",
    );
    let e = err(&with(&lit, "[]"));
    assert_eq!(e.field, "groups.g[0]");
    // A well-formed one builds: two instances sharing one sphere.
    let ok = load(&with(
        ball,
        r#"[ { "group": "g", "transform": { "translate": [3, 0, 0] } }, { "group": "g" } ]"#,
    ))
    .unwrap();
    assert_eq!((ok.instances.list.len(), ok.instances.groups.len()), (2, 1));
}

/// A bidirectional integrator's light-path share outside (0, 1] is refused, naming the field.
#[test]
fn light_paths_outside_zero_one_are_refused() {
    use photonfarm_core::integrators::RenderSettings;
    for (integrator, share) in [("vcm", "0"), ("bpt", "1.5"), ("bpm", "-0.25")] {
        let src = GOOD.replace(
            r#""width": 8, "height": 8 },"#,
            &format!(
                r#""width": 8, "height": 8 }},
                   "render": {{ "integrator": {{ "{integrator}": {{ "light_paths": {share} }} }} }},"#
            ),
        );
        let desc = parse(&src, "test.json").unwrap();
        let scene = build(&desc, "test.json", &DirAssets(std::env::temp_dir())).unwrap();
        let e = RenderSettings::from_desc(&desc.render, &scene, "test.json")
            .err()
            .unwrap_or_else(|| panic!("{integrator} light_paths {share} accepted"))
            .to_string();
        assert!(
            e.contains("light_paths") && e.contains("(0, 1]") && e.contains(share),
            "{e}"
        );
    }
}
