//! The RF kernel of one localized tag (paper §IV-B):
//! `m(p) = −exp(−‖p − p_tag‖² / d_s) / sqrt(π d_s)` for `‖p − p_tag‖ ≤ d_l`, else 0, with `d_s`,
//! `d_l` the shortest and longest side of the tagged item's box, in metres (distances in metres,
//! squared distances in m², as the paper writes it). The paper's `‖·‖² ≤ d_l` mask is read as the
//! sphere of radius `d_l` (its text: "masked with a sphere whose radius is equal to the longest
//! dimension").

use crate::catalog::BoxDims;
use crate::geometry::PointWorld;
use crate::grid::Grid;

/// Which RF kernel turns a localized tag into the RF term `R` of `U = C + R`.
///
/// Serialized as `"occupancy"` or `"paper"`.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum RfKernelModel {
    /// The default: the probability `K_i(p) ∈ [0, 1]` that tagged item `i` occupies the world
    /// point `p` (see [`super::OccupancyKernel`]); several tags combine as the probability that
    /// some tagged item occupies `p`, `R = −(1 − Π_i (1 − K_i))` ∈ [−1, 0]; a tagged target
    /// gives `P ∝ K_target`.
    #[default]
    Occupancy,
    /// The paper's literal formula ([`RfKernel`]): `R = Σ m_i`, `P ∝ max(0, −m_target)` for a
    /// tagged target. Kept for ablation: with metres it is dimensionally inconsistent (a width
    /// of `sqrt(d_s)` = 14–26 cm, a peak 2–4× the visual term).
    Paper,
}

impl RfKernelModel {
    /// Every model, the default first.
    pub const ALL: [RfKernelModel; 2] = [RfKernelModel::Occupancy, RfKernelModel::Paper];

    /// The model's name, as serialized and as accepted by [`std::str::FromStr`].
    pub fn name(self) -> &'static str {
        match self {
            RfKernelModel::Occupancy => "occupancy",
            RfKernelModel::Paper => "paper",
        }
    }
}

impl std::fmt::Display for RfKernelModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not an [`RfKernelModel`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown RF kernel model {value:?} (known: occupancy, paper)")]
pub struct UnknownRfKernelModel {
    /// The name given.
    pub value: String,
}

impl std::str::FromStr for RfKernelModel {
    type Err = UnknownRfKernelModel;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownRfKernelModel { value: s.into() })
    }
}

/// The negative kernel of a tagged item around its tag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RfKernel {
    /// The tag position, world frame, metres.
    pub tag: PointWorld,
    /// Shortest box side `d_s`, metres.
    pub d_s: f64,
    /// Longest box side `d_l` (the mask radius), metres.
    pub d_l: f64,
}

impl RfKernel {
    /// The kernel of an item with box `dims` whose tag is at `tag`.
    pub fn new(tag: PointWorld, dims: &BoxDims) -> Self {
        Self {
            tag,
            d_s: dims.shortest(),
            d_l: dims.longest(),
        }
    }

    /// `m(p)` at a world point (≤ 0).
    pub fn value_at(&self, p: &PointWorld) -> f64 {
        let r2 = (p - self.tag).norm_squared();
        if r2.sqrt() > self.d_l {
            0.0
        } else {
            -(-r2 / self.d_s).exp() / (std::f64::consts::PI * self.d_s).sqrt()
        }
    }

    /// Adds `scale · m` at every voxel centre of `grid` within the mask sphere.
    pub fn add_to(&self, grid: &mut Grid<f32>, scale: f64) {
        let spec = *grid.spec();
        let res = spec.resolution();
        let min = spec.min();
        let shape = spec.shape();
        let range = |a: usize| {
            let lo = ((self.tag[a] - self.d_l - min[a]) / res - 0.5)
                .floor()
                .max(0.0) as usize;
            let hi = ((self.tag[a] + self.d_l - min[a]) / res - 0.5)
                .ceil()
                .max(-1.0);
            let hi = (hi as i64 + 1).clamp(0, shape[a] as i64) as usize;
            lo.min(hi)..hi
        };
        let (rx, ry, rz) = (range(0), range(1), range(2));
        let data = grid.as_mut_slice();
        for ix in rx {
            for iy in ry.clone() {
                for iz in rz.clone() {
                    let v = crate::grid::VoxelIndex { ix, iy, iz };
                    let m = self.value_at(&spec.centre(v));
                    if m != 0.0 {
                        data[spec.flat(v)] += (scale * m) as f32;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::GridSpec;
    use nalgebra::Point3;

    #[test]
    fn model_names_round_trip_and_the_default_is_occupancy() {
        assert_eq!(RfKernelModel::default(), RfKernelModel::Occupancy);
        for m in RfKernelModel::ALL {
            assert_eq!(m.name().parse::<RfKernelModel>(), Ok(m));
            assert_eq!(
                serde_json::to_string(&m).unwrap(),
                format!("\"{}\"", m.name())
            );
            assert_eq!(
                serde_json::from_str::<RfKernelModel>(&format!("\"{m}\"")).unwrap(),
                m
            );
        }
        let err = "gaussian".parse::<RfKernelModel>().unwrap_err().to_string();
        assert!(
            err.contains("gaussian") && err.contains("occupancy") && err.contains("paper"),
            "{err}"
        );
    }

    #[test]
    fn values_match_hand_computation() {
        // d_s = 0.05, d_l = 0.2: at the tag −1/sqrt(0.05π) = −2.5231; at 0.1 m
        // −exp(−0.01/0.05)/sqrt(0.05π) = −0.81873 · 2.5231 = −2.0658; beyond 0.2 m zero.
        let k = RfKernel::new(Point3::origin(), &BoxDims::new([0.2, 0.05, 0.1]).unwrap());
        assert!((k.value_at(&Point3::origin()) + 2.523_133).abs() < 1e-5);
        assert!((k.value_at(&Point3::new(0.1, 0.0, 0.0)) + 2.065_773).abs() < 1e-5);
        assert!(
            (k.value_at(&Point3::new(0.0, 0.2, 0.0)) + 2.523_133 * (-0.8f64).exp()).abs() < 1e-5
        );
        assert_eq!(k.value_at(&Point3::new(0.0, 0.0, 0.2001)), 0.0);
    }

    #[test]
    fn add_to_covers_exactly_the_sphere() {
        let spec = GridSpec::from_bounds([-0.5; 3], [0.5; 3], 0.05).unwrap();
        let mut g = Grid::filled(spec, 0.0f32);
        let k = RfKernel::new(
            Point3::new(0.012, -0.031, 0.2),
            &BoxDims::new([0.1, 0.04, 0.15]).unwrap(),
        );
        k.add_to(&mut g, 1.0);
        for v in spec.voxels() {
            let want = k.value_at(&spec.centre(v)) as f32;
            assert_eq!(*g.get(v), want, "{v:?}");
        }
    }
}
