//! glTF 2.0 import: a glTF scene renders exactly the image of the same scene written by hand
//! in photonfarm's JSON (tests/data/gltf, from tools/reference/make_gltf.py), as `.gltf` with
//! external files, as `.glb` with the texture embedded, and as `.gltf` with `data:` URIs; bad
//! files are refused in one line naming the file and what is wrong.

use glam::Vec3;
use photonfarm_core::integrators::{prepare, render_image, RenderSettings};
use photonfarm_core::scene::format::{IntegratorDesc, PmDesc, SceneDesc};
use photonfarm_core::scene::{build, load_file, DirAssets, SceneError};
use photonfarm_core::Rgb;
use std::path::{Path, PathBuf};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/gltf")
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pf-gltf-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The scene in `path`, loaded with no warnings.
fn load(path: &Path) -> SceneDesc {
    let l = load_file(path).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        l.warnings.is_empty(),
        "{}: {:?}",
        path.display(),
        l.warnings
    );
    l.desc
}

fn image(desc: &SceneDesc, dir: &Path, integrator: &IntegratorDesc) -> Vec<Rgb> {
    let mut d = desc.clone();
    d.camera.width = 48;
    d.camera.height = 32;
    d.render.spp = 4;
    d.render.integrator = integrator.clone();
    let s = build(&d, "test", &DirAssets(dir.to_path_buf())).unwrap_or_else(|e| panic!("{e}"));
    let settings = RenderSettings::from_desc(&d.render, &s, "test").unwrap();
    let (prepared, _) = prepare(&s, &settings, 0);
    render_image(&s, &prepared, &|| {}).film.pixels()
}

fn bits(img: &[Rgb]) -> Vec<[u32; 3]> {
    img.iter().map(|c| c.to_array().map(f32::to_bits)).collect()
}

fn integrators() -> [IntegratorDesc; 2] {
    [
        IntegratorDesc::new(
            "pm",
            &PmDesc {
                photons: 20_000,
                caustic_photons: 10_000,
                ..Default::default()
            },
        ),
        IntegratorDesc::named("pt").unwrap(),
    ]
}

/// The twin is written from the same numbers as the glTF files, with every mapping
/// (metallic-roughness → plastic/conductor, transmission without volume → thin dielectric,
/// emissive strength, KHR point and spot lights, the node hierarchy's matrices, the camera's
/// yfov and aspect ratio, glTF's v-down texture coordinates) done by hand from
/// docs/scene-format.md's table. The images agree bit for bit under photon mapping (photons
/// reach the textured floor) and path tracing.
#[test]
fn gltf_renders_the_image_of_its_json_twin() {
    let dir = data();
    let twin = load(&dir.join("twin.json"));
    for integrator in integrators() {
        let want = image(&twin, &dir, &integrator);
        let peak = want.iter().map(|c| c.max_element()).fold(0.0, f32::max);
        assert!(peak > 0.0, "black twin");
        for file in ["scene.gltf", "scene.glb", "embedded.gltf"] {
            let got = image(&load(&dir.join(file)), &dir, &integrator);
            assert!(
                bits(&got) == bits(&want),
                "{file} under {}: the image differs from twin.json's",
                integrator.name()
            );
        }
    }
}

/// The comparison sees the node hierarchy: the cube composed child · parent (its translation
/// turned with it) instead of parent · child gives another image.
#[test]
fn the_twin_comparison_sees_the_node_order() {
    let dir = data();
    let twin = load(&dir.join("twin.json"));
    let mut swapped = twin.clone();
    let cube = swapped.objects.last_mut().unwrap();
    // child · parent: the rotation-scale turns the parent's translation (0.375, 0.5, -0.375).
    cube.transform.as_mut().unwrap().matrix = Some([
        [0.0, 0.0, 0.5, -0.1875],
        [0.0, 0.5, 0.0, 0.25],
        [-0.5, 0.0, 0.0, -0.1875],
        [0.0, 0.0, 0.0, 1.0],
    ]);
    let pt = IntegratorDesc::named("pt").unwrap();
    assert!(bits(&image(&twin, &dir, &pt)) != bits(&image(&swapped, &dir, &pt)));
}

/// A copy of the test scene's files in a fresh folder, with `scene.gltf` edited by `edit`.
fn edited(name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let d = temp(name);
    for f in ["scene.bin", "checker.png"] {
        std::fs::copy(data().join(f), d.join(f)).unwrap();
    }
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data().join("scene.gltf")).unwrap()).unwrap();
    edit(&mut v);
    let path = d.join("bad.gltf");
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    path
}

fn import_error(path: &Path) -> SceneError {
    match load_file(path) {
        Err(e) => e,
        Ok(l) => {
            let dir = path.parent().unwrap().to_path_buf();
            build(&l.desc, &path.display().to_string(), &DirAssets(dir))
                .err()
                .unwrap_or_else(|| panic!("{}: accepted", path.display()))
        }
    }
}

#[test]
fn bad_gltf_is_refused_with_the_file_and_the_reason() {
    type Edit = Box<dyn FnOnce(&mut serde_json::Value)>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "required",
            Box::new(|v| {
                v["extensionsRequired"] = serde_json::json!(["KHR_draco_mesh_compression"])
            }),
            "requires the extension KHR_draco_mesh_compression",
        ),
        (
            "missing-bin",
            Box::new(|v| v["buffers"][0]["uri"] = "gone.bin".into()),
            "gone.bin",
        ),
        (
            "short-bin",
            Box::new(|v| v["buffers"][0]["byteLength"] = 100_000.into()),
            "fewer than its byteLength",
        ),
        (
            "long-accessor",
            Box::new(|v| v["accessors"][0]["count"] = 1000.into()),
            "reaches past the end of bufferView",
        ),
        (
            "index-past-vertices",
            Box::new(|v| v["accessors"][0]["count"] = 3.into()),
            "index 3 is past its 3 vertices",
        ),
        (
            "bad-mesh-index",
            Box::new(|v| v["nodes"][0]["mesh"] = 99.into()),
            "invalid glTF",
        ),
        (
            "orthographic",
            Box::new(|v| {
                v["cameras"][0] = serde_json::json!({"type": "orthographic",
                    "orthographic": {"xmag": 1, "ymag": -1, "znear": 0.1, "zfar": 10}})
            }),
            "xmag and ymag must be > 0",
        ),
        (
            "texture-not-an-image",
            Box::new(|v| v["images"][0]["uri"] = "scene.bin".into()),
            "scene.bin",
        ),
        (
            "no-meshes",
            Box::new(|v| v["scenes"][0]["nodes"] = serde_json::json!([8])),
            "no triangle meshes",
        ),
    ];
    for (name, edit, want) in cases {
        let path = edited(name, edit);
        let e = import_error(&path).to_string();
        assert!(e.contains("bad.gltf"), "{name}: {e}");
        assert!(e.contains(want), "{name}: {e}");
        assert!(!e.contains('\n'), "{name}: more than one line: {e}");
    }
    // A valid orthographic camera: its view is 2 ymag high, xmag / ymag wide per unit height.
    let path = edited("orthographic-ok", |v| {
        v["cameras"][0] = serde_json::json!({"type": "orthographic",
            "orthographic": {"xmag": 1.5, "ymag": 0.75, "znear": 0.1, "zfar": 10}})
    });
    let c = photonfarm_core::scene::load_file(&path)
        .unwrap()
        .desc
        .camera;
    assert_eq!(c.ortho_height, Some(1.5));
    assert_eq!((c.width, c.height), (640, 320));
    // Not glTF at all.
    let d = temp("garbage");
    std::fs::write(d.join("junk.glb"), b"glTF\x02\0\0\0garbage").unwrap();
    let e = import_error(&d.join("junk.glb")).to_string();
    assert!(
        e.contains("junk.glb") && e.contains("not a glTF 2.0 file"),
        "{e}"
    );
}

/// A texture that is not an image is refused when the scene is built, naming the
/// material's field.
#[test]
fn an_embedded_texture_that_is_not_an_image_names_its_field() {
    let path = edited("not-png", |v| {
        v["images"][0] = serde_json::json!({"bufferView": 0, "mimeType": "image/png"})
    });
    let e = import_error(&path).to_string();
    assert!(
        e.contains("materials.0-floor.pbr.base_colour.texture") && e.contains("image 0"),
        "{e}"
    );
}

/// What the file holds but photonfarm renders differently is said in warnings: a second
/// camera, a light's range, a non-triangle primitive.
#[test]
fn substitutions_are_warned_about() {
    let path = edited("warn", |v| {
        v["extensions"]["KHR_lights_punctual"]["lights"][0]["range"] = 5.into();
        v["meshes"][0]["primitives"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"attributes": {"POSITION": 0}, "mode": 1}));
        let n = v["nodes"].as_array().unwrap().len();
        v["nodes"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"camera": 0, "translation": [0, 0, 9]}));
        v["scenes"][0]["nodes"]
            .as_array_mut()
            .unwrap()
            .push(n.into());
    });
    let l = load_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let all = l.warnings.join("\n");
    for want in [
        "range is ignored",
        "not triangles; skipped",
        "more than one camera",
    ] {
        assert!(all.contains(want), "no warning `{want}` in:\n{all}");
    }
    assert_eq!(l.desc.camera.eye.z, 3.375, "the first camera is the view");
}

/// The approximations are said: alpha BLEND as a cutout at ½, sheen ignored, a fractional
/// transmission rounded, volume attenuation ignored; BLEND's cutout is in the material.
#[test]
fn approximated_material_extensions_are_warned_about() {
    let path = edited("approx", |v| {
        let m = &mut v["materials"];
        m[0]["alphaMode"] = "BLEND".into();
        m[0]["pbrMetallicRoughness"]["baseColorFactor"] =
            serde_json::json!([0.75, 0.75, 0.75, 0.4]);
        m[1]["extensions"] =
            serde_json::json!({"KHR_materials_sheen": {"sheenColorFactor": [1, 1, 1]}});
        m[4]["extensions"]["KHR_materials_transmission"]["transmissionFactor"] = 0.7.into();
        m[4]["extensions"]["KHR_materials_volume"] =
            serde_json::json!({"thicknessFactor": 0.1, "attenuationDistance": 2.0});
        v["extensionsUsed"]
            .as_array_mut()
            .unwrap()
            .extend(["KHR_materials_sheen".into(), "KHR_materials_volume".into()]);
    });
    let l = load_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let all = l.warnings.join("\n");
    for want in [
        "alpha BLEND is rendered as a cutout at alpha ½",
        "KHR_materials_sheen is ignored",
        "transmission 0.7 is rounded to 1",
        "attenuation is ignored",
    ] {
        assert!(all.contains(want), "no warning `{want}` in:\n{all}");
    }
    let floor = l
        .desc
        .materials
        .values()
        .find_map(|m| match m {
            photonfarm_core::scene::format::MaterialDesc::Pbr(p) if p.alpha.is_some() => {
                p.alpha.clone()
            }
            _ => None,
        })
        .expect("the BLEND material has alpha coverage");
    assert_eq!((floor.factor, floor.cutoff), (0.4, 0.5));
    assert!(
        floor.texture.is_some(),
        "its coverage reads the base colour texture's alpha"
    );
}

/// A mirroring node (negative determinant, common in glTF node trees) keeps its mesh's front
/// faces, as the glTF specification says: the ceiling lamp mirrored in x still lights the
/// room below it. (photonfarm's own shapes turn their front under a mirror instead.)
#[test]
fn a_mirrored_one_sided_lamp_still_faces_down() {
    let mean = |mirror: bool| {
        let path = edited(if mirror { "mirrored" } else { "plain" }, |v| {
            // Only the lamp lights the room.
            v["extensions"]["KHR_lights_punctual"]["lights"][0]["intensity"] = 0.into();
            v["extensions"]["KHR_lights_punctual"]["lights"][1]["intensity"] = 0.into();
            let lamp = v["nodes"]
                .as_array_mut()
                .unwrap()
                .iter_mut()
                .find(|n| n["name"] == "lamp")
                .unwrap();
            if mirror {
                lamp["scale"] = serde_json::json!([-1, 1, 1]);
            }
        });
        let d = load_file(&path).unwrap().desc;
        let img = image(
            &d,
            path.parent().unwrap(),
            &IntegratorDesc::named("pt").unwrap(),
        );
        img.iter().map(|c| c.element_sum() as f64).sum::<f64>() / img.len() as f64
    };
    let (plain, mirrored) = (mean(false), mean(true));
    assert!(plain > 0.0);
    assert!(
        (mirrored / plain - 1.0).abs() < 0.05,
        "mirrored lamp: mean {mirrored} against {plain}"
    );
}

/// Most glTF files have no lights and no camera (a viewer supplies both): photonfarm lights
/// them with its default sky and frames the whole model from a three-quarter view.
#[test]
fn a_file_without_lights_or_camera_gets_the_default_sky_and_a_framing_view() {
    let path = edited("bare", |v| {
        v.as_object_mut().unwrap().remove("cameras");
        v["extensions"]
            .as_object_mut()
            .unwrap()
            .remove("KHR_lights_punctual");
        for n in v["nodes"].as_array_mut().unwrap() {
            let n = n.as_object_mut().unwrap();
            n.remove("camera");
            n.remove("extensions");
        }
        for m in v["materials"].as_array_mut().unwrap() {
            m.as_object_mut().unwrap().remove("emissiveFactor");
        }
    });
    let l = load_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let all = l.warnings.join("\n");
    assert!(all.contains("lit by the default sky"), "{all}");
    assert!(all.contains("three-quarter view"), "{all}");
    assert_eq!(
        serde_json::to_value(&l.desc.lights).unwrap(),
        serde_json::to_value(vec![photonfarm_core::scene::gltf::default_sky()]).unwrap()
    );
    // Every corner of the model's bounding box is in the picture.
    let dir = path.parent().unwrap().to_path_buf();
    let scene = build(&l.desc, "bare.gltf", &DirAssets(dir)).unwrap();
    let (lo, hi) = scene.bvh.prims.iter().map(|p| p.shape.bounds()).fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), (a, b)| (lo.min(a), hi.max(b)),
    );
    let cam = &scene.camera;
    for i in 0..8 {
        let corner = Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        );
        let eye = cam.eye;
        let (raster, _) = cam
            .raster_of(corner - eye)
            .unwrap_or_else(|| panic!("corner {corner} is outside the view from {eye}"));
        assert!(
            raster.x >= 0.0
                && raster.y >= 0.0
                && raster.x <= cam.width as f32
                && raster.y <= cam.height as f32,
            "corner {corner} at raster {raster}"
        );
    }
    let view = (l.desc.camera.eye - l.desc.camera.target).normalize();
    assert!(view.min_element() > 0.3, "not a three-quarter view: {view}");
}

/// A file cut short (an interrupted copy) says so, for both forms.
#[test]
fn a_truncated_file_says_it_is_cut_short() {
    let d = temp("truncated");
    let glb = std::fs::read(data().join("scene.glb")).unwrap();
    for (name, bytes) in [
        ("half.glb", &glb[..glb.len() / 2]),
        ("header.glb", &glb[..40]),
    ] {
        std::fs::write(d.join(name), bytes).unwrap();
        let e = import_error(&d.join(name)).to_string();
        assert!(e.contains(name) && e.contains("cut short"), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }
    let json = std::fs::read(data().join("embedded.gltf")).unwrap();
    std::fs::write(d.join("half.gltf"), &json[..json.len() / 2]).unwrap();
    let e = import_error(&d.join("half.gltf")).to_string();
    assert!(e.contains("half.gltf") && e.contains("cut short"), "{e}");
}
