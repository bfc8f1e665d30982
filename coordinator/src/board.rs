//! Which tiles of a job are queued, in flight and done, and who rendered them.

use crate::*;

/// Shared tile bookkeeping of one job; tiles are known by their index in `rects`.
pub(crate) struct TileBoard {
    rects: Vec<TileRect>,
    queue: VecDeque<usize>,
    in_flight: HashSet<usize>,
    duplicated: HashSet<usize>,
    /// Finished tiles by index: assembly walks them in index order.
    pub done: BTreeMap<usize, Tile>,
    /// Kept tiles per worker address (a duplicated tile counts for the one whose copy was kept).
    pub by_worker: BTreeMap<String, u32>,
}

impl TileBoard {
    pub fn new(rects: Vec<TileRect>) -> Self {
        TileBoard {
            queue: (0..rects.len()).collect(),
            rects,
            in_flight: HashSet::new(),
            duplicated: HashSet::new(),
            done: BTreeMap::new(),
            by_worker: BTreeMap::new(),
        }
    }
    /// The next tile to render: a queued one, or else a straggler still in flight elsewhere.
    pub fn take(&mut self) -> Option<(usize, TileRect)> {
        if let Some(t) = self.queue.pop_front() {
            self.in_flight.insert(t);
            return Some((t, self.rects[t]));
        }
        let straggler = self
            .in_flight
            .iter()
            .copied()
            .filter(|t| !self.duplicated.contains(t) && !self.done.contains_key(t))
            .min();
        if let Some(t) = straggler {
            self.duplicated.insert(t);
        }
        straggler.map(|t| (t, self.rects[t]))
    }
    pub fn complete(&mut self, index: usize, tile: Tile, worker: &str) {
        self.in_flight.remove(&index);
        if let std::collections::btree_map::Entry::Vacant(e) = self.done.entry(index) {
            e.insert(tile);
            *self.by_worker.entry(worker.to_string()).or_default() += 1;
        }
    }
    /// A tile finished before a restart (from the store): done, and counted for nobody.
    pub fn restore(&mut self, index: usize, tile: Tile) {
        self.queue.retain(|&t| t != index);
        self.done.insert(index, tile);
    }
    pub fn rect(&self, index: usize) -> Option<TileRect> {
        self.rects.get(index).copied()
    }
    pub fn fail(&mut self, t: usize) {
        if !self.done.contains_key(&t) {
            self.in_flight.remove(&t);
            self.duplicated.remove(&t);
            self.queue.push_front(t);
        }
    }
    /// How many tiles the image has.
    pub fn tile_count(&self) -> usize {
        self.rects.len()
    }
    /// The image's size: the far corner of its tiles.
    pub fn extent(&self) -> (u32, u32) {
        self.rects.iter().fold((0, 0), |(w, h), r| {
            (w.max(r.x0 + r.width), h.max(r.y0 + r.height))
        })
    }
    pub fn finished(&self) -> bool {
        self.done.len() == self.rects.len()
    }
}
