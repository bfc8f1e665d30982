//! `vcm`'s light pass: light paths traced and stored as `LightVertex`es (a documented Pod
//! layout), their splats to the eye, and the MIS quantities each vertex carries.

use super::*;

/// A stored light-path vertex: what a camera vertex needs to connect to it or merge it, in
/// full f32 (the MIS quantities feed sums of squared density ratios; positions and normals
/// spawn shadow rays). 116 bytes, little-endian f32/u32, no padding:
///
/// | bytes | field |
/// |---|---|
/// | 0–11 | p |
/// | 12–23 | p_err (the intersection's error bound) |
/// | 24–35 | ng, oriented as `Shading` oriented it |
/// | 36–47 | ns, likewise |
/// | 48–59 | wo, toward the previous vertex of the light path |
/// | 60–71 | beta, flux over the densities so far (not including scattering here) |
/// | 72–83 | d_vcm, d_vc, d_vm |
/// | 84–87 | object |
/// | 88–91 | bounces (light bounces before this vertex) |
/// | 92–99 | uv (texture coordinates, for a textured albedo) |
/// | 100–111 | colour (the vertex colour, 1 where the mesh has none) |
/// | 112–115 | turn (the shading frame's, `Shading::turn`: 0 but for anisotropic materials) |
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct LightVertex {
    pub p: [f32; 3],
    pub p_err: [f32; 3],
    pub ng: [f32; 3],
    pub ns: [f32; 3],
    pub wo: [f32; 3],
    pub beta: [f32; 3],
    pub d_vcm: f32,
    pub d_vc: f32,
    pub d_vm: f32,
    pub object: u32,
    pub bounces: u32,
    /// Texture coordinates, for a textured material's albedo when the vertex is shaded again.
    pub uv: [f32; 2],
    /// The vertex colour that multiplies the material's base colour.
    pub colour: [f32; 3],
    pub turn: f32,
}

const _: () = assert!(std::mem::size_of::<LightVertex>() == 116);

impl LightVertex {
    fn new(sh: &Shading, beta: Rgb, mis: &SubpathMis, bounces: u32) -> LightVertex {
        LightVertex {
            p: sh.sp.p.to_array(),
            p_err: sh.sp.p_err.to_array(),
            ng: sh.sp.ng.to_array(),
            ns: sh.sp.ns.to_array(),
            wo: sh.wo.to_array(),
            beta: beta.to_array(),
            d_vcm: mis.d_vcm,
            d_vc: mis.d_vc,
            d_vm: mis.d_vm,
            object: sh.object,
            bounces,
            uv: sh.uv.to_array(),
            colour: sh.colour.to_array(),
            turn: sh.turn,
        }
    }

    pub fn mis(&self) -> SubpathMis {
        SubpathMis {
            d_vcm: self.d_vcm,
            d_vc: self.d_vc,
            d_vm: self.d_vm,
        }
    }

    /// The vertex prepared for shading again, exactly as the light pass shaded it.
    pub fn shading<'a>(&self, scene: &'a Scene) -> Shading<'a> {
        let sp = SurfacePoint {
            p: self.p.into(),
            p_err: self.p_err.into(),
            ng: self.ng.into(),
            ns: self.ns.into(),
        };
        let frame = Frame::from_z_turned(sp.ns, self.turn);
        let wo = Vec3::from(self.wo);
        let bump_alpha2 = crate::shading::bump_alpha2(scene, self.object, sp.ng, sp.ns);
        Shading {
            sp,
            frame,
            wo,
            wo_local: frame.to_local(wo),
            material: scene.material_at(self.object, self.uv.into(), self.colour.into()),
            object: self.object,
            uv: self.uv.into(),
            colour: self.colour.into(),
            bump_alpha2,
            turn: self.turn,
        }
    }

    /// Every float finite (prepared data from the wire; the object index is checked where
    /// the scene is known).
    pub fn is_finite(&self) -> bool {
        let f: &[f32] = bytemuck::cast_slice::<LightVertex, f32>(std::slice::from_ref(self));
        // Every field but `object` and `bounces` (words 21 and 22) is a float.
        f[..21].iter().chain(&f[23..]).all(|x| x.is_finite())
    }
}

/// What a merge reads of a light vertex, laid out in the merge grid's slot order so that
/// a query's hits are read from memory near each other (one cache line each).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub struct MergeVertex {
    pub wo: Vec3,
    pub ng: Vec3,
    pub beta: Rgb,
    pub d_vcm: f32,
    pub d_vm: f32,
    pub bounces: u32,
    pub object: u32,
}

const _: () = assert!(std::mem::size_of::<MergeVertex>() == 64);

impl MergeVertex {
    pub fn new(v: &LightVertex) -> MergeVertex {
        MergeVertex {
            wo: v.wo.into(),
            ng: v.ng.into(),
            beta: v.beta.into(),
            d_vcm: v.d_vcm,
            d_vm: v.d_vm,
            bounces: v.bounces,
            object: v.object,
        }
    }

    pub fn mis(&self) -> SubpathMis {
        SubpathMis {
            d_vcm: self.d_vcm,
            d_vc: 0.0,
            d_vm: self.d_vm,
        }
    }
}

/// The previous vertex of a walk, for the MIS update at the next one.
pub enum Prev<'a> {
    /// The path's start: the eye or the light's point; `infinite` for a directional light.
    Start { p: Vec3, infinite: bool },
    /// Whether it scattered by a delta lobe is the next vertex's `delta_in` (or the escaped
    /// ray's `delta`): a mixed material picks per sample.
    Scattered { sh: Shading<'a> },
}

/// Updates `mis` for arriving at `v` from `prev`; false if the density of the step there
/// cannot be evaluated (the path ends).
pub fn arrive(
    mis: &mut SubpathMis,
    prev: &Prev,
    v: &PathVertex,
    mode: TransportMode,
    f: &MisFactors,
) -> bool {
    let from = match prev {
        Prev::Start { p, .. } => *p,
        Prev::Scattered { sh, .. } => sh.sp.p,
    };
    let d = v.p() - from;
    let d2 = d.length_squared();
    if d2.is_nan() || d2 <= 0.0 {
        return false;
    }
    let dir = d / d2.sqrt();
    let cos_in = v.hit.sp.ng.dot(dir).abs();
    if let Prev::Start { infinite, .. } = prev {
        mis.arrive((!infinite).then_some(d2), cos_in);
        return cos_in > 0.0;
    }
    if !leave(mis, prev, dir, mode, f, v.delta_in) {
        return false;
    }
    mis.arrive(Some(d2), cos_in);
    cos_in > 0.0
}

/// The scattering half of `arrive`: updates `mis` for leaving `prev` in direction `dir`,
/// by a delta lobe if `delta` (nothing at the path's start); false if the density of that
/// direction is zero.
pub(super) fn leave(
    mis: &mut SubpathMis,
    prev: &Prev,
    dir: Vec3,
    mode: TransportMode,
    f: &MisFactors,
    delta: bool,
) -> bool {
    let Prev::Scattered { sh } = prev else {
        return true;
    };
    let cos_out = sh.sp.ng.dot(dir).abs();
    if delta {
        mis.scatter_delta(cos_out);
    } else {
        let wi = sh.frame.to_local(dir);
        let pdf_fwd = sh.material.pdf(sh.wo_local, wi, mode);
        if pdf_fwd.is_nan() || pdf_fwd <= 0.0 {
            return false;
        }
        let pdf_rev = sh.material.pdf_rev(sh.wo_local, wi, mode);
        mis.scatter(cos_out, pdf_fwd, pdf_rev, f);
    }
    true
}

/// What tracing consecutive light paths left: their vertices, each path's end in them, and
/// their splats (pixel, contribution).
struct LightPaths {
    vertices: Vec<LightVertex>,
    ends: Vec<u32>,
    splats: Vec<(u32, Rgb)>,
}

impl LightPaths {
    /// Room for a chunk's paths at about two vertices and splats each: grown from empty, a
    /// chunk's vectors were reallocated some twenty times.
    fn for_chunk() -> LightPaths {
        let n = crate::integrators::lt::CHUNK as usize;
        LightPaths {
            vertices: Vec::with_capacity(2 * n),
            ends: Vec::with_capacity(n),
            splats: Vec::with_capacity(2 * n),
        }
    }
}

/// Light path `index`: its vertices and splats appended to `out` (its end is the caller's).
#[allow(clippy::too_many_arguments)]
fn trace_light(
    scene: &Scene,
    s: &VcmSettings,
    f: &MisFactors,
    share: f32,
    seed: u64,
    iteration: u32,
    index: u64,
    max_depth: u32,
    out: &mut LightPaths,
    stats: &mut TileStats,
) {
    if max_depth == 0 {
        return;
    }
    let Some((mut rng, light, pmf, e)) = start_light_path(scene, seed, iteration, index) else {
        return;
    };
    let emission = emission(light, pmf, &e.p, e.ray.d.normalize());
    if !(emission.pdf_emit > 0.0 && emission.pdf_direct > 0.0) {
        return;
    }
    let mut state = SubpathMis::light(&emission, f);
    let mut prev = Prev::Start {
        p: e.p.p,
        infinite: light.is_infinite(),
    };
    let cam = &scene.camera;
    let connects = s.mode.connects();
    let cfg = Walk {
        mode: TransportMode::Importance,
        max_vertices: max_depth,
        roulette: true,
        roulette_from: 0,
    };
    walk(
        scene,
        e.ray,
        e.beta / pmf,
        if e.delta_dir { 0.0 } else { e.pdf_dir },
        &cfg,
        &mut rng,
        None,
        |ev, rng| {
            let v = match ev {
                Event::Escaped { bounces, .. } => {
                    stats.bounce_rays += (bounces > 0) as u64;
                    return Step::Stop;
                }
                Event::Vertex(v) => v,
            };
            stats.bounce_rays += (v.bounces > 0) as u64;
            let Some(sh) = &v.sh else {
                return Step::Stop;
            };
            if !arrive(&mut state, &prev, v, TransportMode::Importance, f) {
                return Step::Stop;
            }
            if !v.delta {
                out.vertices
                    .push(LightVertex::new(sh, v.beta, &state, v.bounces));
                if connects {
                    if let Some(cs) = cam.sample_wi(sh.sp.p, lens_sample(cam, rng)) {
                        let fc = sh.f_cos_mode(cs.wi, TransportMode::Importance);
                        if fc != Rgb::ZERO {
                            let w = weight_camera(cam, sh, cs.p_lens, &state, f, share);
                            // The film scales splats for one light path per camera sample.
                            let l = v.beta
                                * fc
                                * (cs.we / cs.pdf * w * s.strategies.keep(Strategies::CAMERA)
                                    / share);
                            stats.shadow_rays += 1;
                            let ray = sh
                                .sp
                                .spawn_ray_to(&lens_point(cs.p_lens, sh.sp.p - cs.p_lens));
                            if l != Rgb::ZERO && !scene.occluded(&ray) {
                                splat_filtered(cam, cs.raster, l, &mut out.splats);
                            }
                        }
                    }
                }
            }
            prev = Prev::Scattered { sh: sh.clone() };
            if v.bounces + 1 >= max_depth {
                Step::Stop
            } else {
                Step::Scatter
            }
        },
    );
}

/// The light pass of `iteration`.
pub fn prepare(
    scene: &Scene,
    s: &VcmSettings,
    spp: u32,
    max_depth: u32,
    seed: u64,
    iteration: u32,
) -> (VcmData, VcmReport) {
    let t0 = Instant::now();
    let paths = light_paths(scene, spp, s.light_paths);
    let share = light_share(paths, camera_samples(scene, spp));
    let radius = s.radius_at(iteration);
    let f = MisFactors::new(radius, paths, s.mode.connects(), s.mode.merges());
    let n_px = scene.camera.width as usize * scene.camera.height as usize;
    let mut splats = if s.mode.connects() {
        vec![DVec3::ZERO; n_px]
    } else {
        Vec::new()
    };
    // One and a half vertices a path ahead: the cornell scenes store 1.6, and a vector grown
    // from empty copies itself as it doubles, on the one thread that gathers the chunks.
    let mut vertices = Vec::with_capacity(paths as usize + paths as usize / 2);
    let mut path_starts = Vec::with_capacity(paths as usize + 1);
    path_starts.push(0u32);
    let mut report = VcmReport {
        light_paths: paths,
        radius,
        ..Default::default()
    };
    in_path_order(
        paths,
        LightPaths::for_chunk,
        |i, out, stats| {
            trace_light(
                scene, s, &f, share, seed, iteration, i, max_depth, out, stats,
            );
            out.ends.push(out.vertices.len() as u32);
        },
        |paths, stats| {
            report.shadow_rays += stats.shadow_rays;
            report.bounce_rays += stats.bounce_rays;
            let base = vertices.len() as u32;
            vertices.extend_from_slice(&paths.vertices);
            path_starts.extend(paths.ends.iter().map(|&e| base + e));
            let (landed, rejected) = add_splats(&mut splats, &paths.splats);
            report.splats += landed;
            report.rejected += rejected;
        },
    );
    report.vertices = vertices.len() as u64;
    report.trace_seconds = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let data = VcmData::from_parts(*s, iteration, paths, vertices, path_starts, splats);
    report.build_seconds = t1.elapsed().as_secs_f64();
    (data, report)
}
