//! A uniform hash grid over points and pole axes: which items lie near a point, without
//! visiting every pole of a large truss. Queries return a superset (callers measure the
//! exact distance); an item is listed once.

use std::collections::HashMap;

use nalgebra::Point3;

use crate::world::Pole;

/// Items (indices) filed by the grid cells of points on them.
#[derive(Clone, Debug)]
pub struct Grid {
    cell: f64,
    cells: HashMap<[i64; 3], Vec<u32>>,
    /// The largest distance from a filed item point to the item itself that the filing leaves
    /// unrepresented (half the sampling step along a pole axis; 0 for points).
    slack: f64,
}

impl Grid {
    fn key(&self, p: &Point3<f64>) -> [i64; 3] {
        [p.x, p.y, p.z].map(|c| (c / self.cell).floor() as i64)
    }

    /// `points[i]` filed as item `i`.
    pub fn of_points(points: &[Point3<f64>], cell: f64) -> Grid {
        let mut g = Grid {
            cell,
            cells: HashMap::new(),
            slack: 0.0,
        };
        for (i, p) in points.iter().enumerate() {
            let k = g.key(p);
            g.cells.entry(k).or_default().push(i as u32);
        }
        g
    }

    /// The axis of every pole filed as item `i`, sampled every half cell.
    pub fn of_poles(poles: &[Pole], cell: f64) -> Grid {
        let step = cell / 2.0;
        let mut g = Grid {
            cell,
            cells: HashMap::new(),
            slack: step / 2.0,
        };
        for (i, pole) in poles.iter().enumerate() {
            let n = (pole.length / step).ceil().max(1.0) as usize;
            for k in 0..=n {
                let p = pole.point(pole.length * k as f64 / n as f64);
                let key = g.key(&p);
                let items = g.cells.entry(key).or_default();
                if items.last() != Some(&(i as u32)) {
                    items.push(i as u32);
                }
            }
        }
        g
    }

    /// Every item with a point within `radius` of `p` (and possibly others), ascending.
    pub fn near(&self, p: &Point3<f64>, radius: f64) -> Vec<u32> {
        let r = radius + self.slack;
        let lo = self.key(&(p - nalgebra::Vector3::repeat(r)));
        let hi = self.key(&(p + nalgebra::Vector3::repeat(r)));
        let mut out = Vec::new();
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    if let Some(items) = self.cells.get(&[x, y, z]) {
                        out.extend_from_slice(items);
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::segment::segment_distance;
    use rand::{Rng, SeedableRng};

    /// Against brute force: every pole whose axis passes within the radius is listed.
    #[test]
    fn near_lists_every_pole_within_the_radius() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let world = crate::world::World::load("paper-6d").unwrap();
        let grid = Grid::of_poles(&world.poles, 0.4);
        for _ in 0..2000 {
            let p = Point3::new(
                rng.gen_range(-1.0..3.0),
                rng.gen_range(-1.0..3.0),
                rng.gen_range(-0.5..3.5),
            );
            let r = rng.gen_range(0.0..0.6);
            let listed = grid.near(&p, r);
            for (i, pole) in world.poles.iter().enumerate() {
                if segment_distance(&p, &p, &pole.p0, &pole.end()) <= r {
                    assert!(listed.contains(&(i as u32)), "pole {} at {p}", pole.id);
                }
            }
        }
    }

    #[test]
    fn near_lists_every_point_within_the_radius() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let points: Vec<Point3<f64>> = (0..500)
            .map(|_| Point3::new(rng.r#gen::<f64>(), rng.r#gen::<f64>(), rng.r#gen::<f64>()) * 4.0)
            .collect();
        let grid = Grid::of_points(&points, 0.3);
        for _ in 0..500 {
            let p = Point3::new(rng.r#gen::<f64>(), rng.r#gen::<f64>(), rng.r#gen::<f64>()) * 4.0;
            let r = rng.gen_range(0.0..1.0);
            let listed = grid.near(&p, r);
            for (i, q) in points.iter().enumerate() {
                if (q - p).norm() <= r {
                    assert!(listed.contains(&(i as u32)));
                }
            }
        }
    }
}
