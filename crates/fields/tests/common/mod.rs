//! Shared helpers of the integration tests: random points, finite-difference derivatives, and
//! the catalogue of every field with the region and time where it is tested.

#![allow(dead_code, reason = "each test file uses a subset")]

use glam::{DMat3, DVec3};
use meniscus_fields::{
    BallRamp, CurlNoiseConfig, CurlNoiseField, ElTopoCurlNoiseField, EnrightConfig, EnrightField,
    EnrightModulation, MacGridField, MacGridGeometry, RigidRotationConfig, RigidRotationField,
    StrainConfig, StrainField, UniformTranslationConfig, UniformTranslationField, VelocityField,
};
use meniscus_mesh::rng::SplitMix64;

/// `n` uniform points in the box `[lo, hi)`, fixed by `seed`.
pub fn random_points(seed: u64, n: usize, lo: DVec3, hi: DVec3) -> Vec<DVec3> {
    let mut rng = SplitMix64::new(seed);
    (0..n).map(|_| rng.point_in_box(lo, hi)).collect()
}

/// Second-order central difference of the velocity: column `j` is
/// `(u(x + h e_j) − u(x − h e_j)) / 2h`.
pub fn central_jacobian(field: &dyn VelocityField, x: DVec3, t: f64, h: f64) -> DMat3 {
    let col = |e: DVec3| (field.velocity(x + h * e, t) - field.velocity(x - h * e, t)) / (2.0 * h);
    DMat3::from_cols(col(DVec3::X), col(DVec3::Y), col(DVec3::Z))
}

/// Fourth-order central difference of the divergence:
/// `Σ_j (−u_j(x+2h) + 8u_j(x+h) − 8u_j(x−h) + u_j(x−2h)) / 12h`.
pub fn fourth_order_divergence(field: &dyn VelocityField, x: DVec3, t: f64, h: f64) -> f64 {
    let mut div = 0.0;
    for (j, e) in [DVec3::X, DVec3::Y, DVec3::Z].into_iter().enumerate() {
        let u = |s: f64| field.velocity(x + s * h * e, t)[j];
        div += (-u(2.0) + 8.0 * u(1.0) - 8.0 * u(-1.0) + u(-2.0)) / (12.0 * h);
    }
    div
}

/// Largest absolute entry of a matrix.
pub fn max_abs(m: DMat3) -> f64 {
    m.to_cols_array().iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// How a test case draws its sample points.
pub enum Region {
    /// Uniform in a box.
    Box { lo: DVec3, hi: DVec3 },
    /// Uniform over the interior cells of a MAC grid but at least a tenth of a cell away from
    /// every face plane and every cell-centre plane, so that a small stencil never crosses a
    /// kink of any component's trilinear interpolant.
    MacCellInteriors(MacGridGeometry),
}

impl Region {
    pub fn points(&self, seed: u64, n: usize) -> Vec<DVec3> {
        match self {
            Region::Box { lo, hi } => random_points(seed, n, *lo, *hi),
            Region::MacCellInteriors(g) => {
                let mut rng = SplitMix64::new(seed);
                let dims = g.dims();
                (0..n)
                    .map(|_| {
                        let mut local = DVec3::ZERO;
                        for a in 0..3 {
                            let cell = 1 + (rng.next_u64() % (dims[a] as u64 - 2)) as usize;
                            // Half-cell pieces (0.1, 0.4) or (0.6, 0.9) of the cell.
                            let half = if rng.next_u64().is_multiple_of(2) {
                                0.0
                            } else {
                                0.5
                            };
                            local[a] = cell as f64 + half + rng.uniform(0.1, 0.4);
                        }
                        g.origin() + g.spacing() * local
                    })
                    .collect()
            }
        }
    }
}

/// A field under test, where and when it is sampled.
pub struct FieldCase {
    pub name: &'static str,
    pub field: Box<dyn VelocityField>,
    pub region: Region,
    pub time: f64,
    /// Whether the field is C^∞ in the sampled region, so that a fourth-order difference of the
    /// divergence is accurate everywhere (false for noise lattices and grid interpolants,
    /// whose higher derivatives jump across planes).
    pub smooth: bool,
}

pub fn unit_box() -> Region {
    Region::Box {
        lo: DVec3::ZERO,
        hi: DVec3::ONE,
    }
}

pub fn unit_grid(cells: usize) -> MacGridGeometry {
    MacGridGeometry::try_new(DVec3::ZERO, 1.0 / cells as f64, [cells; 3]).expect("valid grid")
}

/// Every field kind of the crate, with parameters away from the defaults where they matter.
pub fn catalogue() -> Vec<FieldCase> {
    let rotation = RigidRotationField::try_new(RigidRotationConfig {
        centre: DVec3::new(0.3, 0.4, 0.5),
        axis: DVec3::new(1.0, 2.0, 3.0),
        angular_velocity: 1.7,
    })
    .expect("valid rotation");
    let merge = StrainField::try_new(StrainConfig::merge()).expect("valid strain");
    let grid = unit_grid(12);
    vec![
        FieldCase {
            name: "enright cosine",
            field: Box::new(EnrightField::default()),
            region: unit_box(),
            time: 0.4,
            smooth: true,
        },
        FieldCase {
            name: "enright el topo sine",
            field: Box::new(
                EnrightField::try_new(EnrightConfig {
                    period: 3.0,
                    modulation: EnrightModulation::ElTopoSine,
                })
                .expect("valid enright"),
            ),
            region: unit_box(),
            time: 0.7,
            smooth: true,
        },
        FieldCase {
            name: "el topo curl noise",
            field: Box::new(ElTopoCurlNoiseField::default()),
            region: Region::Box {
                lo: DVec3::new(-1.5, -0.5, -1.5),
                hi: DVec3::new(1.5, 2.5, 1.5),
            },
            time: 0.0,
            smooth: false,
        },
        FieldCase {
            name: "curl noise, 3 octaves, time varying",
            field: Box::new(CurlNoiseField::try_new(CurlNoiseConfig::default()).expect("valid")),
            region: unit_box(),
            time: 0.37,
            smooth: false,
        },
        FieldCase {
            name: "curl noise, 2 octaves, ball ramp",
            field: Box::new(
                CurlNoiseField::try_new(CurlNoiseConfig {
                    seed: 7,
                    length_scale: 0.5,
                    speed: 2.0,
                    octaves: 2,
                    lacunarity: 2.0,
                    gain: 0.6,
                    evolution_rate: 1.0,
                    ramp: Some(BallRamp {
                        centre: DVec3::splat(0.5),
                        inner_radius: 0.2,
                        outer_radius: 0.45,
                    }),
                })
                .expect("valid"),
            ),
            region: unit_box(),
            time: 1.3,
            smooth: false,
        },
        FieldCase {
            name: "rigid rotation",
            field: Box::new(rotation),
            region: unit_box(),
            time: 0.0,
            smooth: true,
        },
        FieldCase {
            name: "merge strain",
            field: Box::new(merge),
            region: unit_box(),
            time: 0.0,
            smooth: true,
        },
        FieldCase {
            name: "split strain",
            field: Box::new(StrainField::try_new(StrainConfig::split()).expect("valid strain")),
            region: unit_box(),
            time: 0.0,
            smooth: true,
        },
        FieldCase {
            name: "uniform translation",
            field: Box::new(
                UniformTranslationField::try_new(UniformTranslationConfig {
                    velocity: DVec3::new(0.3, -0.2, 0.1),
                })
                .expect("valid"),
            ),
            region: unit_box(),
            time: 0.0,
            smooth: true,
        },
        // A trilinear interpolant reproduces a linear field, so MAC grids sampling the two
        // linear divergence-free fields are divergence-free to rounding.
        FieldCase {
            name: "mac grid of the rotation",
            field: Box::new(MacGridField::sample(grid, &rotation, 0.0).expect("finite")),
            region: Region::MacCellInteriors(grid),
            time: 0.0,
            smooth: false,
        },
        FieldCase {
            name: "mac grid of the merge strain",
            field: Box::new(MacGridField::sample(grid, &merge, 0.0).expect("finite")),
            region: Region::MacCellInteriors(grid),
            time: 0.0,
            smooth: false,
        },
    ]
}
