//! Materials as BSDFs in the local shading frame (z = shading normal), one file per
//! material; adding one means a file here, a variant of [`Material`] and its scene entry.
//!
//! Conventions every material keeps:
//! - `f` excludes the cosine term. Reflection-only materials expect `wo.z > 0` (the caller
//!   orients the frame and enforces sidedness); the dielectrics take either side.
//! - `eval` and `pdf` cover the non-delta lobes only. A delta lobe has no density with
//!   respect to solid angle, so both return 0 for every direction of a delta material.
//! - `sample` of a delta lobe returns `delta: true` with `pdf` the discrete probability of
//!   choosing that lobe (the lobe probabilities of a material sum to 1) and `f` such that
//!   `weight() = f |cos θi| / pdf` is the lobe's throughput, exactly as for a non-delta lobe.
//!   That probability is the same for the reverse choice (wi → wo): Fresnel reflectance is
//!   reciprocal across an interface, so MIS may cancel it at delta vertices.
//! - `pdf_rev(wo, wi)` is the density of sampling `wo` given `wi`, with the opposite
//!   transport mode: what a path built from the other end needs.
//! - Radiance and importance differ only through refraction: crossing into a medium of
//!   relative index η scales radiance by 1/η², not photon flux (Veach 1997, §5.2).

mod blend;
mod conductor;
mod dielectric;
mod diffuse;
pub mod diffusion;
pub(crate) mod fresnel;
pub mod metals;
pub(crate) mod microfacet;
mod mirror;
mod pbr;
mod phong;
mod plastic;
mod principled;
mod principled_thin;
mod rough_dielectric;
mod rough_plastic;
mod smooth_plastic;
pub mod subsurface;
mod thin_dielectric;

pub use blend::Blend;
pub use conductor::Conductor;
pub use dielectric::Dielectric;
pub use diffuse::Diffuse;
pub use fresnel::{fresnel_conductor, fresnel_dielectric};
pub use microfacet::{Distribution, MIN_ALPHA};
pub use mirror::Mirror;
pub use pbr::Pbr;
pub use phong::Phong;
pub use plastic::Plastic;
pub use principled::Principled;
pub use principled_thin::PrincipledThin;
pub use rough_dielectric::RoughDielectric;
pub use rough_plastic::{CoatTables, RoughPlastic};
pub use smooth_plastic::{internal_diffuse_reflectance, SmoothPlastic};
pub use subsurface::Subsurface;
pub use thin_dielectric::ThinDielectric;

use crate::Rgb;
use glam::{Vec2, Vec3};

/// Whether a path carries radiance (camera paths) or importance/flux (photons, light paths).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TransportMode {
    Radiance,
    Importance,
}

impl TransportMode {
    /// The mode of the same path traced from its other end.
    pub fn flip(self) -> TransportMode {
        match self {
            TransportMode::Radiance => TransportMode::Importance,
            TransportMode::Importance => TransportMode::Radiance,
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub f: Rgb,
    pub wi: Vec3,
    /// Solid-angle density, or for a delta lobe the probability of choosing it.
    pub pdf: f32,
    pub delta: bool,
    /// Relative index of refraction crossed (1 for reflection).
    pub eta: f32,
}

impl BsdfSample {
    /// f |cos θi| / pdf: the throughput weight of this sample.
    pub fn weight(&self) -> Rgb {
        if self.pdf > 0.0 {
            self.f * self.wi.z.abs() / self.pdf
        } else {
            Rgb::ZERO
        }
    }
}

/// What a material does, in the local frame. See the module header for the conventions.
pub trait Bsdf {
    /// f(wo, wi) of the non-delta lobes, without the cosine.
    fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb;
    /// Solid-angle density with which `sample` returns `wi` from the non-delta lobes.
    fn pdf(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> f32;
    /// Samples wi given wo: `u_lobe` picks a lobe, `u` the direction.
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample>;
    /// A reflectance estimate, for Russian roulette and the effect analysis.
    fn albedo(&self) -> Rgb;
    /// ρ of the exactly Lambertian part of f: f = ρ/π + (a rest ≥ 0). Its outgoing radiance
    /// is (ρ/π) E, so precomputed irradiance serves it; the rest needs the BSDF.
    fn lambertian(&self) -> Rgb {
        Rgb::ZERO
    }
    /// True if f is ρ/π and nothing else.
    fn is_lambertian(&self) -> bool {
        false
    }
    /// True if every lobe is a Dirac delta (no light sampling, no photon storage).
    fn is_delta(&self) -> bool {
        false
    }
    /// True if some lobe is a Dirac delta: with `!is_delta()`, a mixed material, whose delta
    /// samples the photon-map integrators follow as perfect specular bounces.
    fn has_delta_lobe(&self) -> bool {
        self.is_delta()
    }
    /// True if the material transmits (it has no "back side").
    fn is_transmissive(&self) -> bool {
        false
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Material {
    Diffuse(Diffuse),
    Mirror(Mirror),
    Dielectric(Dielectric),
    ThinDielectric(ThinDielectric),
    /// Mitsuba's `roughdielectric`: frosted glass.
    RoughDielectric(RoughDielectric),
    Conductor(Conductor),
    Plastic(Plastic),
    /// Mitsuba's smooth `plastic`.
    SmoothPlastic(SmoothPlastic),
    /// Mitsuba's `roughplastic`.
    RoughPlastic(RoughPlastic),
    Phong(Phong),
    /// glTF's metallic-roughness material.
    Pbr(Pbr),
    /// Mitsuba's principled BSDF (Burley's Disney BSDF).
    Principled(Principled),
    /// Mitsuba's `principledthin`.
    PrincipledThin(PrincipledThin),
    /// Boxed: its profile tables are larger than every other material.
    Subsurface(Box<Subsurface>),
    /// Mitsuba's `blendbsdf`: two materials mixed.
    Blend(Box<Blend>),
}

macro_rules! dispatch {
    ($self:expr, $m:ident => $e:expr) => {
        match $self {
            Material::Diffuse($m) => $e,
            Material::Mirror($m) => $e,
            Material::Dielectric($m) => $e,
            Material::ThinDielectric($m) => $e,
            Material::RoughDielectric($m) => $e,
            Material::Conductor($m) => $e,
            Material::Plastic($m) => $e,
            Material::SmoothPlastic($m) => $e,
            Material::RoughPlastic($m) => $e,
            Material::Phong($m) => $e,
            Material::Pbr($m) => $e,
            Material::Principled($m) => $e,
            Material::PrincipledThin($m) => $e,
            Material::Subsurface($m) => $e,
            Material::Blend($m) => $e,
        }
    };
}

impl Material {
    pub fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        dispatch!(self, m => m.eval(wo, wi, mode))
    }
    pub fn pdf(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> f32 {
        dispatch!(self, m => m.pdf(wo, wi, mode))
    }
    /// Density of sampling `wo` given `wi` on the path traced from the other end.
    pub fn pdf_rev(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> f32 {
        self.pdf(wi, wo, mode.flip())
    }
    pub fn sample(
        &self,
        wo: Vec3,
        u_lobe: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<BsdfSample> {
        dispatch!(self, m => m.sample(wo, u_lobe, u, mode))
    }
    pub fn albedo(&self) -> Rgb {
        dispatch!(self, m => m.albedo())
    }
    pub fn lambertian(&self) -> Rgb {
        dispatch!(self, m => m.lambertian())
    }
    pub fn is_lambertian(&self) -> bool {
        dispatch!(self, m => m.is_lambertian())
    }
    pub fn is_delta(&self) -> bool {
        dispatch!(self, m => m.is_delta())
    }
    pub fn has_delta_lobe(&self) -> bool {
        dispatch!(self, m => m.has_delta_lobe())
    }
    /// Both delta and non-delta lobes (see `Bsdf::has_delta_lobe`).
    pub fn is_mixed(&self) -> bool {
        self.has_delta_lobe() && !self.is_delta()
    }
    pub fn is_transmissive(&self) -> bool {
        dispatch!(self, m => m.is_transmissive())
    }
    /// Whether f depends on the azimuth about the normal: its shading frame then follows
    /// the surface's tangent ∂p/∂u (`Scene::tangent`) instead of an arbitrary basis.
    pub fn is_anisotropic(&self) -> bool {
        match self {
            Material::Conductor(c) => c.alpha != c.alpha_v,
            Material::RoughDielectric(d) => d.alpha != d.alpha_v,
            Material::Principled(p) => p.anisotropic != 0.0,
            Material::PrincipledThin(p) => p.anisotropic != 0.0,
            Material::Blend(b) => b.materials.iter().any(Material::is_anisotropic),
            _ => false,
        }
    }
    /// Whether photons are stored and radiance estimates are made here.
    pub fn has_diffuse_component(&self) -> bool {
        !self.is_delta()
    }
    /// Whether the photon-map integrators (pm, ppm) trace this material's scattering on by
    /// sampling it, as they do perfect specular bounces, instead of estimating radiance here
    /// from photons (none are stored on it; light through it reaches the caustic map): every
    /// delta material, a blend of traced ones, a transmissive principled BSDF, a sharp
    /// conductor (Jensen traces glossy reflection too), and the rough dielectric, whose sharp lobes on both sides of the
    /// interface a density estimate blurs (roughdielectric.xml under pm, 200k photons,
    /// estimated there: 93.5% of pixel channels pass Mitsuba's test, regions off by 23%).
    pub fn is_traced(&self) -> bool {
        match self {
            Material::RoughDielectric(_) => true,
            // A conductor lobe sharper than α = 0.05 along either axis, which a density
            // estimate blurs as much (anisotropic.xml's brushed floor, α_v = 0.02, estimated
            // there from photons: 98.43% of pixel channels pass, the glass sphere above it
            // −2.2%). scenes/glossy-floor.json's α = 0.09 is estimated well (its reference
            // tests), and tracing it would make pm's direct term more than Mitsuba's `direct`.
            Material::Conductor(c) => c.alpha.min(c.alpha_v) < 0.05,
            // Its transmission is the rough dielectric's lobe pair (principled.xml under pm,
            // estimated there from photons: 94.75%, the transmissive sphere +2.8%).
            Material::Principled(p) => p.is_transmissive(),
            Material::Blend(b) => b.materials.iter().all(Material::is_traced),
            m => m.is_delta(),
        }
    }
}

#[inline]
pub(crate) fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    -wo + 2.0 * wo.dot(n) * n
}

/// Completes a sample of a multi-lobe material from a chosen direction.
pub(crate) fn sample_from(
    m: &impl Bsdf,
    wo: Vec3,
    wi: Vec3,
    mode: TransportMode,
) -> Option<BsdfSample> {
    if wi.z <= 0.0 {
        return None;
    }
    let pdf = m.pdf(wo, wi, mode);
    let f = m.eval(wo, wi, mode);
    (pdf > 0.0).then_some(BsdfSample {
        f,
        wi,
        pdf,
        delta: false,
        eta: 1.0,
    })
}

#[cfg(test)]
mod tests;

/// The direction at polar angle θ and azimuth φ in the local frame, as Mitsuba's probes
/// (the material tests against Mitsuba) give them.
#[cfg(test)]
pub(crate) fn dir(theta: f32, phi: f32) -> Vec3 {
    Vec3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}
