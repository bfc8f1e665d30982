//! Image textures: where their texels land (quads and OBJ `vt`), and that every integrator's
//! every path — camera hits, light sampling, photons, light vertices — reads the textured
//! albedo, not the material's untextured one.

mod common;
use common::*;
use photonfarm_core::image_io::write_exr;
use photonfarm_core::scene::format::{Albedo, MaterialDesc, SceneDesc, TextureRef};
use photonfarm_core::scene::parse;
use photonfarm_core::Rgb;
use std::path::PathBuf;

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pf-tex-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A texture of one grey texel 0.5 (scale 1) against the plain albedo 0.5 on every white
/// surface of the Cornell box: the images agree for every integrator. Any path that took the
/// material's own albedo instead of the texel's would see 1.0 there (the scale), and the
/// image would be far brighter.
#[test]
fn a_grey_texture_renders_as_its_grey_for_every_integrator() {
    use photonfarm_core::scene::format::{IntegratorDesc, PpmDesc};
    let dir = temp("grey");
    let tex = dir.join("grey.exr");
    write_exr(&tex, 1, 1, &[Rgb::splat(0.5)]).unwrap();
    let mut plain = bundled("cornell-box.json", 24);
    plain.materials.insert(
        "white".into(),
        MaterialDesc::Diffuse {
            albedo: Rgb::splat(0.5).into(),
        },
    );
    let mut textured = plain.clone();
    textured.materials.insert(
        "white".into(),
        MaterialDesc::Diffuse {
            albedo: Albedo::Texture(TextureRef::file(tex.display().to_string())),
        },
    );
    for integrator in [
        None,
        Some(IntegratorDesc::named("pt").unwrap()),
        Some(IntegratorDesc::named("lt").unwrap()),
        Some(IntegratorDesc::new(
            "ppm",
            &PpmDesc {
                photons: 20_000,
                ..Default::default()
            },
        )),
        Some(IntegratorDesc::named("bpt").unwrap()),
        Some(IntegratorDesc::named("vcm").unwrap()),
    ] {
        let run = |d: &SceneDesc| {
            let mut d = d.clone();
            if let Some(i) = &integrator {
                d.render.integrator = i.clone();
            }
            render_pipeline(&d, 4).0.film.pixels()
        };
        let (a, b) = (run(&plain), run(&textured));
        let peak = a.iter().map(|p| p.max_element()).fold(0.0, f32::max);
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (*x - *y).abs().max_element())
            .fold(0.0, f32::max);
        let name = format!("{:?}", integrator.as_ref().map(|i| i.name()));
        assert!(
            worst <= 1e-3 * peak,
            "{name}: textured differs by {worst} (peak {peak})"
        );
        assert!(peak > 0.0, "{name}: black image");
    }
}

const QUAD_SCENE: &str = r#"{
  "camera": { "eye": [0, 0, 3], "target": [0, 0, 0], "fov_deg": 40, "width": 32, "height": 32 },
  "render": { "spp": 64, "max_depth": 4, "integrator": { "pt": {} } },
  "materials": { "m": { "diffuse": { "albedo": { "texture": "TEX" } } } },
  "objects": [ { "shape": SHAPE, "material": "m" } ],
  "lights": [ { "environment": { "radiance": [1, 1, 1] } } ]
}"#;

/// A plane facing a constant sky of radiance 1 has radiance = its albedo. A 2 × 2 texture
/// (red, green / blue, white) on a quad whose corners are (0, 0) … (0, 1) counter-clockwise
/// from the bottom left shows red top left, green top right, blue bottom left, white bottom
/// right; the same quad as an OBJ with `vt` coordinates, and as an ASCII PLY with `s t`,
/// renders the same image exactly.
#[test]
fn texels_land_where_their_coordinates_say_on_quads_and_obj_meshes() {
    let dir = temp("quad");
    let tex = dir.join("rgbw.exr");
    let (r, g, b, w) = (
        Rgb::new(0.8, 0.1, 0.1),
        Rgb::new(0.1, 0.8, 0.1),
        Rgb::new(0.1, 0.1, 0.8),
        Rgb::splat(0.8),
    );
    write_exr(&tex, 2, 2, &[r, g, b, w]).unwrap();
    std::fs::write(
        dir.join("quad.obj"),
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n",
    )
    .unwrap();
    let render = |shape: &str| {
        let src = QUAD_SCENE
            .replace("TEX", &tex.display().to_string())
            .replace("SHAPE", shape);
        let d = parse(&src, "quad.json").unwrap();
        render_pipeline(&d, 64).0.film.pixels()
    };
    let quad =
        render(r#"{ "quad": { "corners": [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]] } }"#);
    let obj = render(&format!(
        r#"{{ "mesh": {{ "file": "{}" }} }}"#,
        dir.join("quad.obj").display()
    ));
    assert_eq!(
        quad, obj,
        "the OBJ's vt coordinates map differently from the quad's"
    );
    std::fs::write(
        dir.join("quad.ply"),
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float s\nproperty float t\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n-1 -1 0 0 0\n1 -1 0 1 0\n1 1 0 1 1\n-1 1 0 0 1\n4 0 1 2 3\n",
    )
    .unwrap();
    let ply = render(&format!(
        r#"{{ "mesh": {{ "file": "{}" }} }}"#,
        dir.join("quad.ply").display()
    ));
    assert_eq!(
        quad, ply,
        "the PLY's s t coordinates map differently from the quad's"
    );
    // At distance 3 a 40° view spans ±3 tan 20° = ±1.092: the quadrant centres (±0.5 on the
    // quad, where the lookups are the texel centres) are ±0.458 of the half-image out.
    let k = 0.5 / (3.0 * 20f32.to_radians().tan());
    let at = |fx: f32, fy: f32| {
        let x = ((0.5 + 0.5 * fx * k) * 32.0 - 0.5) as usize;
        let y = ((0.5 - 0.5 * fy * k) * 32.0 - 0.5) as usize;
        // A 2 × 2 pixel mean around the spot.
        (0..4)
            .map(|k| quad[(y + k / 2) * 32 + x + k % 2])
            .sum::<Rgb>()
            / 4.0
    };
    for (name, got, want) in [
        ("top left", at(-1.0, 1.0), r),
        ("top right", at(1.0, 1.0), g),
        ("bottom left", at(-1.0, -1.0), b),
        ("bottom right", at(1.0, -1.0), w),
    ] {
        assert!(
            (got - want).abs().max_element() < 0.1,
            "{name}: {got} where the texel is {want}"
        );
    }
}

/// Textures that are not images, or not reflectances, are refused naming the field.
#[test]
fn bad_textures_are_refused_naming_the_field() {
    let dir = temp("bad");
    std::fs::write(dir.join("notes.png"), "not a png").unwrap();
    let bright = dir.join("bright.exr");
    write_exr(&bright, 1, 1, &[Rgb::splat(2.0)]).unwrap();
    let shape = r#"{ "sphere": { "radius": 1 } }"#;
    for (file, want) in [
        (dir.join("notes.png"), "notes.png"),
        (bright.clone(), "not a reflectance"),
        (dir.join("missing.png"), "missing.png"),
    ] {
        let src = QUAD_SCENE
            .replace("TEX", &file.display().to_string())
            .replace("SHAPE", shape);
        let d = parse(&src, "t.json").unwrap();
        let e = photonfarm_core::scene::build(
            &d,
            "t.json",
            &photonfarm_core::scene::DirAssets(dir.clone()),
        )
        .err()
        .unwrap();
        assert_eq!(e.field, "materials.m.diffuse.albedo.texture", "{e}");
        assert!(e.message.contains(want), "{e}");
    }
}
