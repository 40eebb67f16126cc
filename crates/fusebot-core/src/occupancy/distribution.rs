//! The 3D occupancy distribution of the target.

use super::convolution::{self, Method};
use super::occupancy_kernel::OccupancyKernel;
use super::rf_kernel::{RfKernel, RfKernelModel};
use super::target_fit::{TargetKernelModel, fit_counts};
use super::target_kernel::target_kernel;
use crate::catalog::{Catalog, Epc};
use crate::grid::{Grid, VoxelIndex};
use crate::io::TargetSpec;
use crate::rf::TagEstimate;

/// A probability distribution over the workspace voxels: non-negative, summing to 1, and 0 at
/// every voxel whose centre is below the table (z < 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    grid: Grid<f32>,
}

/// Why no distribution could be formed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DistributionError {
    /// Every voxel has zero weight: nothing is unobserved, or the RF kernels cancel all
    /// uncertainty, so the target has no candidate location in the workspace.
    #[error("no candidate voxel for the target: every voxel has zero weight ({0})")]
    NoCandidates(String),
    /// The target kernel for this target size and grid resolution would not fit the kernel
    /// byte budget ([`super::MAX_KERNEL_BYTES`]).
    #[error(
        "the target kernel for dims_m {dims:?} at resolution {resolution} m is too large: {source}"
    )]
    TargetKernelTooLarge {
        /// The target's box sides, metres.
        dims: [f64; 3],
        /// The grid's voxel edge, metres.
        resolution: f64,
        /// The budget check that failed.
        #[source]
        source: super::KernelTooLarge,
    },
}

impl Distribution {
    /// Normalizes non-negative weights; negative and non-finite weights count as 0, as do
    /// voxels below the table.
    pub fn from_weights(mut weights: Grid<f32>) -> Result<Self, DistributionError> {
        let spec = *weights.spec();
        let nz = spec.shape()[2];
        let below: Vec<bool> = (0..nz).map(|iz| spec.layer_below_table(iz)).collect();
        let data = weights.as_mut_slice();
        let mut sum = 0f64;
        for (i, w) in data.iter_mut().enumerate() {
            if !(w.is_finite() && *w > 0.0) || below[i % nz] {
                *w = 0.0;
            }
            sum += *w as f64;
        }
        if sum <= 0.0 || !sum.is_finite() {
            return Err(DistributionError::NoCandidates(
                "the weights sum to zero".into(),
            ));
        }
        let inv = 1.0 / sum;
        for w in data.iter_mut() {
            *w = (*w as f64 * inv) as f32;
        }
        Ok(Self { grid: weights })
    }

    /// The probabilities on the grid.
    pub fn grid(&self) -> &Grid<f32> {
        &self.grid
    }

    /// The probability of one voxel.
    pub fn probability(&self, v: VoxelIndex) -> f32 {
        *self.grid.get(v)
    }

    /// The most probable voxel and its probability (the first in C order on ties).
    pub fn argmax(&self) -> (VoxelIndex, f32) {
        let (i, p) = self.grid.as_slice().iter().enumerate().fold(
            (0, f32::NEG_INFINITY),
            |best, (i, &p)| {
                if p > best.1 { (i, p) } else { best }
            },
        );
        (self.grid.spec().unflat(i), p)
    }

    /// The distribution as a grid, consuming it.
    pub fn into_grid(self) -> Grid<f32> {
        self.grid
    }
}

/// Which case of the paper's mapping ran.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DistributionMode {
    /// An untagged (or unlocalized) target: `P ∝ max(0, (C + R) ⊛ k)`, with
    /// `R = −(1 − Π_i (1 − K_i))` ([`RfKernelModel::Occupancy`]) or `R = Σ m_i`
    /// ([`RfKernelModel::Paper`]).
    Untagged,
    /// The target's own tag was localized: `P ∝ K_target` ([`RfKernelModel::Occupancy`]) or
    /// `P ∝ max(0, −m_target)` ([`RfKernelModel::Paper`]), visual uncertainty ignored.
    TaggedTarget(Epc),
}

/// A tag that did not contribute a kernel, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SkippedTag {
    /// The tag.
    pub epc: Epc,
    /// Why it was skipped.
    pub reason: String,
}

/// What [`compute_distribution_with`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct DistributionReport {
    /// Untagged or tagged-target case.
    pub mode: DistributionMode,
    /// Tags whose RF kernel went into `U`.
    pub kernels: Vec<Epc>,
    /// Tags that were not used.
    pub skipped: Vec<SkippedTag>,
    /// The convolution used (`None` in the tagged-target case and when the fit kernel ran).
    pub method: Option<Method>,
    /// The RF kernel model used.
    pub rf_kernel: RfKernelModel,
    /// The target kernel that ran (`Paper` also when `Fit` was asked for and the target fitted
    /// nowhere; `None` in the tagged-target case).
    pub target_kernel: Option<TargetKernelModel>,
}

/// The two kernels of the distribution: how a tag's item and how the target's shape enter it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct DistributionModels {
    /// The RF kernel of the tagged items (default [`RfKernelModel::Occupancy`]).
    pub rf_kernel: RfKernelModel,
    /// The target's shape (default [`TargetKernelModel::Paper`]).
    pub target_kernel: TargetKernelModel,
}

impl From<RfKernelModel> for DistributionModels {
    /// The given RF kernel with the default target kernel.
    fn from(rf_kernel: RfKernelModel) -> Self {
        Self {
            rf_kernel,
            ..Self::default()
        }
    }
}

/// Computes the target's occupancy distribution from the visual uncertainty `C` (see
/// [`crate::map::VisibilityMap::uncertainty`]), the localized tags, the catalog of tagged items
/// and the target's description. A tag whose EPC is the target's gives the tagged-target case;
/// a tag missing from the catalog is skipped and reported. Uses the default RF kernel model,
/// [`RfKernelModel::Occupancy`]; see [`compute_distribution_with`].
pub fn compute_distribution(
    uncertainty: &Grid<f32>,
    tags: &[TagEstimate],
    catalog: &Catalog,
    target: &TargetSpec,
) -> Result<(Distribution, DistributionReport), DistributionError> {
    compute_distribution_with(uncertainty, tags, catalog, target, RfKernelModel::default())
}

/// [`compute_distribution`] with chosen kernels. Both RF models sample their kernels at voxel
/// centres (world frame, metres) and touch only the voxels within a kernel's support. With
/// [`RfKernelModel::Occupancy`] each tag's kernel is averaged over its position covariance (when
/// the estimate has one) and a tagged target's box comes from `target.dims`. With
/// [`TargetKernelModel::Fit`] the untagged case is `P ∝ n_fit · max(0, U)` (see
/// [`super::fit_counts`]), falling back to the paper's convolution when the target fits nowhere.
pub fn compute_distribution_with(
    uncertainty: &Grid<f32>,
    tags: &[TagEstimate],
    catalog: &Catalog,
    target: &TargetSpec,
    models: impl Into<DistributionModels>,
) -> Result<(Distribution, DistributionReport), DistributionError> {
    let models = models.into();
    let model = models.rf_kernel;
    let mut skipped = Vec::new();
    if let Some(epc) = &target.epc
        && let Some(tag) = tags.iter().find(|t| &t.epc == epc)
    {
        let mut w = Grid::filled(*uncertainty.spec(), 0f32);
        match model {
            RfKernelModel::Paper => {
                let kernel = RfKernel::new(tag.position, &target.dims);
                kernel.add_to(&mut w, -1.0);
            }
            RfKernelModel::Occupancy => {
                let kernel =
                    OccupancyKernel::new(tag.position, tag.covariance.as_ref(), &target.dims);
                let spec = *w.spec();
                let data = w.as_mut_slice();
                kernel.for_each_voxel(&spec, |i, k| data[i] = k as f32);
            }
        }
        match Distribution::from_weights(w) {
            Ok(d) => {
                let others = tags.iter().filter(|t| &t.epc != epc).map(|t| SkippedTag {
                    epc: t.epc.clone(),
                    reason: "the target is tagged and localized: other tags are not needed".into(),
                });
                let report = DistributionReport {
                    mode: DistributionMode::TaggedTarget(epc.clone()),
                    kernels: Vec::new(),
                    skipped: others.collect(),
                    method: None,
                    rf_kernel: model,
                    target_kernel: None,
                };
                return Ok((d, report));
            }
            Err(_) => skipped.push(SkippedTag {
                epc: epc.clone(),
                reason:
                    "the target's tag is too far outside the workspace; using the untagged case"
                        .into(),
            }),
        }
    }
    let mut u = uncertainty.clone();
    let mut kernels = Vec::new();
    // Occupancy model: the probability that no tagged item occupies each voxel.
    let mut miss: Option<Grid<f32>> = None;
    for tag in tags {
        if target.epc.as_ref() == Some(&tag.epc) {
            continue;
        }
        match catalog.get(&tag.epc) {
            Some(item) => {
                match model {
                    RfKernelModel::Paper => {
                        RfKernel::new(tag.position, &item.dims).add_to(&mut u, 1.0)
                    }
                    RfKernelModel::Occupancy => {
                        OccupancyKernel::new(tag.position, tag.covariance.as_ref(), &item.dims)
                            .multiply_miss(
                                miss.get_or_insert_with(|| Grid::filled(*u.spec(), 1f32)),
                            )
                    }
                }
                kernels.push(tag.epc.clone());
            }
            None => skipped.push(SkippedTag {
                epc: tag.epc.clone(),
                reason: "not in the catalog: its item's size is unknown".into(),
            }),
        }
    }
    if let Some(miss) = miss {
        // U = C + R, R = −(1 − Π(1 − K_i)) ∈ [−1, 0].
        for (u, m) in u.as_mut_slice().iter_mut().zip(miss.as_slice()) {
            *u -= 1.0 - m;
        }
    }
    let too_large = |e| DistributionError::TargetKernelTooLarge {
        dims: target.dims.sides(),
        resolution: uncertainty.spec().resolution(),
        source: e,
    };
    // The fit model, unless the target fits nowhere or the RF term cancels every place it fits.
    let fitted = match models.target_kernel {
        TargetKernelModel::Fit => {
            let n = fit_counts(uncertainty, &target.dims).map_err(too_large)?;
            let mut w = u.clone();
            for (w, &n) in w.as_mut_slice().iter_mut().zip(n.as_slice()) {
                *w = w.max(0.0) * n as f32;
            }
            w.as_slice().iter().any(|&w| w > 0.0).then_some(w)
        }
        TargetKernelModel::Paper => None,
    };
    let (p, method, used) = match fitted {
        Some(w) => (w, None, TargetKernelModel::Fit),
        None => {
            let k =
                target_kernel(&target.dims, uncertainty.spec().resolution()).map_err(too_large)?;
            let (p, method) = convolution::convolve(&u, &k);
            (p, Some(method), TargetKernelModel::Paper)
        }
    };
    let d = Distribution::from_weights(p).map_err(|_| {
        DistributionError::NoCandidates(format!(
            "{} unobserved voxels, {} RF kernels",
            uncertainty.as_slice().iter().filter(|&&c| c > 0.0).count(),
            kernels.len()
        ))
    })?;
    Ok((
        d,
        DistributionReport {
            mode: DistributionMode::Untagged,
            kernels,
            skipped,
            method,
            rf_kernel: model,
            target_kernel: Some(used),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::{BoxDims, CatalogItem};
    use crate::grid::GridSpec;
    use nalgebra::{Matrix3, Point3};

    fn spec() -> GridSpec {
        GridSpec::from_bounds([-0.45, -0.45, 0.0], [0.45, 0.45, 0.25], 0.025).unwrap()
    }

    /// Unobserved under a "pile" in the middle (x, y in ±0.2 m, z < 0.15 m), observed elsewhere.
    fn uncertainty() -> Grid<f32> {
        let spec = spec();
        let mut c = Grid::filled(spec, 0f32);
        for v in spec.voxels() {
            let p = spec.centre(v);
            if p.x.abs() < 0.2 && p.y.abs() < 0.2 && p.z < 0.15 {
                *c.get_mut(v) = 1.0;
            }
        }
        c
    }

    fn tags_and_catalog(n: usize) -> (Vec<TagEstimate>, Catalog) {
        let mut catalog = Catalog::new();
        let tags = (0..n)
            .map(|i| {
                let epc = Epc(format!("E{i}"));
                catalog.insert(CatalogItem {
                    epc: epc.clone(),
                    dims: BoxDims::new([0.1 + 0.01 * i as f64, 0.06, 0.05]).unwrap(),
                    name: None,
                });
                let a = i as f64 * 1.3;
                TagEstimate {
                    epc,
                    position: Point3::new(0.12 * a.cos(), 0.12 * a.sin(), 0.04 + 0.01 * i as f64),
                    covariance: (i % 2 == 1)
                        .then(|| Matrix3::identity() * (0.01 * i as f64).powi(2)),
                }
            })
            .collect();
        (tags, catalog)
    }

    fn target(epc: Option<&str>) -> TargetSpec {
        TargetSpec {
            dims: BoxDims::new([0.12, 0.08, 0.05]).unwrap(),
            epc: epc.map(|e| Epc(e.into())),
        }
    }

    fn bits(d: &Distribution) -> Vec<u32> {
        d.grid().as_slice().iter().map(|p| p.to_bits()).collect()
    }

    /// The paper model's computation as it was before the occupancy model existed.
    fn paper_reference(
        c: &Grid<f32>,
        tags: &[TagEstimate],
        catalog: &Catalog,
        target: &TargetSpec,
    ) -> Distribution {
        if let Some(epc) = &target.epc
            && let Some(tag) = tags.iter().find(|t| &t.epc == epc)
        {
            let mut w = Grid::filled(*c.spec(), 0f32);
            RfKernel::new(tag.position, &target.dims).add_to(&mut w, -1.0);
            return Distribution::from_weights(w).unwrap();
        }
        let mut u = c.clone();
        for tag in tags {
            if let Some(item) = catalog.get(&tag.epc) {
                RfKernel::new(tag.position, &item.dims).add_to(&mut u, 1.0);
            }
        }
        let k = target_kernel(&target.dims, c.spec().resolution()).unwrap();
        Distribution::from_weights(convolution::convolve(&u, &k).0).unwrap()
    }

    #[test]
    fn the_paper_model_is_the_literal_formula_bit_for_bit() {
        let c = uncertainty();
        let (tags, catalog) = tags_and_catalog(3);
        let (d, report) =
            compute_distribution_with(&c, &tags, &catalog, &target(None), RfKernelModel::Paper)
                .unwrap();
        assert_eq!(report.rf_kernel, RfKernelModel::Paper);
        assert_eq!(report.kernels.len(), 3);
        assert_eq!(
            bits(&d),
            bits(&paper_reference(&c, &tags, &catalog, &target(None)))
        );
        let tagged = target(Some("E1"));
        let (d, report) =
            compute_distribution_with(&c, &tags, &catalog, &tagged, RfKernelModel::Paper).unwrap();
        assert_eq!(
            report.mode,
            DistributionMode::TaggedTarget(Epc("E1".into()))
        );
        assert_eq!(
            bits(&d),
            bits(&paper_reference(&c, &tags, &catalog, &tagged))
        );
    }

    #[test]
    fn the_default_model_is_occupancy() {
        let c = uncertainty();
        let (tags, catalog) = tags_and_catalog(2);
        let (d, report) = compute_distribution(&c, &tags, &catalog, &target(None)).unwrap();
        assert_eq!(report.rf_kernel, RfKernelModel::Occupancy);
        let (e, _) =
            compute_distribution_with(&c, &tags, &catalog, &target(None), RfKernelModel::Occupancy)
                .unwrap();
        assert_eq!(bits(&d), bits(&e));
        let (p, _) =
            compute_distribution_with(&c, &tags, &catalog, &target(None), RfKernelModel::Paper)
                .unwrap();
        assert_ne!(bits(&d), bits(&p));
    }

    #[test]
    fn the_fit_kernel_weighs_only_where_the_target_fits_and_falls_back_when_it_fits_nowhere() {
        let (tags, catalog) = tags_and_catalog(2);
        let fit = DistributionModels {
            target_kernel: TargetKernelModel::Fit,
            ..DistributionModels::default()
        };
        // The pile of `uncertainty()` plus a hidden slab 2.5 cm thick beside it, too thin for
        // a 10 cm cube.
        let cube = TargetSpec {
            dims: BoxDims::new([0.1, 0.1, 0.1]).unwrap(),
            epc: None,
        };
        let mut c = uncertainty();
        let spec = *c.spec();
        for v in spec.voxels() {
            let p = spec.centre(v);
            if p.x > 0.3 && p.z < 0.025 {
                *c.get_mut(v) = 1.0;
            }
        }
        let (d, report) = compute_distribution_with(&c, &tags, &catalog, &cube, fit).unwrap();
        assert_eq!(report.target_kernel, Some(TargetKernelModel::Fit));
        assert_eq!(report.method, None);
        let slab: f32 = spec
            .voxels()
            .filter(|&v| spec.centre(v).x > 0.3)
            .map(|v| d.probability(v))
            .sum();
        assert_eq!(slab, 0.0);
        for (p, &cv) in d.grid().as_slice().iter().zip(c.as_slice()) {
            assert!(cv > 0.0 || *p == 0.0, "weight on an observed voxel");
        }
        // The paper's kernel spreads weight into the slab.
        let (p, report) =
            compute_distribution_with(&c, &tags, &catalog, &cube, RfKernelModel::Occupancy)
                .unwrap();
        assert_eq!(report.target_kernel, Some(TargetKernelModel::Paper));
        let slab: f32 = spec
            .voxels()
            .filter(|&v| spec.centre(v).x > 0.3)
            .map(|v| p.probability(v))
            .sum();
        assert!(slab > 0.0);
        // Only the slab hidden: the target fits nowhere, so the paper's convolution runs.
        let mut thin = Grid::filled(spec, 0f32);
        for v in spec.voxels() {
            let q = spec.centre(v);
            if q.x > 0.3 && q.z < 0.025 {
                *thin.get_mut(v) = 1.0;
            }
        }
        let (d, report) = compute_distribution_with(&thin, &[], &catalog, &cube, fit).unwrap();
        assert_eq!(report.target_kernel, Some(TargetKernelModel::Paper));
        assert!(report.method.is_some());
        assert!(d.grid().as_slice().iter().any(|&p| p > 0.0));
    }

    #[test]
    fn the_occupancy_distribution_is_deterministic() {
        let c = uncertainty();
        let (tags, catalog) = tags_and_catalog(5);
        let run = || {
            let (d, report) = compute_distribution(&c, &tags, &catalog, &target(None)).unwrap();
            (bits(&d), report)
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn two_overlapping_tags_combine_to_at_most_one() {
        let spec = spec();
        let dims = BoxDims::new([0.1, 0.06, 0.05]).unwrap();
        // The tag at a voxel centre: K = 1/2 there.
        let at = Point3::new(0.0125, 0.0125, 0.0625);
        let k = OccupancyKernel::new(at, None, &dims);
        let mut one = Grid::filled(spec, 1f32);
        k.multiply_miss(&mut one);
        let mut two = one.clone();
        k.multiply_miss(&mut two);
        let v = spec.voxel_at(&at).unwrap();
        assert!((1.0 - one.get(v) - 0.5).abs() < 1e-6);
        assert!((1.0 - two.get(v) - 0.75).abs() < 1e-6);
        for (a, b) in one.as_slice().iter().zip(two.as_slice()) {
            let (r1, r2) = (1.0 - a, 1.0 - b);
            assert!((0.0..=1.0).contains(&r2) && r2 >= r1, "{r1} {r2}");
        }
        // Through the distribution: ten tagged items on the same spot never push U below
        // C − 1, so an unobserved voxel keeps U ≥ 0 and the pile keeps some probability.
        let c = Grid::filled(spec, 1f32);
        let mut catalog = Catalog::new();
        let tags: Vec<_> = (0..10)
            .map(|i| {
                let epc = Epc(format!("T{i}"));
                catalog.insert(CatalogItem {
                    epc: epc.clone(),
                    dims,
                    name: None,
                });
                TagEstimate {
                    epc,
                    position: at,
                    covariance: None,
                }
            })
            .collect();
        let (d, _) = compute_distribution(&c, &tags, &catalog, &target(None)).unwrap();
        assert!(d.probability(v) >= 0.0);
        let (far, _) = d.argmax();
        assert!((spec.centre(far) - at).norm() > 0.1);
    }

    #[test]
    fn a_tagged_target_peaks_at_its_tag() {
        let c = uncertainty();
        let (mut tags, catalog) = tags_and_catalog(3);
        let at = Point3::new(-0.1125, 0.0875, 0.0375);
        tags.push(TagEstimate {
            epc: Epc("TARGET".into()),
            position: at,
            covariance: Some(Matrix3::identity() * 1e-4),
        });
        let t = target(Some("TARGET"));
        let (d, report) = compute_distribution(&c, &tags, &catalog, &t).unwrap();
        assert_eq!(
            report.mode,
            DistributionMode::TaggedTarget(Epc("TARGET".into()))
        );
        assert_eq!(report.skipped.len(), 3);
        let (v, p) = d.argmax();
        assert!((spec().centre(v) - at).norm() < 1e-9, "{v:?}");
        // Positive within the kernel's support (C ignored: also where observed), 0 beyond.
        let kernel = OccupancyKernel::new(at, Some(&(Matrix3::identity() * 1e-4)), &t.dims);
        let spec = spec();
        for v in spec.voxels() {
            let r = (spec.centre(v) - at).norm();
            let q = d.probability(v);
            if r > kernel.support_radius() {
                assert_eq!(q, 0.0);
            } else if r < 0.1 {
                assert!(q > 0.0 && q <= p, "{v:?} {q}");
            }
        }
    }

    /// Run with `cargo test -p fusebot-core -- --ignored --nocapture occupancy_timing`.
    #[test]
    #[ignore = "a timing print, not a check"]
    fn occupancy_timing_on_the_default_grid_with_five_tags() {
        let c = uncertainty();
        let (tags, catalog) = tags_and_catalog(5);
        for model in RfKernelModel::ALL {
            // The first call fills the kernel-table cache.
            let t = std::time::Instant::now();
            compute_distribution_with(&c, &tags, &catalog, &target(None), model).unwrap();
            let first = t.elapsed();
            let n = 20;
            let t = std::time::Instant::now();
            for _ in 0..n {
                compute_distribution_with(&c, &tags, &catalog, &target(None), model).unwrap();
            }
            println!(
                "{model}: first call {:.2} ms, then {:.3} ms per call (debug build, {:?} grid)",
                first.as_secs_f64() * 1e3,
                t.elapsed().as_secs_f64() * 1e3 / n as f64,
                c.spec().shape()
            );
        }
    }
}
