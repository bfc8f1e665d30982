//! Property tests (proptest): codecs, BSDF sampling, the kD-tree and ray–triangle tests
//! hold for all inputs in their domains, not just hand-picked ones.

use glam::{Vec2, Vec3};
use photonfarm_core::geometry::{intersect_triangle, Ray};
use photonfarm_core::materials::{
    Conductor, Diffuse, Distribution, Material, Phong, Plastic, TransportMode,
};
use photonfarm_core::photon::kdtree::KdTree;
use photonfarm_core::photon::record::{oct_decode, oct_encode, rgbe_decode, rgbe_encode, Photon};
use photonfarm_core::Rgb;
use proptest::prelude::*;

fn unit_vec() -> impl Strategy<Value = Vec3> {
    (-1f32..1.0, -1f32..1.0, -1f32..1.0)
        .prop_map(|(x, y, z)| Vec3::new(x, y, z))
        .prop_filter("non-zero", |v| v.length() > 1e-3)
        .prop_map(|v| v.normalize())
}

fn upper_hemisphere() -> impl Strategy<Value = Vec3> {
    unit_vec().prop_map(|v| Vec3::new(v.x, v.y, v.z.abs().max(1e-3)).normalize())
}

fn material() -> impl Strategy<Value = Material> {
    let c = (0f32..1.0, 0f32..1.0, 0f32..1.0).prop_map(|(r, g, b)| Rgb::new(r, g, b));
    prop_oneof![
        c.clone()
            .prop_map(|albedo| Material::Diffuse(Diffuse { albedo })),
        (c.clone(), 0.001f32..1.0, 0.001f32..1.0, any::<bool>()).prop_map(
            |(f0, a, b, beckmann)| Material::Conductor(Conductor {
                f0,
                alpha: a.max(1e-3),
                alpha_v: b.max(1e-3),
                eta_k: None,
                distribution: if beckmann {
                    Distribution::Beckmann
                } else {
                    Distribution::Ggx
                },
            })
        ),
        (c.clone(), 1.01f32..3.0, 0.001f32..1.0).prop_map(|(d, ior, a)| Material::Plastic(
            Plastic {
                diffuse: d,
                specular: Rgb::ONE,
                ior,
                alpha: a
            }
        )),
        (0f32..0.5, 0f32..0.5, 0f32..200.0).prop_map(|(d, s, n)| Material::Phong(Phong {
            kd: Rgb::splat(d),
            ks: Rgb::splat(s),
            exponent: n
        })),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, .. ProptestConfig::default() })]

    #[test]
    fn rgbe_round_trip_within_one_step(r in 0f32..1.0, g in 0f32..1.0, b in 0f32..1.0, e in -100i32..100) {
        let c = Rgb::new(r, g, b) * 2f32.powi(e);
        let d = rgbe_decode(rgbe_encode(c).unwrap());
        let m = c.max_element();
        if m > 1e-38 {
            prop_assert!((d - c).abs().max_element() <= m / 128.0, "{c} -> {d}");
        } else {
            prop_assert_eq!(d, Rgb::ZERO);
        }
    }

    #[test]
    fn rgbe_rejects_non_finite_and_negative(x in prop_oneof![Just(f32::NAN), Just(f32::INFINITY), Just(f32::NEG_INFINITY), -1e30f32..-1e-30]) {
        prop_assert!(rgbe_encode(Rgb::new(0.5, x, 0.5)).is_err());
    }

    #[test]
    fn direction_code_within_one_degree(w in unit_vec()) {
        let d = oct_decode(oct_encode(w, 8), 8);
        prop_assert!(w.dot(d).clamp(-1.0, 1.0).acos().to_degrees() < 1.0);
        let p = Photon::new(Vec3::ZERO, w, Rgb::ONE, w).unwrap();
        prop_assert!(p.wi().dot(w) > 0.999 && p.normal().dot(w) > 0.999);
    }

    #[test]
    fn bsdf_samples_are_consistent(m in material(), wo in upper_hemisphere(), wi in upper_hemisphere(),
                                   u0 in 0f32..1.0, u1 in 0f32..1.0, u2 in 0f32..1.0) {
        if let Some(s) = m.sample(wo, u0, Vec2::new(u1, u2), TransportMode::Radiance) {
            prop_assert!((s.wi.length() - 1.0).abs() < 1e-3);
            prop_assert!(s.pdf > 0.0 && s.pdf.is_finite());
            prop_assert!(s.f.is_finite() && s.f.min_element() >= 0.0);
            // The density `sample` reports is `pdf` at the same wi. Each material here computes
            // both through one function, so they agree to the bit; 1e-5 relative (~100 ulp)
            // leaves room for a material whose sampling path computes it another way.
            let pdf = m.pdf(wo, s.wi, TransportMode::Radiance);
            prop_assert!((pdf - s.pdf).abs() <= 1e-5 * pdf, "pdf {pdf} vs sampled {}", s.pdf);
        }
        let f = m.eval(wo, wi, TransportMode::Radiance);
        prop_assert!(f.is_finite() && f.min_element() >= 0.0);
        if f.max_element() > 0.0 {
            prop_assert!(m.pdf(wo, wi, TransportMode::Radiance) > 0.0, "f > 0 but pdf = 0 for {m:?}");
        }
        let g = m.eval(wi, wo, TransportMode::Importance);
        prop_assert!((f - g).abs().max_element() <= 1e-3 * f.max_element().max(1.0), "not reciprocal: {f} vs {g}");
    }

    #[test]
    fn kdtree_matches_brute_force(pts in prop::collection::vec((0f32..1.0, 0f32..1.0, 0f32..1.0), 0..300),
                                  q in (0f32..1.0, 0f32..1.0, 0f32..1.0), k in 1usize..40, r in 0f32..0.8) {
        let photons: Vec<Photon> = pts.iter().map(|&(x, y, z)| Photon::new(Vec3::new(x, y, z), Vec3::Z, Rgb::ONE, Vec3::Z).unwrap()).collect();
        let q = Vec3::new(q.0, q.1, q.2);
        let mut brute: Vec<f32> = photons.iter().map(|p| (p.position() - q).length_squared()).filter(|&d| d <= r * r).collect();
        brute.sort_by(f32::total_cmp);
        brute.truncate(k);
        let tree = KdTree::build(photons);
        let mut out = Vec::new();
        tree.knn(q, k, r, &mut out);
        let mut got: Vec<f32> = out.iter().map(|n| n.d2).collect();
        got.sort_by(f32::total_cmp);
        prop_assert_eq!(got, brute);
    }

    #[test]
    fn ray_hits_interior_points_and_misses_outside(a in unit_vec(), b in unit_vec(), c in unit_vec(),
                                                   b1 in 0.01f32..0.98, t in 0.01f32..0.98, dir in unit_vec()) {
        let tri = [a * 2.0, b * 2.0, c * 2.0];
        let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
        prop_assume!(n.length() > 0.1 && dir.dot(n.normalize()).abs() > 0.05);
        let b2 = (1.0 - b1) * t;
        let inside = tri[0] * (1.0 - b1 - b2) + tri[1] * b1 + tri[2] * b2;
        let ray = Ray::new(inside - dir * 3.0, dir);
        let hit = intersect_triangle(&ray, tri);
        prop_assert!(hit.is_some(), "missed an interior point");
        prop_assert!((hit.unwrap().t - 3.0).abs() < 1e-3);
        // A point clearly outside edge (0, 1): negative barycentric for vertex 2.
        let outside = tri[0] * (1.0 - b1 + 0.05) + tri[1] * b1 - tri[2] * 0.05;
        let ray = Ray::new(outside - dir * 3.0, dir);
        prop_assert!(intersect_triangle(&ray, tri).is_none(), "hit a point outside");
    }
}
