//! The build targets a CPU level (`.cargo/config.toml`: x86-64-v3 on x86-64); on a CPU without
//! those instructions the binary would die of SIGILL somewhere inside a render. This check runs
//! first in `main` and turns that into an error that says what to do.

/// The instruction-set features this binary was compiled to use that `has` says the CPU lacks.
#[cfg(target_arch = "x86_64")]
fn missing(has: impl Fn(&str) -> bool) -> Vec<&'static str> {
    // The features of x86-64-v2 and v3 (the psABI's levels), each as compiled in or not.
    let compiled: [(&str, bool); 14] = [
        ("sse3", cfg!(target_feature = "sse3")),
        ("ssse3", cfg!(target_feature = "ssse3")),
        ("sse4.1", cfg!(target_feature = "sse4.1")),
        ("sse4.2", cfg!(target_feature = "sse4.2")),
        ("popcnt", cfg!(target_feature = "popcnt")),
        ("cmpxchg16b", cfg!(target_feature = "cmpxchg16b")),
        ("avx", cfg!(target_feature = "avx")),
        ("avx2", cfg!(target_feature = "avx2")),
        ("bmi1", cfg!(target_feature = "bmi1")),
        ("bmi2", cfg!(target_feature = "bmi2")),
        ("f16c", cfg!(target_feature = "f16c")),
        ("fma", cfg!(target_feature = "fma")),
        ("lzcnt", cfg!(target_feature = "lzcnt")),
        ("movbe", cfg!(target_feature = "movbe")),
    ];
    compiled
        .into_iter()
        .filter(|&(name, on)| on && !has(name))
        .map(|(name, _)| name)
        .collect()
}

#[cfg(target_arch = "x86_64")]
fn cpu_has(name: &str) -> bool {
    // The macro takes literals only.
    match name {
        "sse3" => is_x86_feature_detected!("sse3"),
        "ssse3" => is_x86_feature_detected!("ssse3"),
        "sse4.1" => is_x86_feature_detected!("sse4.1"),
        "sse4.2" => is_x86_feature_detected!("sse4.2"),
        "popcnt" => is_x86_feature_detected!("popcnt"),
        "cmpxchg16b" => is_x86_feature_detected!("cmpxchg16b"),
        "avx" => is_x86_feature_detected!("avx"),
        "avx2" => is_x86_feature_detected!("avx2"),
        "bmi1" => is_x86_feature_detected!("bmi1"),
        "bmi2" => is_x86_feature_detected!("bmi2"),
        "f16c" => is_x86_feature_detected!("f16c"),
        "fma" => is_x86_feature_detected!("fma"),
        "lzcnt" => is_x86_feature_detected!("lzcnt"),
        "movbe" => is_x86_feature_detected!("movbe"),
        _ => false,
    }
}

/// An error naming the missing features and how to build for this CPU, or `None`.
#[inline(never)]
pub fn check() -> Option<String> {
    #[cfg(target_arch = "x86_64")]
    {
        let lacking = missing(cpu_has);
        if !lacking.is_empty() {
            return Some(format!(
                "this photonfarm was built for x86-64-v3 CPUs (AVX2, FMA; .cargo/config.toml) and this CPU lacks {}; \
                 build it for this CPU with RUSTFLAGS=\"-C target-cpu=native\" cargo build --release -p photonfarm, \
                 and run that same build on every machine of the farm",
                lacking.join(", ")
            ));
        }
    }
    None
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    #[test]
    fn names_exactly_the_compiled_features_the_cpu_lacks() {
        // A CPU with everything lacks nothing; one without AVX2 lacks it only if it was compiled in.
        assert!(missing(|_| true).is_empty());
        let no_avx2 = missing(|f| f != "avx2");
        assert_eq!(no_avx2.is_empty(), !cfg!(target_feature = "avx2"));
        assert!(no_avx2.iter().all(|&f| f == "avx2"));
        // This machine runs the tests, so it has what they were compiled for.
        assert_eq!(check(), None);
        // Every feature compiled in is one the detector knows (and finds, on this machine).
        for f in missing(|_| false) {
            assert!(cpu_has(f), "{f}");
        }
    }
}
