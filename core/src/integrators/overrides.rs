//! Edits to a scene description's camera size and `render` section, applied before the
//! scene is built: the command line's flags (`render`, `submit`) and the sweep's grid points
//! are all an [`Overrides`]. They edit the description itself, so a local render and a farm
//! (which receives the description) render the same thing.
//!
//! A setting that belongs to another integrator than the one in use is not applied: it comes
//! back as an [`Unused`], which the command line refuses and the sweep ignores.

use crate::rng::SamplerKind;
use crate::scene::format::{BptDesc, LightDesc, PmDesc, PpmDesc, SceneDesc, Toggle, VcmDesc};
use glam::Vec3;

/// Settings to put over a scene's; `None` keeps the scene's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Switch to this integrator (its parameters are reset to its defaults unless the
    /// description already holds parameters of the same kind, e.g. bpm ↔ vcm).
    pub integrator: Option<String>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub spp: Option<u32>,
    pub iterations: Option<u32>,
    pub max_depth: Option<u32>,
    pub seed: Option<u64>,
    pub tile_size: Option<u32>,
    pub sampler: Option<SamplerKind>,
    pub caustics: Option<Toggle>,
    pub final_gather: Option<Toggle>,
    /// Stored photons: pm's global map, or ppm's photons per iteration.
    pub photons: Option<u32>,
    /// The merging integrators' (ppm, bpm, vcm) first radius and α.
    pub radius: Option<f32>,
    pub alpha: Option<f32>,
    /// The bidirectional integrators' (bpt, bpm, vcm) light paths per camera sample.
    pub light_paths: Option<f32>,
    /// Replaces the scene's environment light (a radiance of 0 removes it).
    pub sky: Option<Sky>,
    /// Adds a distant light.
    pub sun: Option<Sun>,
    pub pm: PmOverrides,
    /// The render runs to a time budget, so an iterating integrator's iterations are the
    /// clock's: switched to ppm, it then takes 1 spp per iteration unless spp is given.
    pub time_budget: bool,
}

/// The light from every direction: constant, or an equirectangular map (a path the scene's
/// assets resolve).
#[derive(Clone, Debug, PartialEq)]
pub enum Sky {
    Radiance(Vec3),
    Map(String),
}

/// Sunlight: travelling along `direction`, `irradiance` W·m⁻² on a surface facing it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sun {
    pub direction: Vec3,
    pub irradiance: Vec3,
}

/// pm's own settings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PmOverrides {
    pub caustic_photons: Option<u32>,
    pub global_radius: Option<f32>,
    pub caustic_radius: Option<f32>,
    pub k: Option<u32>,
    pub caustic_k: Option<u32>,
    pub gather_rays: Option<u32>,
    pub precomputed: Option<bool>,
    pub projection: Option<bool>,
    pub irradiance_cache: Option<Toggle>,
    pub ic_error: Option<f32>,
    pub ic_rays: Option<u32>,
    pub subsurface_points: Option<u32>,
    pub subsurface_error: Option<f32>,
    /// No photon maps at all (both counts 0).
    pub no_photons: bool,
}

/// A setting given for an integrator other than the one in use. Displays as the command
/// line's refusal: settings are named by their flags.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Unused {
    pub setting: &'static str,
    pub owner: &'static str,
    pub integrator: String,
}

impl std::fmt::Display for Unused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "--{} is a setting of {}; this render uses --integrator {}",
            self.setting, self.owner, self.integrator
        )
    }
}

const PM: &str = "pm (two-pass photon mapping)";
const MERGING: &str = "the merging integrators (ppm, bpm, vcm)";
const BIDIRECTIONAL: &str = "the bidirectional integrators (bpt, bpm, vcm)";

impl PmOverrides {
    /// The settings given, by flag name.
    fn given(&self) -> impl Iterator<Item = &'static str> {
        [
            ("caustic-photons", self.caustic_photons.is_some()),
            ("global-radius", self.global_radius.is_some()),
            ("caustic-radius", self.caustic_radius.is_some()),
            ("k", self.k.is_some()),
            ("caustic-k", self.caustic_k.is_some()),
            ("gather-rays", self.gather_rays.is_some()),
            ("precomputed", self.precomputed.is_some()),
            ("projection", self.projection.is_some()),
            ("irradiance-cache", self.irradiance_cache.is_some()),
            ("ic-error", self.ic_error.is_some()),
            ("ic-rays", self.ic_rays.is_some()),
            ("subsurface-points", self.subsurface_points.is_some()),
            ("subsurface-error", self.subsurface_error.is_some()),
            ("no-photons", self.no_photons),
        ]
        .into_iter()
        .filter_map(|(name, given)| given.then_some(name))
    }

    fn apply(&self, pm: &mut PmDesc) {
        macro_rules! set {
            ($($field:ident = $value:expr),*) => { $(if let Some(v) = $value { pm.$field = v; })* };
        }
        set!(
            caustic_photons = self.caustic_photons,
            global_k = self.k,
            caustic_k = self.caustic_k,
            gather_rays = self.gather_rays,
            precomputed_radiance = self.precomputed,
            caustic_projection = self.projection,
            irradiance_cache = self.irradiance_cache,
            ic_error = self.ic_error,
            ic_rays = self.ic_rays,
            subsurface_points = self.subsurface_points,
            subsurface_error = self.subsurface_error
        );
        if self.global_radius.is_some() {
            pm.global_radius = self.global_radius;
        }
        if self.caustic_radius.is_some() {
            pm.caustic_radius = self.caustic_radius;
        }
        if self.no_photons {
            pm.photons = 0;
            pm.caustic_photons = 0;
        }
    }
}

impl Overrides {
    /// Whether switching from integrator `from` to `to` sets 1 spp per iteration (unless spp
    /// is given, which `apply` sets after). A scene's spp is meant for its own integrator.
    /// bpt, bpm and vcm trace one light path per camera sample and merge against all of an
    /// iteration's paths, so an iteration's cost grows with the square of its spp. ppm under
    /// a time budget: each iteration shrinks the radius and adds a photon pass, so more
    /// iterations of fewer samples each cut both bias and photon noise; at 15 s (256², 1 spp
    /// against the scene's 16 per iteration) its RMSE [0,1] fell 1.28–1.46× on sds-lamp,
    /// cornell-spheres, cornell-box and glass-point (docs/PERFORMANCE.md).
    fn switch_takes_one_spp(&self, from: &str, to: &str) -> bool {
        use super::registry;
        let per_sample =
            |name: &str| registry::lookup(name).is_some_and(|r| r.light_path_per_sample);
        let to_ppm = self.time_budget && to == super::ppm::REGISTRATION.name && from != to;
        (per_sample(to) && !per_sample(from)) || to_ppm
    }

    /// Applies every setting that the (possibly switched) integrator takes; returns the
    /// others, in flag order. An unknown integrator name is an error.
    pub fn apply(&self, d: &mut SceneDesc) -> Result<Vec<Unused>, String> {
        if let Some(name) = &self.integrator {
            let one_spp = self.switch_takes_one_spp(d.render.integrator.name(), name);
            d.render.integrator.switch_to(name)?;
            if one_spp {
                d.render.spp = 1;
            }
        }
        let integrator = d.render.integrator.name().to_string();
        let mut unused = Vec::new();
        let mut refuse = |setting, owner| {
            unused.push(Unused {
                setting,
                owner,
                integrator: integrator.clone(),
            })
        };
        let r = &mut d.render;
        let pm = r.integrator.update::<PmDesc>(|pm| {
            self.pm.apply(pm);
            if let Some(n) = self.photons {
                if !self.pm.no_photons {
                    pm.photons = n;
                }
            }
        });
        let merging = |p: &mut Option<f32>, a: &mut f32| {
            if self.radius.is_some() {
                *p = self.radius;
            }
            if let Some(alpha) = self.alpha {
                *a = alpha;
            }
        };
        let ppm = r.integrator.update::<PpmDesc>(|p| {
            merging(&mut p.radius, &mut p.alpha);
            if let Some(n) = self.photons {
                p.photons = n;
            }
        });
        let vcm = !ppm
            && r.integrator.update::<VcmDesc>(|p| {
                merging(&mut p.radius, &mut p.alpha);
                if self.light_paths.is_some() {
                    p.light_paths = self.light_paths;
                }
            });
        let bpt = r.integrator.update::<BptDesc>(|p| {
            if self.light_paths.is_some() {
                p.light_paths = self.light_paths;
            }
        });
        if !(vcm || bpt) && self.light_paths.is_some() {
            refuse("light-paths", BIDIRECTIONAL);
        }
        if !pm {
            if self.photons.is_some() && !ppm {
                refuse("photons", PM);
            }
            for setting in self.pm.given() {
                refuse(setting, PM);
            }
        }
        if !(ppm || vcm) {
            for (setting, given) in [("radius", self.radius), ("alpha", self.alpha)] {
                if given.is_some() {
                    refuse(setting, MERGING);
                }
            }
        }
        macro_rules! set {
            ($target:expr; $($field:ident = $value:expr),*) => { $(if let Some(v) = $value { $target.$field = v; })* };
        }
        set!(r;
            spp = self.spp,
            iterations = self.iterations,
            max_depth = self.max_depth,
            seed = self.seed,
            tile_size = self.tile_size,
            sampler = self.sampler
        );
        set!(r.effects; caustics = self.caustics, final_gather = self.final_gather);
        set!(d.camera; width = self.width, height = self.height);
        self.apply_lights(d);
        Ok(unused)
    }

    /// `sky` replaces the environment light (0 removes it); `sun` adds a distant light.
    fn apply_lights(&self, d: &mut SceneDesc) {
        if let Some(sky) = &self.sky {
            d.lights
                .retain(|l| !matches!(l, LightDesc::Environment { .. }));
            let (radiance, map) = match sky {
                Sky::Radiance(r) => (Some(*r), None),
                Sky::Map(m) => (None, Some(m.clone())),
            };
            if radiance != Some(Vec3::ZERO) {
                d.lights.push(LightDesc::Environment {
                    radiance,
                    map,
                    scale: Vec3::ONE,
                    transform: None,
                });
            }
        }
        if let Some(sun) = self.sun {
            d.lights.push(LightDesc::Directional {
                direction: sun.direction,
                irradiance: sun.irradiance,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn desc() -> SceneDesc {
        crate::scene::parse(
            include_str!("../../../scenes/cornell-box.json"),
            "cornell-box.json",
        )
        .expect("test scene parses")
    }

    #[test]
    fn settings_of_another_integrator_come_back_unused_and_are_not_applied() {
        let mut d = desc();
        let before = d.clone();
        let o = Overrides {
            integrator: Some("vcm".into()),
            photons: Some(5),
            radius: Some(0.25),
            pm: PmOverrides {
                k: Some(7),
                ..Default::default()
            },
            ..Default::default()
        };
        let unused = o.apply(&mut d).unwrap();
        let names: Vec<_> = unused.iter().map(|u| u.setting).collect();
        assert_eq!(names, ["photons", "k"]);
        assert_eq!(
            unused[1].to_string(),
            "--k is a setting of pm (two-pass photon mapping); this render uses --integrator vcm"
        );
        assert_eq!(d.render.integrator.name(), "vcm");
        assert_eq!(
            d.render.integrator.params_as::<VcmDesc>().unwrap().radius,
            Some(0.25)
        );
        // Switched to a per-sample-light-path integrator: 1 spp unless told.
        assert_eq!((before.render.spp, d.render.spp), (16, 1));
    }

    /// Switched to ppm with a time budget, 1 spp per iteration unless spp is given; without a
    /// budget, or in a scene that is ppm already, the scene's.
    #[test]
    fn ppm_under_a_time_budget_takes_one_spp_per_iteration_unless_told() {
        let spp_of = |o: Overrides, d: &mut SceneDesc| {
            o.apply(d).unwrap();
            d.render.spp
        };
        let switch = |time_budget, spp| Overrides {
            integrator: Some("ppm".into()),
            spp,
            time_budget,
            ..Default::default()
        };
        assert_eq!(desc().render.spp, 16);
        assert_eq!(spp_of(switch(true, None), &mut desc()), 1);
        assert_eq!(spp_of(switch(true, Some(4)), &mut desc()), 4);
        assert_eq!(spp_of(switch(false, None), &mut desc()), 16);
        // A ppm scene keeps its own spp under a budget.
        let mut ppm = desc();
        spp_of(switch(false, None), &mut ppm);
        assert_eq!(spp_of(switch(true, None), &mut ppm), 16);
        // pm, which does not iterate, keeps the scene's under a budget (its plan picks spp).
        let pm = Overrides {
            integrator: Some("pm".into()),
            time_budget: true,
            ..Default::default()
        };
        assert_eq!(spp_of(pm, &mut desc()), 16);
    }

    /// `--light-paths` sets bpt's, bpm's and vcm's share and is refused for the others.
    #[test]
    fn light_paths_apply_to_the_bidirectional_integrators_only() {
        use crate::scene::format::BptDesc;
        for (name, applied) in [
            ("bpt", true),
            ("vcm", true),
            ("bpm", true),
            ("pm", false),
            ("pt", false),
            ("lt", false),
            ("ppm", false),
        ] {
            let mut d = desc();
            let o = Overrides {
                integrator: Some(name.into()),
                light_paths: Some(0.5),
                ..Default::default()
            };
            let unused = o.apply(&mut d).unwrap();
            let share = match name {
                "bpt" => {
                    d.render
                        .integrator
                        .params_as::<BptDesc>()
                        .unwrap()
                        .light_paths
                }
                "bpm" | "vcm" => {
                    d.render
                        .integrator
                        .params_as::<VcmDesc>()
                        .unwrap()
                        .light_paths
                }
                _ => None,
            };
            assert_eq!(share, applied.then_some(0.5), "{name}");
            let refused: Vec<_> = unused.iter().map(|u| u.setting).collect();
            assert_eq!(refused.is_empty(), applied, "{name}: {refused:?}");
        }
    }

    #[test]
    fn pm_settings_apply_to_pm_and_an_explicit_spp_wins() {
        let mut d = desc();
        let o = Overrides {
            spp: Some(3),
            width: Some(20),
            photons: Some(1234),
            pm: PmOverrides {
                k: Some(7),
                irradiance_cache: Some(Toggle::Off),
                ..Default::default()
            },
            radius: Some(1.0),
            ..Default::default()
        };
        let unused = o.apply(&mut d).unwrap();
        assert_eq!(unused.len(), 1, "{unused:?}");
        assert_eq!(unused[0].setting, "radius");
        let pm = d.render.integrator.pm().unwrap();
        assert_eq!(
            (pm.photons, pm.global_k, pm.irradiance_cache),
            (1234, 7, Toggle::Off)
        );
        assert_eq!(
            (d.render.spp, d.camera.width, d.camera.height),
            (3, 20, 256)
        );
        let mut v = desc();
        let o = Overrides {
            integrator: Some("bpt".into()),
            spp: Some(4),
            ..Default::default()
        };
        o.apply(&mut v).unwrap();
        assert_eq!(v.render.spp, 4);
    }

    #[test]
    fn a_sky_replaces_the_environment_and_a_sun_is_added() {
        let mut d = desc();
        let lights = d.lights.len();
        let sky = |r: f32| Overrides {
            sky: Some(Sky::Radiance(Vec3::splat(r))),
            ..Default::default()
        };
        let envs = |d: &SceneDesc| {
            d.lights
                .iter()
                .filter(|l| matches!(l, LightDesc::Environment { .. }))
                .count()
        };
        sky(2.0).apply(&mut d).unwrap();
        sky(0.5).apply(&mut d).unwrap();
        assert_eq!((envs(&d), d.lights.len()), (1, lights + 1));
        Overrides {
            sky: Some(Sky::Radiance(Vec3::ZERO)),
            sun: Some(Sun {
                direction: -Vec3::Y,
                irradiance: Vec3::splat(3.0),
            }),
            ..Default::default()
        }
        .apply(&mut d)
        .unwrap();
        assert_eq!(envs(&d), 0);
        assert!(matches!(
            d.lights.last(),
            Some(LightDesc::Directional { direction, .. }) if *direction == -Vec3::Y
        ));
    }

    #[test]
    fn bpm_and_vcm_keep_their_parameters_across_a_switch_for_every_caller() {
        let mut d = desc();
        Overrides {
            integrator: Some("vcm".into()),
            radius: Some(0.125),
            ..Default::default()
        }
        .apply(&mut d)
        .unwrap();
        Overrides {
            integrator: Some("bpm".into()),
            ..Default::default()
        }
        .apply(&mut d)
        .unwrap();
        assert_eq!(d.render.integrator.name(), "bpm");
        assert_eq!(
            d.render.integrator.params_as::<VcmDesc>().unwrap().radius,
            Some(0.125)
        );
        let err = Overrides {
            integrator: Some("nope".into()),
            ..Default::default()
        }
        .apply(&mut d)
        .unwrap_err();
        assert!(err.contains("unknown integrator"), "{err}");
    }
}
