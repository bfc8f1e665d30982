//! Projection maps (Jensen) for the caustic map: caustic photons are emitted only toward
//! specular objects (perfect specular ones, mixed materials and the materials photon mapping
//! traces through, `Material::is_traced`). A caustic path's first hit must be one, so only
//! directions toward such geometry can store a caustic photon; emitting into the union of those
//! directions and dividing by its pdf keeps the map unbiased while far fewer paths are wasted.
//!
//! Instead of Jensen's cell grid over each light's directions, the map is exact: each specular
//! object is bounded by a sphere, which subtends a cone from the emission point (point, spot
//! and area lights) or projects to a disk (directional lights). A sample picks a cone in
//! proportion to its solid angle (disk by its area) and a direction uniformly inside it; the
//! pdf is the mixture over all cones containing that direction, so overlapping objects count
//! once. An emission point inside a bounding sphere falls back to the uniform sphere. Lights are
//! chosen by power times the fraction of it aimed at the targets; the photon's flux divides by
//! that choice's probability, so the choice changes noise, never the expected map.

use crate::geometry::{Primitive, Ray, Shape, SurfacePoint};
use crate::light::{EmissionSample, Light};
use crate::math::{
    luminance, sample_uniform_disk_concentric, sample_uniform_sphere, Distribution1D, Frame,
};
use crate::rng::Rng;
use crate::scene::Scene;
use crate::Rgb;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// A bounding sphere of one specular object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    pub center: Vec3,
    pub radius: f32,
}

#[derive(Clone, Debug)]
pub struct Projection {
    pub targets: Vec<Target>,
    /// Light selection for projected photons: power × the fraction of it aimed at the targets,
    /// so lights that barely see a specular object shoot few caustic paths.
    pub light_distr: Distribution1D,
}

/// The cone a target subtends from an emission point.
#[derive(Clone, Copy)]
struct Cone {
    axis: Vec3,
    /// 1 − cos θmax, kept separately so tiny cones keep their precision.
    one_minus_cos: f32,
}

impl Cone {
    /// The cone target `t` subtends from `o`; None when `o` lies inside its sphere.
    fn toward(t: &Target, o: Vec3) -> Option<Cone> {
        let d = t.center - o;
        let dist2 = d.length_squared();
        if dist2 <= t.radius * t.radius {
            return None;
        }
        let sin2 = t.radius * t.radius / dist2;
        let cos = (1.0 - sin2).max(0.0).sqrt();
        Some(Cone {
            axis: d / dist2.sqrt(),
            one_minus_cos: sin2 / (1.0 + cos),
        })
    }

    fn solid_angle(&self) -> f32 {
        2.0 * PI * self.one_minus_cos
    }
    fn contains(&self, w: Vec3) -> bool {
        w.dot(self.axis) >= 1.0 - self.one_minus_cos
    }
    fn sample(&self, u: Vec2) -> Vec3 {
        let omc = u.x * self.one_minus_cos;
        let cos_theta = 1.0 - omc;
        let sin_theta = (omc * (2.0 - omc)).max(0.0).sqrt();
        let phi = 2.0 * PI * u.y;
        Frame::from_z(self.axis).to_world(Vec3::new(
            sin_theta * phi.cos(),
            sin_theta * phi.sin(),
            cos_theta,
        ))
    }
}

/// The item whose weight interval holds `pick` (in [0, Σ weights)), with its index; the last
/// item when rounding puts `pick` past the end.
fn pick_by_weight<T>(items: impl Iterator<Item = (T, f32)>, mut pick: f32) -> (usize, T) {
    let mut chosen = None;
    for (i, (item, weight)) in items.enumerate() {
        chosen = Some((i, item));
        if pick < weight {
            break;
        }
        pick -= weight;
    }
    chosen.expect("Projection::new keeps at least one target")
}

/// A target's box, its primitive count and (for a lone sphere) the sphere.
type TargetBox = (Vec3, Vec3, usize, Option<Target>);

impl Projection {
    /// One target per object with a perfect specular material; None when there is none.
    pub fn new(scene: &Scene) -> Option<Projection> {
        // Per (instance + 1, object), 0 for the scene's own primitives: their box, their
        // count and, for a lone sphere, the sphere itself.
        let mut boxes: std::collections::BTreeMap<(u32, u32), TargetBox> = Default::default();
        let mut add = |key: (u32, u32), prim: &crate::geometry::Primitive| {
            let m = scene.material(prim.object);
            if !m.has_delta_lobe() && !m.is_traced() {
                return;
            }
            let e = boxes.entry(key).or_insert((
                Vec3::splat(f32::INFINITY),
                Vec3::splat(f32::NEG_INFINITY),
                0,
                None,
            ));
            e.2 += 1;
            match prim.shape {
                Shape::Triangle { p, .. } => {
                    for v in p {
                        e.0 = e.0.min(v);
                        e.1 = e.1.max(v);
                    }
                }
                Shape::Sphere { center, radius } => {
                    e.3 = Some(Target { center, radius });
                    e.0 = e.0.min(center - Vec3::splat(radius));
                    e.1 = e.1.max(center + Vec3::splat(radius));
                }
            }
        };
        for prim in &scene.bvh.prims {
            add((0, prim.object), prim);
        }
        let inst = &scene.instances;
        for (k, i) in inst.list.iter().enumerate() {
            for (id, p) in inst.groups[i.group as usize].prims.iter().enumerate() {
                // Moved only if specular: `add` skips the rest.
                let m = scene.material(p.object);
                if m.has_delta_lobe() || m.is_traced() {
                    add(
                        (k as u32 + 1, p.object),
                        &inst.world_primitive(k as u32, id as u32),
                    );
                }
            }
        }
        let targets: Vec<Target> = boxes
            .into_values()
            .map(|(lo, hi, count, sphere)| match sphere {
                Some(t) if count == 1 => t,
                _ => Target {
                    center: 0.5 * (lo + hi),
                    radius: 0.5 * (hi - lo).length(),
                },
            })
            // A little slack so rounding never puts a specular surface outside its sphere.
            .map(|t| Target {
                center: t.center,
                radius: t.radius * (1.0 + 1e-4) + 1e-6 * t.center.abs().max_element(),
            })
            .collect();
        if targets.is_empty() {
            return None;
        }
        let mut pm = Projection {
            targets,
            light_distr: Distribution1D::new(&[]),
        };
        let weights: Vec<f32> = scene
            .lights
            .iter()
            .map(|l| luminance(l.phi()) * pm.aimed_fraction(l, &scene.bvh.prims).max(1e-3))
            .collect();
        pm.light_distr = Distribution1D::new(&weights);
        Some(pm)
    }

    /// Roughly the fraction of a light's power its projection map emits: the targets' solid
    /// angle against the light's emission, seen from a few points of an area light. Used only
    /// to choose lights (with a floor, so no light is excluded), never in a photon's flux.
    fn aimed_fraction(&self, light: &Light, prims: &[Primitive]) -> f32 {
        let cone_fraction = |o: Vec3, of: f32| match self.total_solid_angle(o) {
            Some(omega) => (omega / of).min(1.0),
            None => 1.0,
        };
        match light {
            Light::Point { p, .. } => cone_fraction(*p, 4.0 * PI),
            Light::Spot { p, cos_total, .. } => cone_fraction(*p, 2.0 * PI * (1.0 - cos_total)),
            Light::Projector(pr) => cone_fraction(pr.p, pr.solid_angle()),
            Light::Area(a) => {
                let mut rng = Rng::new(0, crate::rng::Domain::Test, 0, 0);
                let n = 16;
                let sum: f32 = (0..n)
                    .filter_map(|_| a.sample_point(prims, rng.f32(), rng.vec2()))
                    .map(|(ps, _)| cone_fraction(ps.p, if a.two_sided { 2.0 * PI } else { PI }))
                    .sum();
                sum / n as f32
            }
            Light::Directional { radius, .. } | Light::Environment { radius, .. } => {
                let covered: f32 = self.targets.iter().map(|t| t.radius * t.radius).sum();
                (covered / (radius * radius)).min(1.0)
            }
        }
    }

    /// A point on the emitting disk of an infinite light travelling along `w` (centre
    /// `center − w·radius`) inside the targets' shadows on it, and its area density.
    fn disk_point(&self, w: Vec3, center: Vec3, radius: f32, rng: &mut Rng) -> (Vec3, f32) {
        let f = Frame::from_z(w);
        // Each target's shadow on the emitting disk's plane, in the disk's frame.
        let disks = || {
            self.targets.iter().map(|t| {
                let d = t.center - center;
                (Vec2::new(d.dot(f.x), d.dot(f.y)), t.radius)
            })
        };
        let total: f32 = disks().map(|(_, r)| PI * r * r).sum();
        let (j, (c, r)) = pick_by_weight(disks().map(|d| (d, PI * d.1 * d.1)), rng.f32() * total);
        let x = c + sample_uniform_disk_concentric(rng.vec2()) * r;
        let containing = 1 + disks()
            .enumerate()
            .filter(|&(k, (c, r))| k != j && (x - c).length_squared() <= r * r)
            .count();
        (
            center - w * radius + f.x * x.x + f.y * x.y,
            containing as f32 / total,
        )
    }

    /// The total solid angle of the targets' cones from `o`; None when `o` is inside one.
    fn total_solid_angle(&self, o: Vec3) -> Option<f32> {
        self.targets
            .iter()
            .map(|t| Cone::toward(t, o).map(|c| c.solid_angle()))
            .sum()
    }

    /// A direction from `o` toward the targets and its solid-angle pdf; the uniform sphere
    /// when `o` lies inside a target. No allocation: cones are recomputed per pass.
    fn sample_direction(&self, o: Vec3, rng: &mut Rng) -> (Vec3, f32) {
        let u_pick = rng.f32();
        let u = rng.vec2();
        let Some(total) = self.total_solid_angle(o) else {
            return (sample_uniform_sphere(u), 1.0 / (4.0 * PI));
        };
        let cones = || self.targets.iter().filter_map(|t| Cone::toward(t, o));
        let (j, cone) = pick_by_weight(cones().map(|c| (c, c.solid_angle())), u_pick * total);
        let w = cone.sample(u);
        // pdf = Σ_k (Ω_k / Ω) · [w ∈ cone k] / Ω_k = (cones containing w) / Ω.
        let containing = 1 + cones()
            .enumerate()
            .filter(|&(k, c)| k != j && c.contains(w))
            .count();
        (w, containing as f32 / total)
    }

    /// Like `Light::sample_le`, but emitting toward the targets only. `beta` is the photon's
    /// flux times the number of paths shot from this light, as there.
    pub fn sample_le(
        &self,
        light: &Light,
        rng: &mut Rng,
        prims: &[Primitive],
    ) -> Option<EmissionSample> {
        let point = |p: Vec3, w: Vec3, beta: Rgb, pdf_dir: f32| EmissionSample {
            ray: Ray::new(p, w),
            p: SurfacePoint {
                p,
                p_err: Vec3::ZERO,
                ng: w,
                ns: w,
            },
            uv: glam::Vec2::ZERO,
            beta,
            pdf_pos: 1.0,
            pdf_dir,
            delta_pos: true,
            delta_dir: false,
        };
        match light {
            Light::Point { p, intensity } => {
                let (w, pdf) = self.sample_direction(*p, rng);
                Some(point(*p, w, *intensity / pdf, pdf))
            }
            Light::Spot {
                p,
                frame,
                intensity,
                cos_total,
                cos_falloff_start,
                falloff,
            } => {
                let (w, pdf) = self.sample_direction(*p, rng);
                let cos = frame.to_local(w).z;
                let falloff =
                    crate::light::spot_falloff(*falloff, *cos_total, *cos_falloff_start, cos);
                (falloff > 0.0).then(|| point(*p, w, *intensity * (falloff / pdf), pdf))
            }
            Light::Projector(pr) => {
                let (w, pdf) = self.sample_direction(pr.p, rng);
                let i = pr.intensity(w);
                (i != Rgb::ZERO).then(|| point(pr.p, w, i / pdf, pdf))
            }
            Light::Area(a) => {
                let (ps, uv) = a.sample_point(prims, rng.f32(), rng.vec2())?;
                let (w, pdf) = self.sample_direction(ps.p, rng);
                let le = a.le(ps.ng, w, uv);
                let cos = ps.ng.dot(w).abs();
                if le == Rgb::ZERO || cos == 0.0 {
                    return None;
                }
                // pdf_pos = 1 / area: points are uniform over the light's surface.
                Some(EmissionSample {
                    ray: ps.spawn_ray(w),
                    p: ps,
                    uv,
                    beta: le * (cos * a.area / pdf),
                    pdf_pos: a.pdf_point(),
                    pdf_dir: pdf,
                    delta_pos: false,
                    delta_dir: false,
                })
            }
            Light::Directional {
                w,
                irradiance,
                center,
                radius,
            } => {
                let (o, pdf_area) = self.disk_point(*w, *center, *radius, rng);
                let mut e = point(o, *w, *irradiance / pdf_area, 1.0);
                e.pdf_pos = pdf_area;
                (e.delta_pos, e.delta_dir) = (false, true);
                Some(e)
            }
            Light::Environment {
                map,
                center,
                radius,
            } => {
                // The environment's direction density, then the disk facing it as above.
                let (wi, pdf_dir) = map.sample(rng.vec2())?;
                let (o, pdf_area) = self.disk_point(-wi, *center, *radius, rng);
                let mut e = point(o, -wi, map.le(wi) / (pdf_area * pdf_dir), pdf_dir);
                e.pdf_pos = pdf_area;
                e.delta_pos = false;
                Some(e)
            }
        }
    }
}
