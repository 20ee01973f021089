//! A small software rasteriser for the validation report's render strip: a triangle surface at
//! several time steps side by side, one panel per step with a caption, like Fig. 1 of the seed
//! paper (Enright's test at steps 0 to 300).
//!
//! [`render_mesh`] draws one mesh into an RGB8 image: z-buffered triangles sampled at pixel
//! centres (top-left rule, so triangles sharing an edge cover each sample exactly once), flat
//! or smooth Lambert shading with one directional light plus ambient, front and back faces in
//! different colours (an inside-out surface shows at a glance), an optional wireframe overlay
//! (each visible triangle darkens the samples near its own edges, so hidden edges never show)
//! and optional supersampling. [`render_strip`] lays several meshes out in a captioned grid and
//! encodes it as PNG; one [`Camera`], usually from [`Camera::fit`] over every frame, gives all
//! panels the same scale so the motion reads. Everything runs on the CPU in a fixed order: the
//! same input gives the same bytes.

// A report uses part of this API (often only `Camera::fit`, `render_strip` and the defaults);
// the rest (explicit cameras, perspective, smooth shading, line modes) is for other views.
#![cfg_attr(
    not(test),
    allow(dead_code, reason = "an API module; each report uses part of it")
)]

use glam::DVec3;
use meniscus_mesh::TriMesh;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use rayon::prelude::*;

/// The font family `crate::plot::register_font` registers (DejaVu Sans, embedded).
const FONT: &str = "sans-serif";

/// Perspective cameras drop triangles with a corner nearer to the eye than this fraction of the
/// eye's distance to the view centre (no near-plane clipping: such triangles are rare in a
/// fitted view, whose eye lies outside the bounding sphere).
const NEAR_FRACTION: f64 = 1e-3;

/// Largest supersampling factor per axis; larger requests are clamped.
pub const MAX_SUPERSAMPLING: u32 = 4;

/// [`EdgeLines::Auto`] draws the wireframe when the mesh's mean edge length projects to at least
/// this many output pixels (denser wireframes read as a grey smear).
pub const AUTO_EDGE_MIN_SPACING_PX: f64 = 6.0;

/// How points are projected onto the image plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Parallel projection: sizes do not depend on depth.
    Orthographic,
    /// A pinhole camera whose field of view across the image's shorter side is
    /// `field_of_view_deg` degrees, in `(0, 180)`.
    Perspective {
        /// Field of view across the shorter image side, in degrees.
        field_of_view_deg: f64,
    },
}

/// Where the camera looks: the orientation part of [`Camera::try_new`] and [`Camera::fit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Direction of sight, from the camera into the scene (any non-zero length).
    pub direction: DVec3,
    /// World direction that appears upward in the image (any non-zero length, not parallel to
    /// `direction`; only its part orthogonal to `direction` matters).
    pub up: DVec3,
    /// Orthographic or perspective.
    pub projection: Projection,
}

impl Default for View {
    /// A three-quarter view from the front right, above, with `+z` up.
    fn default() -> Self {
        Self {
            direction: DVec3::new(-1.0, 1.6, -0.9),
            up: DVec3::Z,
            projection: Projection::Orthographic,
        }
    }
}

/// How [`Camera::fit`] frames the meshes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fit {
    /// Free space around the meshes, as a fraction of the half extent (non-negative).
    pub margin: f64,
    /// Width / height of the images the camera will render (positive).
    pub aspect: f64,
}

impl Default for Fit {
    /// A 5 % margin in a square image.
    fn default() -> Self {
        Self {
            margin: 0.05,
            aspect: 1.0,
        }
    }
}

/// Why a [`Camera`] could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum CameraError {
    /// The view direction is zero or not finite.
    InvalidDirection(DVec3),
    /// The up vector is zero, not finite or parallel to the view direction.
    InvalidUp(DVec3),
    /// The perspective field of view (degrees) is outside `(0, 180)`.
    InvalidFieldOfView(f64),
    /// The half extent is not a positive finite number.
    InvalidExtent(f64),
    /// The view centre is not finite.
    InvalidCenter(DVec3),
    /// The fitting margin is not a non-negative finite number.
    InvalidMargin(f64),
    /// The fitting aspect ratio is not a positive finite number.
    InvalidAspect(f64),
    /// [`Camera::fit`] got no vertices at all.
    NoVertices,
    /// Vertex `vertex` of mesh `mesh` is not finite.
    NonFiniteVertex {
        /// Index of the mesh in the slice given to [`Camera::fit`].
        mesh: usize,
        /// Index of the vertex in that mesh.
        vertex: usize,
    },
    /// Every vertex projects to the same point: there is nothing to fit.
    DegenerateExtent,
}

impl std::fmt::Display for CameraError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::InvalidDirection(d) => {
                write!(f, "camera: view direction {d} is zero or not finite")
            }
            Self::InvalidUp(u) => {
                write!(
                    f,
                    "camera: up vector {u} is zero, not finite or parallel to the view direction"
                )
            }
            Self::InvalidFieldOfView(a) => {
                write!(f, "camera: field of view {a} degrees is outside (0, 180)")
            }
            Self::InvalidExtent(e) => {
                write!(f, "camera: half extent {e} is not positive and finite")
            }
            Self::InvalidCenter(c) => write!(f, "camera: view centre {c} is not finite"),
            Self::InvalidMargin(m) => {
                write!(f, "camera: margin {m} is not non-negative and finite")
            }
            Self::InvalidAspect(a) => {
                write!(f, "camera: aspect ratio {a} is not positive and finite")
            }
            Self::NoVertices => write!(f, "camera: no vertices to fit"),
            Self::NonFiniteVertex { mesh, vertex } => {
                write!(f, "camera: vertex {vertex} of mesh {mesh} is not finite")
            }
            Self::DegenerateExtent => write!(f, "camera: every vertex projects to one point"),
        }
    }
}

impl std::error::Error for CameraError {}

/// A view of the scene: an orthonormal frame (right, up, forward) around a view centre, and the
/// world half size `half_extent` of the image's shorter side at the centre's depth.
///
/// Image coordinates: the view centre lands in the middle of the image, `right` points along
/// increasing columns, `up` along decreasing rows. A perspective eye sits at
/// `center − forward · half_extent / tan(fov / 2)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    center: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    half_extent: f64,
    projection: Projection,
}

/// A vertex in sample coordinates (columns right, rows down) with its depth key (smaller is
/// nearer, affine in screen space for both projections).
#[derive(Clone, Copy, Debug)]
struct ScreenPoint {
    x: f64,
    y: f64,
    depth: f64,
}

/// The affine map from the camera's image plane (world units at the centre's depth) to
/// sample coordinates.
#[derive(Clone, Copy, Debug)]
struct Viewport {
    center_x: f64,
    center_y: f64,
    /// Samples per world unit.
    scale: f64,
}

impl Camera {
    /// A camera looking at `center` along `view.direction`, showing `half_extent` world units
    /// from the centre to the edge of the image's shorter side. Fails with a [`CameraError`]
    /// naming the bad value: a zero or non-finite direction, an up vector that is zero or
    /// parallel to the direction, a field of view outside `(0, 180)` degrees, a non-positive
    /// extent or a non-finite centre.
    pub fn try_new(center: DVec3, half_extent: f64, view: &View) -> Result<Self, CameraError> {
        if !center.is_finite() {
            return Err(CameraError::InvalidCenter(center));
        }
        if !(half_extent.is_finite() && half_extent > 0.0) {
            return Err(CameraError::InvalidExtent(half_extent));
        }
        let (forward, right, up) = view_frame(view)?;
        Ok(Self {
            center,
            forward,
            right,
            up,
            half_extent,
            projection: view.projection,
        })
    }

    /// The camera of `view` that shows every vertex of `meshes` whole, in an image of
    /// `fit.aspect` (width / height), with `fit.margin` of free space around them: the same
    /// camera for every frame keeps one scale across a strip. Orthographic views frame the
    /// vertices' projected bounding rectangle; perspective views the sphere around the common
    /// bounding box's centre through the farthest vertex (so the eye is outside every mesh).
    /// Fails on an invalid view, margin or aspect, without vertices, on a non-finite vertex,
    /// or when everything projects to one point.
    pub fn fit(meshes: &[&TriMesh], view: &View, fit: &Fit) -> Result<Self, CameraError> {
        if !(fit.margin.is_finite() && fit.margin >= 0.0) {
            return Err(CameraError::InvalidMargin(fit.margin));
        }
        if !(fit.aspect.is_finite() && fit.aspect > 0.0) {
            return Err(CameraError::InvalidAspect(fit.aspect));
        }
        let (forward, right, up) = view_frame(view)?;
        let mut bounds: Option<(DVec3, DVec3)> = None;
        for (m, mesh) in meshes.iter().enumerate() {
            if let Some(vertex) = mesh.positions().iter().position(|p| !p.is_finite()) {
                return Err(CameraError::NonFiniteVertex { mesh: m, vertex });
            }
            if let Some((lo, hi)) = mesh.bounding_box() {
                bounds = Some(match bounds {
                    Some((a, b)) => (a.min(lo), b.max(hi)),
                    None => (lo, hi),
                });
            }
        }
        let (lo, hi) = bounds.ok_or(CameraError::NoVertices)?;
        let box_center = 0.5 * (lo + hi);
        let vertices = || meshes.iter().flat_map(|mesh| mesh.positions());
        let (center, half_extent) = match view.projection {
            Projection::Orthographic => {
                let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
                for &p in vertices() {
                    let q = p - box_center;
                    let (x, y) = (q.dot(right), q.dot(up));
                    (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
                }
                let (half_width, half_height) = (0.5 * (x1 - x0), 0.5 * (y1 - y0));
                // The half extent spans the shorter image side.
                let half_extent = if fit.aspect >= 1.0 {
                    half_height.max(half_width / fit.aspect)
                } else {
                    half_width.max(half_height * fit.aspect)
                };
                let center = box_center + right * (0.5 * (x0 + x1)) + up * (0.5 * (y0 + y1));
                (center, half_extent)
            }
            Projection::Perspective { field_of_view_deg } => {
                // A sphere of radius r in front of the eye at distance d = e / tan(θ/2) fills
                // the shorter image side exactly when d = r / sin(θ/2), i.e. e = r / cos(θ/2).
                let radius = vertices()
                    .map(|&p| p.distance(box_center))
                    .fold(0.0, f64::max);
                let half_extent = radius / (0.5 * field_of_view_deg.to_radians()).cos();
                (box_center, half_extent)
            }
        };
        if !(half_extent.is_finite() && half_extent > 0.0) {
            return Err(CameraError::DegenerateExtent);
        }
        Ok(Self {
            center,
            forward,
            right,
            up,
            half_extent: half_extent * (1.0 + fit.margin),
            projection: view.projection,
        })
    }

    /// The point shown in the middle of the image.
    pub fn center(&self) -> DVec3 {
        self.center
    }

    /// World half size of the image's shorter side, at the centre's depth.
    pub fn half_extent(&self) -> f64 {
        self.half_extent
    }

    /// Unit direction of sight.
    pub fn forward(&self) -> DVec3 {
        self.forward
    }

    /// Unit world direction of increasing image columns.
    pub fn right(&self) -> DVec3 {
        self.right
    }

    /// Unit world direction of decreasing image rows (orthogonal to [`Camera::forward`]).
    pub fn up(&self) -> DVec3 {
        self.up
    }

    /// Orthographic or perspective.
    pub fn projection(&self) -> Projection {
        self.projection
    }

    /// The eye's distance to the centre for a perspective camera.
    fn eye_distance(&self) -> Option<f64> {
        match self.projection {
            Projection::Orthographic => None,
            Projection::Perspective { field_of_view_deg } => {
                Some(self.half_extent / (0.5 * field_of_view_deg.to_radians()).tan())
            }
        }
    }

    /// The viewport of a `width × height` sample grid.
    fn viewport(&self, width: usize, height: usize) -> Viewport {
        Viewport {
            center_x: 0.5 * width as f64,
            center_y: 0.5 * height as f64,
            scale: 0.5 * width.min(height) as f64 / self.half_extent,
        }
    }

    /// Projects `p`; `None` behind the near limit of a perspective camera or when not finite.
    fn project(&self, p: DVec3, viewport: &Viewport) -> Option<ScreenPoint> {
        let q = p - self.center;
        let (mut x, mut y, z) = (q.dot(self.right), q.dot(self.up), q.dot(self.forward));
        let depth = match self.eye_distance() {
            None => z,
            Some(d) => {
                let eye_depth = z + d;
                if !(eye_depth.is_finite() && eye_depth > NEAR_FRACTION * d) {
                    return None;
                }
                x *= d / eye_depth;
                y *= d / eye_depth;
                // −1/z is affine in screen space, and increasing in z.
                -1.0 / eye_depth
            }
        };
        let point = ScreenPoint {
            x: viewport.center_x + x * viewport.scale,
            y: viewport.center_y - y * viewport.scale,
            depth,
        };
        (point.x.is_finite() && point.y.is_finite() && point.depth.is_finite()).then_some(point)
    }
}

/// The unit frame (forward, right, up) of `view`, or why there is none.
fn view_frame(view: &View) -> Result<(DVec3, DVec3, DVec3), CameraError> {
    let forward = view.direction.normalize_or_zero();
    if !(view.direction.is_finite() && forward != DVec3::ZERO) {
        return Err(CameraError::InvalidDirection(view.direction));
    }
    let right = forward
        .cross(view.up.normalize_or_zero())
        .normalize_or_zero();
    // Parallel within rounding counts as parallel: the frame would be noise.
    if !view.up.is_finite() || forward.cross(view.up.normalize_or_zero()).length() < 1e-9 {
        return Err(CameraError::InvalidUp(view.up));
    }
    if let Projection::Perspective { field_of_view_deg } = view.projection {
        if !(field_of_view_deg > 0.0 && field_of_view_deg < 180.0) {
            return Err(CameraError::InvalidFieldOfView(field_of_view_deg));
        }
    }
    let up = right.cross(forward);
    Ok((forward, right, up))
}

/// When to draw the wireframe overlay.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeLines {
    /// When the mean edge projects to at least [`AUTO_EDGE_MIN_SPACING_PX`] output pixels.
    Auto,
    /// Always.
    Always,
    /// Never.
    Never,
}

/// How the Lambert term varies over a triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shading {
    /// One shade per triangle, from its face normal: facets (and so the mesh) stay visible.
    Flat,
    /// Shades from the area-weighted vertex normals, interpolated across the triangle
    /// (Gouraud, affine in screen space).
    Smooth,
}

/// Colours, light and sampling of [`render_mesh`]. Out-of-range values are sanitised, not
/// refused: supersampling is clamped to `1..=`[`MAX_SUPERSAMPLING`], the edge opacity to
/// `[0, 1]`, a non-positive or non-finite edge width draws no edges, and a zero or non-finite
/// light direction becomes a headlight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderStyle {
    /// Colour of front faces (counter-clockwise as seen) at full light.
    pub front_color: [u8; 3],
    /// Colour of back faces at full light.
    pub back_color: [u8; 3],
    /// Colour of samples no triangle covers.
    pub background: [u8; 3],
    /// Colour of the wireframe lines.
    pub edge_color: [u8; 3],
    /// Opacity of the wireframe lines over the shaded surface, in `[0, 1]`.
    pub edge_opacity: f64,
    /// When to draw the wireframe.
    pub edges: EdgeLines,
    /// Wireframe line width in output pixels.
    pub edge_width_px: f64,
    /// Flat or smooth shading.
    pub shading: Shading,
    /// Direction towards the light in the camera's frame: `x` right, `y` up, `z` towards the
    /// viewer (any non-zero length).
    pub light_direction: DVec3,
    /// Share of the colour lit regardless of orientation.
    pub ambient: f64,
    /// Share of the colour scaled by the cosine between normal and light.
    pub diffuse: f64,
    /// Samples per output pixel along each axis (1: no anti-aliasing).
    pub supersampling: u32,
}

impl Default for RenderStyle {
    /// Light steel-blue front, orange back, dark grey lines over a white background, light from
    /// the upper left in front, 2 × 2 supersampling.
    fn default() -> Self {
        Self {
            front_color: [150, 185, 225],
            back_color: [235, 140, 60],
            background: [255, 255, 255],
            edge_color: [35, 45, 60],
            edge_opacity: 0.55,
            edges: EdgeLines::Auto,
            edge_width_px: 1.0,
            shading: Shading::Flat,
            light_direction: DVec3::new(-0.45, 0.6, 1.0),
            ambient: 0.3,
            diffuse: 0.7,
            supersampling: 2,
        }
    }
}

/// Renders `mesh` seen by `camera` into a `width × height` RGB8 image (rows top to bottom,
/// `3 · width · height` bytes; empty when either size is zero). Triangles with an out-of-range
/// index, a non-finite or (perspective) too-near corner, or zero projected area are skipped,
/// so soups and broken frames still render.
pub fn render_mesh(
    mesh: &TriMesh,
    camera: &Camera,
    width: u32,
    height: u32,
    style: &RenderStyle,
) -> Vec<u8> {
    if width == 0 || height == 0 {
        return Vec::new();
    }
    let factor = style.supersampling.clamp(1, MAX_SUPERSAMPLING) as usize;
    let mut samples = SampleBuffer::new(
        width as usize * factor,
        height as usize * factor,
        style.background,
    );
    let viewport = camera.viewport(samples.width, samples.height);
    let half_edge_width = edge_half_width(mesh, style, &viewport, factor);
    rasterize(
        mesh,
        camera,
        style,
        &viewport,
        half_edge_width,
        &mut samples,
    );
    samples.downsample(factor)
}

/// Half the wireframe width in samples, or `None` when no lines are drawn.
fn edge_half_width(
    mesh: &TriMesh,
    style: &RenderStyle,
    viewport: &Viewport,
    factor: usize,
) -> Option<f64> {
    let usable = style.edge_width_px.is_finite() && style.edge_width_px > 0.0;
    let wanted = match style.edges {
        EdgeLines::Never => false,
        EdgeLines::Always => true,
        // At the centre's depth, which is exact for orthographic views.
        EdgeLines::Auto => {
            mesh.mean_edge_length() * viewport.scale / factor as f64 >= AUTO_EDGE_MIN_SPACING_PX
        }
    };
    (usable && wanted).then_some(0.5 * style.edge_width_px * factor as f64)
}

/// Colour and depth of every sample.
struct SampleBuffer {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
    depth: Vec<f64>,
}

impl SampleBuffer {
    fn new(width: usize, height: usize, background: [u8; 3]) -> Self {
        let count = width * height;
        let mut rgb = Vec::with_capacity(3 * count);
        for _ in 0..count {
            rgb.extend_from_slice(&background);
        }
        Self {
            width,
            height,
            rgb,
            depth: vec![f64::INFINITY; count],
        }
    }

    /// Averages each `factor × factor` block into one pixel (rounded to nearest).
    fn downsample(self, factor: usize) -> Vec<u8> {
        if factor == 1 {
            return self.rgb;
        }
        let (width, height) = (self.width / factor, self.height / factor);
        let count = (factor * factor) as u32;
        let mut out = vec![0u8; 3 * width * height];
        for y in 0..height {
            for x in 0..width {
                let mut sum = [0u32; 3];
                for sy in 0..factor {
                    let row = (y * factor + sy) * self.width;
                    for sx in 0..factor {
                        let s = 3 * (row + x * factor + sx);
                        for (acc, &v) in sum.iter_mut().zip(&self.rgb[s..s + 3]) {
                            *acc += u32::from(v);
                        }
                    }
                }
                let o = 3 * (y * width + x);
                for (dst, acc) in out[o..o + 3].iter_mut().zip(sum) {
                    *dst = ((acc + count / 2) / count) as u8;
                }
            }
        }
        out
    }
}

/// Per-mesh shading constants.
struct Lighting {
    /// Unit direction towards the light, in world coordinates.
    light: DVec3,
    ambient: f64,
    diffuse: f64,
}

impl Lighting {
    fn new(camera: &Camera, style: &RenderStyle) -> Self {
        let l = style.light_direction;
        let in_camera = if l.is_finite() && l.length_squared() > 0.0 {
            l.normalize()
        } else {
            DVec3::Z
        };
        Self {
            light: (camera.right * in_camera.x + camera.up * in_camera.y
                - camera.forward * in_camera.z)
                .normalize(),
            ambient: style.ambient,
            diffuse: style.diffuse,
        }
    }

    /// Light factor of a surface with unit normal `normal` (pointing towards the viewer).
    fn intensity(&self, normal: DVec3) -> f64 {
        self.ambient + self.diffuse * normal.dot(self.light).max(0.0)
    }
}

/// `(b − a) × (p − a)` in sample coordinates: twice the signed area of `a, b, p`, positive
/// when `p` lies to the right of `a → b` as drawn (rows grow downward).
fn edge_function(a: ScreenPoint, b: ScreenPoint, px: f64, py: f64) -> f64 {
    (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x)
}

/// Whether samples exactly on edge `a → b` belong to the triangle. The two triangles sharing
/// an edge run it in opposite directions, so exactly one of them owns such samples.
fn owns_boundary(a: ScreenPoint, b: ScreenPoint) -> bool {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    dy < 0.0 || (dy == 0.0 && dx > 0.0)
}

/// Draws every triangle of `mesh` into `samples`, nearest first by the depth test.
fn rasterize(
    mesh: &TriMesh,
    camera: &Camera,
    style: &RenderStyle,
    viewport: &Viewport,
    half_edge_width: Option<f64>,
    samples: &mut SampleBuffer,
) {
    let positions = mesh.positions();
    let projected: Vec<Option<ScreenPoint>> = positions
        .iter()
        .map(|&p| camera.project(p, viewport))
        .collect();
    let lighting = Lighting::new(camera, style);
    // Smooth shading: each vertex's light factor as seen from the front and from the back.
    let vertex_light: Vec<[f64; 2]> = match style.shading {
        Shading::Flat => Vec::new(),
        Shading::Smooth => mesh
            .vertex_normals()
            .into_iter()
            .map(|n| [lighting.intensity(n), lighting.intensity(-n)])
            .collect(),
    };
    let edge_opacity = style.edge_opacity.clamp(0.0, 1.0);
    let edge_color = style.edge_color.map(f64::from);
    for &[a, b, c] in mesh.triangles() {
        let corner = |i: u32| projected.get(i as usize).copied().flatten();
        let (Some(pa), Some(pb), Some(pc)) = (corner(a), corner(b), corner(c)) else {
            continue;
        };
        let doubled_area = edge_function(pa, pb, pc.x, pc.y);
        if !(doubled_area.is_finite() && doubled_area != 0.0) {
            continue;
        }
        // Counter-clockwise as seen means clockwise in row-down coordinates: negative area.
        let front = doubled_area < 0.0;
        let (ids, v) = if front {
            ([a, c, b], [pa, pc, pb])
        } else {
            ([a, b, c], [pa, pb, pc])
        };
        let area = doubled_area.abs();
        let base = if front {
            style.front_color
        } else {
            style.back_color
        }
        .map(f64::from);
        let side = usize::from(!front);
        let corner_light: [f64; 3] = match style.shading {
            Shading::Flat => {
                let [wa, wb, wc] = ids.map(|i| positions[i as usize]);
                // Reordered to positive screen area, the face normal points away from the
                // viewer for front faces, towards it for back faces; flip it to face the viewer.
                let normal = -(wb - wa).cross(wc - wa).normalize_or_zero();
                [lighting.intensity(normal); 3]
            }
            Shading::Smooth => ids.map(|i| vertex_light[i as usize][side]),
        };
        // Edge k is opposite corner k.
        let edges = [(v[1], v[2]), (v[2], v[0]), (v[0], v[1])];
        let owns = edges.map(|(p, q)| owns_boundary(p, q));
        let inverse_lengths = edges.map(|(p, q)| 1.0 / (q.x - p.x).hypot(q.y - p.y));

        let min_x = v.iter().map(|p| p.x).fold(f64::INFINITY, f64::min);
        let max_x = v.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
        let min_y = v.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
        let max_y = v.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max);
        // Samples sit at (i + 1/2, j + 1/2).
        let first_x = (min_x - 0.5).ceil().max(0.0);
        let last_x = (max_x - 0.5).floor().min(samples.width as f64 - 1.0);
        let first_y = (min_y - 0.5).ceil().max(0.0);
        let last_y = (max_y - 0.5).floor().min(samples.height as f64 - 1.0);
        if first_x > last_x || first_y > last_y {
            continue;
        }
        for row in first_y as usize..=last_y as usize {
            let py = row as f64 + 0.5;
            for column in first_x as usize..=last_x as usize {
                let px = column as f64 + 0.5;
                let w = edges.map(|(p, q)| edge_function(p, q, px, py));
                let inside = (0..3).all(|k| w[k] > 0.0 || (w[k] == 0.0 && owns[k]));
                if !inside {
                    continue;
                }
                let weights = w.map(|wk| wk / area);
                let depth =
                    weights[0] * v[0].depth + weights[1] * v[1].depth + weights[2] * v[2].depth;
                let index = row * samples.width + column;
                if depth.is_nan() || depth >= samples.depth[index] {
                    continue;
                }
                samples.depth[index] = depth;
                let light = weights[0] * corner_light[0]
                    + weights[1] * corner_light[1]
                    + weights[2] * corner_light[2];
                let mut color = base.map(|c| c * light);
                if let Some(half_width) = half_edge_width {
                    let distance = (0..3)
                        .map(|k| w[k] * inverse_lengths[k])
                        .fold(f64::INFINITY, f64::min);
                    // Coverage of a line of the given half width by a one-sample-wide box.
                    let alpha = (half_width + 0.5 - distance).clamp(0.0, 1.0) * edge_opacity;
                    for (c, e) in color.iter_mut().zip(edge_color) {
                        *c += alpha * (e - *c);
                    }
                }
                let s = 3 * index;
                for (dst, c) in samples.rgb[s..s + 3].iter_mut().zip(color) {
                    *dst = c.round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
}

/// Empty space around and between panels, in pixels.
const STRIP_GAP_PX: u32 = 8;

/// The largest strip [`render_strip`] agrees to build, in pixels.
pub const MAX_STRIP_PIXELS: u64 = 1 << 27;

/// Layout of a strip: sizes in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
struct StripLayout {
    columns: u32,
    panel: (u32, u32),
    caption_height: u32,
    font_px: u32,
    width: u32,
    height: u32,
}

impl StripLayout {
    fn new(count: usize, panel: (u32, u32), columns: u32) -> Result<Self, String> {
        if count == 0 {
            return Err("render strip: no frames".to_string());
        }
        if columns == 0 {
            return Err("render strip: zero columns".to_string());
        }
        if panel.0 == 0 || panel.1 == 0 {
            return Err(format!("render strip: empty panel size {panel:?}"));
        }
        let count =
            u32::try_from(count).map_err(|_| "render strip: too many frames".to_string())?;
        let columns = columns.min(count);
        let rows = count.div_ceil(columns);
        let font_px = (panel.1 / 16).clamp(12, 28);
        let caption_height = font_px * 8 / 5;
        let width =
            u64::from(columns) * u64::from(panel.0 + STRIP_GAP_PX) + u64::from(STRIP_GAP_PX);
        let height = u64::from(rows) * u64::from(panel.1 + caption_height + STRIP_GAP_PX)
            + u64::from(STRIP_GAP_PX);
        if width * height > MAX_STRIP_PIXELS {
            return Err(format!(
                "render strip: {width} × {height} pixels exceeds {MAX_STRIP_PIXELS}"
            ));
        }
        Ok(Self {
            columns,
            panel,
            caption_height,
            font_px,
            width: width as u32,
            height: height as u32,
        })
    }

    /// Top-left corner of panel `k`.
    fn origin(&self, k: usize) -> (u32, u32) {
        let (column, row) = (k as u32 % self.columns, k as u32 / self.columns);
        (
            STRIP_GAP_PX + column * (self.panel.0 + STRIP_GAP_PX),
            STRIP_GAP_PX + row * (self.panel.1 + self.caption_height + STRIP_GAP_PX),
        )
    }
}

/// Renders each `(caption, mesh)` of `frames` with the one `camera` into a `panel_size`
/// (width, height) panel, lays the panels out row by row in `columns` columns (fewer when
/// there are fewer frames) with the caption centred under each, and encodes the strip as PNG.
/// Fails on an empty `frames`, zero columns, an empty panel size, a strip larger than
/// [`MAX_STRIP_PIXELS`], or a text or PNG encoding error.
pub fn render_strip(
    frames: &[(String, &TriMesh)],
    camera: &Camera,
    panel_size: (u32, u32),
    columns: u32,
    style: &RenderStyle,
) -> Result<Vec<u8>, String> {
    let (rgb, width, height) = compose_strip(frames, camera, panel_size, columns, style)?;
    crate::plot::encode_png(&rgb, width, height)
}

/// The strip of [`render_strip`] as RGB8, with its width and height.
fn compose_strip(
    frames: &[(String, &TriMesh)],
    camera: &Camera,
    panel_size: (u32, u32),
    columns: u32,
    style: &RenderStyle,
) -> Result<(Vec<u8>, u32, u32), String> {
    let layout = StripLayout::new(frames.len(), panel_size, columns)?;
    let (strip_width, panel_width) = (layout.width as usize, panel_size.0 as usize);
    let mut rgb = Vec::with_capacity(3 * strip_width * layout.height as usize);
    for _ in 0..strip_width * layout.height as usize {
        rgb.extend_from_slice(&style.background);
    }
    // Panels are independent; collecting keeps their order, so the output does not depend on
    // the thread count.
    let panels: Vec<Vec<u8>> = frames
        .par_iter()
        .map(|(_, mesh)| render_mesh(mesh, camera, panel_size.0, panel_size.1, style))
        .collect();
    for (k, panel) in panels.iter().enumerate() {
        let (x0, y0) = layout.origin(k);
        for (row, line) in panel.chunks_exact(3 * panel_width).enumerate() {
            let start = 3 * ((y0 as usize + row) * strip_width + x0 as usize);
            rgb[start..start + line.len()].copy_from_slice(line);
        }
    }
    crate::plot::register_font();
    {
        let root =
            BitMapBackend::with_buffer(&mut rgb, (layout.width, layout.height)).into_drawing_area();
        let text = TextStyle::from((FONT, layout.font_px).into_font())
            .color(&CAPTION_COLOR)
            .pos(Pos::new(HPos::Left, VPos::Top));
        for (k, (caption, _)) in frames.iter().enumerate() {
            let (x0, y0) = layout.origin(k);
            let center = (
                (x0 + layout.panel.0 / 2) as i32,
                (y0 + layout.panel.1 + layout.caption_height / 2) as i32,
            );
            draw_caption(&root, caption, center, &text)
                .map_err(|e| format!("render strip: caption {caption:?}: {e}"))?;
        }
        root.present().map_err(|e| format!("render strip: {e}"))?;
    }
    Ok((rgb, layout.width, layout.height))
}

/// Colour of the captions.
const CAPTION_COLOR: RGBColor = RGBColor(25, 25, 25);

/// Draws `text` centred on `center` (style anchored top left), one glyph at a time. plotters
/// 0.3.7's `ab_glyph` text drops each glyph's left side bearing, so digits and punctuation
/// crowd or gap ("1 00"); here each glyph's ink is centred in its own advance cell instead,
/// which is close to DejaVu Sans's real bearings (its digits are centred in equal cells).
fn draw_caption<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    text: &str,
    center: (i32, i32),
    style: &TextStyle,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let width_of = |s: &str| -> Result<i32, String> {
        Ok(root.estimate_text_size(s, style).map_err(err)?.0 as i32)
    };
    let (total, height) = root.estimate_text_size(text, style).map_err(err)?;
    let left = center.0 - total as i32 / 2;
    let top = center.1 - height as i32 / 2;
    let mut glyph = [0u8; 4];
    for (byte, ch) in text.char_indices() {
        let pen = width_of(&text[..byte])?;
        let advance = width_of(&text[..byte + ch.len_utf8()])? - pen;
        let ch = ch.encode_utf8(&mut glyph);
        let Some((ink_left, ink_width)) = ink_span(ch, style)? else {
            continue;
        };
        let x = left + pen + (advance - ink_width) / 2 - ink_left;
        root.draw(&Text::new(&*ch, (x, top), style.clone()))
            .map_err(err)?;
    }
    Ok(())
}

/// Left offset and width in pixels of the ink plotters draws for `glyph` anchored at x = 0,
/// or `None` for a blank glyph.
fn ink_span(glyph: &str, style: &TextStyle) -> Result<Option<(i32, i32)>, String> {
    let size = (4 * style.font.get_size().ceil() as u32).max(8);
    let origin = size as i32 / 4;
    let mut rgb = vec![255u8; 3 * (size * size) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (size, size)).into_drawing_area();
        root.draw(&Text::new(glyph, (origin, origin), style.clone()))
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    let inked = |column: usize| {
        (0..size as usize).any(|row| {
            let s = 3 * (row * size as usize + column);
            rgb[s..s + 3] != [255, 255, 255]
        })
    };
    let first = (0..size as usize).find(|&c| inked(c));
    let last = (0..size as usize).rev().find(|&c| inked(c));
    Ok(first
        .zip(last)
        .map(|(a, b)| (a as i32 - origin, (b - a + 1) as i32)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use meniscus_mesh::generators::icosphere;
    use std::f64::consts::PI;

    /// Looking down `−z` with `+y` up: camera right is `+x`, so image columns follow `x` and
    /// rows follow `−y`.
    fn top_view(projection: Projection) -> View {
        View {
            direction: -DVec3::Z,
            up: DVec3::Y,
            projection,
        }
    }

    fn top_camera(half_extent: f64) -> Camera {
        Camera::try_new(
            DVec3::ZERO,
            half_extent,
            &top_view(Projection::Orthographic),
        )
        .expect("valid camera")
    }

    /// Plain coverage: no lines, no supersampling.
    fn plain() -> RenderStyle {
        RenderStyle {
            edges: EdgeLines::Never,
            supersampling: 1,
            ..RenderStyle::default()
        }
    }

    fn pixel(rgb: &[u8], width: u32, x: u32, y: u32) -> [u8; 3] {
        let s = 3 * (y * width + x) as usize;
        [rgb[s], rgb[s + 1], rgb[s + 2]]
    }

    fn covered(rgb: &[u8], background: [u8; 3]) -> usize {
        rgb.chunks_exact(3).filter(|p| *p != background).count()
    }

    fn reversed(mesh: &TriMesh) -> TriMesh {
        let (positions, triangles) = mesh.clone().into_parts();
        TriMesh::new_unchecked(
            positions,
            triangles.into_iter().map(|[a, b, c]| [a, c, b]).collect(),
        )
    }

    #[test]
    fn triangle_facing_the_camera_covers_its_pixel_centres() {
        let (size, half_extent) = (200u32, 1.0);
        let corners = [
            DVec3::new(-0.52, -0.61, 0.0),
            DVec3::new(0.67, -0.38, 0.0),
            DVec3::new(-0.05, 0.73, 0.0),
        ];
        let mesh = TriMesh::new_unchecked(corners.to_vec(), vec![[0, 1, 2]]);
        let style = plain();
        let rgb = render_mesh(&mesh, &top_camera(half_extent), size, size, &style);
        assert_eq!(rgb.len(), 3 * (size * size) as usize);
        // Oracle: the pixel centres inside the world triangle (pixel (i, j) has centre
        // x = (i + 1/2) / 100 − 1, y = 1 − (j + 1/2) / 100).
        let px = f64::from(size) / (2.0 * half_extent);
        let cross = |a: DVec3, b: DVec3, p: DVec3| (b - a).cross(p - a).z;
        let mut expected = 0;
        for j in 0..size {
            for i in 0..size {
                let p = DVec3::new(
                    (f64::from(i) + 0.5) / px - half_extent,
                    half_extent - (f64::from(j) + 0.5) / px,
                    0.0,
                );
                let inside = (0..3).all(|k| cross(corners[k], corners[(k + 1) % 3], p) > 0.0);
                assert_eq!(
                    pixel(&rgb, size, i, j) != style.background,
                    inside,
                    "pixel ({i}, {j})"
                );
                expected += usize::from(inside);
            }
        }
        // And the count matches the projected area (the boundary's errors mostly cancel).
        let area_px = 0.5 * (corners[1] - corners[0]).cross(corners[2] - corners[0]).z * px * px;
        let perimeter_px: f64 = (0..3)
            .map(|k| corners[k].distance(corners[(k + 1) % 3]) * px)
            .sum();
        let count = covered(&rgb, style.background);
        assert_eq!(count, expected);
        assert!(
            (count as f64 - area_px).abs() < 0.1 * perimeter_px,
            "{count} vs {area_px}"
        );
    }

    #[test]
    fn samples_on_shared_edges_belong_to_one_triangle() {
        // At 16 pixels per unit, ±15/32 are pixel centres: the square's sides and diagonal run
        // exactly through samples, where the fill rule alone decides.
        let h = 15.0 / 32.0;
        let positions = vec![
            DVec3::new(-h, -h, 0.0),
            DVec3::new(h, -h, 0.0),
            DVec3::new(h, h, 0.0),
            DVec3::new(-h, h, 0.0),
        ];
        // One front and one back triangle (distinct colours) at the same depth: were the
        // diagonal's samples covered twice, the first drawn would keep them (strict depth test)
        // and the image would depend on the order.
        let front_then_back = vec![[0, 1, 2], [0, 3, 2]];
        let back_then_front = vec![[0, 3, 2], [0, 1, 2]];
        let render = |triangles| {
            let mesh = TriMesh::new_unchecked(positions.clone(), triangles);
            render_mesh(&mesh, &top_camera(1.0), 32, 32, &plain())
        };
        let (a, b) = (render(front_then_back), render(back_then_front));
        assert_eq!(a, b);
        // 15 sample intervals per side: half-open coverage is exactly 15².
        assert_eq!(covered(&a, plain().background), 15 * 15);
        // Both colours appear.
        let reds = a.chunks_exact(3).filter(|p| p[0] > p[2]).count();
        let blues = a.chunks_exact(3).filter(|p| p[2] > p[0]).count();
        assert_eq!(reds + blues, 15 * 15);
        assert!(reds > 90 && blues > 90, "{reds} red, {blues} blue");
    }

    /// Two overlapping triangles, one front-facing and one back-facing, at heights `z_front`
    /// and `z_back`, drawn in the order given: the pixel in the overlap shows the nearer one.
    fn check_nearer_wins(z_front: f64, z_back: f64, front_first: bool) {
        let front = [
            DVec3::new(-0.8, -0.6, z_front),
            DVec3::new(0.7, -0.5, z_front),
            DVec3::new(0.0, 0.8, z_front),
        ];
        let back = [
            DVec3::new(-0.6, 0.7, z_back),
            DVec3::new(0.8, 0.6, z_back),
            DVec3::new(0.1, -0.8, z_back),
        ];
        let mut positions = front.to_vec();
        positions.extend(back);
        // Front: counter-clockwise seen from +z; back: clockwise.
        let mut triangles = vec![[0, 1, 2], [3, 4, 5]];
        if !front_first {
            triangles.reverse();
        }
        let mesh = TriMesh::new_unchecked(positions, triangles);
        let style = plain();
        let rgb = render_mesh(&mesh, &top_camera(1.0), 100, 100, &style);
        let [r, _, b] = pixel(&rgb, 100, 50, 50);
        let front_nearer = z_front > z_back;
        // Front colour is blue-dominant, back colour red-dominant.
        assert_eq!(
            b > r,
            front_nearer,
            "z_front {z_front}, z_back {z_back}, front first {front_first}: {r}, {b}"
        );
    }

    #[test]
    fn z_buffer_keeps_the_nearer_triangle() {
        for (z_front, z_back) in [(0.2, -0.1), (-0.1, 0.2), (0.001, 0.0), (0.0, 0.001)] {
            for front_first in [true, false] {
                check_nearer_wins(z_front, z_back, front_first);
            }
        }
    }

    /// Pixel count of a sphere of radius `radius` at the origin, seen by `camera`, over the
    /// area of a disc of radius `expected_radius_px`.
    fn disc_ratio(camera: &Camera, size: u32, radius: f64, expected_radius_px: f64) -> f64 {
        let mesh = icosphere(DVec3::ZERO, radius, 24);
        let rgb = render_mesh(&mesh, camera, size, size, &plain());
        covered(&rgb, plain().background) as f64 / (PI * expected_radius_px * expected_radius_px)
    }

    #[test]
    fn sphere_renders_as_a_disc_of_the_right_radius() {
        let (size, radius) = (240u32, 0.8);
        // Orthographic: radius 0.8 of half extent 1 over 120 pixels.
        let ortho = disc_ratio(&top_camera(1.0), size, radius, 96.0);
        // Perspective: the eye at d = 1 / tan(20°) sees the sphere's silhouette at plane
        // radius d r / √(d² − r²) in the centre plane, where one unit spans 120 pixels.
        let view = top_view(Projection::Perspective {
            field_of_view_deg: 40.0,
        });
        let camera = Camera::try_new(DVec3::ZERO, 1.0, &view).expect("valid camera");
        let d = 1.0 / 20f64.to_radians().tan();
        let silhouette = d * radius / (d * d - radius * radius).sqrt();
        let perspective = disc_ratio(&camera, size, radius, silhouette * 120.0);
        // The geodesic polygon is inscribed (slightly smaller); pixel sampling adds ~1/r.
        for (name, ratio) in [("orthographic", ortho), ("perspective", perspective)] {
            assert!((ratio - 1.0).abs() < 0.015, "{name}: ratio {ratio}");
        }
    }

    #[test]
    fn back_faces_get_the_back_colour() {
        let sphere = icosphere(DVec3::ZERO, 0.8, 8);
        let style = plain();
        for (mesh, inside_out) in [(sphere.clone(), false), (reversed(&sphere), true)] {
            let rgb = render_mesh(&mesh, &top_camera(1.0), 80, 80, &style);
            let mut count = 0;
            for p in rgb.chunks_exact(3).filter(|p| *p != style.background) {
                count += 1;
                // Flat shading scales the base colour: its channel order survives.
                let (front_like, back_like) = (p[2] > p[0], p[0] > p[2]);
                assert!(if inside_out { back_like } else { front_like }, "{p:?}");
            }
            assert!(count > 1000, "{count} pixels covered");
        }
    }

    /// Largest and mean absolute difference (in the red channel, relative to the base colour's)
    /// between the render of a fine sphere, inside out or not, and the exact Lambert shade of
    /// the sphere in the front or back colour, over pixels inside 90 % of the disc.
    fn shading_error(shading: Shading, inside_out: Orientation) -> (f64, f64) {
        let (size, radius) = (200u32, 0.8);
        let style = RenderStyle { shading, ..plain() };
        let sphere = icosphere(DVec3::ZERO, radius, 24);
        // Inside out, the near hemisphere is made of back faces, lit from the side facing
        // the viewer: the same shade in the back colour.
        let (mesh, base) = match inside_out {
            Orientation::Outward => (sphere, style.front_color[0]),
            Orientation::InsideOut => (reversed(&sphere), style.back_color[0]),
        };
        let rgb = render_mesh(&mesh, &top_camera(1.0), size, size, &style);
        // With this camera, the camera frame is the world frame.
        let light = style.light_direction.normalize();
        let (mut worst, mut sum, mut count) = (0.0f64, 0.0, 0);
        for j in 0..size {
            for i in 0..size {
                let u = (f64::from(i) + 0.5) / 100.0 - 1.0;
                let v = 1.0 - (f64::from(j) + 0.5) / 100.0;
                if u * u + v * v > (0.9 * radius) * (0.9 * radius) {
                    continue;
                }
                let normal = DVec3::new(u, v, (radius * radius - u * u - v * v).sqrt()) / radius;
                let exact =
                    f64::from(base) * (style.ambient + style.diffuse * normal.dot(light).max(0.0));
                let error = (f64::from(pixel(&rgb, size, i, j)[0]) - exact).abs() / f64::from(base);
                worst = worst.max(error);
                sum += error;
                count += 1;
            }
        }
        (worst, sum / f64::from(count))
    }

    #[derive(Clone, Copy, Debug)]
    enum Orientation {
        Outward,
        InsideOut,
    }

    #[test]
    fn lambert_shading_matches_the_exact_sphere() {
        for orientation in [Orientation::Outward, Orientation::InsideOut] {
            let (flat_worst, flat_mean) = shading_error(Shading::Flat, orientation);
            let (smooth_worst, smooth_mean) = shading_error(Shading::Smooth, orientation);
            // Facets of a frequency-24 sphere tilt by up to ~2.5°; vertex normals interpolate.
            // Rounding to 8 bits alone costs up to 0.5 / 150 = 0.003.
            assert!(
                flat_worst < 0.04 && flat_mean < 0.01,
                "{orientation:?}: flat {flat_worst} {flat_mean}"
            );
            assert!(
                smooth_worst < 0.015 && smooth_mean < 0.004,
                "{orientation:?}: smooth {smooth_worst} {smooth_mean}"
            );
            assert!(smooth_mean < 0.5 * flat_mean, "{orientation:?}");
        }
    }

    #[test]
    fn wireframe_darkens_only_the_samples_near_edges() {
        // A square of two triangles split along its diagonal y = x.
        let positions = vec![
            DVec3::new(-0.8, -0.8, 0.0),
            DVec3::new(0.8, -0.8, 0.0),
            DVec3::new(0.8, 0.8, 0.0),
            DVec3::new(-0.8, 0.8, 0.0),
        ];
        let mesh = TriMesh::new_unchecked(positions, vec![[0, 1, 2], [0, 2, 3]]);
        let lines = RenderStyle {
            edges: EdgeLines::Always,
            edge_width_px: 1.0,
            ..plain()
        };
        let (size, camera) = (100u32, top_camera(1.0));
        let with = render_mesh(&mesh, &camera, size, size, &lines);
        let without = render_mesh(&mesh, &camera, size, size, &plain());
        for j in 10..90 {
            for i in 10..90 {
                let (x, y) = (f64::from(i) + 0.5 - 50.0, 50.0 - (f64::from(j) + 0.5));
                let to_diagonal = (x - y).abs() / 2f64.sqrt();
                let to_side = (40.0 - x.abs()).min(40.0 - y.abs());
                let distance = to_diagonal.min(to_side);
                let (a, b) = (pixel(&with, size, i, j), pixel(&without, size, i, j));
                if distance > 1.0 {
                    assert_eq!(a, b, "pixel ({i}, {j}) at {distance} px from an edge");
                } else if distance < 0.4 {
                    assert!(a[2] < b[2], "pixel ({i}, {j}) on an edge: {a:?} vs {b:?}");
                }
            }
        }
    }

    #[test]
    fn auto_lines_follow_the_projected_edge_length() {
        let camera = top_camera(1.0);
        let render = |mesh: &TriMesh, edges| {
            render_mesh(
                mesh,
                &camera,
                100,
                100,
                &RenderStyle {
                    edges,
                    ..RenderStyle::default()
                },
            )
        };
        // Frequency 3: edges ~0.35 world = 17 px; frequency 40: ~1.3 px.
        let coarse = icosphere(DVec3::ZERO, 0.8, 3);
        let fine = icosphere(DVec3::ZERO, 0.8, 40);
        assert_eq!(
            render(&coarse, EdgeLines::Auto),
            render(&coarse, EdgeLines::Always)
        );
        assert_ne!(
            render(&coarse, EdgeLines::Auto),
            render(&coarse, EdgeLines::Never)
        );
        assert_eq!(
            render(&fine, EdgeLines::Auto),
            render(&fine, EdgeLines::Never)
        );
    }

    #[test]
    fn supersampling_blends_the_boundary_and_keeps_the_disc_area() {
        // Summed coverage (how far each pixel moved from background to the surface) estimates
        // the disc area, π (0.8 · 60)² pixels; supersampling blends the boundary pixels.
        let mesh = icosphere(DVec3::ZERO, 0.8, 24);
        let camera = top_camera(1.0);
        let disc_area = PI * 48.0 * 48.0;
        for (supersampling, tolerance) in [
            (1, 0.01),
            (2, 0.003),
            (3, 0.003),
            (MAX_SUPERSAMPLING, 0.003),
            (9, 0.003),
        ] {
            let style = RenderStyle {
                supersampling,
                // A white surface over black: coverage is the red level over 255.
                front_color: [255; 3],
                background: [0; 3],
                ambient: 1.0,
                diffuse: 0.0,
                ..plain()
            };
            let rgb = render_mesh(&mesh, &camera, 120, 120, &style);
            let coverage = rgb
                .chunks_exact(3)
                .map(|p| f64::from(p[0]) / 255.0)
                .sum::<f64>();
            let partial = rgb
                .chunks_exact(3)
                .filter(|p| p[0] > 0 && p[0] < 255)
                .count();
            assert!(
                (coverage / disc_area - 1.0).abs() < tolerance,
                "supersampling {supersampling}: {coverage} vs {disc_area}"
            );
            // The circumference is 2π · 48 ≈ 300 pixels.
            if supersampling == 1 {
                assert_eq!(partial, 0);
            } else {
                assert!(
                    partial > 150,
                    "supersampling {supersampling}: {partial} blended"
                );
            }
        }
    }

    #[test]
    fn fitted_camera_shows_every_vertex_at_one_scale() {
        let meshes = [
            icosphere(DVec3::new(0.2, 0.3, 0.1), 0.2, 4),
            icosphere(DVec3::new(1.5, -0.4, 0.6), 0.5, 4),
            icosphere(DVec3::new(-0.9, 0.8, -0.7), 0.1, 4),
        ];
        let refs: Vec<&TriMesh> = meshes.iter().collect();
        for projection in [
            Projection::Orthographic,
            Projection::Perspective {
                field_of_view_deg: 30.0,
            },
        ] {
            for aspect in [1.0, 2.0, 0.5] {
                let view = View {
                    projection,
                    ..View::default()
                };
                let fit = Fit {
                    margin: 0.05,
                    aspect,
                };
                let camera = Camera::fit(&refs, &view, &fit).expect("fit");
                let (width, height) = (
                    (200.0 * aspect.max(1.0)) as usize,
                    (200.0 / aspect.min(1.0)) as usize,
                );
                let viewport = camera.viewport(width, height);
                let mut extremes = [f64::MAX, f64::MIN, f64::MAX, f64::MIN];
                for p in refs.iter().flat_map(|m| m.positions()) {
                    let s = camera.project(*p, &viewport).expect("in front of the eye");
                    extremes = [
                        extremes[0].min(s.x),
                        extremes[1].max(s.x),
                        extremes[2].min(s.y),
                        extremes[3].max(s.y),
                    ];
                }
                let [x0, x1, y0, y1] = extremes;
                assert!(
                    x0 > 0.0 && x1 < width as f64 && y0 > 0.0 && y1 < height as f64,
                    "{projection:?} aspect {aspect}: {extremes:?} in {width} × {height}"
                );
                if projection == Projection::Orthographic {
                    // Tight: the margin is 5 % on the limiting side, and the view is centred.
                    let fill = ((x1 - x0) / width as f64).max((y1 - y0) / height as f64);
                    assert!((fill - 1.0 / 1.05).abs() < 1e-9, "fill {fill}");
                    assert!(((x0 + x1) - width as f64).abs() < 1e-6);
                    assert!(((y0 + y1) - height as f64).abs() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn camera_frame_is_right_handed_and_orthonormal() {
        let view = View {
            direction: DVec3::new(2.0, -1.0, 0.5),
            up: DVec3::new(0.3, 0.2, 3.0),
            projection: Projection::Perspective {
                field_of_view_deg: 50.0,
            },
        };
        let center = DVec3::new(1.0, 2.0, 3.0);
        let camera = Camera::try_new(center, 2.5, &view).expect("valid camera");
        let (f, r, u) = (camera.forward(), camera.right(), camera.up());
        let tolerance = 1e-14;
        for (a, b, expected) in [
            (f, f, 1.0),
            (r, r, 1.0),
            (u, u, 1.0),
            (f, r, 0.0),
            (f, u, 0.0),
            (r, u, 0.0),
        ] {
            assert!((a.dot(b) - expected).abs() < tolerance);
        }
        assert!(f.cross(u).distance(r) < tolerance, "right = forward × up");
        assert!(f.distance(view.direction.normalize()) < tolerance);
        // Up is the given up vector's part orthogonal to the view, normalised.
        let expected_up = (view.up - view.up.dot(f) * f).normalize();
        assert!(u.distance(expected_up) < tolerance);
        assert_eq!((camera.center(), camera.half_extent()), (center, 2.5));
        assert_eq!(camera.projection(), view.projection);
        // The centre lands in the middle of the image; right and up move along the columns
        // and against the rows.
        let viewport = camera.viewport(300, 200);
        let middle = camera.project(center, &viewport).expect("visible");
        assert!((middle.x - 150.0).abs() < 1e-9 && (middle.y - 100.0).abs() < 1e-9);
        let step = 0.1;
        let moved_right = camera
            .project(center + step * r, &viewport)
            .expect("visible");
        let moved_up = camera
            .project(center + step * u, &viewport)
            .expect("visible");
        assert!(moved_right.x > middle.x && (moved_right.y - middle.y).abs() < 1e-9);
        assert!(moved_up.y < middle.y && (moved_up.x - middle.x).abs() < 1e-9);
    }

    fn check_camera_error(result: Result<Camera, CameraError>, expected: &CameraError) {
        match result {
            Err(e) => assert_eq!(&e, expected),
            Ok(camera) => panic!("expected {expected}, got {camera:?}"),
        }
    }

    #[test]
    fn cameras_refuse_bad_input() {
        let sphere = icosphere(DVec3::ZERO, 1.0, 2);
        let ok = View::default();
        let view = |direction, up, projection| View {
            direction,
            up,
            projection,
        };
        let ortho = Projection::Orthographic;
        check_camera_error(
            Camera::try_new(DVec3::ZERO, 1.0, &view(DVec3::ZERO, DVec3::Z, ortho)),
            &CameraError::InvalidDirection(DVec3::ZERO),
        );
        check_camera_error(
            Camera::try_new(DVec3::ZERO, 1.0, &view(DVec3::X, DVec3::X * -2.0, ortho)),
            &CameraError::InvalidUp(DVec3::X * -2.0),
        );
        check_camera_error(
            Camera::try_new(DVec3::ZERO, 1.0, &view(DVec3::X, DVec3::ZERO, ortho)),
            &CameraError::InvalidUp(DVec3::ZERO),
        );
        let wide = Projection::Perspective {
            field_of_view_deg: 180.0,
        };
        check_camera_error(
            Camera::try_new(DVec3::ZERO, 1.0, &view(DVec3::X, DVec3::Z, wide)),
            &CameraError::InvalidFieldOfView(180.0),
        );
        check_camera_error(
            Camera::try_new(DVec3::ZERO, 0.0, &ok),
            &CameraError::InvalidExtent(0.0),
        );
        let nan = DVec3::new(f64::NAN, 0.0, 0.0);
        assert!(matches!(
            Camera::try_new(nan, 1.0, &ok),
            Err(CameraError::InvalidCenter(_))
        ));
        check_camera_error(
            Camera::fit(&[], &ok, &Fit::default()),
            &CameraError::NoVertices,
        );
        let bad_margin = Fit {
            margin: -0.1,
            ..Fit::default()
        };
        check_camera_error(
            Camera::fit(&[&sphere], &ok, &bad_margin),
            &CameraError::InvalidMargin(-0.1),
        );
        let bad_aspect = Fit {
            aspect: 0.0,
            ..Fit::default()
        };
        check_camera_error(
            Camera::fit(&[&sphere], &ok, &bad_aspect),
            &CameraError::InvalidAspect(0.0),
        );
        let (mut positions, triangles) = sphere.clone().into_parts();
        positions[7].y = f64::INFINITY;
        let broken = TriMesh::new_unchecked(positions, triangles);
        check_camera_error(
            Camera::fit(&[&sphere, &broken], &ok, &Fit::default()),
            &CameraError::NonFiniteVertex { mesh: 1, vertex: 7 },
        );
        let point = TriMesh::new_unchecked(vec![DVec3::ONE; 3], vec![[0, 1, 2]]);
        check_camera_error(
            Camera::fit(&[&point], &ok, &Fit::default()),
            &CameraError::DegenerateExtent,
        );
    }

    #[test]
    fn broken_input_renders_without_panicking() {
        let camera = top_camera(1.0);
        let mesh = TriMesh::new_unchecked(
            vec![
                DVec3::ZERO,
                DVec3::X,
                DVec3::new(f64::NAN, 0.0, 0.0),
                DVec3::Y,
            ],
            // Out-of-range index, non-finite corner, degenerate, and one good triangle.
            vec![[0, 1, 9], [0, 1, 2], [0, 0, 1], [0, 1, 3]],
        );
        let rgb = render_mesh(&mesh, &camera, 40, 40, &plain());
        // Only the good triangle (a quarter of the image's upper right quadrant's half).
        let count = covered(&rgb, plain().background);
        assert!((count as f64 - 200.0).abs() < 25.0, "{count}");
        assert!(render_mesh(&mesh, &camera, 0, 40, &plain()).is_empty());
    }

    fn strip_frames(meshes: &[TriMesh]) -> Vec<(String, &TriMesh)> {
        meshes
            .iter()
            .enumerate()
            .map(|(k, m)| (format!("step {}, t = {:.2}", 50 * k, 0.5 * k as f64), m))
            .collect()
    }

    #[test]
    fn strip_lays_out_captioned_panels() {
        let meshes: Vec<TriMesh> = (0..5)
            .map(|k| icosphere(DVec3::new(0.5 * f64::from(k), 0.0, 0.0), 0.3, 3))
            .collect();
        let frames = strip_frames(&meshes);
        let refs: Vec<&TriMesh> = meshes.iter().collect();
        let camera = Camera::fit(&refs, &View::default(), &Fit::default()).expect("fit");
        let style = RenderStyle::default();
        let (rgb, width, height) =
            compose_strip(&frames, &camera, (120, 100), 3, &style).expect("strip");
        let layout = StripLayout::new(5, (120, 100), 3).expect("layout");
        assert_eq!((width, height), (layout.width, layout.height));
        assert_eq!(
            (width, height),
            (3 * 128 + 8, 2 * (100 + layout.caption_height + 8) + 8)
        );
        let region = |x0: u32, y0: u32, w: u32, h: u32| {
            let mut count = 0;
            for y in y0..y0 + h {
                for x in x0..x0 + w {
                    count += usize::from(pixel(&rgb, width, x, y) != style.background);
                }
            }
            count
        };
        for k in 0..6 {
            let (x0, y0) = layout.origin(k);
            let surface = region(x0, y0, 120, 100);
            let caption = region(x0, y0 + 100, 120, layout.caption_height);
            if k < 5 {
                assert!(surface > 100, "panel {k}: {surface} surface pixels");
                assert!(caption > 20, "panel {k}: {caption} caption pixels");
            } else {
                assert_eq!(surface + caption, 0, "the sixth cell stays empty");
            }
        }
        // The PNG decodes to the same image.
        let png_bytes = render_strip(&frames, &camera, (120, 100), 3, &style).expect("png");
        let decoder = png::Decoder::new(std::io::Cursor::new(png_bytes));
        let mut reader = decoder.read_info().expect("png header");
        let mut decoded = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut decoded).expect("png frame");
        assert_eq!((info.width, info.height), (width, height));
        assert_eq!(&decoded[..info.buffer_size()], &rgb[..]);
    }

    #[test]
    fn strip_refuses_bad_layouts() {
        let meshes = vec![icosphere(DVec3::ZERO, 1.0, 2)];
        let frames = strip_frames(&meshes);
        let camera = top_camera(1.0);
        let style = RenderStyle::default();
        assert!(render_strip(&[], &camera, (50, 50), 2, &style).is_err());
        assert!(render_strip(&frames, &camera, (50, 50), 0, &style).is_err());
        assert!(render_strip(&frames, &camera, (0, 50), 2, &style).is_err());
        assert!(render_strip(&frames, &camera, (1 << 16, 1 << 16), 2, &style).is_err());
    }

    #[test]
    fn output_is_deterministic() {
        let meshes: Vec<TriMesh> = (0..3)
            .map(|k| icosphere(DVec3::new(0.3 * f64::from(k), 0.0, 0.0), 0.4, 5))
            .collect();
        let refs: Vec<&TriMesh> = meshes.iter().collect();
        let camera = Camera::fit(&refs, &View::default(), &Fit::default()).expect("fit");
        let style = RenderStyle {
            shading: Shading::Smooth,
            ..RenderStyle::default()
        };
        let a = render_mesh(&meshes[0], &camera, 90, 70, &style);
        let b = render_mesh(&meshes[0], &camera, 90, 70, &style);
        assert_eq!(a, b);
        let frames = strip_frames(&meshes);
        let first = render_strip(&frames, &camera, (80, 80), 2, &style).expect("strip");
        let second = render_strip(&frames, &camera, (80, 80), 2, &style).expect("strip");
        assert_eq!(first, second);
    }
}
