#![allow(dead_code)]
use photonfarm_core::integrators::pm::{PmData, PmSettings};
use photonfarm_core::integrators::{
    prepare, render_image, PrepareReport, Prepared, RenderOutput, RenderSettings,
};
use photonfarm_core::photon::record::Photon;
use photonfarm_core::scene::{build, format::SceneDesc, parse, DirAssets, Scene};
use photonfarm_core::Rgb;
use std::path::{Path, PathBuf};

pub fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

/// A bundled scene's description at a low test resolution.
pub fn bundled(name: &str, res: u32) -> SceneDesc {
    let path = scenes_dir().join(name);
    let src = std::fs::read_to_string(&path).unwrap();
    let mut d = parse(&src, name).unwrap();
    d.camera.width = res;
    d.camera.height = res;
    d
}

/// The scene `core/tests/data/<dir>/scene.json`, its files' paths made absolute (so that
/// `scene` finds them).
pub fn data_scene(dir: &str) -> SceneDesc {
    let dir = data_dir().join(dir);
    let src = std::fs::read_to_string(dir.join("scene.json")).unwrap();
    let mut d = parse(&src, "scene.json").unwrap();
    absolute_assets(&mut d, &dir);
    d
}

pub fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

/// Makes the paths of the files `d` names (textures, meshes, environment maps) absolute, from
/// `dir`.
pub fn absolute_assets(d: &mut SceneDesc, dir: &Path) {
    use photonfarm_core::scene::format::{Albedo, LightDesc, MaterialDesc, ShapeDesc};
    for m in d.materials.values_mut() {
        if let MaterialDesc::Diffuse {
            albedo: Albedo::Texture(t),
        } = m
        {
            t.texture = dir.join(&t.texture).display().to_string();
        }
    }
    for o in &mut d.objects {
        if let ShapeDesc::Mesh { file, .. } = &mut o.shape {
            *file = dir.join(&*file).display().to_string();
        }
    }
    for l in &mut d.lights {
        if let LightDesc::Environment { map: Some(m), .. } = l {
            *m = dir.join(&*m).display().to_string();
        }
    }
}

pub fn scene(desc: &SceneDesc) -> Scene {
    build(desc, "test", &DirAssets(scenes_dir())).unwrap_or_else(|e| panic!("{e}"))
}

/// The scene's resolved render settings.
pub fn settings(desc: &SceneDesc, scene: &Scene) -> RenderSettings {
    RenderSettings::from_desc(&desc.render, scene, "test").unwrap_or_else(|e| panic!("{e}"))
}

/// The `pm` section of a test scene.
pub fn pm(
    d: &mut SceneDesc,
) -> photonfarm_core::scene::format::ParamsMut<'_, photonfarm_core::scene::format::PmDesc> {
    d.render.integrator.pm_mut().expect("a pm scene")
}

/// `desc` with the photon passes off: direct and specular light only.
pub fn direct_only(desc: &SceneDesc) -> SceneDesc {
    let mut d = desc.clone();
    let mut p = pm(&mut d);
    p.photons = 0;
    p.caustic_photons = 0;
    drop(p);
    d
}

/// The pipeline's render of `desc` (all its passes) at `spp`.
pub fn render_pipeline(desc: &SceneDesc, spp: u32) -> (RenderOutput, Prepared, PrepareReport) {
    let mut d = desc.clone();
    d.render.spp = spp;
    let s = scene(&d);
    let (prepared, report) = prepare(&s, &settings(&d, &s), 0);
    let out = render_image(&s, &prepared, &|| {});
    (out, prepared, report)
}

/// Direct and specular light only (no photon maps), at `spp`.
pub fn render(desc: &SceneDesc, spp: u32) -> Vec<Rgb> {
    render_pipeline(&direct_only(desc), spp).0.film.pixels()
}

/// `pm` prepared data from given photon arrays (no shooting), for estimator tests.
pub fn pm_prepared(
    settings: &RenderSettings,
    global: Vec<Photon>,
    caustic: Vec<Photon>,
) -> Prepared {
    let pm = *settings.integrator_as::<PmSettings>().expect("pm settings");
    Prepared {
        settings: settings.clone(),
        iteration: 0,
        data: Box::new(PmData::from_arrays(
            pm,
            settings.max_depth,
            global,
            caustic,
            None,
            Vec::new(),
            Vec::new(),
        )),
    }
}

pub fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
}
