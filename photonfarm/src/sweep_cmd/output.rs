//! The sweep's outputs: the CSV, the Markdown table, the SVG plot with its Pareto front and
//! the false-colour error images.

use super::*;

/// A false-colour map of |a − b| (luminance), 0 black → `scale` and above white, through blue, red, yellow.
pub(super) fn false_colour(a: &[Rgb], b: &[Rgb], scale: f32) -> Vec<Rgb> {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let e = (photonfarm_core::math::luminance((*x - *y).abs()) / scale).clamp(0.0, 1.0);
            let stops = [
                Rgb::ZERO,
                Rgb::new(0.0, 0.0, 1.0),
                Rgb::new(1.0, 0.0, 0.0),
                Rgb::new(1.0, 1.0, 0.0),
                Rgb::ONE,
            ];
            let t = e * 4.0;
            let i = (t.floor() as usize).min(3);
            stops[i].lerp(stops[i + 1], t - i as f32)
        })
        .collect()
}

/// One line per run on stderr, as the sweep goes.
pub(super) fn log_run(ci: usize, rep: u32, cfg: &Config, ran: Option<&Ran>, total: f64, rmse: f64) {
    if let Some(c) = ran {
        eprintln!(
            "  run {ci:3}.{rep}: {:<4} for {:.2} s ran {} × {} (spp {}): {total:.3} s, rmse {rmse:.5}",
            cfg.integrator, cfg.time_budget, c.integrator, c.iterations, c.spp
        );
        return;
    }
    eprintln!(
        "  run {ci:3}.{rep}: {:<3} × {:>3} photons {:>8} k {:>4} gather {:>4} pre {:<3} cache {:<3} spp {:>4}: {total:.3} s, rmse {rmse:.5}",
        cfg.integrator, cfg.iterations, cfg.photons, cfg.k, cfg.gather_rays, if cfg.precomputed { "on" } else { "off" },
        if cfg.irradiance_cache { format!("{}", cfg.ic_error) } else { "off".into() }, cfg.spp
    );
}

/// Per-configuration means over repeats.
pub(super) fn summarise(runs: &[Run]) -> Vec<Run> {
    let mut out: Vec<Run> = Vec::new();
    let mut counts: Vec<f64> = Vec::new();
    for r in runs {
        match out.iter().position(|o| o.config_index == r.config_index) {
            Some(i) => {
                let o = &mut out[i];
                o.shoot += r.shoot;
                o.build += r.build;
                o.ship += r.ship;
                o.gather += r.gather;
                o.render += r.render;
                o.total += r.total;
                counts[i] += 1.0;
            }
            None => {
                out.push(r.clone());
                counts.push(1.0);
            }
        }
    }
    for (o, n) in out.iter_mut().zip(counts) {
        o.shoot /= n;
        o.build /= n;
        o.ship /= n;
        o.gather /= n;
        o.render /= n;
        o.total /= n;
    }
    out
}

/// The error the plot and the Pareto front use: RMSE of images clamped to [0, 1], which the
/// noise of the emitters' edge pixels (radiance ≫ 1) does not dominate.
pub(super) fn plotted_error(r: &Run) -> f64 {
    r.rmse_clamped
}

/// Indices of the fixed-effort runs that no other beats in both time and error (the rows
/// with a time budget are measured against this front, not part of it).
pub(super) fn pareto(runs: &[Run]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..runs.len())
        .filter(|&i| !runs[i].cfg.is_timed())
        .collect();
    idx.sort_by(|&a, &b| runs[a].total.total_cmp(&runs[b].total));
    let mut best = f64::INFINITY;
    let mut front = Vec::new();
    for i in idx {
        if plotted_error(&runs[i]) < best {
            best = plotted_error(&runs[i]);
            front.push(i);
        }
    }
    front
}

/// The front's error at `seconds`: log error interpolated linearly in log time between the
/// front's neighbouring runs (an integrator's own error falls as a power of its time, so
/// between two runs of one integrator this is its curve). None outside the front's times.
pub(super) fn front_at(points: &[(f64, f64)], seconds: f64) -> Option<f64> {
    let mut p = points.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    if !(p.first()?.0..=p.last()?.0).contains(&seconds) {
        return None;
    }
    // The last run no slower than `seconds` (there is one: the first is not) and the next.
    let i = p.partition_point(|q| q.0 <= seconds);
    let (t0, e0) = p[i - 1];
    let Some(&(t1, e1)) = p.get(i) else {
        return Some(e0);
    };
    let f = (seconds / t0).ln() / (t1 / t0).ln();
    if e0 <= 0.0 || e1 <= 0.0 {
        return Some(e0 + f * (e1 - e0));
    }
    Some((e0.ln() + f * (e1 / e0).ln()).exp())
}

/// sweep.md's section on auto: each auto row's error against its candidates' rendered alone
/// for the same budget (the best choice in hindsight), and against the fixed-effort rows'
/// front at the time auto took.
fn auto_section(s: &[Run], front: &[usize]) -> String {
    let points: Vec<(f64, f64)> = front
        .iter()
        .map(|&i| (s[i].total, plotted_error(&s[i])))
        .collect();
    let mut md = String::from(
        "\n## auto against the best choice in hindsight\n\nRMSE [0,1]. **Best candidate**: the lowest of auto's candidates each rendered alone for the same budget (`render --integrator C --time S`, set up as auto would render it). **Front**: the fixed-effort rows' Pareto front (★) read at the time auto took (log error linear in log time between its neighbouring runs).\n\n| run | budget s | took s | pilot s | chose | RMSE [0,1] | best candidate | auto ÷ best | front | auto ÷ front |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in s.iter().filter(|r| r.cfg.is_auto()) {
        let chose = r.ran.as_ref().map_or_else(String::new, |c| {
            format!("{} × {} (spp {})", c.integrator, c.iterations, c.spp)
        });
        let e = plotted_error(r);
        let same_budget = |c: &&Run| {
            c.cfg.is_timed() && !c.cfg.is_auto() && c.cfg.time_budget == r.cfg.time_budget
        };
        let best = s
            .iter()
            .filter(same_budget)
            .min_by(|a, b| plotted_error(a).total_cmp(&plotted_error(b)));
        let (best, best_ratio) = match best {
            Some(b) => (
                format!("{} {:.5}", b.cfg.integrator, plotted_error(b)),
                format!("{:.2}×", e / plotted_error(b)),
            ),
            None => ("–".into(), "–".into()),
        };
        let (front, front_ratio) = match front_at(&points, r.total) {
            Some(f) => (format!("{f:.5}"), format!("{:.2}×", e / f)),
            None => ("outside the rows' times".into(), "–".into()),
        };
        let _ = writeln!(
            md,
            "| {} | {:.2} | {:.2} | {:.2} | {chose} | {e:.5} | {best} | {best_ratio} | {front} | {front_ratio} |",
            r.config_index, r.cfg.time_budget, r.total, r.pilot
        );
    }
    md
}

pub fn write_outputs(dir: &Path, runs: &[Run]) -> Result<()> {
    let mut csv = String::from(
        "config,photons,caustic_photons,k,gather_rays,precomputed,spp,shoot_s,build_s,ship_s,gather_thread_s,render_s,total_s,rmse,rmse_clamped,rel_mse,bias_r,bias_g,bias_b,caustic_rmse,caustic_rel_bias,indirect_rmse,indirect_rel_bias,irradiance_cache,ic_error,integrator,iterations,block_rmse,ic_records,time_budget_s,pilot_s,chosen\n",
    );
    for r in runs {
        let c = &r.cfg;
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{},{},{},{},{},{:.6},{},{:.3},{:.6},{}",
            r.config_index, c.photons, c.caustic_photons, c.k, c.gather_rays, c.precomputed, c.spp, r.shoot, r.build, r.ship,
            r.gather, r.render, r.total, r.err.rmse, r.rmse_clamped, r.err.rel_mse, r.err.bias[0], r.err.bias[1], r.err.bias[2],
            term_csv(r.caustic), term_csv(r.indirect), c.irradiance_cache, c.ic_error, c.integrator, c.iterations, r.block_rmse, r.ic_records,
            c.time_budget, r.pilot, r.ran.as_ref().filter(|_| c.is_auto()).map_or("", |c| c.integrator.as_str())
        );
    }
    std::fs::write(dir.join("sweep.csv"), csv)?;
    let s = summarise(runs);
    let front = pareto(&s);
    let mut md = String::from(
        "| run | integrator × iterations | photons | caustic (requested) | k | gather | precomputed | cache (a) | spp | shoot s | build s | ship s | render s | total s | RMSE | RMSE [0,1] | relMSE | bias (R,G,B) | caustic RMSE (bias) | indirect RMSE (bias) | Pareto |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (i, r) in s.iter().enumerate() {
        let c = &r.cfg;
        let label = match &r.ran {
            Some(ch) if c.is_auto() => format!(
                "auto ({:.2} s) → {} × {}",
                c.time_budget, ch.integrator, ch.iterations
            ),
            Some(_) => format!(
                "{} ({:.2} s) × {}",
                c.integrator, c.time_budget, c.iterations
            ),
            None => format!("{} × {}", c.integrator, c.iterations),
        };
        let _ = writeln!(
            md,
            "| {} | {label} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.5} | {:.5} | {:.5} | {:+.4}, {:+.4}, {:+.4} | {} | {} | {} |",
            r.config_index, c.photons, c.caustic_photons, c.k, c.gather_rays, if c.precomputed { "on" } else { "off" },
            if c.irradiance_cache { format!("on ({}, {} records)", c.ic_error, r.ic_records) } else { "off".into() }, c.spp,
            r.shoot, r.build, r.ship, r.render, r.total, r.err.rmse, r.rmse_clamped, r.err.rel_mse, r.err.bias[0], r.err.bias[1], r.err.bias[2],
            term_md(r.caustic), term_md(r.indirect),
            if front.contains(&i) { "★" } else { "" }
        );
    }
    if s.iter().any(|r| r.cfg.is_auto()) {
        md += &auto_section(&s, &front);
    }
    std::fs::write(dir.join("sweep.md"), md)?;
    std::fs::write(dir.join("sweep.svg"), svg(&s, &front))?;
    Ok(())
}

pub(super) fn term_csv(t: Option<TermError>) -> String {
    t.map_or_else(
        || ",".into(),
        |t| format!("{:.6},{:.6}", t.rmse, t.rel_bias),
    )
}

pub(super) fn term_md(t: Option<TermError>) -> String {
    t.map_or_else(
        || "–".into(),
        |t| format!("{:.5} ({:+.1}%)", t.rmse, 100.0 * t.rel_bias),
    )
}

/// Error (clamped RMSE, log) against total time (log), Pareto front as a line. Plain SVG, no fonts shipped.
pub(super) fn svg(runs: &[Run], front: &[usize]) -> String {
    let (w, h, m) = (640.0, 420.0, 60.0);
    let xs: Vec<f64> = runs.iter().map(|r| r.total.max(1e-6).log10()).collect();
    let ys: Vec<f64> = runs
        .iter()
        .map(|r| plotted_error(r).max(1e-9).log10())
        .collect();
    let (x0, x1) = bounds(&xs);
    let (y0, y1) = bounds(&ys);
    let px = |x: f64| m + (x - x0) / (x1 - x0) * (w - 1.5 * m);
    let py = |y: f64| h - m - (y - y0) / (y1 - y0) * (h - 1.5 * m);
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="11">
<rect width="100%" height="100%" fill="white"/>
<line x1="{m}" y1="{b}" x2="{r}" y2="{b}" stroke="black"/><line x1="{m}" y1="{b}" x2="{m}" y2="{t}" stroke="black"/>
<text x="{cx}" y="{lx}" text-anchor="middle">total time (s, log)</text>
<text x="14" y="{cy}" text-anchor="middle" transform="rotate(-90 14 {cy})">RMSE of [0,1]-clamped images vs reference (log)</text>
"#,
        b = h - m,
        r = w - m / 2.0,
        t = m / 2.0,
        cx = w / 2.0,
        lx = h - 15.0,
        cy = h / 2.0
    );
    for (v, horizontal) in [(x0, true), (x1, true), (y0, false), (y1, false)] {
        let label = format!("{:.3}", 10f64.powf(v));
        if horizontal {
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}" text-anchor="middle">{label}</text>"#,
                px(v),
                h - m + 16.0
            );
        } else {
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}" text-anchor="end">{label}</text>"#,
                m - 4.0,
                py(v) + 4.0
            );
        }
    }
    let mut pts: Vec<usize> = front.to_vec();
    pts.sort_by(|&a, &b| xs[a].total_cmp(&xs[b]));
    let line: Vec<String> = pts
        .iter()
        .map(|&i| format!("{:.1},{:.1}", px(xs[i]), py(ys[i])))
        .collect();
    let _ = writeln!(
        s,
        r#"<polyline points="{}" fill="none" stroke="crimson" stroke-width="1.5"/>"#,
        line.join(" ")
    );
    for (i, r) in runs.iter().enumerate() {
        let (x, y) = (px(xs[i]), py(ys[i]));
        let label = match r.ran.as_ref().filter(|_| r.cfg.is_auto()) {
            // auto: a diamond, named by its choice.
            Some(c) => {
                let _ = writeln!(
                    s,
                    r#"<path d="M{x:.1},{:.1} l5,5 l-5,5 l-5,-5 z" fill="darkorange"/>"#,
                    y - 5.0
                );
                format!("{} auto→{}", r.config_index, c.integrator)
            }
            None => {
                let colour = if front.contains(&i) {
                    "crimson"
                } else if r.cfg.is_timed() {
                    // A candidate rendered for auto's budget.
                    "seagreen"
                } else {
                    "steelblue"
                };
                let _ = writeln!(
                    s,
                    r#"<circle cx="{x:.1}" cy="{y:.1}" r="4" fill="{colour}"/>"#
                );
                r.config_index.to_string()
            }
        };
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" fill="dimgray">{label}</text>"#,
            x + 6.0,
            y - 6.0
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="20" fill="crimson">— Pareto front</text></svg>"#,
        w - 160.0
    );
    s
}

pub(super) fn bounds(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if hi.is_nan() || lo.is_nan() || hi <= lo {
        (lo - 0.5, lo + 0.5)
    } else {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

#[cfg(test)]
mod tests {
    use super::front_at;

    #[test]
    fn the_front_is_read_along_a_power_law_between_its_runs() {
        // e = t^-1/2 through (1, 1) and (4, 1/2): at 2 s, 2^-1/2.
        let front = [(4.0, 0.5), (1.0, 1.0), (16.0, 0.3)];
        let e = front_at(&front, 2.0).unwrap();
        assert!((e - 0.5f64.sqrt()).abs() < 1e-12, "{e}");
        assert_eq!(front_at(&front, 4.0), Some(0.5));
        assert_eq!(front_at(&front, 16.0), Some(0.3));
        // Outside the runs' times there is nothing to compare with.
        assert_eq!(front_at(&front, 0.5), None);
        assert_eq!(front_at(&front, 17.0), None);
        assert_eq!(front_at(&[], 1.0), None);
    }
}
