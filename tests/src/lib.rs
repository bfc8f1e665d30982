//! Helpers shared by the end-to-end tests: scenes, the single-process reference render,
//! temporary folders.

use photonfarm_core::integrators::{render_progressive, render_scene};
use photonfarm_core::scene::format::{IntegratorDesc, ParamsMut, PmDesc, SceneDesc};
use photonfarm_core::scene::parse;
use photonfarm_core::Rgb;
use photonfarm_proto::convert::SceneBundle;
use std::path::{Path, PathBuf};

pub mod http;
pub mod proxy;

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The `pm` section of a test scene.
pub fn pm(d: &mut SceneDesc) -> ParamsMut<'_, PmDesc> {
    d.render.integrator.pm_mut().expect("a pm scene")
}

/// The glass-and-mirror Cornell box at a test resolution with small photon budgets.
pub fn small_scene(res: u32) -> SceneDesc {
    let src = std::fs::read_to_string(root().join("scenes/cornell-spheres.json")).unwrap();
    let mut d = parse(&src, "cornell-spheres.json").unwrap();
    d.camera.width = res;
    d.camera.height = res;
    d.render.spp = 2;
    pm(&mut d).photons = 20_000;
    pm(&mut d).caustic_photons = 10_000;
    pm(&mut d).gather_rays = 2;
    d.render.tile_size = 8;
    d
}

pub fn bundle_of(desc: &SceneDesc) -> SceneBundle {
    bundle_in(desc, &root().join("scenes"))
}

/// A bundle of `desc` with its assets read from `dir`.
pub fn bundle_in(desc: &SceneDesc, dir: &Path) -> SceneBundle {
    photonfarm_coordinator::client::bundle(desc, "test-scene.json", dir).unwrap()
}

/// The single-process render of exactly what the farm receives (the bundle's JSON).
pub fn reference_render(b: &SceneBundle) -> (u32, u32, Vec<Rgb>) {
    let desc = parse(&b.scene_json, &b.scene_name).unwrap();
    let (scene, settings) = photonfarm_core::integrators::job(&desc, &b.scene_name, b).unwrap();
    let (out, _) = render_scene(&scene, &settings);
    (scene.camera.width, scene.camera.height, out.film.pixels())
}

/// A fresh temporary folder for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("photonfarm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn decode_exr(bytes: &[u8], dir: &Path) -> (u32, u32, Vec<Rgb>) {
    let p = dir.join("fetched.exr");
    std::fs::write(&p, bytes).unwrap();
    photonfarm_core::image_io::read_exr(&p).unwrap()
}

/// The single-process render of `iterations` iterations of the bundle's scene (what
/// `photonfarm render --iterations N` makes).
pub fn reference_iterations(b: &SceneBundle, iterations: u32) -> (u32, u32, Vec<Rgb>) {
    let desc = parse(&b.scene_json, &b.scene_name).unwrap();
    let (scene, settings) = photonfarm_core::integrators::job(&desc, &b.scene_name, b).unwrap();
    let p = render_progressive(&scene, &settings, &|done, _| done >= iterations);
    assert_eq!(p.iterations, iterations);
    (
        scene.camera.width,
        scene.camera.height,
        p.output.film.pixels(),
    )
}

/// A small test scene rendered by `integrator` (one of the scene format's names), 1 spp
/// per iteration for the bidirectional ones.
pub fn progressive_scene(res: u32, integrator: &str) -> SceneDesc {
    use photonfarm_core::scene::format as f;
    let mut d = small_scene(res);
    if integrator != "pm" {
        d.render.integrator = IntegratorDesc::named(integrator).expect("a registered integrator");
    }
    d.render
        .integrator
        .update::<f::PpmDesc>(|p| p.photons = 5_000);
    if matches!(integrator, "bpt" | "bpm" | "vcm" | "lt") {
        d.render.spp = 1;
    }
    d
}

/// A client of the worker at `addr`, as the coordinator connects one.
pub async fn worker_client(
    addr: impl std::fmt::Display,
) -> photonfarm_proto::v1::worker_client::WorkerClient<tonic::transport::Channel> {
    let ch = tonic::transport::Channel::from_shared(format!("http://{addr}"))
        .unwrap()
        .connect()
        .await
        .unwrap();
    photonfarm_proto::v1::worker_client::WorkerClient::new(ch)
        .max_decoding_message_size(photonfarm_proto::MAX_MESSAGE_BYTES)
}

/// Loads a scene bundle's bytes on a worker, as the coordinator does; returns its hash.
pub async fn put_scene(
    c: &mut photonfarm_proto::v1::worker_client::WorkerClient<tonic::transport::Channel>,
    bundle: &[u8],
) -> String {
    use photonfarm_proto::{convert, v1};
    let hash = convert::sha256_hex(bundle);
    let chunks: Vec<v1::DataChunk> = convert::chunks(bundle)
        .enumerate()
        .map(|(i, d)| v1::DataChunk {
            hash: if i == 0 { hash.clone() } else { String::new() },
            total_bytes: if i == 0 { bundle.len() as u64 } else { 0 },
            data: d.to_vec().into(),
        })
        .collect();
    c.put_scene(tokio_stream::iter(chunks)).await.unwrap();
    hash
}

/// A CA, and a certificate for `localhost` it signed, with its key (all PEM).
pub fn test_certificates() -> (String, String, String) {
    use rcgen::{BasicConstraints, CertificateParams, CertifiedIssuer, IsCa, KeyPair};
    let mut ca_params = CertificateParams::new(Vec::<String>::new()).unwrap();
    ca_params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    let ca = CertifiedIssuer::self_signed(ca_params, KeyPair::generate().unwrap()).unwrap();
    let key = KeyPair::generate().unwrap();
    let cert = CertificateParams::new(vec!["localhost".to_string()])
        .unwrap()
        .signed_by(&key, &ca)
        .unwrap();
    (ca.pem(), cert.pem(), key.serialize_pem())
}
