#![allow(dead_code)]
use photonfarm_core::integrator::{NoPhotons, SurfaceEstimates};
use photonfarm_core::render::{render_image, RenderSettings};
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

pub fn scene(desc: &SceneDesc) -> Scene {
    build(desc, "test", &DirAssets(scenes_dir())).unwrap_or_else(|e| panic!("{e}"))
}

pub fn render_with(scene: &Scene, est: &dyn SurfaceEstimates, spp: u32) -> Vec<Rgb> {
    let mut s = RenderSettings::from_scene(scene);
    s.spp = spp;
    render_image(scene, est, &s, &|| {}).film.pixels()
}

pub fn render(scene: &Scene, spp: u32) -> Vec<Rgb> {
    render_with(scene, &NoPhotons, spp)
}

pub fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
}
