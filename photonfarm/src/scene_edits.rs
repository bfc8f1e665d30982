//! The command line's edits to a scene (`render` and `submit` share them): flags that
//! become core's typed [`Overrides`], applied to the scene description before it is built
//! or sent, so the farm renders exactly what a local render would.

use anyhow::{bail, Result};
use clap::Args;
use photonfarm_core::integrators::{Overrides, PmOverrides, Sky, Sun};
use photonfarm_core::rng::SamplerKind;
use photonfarm_core::scene::format::{SceneDesc, Toggle};
use std::path::Path;

#[derive(Args, Debug, Default, Clone)]
pub struct SceneEdits {
    /// Light from every direction, replacing the scene's environment: a radiance (`1`, or
    /// `0.8,0.9,1`; `0` removes the environment) or an equirectangular map (.exr, .hdr).
    /// A glTF file without lights gets `--sky 1` unless told otherwise.
    #[arg(long, value_name = "RGB|FILE")]
    pub sky: Option<String>,
    /// Sunlight added to the scene: X,Y,Z,R,G,B is the direction it travels (0,-1,0 falls
    /// straight down) and its irradiance in W/m² on a surface facing it.
    #[arg(long, value_name = "X,Y,Z,R,G,B", value_parser = parse_sun, allow_hyphen_values = true)]
    pub sun: Option<Sun>,
    /// Override the image width.
    #[arg(long)]
    pub width: Option<u32>,
    /// Override the image height.
    #[arg(long)]
    pub height: Option<u32>,
    /// Samples per pixel (overrides the scene's render.spp); per iteration for progressive
    /// renders. With --time only for the progressive integrators (for pm and pt the budget
    /// picks spp).
    #[arg(long)]
    pub spp: Option<u32>,
    /// The integrator: pm (photon mapping, the default), pt (path tracing), lt (light
    /// tracing: light paths connected to the camera; spp light paths per pixel), ppm
    /// (progressive photon mapping: a fresh map per iteration, shrinking radius), bpt
    /// (bidirectional path tracing), bpm (bidirectional photon mapping: merging at every
    /// camera vertex) or vcm (vertex connection and merging: bpt and bpm in one MIS).
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(photonfarm_core::integrators::registry::names()))]
    pub integrator: Option<String>,
    /// ppm, bpm, vcm: the first iteration's merge radius (scene units).
    #[arg(long)]
    pub radius: Option<f32>,
    /// ppm, bpm, vcm: α of the radius schedule rᵢ = r₁ · i^((α−1)/2), in (0, 1).
    #[arg(long)]
    pub alpha: Option<f32>,
    /// bpt, bpm, vcm: light paths per iteration per camera sample, in (0, 1] (default: vcm
    /// 0.25, bpt 0.5, bpm 1).
    #[arg(long)]
    pub light_paths: Option<f32>,
    /// Maximum number of scattering events per camera path.
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Random seed (overrides render.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Tile edge in pixels.
    #[arg(long)]
    pub tile: Option<u32>,
    /// Camera sample numbers: sobol (padded Owen-scrambled Sobol per pixel, the default) or
    /// independent (hash streams).
    #[arg(long, value_parser = ["sobol", "independent"])]
    pub sampler: Option<String>,
    /// Stored photons in the global map (overrides render.photons; 0 disables final gathering).
    #[arg(long, value_parser = parse_count)]
    pub photons: Option<u32>,
    /// Stored photons in the caustic map (overrides render.caustic_photons).
    #[arg(long, value_parser = parse_count)]
    pub caustic_photons: Option<u32>,
    /// Largest search radius of global-map estimates (scene units).
    #[arg(long)]
    pub global_radius: Option<f32>,
    /// Largest search radius of caustic estimates (scene units).
    #[arg(long)]
    pub caustic_radius: Option<f32>,
    /// Nearest photons per global-map estimate.
    #[arg(long)]
    pub k: Option<u32>,
    /// Nearest photons per caustic estimate.
    #[arg(long)]
    pub caustic_k: Option<u32>,
    /// Final-gather rays per camera hit.
    #[arg(long)]
    pub gather_rays: Option<u32>,
    /// Precomputed radiance at gather hits: on or off.
    #[arg(long, value_parser = ["on", "off"])]
    pub precomputed: Option<String>,
    /// Projection maps: emit caustic photons toward specular objects only (on) or everywhere (off).
    #[arg(long, value_parser = ["on", "off"])]
    pub projection: Option<String>,
    /// Irradiance caching of final gathering on Lambertian surfaces: on, off or auto (the
    /// scene analysis turns it on wherever final gathering meets a Lambertian surface).
    #[arg(long, value_parser = ["on", "off", "auto"])]
    pub irradiance_cache: Option<String>,
    /// Ward's error bound a of the irradiance cache (smaller: more records, less error).
    #[arg(long)]
    pub ic_error: Option<f32>,
    /// Gather rays per irradiance record (default: the scene's, or with --time 64 per second).
    #[arg(long)]
    pub ic_rays: Option<u32>,
    /// Irradiance points over the translucent (subsurface) objects.
    #[arg(long)]
    pub subsurface_points: Option<u32>,
    /// Error bound ε of the subsurface hierarchy (0: sum every point).
    #[arg(long)]
    pub subsurface_error: Option<f32>,
    /// Direct and specular light only: no photon maps at all.
    #[arg(long)]
    pub no_photons: bool,
    /// Caustic map: auto (the scene analysis decides), on or off.
    #[arg(long, value_parser = ["auto", "on", "off"])]
    pub caustics: Option<String>,
    /// Final gathering (global map): auto, on or off.
    #[arg(long, value_parser = ["auto", "on", "off"])]
    pub final_gather: Option<String>,
    /// Same as --caustics off.
    #[arg(long)]
    pub no_caustics: bool,
    /// Same as --final-gather off.
    #[arg(long)]
    pub no_final_gather: bool,
}

/// Comma-separated finite numbers.
fn numbers(s: &str) -> Option<Vec<f32>> {
    s.split(',')
        .map(|v| v.trim().parse::<f32>().ok().filter(|x| x.is_finite()))
        .collect()
}

/// `--sky`: one number (grey), three (RGB), or a map file (relative to the scene's folder
/// when it lies inside it, else absolute).
fn sky(s: &str, scene: &Path) -> Result<Sky> {
    if let Some(v) = numbers(s) {
        return match v[..] {
            [g] if g >= 0.0 => Ok(Sky::Radiance(glam::Vec3::splat(g))),
            [r, g, b] if r >= 0.0 && g >= 0.0 && b >= 0.0 => {
                Ok(Sky::Radiance(glam::Vec3::new(r, g, b)))
            }
            _ => bail!("--sky {s}: a radiance is one or three numbers ≥ 0 (1, or 0.8,0.9,1)"),
        };
    }
    let file = Path::new(s);
    if !file.is_file() {
        bail!("--sky {s}: neither a radiance (1, or 0.8,0.9,1) nor a map file that exists");
    }
    let abs = std::fs::canonicalize(file)?;
    let dir = scene
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let dir = std::fs::canonicalize(dir)?;
    Ok(Sky::Map(match abs.strip_prefix(&dir) {
        Ok(rel) => rel.display().to_string(),
        Err(_) => abs.display().to_string(),
    }))
}

fn parse_sun(s: &str) -> Result<Sun, String> {
    let ok = |d: glam::Vec3, e: glam::Vec3| d.length() > 0.0 && e.min_element() >= 0.0;
    match numbers(s).as_deref() {
        Some(&[x, y, z, r, g, b]) if ok(glam::Vec3::new(x, y, z), glam::Vec3::new(r, g, b)) => {
            Ok(Sun {
                direction: glam::Vec3::new(x, y, z).normalize(),
                irradiance: glam::Vec3::new(r, g, b),
            })
        }
        _ => Err(format!(
            "`{s}` is not X,Y,Z,R,G,B (a direction of travel, not zero, and an irradiance ≥ 0: 0,-1,0,3,3,3)"
        )),
    }
}

fn toggle(s: &Option<String>) -> Option<Toggle> {
    s.as_deref().map(|s| match s {
        "on" => Toggle::On,
        "off" => Toggle::Off,
        _ => Toggle::Auto,
    })
}

impl SceneEdits {
    /// The flags as core's overrides; `iterations` is the command's own flag, `scene` the
    /// scene file (a sky map is named relative to its folder, where its assets are read).
    pub fn overrides(
        &self,
        iterations: Option<u32>,
        time_budget: bool,
        scene: &Path,
    ) -> Result<Overrides> {
        let on = |s: &Option<String>| s.as_deref().map(|s| s == "on");
        let sky = self.sky.as_deref().map(|s| sky(s, scene)).transpose()?;
        Ok(Overrides {
            integrator: self.integrator.clone(),
            width: self.width,
            height: self.height,
            spp: self.spp,
            iterations,
            max_depth: self.max_depth,
            seed: self.seed,
            tile_size: self.tile,
            sampler: self.sampler.as_deref().map(|s| match s {
                "independent" => SamplerKind::Independent,
                _ => SamplerKind::Sobol,
            }),
            caustics: if self.no_caustics {
                Some(Toggle::Off)
            } else {
                toggle(&self.caustics)
            },
            final_gather: if self.no_final_gather {
                Some(Toggle::Off)
            } else {
                toggle(&self.final_gather)
            },
            photons: self.photons,
            radius: self.radius,
            alpha: self.alpha,
            light_paths: self.light_paths,
            sky,
            sun: self.sun,
            pm: PmOverrides {
                caustic_photons: self.caustic_photons,
                global_radius: self.global_radius,
                caustic_radius: self.caustic_radius,
                k: self.k,
                caustic_k: self.caustic_k,
                gather_rays: self.gather_rays,
                precomputed: on(&self.precomputed),
                projection: on(&self.projection),
                irradiance_cache: toggle(&self.irradiance_cache),
                ic_error: self.ic_error,
                ic_rays: self.ic_rays,
                subsurface_points: self.subsurface_points,
                subsurface_error: self.subsurface_error,
                no_photons: self.no_photons,
            },
            time_budget,
        })
    }

    /// Applies the flags to `d` (`time_budget`: the render has `--time`); a flag of another
    /// integrator than the one in use is an error naming both.
    pub fn apply(
        &self,
        d: &mut SceneDesc,
        iterations: Option<u32>,
        time_budget: bool,
        scene: &Path,
    ) -> Result<()> {
        let unused = self
            .overrides(iterations, time_budget, scene)?
            .apply(d)
            .map_err(anyhow::Error::msg)?;
        if let Some(u) = unused.first() {
            bail!("{u}");
        }
        Ok(())
    }
}

/// A photon count: plain digits, or with a k/M suffix (`200k`, `1.5M`).
fn parse_count(s: &str) -> Result<u32, String> {
    let t = s.trim();
    let (num, mult) = match t.chars().last() {
        Some('k' | 'K') => (&t[..t.len() - 1], 1e3),
        Some('m' | 'M') => (&t[..t.len() - 1], 1e6),
        _ => (t, 1.0),
    };
    let v: f64 = num
        .parse()
        .map_err(|_| format!("`{s}` is not a count (like 200000, 200k or 1.5M)"))?;
    let n = v * mult;
    if !(0.0..=u32::MAX as f64).contains(&n) || n.fract() != 0.0 {
        return Err(format!(
            "`{s}` is not a whole count between 0 and {}",
            u32::MAX
        ));
    }
    Ok(n as u32)
}

#[cfg(test)]
mod tests {
    #[test]
    fn counts_take_suffixes() {
        assert_eq!(super::parse_count("200k"), Ok(200_000));
        assert_eq!(super::parse_count("1.5M"), Ok(1_500_000));
        assert_eq!(super::parse_count("12"), Ok(12));
        assert!(super::parse_count("-3").is_err());
        assert!(super::parse_count("1.5").is_err());
        assert!(super::parse_count("lots").is_err());
    }
}
