//! The MIS weight of each strategy as the integrator computes it: the densities of the two
//! vertices it joins, in the conventions of `mis.rs`.

use super::*;

// The MIS weight of each strategy as the integrator computes it: the densities of the two
// vertices it joins, in the conventions of `mis.rs`. Public for the tests that check the
// weights of all strategies of a path sum to one.

/// A camera path (state `cam` on arrival) hits area light emission at `hit`, leaving toward `wo`.
pub fn weight_emission(scene: &Scene, hit: &Intersection, wo: Vec3, cam: &SubpathMis) -> f32 {
    let Some(k) = scene.objects[hit.object as usize].light else {
        return 0.0;
    };
    let Light::Area(a) = &scene.lights[k as usize] else {
        return 0.0;
    };
    let pdf_direct = scene.light_distr.pmf(k as usize) * a.pdf_point();
    let pdf_emit = pdf_direct * a.pdf_dir(hit.sp.ng, wo);
    mis::emission_weight(cam, pdf_direct, pdf_emit)
}

/// Light sample `ls` of `light` (picked with probability `pmf`) at camera vertex `sh`.
pub fn weight_direct(
    light: &Light,
    pmf: f32,
    ls: &LightSample,
    sh: &Shading,
    cam: &SubpathMis,
    f: &MisFactors,
) -> f32 {
    let wi = sh.frame.to_local(ls.wi);
    let pdf_bsdf = sh.material.pdf(sh.wo_local, wi, TransportMode::Radiance);
    let pdf_rev = sh
        .material
        .pdf_rev(sh.wo_local, wi, TransportMode::Radiance);
    let cos_x = sh.sp.ng.dot(ls.wi).abs();
    let (pdf_pos, pdf_dir) = light.pdf_le(&Ray::new(ls.p_light.p, -ls.wi), ls.p_light.ng);
    let emit_ratio = if light.is_infinite() {
        pdf_pos * cos_x
    } else {
        pdf_dir * cos_x / (ls.p_light.p - sh.sp.p).length_squared()
    };
    let pdf_light = (!ls.delta).then_some(pmf * ls.pdf);
    mis::direct_weight(cam, pdf_bsdf, pdf_rev, pdf_light, emit_ratio, f)
}

/// Camera vertex `sh` (state `cam`) connected to light vertex `lsh` (state `light`).
pub fn weight_connect(
    sh: &Shading,
    cam: &SubpathMis,
    lsh: &Shading,
    light: &SubpathMis,
    f: &MisFactors,
) -> f32 {
    let d = lsh.sp.p - sh.sp.p;
    let d2 = d.length_squared();
    let dir = d / d2.sqrt();
    let wc = sh.frame.to_local(dir);
    let wl = lsh.frame.to_local(-dir);
    let cam_pdf = sh.material.pdf(sh.wo_local, wc, TransportMode::Radiance);
    let cam_rev = sh
        .material
        .pdf_rev(sh.wo_local, wc, TransportMode::Radiance);
    let light_pdf = lsh
        .material
        .pdf(lsh.wo_local, wl, TransportMode::Importance);
    let light_rev = lsh
        .material
        .pdf_rev(lsh.wo_local, wl, TransportMode::Importance);
    let cam_pdf_a = cam_pdf * lsh.sp.ng.dot(dir).abs() / d2;
    let light_pdf_a = light_pdf * sh.sp.ng.dot(dir).abs() / d2;
    mis::connect_weight(
        cam,
        light,
        (cam_pdf_a, cam_rev),
        (light_pdf_a, light_rev),
        f,
    )
}

/// Light vertex `sh` (state `light`) connected to lens point `p_lens`, with `share` light
/// paths per camera sample.
pub fn weight_camera(
    camera: &crate::camera::Camera,
    sh: &Shading,
    p_lens: Vec3,
    light: &SubpathMis,
    f: &MisFactors,
    share: f32,
) -> f32 {
    let d = p_lens - sh.sp.p;
    let d2 = d.length_squared();
    let wi = d / d2.sqrt();
    let rev = sh.material.pdf_rev(
        sh.wo_local,
        sh.frame.to_local(wi),
        TransportMode::Importance,
    );
    let pdf_cam = camera.pdf_dir(-wi) * sh.sp.ng.dot(wi).abs() / d2;
    mis::camera_weight(light, pdf_cam, rev, share, f)
}

/// A light vertex that arrived from direction `wi` (state `light`) merged at camera vertex `sh`.
pub fn weight_merge(
    sh: &Shading,
    cam: &SubpathMis,
    wi: Vec3,
    light: &SubpathMis,
    f: &MisFactors,
) -> f32 {
    let wi_l = sh.frame.to_local(wi);
    let cam_pdf = sh.material.pdf(sh.wo_local, wi_l, TransportMode::Radiance);
    let cam_rev = sh
        .material
        .pdf_rev(sh.wo_local, wi_l, TransportMode::Radiance);
    mis::merge_weight(cam, light, cam_pdf, cam_rev, f)
}

/// The densities of a light path that leaves `light` (picked with probability `pmf`) at `p`
/// in direction `w`.
pub fn emission(light: &Light, pmf: f32, p: &SurfacePoint, w: Vec3) -> Emission {
    // Delta positions and directions have density 1 here (pdf_le says so).
    let (pdf_pos, pdf_dir) = light.pdf_le(&Ray::new(p.p, w), p.ng);
    if let Light::Environment { .. } = light {
        // Light sampling picks the environment's direction (solid angle); emission adds the
        // disk's point. Its disk faces the direction (cos 1), and escaped camera paths hit it.
        return Emission {
            pdf_direct: pmf * pdf_dir,
            pdf_emit: pmf * pdf_pos * pdf_dir,
            cos_light: 1.0,
            hittable: true,
        };
    }
    Emission {
        pdf_direct: pmf * if light.is_delta() { 1.0 } else { pdf_pos },
        pdf_emit: pmf * pdf_pos * pdf_dir,
        cos_light: if light.is_delta() {
            1.0
        } else {
            p.ng.dot(w).abs()
        },
        hittable: matches!(light, Light::Area(_)),
    }
}

/// A camera path (state `cam` at its last vertex, `prev`) escapes in direction `w` to the
/// environment: the weight of that strategy against light sampling, connections and merges
/// of the same path (`delta`: `prev` scattered by a delta lobe). No arrival update: an
/// infinite light's point has no distance or cosine.
pub fn weight_escape(
    scene: &Scene,
    prev: &Prev,
    w: Vec3,
    cam: &SubpathMis,
    f: &MisFactors,
    delta: bool,
) -> f32 {
    let Some(k) = scene.environment else {
        return 0.0;
    };
    let mut cam = *cam;
    if !leave(&mut cam, prev, w, TransportMode::Radiance, f, delta) {
        return 0.0;
    }
    let light = &scene.lights[k as usize];
    let (pdf_pos, pdf_dir) = light.pdf_le(&Ray::new(Vec3::ZERO, -w), -w);
    let pdf_direct = scene.light_distr.pmf(k as usize) * pdf_dir;
    mis::emission_weight(&cam, pdf_direct, pdf_direct * pdf_pos)
}
