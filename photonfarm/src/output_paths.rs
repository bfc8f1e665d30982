//! Output files are checked before any work (a render that cannot write its image fails in
//! the first millisecond, not after the render): the folder is created, and a probe file
//! written and removed beside the output.

use anyhow::{bail, Context, Result};
use std::path::Path;

/// Creates `path`'s folder and proves that a file can be written there.
pub fn check_writable(path: &Path) -> Result<()> {
    if path.is_dir() {
        bail!("{} is a folder; name a file to write", path.display());
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    if let Some(dir) = dir {
        // The nearest existing ancestor must be a folder, else `create_dir_all` only says
        // "File exists".
        if let Some(file) = dir.ancestors().find(|a| a.exists() && !a.is_dir()) {
            bail!(
                "cannot write {}: {} is a file, not a folder",
                path.display(),
                file.display()
            );
        }
        std::fs::create_dir_all(dir).with_context(|| {
            format!(
                "cannot create folder {} for {}",
                dir.display(),
                path.display()
            )
        })?;
    }
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let probe = dir
        .unwrap_or(Path::new("."))
        .join(format!(".{name}.photonfarm-probe-{}", std::process::id()));
    std::fs::File::create(&probe).with_context(|| format!("cannot write {}", path.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::check_writable;

    #[test]
    fn unwritable_outputs_are_refused_with_the_reason() {
        let dir = std::env::temp_dir().join(format!("pf-outputs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("a-file");
        std::fs::write(&file, b"x").unwrap();
        let e = check_writable(&file.join("sub/out.exr"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a file, not a folder"), "{e}");
        let e = check_writable(&dir).unwrap_err().to_string();
        assert!(e.contains("is a folder"), "{e}");
        let e = format!(
            "{:#}",
            check_writable(std::path::Path::new("/proc/x.exr")).unwrap_err()
        );
        assert!(e.contains("cannot write /proc/x.exr"), "{e}");
        let ok = dir.join("new/deeper/out.exr");
        check_writable(&ok).unwrap();
        assert!(ok.parent().unwrap().is_dir() && !ok.exists());
        assert_eq!(
            std::fs::read_dir(ok.parent().unwrap()).unwrap().count(),
            0,
            "probe left behind"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
