//! Where rays meet the scene: the closest hit resolved to its surface point, texture
//! coordinates and vertex colour (`Intersection`), shadow rays, cutouts, and the surface's
//! differential geometry at a hit (mapped normals, the tangent).

use super::{NormalMap, Scene};
use crate::accel::{Hit, NO_INSTANCE};
use crate::geometry::Primitive;
use crate::geometry::{surface_point, HitRecord, Ray, SurfacePoint};
use crate::Rgb;
use glam::Vec3;

/// A ray's hit, resolved to its surface point and object.
#[derive(Clone, Copy, Debug)]
pub struct Intersection {
    pub sp: SurfacePoint,
    pub t: f32,
    pub object: u32,
    /// The instance hit (`accel::NO_INSTANCE`: the scene's own primitives) and the primitive
    /// in it (`Scene::primitive` gives it in render space).
    pub instance: u32,
    pub prim: u32,
    /// Texture coordinates: interpolated for triangles that have them, (0, 0) for those that
    /// do not; a sphere's (φ / 2π, θ / π) about +z in world axes.
    pub uv: glam::Vec2,
    /// The interpolated vertex colour (1 where the mesh has none).
    pub colour: Rgb,
}

impl Scene {
    /// The closest hit along the ray: the scene's own primitives first, then the instances
    /// within that distance.
    pub fn intersect(&self, ray: &Ray) -> Option<Intersection> {
        let own = if self.has_cutouts {
            self.bvh
                .intersect_filtered(ray, |id, rec| self.opaque(NO_INSTANCE, id, ray, rec))
        } else {
            self.bvh.intersect(ray)
        };
        let placed = if self.instances.is_empty() {
            None
        } else {
            let cut = Ray {
                t_max: own.map_or(ray.t_max, |h| h.rec.t),
                ..*ray
            };
            self.instances.intersect_filtered(&cut, |k, id, rec| {
                !self.has_cutouts || self.opaque(k, id, ray, rec)
            })
        };
        let Hit {
            instance,
            prim,
            rec,
        } = placed.or(own)?;
        let p = &self.primitive(instance, prim);
        let mut sp = surface_point(&p.shape, ray, &rec);
        if instance != NO_INSTANCE
            && matches!(p.shape, crate::geometry::Shape::Triangle { .. })
            && self.instances.mirrors(instance)
        {
            // triangle_point turned ns to ng's side: both turn back.
            sp.ng = -sp.ng;
            sp.ns = -sp.ns;
        }
        let uv = self.uv_at(p, &rec, sp.p);
        let colour = match (&p.shape, self.vertex_colours.get(p.uv as usize)) {
            (crate::geometry::Shape::Triangle { .. }, Some(c)) => {
                c[0] * (1.0 - rec.b.x - rec.b.y) + c[1] * rec.b.x + c[2] * rec.b.y
            }
            _ => Rgb::ONE,
        };
        Some(Intersection {
            sp,
            t: rec.t,
            object: p.object,
            instance,
            prim,
            uv,
            colour,
        })
    }

    /// Primitive `prim` of instance `instance` (or of the scene's own, `NO_INSTANCE`) in
    /// render space.
    pub fn primitive(&self, instance: u32, prim: u32) -> Primitive {
        if instance == NO_INSTANCE {
            self.bvh.prims[prim as usize]
        } else {
            self.instances.world_primitive(instance, prim)
        }
    }

    /// Texture coordinates of a hit on `p` at `pos`.
    fn uv_at(&self, p: &crate::geometry::Primitive, rec: &HitRecord, pos: Vec3) -> glam::Vec2 {
        match p.shape {
            crate::geometry::Shape::Triangle { .. } if p.uv != crate::geometry::NO_UV => {
                let t = self.uvs[p.uv as usize];
                t[0] * (1.0 - rec.b.x - rec.b.y) + t[1] * rec.b.x + t[2] * rec.b.y
            }
            crate::geometry::Shape::Sphere { center, .. } => {
                let d = self.sphere_local(p, (pos - center).normalize_or_zero());
                let u = d.y.atan2(d.x) * (0.5 * std::f32::consts::FRAC_1_PI);
                glam::Vec2::new(
                    if u < 0.0 { u + 1.0 } else { u },
                    d.z.clamp(-1.0, 1.0).acos() * std::f32::consts::FRAC_1_PI,
                )
            }
            _ => glam::Vec2::ZERO,
        }
    }

    /// False where a candidate hit falls on a cut-out part of its surface.
    fn opaque(&self, instance: u32, prim: u32, ray: &Ray, rec: &HitRecord) -> bool {
        let p = &self.primitive(instance, prim);
        let m = self.objects[p.object as usize].material as usize;
        let Some(cut) = &self.material_maps[m].cutout else {
            return true;
        };
        let alpha = match &cut.texture {
            Some(slot) => {
                let pos = ray.o + ray.d * rec.t;
                cut.factor * slot.lookup(&self.textures, self.uv_at(p, rec, pos)).x
            }
            None => cut.factor,
        };
        alpha >= cut.cutoff
    }

    /// The shading normal of a hit on a normal- or bump-mapped triangle. A normal map's
    /// tangent-space normal is in the frame (t, b, ns): t = ∂p/∂u made orthogonal to the
    /// interpolated normal ns, b = ns × t, its sign flipped to ∂p/∂v's where the map says so
    /// (glTF: mirrored islands stay right; glTF's own tangents, MikkTSpace, are per vertex,
    /// this frame is per triangle). A bump map's normal is that of the displaced surface
    /// (`format::BumpMappedDesc`). None where the triangle has no texture coordinates, and
    /// where the new normal would lie at or below the geometric surface (no hemisphere to
    /// shade: the unperturbed normal is kept).
    pub fn mapped_normal(&self, hit: &Intersection) -> Option<Vec3> {
        let m = self.objects[hit.object as usize].material as usize;
        let map = self.material_maps[m].normal?;
        let p = &self.primitive(hit.instance, hit.prim);
        let crate::geometry::Shape::Triangle { p: v, .. } = p.shape else {
            return None;
        };
        let t = self.uvs.get(p.uv as usize)?;
        let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
        let (d1, d2) = (t[1] - t[0], t[2] - t[0]);
        let det = d1.x * d2.y - d1.y * d2.x;
        if det.abs() < 1e-20 {
            return None;
        }
        let dpdu = (e1 * d2.y - e2 * d1.y) / det;
        let dpdv = (e2 * d1.x - e1 * d2.x) / det;
        let ns = hit.sp.ns;
        let n = match map {
            NormalMap::Tangent { slot, scale, gltf } => {
                let tangent = (dpdu - ns * ns.dot(dpdu)).try_normalize()?;
                let mut bitangent = ns.cross(tangent);
                if gltf && bitangent.dot(dpdv) < 0.0 {
                    bitangent = -bitangent;
                }
                let c = slot.lookup(&self.textures, hit.uv) * 2.0 - Rgb::ONE;
                (tangent * (c.x * scale) + bitangent * (c.y * scale) + ns * c.z).try_normalize()?
            }
            NormalMap::Bump { slot, scale } => {
                let g = slot.gradient(&self.textures, hit.uv) * scale;
                let du = dpdu + ns * (g.x - ns.dot(dpdu));
                let dv = dpdv + ns * (g.y - ns.dot(dpdv));
                let n = du.cross(dv).try_normalize()?;
                if n.dot(hit.sp.ng) < 0.0 {
                    -n
                } else {
                    n
                }
            }
        };
        // A normal at or below the geometric surface has no hemisphere to shade.
        (n.dot(hit.sp.ng) > 1e-3).then_some(n)
    }
    /// The surface's tangent ∂p/∂u at a hit, as Mitsuba 3 orients an anisotropic BSDF's
    /// frame (`SurfaceInteraction::initialize_sh_frame` orthogonalises it against the shading
    /// normal): from the texture coordinates of a triangle that has them; for one without
    /// (or with a degenerate map), the edge p1 − p0, ∂p/∂b1 of the barycentric
    /// parameterisation (Mitsuba 3.9.1's `si.dp_du` there, probed from Python); a sphere's
    /// (−y, x, 0) about its centre, along φ. None at a sphere's poles.
    pub fn tangent(&self, hit: &Intersection) -> Option<Vec3> {
        let p = &self.primitive(hit.instance, hit.prim);
        match p.shape {
            crate::geometry::Shape::Triangle { p: v, .. } => {
                let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
                if let Some(t) = self.uvs.get(p.uv as usize) {
                    let (d1, d2) = (t[1] - t[0], t[2] - t[0]);
                    let det = d1.x * d2.y - d1.y * d2.x;
                    if det != 0.0 {
                        return Some((e1 * d2.y - e2 * d1.y) / det);
                    }
                }
                Some(e1)
            }
            crate::geometry::Shape::Sphere { center, .. } => {
                let d = self.sphere_local(p, hit.sp.p - center);
                let t = Vec3::new(-d.y, d.x, 0.0);
                let t = match self.sphere_axes.get(p.uv as usize) {
                    Some(axes) => *axes * t,
                    None => t,
                };
                (t != Vec3::ZERO).then_some(t)
            }
        }
    }

    /// `d` (from a sphere's centre) in the sphere's own axes: its transform's rotation
    /// (and mirror), or the world's.
    fn sphere_local(&self, p: &crate::geometry::Primitive, d: Vec3) -> Vec3 {
        match self.sphere_axes.get(p.uv as usize) {
            Some(axes) => axes.transpose() * d,
            None => d,
        }
    }
    /// False only if the ray (t ≥ 0, unbounded) misses every area light's box, so that it
    /// cannot hit an emitter: direct lighting's BSDF-sampled rays skip their trace then.
    /// Conservative: boxes are padded by 1e-4 of their coordinates, and an axis whose slab
    /// arithmetic is undefined (0 × ∞) does not constrain.
    pub fn may_hit_emitter(&self, ray: &Ray) -> bool {
        if self.environment.is_some() {
            return true;
        }
        let inv = ray.d.recip();
        self.emitter_bounds.iter().any(|&(lo, hi)| {
            let (mut t_near, mut t_far) = (f32::NEG_INFINITY, f32::INFINITY);
            for a in 0..3 {
                let t0 = (lo[a] - ray.o[a]) * inv[a];
                let t1 = (hi[a] - ray.o[a]) * inv[a];
                if t0.is_nan() || t1.is_nan() {
                    continue;
                }
                t_near = t_near.max(t0.min(t1));
                t_far = t_far.min(t0.max(t1));
            }
            t_near <= t_far * (1.0 + 4.0 * f32::EPSILON) && t_far >= 0.0
        })
    }

    /// Whether anything (the scene's own primitives or an instance) blocks the ray.
    pub fn occluded(&self, ray: &Ray) -> bool {
        let own = if self.has_cutouts {
            self.bvh
                .occluded_filtered(ray, |id, rec| self.opaque(NO_INSTANCE, id, ray, rec))
        } else {
            self.bvh.occluded(ray)
        };
        own || (!self.instances.is_empty()
            && self.instances.occluded_filtered(ray, |k, id, rec| {
                !self.has_cutouts || self.opaque(k, id, ray, rec)
            }))
    }
}
