//! The refinement of a kept advected surface ([`crate::LastResort::KeepAdvected`]): its edges
//! below the band collapsed, its sheared edges flipped and its vertices smoothed along it,
//! sparing the vertices around any crossing the refinement made.
//!
//! A collapse, a flip or a smoothing move changes the surface a little (by up to a collapsed
//! edge, or the height of the tetrahedron on a flipped one); on a sheet thinner than that, it
//! can cross the other side. Where the acceptance refuses crossings, the refined surface is checked (exactly), the
//! corners of its crossing and degenerate triangles are spared (from round
//! [`RING_SPARING_FROM_ROUND`] on, with their neighbours), and the refinement starts over
//! from the split surface without touching them, up to [`MAX_SPARING_ROUNDS`] times (a
//! round's check tests again only the triangles the round before did not have,
//! [`self_intersections_since`]). A spared
//! vertex is named by its position before the smoothing (which keeps the vertices' indices),
//! which neither collapses nor flips change; a position two vertices share spares both. The split surface moves no point of the advected one, so it needs no
//! such check.

use std::collections::HashSet;

use meniscus_mesh::TriMesh;
use meniscus_mesh::collapse::{CollapseConfig, CollapseReport, collapse_short_edges};
use meniscus_mesh::flip::{FlipConfig, FlipReport, flip_edges};
use meniscus_mesh::smooth::{SmoothConfig, SmoothReport, smooth_tangentially};
use meniscus_topology::{IntersectionReport, self_intersections, self_intersections_since};

use crate::TrackerError;
use crate::config::SelfIntersectionCheck;
use crate::tracker::KeptFilter;

/// Refinements after the first, each sparing the corners of the crossings the one before made.
pub(crate) const MAX_SPARING_ROUNDS: usize = 8;

/// The sparing round from which the neighbours of each crossing's corners are spared too. On
/// a sheet thinner than an edge, sparing the corners alone moves the crossings next door: at
/// step 381 of the curl-noise run, 10,909 crossing pairs fell to 15, not 0, in four rounds.
pub(crate) const RING_SPARING_FROM_ROUND: usize = 2;

/// What the refinement asks for.
#[derive(Clone, Copy)]
pub(crate) struct KeptRefinement<'a> {
    /// Edges shorter than this are collapsed (with `collapses`).
    pub min_length: f64,
    /// No collapse lengthens an edge beyond this.
    pub max_length: f64,
    pub collapses: Option<&'a CollapseConfig>,
    pub flips: Option<&'a FlipConfig>,
    pub smoothing: Option<&'a SmoothConfig>,
    /// Whether the step refuses crossings (then the refinement must not make any).
    pub crossings: SelfIntersectionCheck,
    pub step: u64,
}

/// A refined kept surface.
pub(crate) struct Refined {
    pub mesh: TriMesh,
    pub collapses: Option<CollapseReport>,
    pub flips: Option<FlipReport>,
    pub smoothing: Option<SmoothReport>,
}

/// `split` refined as `refinement` asks: `None` when it asks for nothing, or when every
/// round's refinement still crossed itself.
pub(crate) fn refine_kept(
    split: &TriMesh,
    refinement: &KeptRefinement<'_>,
) -> Result<Option<Refined>, TrackerError> {
    if refinement.collapses.is_none()
        && refinement.flips.is_none()
        && refinement.smoothing.is_none()
    {
        return Ok(None);
    }
    let step = refinement.step;
    let mut spared_positions: HashSet<[u64; 3]> = HashSet::new();
    // The last round's surface and its crossings: most of the next round's triangles are
    // its own (88-99 % from the third round at curl-noise step 381), and keep their verdicts.
    let mut last_check: Option<(TriMesh, IntersectionReport)> = None;
    for round in 0..=MAX_SPARING_ROUNDS {
        let mask = |mesh: &TriMesh| -> Option<Vec<bool>> {
            (!spared_positions.is_empty()).then(|| {
                mesh.positions()
                    .iter()
                    .map(|p| spared_positions.contains(&bits(*p)))
                    .collect()
            })
        };
        let (mut mesh, mut collapses, mut flips, mut smoothing) = (split.clone(), None, None, None);
        if let Some(config) = refinement.collapses {
            let spared = mask(&mesh);
            let (collapsed, report) = collapse_short_edges(
                &mesh,
                refinement.min_length,
                refinement.max_length,
                config,
                spared.as_deref(),
            )
            .map_err(|error| TrackerError::Refine {
                step,
                filter: KeptFilter::Collapse,
                error,
            })?;
            (mesh, collapses) = (collapsed, Some(report));
        }
        if let Some(config) = refinement.flips {
            let spared = mask(&mesh);
            let (flipped, report) =
                flip_edges(&mesh, config, spared.as_deref()).map_err(|error| {
                    TrackerError::Refine {
                        step,
                        filter: KeptFilter::Flip,
                        error,
                    }
                })?;
            (mesh, flips) = (flipped, Some(report));
        }
        let unsmoothed = mesh.positions().to_vec();
        if let Some(config) = refinement.smoothing {
            let spared = mask(&mesh);
            let (smoothed, report) = smooth_tangentially(&mesh, config, spared.as_deref())
                .map_err(|error| TrackerError::Refine {
                    step,
                    filter: KeptFilter::Smooth,
                    error,
                })?;
            (mesh, smoothing) = (smoothed, Some(report));
        }
        let found = match refinement.crossings {
            SelfIntersectionCheck::Skip => None,
            SelfIntersectionCheck::Refuse => Some(match &last_check {
                Some((previous, report)) => self_intersections_since(&mesh, previous, report),
                None => self_intersections(&mesh),
            }),
        };
        let Some(found) = found.filter(|f| !f.is_clean()) else {
            return Ok(Some(Refined {
                mesh,
                collapses,
                flips,
                smoothing,
            }));
        };
        let mut corners = vec![false; mesh.vertex_count()];
        let crossing = found
            .pairs
            .iter()
            .flat_map(|&(s, t)| [s, t])
            .chain(found.degenerate.iter().copied());
        for t in crossing {
            for v in mesh.triangles()[t as usize] {
                corners[v as usize] = true;
            }
        }
        last_check = Some((mesh.clone(), found.clone()));
        // The round's next sparing: the corners, or (from `RING_SPARING_FROM_ROUND`) the
        // corners of every triangle that has one.
        let ring = round + 1 >= RING_SPARING_FROM_ROUND;
        for triangle in mesh.triangles() {
            let touches = triangle.iter().any(|&v| corners[v as usize]);
            if touches {
                for &v in triangle {
                    if ring || corners[v as usize] {
                        spared_positions.insert(bits(unsmoothed[v as usize]));
                    }
                }
            }
        }
    }
    Ok(None)
}

fn bits(p: glam::DVec3) -> [u64; 3] {
    p.to_array().map(f64::to_bits)
}

#[cfg(test)]
mod tests {
    use glam::DVec3;
    use meniscus_mesh::generators::icosphere;
    use meniscus_mesh::{Openness, TriMesh};
    use meniscus_topology::self_intersections;

    use super::{KeptRefinement, refine_kept};
    use crate::config::SelfIntersectionCheck;
    use meniscus_mesh::flip::FlipConfig;

    /// A hollow stretched ball: an icosphere stretched five-fold along x, and inside it a
    /// finer one stretched the same way and scaled by `1 - gap`, turned inside out. A flip
    /// on a convex surface removes the tetrahedron on its edge: the outer surface's flips cut
    /// deeper than a small gap, the inner one's (on shorter edges) less.
    fn hollow_stretched_ball(gap: f64) -> TriMesh {
        let stretched = |level: u32, scale: f64| {
            let mut mesh = icosphere(DVec3::ZERO, scale, level);
            for p in mesh.positions_mut() {
                p.x *= 5.0;
            }
            mesh.into_parts()
        };
        let (mut positions, mut triangles) = stretched(16, 1.0);
        let (inner, inner_triangles) = stretched(40, 1.0 - gap);
        let n = positions.len() as u32;
        positions.extend(inner);
        triangles.extend(
            inner_triangles
                .iter()
                .map(|&[a, b, c]| [a + n, c + n, b + n]),
        );
        let mesh = TriMesh::try_new(positions, triangles).expect("hollow ball");
        assert!(self_intersections(&mesh).is_clean());
        mesh
    }

    fn check(gap: f64, crossings: SelfIntersectionCheck) -> Option<(TriMesh, usize)> {
        let mesh = hollow_stretched_ball(gap);
        let flips = FlipConfig::default();
        let refined = refine_kept(
            &mesh,
            &KeptRefinement {
                min_length: 0.0,
                max_length: 1.0,
                collapses: None,
                flips: Some(&flips),
                smoothing: None,
                crossings,
                step: 1,
            },
        )
        .expect("refine")?;
        refined
            .mesh
            .validate(Openness::Closed)
            .expect("closed manifold");
        Some((refined.mesh, refined.flips.expect("flips").flips))
    }

    /// Unchecked, the outer sphere's flips cross the inner one; checked, the refinement
    /// spares their corners and flips elsewhere only, without a crossing.
    #[test]
    fn flips_that_cross_a_near_sheet_are_spared() {
        // Measured: 19,400 flips (both spheres), 3,504 crossing pairs; sparing, 11,300 flips.
        let gap = 4e-3;
        let (unchecked, all) = check(gap, SelfIntersectionCheck::Skip).expect("refined");
        assert!(!self_intersections(&unchecked).is_clean());
        let (checked, spared) = check(gap, SelfIntersectionCheck::Refuse).expect("refined");
        assert!(self_intersections(&checked).is_clean());
        assert!(0 < spared && spared < all, "{spared} of {all}");
    }
}
