//! The point of a triangle nearest to a query point, as barycentric coordinates: what the
//! CVT's surface projection and the tests' brute-force distance oracles share.

use glam::DVec3;

/// Barycentric coordinates of the point of triangle `abc` nearest to `p`, by the Voronoi
/// regions of its corners, edges and face (Ericson, Real-Time Collision Detection, 5.1.5).
/// A degenerate triangle (an edge or a point) falls back to its nearest edge point.
pub fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> [f64; 3] {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let den = d1 - d3;
        if den > 0.0 {
            let v = d1 / den;
            return [1.0 - v, v, 0.0];
        }
        return closest_on_edges(p, a, b, c);
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let den = d2 - d6;
        if den > 0.0 {
            let w = d2 / den;
            return [1.0 - w, 0.0, w];
        }
        return closest_on_edges(p, a, b, c);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let den = (d4 - d3) + (d5 - d6);
        if den > 0.0 {
            let w = (d4 - d3) / den;
            return [0.0, 1.0 - w, w];
        }
        return closest_on_edges(p, a, b, c);
    }
    let den = va + vb + vc;
    if !(den > 0.0 && den.is_finite()) {
        return closest_on_edges(p, a, b, c);
    }
    let v = vb / den;
    let w = vc / den;
    [1.0 - v - w, v, w]
}

/// The nearest point on the three edges (for degenerate triangles).
fn closest_on_edges(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> [f64; 3] {
    let on_segment = |x: DVec3, y: DVec3| -> f64 {
        let e = y - x;
        let l2 = e.length_squared();
        if l2 > 0.0 {
            ((p - x).dot(e) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    let t_ab = on_segment(a, b);
    let t_bc = on_segment(b, c);
    let t_ca = on_segment(c, a);
    let candidates = [
        [1.0 - t_ab, t_ab, 0.0],
        [0.0, 1.0 - t_bc, t_bc],
        [t_ca, 0.0, 1.0 - t_ca],
    ];
    let mut best = candidates[0];
    let mut best_d2 = f64::INFINITY;
    for lam in candidates {
        let d2 = p.distance_squared(a * lam[0] + b * lam[1] + c * lam[2]);
        if d2 < best_d2 {
            best_d2 = d2;
            best = lam;
        }
    }
    best
}
