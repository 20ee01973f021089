//! The staggered-grid field: second-order accuracy, discrete divergence, exact reproduction of
//! linear fields, clamping outside, and the checked constructor's errors.

mod common;

use common::{random_points, unit_grid};
use glam::DVec3;
use meniscus_fields::{
    CurlNoiseConfig, CurlNoiseField, EnrightField, FaceComponent, MacGridError, MacGridField,
    MacGridGeometry, RigidRotationConfig, RigidRotationField, VelocityField,
};

/// A measured order must be within this of 2.
const ORDER_TOLERANCE: f64 = 0.2;

/// Rounding bound, in units of the field's `U`, for values a trilinear interpolant reproduces
/// exactly: a few ulps of the eight weighted samples.
const EXACT_TOLERANCE: f64 = 1e-13;

/// How the discrete cell divergence of a sampled field behaves under refinement.
enum DiscreteDivergence {
    /// Zero to rounding on every grid (below `EXACT_TOLERANCE · U/L`).
    Rounding,
    /// Falls at least at first order. The face difference of a C² velocity is a second-order
    /// approximation of its derivative, but curl noise built on quintic-fade noise has a C¹
    /// velocity whose second derivatives jump across noise-lattice planes; a cell straddling
    /// one has an `O(h)` divergence, so the largest one tends to first order.
    AtLeastFirstOrder,
}

/// A smooth field sampled at one instant on grids over the cube `[0, size]³`.
struct ConvergenceCase {
    name: &'static str,
    field: Box<dyn VelocityField>,
    time: f64,
    size: f64,
    /// Cells per side of the successive grids.
    resolutions: [usize; 4],
    divergence: DiscreteDivergence,
}

/// Checks that the interpolation error at 1,000 points of `[0.1, 0.9]³ · size` (inside every
/// component's sample box for `h <= size/5`) falls at second order with the cell size, and that the
/// largest discrete cell divergence behaves as the case says.
fn check_second_order(case: &ConvergenceCase) {
    let field = case.field.as_ref();
    let scale = field.scale();
    let points = random_points(
        0x3AC,
        1000,
        DVec3::splat(0.1 * case.size),
        DVec3::splat(0.9 * case.size),
    );
    let mut errors = Vec::new();
    let mut divergences = Vec::new();
    for cells in case.resolutions {
        let geometry = MacGridGeometry::try_new(DVec3::ZERO, case.size / cells as f64, [cells; 3])
            .expect("valid grid");
        let grid = MacGridField::sample(geometry, field, case.time).expect("finite");
        let error = points
            .iter()
            .map(|&x| (grid.velocity(x, 0.0) - field.velocity(x, case.time)).length())
            .fold(0.0, f64::max);
        errors.push(error / scale.velocity());
        let mut divergence = 0.0f64;
        for k in 0..cells {
            for j in 0..cells {
                for i in 0..cells {
                    let d = grid.cell_divergence([i, j, k]).expect("inside");
                    divergence = divergence.max(d.abs());
                }
            }
        }
        divergences.push(divergence / scale.rate());
    }
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (order - 2.0).abs() <= ORDER_TOLERANCE,
            "{}: interpolation errors {errors:?} U fall at order {order}",
            case.name
        );
    }
    match case.divergence {
        DiscreteDivergence::AtLeastFirstOrder => {
            for w in divergences.windows(2) {
                let order = (w[0] / w[1]).log2();
                assert!(
                    order >= 1.0 - ORDER_TOLERANCE,
                    "{}: cell divergences {divergences:?} U/L fall at order {order}",
                    case.name
                );
            }
        }
        DiscreteDivergence::Rounding => {
            let worst = divergences.iter().fold(0.0f64, |a, &b| a.max(b));
            assert!(
                worst <= EXACT_TOLERANCE,
                "{}: cell divergences {divergences:?} U/L",
                case.name
            );
        }
    }
}

#[test]
fn sampled_grids_converge_at_second_order() {
    let cases = [
        ConvergenceCase {
            name: "enright at t = 0",
            field: Box::new(EnrightField::default()),
            time: 0.0,
            size: 1.0,
            resolutions: [8, 16, 32, 64],
            // sin²A − sin²B = sin(A + B) sin(A − B): every face difference of Enright's field
            // is sin(πh) times the same product of sines, with weights 2, −1, −1 that cancel.
            divergence: DiscreteDivergence::Rounding,
        },
        ConvergenceCase {
            // 16 to 128 grid cells per noise cell (coarser grids are not yet asymptotic) on a
            // smaller cube, to keep the sampling cheap.
            name: "single-octave curl noise, lattice spacing 1, on [0, 0.375]³",
            field: Box::new(
                CurlNoiseField::try_new(CurlNoiseConfig {
                    length_scale: 1.0,
                    octaves: 1,
                    ..CurlNoiseConfig::default()
                })
                .expect("valid"),
            ),
            time: 0.8,
            size: 0.375,
            resolutions: [6, 12, 24, 48],
            divergence: DiscreteDivergence::AtLeastFirstOrder,
        },
    ];
    for case in &cases {
        check_second_order(case);
    }
}

#[test]
fn the_interpolant_divergence_at_a_cell_centre_is_the_discrete_divergence() {
    // At a cell centre each component is interpolated halfway between its two faces and
    // exactly at their tangential position, so the trace of the Jacobian is the face flux.
    let enright = EnrightField::default();
    let geometry = unit_grid(10);
    let grid = MacGridField::sample(geometry, &enright, 0.0).expect("finite");
    for cell in [[0, 0, 0], [3, 7, 2], [9, 9, 9], [5, 0, 8]] {
        let centre = geometry.origin()
            + geometry.spacing()
                * (DVec3::new(cell[0] as f64, cell[1] as f64, cell[2] as f64) + 0.5);
        let j = grid.jacobian(centre, 0.0).expect("analytic");
        let trace = j.x_axis.x + j.y_axis.y + j.z_axis.z;
        let discrete = grid.cell_divergence(cell).expect("inside");
        assert!(
            (trace - discrete).abs() <= 1e-12 * enright.scale().rate(),
            "cell {cell:?}: trace {trace} vs discrete {discrete}"
        );
    }
    assert_eq!(grid.cell_divergence([10, 0, 0]), None);
}

#[test]
fn a_linear_field_is_reproduced_inside_and_clamped_outside() {
    let rotation = RigidRotationField::try_new(RigidRotationConfig {
        centre: DVec3::new(0.4, 0.5, 0.6),
        axis: DVec3::new(0.3, -1.0, 0.5),
        angular_velocity: 2.5,
    })
    .expect("valid");
    let geometry = MacGridGeometry::try_new(DVec3::new(-0.5, 0.0, 0.25), 0.125, [12, 8, 6])
        .expect("valid grid");
    let grid = MacGridField::sample(geometry, &rotation, 0.0).expect("finite");
    let h = geometry.spacing();
    let u = rotation.scale().velocity();
    // Inside every component's sample box: [origin + h/2, max − h/2].
    let inner_lo = geometry.origin() + DVec3::splat(0.5 * h);
    let inner_hi = geometry.max_corner() - DVec3::splat(0.5 * h);
    for x in random_points(11, 500, inner_lo, inner_hi) {
        let error = (grid.velocity(x, 0.0) - rotation.velocity(x, 0.0)).length();
        assert!(error <= EXACT_TOLERANCE * u, "at {x}: error {error}");
    }
    // Outside, each component is its value at the nearest point of its sample box.
    for x in random_points(
        12,
        500,
        geometry.origin() - 1.0,
        geometry.max_corner() + 1.0,
    ) {
        let v = grid.velocity(x, 0.0);
        for component in FaceComponent::ALL {
            let a = component.axis();
            let mut lo = inner_lo;
            let mut hi = inner_hi;
            lo[a] = geometry.origin()[a];
            hi[a] = geometry.max_corner()[a];
            let clamped = x.clamp(lo, hi);
            let expected = rotation.velocity(clamped, 0.0)[a];
            assert!(
                (v[a] - expected).abs() <= EXACT_TOLERANCE * u,
                "{component} at {x}: {} vs clamped {expected}",
                v[a]
            );
        }
    }
    // Beyond the grid along +x, u's x-derivative is zero (constant extension).
    let outside = geometry.max_corner() + DVec3::new(0.3, -0.5, -0.4);
    let j = grid.jacobian(outside, 0.0).expect("analytic");
    assert_eq!(j.x_axis, DVec3::ZERO);
}

#[test]
fn raw_faces_follow_the_documented_layout() {
    let geometry =
        MacGridGeometry::try_new(DVec3::new(1.0, 2.0, 3.0), 0.5, [3, 2, 4]).expect("valid grid");
    // Each face holds a value encoding its component and (i, j, k).
    let values = FaceComponent::ALL.map(|component| {
        let counts = geometry.face_counts(component);
        let mut data = vec![0.0; geometry.face_count(component)];
        for k in 0..counts[2] {
            for j in 0..counts[1] {
                for i in 0..counts[0] {
                    let index = geometry.face_index(component, [i, j, k]).expect("in range");
                    data[index] = (component.axis() * 1000 + 100 * i + 10 * j + k) as f64;
                }
            }
        }
        data
    });
    let [u, v, w] = values.clone();
    let grid = MacGridField::try_from_faces(geometry, u, v, w).expect("valid data");
    for component in FaceComponent::ALL {
        assert_eq!(
            grid.face_values(component),
            values[component.axis()].as_slice()
        );
        let counts = geometry.face_counts(component);
        for face in [
            [0, 0, 0],
            [counts[0] - 1, counts[1] - 1, counts[2] - 1],
            [1, 1, 2],
        ] {
            let at = geometry.face_position(component, face);
            let expected =
                (component.axis() * 1000 + 100 * face[0] + 10 * face[1] + face[2]) as f64;
            assert_eq!(
                grid.velocity(at, 0.0)[component.axis()],
                expected,
                "{component} {face:?}"
            );
        }
    }
    // The u face (0, 0, 0) sits on the x = origin plane, half a cell in along y and z.
    assert_eq!(
        geometry.face_position(FaceComponent::U, [0, 0, 0]),
        DVec3::new(1.0, 2.25, 3.25)
    );
    // The largest value is w at face (2, 1, 4).
    assert_eq!(grid.scale().velocity(), 2214.0);
    assert_eq!(grid.scale().length(), 0.5);
}

/// One rejected input and the error it must produce.
struct RejectCase {
    name: &'static str,
    lengths: [usize; 3],
    poison: Option<(FaceComponent, usize, f64)>,
    expected: MacGridError,
}

fn check_rejected(case: &RejectCase) {
    let geometry = MacGridGeometry::try_new(DVec3::ZERO, 0.25, [2, 3, 4]).expect("valid grid");
    let mut arrays = case.lengths.map(|n| vec![1.0; n]);
    if let Some((component, index, value)) = case.poison {
        arrays[component.axis()][index] = value;
    }
    let [u, v, w] = arrays;
    let error = MacGridField::try_from_faces(geometry, u, v, w).expect_err(case.name);
    assert_eq!(error, case.expected, "{}", case.name);
    assert!(!error.to_string().is_empty());
}

#[test]
fn the_checked_constructor_names_the_offending_value() {
    // Face counts of a 2 × 3 × 4 grid: u 3·3·4 = 36, v 2·4·4 = 32, w 2·3·5 = 30.
    let good = [36, 32, 30];
    let cases = [
        RejectCase {
            name: "v one short",
            lengths: [36, 31, 30],
            poison: None,
            expected: MacGridError::WrongLength {
                component: FaceComponent::V,
                expected: 32,
                actual: 31,
            },
        },
        RejectCase {
            name: "w too long",
            lengths: [36, 32, 40],
            poison: None,
            expected: MacGridError::WrongLength {
                component: FaceComponent::W,
                expected: 30,
                actual: 40,
            },
        },
        RejectCase {
            name: "NaN in u",
            lengths: good,
            poison: Some((FaceComponent::U, 17, f64::NAN)),
            expected: MacGridError::NonFiniteValue {
                component: FaceComponent::U,
                index: 17,
                // 17 = 2 + 3 · (2 + 3 · 1).
                face: [2, 2, 1],
                value: f64::NAN,
            },
        },
        RejectCase {
            name: "infinity in w",
            lengths: good,
            poison: Some((FaceComponent::W, 29, f64::NEG_INFINITY)),
            expected: MacGridError::NonFiniteValue {
                component: FaceComponent::W,
                index: 29,
                face: [1, 2, 4],
                value: f64::NEG_INFINITY,
            },
        },
    ];
    for case in &cases {
        // NaN != NaN: compare NaN cases by their fields.
        if matches!(case.poison, Some((_, _, v)) if v.is_nan()) {
            let geometry = MacGridGeometry::try_new(DVec3::ZERO, 0.25, [2, 3, 4]).expect("grid");
            let mut arrays = case.lengths.map(|n| vec![1.0; n]);
            let (component, index, value) = case.poison.expect("poisoned");
            arrays[component.axis()][index] = value;
            let [u, v, w] = arrays;
            match MacGridField::try_from_faces(geometry, u, v, w) {
                Err(MacGridError::NonFiniteValue {
                    component: c,
                    index: i,
                    face,
                    value,
                }) => {
                    assert_eq!((c, i, face), (FaceComponent::U, 17, [2, 2, 1]));
                    assert!(value.is_nan());
                }
                other => panic!("{}: {other:?}", case.name),
            }
        } else {
            check_rejected(case);
        }
    }
}

#[test]
fn invalid_geometry_is_rejected() {
    assert_eq!(
        MacGridGeometry::try_new(DVec3::ZERO, 0.0, [1, 1, 1]),
        Err(MacGridError::InvalidSpacing { spacing: 0.0 })
    );
    assert_eq!(
        MacGridGeometry::try_new(DVec3::ZERO, 1.0, [4, 0, 4]),
        Err(MacGridError::InvalidDims { dims: [4, 0, 4] })
    );
    assert_eq!(
        MacGridGeometry::try_new(DVec3::ZERO, 1.0, [usize::MAX, 2, 2]),
        Err(MacGridError::InvalidDims {
            dims: [usize::MAX, 2, 2]
        })
    );
    let bad_origin = DVec3::new(0.0, f64::INFINITY, 0.0);
    assert_eq!(
        MacGridGeometry::try_new(bad_origin, 1.0, [1, 1, 1]),
        Err(MacGridError::NonFiniteOrigin { origin: bad_origin })
    );
}
