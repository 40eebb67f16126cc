//! The occupancy RF kernel: the probability that a tagged item occupies a world point, given its
//! tag's estimated position (and covariance), the item's box, the tag somewhere on the box's
//! surface (uniform by area) and the item's orientation unknown (uniform over SO(3)).
//!
//! With the orientation uniform, the probability depends only on the distance `r` (metres) from
//! the true tag position `t` to the point `p`:
//! `K(r) = Pr_{s ∈ surface, u ∈ S²}(s + r·u ∈ box)`. Seen from a surface point `s`, the box
//! along a direction `u` is the segment `[0, T(s, u)]` (convex box; `T = 0` for directions
//! pointing outwards), so `K(r) = Pr(T > r)`: a survival function, non-increasing, `K(0⁺) = 1/2`
//! (half of all directions point into the box at a face point) and `K(r) = 0` beyond the box's
//! diagonal.
//!
//! With position uncertainty the kernel is averaged over the tag's position,
//! `K_σ(ρ) = E_{t ~ N(p̂, σ² I)} K(‖p − t‖)`, `ρ = ‖p − p̂‖`, with `σ² = trace(Σ)/3` for the tag's
//! covariance `Σ` (world frame, m²). `σ` is quantized to 1 mm and clamped to
//! [`MAX_SIGMA_M`]; the averaged kernel is cut to 0 beyond `diagonal + 4σ`.
//!
//! Both are tabulated once per box (sides quantized to 1 µm, in any order) and `σ`, on a radial
//! grid of at most 0.5 mm (and at least 256 steps over the support), by deterministic quadrature,
//! cached for the process, and linearly interpolated.

use crate::catalog::BoxDims;
use crate::geometry::PointWorld;
use crate::grid::{Grid, GridSpec, VoxelIndex};
use nalgebra::Matrix3;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// The largest position standard deviation the kernel is averaged over, metres. A tag estimate
/// less certain than this (or with a non-finite covariance) uses this σ.
pub const MAX_SIGMA_M: f64 = 0.1;

/// The occupancy kernel of one tagged item around its tag estimate.
#[derive(Debug, Clone)]
pub struct OccupancyKernel {
    tag: PointWorld,
    table: Arc<RadialTable>,
}

impl PartialEq for OccupancyKernel {
    fn eq(&self, other: &Self) -> bool {
        self.tag == other.tag && self.table.key == other.table.key
    }
}

impl OccupancyKernel {
    /// The kernel of an item with box `dims` (metres) whose tag is estimated at `tag` (world
    /// frame, metres) with position covariance `covariance` (world frame, m²; `None`: exact).
    pub fn new(tag: PointWorld, covariance: Option<&Matrix3<f64>>, dims: &BoxDims) -> Self {
        let sigma = covariance.map_or(0.0, sigma_of_covariance);
        let key = TableKey::new(dims, sigma);
        Self {
            tag,
            table: cached_table(key),
        }
    }

    /// The tag estimate the kernel is centred on, world frame, metres.
    pub fn tag(&self) -> PointWorld {
        self.tag
    }

    /// The position standard deviation the kernel was averaged over (quantized to 1 mm),
    /// metres.
    pub fn sigma(&self) -> f64 {
        self.table.key.sigma_mm as f64 * 1e-3
    }

    /// The radius beyond which the kernel is 0: the box's diagonal, plus `4σ` with position
    /// uncertainty, metres.
    pub fn support_radius(&self) -> f64 {
        self.table.support
    }

    /// The kernel as a function of the distance from the tag estimate (metres), in [0, 1].
    pub fn radial(&self, r: f64) -> f64 {
        self.table.eval(r)
    }

    /// The probability that the item occupies the world point `p` (metres), in [0, 1].
    pub fn value_at(&self, p: &PointWorld) -> f64 {
        self.table.eval((p - self.tag).norm())
    }

    /// The radial table: the kernel at `i · step` metres for `i = 0..len`, and the step.
    pub fn table(&self) -> (&[f64], f64) {
        (&self.table.values, self.table.dr)
    }

    /// Calls `f(flat index, kernel value)` at every voxel centre of `spec` within the support
    /// whose value is positive.
    pub fn for_each_voxel(&self, spec: &GridSpec, mut f: impl FnMut(usize, f64)) {
        let res = spec.resolution();
        let min = spec.min();
        let shape = spec.shape();
        let reach = self.table.support;
        // Voxel i's centre is min + (i + 0.5)·res; keep every i whose centre is within reach.
        let range = |a: usize| {
            let lo = ((self.tag[a] - reach - min[a]) / res - 0.5).ceil().max(0.0);
            let hi = ((self.tag[a] + reach - min[a]) / res - 0.5).floor() + 1.0;
            let hi = hi.clamp(0.0, shape[a] as f64) as usize;
            (lo as usize).min(hi)..hi
        };
        let (rx, ry, rz) = (range(0), range(1), range(2));
        for ix in rx {
            for iy in ry.clone() {
                for iz in rz.clone() {
                    let v = VoxelIndex { ix, iy, iz };
                    let k = self.value_at(&spec.centre(v));
                    if k > 0.0 {
                        f(spec.flat(v), k);
                    }
                }
            }
        }
    }

    /// Multiplies `miss` by `1 − K` at every voxel centre within the support: with `miss`
    /// starting at 1, after all tags it holds the probability that no tagged item occupies the
    /// voxel.
    pub fn multiply_miss(&self, miss: &mut Grid<f32>) {
        let spec = *miss.spec();
        let data = miss.as_mut_slice();
        self.for_each_voxel(&spec, |i, k| data[i] = (data[i] as f64 * (1.0 - k)) as f32);
    }
}

/// `σ = sqrt(trace(Σ)/3)`, clamped to `[0, MAX_SIGMA_M]`; a non-finite trace gives the maximum.
fn sigma_of_covariance(cov: &Matrix3<f64>) -> f64 {
    let var = cov.trace() / 3.0;
    if !var.is_finite() {
        return MAX_SIGMA_M;
    }
    var.max(0.0).sqrt().min(MAX_SIGMA_M)
}

/// A box (sides in µm, sorted) and a σ in mm: what a radial table depends on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct TableKey {
    sides_um: [u64; 3],
    sigma_mm: u32,
}

impl TableKey {
    fn new(dims: &BoxDims, sigma: f64) -> Self {
        let mut sides_um = dims.sides().map(|s| ((s * 1e6).round() as u64).max(1));
        sides_um.sort_unstable();
        let sigma_mm = (sigma.clamp(0.0, MAX_SIGMA_M) * 1e3).round() as u32;
        Self { sides_um, sigma_mm }
    }

    fn sides(&self) -> [f64; 3] {
        self.sides_um.map(|s| s as f64 * 1e-6)
    }

    fn diagonal(&self) -> f64 {
        let [a, b, c] = self.sides();
        (a * a + b * b + c * c).sqrt()
    }
}

/// `K` at radii `i · dr`, 0 beyond `support`.
#[derive(Debug)]
struct RadialTable {
    key: TableKey,
    dr: f64,
    support: f64,
    values: Vec<f64>,
}

impl RadialTable {
    fn eval(&self, r: f64) -> f64 {
        if r.is_nan() || r > self.support {
            return 0.0;
        }
        let x = r / self.dr;
        let i = x.floor() as usize;
        if i + 1 >= self.values.len() {
            return *self.values.last().unwrap_or(&0.0);
        }
        let f = x - i as f64;
        self.values[i] * (1.0 - f) + self.values[i + 1] * f
    }
}

/// The most steps a radial table has (8 MiB of `f64`): coarser steps beyond a 524 m support,
/// so that no box size can ask for an unbounded table.
const MAX_TABLE_STEPS: f64 = (1 << 20) as f64;

/// The radial step for a support of `extent` metres: 0.5 mm, finer for small supports so that
/// the table has at least 256 steps, coarser for huge ones so that it has at most
/// [`MAX_TABLE_STEPS`].
fn step_for(extent: f64) -> f64 {
    (extent / 256.0).min(0.0005).max(extent / MAX_TABLE_STEPS)
}

fn cached_table(key: TableKey) -> Arc<RadialTable> {
    static CACHE: OnceLock<Mutex<HashMap<TableKey, Arc<RadialTable>>>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    if let Some(t) = cache.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        return t.clone();
    }
    // Computed outside the lock: the tables are deterministic, so a race only repeats work.
    let table = Arc::new(if key.sigma_mm == 0 {
        exact_table(key)
    } else {
        blurred_table(key, &cached_table(TableKey { sigma_mm: 0, ..key }))
    });
    cache
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .entry(key)
        .or_insert(table)
        .clone()
}

/// Points per half side of a face (the quadrature uses one quadrant of each face: the chord
/// distribution is symmetric under the face's mirror planes).
const FACE_POINTS: usize = 16;
/// Cosine steps over the inward hemisphere (uniform in the cosine is uniform in solid angle).
const DIR_COS: usize = 32;
/// Azimuth steps over the inward hemisphere.
const DIR_AZIMUTH: usize = 64;

/// `K(r) = Pr(T > r)` by midpoint quadrature over (surface point, direction): for each face
/// pair, one quadrant of face points times the inward hemisphere of directions, weighted by the
/// face's share of the surface; outward directions (half of all) have `T = 0`.
fn exact_table(key: TableKey) -> RadialTable {
    let sides = key.sides();
    let diag = key.diagonal();
    let dr = step_for(diag);
    let n = (diag / dr).ceil() as usize + 2;
    let mut hist = vec![0f64; n];
    let area = sides[0] * sides[1] + sides[0] * sides[2] + sides[1] * sides[2];
    let dirs: Vec<(f64, f64, f64)> = (0..DIR_COS)
        .flat_map(|m| {
            let w = (m as f64 + 0.5) / DIR_COS as f64;
            let s = (1.0 - w * w).sqrt();
            (0..DIR_AZIMUTH).map(move |l| {
                let phi = std::f64::consts::TAU * (l as f64 + 0.5) / DIR_AZIMUTH as f64;
                (s * phi.cos(), s * phi.sin(), w)
            })
        })
        .collect();
    for k in 0..3 {
        // Face x_k = 0 with inward normal +k; its in-plane axes i, j.
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let (ai, aj, ak) = (sides[i], sides[j], sides[k]);
        let weight =
            0.5 * (ai * aj / area) / ((FACE_POINTS * FACE_POINTS) as f64 * dirs.len() as f64);
        for pi in 0..FACE_POINTS {
            let xi = 0.5 * ai * (pi as f64 + 0.5) / FACE_POINTS as f64;
            for pj in 0..FACE_POINTS {
                let xj = 0.5 * aj * (pj as f64 + 0.5) / FACE_POINTS as f64;
                for &(ui, uj, uk) in &dirs {
                    let ti = if ui > 0.0 { (ai - xi) / ui } else { -xi / ui };
                    let tj = if uj > 0.0 { (aj - xj) / uj } else { -xj / uj };
                    let t = (ak / uk).min(ti).min(tj);
                    let b = ((t / dr) as usize).min(n - 1);
                    hist[b] += weight;
                }
            }
        }
    }
    // K(i·dr) = Pr(T ≥ i·dr): the mass in bins i and above.
    let mut values = vec![0f64; n];
    let mut acc = 0f64;
    for b in (0..n).rev() {
        acc += hist[b];
        values[b] = acc.min(1.0);
    }
    RadialTable {
        key,
        dr,
        support: diag,
        values,
    }
}

/// `K_σ(ρ) = E K(‖d + e‖)`, `‖d‖ = ρ`, `e ~ N(0, σ² I)`: the distance `r = ‖d + e‖` has the
/// density `∝ (r/ρ) exp(−(r − ρ)²/(2σ²)) (1 − exp(−2rρ/σ²))` (`∝ r² exp(−r²/(2σ²))` at
/// `ρ = 0`), integrated over `ρ ± 6σ` on a step of at most `σ/4`, normalized numerically.
fn blurred_table(key: TableKey, exact: &RadialTable) -> RadialTable {
    let sigma = key.sigma_mm as f64 * 1e-3;
    let diag = exact.support;
    let support = diag + 4.0 * sigma;
    let dr = step_for(support);
    let n = (support / dr).ceil() as usize + 1;
    let h = exact.dr.min(sigma / 4.0);
    let inv2s2 = 1.0 / (2.0 * sigma * sigma);
    let values = (0..n)
        .map(|j| {
            let rho = j as f64 * dr;
            let k0 = ((rho - 6.0 * sigma).max(0.0) / h).floor() as usize;
            let k1 = ((rho + 6.0 * sigma) / h).ceil() as usize;
            let (mut num, mut den) = (0f64, 0f64);
            for k in k0..=k1 {
                let r = k as f64 * h;
                let radial = if rho > 0.0 {
                    -(-2.0 * r * rho / (sigma * sigma)).exp_m1() / rho
                } else {
                    2.0 * r / (sigma * sigma)
                };
                let w = r * (-(r - rho) * (r - rho) * inv2s2).exp() * radial;
                den += w;
                if r <= diag {
                    num += w * exact.eval(r);
                }
            }
            if den > 0.0 {
                (num / den).clamp(0.0, 1.0)
            } else {
                0.0
            }
        })
        .collect();
    RadialTable {
        key,
        dr,
        support,
        values,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, UnitQuaternion, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn dims(a: f64, b: f64, c: f64) -> BoxDims {
        BoxDims::new([a, b, c]).unwrap()
    }

    fn exact(d: &BoxDims) -> OccupancyKernel {
        OccupancyKernel::new(Point3::origin(), None, d)
    }

    /// Brute force, in the world: a random orientation of the box, a random tag point on its
    /// surface (by area) put at the origin, and the point at distance `r` along +x.
    fn monte_carlo(d: &BoxDims, r: f64, n: usize, seed: u64) -> f64 {
        let s = d.sides();
        let areas = [s[1] * s[2], s[0] * s[2], s[0] * s[1]];
        let total = areas.iter().sum::<f64>();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut hits = 0usize;
        for _ in 0..n {
            let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                normal(&mut rng),
                normal(&mut rng),
                normal(&mut rng),
                normal(&mut rng),
            ));
            // The tag: a point on one of the six faces of [−s/2, s/2]³, chosen by area.
            let mut x = total * rng.random::<f64>();
            let mut axis = 0;
            while axis < 2 && x > areas[axis] {
                x -= areas[axis];
                axis += 1;
            }
            let mut tag = Vector3::from_fn(|a, _| (rng.random::<f64>() - 0.5) * s[a]);
            tag[axis] = if rng.random::<bool>() { 0.5 } else { -0.5 } * s[axis];
            // Box frame → world: x_world = q (x_box − tag); the world point r·e_x in the box frame.
            let p = q.inverse() * Vector3::new(r, 0.0, 0.0) + tag;
            if (0..3).all(|a| p[a].abs() <= 0.5 * s[a]) {
                hits += 1;
            }
        }
        hits as f64 / n as f64
    }

    fn normal(rng: &mut ChaCha8Rng) -> f64 {
        // Box–Muller.
        let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    #[test]
    fn the_kernel_is_a_probability_everywhere() {
        for d in [
            dims(0.1, 0.06, 0.05),
            dims(0.3, 0.02, 0.2),
            dims(0.01, 0.01, 0.01),
        ] {
            for cov in [None, Some(Matrix3::identity() * 4e-4)] {
                let k = OccupancyKernel::new(Point3::origin(), cov.as_ref(), &d);
                let (values, _) = k.table();
                assert!(values.iter().all(|&v| (0.0..=1.0).contains(&v)), "{d:?}");
                for i in 0..1000 {
                    let v = k.radial(i as f64 * 1e-3);
                    assert!((0.0..=1.0).contains(&v), "{d:?} {i} {v}");
                }
            }
        }
    }

    #[test]
    fn the_kernel_is_one_half_at_the_tag() {
        for d in [
            dims(0.1, 0.06, 0.05),
            dims(0.05, 0.05, 0.05),
            dims(0.4, 0.3, 0.01),
        ] {
            let k0 = exact(&d).radial(0.0);
            assert!((k0 - 0.5).abs() < 1e-9, "{d:?}: {k0}");
            // Near a flat face the box is a half space: still about 1/2 a millimetre away.
            assert!((exact(&d).radial(0.001) - 0.5).abs() < 0.05);
        }
    }

    #[test]
    fn the_kernel_is_zero_beyond_the_box_diagonal() {
        let d = dims(0.1, 0.06, 0.05);
        let diag = (0.01f64 + 0.0036 + 0.0025).sqrt();
        let k = exact(&d);
        assert!((k.support_radius() - diag).abs() < 1e-6);
        assert!(k.radial(0.9 * diag) > 0.0);
        for r in [diag + 1e-6, diag + 0.0003, diag + 0.01, 1.0] {
            assert_eq!(k.radial(r), 0.0, "{r}");
        }
    }

    #[test]
    fn the_cube_kernel_is_non_increasing_in_r() {
        let k = exact(&dims(0.05, 0.05, 0.05));
        let (values, _) = k.table();
        assert!(values.windows(2).all(|w| w[1] <= w[0]));
        let blurred = OccupancyKernel::new(
            Point3::origin(),
            Some(&(Matrix3::identity() * 1e-4)),
            &dims(0.05, 0.05, 0.05),
        );
        let (values, _) = blurred.table();
        assert!(values.windows(2).all(|w| w[1] <= w[0] + 1e-12));
    }

    #[test]
    fn the_kernel_matches_brute_force_monte_carlo() {
        let d = dims(0.10, 0.06, 0.05);
        let k = exact(&d);
        for (i, r) in [0.005, 0.02, 0.04, 0.07, 0.1].into_iter().enumerate() {
            let mc = monte_carlo(&d, r, 100_000, 7 + i as u64);
            let table = k.radial(r);
            assert!((table - mc).abs() < 0.02, "r = {r}: table {table}, MC {mc}");
        }
    }

    #[test]
    fn covariance_widens_the_kernel() {
        let d = dims(0.10, 0.06, 0.05);
        let sharp = exact(&d);
        // trace/3 = (0.02 m)²: σ = 2 cm.
        let cov = Matrix3::from_diagonal(&Vector3::new(2e-4, 4e-4, 6e-4));
        let wide = OccupancyKernel::new(Point3::origin(), Some(&cov), &d);
        assert!((wide.sigma() - 0.02).abs() < 1e-12);
        assert!(wide.support_radius() > sharp.support_radius() + 0.079);
        assert!(wide.radial(0.0) < sharp.radial(0.0));
        let beyond = sharp.support_radius() + 0.01;
        assert_eq!(sharp.radial(beyond), 0.0);
        assert!(wide.radial(beyond) > 0.0);
        // An unreasonable covariance is clamped, not trusted.
        let huge = OccupancyKernel::new(Point3::origin(), Some(&(Matrix3::identity() * 1.0)), &d);
        assert!((huge.sigma() - MAX_SIGMA_M).abs() < 1e-12);
        let nan = OccupancyKernel::new(
            Point3::origin(),
            Some(&(Matrix3::identity() * f64::NAN)),
            &d,
        );
        assert!((nan.sigma() - MAX_SIGMA_M).abs() < 1e-12);
    }

    #[test]
    fn the_blurred_kernel_matches_monte_carlo_over_the_tag_position() {
        // E K(‖d − e‖), e ~ N(0, σ² I), by sampling e and reading the exact table.
        let d = dims(0.10, 0.06, 0.05);
        let sharp = exact(&d);
        let cov = Matrix3::identity() * 1e-4; // σ = 1 cm
        let wide = OccupancyKernel::new(Point3::origin(), Some(&cov), &d);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for rho in [0.0, 0.03, 0.1, 0.13] {
            let n = 40_000;
            let mean = (0..n)
                .map(|_| {
                    let e = Vector3::from_fn(|_, _| 0.01 * normal(&mut rng));
                    sharp.radial((Vector3::new(rho, 0.0, 0.0) - e).norm())
                })
                .sum::<f64>()
                / n as f64;
            let got = wide.radial(rho);
            assert!((got - mean).abs() < 0.01, "ρ = {rho}: {got} vs {mean}");
        }
    }

    #[test]
    fn the_side_order_does_not_matter_and_tables_are_shared() {
        let a = exact(&dims(0.1, 0.06, 0.05));
        let b = exact(&dims(0.05, 0.1, 0.06));
        assert!(Arc::ptr_eq(&a.table, &b.table));
    }

    #[test]
    fn for_each_voxel_visits_exactly_the_positive_voxels() {
        let spec = GridSpec::from_bounds([-0.3; 3], [0.3; 3], 0.025).unwrap();
        let k = OccupancyKernel::new(Point3::new(0.013, -0.04, 0.1), None, &dims(0.1, 0.06, 0.05));
        let mut seen = vec![0.0f64; spec.len()];
        k.for_each_voxel(&spec, |i, v| seen[i] = v);
        for v in spec.voxels() {
            assert_eq!(seen[spec.flat(v)], k.value_at(&spec.centre(v)), "{v:?}");
        }
    }

    #[test]
    fn a_huge_box_gets_a_bounded_table() {
        // Before the step cap, a 1e6 m box asked for a 3.5e9-entry table (capacity overflow).
        let k = exact(&dims(1e6, 1e6, 1e6));
        let (values, _) = k.table();
        assert!(values.len() <= (1 << 20) + 2, "{}", values.len());
        assert!((k.radial(0.0) - 0.5).abs() < 0.05);
    }

    #[test]
    fn tables_are_computed_deterministically() {
        let key = TableKey::new(&dims(0.1, 0.06, 0.05), 0.0);
        let (a, b) = (exact_table(key), exact_table(key));
        assert_eq!(a.values, b.values);
        let key_s = TableKey::new(&dims(0.1, 0.06, 0.05), 0.02);
        assert_eq!(
            blurred_table(key_s, &a).values,
            blurred_table(key_s, &b).values
        );
    }

    /// Run with `cargo test -p fusebot-core -- --ignored --nocapture kernel_profile`.
    #[test]
    #[ignore = "a print of the kernel, not a check"]
    fn print_the_kernel_profile_of_a_10_by_6_by_5_cm_box() {
        let d = dims(0.10, 0.06, 0.05);
        for sigma in [0.0, 0.02] {
            let cov = Matrix3::identity() * sigma * sigma;
            let k = OccupancyKernel::new(Point3::origin(), (sigma > 0.0).then_some(&cov), &d);
            let (values, step) = k.table();
            let profile: Vec<String> = [0.0, 0.01, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.15, 0.2]
                .iter()
                .map(|&r| format!("{r}: {:.4}", k.radial(r)))
                .collect();
            println!(
                "σ = {sigma} m: peak {:.4}, support {:.4} m, {} bins of {} m; {}",
                k.radial(0.0),
                k.support_radius(),
                values.len(),
                step,
                profile.join(", ")
            );
        }
    }
}
