//! Any bytes in, an error or a scene out: never a panic, a hang or an abort.
#![no_main]

use libfuzzer_sys::fuzz_target;
use photonfarm_core::scene::{build, parse, AssetSource};

struct NoAssets;
impl AssetSource for NoAssets {
    fn read(&self, path: &str) -> Result<Vec<u8>, String> {
        Err(format!("no asset {path} while fuzzing"))
    }
}

fuzz_target!(|data: &[u8]| {
    if let Ok(src) = std::str::from_utf8(data) {
        if let Ok(desc) = parse(src, "fuzz.json") {
            let _ = build(&desc, "fuzz.json", &NoAssets);
        }
    }
});
