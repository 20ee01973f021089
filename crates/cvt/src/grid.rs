//! A hashed uniform grid over the projector's triangle boxes: its fast path for queries
//! whose best distance so far is small against a triangle (a seed near the triangle it
//! projected to last time, a point already on the surface).
//!
//! Each triangle is listed in every cell its padded f32 box (the one the BVH holds) meets.
//! Cell coordinates are `⌊(x − o) · (1/c)⌋`, computed in f64: every step is monotone in `x`,
//! so a box that meets a query's cube shares a listed cell with it, and the cells of the
//! cube around a query hold every triangle whose box meets that cube. The grid only lists
//! candidates: the projector still prunes each by its box distance and ranks them by their
//! computed distance, so a query answered here gets the same bits as through the BVH.

use glam::DVec3;
use obvhs::aabb::Aabb;

/// Cells a query may visit before the projector falls back to its BVH (a 3 × 3 × 3 block).
pub(crate) const MAX_QUERY_CELLS: usize = 27;

/// Entries per triangle the grid may hold on average; above it the cell size doubles (a
/// mesh with a few triangles far larger than the rest).
const MAX_ENTRIES_PER_TRIANGLE: usize = 8;

/// Cell coordinates lie in `[-OFFSET, OFFSET)` per axis, packed in 21 bits each.
const OFFSET: i64 = 1 << 20;

/// An empty hash slot.
const EMPTY: u64 = u64::MAX;

/// Triangle slots listed by grid cell, the cells found through an open-addressing table.
pub(crate) struct TriangleGrid {
    origin: DVec3,
    inverse_cell: f64,
    /// `(cell key, start, end)` into `entries`; `EMPTY` keys are free slots.
    table: Vec<(u64, u32, u32)>,
    mask: usize,
    entries: Vec<u32>,
}

impl TriangleGrid {
    /// The grid of `boxes` (one per slot), with the cell size the mean largest side of the
    /// boxes, or `None` when no cell size keeps the grid small (degenerate or huge extents).
    pub(crate) fn new(boxes: &[Aabb], origin: DVec3) -> Option<Self> {
        if boxes.is_empty() {
            return None;
        }
        let sides: f64 = boxes
            .iter()
            .map(|b| f64::from((b.max - b.min).max_element()))
            .sum();
        let mut cell = sides / boxes.len() as f64;
        if !(cell.is_finite() && cell > 0.0) {
            return None;
        }
        let limit = MAX_ENTRIES_PER_TRIANGLE * boxes.len();
        for _ in 0..32 {
            let grid = Self::with_cell(boxes, origin, cell, limit);
            if grid.is_some() {
                return grid;
            }
            cell *= 2.0;
        }
        None
    }

    /// The grid with cells of side `cell`, or `None` if it would hold more than `limit`
    /// entries or a box reaches outside the packable cell range.
    fn with_cell(boxes: &[Aabb], origin: DVec3, cell: f64, limit: usize) -> Option<Self> {
        let inverse_cell = 1.0 / cell;
        let mut grid = Self {
            origin,
            inverse_cell,
            table: Vec::new(),
            mask: 0,
            entries: Vec::new(),
        };
        let mut listed: Vec<(u64, u32)> = Vec::new();
        for (slot, b) in boxes.iter().enumerate() {
            let lo = grid.cell_of(to_f64(b.min))?;
            let hi = grid.cell_of(to_f64(b.max))?;
            let count = (0..3)
                .map(|a| (hi[a] - lo[a] + 1) as usize)
                .product::<usize>();
            if listed.len() + count > limit {
                return None;
            }
            for x in lo[0]..=hi[0] {
                for y in lo[1]..=hi[1] {
                    for z in lo[2]..=hi[2] {
                        listed.push((key([x, y, z]), slot as u32));
                    }
                }
            }
        }
        listed.sort_unstable();
        let cells = listed.chunk_by(|a, b| a.0 == b.0).count();
        let size = (2 * cells).next_power_of_two().max(16);
        grid.table = vec![(EMPTY, 0, 0); size];
        grid.mask = size - 1;
        grid.entries = listed.iter().map(|&(_, slot)| slot).collect();
        let mut start = 0u32;
        for run in listed.chunk_by(|a, b| a.0 == b.0) {
            let end = start + run.len() as u32;
            let mut h = hash(run[0].0) & grid.mask;
            while grid.table[h].0 != EMPTY {
                h = (h + 1) & grid.mask;
            }
            grid.table[h] = (run[0].0, start, end);
            start = end;
        }
        Some(grid)
    }

    /// The cell coordinates of `x`, or `None` outside the packable range (or for NaN).
    #[inline]
    pub(crate) fn cell_of(&self, x: DVec3) -> Option<[i64; 3]> {
        let mut out = [0i64; 3];
        for (a, o) in out.iter_mut().enumerate() {
            let c = ((x[a] - self.origin[a]) * self.inverse_cell).floor();
            if !(c >= -(OFFSET as f64) && c < OFFSET as f64) {
                return None;
            }
            *o = c as i64;
        }
        Some(out)
    }

    /// The slots listed in cell `c` (empty for a cell no box meets).
    #[inline]
    pub(crate) fn cell(&self, c: [i64; 3]) -> &[u32] {
        let k = key(c);
        let mut h = hash(k) & self.mask;
        loop {
            let (stored, start, end) = self.table[h];
            if stored == k {
                return &self.entries[start as usize..end as usize];
            }
            if stored == EMPTY {
                return &[];
            }
            h = (h + 1) & self.mask;
        }
    }
}

#[inline]
fn to_f64(v: glam::Vec3A) -> DVec3 {
    DVec3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// Packs cell coordinates in `[-OFFSET, OFFSET)` into one key (never [`EMPTY`]).
#[inline]
fn key(c: [i64; 3]) -> u64 {
    let part = |x: i64| (x + OFFSET) as u64;
    part(c[0]) | (part(c[1]) << 21) | (part(c[2]) << 42)
}

#[inline]
fn hash(k: u64) -> usize {
    (k.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 32) as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    /// Every box is listed in exactly the cells its corners' cells span, and nowhere else.
    #[test]
    fn boxes_are_listed_in_the_cells_they_span() {
        let boxes: Vec<Aabb> = (0..40)
            .map(|k| {
                let x = k as f32 * 0.37;
                Aabb::new(
                    Vec3A::new(x, -x, 0.5 * x),
                    Vec3A::new(x + 0.9, -x + 0.3, 0.5 * x + 2.1),
                )
            })
            .collect();
        let origin = DVec3::new(0.0, -15.0, 0.0);
        let grid = TriangleGrid::new(&boxes, origin).expect("grid");
        for (slot, b) in boxes.iter().enumerate() {
            let lo = grid.cell_of(to_f64(b.min)).expect("in range");
            let hi = grid.cell_of(to_f64(b.max)).expect("in range");
            for x in lo[0] - 1..=hi[0] + 1 {
                for y in lo[1] - 1..=hi[1] + 1 {
                    for z in lo[2] - 1..=hi[2] + 1 {
                        let inside = (lo[0]..=hi[0]).contains(&x)
                            && (lo[1]..=hi[1]).contains(&y)
                            && (lo[2]..=hi[2]).contains(&z);
                        let listed = grid.cell([x, y, z]).contains(&(slot as u32));
                        assert_eq!(listed, inside, "box {slot}, cell {x} {y} {z}");
                    }
                }
            }
        }
    }

    /// Degenerate extents and coordinates out of the packable range give no grid or no cell.
    #[test]
    fn degenerate_input_gives_no_grid() {
        assert!(TriangleGrid::new(&[], DVec3::ZERO).is_none());
        let point = Aabb::new(Vec3A::ONE, Vec3A::ONE);
        assert!(TriangleGrid::new(&[point, point], DVec3::ZERO).is_none());
        let grid =
            TriangleGrid::new(&[Aabb::new(Vec3A::ZERO, Vec3A::ONE)], DVec3::ZERO).expect("grid");
        assert_eq!(grid.cell_of(DVec3::splat(1e30)), None);
        assert_eq!(grid.cell_of(DVec3::new(f64::NAN, 0.0, 0.0)), None);
    }
}
