//! The command line's settings over the scene's: the integrator switch and the flags that
//! belong to one integrator (refused with a message for the others), then the shared ones.

use super::RenderArgs;
use anyhow::{bail, Result};
use photonfarm_core::scene::format::{PmDesc, SceneDesc};

/// `--integrator` and the flags of one integrator family: pm's, the merging integrators'
/// (`--radius`, `--alpha`), `--iterations`, and the bidirectional family's 1 spp default.
pub(super) fn apply_integrator_flags(d: &mut SceneDesc, a: &RenderArgs) -> Result<()> {
    use photonfarm_core::integrators::registry;
    use photonfarm_core::scene::format::{PpmDesc, VcmDesc};
    // A scene's spp is meant for its own integrator. bpt, bpm and vcm trace one light path per
    // camera sample and merge against all of an iteration's paths, so an iteration's cost grows
    // with the square of its spp: chosen on the command line, they take 1 spp per iteration
    // unless --spp says otherwise.
    let per_sample = |name: &str| registry::lookup(name).is_some_and(|r| r.light_path_per_sample);
    let switched_to_bidirectional = a
        .integrator
        .as_deref()
        .is_some_and(|n| per_sample(n) && !per_sample(d.render.integrator.name()));
    if let Some(name) = a.integrator.as_deref() {
        d.render
            .integrator
            .switch_to(name)
            .map_err(anyhow::Error::msg)?;
    }
    if d.render.integrator.pm().is_none() {
        let is_ppm = d.render.integrator.params_as::<PpmDesc>().is_some();
        let pm_only = [
            ("--photons", a.photons.is_some() && !is_ppm),
            ("--caustic-photons", a.caustic_photons.is_some()),
            ("--global-radius", a.global_radius.is_some()),
            ("--caustic-radius", a.caustic_radius.is_some()),
            ("--k", a.k.is_some()),
            ("--caustic-k", a.caustic_k.is_some()),
            ("--gather-rays", a.gather_rays.is_some()),
            ("--precomputed", a.precomputed.is_some()),
            ("--projection", a.projection.is_some()),
            ("--irradiance-cache", a.irradiance_cache.is_some()),
            ("--ic-error", a.ic_error.is_some()),
            ("--ic-rays", a.ic_rays.is_some()),
            ("--subsurface-points", a.subsurface_points.is_some()),
            ("--subsurface-error", a.subsurface_error.is_some()),
            ("--term", a.term.is_some()),
            ("--no-photons", a.no_photons),
        ];
        let name = d.render.integrator.name();
        if let Some((flag, _)) = pm_only.iter().find(|(_, given)| *given) {
            bail!("{flag} is a setting of pm (two-pass photon mapping); this render uses --integrator {name}");
        }
    }
    let merges = d.render.integrator.update::<PpmDesc>(|p| {
        if let Some(r) = a.radius {
            p.radius = Some(r);
        }
        if let Some(a) = a.alpha {
            p.alpha = a;
        }
        if let Some(n) = a.photons {
            p.photons = n;
        }
    }) || d.render.integrator.update::<VcmDesc>(|p| {
        if let Some(r) = a.radius {
            p.radius = Some(r);
        }
        if let Some(a) = a.alpha {
            p.alpha = a;
        }
    });
    if !merges {
        if let Some((flag, _)) = [
            ("--radius", a.radius.is_some()),
            ("--alpha", a.alpha.is_some()),
        ]
        .iter()
        .find(|(_, given)| *given)
        {
            bail!(
                "{flag} is a setting of the merging integrators (ppm, bpm, vcm); this render uses --integrator {}",
                d.render.integrator.name()
            );
        }
    }
    if let Some(n) = a.iterations {
        d.render.iterations = n;
    }
    let iterates = d.render.integrator.iterates();
    if a.time.is_some() && a.spp.is_some() && !iterates {
        bail!("--spp and --time: for pm and pt the budget picks spp; drop one of them");
    }
    if switched_to_bidirectional && a.spp.is_none() {
        d.render.spp = 1;
    }
    Ok(())
}

/// Command-line overrides go into the scene description itself, so the local renderer
/// and the farm (which receives the description) render exactly the same thing.
pub(super) fn apply_overrides(d: &mut SceneDesc, a: &RenderArgs) {
    let r = &mut d.render;
    if let Some(w) = a.width {
        d.camera.width = w;
    }
    if let Some(h) = a.height {
        d.camera.height = h;
    }
    macro_rules! set {
        ($target:expr; $($field:ident = $value:expr),*) => { $(if let Some(v) = $value { $target.$field = v; })* };
    }
    set!(r; spp = a.spp, max_depth = a.max_depth, seed = a.seed, tile_size = a.tile);
    if let Some(s) = &a.sampler {
        use photonfarm_core::rng::SamplerKind;
        r.sampler = if s == "independent" {
            SamplerKind::Independent
        } else {
            SamplerKind::Sobol
        };
    }
    use photonfarm_core::scene::format::Toggle;
    let toggle = |s: &str| match s {
        "on" => Toggle::On,
        "off" => Toggle::Off,
        _ => Toggle::Auto,
    };
    if let Some(c) = &a.caustics {
        r.effects.caustics = toggle(c);
    }
    if let Some(f) = &a.final_gather {
        r.effects.final_gather = toggle(f);
    }
    if a.no_caustics {
        r.effects.caustics = Toggle::Off;
    }
    if a.no_final_gather {
        r.effects.final_gather = Toggle::Off;
    }
    r.integrator.update::<PmDesc>(|pm| {
        set!(pm;
            photons = a.photons,
            caustic_photons = a.caustic_photons,
            global_k = a.k,
            caustic_k = a.caustic_k,
            gather_rays = a.gather_rays
        );
        if a.global_radius.is_some() {
            pm.global_radius = a.global_radius;
        }
        if a.caustic_radius.is_some() {
            pm.caustic_radius = a.caustic_radius;
        }
        if let Some(p) = &a.precomputed {
            pm.precomputed_radiance = p == "on";
        }
        if let Some(p) = &a.projection {
            pm.caustic_projection = p == "on";
        }
        if let Some(c) = &a.irradiance_cache {
            pm.irradiance_cache = toggle(c);
        }
        if let Some(e) = a.ic_error {
            pm.ic_error = e;
        }
        if let Some(n) = a.ic_rays {
            pm.ic_rays = n;
        }
        if let Some(n) = a.subsurface_points {
            pm.subsurface_points = n;
        }
        if let Some(e) = a.subsurface_error {
            pm.subsurface_error = e;
        }
        if a.no_photons {
            pm.photons = 0;
            pm.caustic_photons = 0;
        }
    });
}
