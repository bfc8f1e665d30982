//! The docs agree with the binary: every command line in README.md, docs/cli.md and
//! docs/farm.md names only flags its subcommand has (read from that subcommand's `--help`),
//! and every concrete `render` line (no placeholders) runs, at a tiny size.

mod common;
use common::*;
use std::path::Path;

/// The command lines of a Markdown file's code blocks (continuations joined, comments cut),
/// as argument lists after `photonfarm` (or `cargo run --release --`).
fn command_lines(md: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut in_code = false;
    let mut pending = String::new();
    for line in md.lines() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if !in_code {
            continue;
        }
        let line = line.split(" # ").next().unwrap_or("").trim_end();
        if let Some(cont) = line.strip_suffix('\\') {
            pending.push_str(cont);
            pending.push(' ');
            continue;
        }
        pending.push_str(line);
        let full = std::mem::take(&mut pending);
        let full = full.trim().trim_start_matches("$ ");
        let rest = full
            .strip_prefix("photonfarm ")
            .or_else(|| full.strip_prefix("cargo run --release -- "))
            .or_else(|| full.split_once("bin/photonfarm ").map(|(_, r)| r));
        if let Some(rest) = rest {
            out.push(rest.split_whitespace().map(str::to_string).collect());
        }
    }
    out
}

#[test]
fn documented_command_lines_use_existing_flags_and_concrete_renders_run() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let tmp = std::env::temp_dir().join(format!("pf-docs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let mut help = std::collections::HashMap::new();
    let (mut lines, mut ran) = (0, 0);
    for doc in ["README.md", "docs/cli.md", "docs/farm.md"] {
        let md = std::fs::read_to_string(root.join(doc)).unwrap();
        for args in command_lines(&md) {
            let sub = args[0].clone();
            let text = help.entry(sub.clone()).or_insert_with(|| {
                let o = bin().args([&sub, "--help"]).output().unwrap();
                assert!(
                    o.status.success(),
                    "{doc}: `photonfarm {sub}` is not a subcommand"
                );
                String::from_utf8_lossy(&o.stdout).into_owned()
            });
            for a in &args[1..] {
                let flag = a.trim_start_matches(['[', '(']);
                let flag = flag.split(['=', ']', '|', ')', ',']).next().unwrap();
                if flag.starts_with("--") && flag.len() > 2 {
                    assert!(
                        text.contains(&format!("{flag} ")) || text.contains(&format!("{flag}\n")),
                        "{doc}: `photonfarm {}` uses {flag}, which `photonfarm {sub} --help` does not list",
                        args.join(" ")
                    );
                }
            }
            lines += 1;
            let placeholder = |a: &String| {
                a.contains(['[', '<', '…', '$', '~', '|'])
                    || (!a.starts_with('-')
                        && a.chars().any(|c| c.is_ascii_alphabetic())
                        && *a == a.to_uppercase())
            };
            let concrete = !args.iter().any(placeholder);
            if sub == "render" && concrete && root.join(&args[1]).exists() {
                // Tiny and short: outputs into a temporary folder, sizes and budgets cut.
                let mut run: Vec<String> = Vec::new();
                let mut it = args[1..].iter();
                while let Some(a) = it.next() {
                    match a.as_str() {
                        "-o" | "--png" | "--stats-json" => {
                            let v = it.next().unwrap();
                            let name = Path::new(v).file_name().unwrap();
                            run.extend([a.clone(), tmp.join(name).display().to_string()]);
                        }
                        "--time" => {
                            it.next();
                            run.extend(["--time".into(), "1".into()]);
                        }
                        _ => run.push(a.clone()),
                    }
                }
                run.extend(["--width", "16", "--height", "16", "-q"].map(String::from));
                let o = bin()
                    .current_dir(&root)
                    .arg("render")
                    .args(&run)
                    .output()
                    .unwrap();
                assert!(
                    o.status.success(),
                    "{doc}: `photonfarm render {}` failed: {}",
                    args[1..].join(" "),
                    String::from_utf8_lossy(&o.stderr)
                );
                ran += 1;
            }
        }
    }
    eprintln!("{lines} documented command lines checked, {ran} renders run");
    assert!(
        lines >= 30 && ran >= 2,
        "{lines} lines, {ran} renders: the parser found too few"
    );
    let _ = std::fs::remove_dir_all(&tmp);
}
