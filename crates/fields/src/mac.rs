//! A velocity field sampled on a staggered (MAC) grid, the form a grid-based fluid solver hands
//! over: `u` on the x-faces, `v` on the y-faces, `w` on the z-faces of a box of cubic cells,
//! each component interpolated trilinearly on its own face lattice.
//!
//! Layout for a grid of `nx × ny × nz` cells of side `h` with minimum corner `o`:
//! `u` has `(nx+1) · ny · nz` values, the value `(i, j, k)` sits at
//! `o + h (i, j + ½, k + ½)` and is stored at index `i + (nx+1) (j + ny k)`; `v` and `w` are
//! the same with the `+1` and the un-shifted coordinate on the y and z axes. Index `i` varies
//! fastest.
//!
//! Outside its face lattice a component is clamped: the point is moved to the nearest point of
//! the box spanned by that component's sample positions, so the velocity is extended as a
//! constant along the outward normal (the Jacobian's derivatives along clamped axes are zero).
//! For the tangential components this already happens within half a cell of the boundary.
//! Trilinear interpolation reproduces linear fields exactly and is second-order accurate for
//! smooth ones inside the lattice.

use std::fmt;

use glam::{DMat3, DVec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{FieldScale, VelocityField};

/// Which velocity component (and face family) a value belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FaceComponent {
    /// `u`, on faces normal to x.
    U,
    /// `v`, on faces normal to y.
    V,
    /// `w`, on faces normal to z.
    W,
}

impl FaceComponent {
    /// The three components in order.
    pub const ALL: [FaceComponent; 3] = [FaceComponent::U, FaceComponent::V, FaceComponent::W];

    /// The axis index (0, 1, 2) the component lives on.
    pub fn axis(self) -> usize {
        match self {
            FaceComponent::U => 0,
            FaceComponent::V => 1,
            FaceComponent::W => 2,
        }
    }
}

impl fmt::Display for FaceComponent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FaceComponent::U => "u",
            FaceComponent::V => "v",
            FaceComponent::W => "w",
        })
    }
}

/// Why a MAC grid or its data was rejected.
#[derive(Clone, Debug, PartialEq)]
pub enum MacGridError {
    /// The cell size is not finite and positive.
    InvalidSpacing {
        /// The value given.
        spacing: f64,
    },
    /// The origin has a non-finite coordinate.
    NonFiniteOrigin {
        /// The value given.
        origin: DVec3,
    },
    /// A cell count is zero, or the face counts overflow `usize`.
    InvalidDims {
        /// The cell counts given.
        dims: [usize; 3],
    },
    /// A component array has the wrong number of values.
    WrongLength {
        /// The component.
        component: FaceComponent,
        /// The number of faces of that family.
        expected: usize,
        /// The number of values given.
        actual: usize,
    },
    /// A value is NaN or infinite.
    NonFiniteValue {
        /// The component.
        component: FaceComponent,
        /// Index in the component's array.
        index: usize,
        /// The same index as a face lattice coordinate `(i, j, k)`.
        face: [usize; 3],
        /// The value.
        value: f64,
    },
}

impl fmt::Display for MacGridError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidSpacing { spacing } => {
                write!(f, "cell size {spacing} is not finite and positive")
            }
            Self::NonFiniteOrigin { origin } => write!(f, "origin {origin} is not finite"),
            Self::InvalidDims { dims } => write!(
                f,
                "cell counts {dims:?} must all be at least 1 and their face counts fit in usize"
            ),
            Self::WrongLength {
                component,
                expected,
                actual,
            } => write!(
                f,
                "component {component} has {actual} values but the grid has {expected} such faces"
            ),
            Self::NonFiniteValue {
                component,
                index,
                face,
                value,
            } => write!(
                f,
                "component {component} value {index} (face {face:?}) is {value}, not finite"
            ),
        }
    }
}

impl std::error::Error for MacGridError {}

/// The geometry of a MAC grid: origin (minimum corner), cubic cell size, cell counts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MacGridGeometryConfig", into = "MacGridGeometryConfig")]
pub struct MacGridGeometry {
    origin: DVec3,
    spacing: f64,
    dims: [usize; 3],
}

/// The serialised form of [`MacGridGeometry`], validated on deserialisation.
/// RON: `(origin: (0.0, 0.0, 0.0), spacing: 0.03125, dims: (32, 32, 32))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MacGridGeometryConfig {
    /// Minimum corner of the grid.
    pub origin: DVec3,
    /// Cell side length.
    pub spacing: f64,
    /// Number of cells along x, y, z.
    pub dims: [usize; 3],
}

impl TryFrom<MacGridGeometryConfig> for MacGridGeometry {
    type Error = MacGridError;
    fn try_from(c: MacGridGeometryConfig) -> Result<Self, MacGridError> {
        MacGridGeometry::try_new(c.origin, c.spacing, c.dims)
    }
}

impl From<MacGridGeometry> for MacGridGeometryConfig {
    fn from(g: MacGridGeometry) -> Self {
        Self {
            origin: g.origin,
            spacing: g.spacing,
            dims: g.dims,
        }
    }
}

impl MacGridGeometry {
    /// A grid of `dims` cubic cells of side `spacing` whose minimum corner is `origin`.
    ///
    /// # Errors
    /// [`MacGridError::NonFiniteOrigin`], [`MacGridError::InvalidSpacing`] or
    /// [`MacGridError::InvalidDims`] (a zero count, or more faces than `usize` holds).
    pub fn try_new(origin: DVec3, spacing: f64, dims: [usize; 3]) -> Result<Self, MacGridError> {
        if !origin.is_finite() {
            return Err(MacGridError::NonFiniteOrigin { origin });
        }
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(MacGridError::InvalidSpacing { spacing });
        }
        if dims.contains(&0) {
            return Err(MacGridError::InvalidDims { dims });
        }
        let geometry = Self {
            origin,
            spacing,
            dims,
        };
        for component in FaceComponent::ALL {
            let counts = geometry.checked_face_counts(component);
            if counts
                .and_then(|c| c[0].checked_mul(c[1])?.checked_mul(c[2]))
                .is_none()
            {
                return Err(MacGridError::InvalidDims { dims });
            }
        }
        Ok(geometry)
    }

    /// The minimum corner.
    pub fn origin(&self) -> DVec3 {
        self.origin
    }

    /// The cell side length `h`.
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// Cell counts along x, y, z.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The maximum corner `origin + h · dims`.
    pub fn max_corner(&self) -> DVec3 {
        self.origin
            + self.spacing
                * DVec3::new(
                    self.dims[0] as f64,
                    self.dims[1] as f64,
                    self.dims[2] as f64,
                )
    }

    fn checked_face_counts(&self, component: FaceComponent) -> Option<[usize; 3]> {
        let mut counts = self.dims;
        let axis = component.axis();
        counts[axis] = counts[axis].checked_add(1)?;
        Some(counts)
    }

    /// Face counts of one family along x, y, z (the cell counts with `+1` on its own axis).
    pub fn face_counts(&self, component: FaceComponent) -> [usize; 3] {
        let mut counts = self.dims;
        counts[component.axis()] += 1;
        counts
    }

    /// Number of faces (values) of one family.
    pub fn face_count(&self, component: FaceComponent) -> usize {
        let c = self.face_counts(component);
        c[0] * c[1] * c[2]
    }

    /// Array index of face `(i, j, k)` of a family, `None` if out of range.
    pub fn face_index(&self, component: FaceComponent, face: [usize; 3]) -> Option<usize> {
        let c = self.face_counts(component);
        if face[0] >= c[0] || face[1] >= c[1] || face[2] >= c[2] {
            return None;
        }
        Some(face[0] + c[0] * (face[1] + c[1] * face[2]))
    }

    /// The face lattice coordinate of an array index (the inverse of [`Self::face_index`]).
    fn face_of_index(&self, component: FaceComponent, index: usize) -> [usize; 3] {
        let c = self.face_counts(component);
        [index % c[0], (index / c[0]) % c[1], index / (c[0] * c[1])]
    }

    /// Position of face `(i, j, k)` of a family (computed, so valid for any indices).
    pub fn face_position(&self, component: FaceComponent, face: [usize; 3]) -> DVec3 {
        let shift = self.sample_shift(component);
        self.origin
            + self.spacing * (DVec3::new(face[0] as f64, face[1] as f64, face[2] as f64) + shift)
    }

    /// Offset, in cells, of a family's sample lattice from the origin: ½ on the two axes
    /// tangent to its faces.
    fn sample_shift(&self, component: FaceComponent) -> DVec3 {
        let mut shift = DVec3::splat(0.5);
        shift[component.axis()] = 0.0;
        shift
    }
}

/// A steady velocity field on a MAC grid (see the module documentation for layout and
/// clamping). It ignores `t`: the solver's field at one instant.
///
/// Scale: when built by [`MacGridField::sample`], the source field's scale; when built from raw
/// arrays, `U` = the largest absolute face value and `L` = the cell size (the finest length
/// the data can resolve).
#[derive(Clone, Debug)]
pub struct MacGridField {
    geometry: MacGridGeometry,
    values: [Vec<f64>; 3],
    scale: FieldScale,
}

impl MacGridField {
    /// The grid holding a solver's face values, checked.
    ///
    /// # Errors
    /// [`MacGridError::WrongLength`] if an array does not have
    /// [`MacGridGeometry::face_count`] values, [`MacGridError::NonFiniteValue`] naming the
    /// first non-finite value (component, index and face).
    pub fn try_from_faces(
        geometry: MacGridGeometry,
        u: Vec<f64>,
        v: Vec<f64>,
        w: Vec<f64>,
    ) -> Result<Self, MacGridError> {
        let values = [u, v, w];
        Self::check(&geometry, &values)?;
        let largest = values
            .iter()
            .flat_map(|c| c.iter())
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let scale = FieldScale::from_validated(largest, geometry.spacing);
        Ok(Self {
            geometry,
            values,
            scale,
        })
    }

    /// Samples `field` at time `t` on every face (in parallel; the result does not depend on
    /// the thread count). The field's scale is kept.
    ///
    /// # Errors
    /// [`MacGridError::NonFiniteValue`] if the field returns a non-finite component at a face.
    pub fn sample<F: VelocityField + ?Sized>(
        geometry: MacGridGeometry,
        field: &F,
        t: f64,
    ) -> Result<Self, MacGridError> {
        let values = FaceComponent::ALL.map(|component| {
            let axis = component.axis();
            (0..geometry.face_count(component))
                .into_par_iter()
                .map(|index| {
                    let face = geometry.face_of_index(component, index);
                    field.velocity(geometry.face_position(component, face), t)[axis]
                })
                .collect::<Vec<f64>>()
        });
        Self::check(&geometry, &values)?;
        Ok(Self {
            geometry,
            values,
            scale: field.scale(),
        })
    }

    fn check(geometry: &MacGridGeometry, values: &[Vec<f64>; 3]) -> Result<(), MacGridError> {
        for component in FaceComponent::ALL {
            let data = &values[component.axis()];
            let expected = geometry.face_count(component);
            if data.len() != expected {
                return Err(MacGridError::WrongLength {
                    component,
                    expected,
                    actual: data.len(),
                });
            }
        }
        for component in FaceComponent::ALL {
            let data = &values[component.axis()];
            if let Some(index) = data.iter().position(|x| !x.is_finite()) {
                return Err(MacGridError::NonFiniteValue {
                    component,
                    index,
                    face: geometry.face_of_index(component, index),
                    value: data[index],
                });
            }
        }
        Ok(())
    }

    /// The grid geometry.
    pub fn geometry(&self) -> &MacGridGeometry {
        &self.geometry
    }

    /// The values of one face family, in the documented layout.
    pub fn face_values(&self, component: FaceComponent) -> &[f64] {
        &self.values[component.axis()]
    }

    /// The discrete divergence of cell `(i, j, k)`: the net outward face flux over the cell
    /// volume, `Σ (value_{+} − value_{−}) / h`. `None` outside the grid. A solver's projected
    /// field makes it vanish; a sampled smooth divergence-free field makes it `O(h²)`.
    pub fn cell_divergence(&self, cell: [usize; 3]) -> Option<f64> {
        let dims = self.geometry.dims;
        if cell[0] >= dims[0] || cell[1] >= dims[1] || cell[2] >= dims[2] {
            return None;
        }
        let mut flux = 0.0;
        for component in FaceComponent::ALL {
            let axis = component.axis();
            let mut upper = cell;
            upper[axis] += 1;
            let data = &self.values[axis];
            let hi = data[self.geometry.face_index(component, upper)?];
            let lo = data[self.geometry.face_index(component, cell)?];
            flux += hi - lo;
        }
        Some(flux / self.geometry.spacing)
    }

    /// Trilinear interpolation of one component at `x`, with its gradient.
    fn interpolate(&self, component: FaceComponent, x: DVec3, want_gradient: bool) -> (f64, DVec3) {
        let g = &self.geometry;
        let counts = g.face_counts(component);
        let local = (x - g.origin) / g.spacing - g.sample_shift(component);
        let mut base = [0usize; 3];
        let mut frac = [0.0f64; 3];
        // 1 where the axis is interpolated, 0 where clamped or degenerate (one sample).
        let mut live = [0.0f64; 3];
        for a in 0..3 {
            let n = counts[a];
            if n < 2 {
                continue;
            }
            let top = (n - 1) as f64;
            let s = local[a];
            // NaN fails both comparisons and is carried into the fraction.
            if s < 0.0 {
                base[a] = 0;
                frac[a] = 0.0;
            } else if s > top {
                base[a] = n - 2;
                frac[a] = 1.0;
            } else {
                let cell = (s.floor() as usize).min(n - 2);
                base[a] = cell;
                frac[a] = s - cell as f64;
                live[a] = 1.0;
            }
        }
        let data = &self.values[component.axis()];
        let stride = [1, counts[0], counts[0] * counts[1]];
        let mut value = 0.0;
        let mut grad = DVec3::ZERO;
        for corner in 0..8usize {
            let mut index = 0;
            let mut weight = [0.0f64; 3];
            let mut dweight = [0.0f64; 3];
            for a in 0..3 {
                let bit = (corner >> a) & 1;
                if counts[a] < 2 {
                    if bit == 1 {
                        weight[a] = 0.0;
                    } else {
                        weight[a] = 1.0;
                    }
                    continue;
                }
                index += (base[a] + bit) * stride[a];
                if bit == 1 {
                    weight[a] = frac[a];
                    dweight[a] = 1.0;
                } else {
                    weight[a] = 1.0 - frac[a];
                    dweight[a] = -1.0;
                }
            }
            let product = weight[0] * weight[1] * weight[2];
            if product == 0.0 && !want_gradient {
                continue;
            }
            let sample = data[index];
            value += product * sample;
            if want_gradient {
                grad.x += dweight[0] * weight[1] * weight[2] * sample * live[0];
                grad.y += weight[0] * dweight[1] * weight[2] * sample * live[1];
                grad.z += weight[0] * weight[1] * dweight[2] * sample * live[2];
            }
        }
        (value, grad / g.spacing)
    }
}

impl VelocityField for MacGridField {
    fn velocity(&self, x: DVec3, _t: f64) -> DVec3 {
        DVec3::new(
            self.interpolate(FaceComponent::U, x, false).0,
            self.interpolate(FaceComponent::V, x, false).0,
            self.interpolate(FaceComponent::W, x, false).0,
        )
    }

    fn jacobian(&self, x: DVec3, _t: f64) -> Option<DMat3> {
        let (_, gu) = self.interpolate(FaceComponent::U, x, true);
        let (_, gv) = self.interpolate(FaceComponent::V, x, true);
        let (_, gw) = self.interpolate(FaceComponent::W, x, true);
        // Rows are the component gradients.
        Some(DMat3::from_cols(gu, gv, gw).transpose())
    }

    fn scale(&self) -> FieldScale {
        self.scale
    }
}
