//! A `textured` material: parameters besides the base colour read from textures at each
//! hit (Mitsuba's textured `alpha`, `specular_reflectance`, `eta`, …).

use super::material::{material, Texels, TextureLoader};
use super::*;

/// A material with its α, tints or complex index from textures.
pub(super) fn textured(
    ctx: &Ctx,
    field: &str,
    t: &TexturedDesc,
    loader: &mut TextureLoader,
) -> Result<(Material, MaterialMaps), SceneError> {
    use Material as M;
    let f = format!("{field}.textured");
    let (m, mut maps) = material(ctx, &format!("{f}.material"), &t.material, loader)?;
    let anisotropic = matches!(m, M::Conductor(_) | M::RoughDielectric(_));
    let dielectric = matches!(
        m,
        M::Dielectric(_) | M::ThinDielectric(_) | M::RoughDielectric(_)
    );
    let conductor = matches!(m, M::Conductor(_) | M::Mirror(_));
    let takes_specular = conductor
        || dielectric
        || matches!(m, M::Plastic(_) | M::SmoothPlastic(_) | M::RoughPlastic(_));
    let thin_principled = matches!(m, M::PrincipledThin(_));
    // (field, texture, whether the material has it, what has it, how its texels are read)
    #[rustfmt::skip]
    let slots = [
        ("alpha", &t.alpha, anisotropic || matches!(m, M::Plastic(_)), "a conductor, rough dielectric or plastic", Texels::Luminance),
        ("alpha_u", &t.alpha_u, anisotropic, "a rough conductor or rough dielectric", Texels::Luminance),
        ("alpha_v", &t.alpha_v, anisotropic, "a rough conductor or rough dielectric", Texels::Luminance),
        ("specular", &t.specular, takes_specular, "a conductor, mirror, dielectric or plastic", Texels::Reflectance),
        ("transmission", &t.transmission, dielectric, "a dielectric", Texels::Reflectance),
        ("eta", &t.eta, conductor || thin_principled, "a conductor, mirror or principled_thin",
            if thin_principled { Texels::Scalar } else { Texels::Colour }),
        ("k", &t.k, conductor, "a conductor or mirror", Texels::Colour),
    ];

    let mut loaded = Vec::new();
    for (name, tex, has, what, texels) in slots {
        let Some(tex) = tex else {
            loaded.push(None);
            continue;
        };
        if !has {
            return Err(ctx.err(
                format!("{f}.{name}"),
                format!("only {what} has a `{name}` to texture"),
            ));
        }
        loaded.push(Some(loader.load(
            ctx,
            &format!("{f}.{name}"),
            tex,
            texels,
        )?));
    }
    let [alpha, alpha_u, alpha_v, specular, transmission, eta, k] = loaded[..] else {
        unreachable!("one slot per field")
    };
    if alpha.is_some() && (alpha_u.is_some() || alpha_v.is_some()) {
        return Err(ctx.err(
            format!("{f}.alpha"),
            "give `alpha`, or `alpha_u` and `alpha_v`, not both",
        ));
    }
    maps.alpha = alpha;
    maps.alpha_u = alpha_u;
    maps.alpha_v = alpha_v;
    maps.specular = specular;
    maps.transmission = transmission;
    maps.eta = eta;
    maps.k = k;
    Ok((m, maps))
}
