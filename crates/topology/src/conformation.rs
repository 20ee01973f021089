//! The topological ball property (Edelsbrunner & Shah 1997) of a restricted Voronoi diagram,
//! checked on the kernel's combinatorics, and its repair by seed insertion.
//!
//! On a closed surface the property reads: every non-empty restricted cell is one topological
//! disc (one connected component, Euler characteristic 1, one boundary loop); two cells share
//! at most one arc, and that arc is not a closed loop; three cells meet in at most one point
//! (the kernel's symbolic perturbation makes every vertex where cells meet a triple point, so
//! there is no fourth condition for four cells). When it holds, the dual restricted Delaunay
//! triangulation is a closed manifold homeomorphic to the surface ([`crate::dual`]).
//!
//! [`check_conformation`] lists the violations; [`conform`] inserts seeds where they are, one
//! batch per round, and recomputes the whole diagram after each round (the kernel has no local
//! update): the check of a conforming input costs one stored diagram and its combinatorics,
//! each round one more. Where the new seeds go is documented on [`InsertionRule`]: every one is a point
//! of the surface by construction (a piece centroid, a point of a Voronoi arc, or a triple
//! point, all convex combinations of one triangle's corners), so no projection is needed, in
//! `R^3` as in the lifted `R^6`.

use std::collections::BTreeSet;

use meniscus_rvd::{
    Combinatorics, Diagram, EdgeSupport, Point, RvdConfig, RvdError, Surface, VoronoiSeeds,
};
use serde::{Deserialize, Serialize};

/// One way a diagram breaks the topological ball property. Seeds are input indices.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub enum Violation {
    /// The cell of `seed` has `components` (> 1) connected components: the seed sees
    /// separate pieces of surface.
    SeveralComponents {
        /// The seed.
        seed: u32,
        /// Number of connected components of its cell.
        components: u32,
    },
    /// Component `component` (in the kernel's order for this seed) of the cell of `seed` is
    /// not a disc: a ring, a disc with holes, a handle, or a whole closed surface.
    NotADisc {
        /// The seed.
        seed: u32,
        /// Index of the component among the seed's components.
        component: u32,
        /// Its Euler characteristic (1 for a disc).
        euler_characteristic: i64,
        /// Its number of boundary loops (1 for a disc).
        boundary_loops: u32,
    },
    /// The cells of `seeds` share more than one arc, or a closed arc.
    EdgeNotAnArc {
        /// The two seeds, smaller first.
        seeds: [u32; 2],
        /// Number of arcs they share.
        arcs: u32,
        /// How many of them are closed loops.
        closed_arcs: u32,
    },
    /// The cells of `seeds` meet in `points` (> 1) points.
    SeveralTriplePoints {
        /// The three seeds, sorted.
        seeds: [u32; 3],
        /// Number of points where the three cells meet.
        points: u32,
    },
}

/// Number of violations of each kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ViolationCounts {
    /// Cells with several components ([`Violation::SeveralComponents`]).
    pub several_components: usize,
    /// Cell components that are not discs ([`Violation::NotADisc`]).
    pub not_a_disc: usize,
    /// Seed pairs sharing several arcs or a closed one ([`Violation::EdgeNotAnArc`]).
    pub edge_not_an_arc: usize,
    /// Seed triples meeting in several points ([`Violation::SeveralTriplePoints`]).
    pub several_triple_points: usize,
}

impl ViolationCounts {
    /// The sum over kinds.
    pub fn total(&self) -> usize {
        self.several_components
            + self.not_a_disc
            + self.edge_not_an_arc
            + self.several_triple_points
    }

    fn add(&mut self, v: &Violation) {
        match v {
            Violation::SeveralComponents { .. } => self.several_components += 1,
            Violation::NotADisc { .. } => self.not_a_disc += 1,
            Violation::EdgeNotAnArc { .. } => self.edge_not_an_arc += 1,
            Violation::SeveralTriplePoints { .. } => self.several_triple_points += 1,
        }
    }
}

/// What [`check_conformation`] found.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ConformationReport {
    /// Every violation: first by kind (in the order of [`Violation`]'s variants), then by
    /// seeds.
    pub violations: Vec<Violation>,
    /// Their number per kind.
    pub counts: ViolationCounts,
    /// Seeds whose cell is empty (not a violation: the dual leaves them out), sorted.
    pub empty_cells: Vec<u32>,
}

impl ConformationReport {
    /// Whether the diagram has the topological ball property.
    pub fn is_conforming(&self) -> bool {
        self.violations.is_empty()
    }
}

/// Checks the topological ball property on the combinatorics of a diagram of `seed_count`
/// seeds (see the module documentation). Deterministic: violations come sorted. A
/// `seed_count` below the seeds the combinatorics names is raised to them (the kernel's
/// combinatorics do not carry their seed count), so a mismatch cannot make this panic.
pub fn check_conformation<const D: usize>(
    combinatorics: &Combinatorics<D>,
    seed_count: usize,
) -> ConformationReport {
    let named = seeds_named(combinatorics);
    let mut violations = Vec::new();
    let mut empty_cells = Vec::new();
    for seed in 0..seed_count.max(named) {
        let components = if seed < named {
            combinatorics.components_of(seed)
        } else {
            &[]
        };
        if components.is_empty() {
            empty_cells.push(seed as u32);
        } else if components.len() > 1 {
            violations.push(Violation::SeveralComponents {
                seed: seed as u32,
                components: components.len() as u32,
            });
        }
    }
    for seed in 0..named {
        for (k, c) in combinatorics.components_of(seed).iter().enumerate() {
            if c.euler_characteristic != 1 || c.boundary_loops != 1 {
                violations.push(Violation::NotADisc {
                    seed: seed as u32,
                    component: k as u32,
                    euler_characteristic: c.euler_characteristic,
                    boundary_loops: c.boundary_loops,
                });
            }
        }
    }
    for e in &combinatorics.edges {
        if e.arcs > 1 || e.closed_arcs > 0 {
            violations.push(Violation::EdgeNotAnArc {
                seeds: e.seeds,
                arcs: e.arcs,
                closed_arcs: e.closed_arcs,
            });
        }
    }
    for (seeds, points) in triple_point_counts(combinatorics) {
        if points > 1 {
            violations.push(Violation::SeveralTriplePoints { seeds, points });
        }
    }
    let mut counts = ViolationCounts::default();
    for v in &violations {
        counts.add(v);
    }
    ConformationReport {
        violations,
        counts,
        empty_cells,
    }
}

/// One past the largest seed with a non-empty cell: `components_of` is defined below it.
pub(crate) fn seeds_named<const D: usize>(combinatorics: &Combinatorics<D>) -> usize {
    let mut n = 0usize;
    for c in &combinatorics.components {
        n = n.max(c.seed as usize + 1);
    }
    n
}

/// Sorted seed triples of the dual triangles with how many points each triple has.
fn triple_point_counts<const D: usize>(combinatorics: &Combinatorics<D>) -> Vec<([u32; 3], u32)> {
    let mut triples: Vec<[u32; 3]> = combinatorics
        .dual_triangles
        .iter()
        .map(|t| {
            let mut s = t.seeds;
            s.sort_unstable();
            s
        })
        .collect();
    triples.sort_unstable();
    let mut out: Vec<([u32; 3], u32)> = Vec::new();
    for t in triples {
        match out.last_mut() {
            Some((last, n)) if *last == t => *n += 1,
            _ => out.push((t, 1)),
        }
    }
    out
}

/// Budget of [`conform`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConformationConfig {
    /// Rounds of insertion at most (each followed by a recomputation of the diagram).
    pub max_rounds: usize,
    /// Seeds inserted at most over all rounds; a round that would exceed it inserts the
    /// first seeds of its batch only (in violation order).
    pub max_inserted_seeds: usize,
}

impl Default for ConformationConfig {
    fn default() -> Self {
        Self {
            max_rounds: 10,
            max_inserted_seeds: 100_000,
        }
    }
}

/// Where [`conform`] puts a new seed, by the kind of violation it repairs. "Centroid of a
/// piece" is the area centroid of the convex polygon where the cell meets one triangle: it
/// lies inside that triangle, so on the surface.
///
/// Within a round, violations are visited kind by kind in this order, and one whose seeds
/// already received a new neighbour in this round is left for the next round (its cause has
/// usually been repaired by the earlier insertion), except extra components, which always get
/// theirs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum InsertionRule {
    /// A cell with several components: one seed per component but the largest (by area, the
    /// first on ties), at the centroid of the cell's piece nearest to that component's
    /// centroid (the kernel gives components' centroids, not their pieces).
    ExtraComponent,
    /// A component that is not a disc: one seed at the centroid of the cell's piece farthest
    /// from its seed (the far side of a ring around a handle, or of a cell that covers a
    /// whole surface).
    FarthestPiece,
    /// Two cells sharing several arcs or a closed arc: one seed at the midpoint of the
    /// segment of their common boundary farthest from the midpoint of the two seeds (on an
    /// extra arc, away from the main one).
    FarthestArcPoint,
    /// Three cells meeting in several points: one seed at each point but the one nearest to
    /// the three seeds' centroid.
    ExtraTriplePoint,
}

/// Seeds inserted per [`InsertionRule`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct InsertionCounts {
    /// By [`InsertionRule::ExtraComponent`].
    pub extra_component: usize,
    /// By [`InsertionRule::FarthestPiece`].
    pub farthest_piece: usize,
    /// By [`InsertionRule::FarthestArcPoint`].
    pub farthest_arc_point: usize,
    /// By [`InsertionRule::ExtraTriplePoint`].
    pub extra_triple_point: usize,
}

impl InsertionCounts {
    /// The sum over rules.
    pub fn total(&self) -> usize {
        self.extra_component
            + self.farthest_piece
            + self.farthest_arc_point
            + self.extra_triple_point
    }

    fn add(&mut self, rule: InsertionRule) {
        match rule {
            InsertionRule::ExtraComponent => self.extra_component += 1,
            InsertionRule::FarthestPiece => self.farthest_piece += 1,
            InsertionRule::FarthestArcPoint => self.farthest_arc_point += 1,
            InsertionRule::ExtraTriplePoint => self.extra_triple_point += 1,
        }
    }
}

/// One round of [`conform`]: what the diagram violated, and what was inserted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct RoundReport {
    /// Violations of the diagram at the start of the round.
    pub violations: ViolationCounts,
    /// Seeds inserted in the round, per rule.
    pub inserted: InsertionCounts,
}

/// What [`conform`] did.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct FixReport {
    /// Violations of the first diagram.
    pub initial: ViolationCounts,
    /// Violations of the last diagram (all zero when [`FixReport::conforming`]).
    pub remaining: ViolationCounts,
    /// Whether the last diagram has the topological ball property.
    pub conforming: bool,
    /// The insertion rounds, in order (empty if the input was conforming).
    pub rounds: Vec<RoundReport>,
    /// Seeds inserted over all rounds, per rule.
    pub inserted: InsertionCounts,
    /// Diagrams computed (rounds + 1).
    pub diagrams_computed: usize,
    /// The check of the last diagram.
    pub last_check: ConformationReport,
}

/// The result of [`conform`]: the seeds (the input's, in input order, then the inserted ones
/// in insertion order), the combinatorics of their diagram, and the report.
#[derive(Clone, Debug)]
pub struct Conformed<const D: usize> {
    /// Input seeds followed by the inserted ones.
    pub seeds: Vec<Point<D>>,
    /// The combinatorics of the last diagram (of [`Conformed::seeds`]).
    pub combinatorics: Combinatorics<D>,
    /// What was done.
    pub report: FixReport,
}

/// Checks the diagram of `seeds` on `surface` and inserts seeds (see [`InsertionRule`]) until
/// it has the topological ball property or the budget of `config` is spent. The budget
/// running out is not an error: [`FixReport::conforming`] says whether it worked. Fails only
/// where [`meniscus_rvd::RestrictedVoronoi::new`] does (bad seeds or kernel configuration).
pub fn conform<const D: usize>(
    surface: &Surface<D>,
    seeds: &[Point<D>],
    rvd_config: &RvdConfig,
    config: &ConformationConfig,
) -> Result<Conformed<D>, RvdError> {
    let prepared = VoronoiSeeds::new(seeds, rvd_config)?;
    conform_prepared(surface, prepared, rvd_config, config).map(|(conformed, _)| conformed)
}

/// What [`conform_prepared`] returns besides [`Conformed`]: the final seeds prepared, for
/// diagrams of them on other surfaces, and their stored diagram on the checked surface, for
/// stages that read its pieces again.
pub struct ConformedDiagram<'s, const D: usize> {
    /// [`Conformed::seeds`], prepared for the kernel.
    pub prepared: VoronoiSeeds<D>,
    /// The last diagram: that of [`Conformed::seeds`] on the surface.
    pub diagram: Diagram<'s, D>,
}

/// [`conform`] from seeds already prepared for the kernel (their points are the seeds), for
/// instance moved from an optimiser's last evaluation; also returns the final seeds prepared
/// and their diagram ([`ConformedDiagram`]). Rounds that insert seeds prepare theirs with
/// `rvd_config`. The result is [`conform`]'s with the same seeds.
pub fn conform_prepared<'s, const D: usize>(
    surface: &'s Surface<D>,
    prepared: VoronoiSeeds<D>,
    rvd_config: &RvdConfig,
    config: &ConformationConfig,
) -> Result<(Conformed<D>, ConformedDiagram<'s, D>), RvdError> {
    let mut seeds = prepared.points().to_vec();
    let mut prepared = Some(prepared);
    let mut rounds = Vec::new();
    let mut inserted = InsertionCounts::default();
    let mut diagrams_computed = 0;
    let mut first_counts = None;
    loop {
        let current = match prepared.take() {
            Some(p) => p,
            None => VoronoiSeeds::new(&seeds, rvd_config)?,
        };
        let diagram = Diagram::of_prepared(surface, &current);
        let combinatorics = diagram.combinatorics();
        diagrams_computed += 1;
        let check = check_conformation(&combinatorics, seeds.len());
        let initial = *first_counts.get_or_insert(check.counts);
        let budget = config.max_inserted_seeds.saturating_sub(inserted.total());
        let mut batch = if check.is_conforming() {
            Vec::new()
        } else {
            insertions(&diagram, &combinatorics, &check)
        };
        batch.truncate(budget);
        // An empty batch cannot happen for a non-empty violation list (its cells all have
        // pieces); stop rather than recompute the same diagram.
        if batch.is_empty() || check.is_conforming() || rounds.len() >= config.max_rounds {
            return Ok((
                Conformed {
                    seeds,
                    combinatorics,
                    report: FixReport {
                        initial,
                        remaining: check.counts,
                        conforming: check.is_conforming(),
                        rounds,
                        inserted,
                        diagrams_computed,
                        last_check: check,
                    },
                },
                ConformedDiagram {
                    prepared: current,
                    diagram,
                },
            ));
        }
        let mut round = InsertionCounts::default();
        for (rule, point) in batch {
            round.add(rule);
            inserted.add(rule);
            seeds.push(point);
        }
        rounds.push(RoundReport {
            violations: check.counts,
            inserted: round,
        });
    }
}

/// The new seeds for one round, in violation order, without exact duplicates.
fn insertions<const D: usize>(
    diagram: &Diagram<'_, D>,
    combinatorics: &Combinatorics<D>,
    check: &ConformationReport,
) -> Vec<(InsertionRule, Point<D>)> {
    let seeds = diagram.seeds();
    let mut touched = vec![false; seeds.len()];
    let mut out: Vec<(InsertionRule, Point<D>)> = Vec::new();
    // Exact duplicates of a seed would get an empty cell (ties go to the smaller index).
    let bits = |p: &Point<D>| p.map(f64::to_bits);
    let mut taken: BTreeSet<[u64; D]> = seeds.iter().map(bits).collect();
    let mut push = |out: &mut Vec<(InsertionRule, Point<D>)>, rule, p: Point<D>| {
        if taken.insert(bits(&p)) {
            out.push((rule, p));
        }
    };
    for v in &check.violations {
        match *v {
            Violation::SeveralComponents { seed, .. } => {
                let s = seed as usize;
                let components = combinatorics.components_of(s);
                let largest = (0..components.len())
                    .rev()
                    .max_by(|&a, &b| components[a].area.total_cmp(&components[b].area))
                    .unwrap_or(0);
                let centroids = piece_centroids(diagram, s);
                for (k, c) in components.iter().enumerate() {
                    if k == largest {
                        continue;
                    }
                    if let Some(p) = argmin_by(&centroids, |q| squared_distance(q, &c.centroid)) {
                        push(&mut out, InsertionRule::ExtraComponent, p);
                    }
                }
                touched[s] = true;
            }
            Violation::NotADisc { seed, .. } => {
                let s = seed as usize;
                if touched[s] {
                    continue;
                }
                let centroids = piece_centroids(diagram, s);
                if let Some(p) = argmin_by(&centroids, |q| -squared_distance(q, &seeds[s])) {
                    push(&mut out, InsertionRule::FarthestPiece, p);
                }
                touched[s] = true;
            }
            Violation::EdgeNotAnArc { seeds: [i, j], .. } => {
                let (i, j) = (i as usize, j as usize);
                if touched[i] || touched[j] {
                    continue;
                }
                let mid = midpoint(&[&seeds[i], &seeds[j]]);
                let points = arc_midpoints(diagram, i, j as u32);
                if let Some(p) = argmin_by(&points, |q| -squared_distance(q, &mid)) {
                    push(&mut out, InsertionRule::FarthestArcPoint, p);
                }
                touched[i] = true;
                touched[j] = true;
            }
            Violation::SeveralTriplePoints { seeds: triple, .. } => {
                let t = triple.map(|s| s as usize);
                if t.iter().any(|&s| touched[s]) {
                    continue;
                }
                let centre = midpoint(&t.map(|s| &seeds[s]));
                let mut points: Vec<Point<D>> = combinatorics
                    .dual_triangles
                    .iter()
                    .filter(|d| {
                        let mut s = d.seeds;
                        s.sort_unstable();
                        s == triple
                    })
                    .map(|d| d.point)
                    .collect();
                points.sort_by(|a, b| {
                    squared_distance(a, &centre).total_cmp(&squared_distance(b, &centre))
                });
                for &p in points.iter().skip(1) {
                    push(&mut out, InsertionRule::ExtraTriplePoint, p);
                }
                for s in t {
                    touched[s] = true;
                }
            }
        }
    }
    out
}

/// The area centroid of every piece of a seed's cell, in triangle order.
fn piece_centroids<const D: usize>(diagram: &Diagram<'_, D>, seed: usize) -> Vec<Point<D>> {
    diagram
        .pieces_of_seed(seed)
        .map(|piece| {
            // Fan from vertex 0: the centroid of a convex polygon is the area-weighted mean of
            // its fan triangles' centroids; fall back to the vertex mean for a zero-area piece.
            let n = piece.len();
            let p0 = piece.point(0);
            let mut sum = [0.0; D];
            let mut area = 0.0;
            for k in 1..n.saturating_sub(1) {
                let (p1, p2) = (piece.point(k), piece.point(k + 1));
                let a = triangle_area_in(&p0, &p1, &p2);
                area += a;
                for d in 0..D {
                    sum[d] += a * (p0[d] + p1[d] + p2[d]) / 3.0;
                }
            }
            if area > 0.0 {
                sum.map(|s| s / area)
            } else {
                let pts: Vec<Point<D>> = (0..n).map(|k| piece.point(k)).collect();
                midpoint(&pts.iter().collect::<Vec<_>>())
            }
        })
        .collect()
}

/// Midpoints of the segments of the boundary between the cells of `i` and `j`, as seen from
/// the pieces of `i`.
fn arc_midpoints<const D: usize>(diagram: &Diagram<'_, D>, i: usize, j: u32) -> Vec<Point<D>> {
    let mut out = Vec::new();
    for piece in diagram.pieces_of_seed(i) {
        let n = piece.len();
        for k in 0..n {
            if piece.edge_support(k) == EdgeSupport::Bisector(j) {
                out.push(midpoint(&[&piece.point(k), &piece.point((k + 1) % n)]));
            }
        }
    }
    out
}

/// The first point minimising `key` (deterministic on ties).
fn argmin_by<const D: usize>(
    points: &[Point<D>],
    key: impl Fn(&Point<D>) -> f64,
) -> Option<Point<D>> {
    let mut best: Option<(f64, Point<D>)> = None;
    for p in points {
        let k = key(p);
        if best.is_none_or(|(b, _)| k < b) {
            best = Some((k, *p));
        }
    }
    best.map(|(_, p)| p)
}

fn midpoint<const D: usize>(points: &[&Point<D>]) -> Point<D> {
    let mut m = [0.0; D];
    for p in points {
        for d in 0..D {
            m[d] += p[d];
        }
    }
    m.map(|x| x / points.len() as f64)
}

fn squared_distance<const D: usize>(a: &Point<D>, b: &Point<D>) -> f64 {
    (0..D).map(|d| (a[d] - b[d]).powi(2)).sum()
}

/// Area of a triangle in `R^D` (Lagrange's identity).
fn triangle_area_in<const D: usize>(a: &Point<D>, b: &Point<D>, c: &Point<D>) -> f64 {
    let u: Point<D> = std::array::from_fn(|d| b[d] - a[d]);
    let v: Point<D> = std::array::from_fn(|d| c[d] - a[d]);
    let mut s = 0.0;
    for k in 0..D {
        for l in k + 1..D {
            let m = u[k] * v[l] - u[l] * v[k];
            s += m * m;
        }
    }
    0.5 * s.sqrt()
}
