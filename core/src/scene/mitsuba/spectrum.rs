//! Spectra as Mitsuba 3's rgb variants reduce them to RGB when a file loads
//! (`spectrum_list_to_srgb`, src/core/spectrum.cpp): the piecewise-linear spectrum through
//! the given wavelength:value pairs, zero outside them, is integrated against the CIE 1931
//! matching functions by 1000 evenly spaced samples over [360, 830] nm, normalised by
//! `Y_NORMALIZATION` and taken from XYZ to linear sRGB. Reflectances (outside an emitter) are
//! weighted by D65 and clamped to [0, 1], except a conductor's `eta` and `k`; an emitter's
//! spectrum is unweighted and unclamped. A uniform spectrum is that value outside an emitter,
//! and inside one XYZ = (v, v, v), equal-energy white.

use super::cie::{TABLE, Y_NORMALIZATION};
use glam::{DVec3, Vec3};

const CIE_MIN: f64 = 360.0;
const CIE_MAX: f64 = 830.0;

/// Mitsuba's `xyz_to_srgb` (linear Rec. 709 primaries, D65 white).
fn xyz_to_srgb(c: DVec3) -> DVec3 {
    DVec3::new(
        3.240479 * c.x - 1.537150 * c.y - 0.498535 * c.z,
        -0.969256 * c.x + 1.875991 * c.y + 0.041556 * c.z,
        0.055648 * c.x - 0.204043 * c.y + 1.057311 * c.z,
    )
}

/// (x̄, ȳ, z̄) and D65 at `lambda` nm, interpolated linearly in the 5 nm table.
fn cie(lambda: f64) -> (DVec3, f64) {
    let t = ((lambda - CIE_MIN) / 5.0).clamp(0.0, (TABLE.len() - 1) as f64);
    let i = (t as usize).min(TABLE.len() - 2);
    let f = t - i as f64;
    let lerp = |k: usize| TABLE[i][k] as f64 * (1.0 - f) + TABLE[i + 1][k] as f64 * f;
    (DVec3::new(lerp(0), lerp(1), lerp(2)), lerp(3))
}

/// How a property's spectrum becomes RGB, by where it stands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Role {
    /// An emitter's radiance, intensity or irradiance: unweighted, unclamped.
    Emission,
    /// A reflectance: D65-weighted and clamped to [0, 1].
    Reflectance,
    /// A conductor's `eta` or `k`: D65-weighted, unclamped.
    Index,
}

/// The RGB of the spectrum through `(wavelength nm, value)` pairs (wavelengths increasing),
/// and whether it was clamped into [0, 1].
pub(super) fn list_to_srgb(pairs: &[(f64, f64)], role: Role) -> (Vec3, bool) {
    const STEPS: usize = 1000;
    let (first, last) = (pairs[0].0, pairs[pairs.len() - 1].0);
    let mut xyz = DVec3::ZERO;
    for i in 0..STEPS {
        let x = CIE_MIN + (i as f64 / (STEPS - 1) as f64) * (CIE_MAX - CIE_MIN);
        if x < first || x > last {
            continue;
        }
        let j = pairs
            .partition_point(|p| p.0 <= x)
            .clamp(1, pairs.len() - 1)
            - 1;
        let ((x0, y0), (x1, y1)) = (pairs[j], pairs[j + 1]);
        let y = y0 + (y1 - y0) * (x - x0) / (x1 - x0);
        let (cmf, d65) = cie(x);
        let w = if role == Role::Emission { 1.0 } else { d65 };
        xyz += cmf * w * y;
    }
    xyz *= (CIE_MAX - CIE_MIN) / STEPS as f64 * Y_NORMALIZATION;
    let rgb = xyz_to_srgb(xyz);
    if role == Role::Reflectance && (rgb.min_element() < 0.0 || rgb.max_element() > 1.0) {
        return (rgb.clamp(DVec3::ZERO, DVec3::ONE).as_vec3(), true);
    }
    (rgb.as_vec3(), false)
}

/// The RGB of a uniform spectrum of value `v`.
pub(super) fn uniform_to_srgb(v: f32, role: Role) -> Vec3 {
    match role {
        Role::Emission => xyz_to_srgb(DVec3::splat(v as f64)).as_vec3(),
        _ => Vec3::splat(v),
    }
}

/// "400:0.1, 500:0.5, …" (or whitespace between pairs) as increasing (wavelength, value)
/// pairs; a message naming the first bad pair otherwise.
pub(super) fn parse_pairs(s: &str) -> Result<Vec<(f64, f64)>, String> {
    let mut pairs = Vec::new();
    for token in s.split(|c: char| c == ',' || c.is_whitespace()) {
        let token = token.trim();
        if token.is_empty() {
            continue;
        }
        let bad = || format!("`{token}` is not a wavelength:value pair");
        let (l, v) = token.split_once(':').ok_or_else(bad)?;
        let (l, v): (f64, f64) = (
            l.trim().parse().map_err(|_| bad())?,
            v.trim().parse().map_err(|_| bad())?,
        );
        if !(l.is_finite() && v.is_finite()) {
            return Err(bad());
        }
        pairs.push((l, v));
    }
    check(pairs)
}

/// A Mitsuba `.spd` file's text: one "wavelength value" pair per line, `#` comments.
pub(super) fn parse_spd(text: &str) -> Result<Vec<(f64, f64)>, String> {
    let mut pairs = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let nums: Vec<f64> = line
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|_| format!("line {}: `{line}` is not two numbers", n + 1))?;
        match nums[..] {
            [l, v] if l.is_finite() && v.is_finite() => pairs.push((l, v)),
            _ => return Err(format!("line {}: `{line}` is not two numbers", n + 1)),
        }
    }
    check(pairs)
}

fn check(pairs: Vec<(f64, f64)>) -> Result<Vec<(f64, f64)>, String> {
    if pairs.len() < 2 {
        return Err("a spectrum needs at least two wavelength:value pairs".into());
    }
    if let Some(w) = pairs.windows(2).find(|w| w[1].0 <= w[0].0) {
        return Err(format!(
            "wavelengths must increase ({} nm follows {} nm)",
            w[1].0, w[0].0
        ));
    }
    Ok(pairs)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values Mitsuba 3.9.1 gives for the same spectra (`mi.spectrum_list_to_srgb` and
    /// a loaded plugin's `traverse`), to its float precision.
    #[test]
    fn spectra_reduce_to_mitsubas_rgb() {
        let near = |a: Vec3, b: [f32; 3]| (a - Vec3::from(b)).abs().max_element() < 2e-5;
        type Case<'a> = (&'a [(f64, f64)], Role, [f32; 3], bool);
        let cases: [Case; 4] = [
            (
                &[(400.0, 0.1), (550.0, 0.9), (700.0, 0.3)],
                Role::Reflectance,
                [0.619834, 0.828213, 0.336797],
                false,
            ),
            (
                &[(400.0, 0.1), (500.0, 1.0), (700.0, 0.1)],
                Role::Reflectance,
                [0.319262, 0.858461, 0.563275],
                false,
            ),
            (
                &[(400.0, 1.0), (550.0, 9.0), (700.0, 3.0)],
                Role::Emission,
                [7.4752, 7.92043, 2.93679],
                false,
            ),
            (
                &[(400.0, 2.0), (700.0, 2.0)],
                Role::Reflectance,
                [1.0, 1.0, 1.0],
                true,
            ),
        ];
        for (pairs, role, want, clamped) in cases {
            let (got, c) = list_to_srgb(pairs, role);
            assert!(near(got, want), "{pairs:?} {role:?}: {got} not {want:?}");
            assert_eq!(c, clamped);
        }
        let (eta, _) = list_to_srgb(&[(400.0, 0.2), (700.0, 0.3)], Role::Index);
        assert!(near(eta, [0.279483, 0.247597, 0.212586]), "{eta}");
        assert!(near(
            uniform_to_srgb(2.5, Role::Emission),
            [3.01198, 2.37073, 2.27229]
        ));
        assert_eq!(uniform_to_srgb(0.5, Role::Reflectance), Vec3::splat(0.5));
    }

    #[test]
    fn malformed_spectra_are_refused_with_the_pair() {
        assert!(parse_pairs("400:0.5, 500").unwrap_err().contains("`500`"));
        assert!(parse_pairs("400:0.5").unwrap_err().contains("two"));
        assert!(parse_pairs("500:0.5, 400:0.5")
            .unwrap_err()
            .contains("increase"));
        assert!(parse_pairs("400:x, 500:1").is_err());
        assert_eq!(
            parse_spd("# header\n400 0.5\n\n700 0.25\n").unwrap(),
            vec![(400.0, 0.5), (700.0, 0.25)]
        );
        assert!(parse_spd("400 0.5 1\n").unwrap_err().contains("line 1"));
    }
}
