//! Times `photonfarm_core::scene::ply::parse` against ply-rs's `read_ply` (generic elements, no
//! conversion to triangles) on the same generated file, three times each, alternating.
use std::time::Instant;
fn main() {
    let n = 1_000_000usize;
    let mut ply = format!("ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n", 2 * n).into_bytes();
    for i in 0..n { for c in [i as f32, (i % 7) as f32, (i % 13) as f32] { ply.extend(c.to_le_bytes()); } }
    for i in 0..2 * n { ply.push(3); for k in 0..3 { ply.extend((((i / 2 + k) % n) as i32).to_le_bytes()); } }
    println!("file {} MB", ply.len() / 1_000_000);
    for _ in 0..3 {
        let t = Instant::now();
        let m = photonfarm_core::scene::ply::parse(&ply).unwrap();
        let ours = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let p = ply_rs::parser::Parser::<ply_rs::ply::DefaultElement>::new();
        let r = p.read_ply(&mut std::io::Cursor::new(&ply)).unwrap();
        let theirs = t.elapsed().as_secs_f64();
        println!("photonfarm ply::parse {ours:.3} s ({} tris), ply-rs read_ply {theirs:.3} s ({} faces)", m.triangles.len(), r.payload["face"].len());
    }
}
