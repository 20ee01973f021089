//! A compressed sparse row matrix: the Jacobian of the local volumes (rows are seeds, columns
//! vertices of `S_new`) and its transpose.

use rayon::prelude::*;

/// Rows per parallel block of [`SparseRows::multiply`].
const MULTIPLY_BLOCK: usize = 4096;

/// Compressed rows: row `i` holds `columns[offsets[i]..offsets[i + 1]]` (increasing) and the
/// matching `values`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SparseRows {
    offsets: Vec<usize>,
    columns: Vec<u32>,
    values: Vec<f64>,
    column_count: usize,
}

impl SparseRows {
    /// From rows of `(column, value)` sorted by column without repeats.
    pub fn from_rows<'a>(
        column_count: usize,
        rows: impl Iterator<Item = &'a [(u32, f64)]>,
    ) -> Self {
        let mut offsets = vec![0];
        let mut columns = Vec::new();
        let mut values = Vec::new();
        for row in rows {
            for &(c, v) in row {
                columns.push(c);
                values.push(v);
            }
            offsets.push(columns.len());
        }
        Self {
            offsets,
            columns,
            values,
            column_count,
        }
    }

    pub fn row_count(&self) -> usize {
        self.offsets.len() - 1
    }

    pub fn column_count(&self) -> usize {
        self.column_count
    }

    pub fn row(&self, i: usize) -> impl Iterator<Item = (u32, f64)> + '_ {
        let range = self.offsets[i]..self.offsets[i + 1];
        self.columns[range.clone()]
            .iter()
            .copied()
            .zip(self.values[range].iter().copied())
    }

    pub fn get(&self, i: usize, k: usize) -> f64 {
        let range = self.offsets[i]..self.offsets[i + 1];
        let columns = &self.columns[range.clone()];
        match columns.binary_search(&(k as u32)) {
            Ok(p) => self.values[range.start + p],
            Err(_) => 0.0,
        }
    }

    /// `y = A x`, each row summed in column order (rows in parallel, in fixed blocks: the
    /// same bits for any number of threads).
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        y.par_chunks_mut(MULTIPLY_BLOCK)
            .enumerate()
            .for_each(|(b, block)| {
                for (r, yi) in block.iter_mut().enumerate() {
                    let i = b * MULTIPLY_BLOCK + r;
                    *yi = self.row(i).map(|(c, v)| v * x[c as usize]).sum();
                }
            });
    }

    /// `Aᵀ`, its rows in increasing column order (so `Aᵀ y` sums in row order of `A`).
    pub fn transpose(&self) -> SparseRows {
        let mut counts = vec![0usize; self.column_count + 1];
        for &c in &self.columns {
            counts[c as usize + 1] += 1;
        }
        for k in 0..self.column_count {
            counts[k + 1] += counts[k];
        }
        let mut fill = counts.clone();
        let mut columns = vec![0u32; self.columns.len()];
        let mut values = vec![0.0; self.values.len()];
        for i in 0..self.row_count() {
            for (c, v) in self.row(i) {
                let slot = &mut fill[c as usize];
                columns[*slot] = i as u32;
                values[*slot] = v;
                *slot += 1;
            }
        }
        SparseRows {
            offsets: counts,
            columns,
            values,
            column_count: self.row_count(),
        }
    }
}
