//! Scene analysis: which parts of the algorithm a scene calls for, decided
//! before any photon is shot, each with the reason. A table of effect → pass;
//! later passes (media, subsurface) add rows.

use crate::photon::PhotonSettings;
use crate::scene::Scene;
use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Decision {
    pub effect: &'static str,
    pub enabled: bool,
    pub reason: String,
}

/// Decides the passes and turns off the photon budgets of those not needed.
pub fn analyze(scene: &Scene, ps: &mut PhotonSettings, max_depth: u32) -> Vec<Decision> {
    let used = |pred: &dyn Fn(&crate::bsdf::Material) -> bool| {
        scene
            .objects
            .iter()
            .any(|o| pred(&scene.materials[o.material as usize]))
    };
    let has_lights = !scene.light_distr.is_empty();
    let has_specular = used(&|m| m.is_delta());
    let has_diffuse = used(&|m| m.has_diffuse_component());
    let mut out = Vec::new();

    let caustics = if ps.caustic_photons == 0 {
        (false, "caustic photon budget is 0".to_string())
    } else if !has_lights {
        (false, "no light has power".to_string())
    } else if !has_specular {
        (
            false,
            "no perfect specular surface: light → specular → diffuse paths cannot exist"
                .to_string(),
        )
    } else if !has_diffuse {
        (
            false,
            "no diffuse or glossy surface to store caustic photons on".to_string(),
        )
    } else {
        (
            true,
            "specular surfaces and diffuse receivers are present".to_string(),
        )
    };
    if !caustics.0 {
        ps.caustic_photons = 0;
    }
    out.push(Decision {
        effect: "caustic map",
        enabled: caustics.0,
        reason: caustics.1,
    });

    let gather = if ps.global_photons == 0 {
        (false, "global photon budget is 0".to_string())
    } else if ps.gather_rays == 0 {
        (false, "gather_rays is 0".to_string())
    } else if !has_lights {
        (false, "no light has power".to_string())
    } else if !has_diffuse {
        (
            false,
            "no diffuse or glossy surface: indirect diffuse light cannot exist".to_string(),
        )
    } else if max_depth < 2 {
        (
            false,
            format!("max_depth {max_depth} < 2 allows no indirect bounce"),
        )
    } else {
        (
            true,
            "diffuse surfaces and max_depth ≥ 2 allow indirect light".to_string(),
        )
    };
    if !gather.0 {
        ps.global_photons = 0;
        ps.gather_rays = 0;
    }
    out.push(Decision {
        effect: "global map + final gathering",
        enabled: gather.0,
        reason: gather.1,
    });
    out
}
