//! Where a particle may be within reach of a wall's voxels: a conservative bitmap that lets
//! the wall query skip most particles with one lookup.

use glam::Vec3A;

/// A conservative "is any of these points within `radius` of p?" test: `false` means
/// certainly not. A bitmap over cells of size `radius / 2`: a cell is set when one of the
/// 5 x 5 x 5 cells around it holds a point, since any point within `radius` of p lies in those
/// cells around p's. Lets the wall query skip the many particles far from every voxel with one
/// lookup (it still says yes up to about 1.5 `radius` from a point along each axis).
#[derive(Clone, Debug)]
pub struct ReachMap {
    origin: Vec3A,
    inv: f32,
    dims: [u32; 3],
    /// One bit per cell (a byte per cell was 4 bytes per particle of the 1M bench).
    near: Vec<u64>,
}

impl ReachMap {
    pub fn new(points: impl Iterator<Item = Vec3A> + Clone, radius: f32) -> Self {
        // cells a hair larger than half the radius, so that rounding cannot put a point within
        // the radius three cells away
        let cell = 0.5 * radius * (1.0 + 1e-4);
        let (lo, hi) = points.clone().fold(
            (Vec3A::splat(f32::MAX), Vec3A::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(p), hi.max(p)),
        );
        if lo.x > hi.x {
            return Self {
                origin: Vec3A::ZERO,
                inv: 0.0,
                dims: [0; 3],
                near: Vec::new(),
            };
        }
        // three cells of margin on every side: the 5 x 5 x 5 cells around any point's cell
        // (rounding included) lie inside
        let origin = lo - Vec3A::splat(3.0 * cell);
        let extent = ((hi - origin) / cell).floor();
        let dims = [
            extent.x as u32 + 4,
            extent.y as u32 + 4,
            extent.z as u32 + 4,
        ];
        let mut map = Self {
            origin,
            inv: 1.0 / cell,
            dims,
            near: vec![0; (dims[0] as usize * dims[1] as usize * dims[2] as usize).div_ceil(64)],
        };
        for p in points {
            let [x, y, z] = map.cell_of(p).expect("inside its own bounds");
            for z in z - 2..=z + 2 {
                for y in y - 2..=y + 2 {
                    for x in x - 2..=x + 2 {
                        let c = map.index([x, y, z]);
                        map.near[c / 64] |= 1 << (c % 64);
                    }
                }
            }
        }
        map
    }

    fn cell_of(&self, p: Vec3A) -> Option<[u32; 3]> {
        let q = ((p - self.origin) * self.inv).floor();
        let inside = q.cmpge(Vec3A::ZERO).all()
            && q.x < self.dims[0] as f32
            && q.y < self.dims[1] as f32
            && q.z < self.dims[2] as f32;
        inside.then(|| [q.x as u32, q.y as u32, q.z as u32])
    }

    fn index(&self, [x, y, z]: [u32; 3]) -> usize {
        (x + self.dims[0] * (y + self.dims[1] * z)) as usize
    }

    /// False when no point is within the radius of `p`.
    #[inline]
    pub fn may_reach(&self, p: Vec3A) -> bool {
        self.cell_of(p).is_some_and(|c| {
            let c = self.index(c);
            self.near[c / 64] & (1 << (c % 64)) != 0
        })
    }

    /// Heap bytes of the bitmap.
    pub fn heap_bytes(&self) -> usize {
        self.near.capacity() * std::mem::size_of::<u64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// `may_reach` is false only where an O(n) scan finds no point within the radius, and
    /// false for most far points.
    #[test]
    fn reach_map_never_misses_a_point_within_its_radius() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let mut u = || rng.random::<f32>();
        let pts: Vec<Vec3A> = (0..300).map(|_| Vec3A::new(u(), u(), 0.0)).collect();
        let radius = 0.05;
        let map = ReachMap::new(pts.iter().copied(), radius);
        let mut far_skipped = 0;
        for _ in 0..20_000 {
            let p = Vec3A::new(u(), u(), u() * 0.3) * 1.4 - Vec3A::splat(0.2);
            let nearest = pts.iter().map(|q| q.distance(p)).fold(f32::MAX, f32::min);
            if nearest <= radius {
                assert!(map.may_reach(p), "{p} is {nearest} from a point");
            } else if nearest > 1.6 * radius * 3f32.sqrt() {
                far_skipped += usize::from(!map.may_reach(p));
                assert!(!map.may_reach(p), "{p} is {nearest} from every point");
            }
        }
        assert!(far_skipped > 1000, "{far_skipped}");
    }
}
