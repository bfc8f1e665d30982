//! The MIS of the bidirectional integrators (`bpt`, `bpm`, `vcm`): Georgiev et al.'s
//! recursive weights ("Implementing Vertex Connection and Merging", 2012), power heuristic.
//!
//! A subpath carries three running quantities — `d_vcm`, `d_vc`, `d_vm` — so that at any
//! vertex the weight of the strategy that ends there (connect, merge, hit a light) is
//! 1 / (w_light + 1 + w_camera) with each side's sum of squared density ratios built from
//! them in O(1), instead of walking the whole path. The updates below are the tech report's
//! equations (the camera-side and light-side updates are the same equations):
//!
//! - arriving at a vertex over a segment of squared length d² with |cos θ| there:
//!   d_vcm ·= mis(d²) (not after an infinite light's first segment); all three /= mis(|cos|);
//! - scattering there by a non-delta lobe with solid-angle densities p→ (forward) and p←
//!   (reverse) and |cos θ| of the new direction: d_vc = mis(cos/p→)·(d_vc·mis(p←) + d_vcm +
//!   η_vm), d_vm = mis(cos/p→)·(d_vm·mis(p←) + d_vcm·η_vc + 1), d_vcm = mis(1/p→);
//! - by a delta lobe: d_vcm = 0, d_vc and d_vm ·= mis(cos) (p→ = p← cancel).
//!
//! η = π r² N (the merge disk times the light paths of the iteration) relates merging to
//! connecting; η_vm = mis(η) when merging is on, η_vc = mis(1/η) when connecting is on, else 0,
//! which removes the disabled strategies from every weight. Cosines are taken with the
//! geometric normal (they convert densities between solid angle and area). Russian roulette is
//! left out of the densities: the weights still sum to one over the strategies, so the
//! estimate stays unbiased.
//!
//! The camera's densities are those of `Camera::pdf_we` (normalised over the whole image).
//! An iteration traces N_L light paths for N_cam camera samples; every strategy but light
//! tracing runs once per camera sample, light tracing once per light path, so with the share
//! s = N_L / N_cam light tracing's density counts s times (the power heuristic over n_i p_i):
//! the camera's image density enters divided by s, at the camera path's start and in light
//! tracing's weight. Merging's η already counts the N_L light paths.

/// The power heuristic's exponent 2.
#[inline]
pub fn mis(x: f32) -> f32 {
    x * x
}

/// The merge-to-connect factors of an iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MisFactors {
    /// mis(η) if merging is on, else 0.
    pub vm: f32,
    /// mis(1/η) if connecting is on, else 0.
    pub vc: f32,
}

impl MisFactors {
    /// For merge radius `radius` and `light_paths` paths per iteration.
    pub fn new(radius: f32, light_paths: u64, connect: bool, merge: bool) -> MisFactors {
        let eta = std::f32::consts::PI * radius * radius * light_paths as f32;
        MisFactors {
            vm: if merge { mis(eta) } else { 0.0 },
            vc: if connect { mis(1.0 / eta) } else { 0.0 },
        }
    }
}

/// A subpath's running MIS quantities at its last vertex.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SubpathMis {
    pub d_vcm: f32,
    pub d_vc: f32,
    pub d_vm: f32,
}

/// How a light path left its light.
#[derive(Clone, Copy, Debug)]
pub struct Emission {
    /// Probability of picking the light times the area density of the point (1 for a delta
    /// position): what light sampling (next-event estimation) would have used.
    pub pdf_direct: f32,
    /// `pdf_direct` times the solid-angle density of the direction (for a delta direction,
    /// the pick probability times the area density on the light's disk).
    pub pdf_emit: f32,
    /// |cos θ| of the direction at the light (1 for delta lights).
    pub cos_light: f32,
    /// A camera path can hit the light (area lights).
    pub hittable: bool,
}

impl SubpathMis {
    /// A camera path leaving the eye in a direction of image density `pdf_camera`, with
    /// `light_share` light paths per camera sample.
    pub fn camera(pdf_camera: f32, light_share: f32) -> SubpathMis {
        SubpathMis {
            d_vcm: mis(light_share / pdf_camera),
            d_vc: 0.0,
            d_vm: 0.0,
        }
    }

    /// A light path leaving its light.
    pub fn light(e: &Emission, f: &MisFactors) -> SubpathMis {
        let d_vc = if e.hittable {
            mis(e.cos_light / e.pdf_emit)
        } else {
            0.0
        };
        SubpathMis {
            d_vcm: mis(e.pdf_direct / e.pdf_emit),
            d_vc,
            d_vm: d_vc * f.vc,
        }
    }

    /// Arrives at a vertex; `dist2` is None for the first segment from an infinite light.
    pub fn arrive(&mut self, dist2: Option<f32>, cos_in: f32) {
        if let Some(d2) = dist2 {
            self.d_vcm *= mis(d2);
        }
        let c = mis(cos_in);
        self.d_vcm /= c;
        self.d_vc /= c;
        self.d_vm /= c;
    }

    /// Scatters by a non-delta lobe.
    pub fn scatter(&mut self, cos_out: f32, pdf_fwd: f32, pdf_rev: f32, f: &MisFactors) {
        let g = mis(cos_out / pdf_fwd);
        let r = mis(pdf_rev);
        let d_vc = g * (self.d_vc * r + self.d_vcm + f.vm);
        let d_vm = g * (self.d_vm * r + self.d_vcm * f.vc + 1.0);
        *self = SubpathMis {
            d_vcm: mis(1.0 / pdf_fwd),
            d_vc,
            d_vm,
        };
    }

    /// Scatters by a delta lobe.
    pub fn scatter_delta(&mut self, cos_out: f32) {
        let c = mis(cos_out);
        self.d_vcm = 0.0;
        self.d_vc *= c;
        self.d_vm *= c;
    }
}

/// A camera path (state `cam` at the light's point) hits an area light that light sampling
/// picks with area density `pdf_direct` and emits from toward the path with `pdf_emit`.
pub fn emission_weight(cam: &SubpathMis, pdf_direct: f32, pdf_emit: f32) -> f32 {
    1.0 / (1.0 + mis(pdf_direct) * cam.d_vcm + mis(pdf_emit) * cam.d_vc)
}

/// Light sampling at a camera vertex. `pdf_bsdf`/`pdf_bsdf_rev`: the camera vertex's BSDF
/// densities toward the light and back; `pdf_light` the solid-angle density of the light
/// sample (pick included), None for a delta light; `emit_ratio` the density with which the
/// light's emission reaches the camera vertex (per area there) over that of picking the
/// light's point (per its area).
pub fn direct_weight(
    cam: &SubpathMis,
    pdf_bsdf: f32,
    pdf_bsdf_rev: f32,
    pdf_light: Option<f32>,
    emit_ratio: f32,
    f: &MisFactors,
) -> f32 {
    let w_light = pdf_light.map_or(0.0, |p| mis(pdf_bsdf / p));
    let w_camera = mis(emit_ratio) * (f.vm + cam.d_vcm + cam.d_vc * mis(pdf_bsdf_rev));
    1.0 / (w_light + 1.0 + w_camera)
}

/// Connects a camera vertex to a light vertex. `cam_pdf_a`: the camera vertex's BSDF density of
/// the light vertex (per area there); `cam_rev`: its reverse solid-angle density; likewise
/// `light_pdf_a` and `light_rev` from the light vertex's side.
pub fn connect_weight(
    cam: &SubpathMis,
    light: &SubpathMis,
    (cam_pdf_a, cam_rev): (f32, f32),
    (light_pdf_a, light_rev): (f32, f32),
    f: &MisFactors,
) -> f32 {
    let w_light = mis(cam_pdf_a) * (f.vm + light.d_vcm + light.d_vc * mis(light_rev));
    let w_camera = mis(light_pdf_a) * (f.vm + cam.d_vcm + cam.d_vc * mis(cam_rev));
    1.0 / (w_light + 1.0 + w_camera)
}

/// Connects a light vertex to the eye (light tracing). `camera_pdf_a`: the camera's image
/// density of the vertex per area there; `light_rev`: the vertex's reverse solid-angle density;
/// `light_share`: light paths per camera sample.
pub fn camera_weight(
    light: &SubpathMis,
    camera_pdf_a: f32,
    light_rev: f32,
    light_share: f32,
    f: &MisFactors,
) -> f32 {
    let w_light =
        mis(camera_pdf_a / light_share) * (f.vm + light.d_vcm + light.d_vc * mis(light_rev));
    1.0 / (w_light + 1.0)
}

/// Merges a light vertex at a camera vertex. `cam_pdf`/`cam_rev`: the camera vertex's BSDF
/// densities of the light's incoming direction and back.
pub fn merge_weight(
    cam: &SubpathMis,
    light: &SubpathMis,
    cam_pdf: f32,
    cam_rev: f32,
    f: &MisFactors,
) -> f32 {
    let w_light = light.d_vcm * f.vc + light.d_vm * mis(cam_pdf);
    let w_camera = cam.d_vcm * f.vc + cam.d_vm * mis(cam_rev);
    1.0 / (w_light + 1.0 + w_camera)
}
