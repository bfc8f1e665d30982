//! The build targets a CPU level (`.cargo/config.toml`: x86-64-v3 on x86-64); on a CPU without
//! those instructions the binary would die of SIGILL somewhere inside a render. This check runs
//! first in `main` and turns that into an error that says what to do.

/// Each feature of x86-64-v2 and v3 (the psABI's levels): its name, whether this binary was
/// compiled to use it, and whether this CPU has it. (Both macros take literals only.)
#[cfg(target_arch = "x86_64")]
macro_rules! features {
    ($($name:tt),*) => {
        [$(($name, cfg!(target_feature = $name), is_x86_feature_detected!($name))),*]
    };
}

/// The features compiled in that the CPU lacks.
#[cfg(target_arch = "x86_64")]
fn missing(features: &[(&'static str, bool, bool)]) -> Vec<&'static str> {
    features
        .iter()
        .filter(|&&(_, compiled, present)| compiled && !present)
        .map(|&(name, _, _)| name)
        .collect()
}

#[cfg(target_arch = "x86_64")]
fn this_cpu() -> [(&'static str, bool, bool); 14] {
    features!(
        "sse3",
        "ssse3",
        "sse4.1",
        "sse4.2",
        "popcnt",
        "cmpxchg16b",
        "avx",
        "avx2",
        "bmi1",
        "bmi2",
        "f16c",
        "fma",
        "lzcnt",
        "movbe"
    )
}

/// An error naming the missing features and how to build for this CPU, or `None`.
#[inline(never)]
pub fn check() -> Option<String> {
    #[cfg(target_arch = "x86_64")]
    {
        let lacking = missing(&this_cpu());
        if !lacking.is_empty() {
            return Some(format!(
                "this photonfarm was compiled for CPU features this CPU lacks: {} (.cargo/config.toml builds for x86-64-v3); \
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
        let list = [
            ("a", true, true),
            ("b", true, false),
            ("c", false, false),
            ("d", false, true),
        ];
        assert_eq!(missing(&list), ["b"]);
        // This machine runs the tests, so it has what they were compiled for.
        assert_eq!(check(), None);
    }
}
