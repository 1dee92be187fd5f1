//! A closed component that is convex, as half-spaces, and the clipping of face polygons
//! against it for the union of solids (docs/method.md (M17), [`super::solid_union`]): a
//! component whose vertices all lie behind every face plane is a convex solid (the
//! intersection R of its faces' half-spaces), one whose vertices all lie in front of every face
//! plane a convex container (its solid is the outside of R). A face is cut by R's planes in
//! turn (Sutherland and Hodgman), giving its part inside R as one convex polygon and its part
//! outside as convex pieces, fanned into triangles for [`super::solid_integral`].

use glam::{DAffine3, DVec3};

use super::topology::COPLANAR_DOT;

/// Points within this (units of h) of a plane lie on it.
pub(super) const ON_PLANE: f64 = 1e-9;
/// A component is convex when its vertices lie within this (units of h) on the inner side of
/// every face plane: rounding of a mesh file's coordinates, far below any feature.
const CONVEX: f64 = 1e-6;
/// Components with more distinct face planes than this are summed, not clipped (the clipping
/// cost grows with the planes, and a finely tessellated curved solid is rarely convex).
const MAX_PLANES: usize = 256;

/// A convex polygon, counter-clockwise seen from the side its face's normal points to.
pub(super) type Polygon = Vec<DVec3>;

/// A closed component of a wall's solid that is convex: R, the intersection of the half-spaces
/// a . x <= b (a a unit normal pointing out of R), is the solid, or for a container the
/// outside of the solid.
#[derive(Clone, Debug)]
pub struct ConvexPart {
    pub(super) planes: Vec<(DVec3, f64)>,
    pub(super) container: bool,
    /// R's bounds.
    pub(super) lo: DVec3,
    pub(super) hi: DVec3,
}

impl ConvexPart {
    /// The convex part bounded by the closed `triangles` (normals out of the solid), or `None`
    /// when they bound neither a convex solid nor a convex container.
    pub(super) fn of(triangles: &[[DVec3; 3]], h: f64) -> Option<ConvexPart> {
        let mut planes: Vec<(DVec3, f64)> = Vec::new();
        for tri in triangles {
            let n = normal(tri);
            let b = n.dot(tri[0]);
            let known = planes
                .iter()
                .any(|&(m, c)| m.dot(n) > COPLANAR_DOT && (c - b).abs() <= ON_PLANE * h);
            if n != DVec3::ZERO && !known {
                if planes.len() == MAX_PLANES {
                    return None;
                }
                planes.push((n, b));
            }
        }
        let corners = || triangles.iter().flatten();
        let behind = |sign: f64| {
            planes
                .iter()
                .all(|&(n, b)| corners().all(|&v| sign * (n.dot(v) - b) <= CONVEX * h))
        };
        let container = if behind(1.0) {
            false
        } else if behind(-1.0) {
            // the normals point into R: turn its half-spaces round
            planes.iter_mut().for_each(|p| *p = (-p.0, -p.1));
            true
        } else {
            return None;
        };
        let (lo, hi) = corners().fold((DVec3::MAX, DVec3::MIN), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
        Some(ConvexPart {
            planes,
            container,
            lo,
            hi,
        })
    }

    /// The part seen from another frame: `to` maps this part's frame into it.
    pub(super) fn moved(&self, to: &DAffine3) -> ConvexPart {
        let planes = self
            .planes
            .iter()
            .map(|&(a, b)| {
                let a = to.matrix3 * a;
                (a, b + a.dot(to.translation))
            })
            .collect();
        let (lo, hi) = moved_bounds(self.lo, self.hi, to);
        ConvexPart {
            planes,
            container: self.container,
            lo,
            hi,
        }
    }

    /// Splits `poly`, a piece of a face with unit normal `n`, into the parts this solid covers
    /// (pushed to `covered`) and the rest (pushed to `rest`); `first`: the solid comes before
    /// the face's own, and covers it where it lies on one of the solid's faces.
    fn split(
        &self,
        poly: Polygon,
        n: DVec3,
        first: bool,
        tol: f64,
        covered: &mut Vec<Polygon>,
        rest: &mut Vec<Polygon>,
    ) {
        let (inside_r, outside_r) = if self.container {
            (rest, covered)
        } else {
            (covered, rest)
        };
        let (lo, hi) = bounds(&poly);
        if hi.cmplt(self.lo - tol).any() || lo.cmpgt(self.hi + tol).any() {
            outside_r.push(poly);
            return;
        }
        // piece k lies inside planes 1 .. k-1 and outside plane k; what is inside all is in R
        let mut inner = poly;
        for &(a, b) in &self.planes {
            inner = match cut(inner, a, b, tol) {
                Cut::Inside(p) => p,
                Cut::Outside(p) => return push_piece(outside_r, p, tol),
                Cut::Both(i, o) => {
                    push_piece(outside_r, o, tol);
                    i
                }
                Cut::OnPlane(p) => {
                    // y + eps n is inside plane k when n points against a, unless the solid
                    // comes first and covers the face whatever the orientation
                    let inside = if first {
                        !self.container
                    } else {
                        a.dot(n) < 0.0
                    };
                    if !inside {
                        return push_piece(outside_r, p, tol);
                    }
                    p
                }
            };
        }
        push_piece(inside_r, inner, tol);
    }
}

/// Polygon `poly` against the plane a . x = b.
enum Cut {
    /// Wholly on the side a . x <= b.
    Inside(Polygon),
    /// Wholly on the side a . x >= b.
    Outside(Polygon),
    /// Its parts on either side.
    Both(Polygon, Polygon),
    /// In the plane (every corner within the tolerance).
    OnPlane(Polygon),
}

/// Sutherland-Hodgman against one plane, keeping both sides; corners within `tol` of the
/// plane lie on it.
fn cut(poly: Polygon, a: DVec3, b: f64, tol: f64) -> Cut {
    let d: Vec<f64> = poly
        .iter()
        .map(|&v| {
            let s = a.dot(v) - b;
            if s.abs() <= tol {
                0.0
            } else {
                s
            }
        })
        .collect();
    if d.iter().all(|&s| s == 0.0) {
        return Cut::OnPlane(poly);
    }
    if d.iter().all(|&s| s <= 0.0) {
        return Cut::Inside(poly);
    }
    if d.iter().all(|&s| s >= 0.0) {
        return Cut::Outside(poly);
    }
    let (mut inner, mut outer) = (Vec::new(), Vec::new());
    for i in 0..poly.len() {
        let j = (i + 1) % poly.len();
        let (vi, di, dj) = (poly[i], d[i], d[j]);
        if di <= 0.0 {
            inner.push(vi);
        }
        if di >= 0.0 {
            outer.push(vi);
        }
        if di * dj < 0.0 {
            let x = vi + (poly[j] - vi) * (di / (di - dj));
            inner.push(x);
            outer.push(x);
        }
    }
    Cut::Both(inner, outer)
}

/// Keeps `poly` unless it is a sliver narrower than `tol` (a cut through a corner).
fn push_piece(to: &mut Vec<Polygon>, poly: Polygon, tol: f64) {
    if !is_sliver(&poly, tol) {
        to.push(poly);
    }
}

/// Narrower than `tol`: twice the area over the longest edge (a triangle's height).
fn is_sliver(poly: &[DVec3], tol: f64) -> bool {
    if poly.len() < 3 {
        return true;
    }
    let area2 = (1..poly.len() - 1)
        .map(|i| (poly[i] - poly[0]).cross(poly[i + 1] - poly[0]))
        .sum::<DVec3>()
        .length();
    let longest = (0..poly.len())
        .map(|i| poly[i].distance(poly[(i + 1) % poly.len()]))
        .fold(0.0, f64::max);
    area2 <= tol * longest
}

pub(super) fn normal(tri: &[DVec3; 3]) -> DVec3 {
    (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize_or_zero()
}

pub(super) fn bounds(points: &[DVec3]) -> (DVec3, DVec3) {
    points
        .iter()
        .fold((DVec3::MAX, DVec3::MIN), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}

/// The bounds of the box [lo, hi] seen through `to`.
pub(super) fn moved_bounds(lo: DVec3, hi: DVec3, to: &DAffine3) -> (DVec3, DVec3) {
    let corners: Vec<DVec3> = (0..8)
        .map(|c| {
            let pick = |bit: i32, l: f64, h: f64| if c & bit == 0 { l } else { h };
            to.transform_point3(DVec3::new(
                pick(1, lo.x, hi.x),
                pick(2, lo.y, hi.y),
                pick(4, lo.z, hi.z),
            ))
        })
        .collect();
    bounds(&corners)
}

/// The parts of `pieces` (of a face with normal `n`) that none of `solids` covers; each solid
/// with whether it comes before the face's own. The parts they cover are pushed to `covered`.
pub(super) fn uncovered<'a>(
    mut pieces: Vec<Polygon>,
    n: DVec3,
    solids: impl IntoIterator<Item = (&'a ConvexPart, bool)>,
    tol: f64,
    covered: &mut Vec<Polygon>,
) -> Vec<Polygon> {
    for (part, first) in solids {
        let mut rest = Vec::new();
        for p in pieces {
            part.split(p, n, first, tol, covered, &mut rest);
        }
        pieces = rest;
    }
    pieces
}

/// The triangles of the convex `pieces`, as fans, turned over if `turn`.
pub(super) fn fan(pieces: &[Polygon], turn: bool, tol: f64, out: &mut Vec<[DVec3; 3]>) {
    for p in pieces {
        for i in 1..p.len() - 1 {
            let tri = if turn {
                [p[0], p[i + 1], p[i]]
            } else {
                [p[0], p[i], p[i + 1]]
            };
            if !is_sliver(&tri, tol) {
                out.push(tri);
            }
        }
    }
}
