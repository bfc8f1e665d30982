//! A time budget's render in rounds of samples, so that the clock, not only the pilot's
//! prediction, ends it.
//!
//! `--time` plans spp from a pilot of a fraction of a second (`budget::plan`); the render is
//! then most of the budget, and its measured time strayed 0.71–1.29× from the prediction
//! (the pilot's timing noise, the machine's speed moving during the render:
//! docs/PERFORMANCE.md), which put whole commands past the budget + 10%. Here the render runs
//! in rounds over the whole image, each round samples [a, b) of every pixel continuing the
//! pixel's f64 accumulator; after each round the next is sized from the last round's
//! measured seconds per sample to what is left before the deadline, so the render ends at
//! the deadline whatever the prediction said (and also uses time a slow prediction left).
//!
//! The image is bit for bit one pass's at the spp that ran, because nothing a pixel adds
//! depends on where a round cut its samples: sample s draws from `Rng::camera(…, s)` alone
//! (at iteration 0, whose Sobol index is s), the accumulator is carried in f64 as one pass
//! adds, and the rounds are cut at multiples of the integrator's `sample_span` (pm's caustic
//! memo starts afresh at those). The spp that ran is written back into the settings, so a
//! re-run or a farm render of them repeats the image.

use super::driver::{render_pixels, tile_of};
use super::{Prepared, RenderOutput};
use crate::film::{tiles, PixelAccumulator, TileRect, TileStats};
use crate::scene::Scene;
use rayon::prelude::*;
use std::time::Instant;

/// One round: its samples and wall seconds.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Round {
    pub samples: u32,
    pub seconds: f64,
}

/// The samples of the next round. `planned`: the plan's spp; `span`: rounds other than the
/// last are multiples of it; `done`: samples per pixel so far; `seconds_per_sample`: the last
/// round's wall seconds per sample of every pixel (None before the first); `seconds_left`:
/// until the deadline. 0 ends the render (never before one round).
///
/// The first round takes half the plan; each further one half of what the measured rate
/// fits, so the error of a round's prediction bears on a shrinking rest, until what fits is
/// at most a quarter of the plan (or one span): that is the last round.
pub fn next_round(
    planned: u32,
    span: u32,
    done: u32,
    seconds_per_sample: Option<f64>,
    seconds_left: f64,
) -> u32 {
    let span = span.max(1);
    if !done.is_multiple_of(span) {
        // The round before was cut off the span: it was the last.
        return 0;
    }
    let fits = match seconds_per_sample {
        None => planned.max(1),
        Some(rate) => {
            let n = (seconds_left.max(0.0) / rate.max(1e-12)).floor();
            n.min((u32::MAX - done) as f64) as u32
        }
    };
    let last = (planned / 4).max(span);
    if fits <= last {
        return fits;
    }
    (fits / 2 / span * span).max(span)
}

/// Renders `prepared` (iteration 0) in rounds until `deadline` (see the module's header):
/// tiles as `render_image` renders them, the rounds' sizes from [`next_round`]. Sets
/// `prepared.settings.spp` to the samples that ran. `progress` is called once per tile and
/// round. None if the integrator's samples cannot be cut (`IterationData::sample_span`) or the
/// iteration is not the first.
pub fn render_until(
    scene: &Scene,
    prepared: &mut Prepared,
    deadline: Instant,
    progress: &(dyn Fn() + Sync),
) -> Option<(RenderOutput, Vec<Round>)> {
    let span = prepared.data.sample_span()?;
    let planned = prepared.settings.spp;
    render_rounds(scene, prepared, progress, |done, rate| {
        let left = deadline.saturating_duration_since(Instant::now());
        next_round(planned, span, done, rate, left.as_secs_f64())
    })
}

/// Renders `prepared` in rounds: `next(done, last round's seconds per sample)` gives each
/// round's samples, 0 ends (after one round at least). A round off the span is the last,
/// whatever `next` says after it (the image would not be one pass's). None as in
/// [`render_until`].
pub fn render_rounds(
    scene: &Scene,
    prepared: &mut Prepared,
    progress: &(dyn Fn() + Sync),
    mut next: impl FnMut(u32, Option<f64>) -> u32,
) -> Option<(RenderOutput, Vec<Round>)> {
    let span = prepared.data.sample_span()?.max(1);
    if prepared.iteration != 0 {
        return None;
    }
    let t0 = Instant::now();
    let rects = tiles(
        scene.camera.width,
        scene.camera.height,
        prepared.settings.tile_size,
    );
    let mut state: Vec<(TileRect, Vec<PixelAccumulator>, TileStats)> = rects
        .iter()
        .map(|&r| {
            (
                r,
                vec![PixelAccumulator::default(); r.pixel_count()],
                TileStats::default(),
            )
        })
        .collect();
    let (mut done, mut rate, mut rounds) = (0u32, None, Vec::new());
    while done.is_multiple_of(span) {
        let n = next(done, rate);
        if n == 0 && done > 0 {
            break;
        }
        let n = n.max(1);
        let t = Instant::now();
        let p = &*prepared;
        state
            .par_iter_mut()
            .with_max_len(1)
            .for_each(|(rect, accs, stats)| {
                let tt = Instant::now();
                render_pixels(scene, p, *rect, done..done + n, accs, stats);
                stats.seconds += tt.elapsed().as_secs_f64();
                progress();
            });
        let seconds = t.elapsed().as_secs_f64();
        rounds.push(Round {
            samples: n,
            seconds,
        });
        rate = Some(seconds / n as f64);
        done += n;
    }
    prepared.settings.spp = done;
    let rendered: Vec<_> = state
        .into_iter()
        .map(|(rect, accs, stats)| tile_of(rect, &accs, stats))
        .collect();
    let output = RenderOutput::of_tiles(scene, prepared, rendered, t0.elapsed().as_secs_f64());
    Some((output, rounds))
}

#[cfg(test)]
mod tests {
    use super::next_round;

    #[test]
    fn rounds_halve_what_fits_and_the_last_takes_the_rest() {
        // As predicted: 400 spp at 1/1024 s each (exact in binary), 16-sample spans.
        let ms = 1.0 / 1024.0;
        let (mut done, mut left, mut sizes) = (0, 400.0 * ms, Vec::new());
        loop {
            let rate = (done > 0).then_some(ms);
            let n = next_round(400, 16, done, rate, left);
            if n == 0 && done > 0 {
                break;
            }
            sizes.push(n);
            done += n;
            left -= n as f64 * ms;
        }
        assert_eq!(sizes, [192, 96, 48, 64]);
        assert_eq!((done, left), (400, 0.0));
    }

    #[test]
    fn a_slow_machine_ends_at_the_deadline_and_a_fast_one_uses_the_time() {
        let ms = 1.0 / 1024.0;
        // The first round (192 of the plan's 400) ran twice as slow as planned.
        assert_eq!(next_round(400, 16, 192, Some(2.0 * ms), 16.0 * ms), 8);
        // Faster than planned: what fits beyond the plan is taken, in halves.
        assert_eq!(next_round(400, 16, 192, Some(0.5 * ms), 208.0 * ms), 208);
        // Nothing fits: the render ends, but never before its first round.
        assert_eq!(next_round(400, 16, 192, Some(ms), 0.0), 0);
        assert_eq!(next_round(0, 16, 0, None, 0.0), 1);
        // After a round off the span nothing follows, whatever the time left.
        assert_eq!(next_round(7, 16, 7, Some(ms), 100.0), 0);
    }
}
