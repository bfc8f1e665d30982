//! The sweep's grid: each axis from the flags, a preset or the scene, and their combinations.

use super::*;

/// The values of an on/off axis: each of `on`, `off`, `both` (on, then off).
pub(super) fn on_off_both(flag: &str, values: &[String]) -> Result<Vec<bool>> {
    let mut out = Vec::new();
    for v in values {
        match v.as_str() {
            "on" => out.push(true),
            "off" => out.push(false),
            "both" => out.extend([true, false]),
            other => bail!("{flag} takes on, off or both, not `{other}`"),
        }
    }
    Ok(out)
}

pub(super) fn count(s: &str) -> Result<u32> {
    let t = s.trim().to_ascii_lowercase();
    let (num, mult) = if let Some(n) = t.strip_suffix('k') {
        (n.to_string(), 1e3)
    } else if let Some(n) = t.strip_suffix('m') {
        (n.to_string(), 1e6)
    } else {
        (t.clone(), 1.0)
    };
    let v: f64 = num
        .parse()
        .with_context(|| format!("`{s}` is not a count"))?;
    let n = v * mult;
    if !(0.0..=u32::MAX as f64).contains(&n) || n.fract() != 0.0 {
        bail!("`{s}` is not a whole count");
    }
    Ok(n as u32)
}

/// The values of each axis of a sweep: the flags', a preset's, or the scene's own.
pub(super) struct Axes {
    integrators: Vec<String>,
    iterations: Vec<u32>,
    photons: Vec<u32>,
    caustic: Vec<u32>,
    ks: Vec<u32>,
    gathers: Vec<u32>,
    pre: Vec<bool>,
    spps: Vec<u32>,
    /// (irradiance cache, error) pairs: the error only varies with the cache on.
    ic: Vec<(bool, f32)>,
    ppm_photons: u32,
    photons_given: bool,
}

/// Every combination of the axes, in axis order (pm's axes apply to pm only).
pub(super) fn grid(
    a: &SweepArgs,
    render: &photonfarm_core::scene::format::RenderDesc,
    candidates: &[String],
) -> Result<Vec<Config>> {
    let x = axes(a, render)?;
    let mut out = Vec::new();
    let auto = photonfarm_core::integrators::auto::REGISTRATION.name;
    for integrator in x.integrators.iter().filter(|i| *i != auto) {
        for &n in &x.iterations {
            if integrator == "pm" {
                pm_configs(&x, n, &mut out);
                continue;
            }
            // The pm axes do not apply; ppm takes --photons per iteration.
            let ps: Vec<u32> = match (integrator.as_str(), x.photons_given) {
                ("ppm", false) => vec![x.ppm_photons],
                ("ppm", true) => x.photons.clone(),
                _ => vec![0],
            };
            for &p in &ps {
                for &s in &x.spps {
                    out.push(Config {
                        integrator: integrator.clone(),
                        iterations: n,
                        photons: p,
                        caustic_photons: 0,
                        k: 0,
                        gather_rays: 0,
                        precomputed: false,
                        spp: s,
                        irradiance_cache: false,
                        ic_error: 0.0,
                        time_budget: 0.0,
                    });
                }
            }
        }
    }
    // auto's rows last, each followed by its candidates' for the same budget (the best
    // choice in hindsight); without --time the budget is the median of the rows before them.
    if x.integrators.iter().any(|i| i == auto) {
        let budgets = if a.time.is_empty() {
            vec![f64::NAN]
        } else {
            a.time.clone()
        };
        for (t, integrator) in budgets.into_iter().flat_map(|t| {
            std::iter::once(auto)
                .chain(candidates.iter().map(String::as_str))
                .map(move |i| (t, i))
        }) {
            out.push(Config {
                integrator: integrator.into(),
                iterations: 0,
                photons: 0,
                caustic_photons: 0,
                k: 0,
                gather_rays: 0,
                precomputed: false,
                spp: 0,
                irradiance_cache: false,
                ic_error: 0.0,
                time_budget: t,
            });
        }
    }
    Ok(out)
}

/// pm's combinations for `iterations`.
pub(super) fn pm_configs(x: &Axes, iterations: u32, out: &mut Vec<Config>) {
    for &p in &x.photons {
        for &c in &x.caustic {
            for &k in &x.ks {
                for &g in &x.gathers {
                    for &pr in &x.pre {
                        for &s in &x.spps {
                            for &(on, e) in &x.ic {
                                out.push(Config {
                                    integrator: "pm".into(),
                                    iterations,
                                    photons: p,
                                    caustic_photons: c,
                                    k,
                                    gather_rays: g,
                                    precomputed: pr,
                                    spp: s,
                                    irradiance_cache: on,
                                    ic_error: e,
                                    time_budget: 0.0,
                                });
                            }
                        }
                    }
                }
            }
        }
    }
}

pub(super) fn axes(
    a: &SweepArgs,
    render: &photonfarm_core::scene::format::RenderDesc,
) -> Result<Axes> {
    use photonfarm_core::scene::format::PpmDesc;
    let base = &render.integrator.pm().unwrap_or_default();
    let integrators = if a.integrator.is_empty() {
        vec![render.integrator.name().to_string()]
    } else {
        a.integrator.clone()
    };
    let mut iterations = a.iterations.clone();
    if iterations.contains(&0) {
        bail!("--iterations takes counts of at least 1");
    }
    if iterations.is_empty() {
        iterations.push(render.iterations);
    }
    let (mut photons, mut caustic, mut ks, mut gathers, mut pre, mut spps) = (
        a.photons
            .iter()
            .map(|s| count(s))
            .collect::<Result<Vec<_>>>()?,
        a.caustic_photons
            .iter()
            .map(|s| count(s))
            .collect::<Result<Vec<_>>>()?,
        a.k.clone(),
        a.gather_rays.clone(),
        on_off_both("--precomputed", &a.precomputed)?,
        a.spp.clone(),
    );
    match a.preset.as_deref() {
        None => {}
        Some("quick") => {
            photons = vec![10_000, 100_000];
            gathers = vec![2, 8];
            pre = vec![true, false];
        }
        Some("photons") => {
            photons = vec![10_000, 30_000, 100_000, 300_000, 1_000_000];
        }
        Some(other) => bail!("unknown preset `{other}` (quick, photons)"),
    }
    let or = |v: &mut Vec<u32>, d: u32| {
        if v.is_empty() {
            v.push(d)
        }
    };
    or(&mut photons, base.photons);
    or(&mut caustic, base.caustic_photons);
    or(&mut ks, base.global_k);
    or(&mut gathers, base.gather_rays);
    or(&mut spps, render.spp);
    if pre.is_empty() {
        pre.push(base.precomputed_radiance);
    }
    let mut caches = on_off_both("--irradiance-cache", &a.irradiance_cache)?;
    if caches.is_empty() {
        caches.push(base.irradiance_cache != photonfarm_core::scene::format::Toggle::Off);
    }
    let mut errors = a.ic_error.clone();
    if let Some(e) = errors.iter().find(|e| !(e.is_finite() && **e > 0.0)) {
        bail!("--ic-error takes positive bounds, not {e}");
    }
    if errors.is_empty() {
        errors.push(base.ic_error);
    }
    // (irradiance cache, error) pairs: the error only varies with the cache on.
    let ic: Vec<(bool, f32)> = caches
        .iter()
        .flat_map(|&on| {
            if on {
                errors.iter().map(|&e| (true, e)).collect::<Vec<_>>()
            } else {
                vec![(false, base.ic_error)]
            }
        })
        .collect();
    let ppm_photons = render
        .integrator
        .params_as::<PpmDesc>()
        .unwrap_or_default()
        .photons;
    Ok(Axes {
        integrators,
        iterations,
        photons,
        caustic,
        ks,
        gathers,
        pre,
        spps,
        ic,
        ppm_photons,
        photons_given: !a.photons.is_empty(),
    })
}
