//! `photonfarm export`: the built scene in world space as JSON (every triangle after
//! transforms and tessellation, spheres, materials, lights, camera), so that another
//! renderer sees exactly the geometry photonfarm traces. tools/reference/ reads it.

use anyhow::{Context, Result};
use clap::Args;
use photonfarm_core::geometry::Shape;
use photonfarm_core::light::Light;
use photonfarm_core::materials::{
    Conductor, Dielectric, Diffuse, Material, Mirror, Phong, Plastic, ThinDielectric,
};
use photonfarm_core::scene::format::LightDesc;
use photonfarm_core::scene::{build, DirAssets};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct ExportArgs {
    pub scene: PathBuf,
    /// Output file (default: standard output).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

fn rgb(c: photonfarm_core::Rgb) -> Value {
    json!([c.x, c.y, c.z])
}

fn material(m: &Material) -> Value {
    match m {
        Material::Diffuse(Diffuse { albedo }) => json!({"diffuse": {"albedo": rgb(*albedo)}}),
        Material::Mirror(Mirror { reflectance, eta_k }) => {
            let mut v = json!({"mirror": {"reflectance": rgb(*reflectance)}});
            if let Some((eta, k)) = eta_k {
                v["mirror"]["eta"] = rgb(*eta);
                v["mirror"]["k"] = rgb(*k);
            }
            v
        }
        Material::ThinDielectric(ThinDielectric {
            ior,
            tint,
            reflect_tint,
        }) => {
            json!({"thin_dielectric": {"ior": ior, "tint": rgb(*tint), "reflect_tint": rgb(*reflect_tint)}})
        }
        Material::Dielectric(Dielectric {
            ior,
            tint,
            reflect_tint,
        }) => {
            json!({"dielectric": {"ior": ior, "tint": rgb(*tint), "reflect_tint": rgb(*reflect_tint)}})
        }
        Material::RoughDielectric(m) => {
            json!({"rough_dielectric": {"ior": m.ior, "alpha": m.alpha, "alpha_v": m.alpha_v, "tint": rgb(m.transmit_tint), "reflect_tint": rgb(m.reflect_tint), "distribution": m.distribution}})
        }
        Material::Conductor(Conductor {
            f0,
            alpha,
            alpha_v,
            eta_k,
            distribution,
        }) => {
            let mut v = json!({"conductor": {"f0": rgb(*f0), "alpha": alpha, "alpha_v": alpha_v, "distribution": distribution}});
            if let Some((eta, k)) = eta_k {
                v["conductor"]["eta"] = rgb(*eta);
                v["conductor"]["k"] = rgb(*k);
            }
            v
        }
        Material::Plastic(Plastic {
            diffuse,
            specular,
            ior,
            alpha,
        }) => {
            json!({"plastic": {"diffuse": rgb(*diffuse), "specular": rgb(*specular), "ior": ior, "alpha": alpha}})
        }
        Material::SmoothPlastic(p) => {
            json!({"smooth_plastic": {"diffuse": rgb(p.diffuse), "specular": rgb(p.specular), "ior": p.eta, "nonlinear": p.nonlinear}})
        }
        Material::RoughPlastic(p) => {
            json!({"rough_plastic": {"diffuse": rgb(p.diffuse), "specular": rgb(p.specular), "ior": p.eta, "alpha": p.alpha, "nonlinear": p.nonlinear, "distribution": p.distribution}})
        }
        Material::Principled(p) => json!({"principled": {"base": rgb(p.base),
            "roughness": p.roughness, "metallic": p.metallic, "spec_trans": p.spec_trans,
            "eta": p.eta, "spec_tint": p.spec_tint, "sheen": p.sheen, "sheen_tint": p.sheen_tint,
            "flatness": p.flatness, "clearcoat": p.clearcoat,
            "clearcoat_gloss": p.clearcoat_gloss, "anisotropic": p.anisotropic}}),
        Material::PrincipledThin(p) => json!({"principled_thin": {"base": rgb(p.base),
            "roughness": p.roughness, "spec_trans": p.spec_trans, "diff_trans": p.diff_trans,
            "eta": p.eta, "spec_tint": p.spec_tint, "sheen": p.sheen, "sheen_tint": p.sheen_tint,
            "flatness": p.flatness, "anisotropic": p.anisotropic}}),
        Material::Blend(b) => {
            json!({"blend": {"weight": b.weight, "materials": [material(&b.materials[0]), material(&b.materials[1])]}})
        }
        Material::Phong(Phong { kd, ks, exponent }) => {
            json!({"phong": {"kd": rgb(*kd), "ks": rgb(*ks), "exponent": exponent}})
        }
        // The factors only: textures are not exported (the reference script refuses pbr).
        Material::Pbr(p) => json!({"pbr": {"base": rgb(p.base), "metallic": p.metallic,
            "alpha": p.alpha, "f0": rgb(p.f0), "specular": p.specular,
            "clearcoat": p.clearcoat, "clearcoat_alpha": p.clearcoat_alpha}}),
        // σs is the reduced coefficient: an isotropic medium (g = 0) with it scatters alike.
        Material::Subsurface(m) => json!({"subsurface": {"ior": m.ior,
            "sigma_a": rgb(m.sigma_a), "sigma_s": rgb(m.sigma_s_prime)}}),
    }
}

pub fn run(a: ExportArgs) -> Result<()> {
    let name = a.scene.display().to_string();
    let desc = photonfarm_core::scene::load_file(&a.scene)?.desc;
    let dir = a.scene.parent().map(Path::to_path_buf).unwrap_or_default();
    let scene = build(&desc, &name, &DirAssets(dir.clone()))?;
    let o = scene.world_origin;
    let world = |p: photonfarm_core::Vec3| {
        let w = o + p.as_dvec3();
        json!([w.x, w.y, w.z])
    };
    let mut triangles: Vec<Vec<Value>> = vec![Vec::new(); scene.objects.len()];
    let mut normals: Vec<Vec<Value>> = vec![Vec::new(); scene.objects.len()];
    let mut spheres: Vec<Vec<Value>> = vec![Vec::new(); scene.objects.len()];
    // Instances are written out as copies: the reader wants every triangle in world space.
    let inst = &scene.instances;
    let placed = inst.list.iter().enumerate().flat_map(|(k, i)| {
        (0..inst.groups[i.group as usize].prims.len())
            .map(move |id| inst.world_primitive(k as u32, id as u32))
    });
    for prim in scene.bvh.prims.iter().copied().chain(placed) {
        let i = prim.object as usize;
        match prim.shape {
            Shape::Triangle { p, n } => {
                triangles[i].push(json!([world(p[0]), world(p[1]), world(p[2])]));
                if let Some(n) = n {
                    normals[i].push(json!(n.map(|v| [v.x, v.y, v.z])));
                }
            }
            Shape::Sphere { center, radius } => {
                spheres[i].push(json!({"center": world(center), "radius": radius}))
            }
        }
    }
    let objects: Vec<Value> = scene
        .objects
        .iter()
        .enumerate()
        .map(|(i, ob)| {
            let emission = ob.light.and_then(|l| match &scene.lights[l as usize] {
                Light::Area(a) => Some(rgb(a.radiance)),
                _ => None,
            });
            json!({
                "name": ob.name,
                "material": scene.material_names[ob.material as usize],
                "two_sided": ob.two_sided,
                "emission": emission,
                "triangles": triangles[i],
                "vertex_normals": if normals[i].len() == triangles[i].len() && !normals[i].is_empty() { Value::Array(normals[i].clone()) } else { Value::Null },
                "spheres": spheres[i],
            })
        })
        .collect();
    let lights = lights(&scene, &desc, &dir, &world);
    let materials: serde_json::Map<String, Value> = scene
        .material_names
        .iter()
        .zip(&scene.materials)
        .map(|(n, m)| (n.clone(), material(m)))
        .collect();
    let c = &desc.camera;
    let out = json!({
        "source": name,
        "camera": {"eye": c.eye, "target": c.target, "up": c.up, "fov_deg": c.fov_deg,
                   "width": c.width, "height": c.height,
                   "aperture_radius": c.aperture_radius,
                   "focus_distance": c.focus_distance.unwrap_or((c.target - c.eye).length())},
        "max_depth": desc.render.max_depth,
        "background": rgb(scene.background),
        "materials": materials,
        "objects": objects,
        "lights": lights,
    });
    let text = serde_json::to_string_pretty(&out)?;
    match &a.output {
        Some(p) => std::fs::write(p, text).with_context(|| format!("cannot write {}", p.display())),
        None => {
            println!("{text}");
            Ok(())
        }
    }
}

/// The scene's point, spot and directional lights, and the environments from the description
/// (their file and rotation), in world space.
fn lights(
    scene: &photonfarm_core::scene::Scene,
    desc: &photonfarm_core::scene::format::SceneDesc,
    dir: &Path,
    world: &dyn Fn(photonfarm_core::Vec3) -> Value,
) -> Vec<Value> {
    scene
        .lights
        .iter()
        .filter_map(|l| match l {
            Light::Point { p, intensity } => {
                Some(json!({"point": {"position": world(*p), "intensity": rgb(*intensity)}}))
            }
            Light::Spot { p, .. } => Some(json!({"spot": {"position": world(*p)}})),
            // The position only, as for spots: the reference script refuses both.
            Light::Projector(pr) => Some(json!({"projector": {"position": world(pr.p)}})),
            Light::Directional { w, irradiance, .. } => Some(
                json!({"directional": {"direction": [w.x, w.y, w.z], "irradiance": rgb(*irradiance)}}),
            ),
            // Written from the description below (its file and rotation).
            Light::Area(_) | Light::Environment { .. } => None,
        })
        .chain(desc.lights.iter().filter_map(|l| match l {
            LightDesc::Environment {
                radiance,
                map,
                scale,
                transform,
            } => {
                let m = photonfarm_core::scene::transform_matrix(transform).ok()?;
                let r = glam::Mat3::from_mat4(m);
                let map = map.as_ref().map(|f| dir.join(f).display().to_string());
                Some(json!({"environment": {
                    "radiance": radiance.map(rgb), "map": map, "scale": rgb(*scale),
                    "to_world": r.transpose().to_cols_array_2d(),
                }}))
            }
            _ => None,
        }))
        .collect()
}
