//! Scene analysis: which parts of the algorithm a scene calls for, decided
//! before any photon is shot, each with the reason. A table of effect → pass;
//! later passes (media, subsurface) add rows.

use crate::photon::PhotonSettings;
use crate::scene::format::{EffectOverrides, Toggle};
use crate::scene::Scene;
use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Decision {
    pub effect: &'static str,
    pub enabled: bool,
    pub reason: String,
}

const PROJECTION: &str = "caustic projection maps";

/// Adds the caustic pass's yield (stored / emitted paths) to the projection-map decision, so
/// the render summary and the job record show what projection bought.
pub fn note_caustic_yield(effects: &mut [Decision], stats: &crate::photon::shoot::ShootStats) {
    if let Some(d) = effects.iter_mut().find(|d| d.effect == PROJECTION) {
        d.reason = format!(
            "{}; {:.1}% of {} emitted paths stored a caustic photon",
            d.reason,
            100.0 * stats.yield_fraction(),
            stats.emitted
        );
    }
}

/// What the scene holds, as far as the passes care.
struct Facts {
    has_lights: bool,
    has_specular: bool,
    has_diffuse: bool,
    lambertian: bool,
    translucent: usize,
}

type Verdict = (bool, String);

/// An `auto` verdict, or the user's override of it.
fn forced(t: Toggle, auto: Verdict) -> Verdict {
    match t {
        Toggle::Auto => auto,
        Toggle::On => (true, format!("forced on (the analysis says: {})", auto.1)),
        Toggle::Off => (false, "forced off".to_string()),
    }
}

/// Decides the passes and turns off the photon budgets of those not needed.
pub fn analyze(
    scene: &Scene,
    ps: &mut PhotonSettings,
    max_depth: u32,
    overrides: EffectOverrides,
) -> Vec<Decision> {
    let used = |pred: &dyn Fn(&crate::materials::Material) -> bool| {
        scene
            .objects
            .iter()
            .any(|o| pred(&scene.materials[o.material as usize]))
    };
    let facts = Facts {
        has_lights: !scene.light_distr.is_empty(),
        has_specular: used(&|m| m.has_delta_lobe() || m.is_traced()),
        has_diffuse: used(&|m| m.has_diffuse_component()),
        lambertian: used(&|m| m.is_lambertian()),
        translucent: crate::photon::subsurface::translucent_objects(scene).len(),
    };
    let mut out = Vec::new();
    let caustics = caustic_verdict(ps, &facts, overrides.caustics);
    if !caustics.0 {
        ps.caustic_photons = 0;
    }
    out.push(Decision {
        effect: "caustic map",
        enabled: caustics.0,
        reason: caustics.1,
    });
    let gather = gather_verdict(ps, &facts, max_depth, overrides.final_gather);
    let subsurface = subsurface_verdict(ps, &facts);
    if !subsurface.0 {
        ps.subsurface_points = 0;
    }
    if !gather.0 {
        if !subsurface.0 {
            ps.global_photons = 0;
        }
        ps.gather_rays = 0;
    }
    out.push(Decision {
        effect: "global map + final gathering",
        enabled: gather.0,
        reason: gather.1,
    });
    if caustics.0 {
        out.push(Decision {
            effect: PROJECTION,
            enabled: ps.caustic_projection,
            reason: if ps.caustic_projection {
                "caustic photons are emitted toward perfect specular objects only".to_string()
            } else {
                "turned off (render.integrator.pm.caustic_projection or --projection off)"
                    .to_string()
            },
        });
    }
    let cache = cache_verdict(ps, &facts, gather.0);
    ps.ic.enabled = cache.0;
    out.push(Decision {
        effect: "irradiance cache",
        enabled: cache.0,
        reason: cache.1,
    });
    out.push(Decision {
        effect: "subsurface scattering",
        enabled: subsurface.0,
        reason: subsurface.1,
    });
    out
}

/// The caustic map: it needs light → specular → diffuse paths.
fn caustic_verdict(ps: &PhotonSettings, f: &Facts, toggle: Toggle) -> Verdict {
    let auto = if ps.caustic_photons == 0 {
        return (false, "caustic photon budget is 0".to_string());
    } else if !f.has_lights {
        (false, "no light has power".to_string())
    } else if !f.has_specular {
        (
            false,
            "no perfect specular surface: light → specular → diffuse paths cannot exist"
                .to_string(),
        )
    } else if !f.has_diffuse {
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
    forced(toggle, auto)
}

/// The global map and final gathering: they need an indirect diffuse bounce.
fn gather_verdict(ps: &PhotonSettings, f: &Facts, max_depth: u32, toggle: Toggle) -> Verdict {
    let auto = if ps.global_photons == 0 {
        return (false, "global photon budget is 0".to_string());
    } else if ps.gather_rays == 0 {
        return (false, "gather_rays is 0".to_string());
    } else if !f.has_lights {
        (false, "no light has power".to_string())
    } else if !f.has_diffuse {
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
    forced(toggle, auto)
}

/// The subsurface pass lights its point clouds from the global map, with or without final
/// gathering.
fn subsurface_verdict(ps: &PhotonSettings, f: &Facts) -> Verdict {
    if f.translucent == 0 {
        (false, "no translucent (subsurface) material".to_string())
    } else if ps.subsurface_points == 0 {
        (false, "subsurface point budget is 0".to_string())
    } else if ps.global_photons == 0 || !f.has_lights {
        (
            false,
            "no global photons to light the point cloud: translucent surfaces use the profile's local limit"
                .to_string(),
        )
    } else {
        (
            true,
            format!(
                "{} translucent object(s): {} irradiance points from the global map, diffusion profile through a hierarchy (ε = {})",
                f.translucent, ps.subsurface_points, ps.subsurface_error
            ),
        )
    }
}

/// The irradiance cache: records of irradiance, which Lambertian surfaces reflect.
fn cache_verdict(ps: &PhotonSettings, f: &Facts, gather: bool) -> Verdict {
    if !gather {
        (false, "no final gathering to cache".to_string())
    } else if !f.lambertian {
        (
            false,
            "no Lambertian surface: records hold irradiance, which only those reflect".to_string(),
        )
    } else {
        match ps.ic.requested {
            Toggle::On => (
                true,
                "requested; Lambertian surfaces interpolate cached irradiance".to_string(),
            ),
            Toggle::Off => (false, "turned off".to_string()),
            Toggle::Auto => (
                true,
                "Lambertian surfaces and final gathering: records interpolate irradiance between gathers"
                    .to_string(),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{build, parse, DirAssets};

    fn scene(specular: bool, effects: &str) -> (Scene, PhotonSettings, EffectOverrides) {
        let extra = if specular {
            r#", { "shape": { "sphere": { "center": [0, 0, 0], "radius": 0.2 } }, "material": "glass" }"#
        } else {
            ""
        };
        let src = format!(
            r#"{{ "camera": {{ "eye": [0, 0, 0.9], "target": [0, 0, 0], "fov_deg": 60, "width": 4, "height": 4 }},
               "render": {{ "effects": {effects} }},
               "materials": {{ "w": {{ "diffuse": {{ "albedo": [0.5, 0.5, 0.5] }} }}, "glass": {{ "dielectric": {{ "ior": 1.5 }} }} }},
               "objects": [ {{ "shape": {{ "box": {{}} }}, "material": "w", "transform": {{ "scale": [-1, 1, 1] }} }} {extra} ],
               "lights": [ {{ "point": {{ "position": [0, 0.5, 0], "intensity": [1, 1, 1] }} }} ] }}"#
        );
        let desc = parse(&src, "t").unwrap();
        let scene = build(&desc, "t", &DirAssets(".".into())).unwrap();
        let ps = PhotonSettings::from_desc(&Default::default(), &scene);
        (scene, ps, desc.render.effects)
    }

    #[test]
    fn analysis_follows_the_scene_and_the_overrides() {
        let (s, mut ps, o) = scene(false, "{}");
        let d = analyze(&s, &mut ps, 8, o);
        assert_eq!(ps.caustic_photons, 0);
        assert!(!d[0].enabled && d[0].reason.contains("specular"));
        assert!(d[1].enabled);

        let (s, mut ps, o) = scene(true, "{}");
        let d = analyze(&s, &mut ps, 8, o);
        assert!(d[0].enabled);
        assert!(ps.caustic_photons > 0);
        assert!(d[2].effect == PROJECTION && d[2].enabled);
        let stats = crate::photon::shoot::ShootStats {
            emitted: 1000,
            stored: 905,
            ..Default::default()
        };
        let mut d = d;
        note_caustic_yield(&mut d, &stats);
        assert!(d[2]
            .reason
            .ends_with("90.5% of 1000 emitted paths stored a caustic photon"));

        let (s, mut ps, o) = scene(true, r#"{ "caustics": "off", "final_gather": "off" }"#);
        let d = analyze(&s, &mut ps, 8, o);
        assert!(!d[0].enabled && !d[1].enabled && d[0].reason == "forced off");
        assert_eq!(
            (ps.caustic_photons, ps.global_photons, ps.gather_rays),
            (0, 0, 0)
        );

        let (s, mut ps, o) = scene(false, r#"{ "caustics": "on" }"#);
        let d = analyze(&s, &mut ps, 8, o);
        assert!(d[0].enabled && d[0].reason.starts_with("forced on"));

        // max_depth 1: no indirect light possible.
        let (s, mut ps, o) = scene(false, "{}");
        assert!(!analyze(&s, &mut ps, 1, o)[1].enabled);
    }
}
