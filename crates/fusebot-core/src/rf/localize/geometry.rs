//! The shape of the set of antenna positions a tag was read from: one point, one line, one
//! plane (the usual wrist scan) or a volume. It decides whether a tag can be localized at all
//! and where the mirror ambiguity lies.

use crate::geometry::PointWorld;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// How the antenna positions are spread, judged by their RMS spread along the principal axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Every read comes from (nearly) the same place: the tag can be anywhere on a sphere.
    OnePoint,
    /// The antenna moved along one line: the tag can be anywhere on a circle around it.
    OneLine,
    /// The antenna moved in one plane: two positions, mirror images across the plane.
    Plane,
    /// The antenna positions span a volume: no ambiguity from geometry alone.
    Volume,
}

/// The principal axes of a set of antenna positions (world frame, metres).
#[derive(Debug, Clone, PartialEq)]
pub struct AntennaGeometry {
    /// Mean antenna position, world frame, metres.
    pub centroid: PointWorld,
    /// Unit principal axes (world frame) as columns, by decreasing spread; the third column is
    /// the normal of the best-fit plane.
    pub axes: Matrix3<f64>,
    /// RMS spread of the positions along each axis, metres, decreasing.
    pub spread_m: [f64; 3],
}

impl AntennaGeometry {
    /// The principal axes of `antennas_world`; `None` when the list is empty or holds a
    /// non-finite coordinate.
    pub fn of(antennas_world: &[PointWorld]) -> Option<Self> {
        if antennas_world.is_empty()
            || antennas_world
                .iter()
                .any(|a| !a.coords.iter().all(|c| c.is_finite()))
        {
            return None;
        }
        let n = antennas_world.len() as f64;
        let centroid = PointWorld::from(
            antennas_world
                .iter()
                .fold(Vector3::zeros(), |s, a| s + a.coords)
                / n,
        );
        let scatter = antennas_world.iter().fold(Matrix3::zeros(), |s, a| {
            let d = a - centroid;
            s + d * d.transpose()
        }) / n;
        let eig = SymmetricEigen::new(scatter);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
        let mut axes = Matrix3::zeros();
        let mut spread_m = [0.0; 3];
        for (k, &i) in order.iter().enumerate() {
            axes.set_column(k, &eig.eigenvectors.column(i));
            spread_m[k] = eig.eigenvalues[i].max(0.0).sqrt();
        }
        // Keep the frame right-handed so that the plane normal is well defined.
        if axes.determinant() < 0.0 {
            let c = -axes.column(2);
            axes.set_column(2, &c);
        }
        Some(Self {
            centroid,
            axes,
            spread_m,
        })
    }

    /// The shape, with `min_spread_m` the RMS spread below which an axis counts as flat.
    pub fn shape(&self, min_spread_m: f64) -> Shape {
        let [a, b, c] = self.spread_m;
        if a < min_spread_m {
            Shape::OnePoint
        } else if b < min_spread_m {
            Shape::OneLine
        } else if c < min_spread_m {
            Shape::Plane
        } else {
            Shape::Volume
        }
    }

    /// The unit normal of the best-fit plane, world frame.
    pub fn normal(&self) -> Vector3<f64> {
        self.axes.column(2).into_owned()
    }

    /// `p` reflected across the best-fit plane of the antennas.
    pub fn mirror(&self, p: &PointWorld) -> PointWorld {
        let n = self.normal();
        p - 2.0 * (p - self.centroid).dot(&n) * n
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn classifies_point_line_plane_volume() {
        let one = vec![Point3::new(0.1, 0.2, 0.35); 10];
        let line: Vec<_> = (0..10)
            .map(|i| Point3::new(0.05 * i as f64, 0.0, 0.35))
            .collect();
        let plane: Vec<_> = (0..25)
            .map(|i| Point3::new(0.05 * (i % 5) as f64, 0.05 * (i / 5) as f64, 0.35))
            .collect();
        let mut volume = plane.clone();
        volume.extend(plane.iter().map(|p| p + Vector3::new(0.0, 0.0, 0.2)));
        let shape = |p: &[PointWorld]| AntennaGeometry::of(p).unwrap().shape(0.01);
        assert_eq!(shape(&one), Shape::OnePoint);
        assert_eq!(shape(&line), Shape::OneLine);
        assert_eq!(shape(&plane), Shape::Plane);
        assert_eq!(shape(&volume), Shape::Volume);
        assert!(AntennaGeometry::of(&[]).is_none());
        assert!(AntennaGeometry::of(&[Point3::new(f64::NAN, 0.0, 0.0)]).is_none());
    }

    #[test]
    fn mirror_reflects_across_the_scan_plane() {
        let plane: Vec<_> = (0..25)
            .map(|i| Point3::new(0.05 * (i % 5) as f64, 0.05 * (i / 5) as f64, 0.35))
            .collect();
        let g = AntennaGeometry::of(&plane).unwrap();
        let m = g.mirror(&Point3::new(0.3, -0.1, 0.05));
        assert!((m - Point3::new(0.3, -0.1, 0.65)).norm() < 1e-12, "{m}");
    }
}
