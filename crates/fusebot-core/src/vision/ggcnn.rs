//! GG-CNN (Morrison, Corke, Leitner, RSS 2018) in pure Rust: the network and its safetensors
//! loader. The library never searches the file system for the weights: the caller names them
//! (the `fusebot` binary looks in `--models`, `$FUSEBOT_MODELS`, the per-user models directory
//! that `fusebot models fetch` fills, and `shared/models` beside its checkout).
//!
//! The network maps a 300×300 window of normalized depth (metres, minus the window's mean,
//! clipped to ±1; see [`crate::vision::grasp`]) to four 300×300 maps: grasp quality `pos`,
//! `cos 2θ`, `sin 2θ` and the gripper opening `width` (a fraction of 150 pixels). Layer shapes
//! follow `shared/models/README.md`: three strided convolutions, three transposed
//! convolutions, and four 2×2 output heads.
//!
//! Every layer runs as a blocked matrix product over gathered input columns (im2col). A
//! transposed convolution of stride `s` is split into its `s × s` output phases: the output
//! pixels of one phase all receive the same kernel taps, so each phase is a dense product with
//! no multiplications by inserted zeros. Output rows run in parallel with rayon; every row is
//! computed the same way whatever the thread count, so results do not depend on it. On x86-64
//! the product uses AVX2 + FMA when the processor has them (detected at run time).

use super::error::VisionError;
use crate::io::safetensors;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The network's input and output side as trained (Cornell), pixels.
pub const WINDOW: usize = 300;
/// The sides of an input to the fully convolutional pass ([`GgCnn::forward_image`]) are
/// multiples of this, pixels: the product of the three convolution strides (3 · 2 · 2).
pub const SIDE_MULTIPLE: usize = 12;
/// The file name of the weights inside a models directory.
pub const WEIGHTS_FILE: &str = "ggcnn_cornell.safetensors";

/// Rows of the matrix-product micro-kernel (output channels).
const MR: usize = 4;
/// Columns of the micro-kernel (output pixels); column buffers are padded to a multiple.
const NR: usize = 16;

/// The raw network outputs for one input (a 300×300 window, or the image of
/// [`GgCnn::forward_image`]), row-major `(v, u)` of the input's size, before any
/// post-processing.
#[derive(Debug, Clone, PartialEq)]
pub struct RawOutput {
    /// Grasp quality, nominally in [0, 1].
    pub pos: Vec<f32>,
    /// `cos 2θ` of the grasp angle θ.
    pub cos: Vec<f32>,
    /// `sin 2θ` of the grasp angle θ.
    pub sin: Vec<f32>,
    /// Gripper opening as a fraction of 150 pixels.
    pub width: Vec<f32>,
}

/// A feature map stored as (row, channel, column) so that one output row of every channel is
/// a contiguous block.
struct Features {
    height: usize,
    channels: usize,
    width: usize,
    data: Vec<f32>,
}

impl Features {
    fn at(&self, row: usize, channel: usize, col: usize) -> f32 {
        self.data[(row * self.channels + channel) * self.width + col]
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Conv,
    Transposed { output_padding: usize },
}

/// The kernel taps shared by a set of output pixels and the weights over them as a matrix
/// `[out_channels × (in_channels · taps_y · taps_x)]`, stored packed for [`gemm`].
struct Phase {
    taps_y: Vec<usize>,
    taps_x: Vec<usize>,
    matrix: Vec<f32>,
}

struct Layer {
    kind: Kind,
    in_channels: usize,
    out_channels: usize,
    kernel: usize,
    stride: usize,
    padding: usize,
    relu: bool,
    /// One phase for a convolution, `stride²` for a transposed convolution (index `ry·s + rx`).
    phases: Vec<Phase>,
    bias: Vec<f32>,
}

/// One layer's description: what the weights file must hold for it.
struct LayerSpec {
    name: &'static str,
    kind: Kind,
    in_channels: usize,
    out_channels: usize,
    kernel: usize,
    stride: usize,
    padding: usize,
    relu: bool,
}

const LAYERS: [LayerSpec; 6] = [
    LayerSpec {
        name: "conv1",
        kind: Kind::Conv,
        in_channels: 1,
        out_channels: 32,
        kernel: 9,
        stride: 3,
        padding: 3,
        relu: true,
    },
    LayerSpec {
        name: "conv2",
        kind: Kind::Conv,
        in_channels: 32,
        out_channels: 16,
        kernel: 5,
        stride: 2,
        padding: 2,
        relu: true,
    },
    LayerSpec {
        name: "conv3",
        kind: Kind::Conv,
        in_channels: 16,
        out_channels: 8,
        kernel: 3,
        stride: 2,
        padding: 1,
        relu: true,
    },
    LayerSpec {
        name: "convt1",
        kind: Kind::Transposed { output_padding: 1 },
        in_channels: 8,
        out_channels: 8,
        kernel: 3,
        stride: 2,
        padding: 1,
        relu: true,
    },
    LayerSpec {
        name: "convt2",
        kind: Kind::Transposed { output_padding: 1 },
        in_channels: 8,
        out_channels: 16,
        kernel: 5,
        stride: 2,
        padding: 2,
        relu: true,
    },
    LayerSpec {
        name: "convt3",
        kind: Kind::Transposed { output_padding: 1 },
        in_channels: 16,
        out_channels: 32,
        kernel: 9,
        stride: 3,
        padding: 3,
        relu: true,
    },
];

/// The four output heads, stacked as the rows of one 32 → 4 convolution in this order.
const HEADS: [&str; 4] = ["pos_output", "cos_output", "sin_output", "width_output"];

impl Layer {
    /// Builds a layer from PyTorch-layout weights: `[out, in, k, k]` for a convolution,
    /// `[in, out, k, k]` for a transposed one.
    fn new(spec: &LayerSpec, weight: &[f32], bias: Vec<f32>) -> Self {
        let (cin, cout, k, s) = (
            spec.in_channels,
            spec.out_channels,
            spec.kernel,
            spec.stride,
        );
        assert!(
            cout.is_multiple_of(MR),
            "output channels must be a multiple of {MR}"
        );
        let w = |o: usize, i: usize, ky: usize, kx: usize| match spec.kind {
            Kind::Conv => weight[((o * cin + i) * k + ky) * k + kx],
            Kind::Transposed { .. } => weight[((i * cout + o) * k + ky) * k + kx],
        };
        let tap_sets: Vec<(Vec<usize>, Vec<usize>)> = match spec.kind {
            Kind::Conv => vec![((0..k).collect(), (0..k).collect())],
            Kind::Transposed { .. } => {
                let taps = |r: usize| (r..k).step_by(s).collect::<Vec<_>>();
                (0..s * s).map(|p| (taps(p / s), taps(p % s))).collect()
            }
        };
        let phases = tap_sets
            .into_iter()
            .map(|(taps_y, taps_x)| {
                let kk = cin * taps_y.len() * taps_x.len();
                let mut matrix = Vec::with_capacity(cout * kk);
                for o in 0..cout {
                    for i in 0..cin {
                        for &ky in &taps_y {
                            for &kx in &taps_x {
                                matrix.push(w(o, i, ky, kx));
                            }
                        }
                    }
                }
                Phase {
                    taps_y,
                    taps_x,
                    matrix: pack_rows(&matrix, cout, kk),
                }
            })
            .collect();
        Self {
            kind: spec.kind,
            in_channels: cin,
            out_channels: cout,
            kernel: k,
            stride: s,
            padding: spec.padding,
            relu: spec.relu,
            phases,
            bias,
        }
    }

    fn output_size(&self, input: usize) -> usize {
        let (k, s, p) = (self.kernel, self.stride, self.padding);
        match self.kind {
            Kind::Conv => (input + 2 * p - k) / s + 1,
            Kind::Transposed { output_padding } => (input - 1) * s + k + output_padding - 2 * p,
        }
    }

    /// The input index feeding output index `out` through tap `tap`, if inside the input.
    fn source(&self, out: usize, tap: usize, input_len: usize) -> Option<usize> {
        let (s, p) = (self.stride, self.padding);
        let i = match self.kind {
            Kind::Conv => (out * s + tap).checked_sub(p)?,
            Kind::Transposed { .. } => {
                let n = (out + p).checked_sub(tap)?;
                debug_assert_eq!(n % s, 0, "tap not in this output's phase");
                n / s
            }
        };
        (i < input_len).then_some(i)
    }

    fn forward(&self, input: &Features) -> Features {
        assert_eq!(input.channels, self.in_channels);
        let (out_h, out_w) = (
            self.output_size(input.height),
            self.output_size(input.width),
        );
        let cout = self.out_channels;
        let mut data = vec![0.0f32; out_h * cout * out_w];
        data.par_chunks_mut(cout * out_w).enumerate().for_each_init(
            || (Vec::new(), Vec::new(), Vec::new(), Vec::new()),
            |(cols, product, xs, panel), (y, out_row)| {
                self.forward_row(input, y, out_w, out_row, cols, product, xs, panel)
            },
        );
        Features {
            height: out_h,
            channels: cout,
            width: out_w,
            data,
        }
    }

    /// Computes output row `y` of every channel into `out_row` (`[channel][column]`).
    #[allow(clippy::too_many_arguments)]
    fn forward_row(
        &self,
        input: &Features,
        y: usize,
        out_w: usize,
        out_row: &mut [f32],
        cols: &mut Vec<f32>,
        product: &mut Vec<f32>,
        xs: &mut Vec<usize>,
        panel: &mut Vec<f32>,
    ) {
        let s = self.stride;
        let (phase_y, phase_x_count) = match self.kind {
            Kind::Conv => (0, 1),
            Kind::Transposed { .. } => ((y + self.padding) % s, s),
        };
        for rx in 0..phase_x_count {
            let phase = &self.phases[phase_y * phase_x_count + rx];
            xs.clear();
            match self.kind {
                Kind::Conv => xs.extend(0..out_w),
                Kind::Transposed { .. } => {
                    xs.extend((0..out_w).filter(|x| (x + self.padding) % s == rx))
                }
            }
            if xs.is_empty() {
                continue;
            }
            let np = xs.len().div_ceil(NR) * NR;
            let kk = self.in_channels * phase.taps_y.len() * phase.taps_x.len();
            // Every entry of the first xs.len() columns is written below (value or zero); the
            // padding columns only feed products that are never stored.
            cols.resize(kk * np, 0.0);
            // Column j of this phase reads input column `offset + j · step` for a tap kx:
            // strided for a convolution, contiguous for a transposed one (whose phase columns
            // are s apart in the output and consecutive in the input).
            let (step, x0) = match self.kind {
                Kind::Conv => (s as isize, 0isize),
                Kind::Transposed { .. } => (1, xs[0] as isize),
            };
            let in_w = input.width as isize;
            let mut row_index = 0;
            for i in 0..self.in_channels {
                for &ky in &phase.taps_y {
                    let iy = self.source(y, ky, input.height);
                    for &kx in &phase.taps_x {
                        let dst = &mut cols[row_index * np..row_index * np + xs.len()];
                        row_index += 1;
                        let Some(iy) = iy else {
                            dst.fill(0.0);
                            continue;
                        };
                        let offset = match self.kind {
                            Kind::Conv => kx as isize - self.padding as isize,
                            Kind::Transposed { .. } => {
                                (x0 + self.padding as isize - kx as isize).div_euclid(s as isize)
                            }
                        };
                        let src =
                            &input.data[(iy * input.channels + i) * input.width..][..input.width];
                        // The columns j whose input column lies inside the row: [lo, hi).
                        let lo = if offset >= 0 {
                            0
                        } else {
                            ((-offset) as usize).div_ceil(step as usize)
                        };
                        let hi = if in_w <= offset {
                            0
                        } else {
                            ((in_w - offset) as usize).div_ceil(step as usize)
                        };
                        let hi = hi.min(dst.len());
                        if lo >= hi {
                            dst.fill(0.0);
                            continue;
                        }
                        dst[..lo].fill(0.0);
                        dst[hi..].fill(0.0);
                        let first = (offset + lo as isize * step) as usize;
                        if step == 1 {
                            dst[lo..hi].copy_from_slice(&src[first..first + hi - lo]);
                        } else {
                            let strided = src[first..].iter().step_by(step as usize);
                            for (d, &x) in dst[lo..hi].iter_mut().zip(strided) {
                                *d = x;
                            }
                        }
                    }
                }
            }
            product.resize(self.out_channels * np, 0.0);
            gemm(
                &phase.matrix,
                self.out_channels,
                kk,
                cols,
                np,
                product,
                panel,
            );
            for o in 0..self.out_channels {
                let b = self.bias[o];
                let src = &product[o * np..o * np + xs.len()];
                let dst = &mut out_row[o * out_w..(o + 1) * out_w];
                for (&x, &v) in xs.iter().zip(src) {
                    let v = v + b;
                    dst[x] = if self.relu { v.max(0.0) } else { v };
                }
            }
        }
    }
}

/// A row-major `[m × k]` matrix packed by blocks of `MR` rows, interleaved along k:
/// `packed[block][kk][r]`, the order in which [`gemm`] reads it.
fn pack_rows(a: &[f32], m: usize, k: usize) -> Vec<f32> {
    assert!(m.is_multiple_of(MR) && a.len() == m * k);
    let mut packed = vec![0.0f32; m * k];
    for (block, dst) in packed.chunks_exact_mut(MR * k).enumerate() {
        for (kk, d) in dst.chunks_exact_mut(MR).enumerate() {
            for (r, x) in d.iter_mut().enumerate() {
                *x = a[(block * MR + r) * k + kk];
            }
        }
    }
    packed
}

/// `c[m × np] = a[m × k] · b[k × np]`: `a` packed by [`pack_rows`], `b` and `c` row-major;
/// `m % MR == 0`, `np % NR == 0`; `panel` is scratch space.
fn gemm(a: &[f32], m: usize, k: usize, b: &[f32], np: usize, c: &mut [f32], panel: &mut Vec<f32>) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        // SAFETY: the processor supports both features, checked just above.
        unsafe { gemm_avx2_fma(a, m, k, b, np, c, panel) };
        return;
    }
    gemm_body::<false>(a, m, k, b, np, c, panel);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn gemm_avx2_fma(
    a: &[f32],
    m: usize,
    k: usize,
    b: &[f32],
    np: usize,
    c: &mut [f32],
    panel: &mut Vec<f32>,
) {
    gemm_body::<true>(a, m, k, b, np, c, panel);
}

#[inline(always)]
fn gemm_body<const FMA: bool>(
    packed_a: &[f32],
    m: usize,
    k: usize,
    b: &[f32],
    np: usize,
    c: &mut [f32],
    panel: &mut Vec<f32>,
) {
    assert!(m.is_multiple_of(MR) && np.is_multiple_of(NR));
    assert!(packed_a.len() == m * k && b.len() >= k * np && c.len() >= m * np);
    panel.resize(k * NR, 0.0);
    // One NR-column panel of B at a time, packed contiguously so it stays in L1 while every
    // row block of A runs over it.
    for c0 in (0..np).step_by(NR) {
        for (kk, d) in panel.chunks_exact_mut(NR).enumerate() {
            d.copy_from_slice(&b[kk * np + c0..kk * np + c0 + NR]);
        }
        for (block, pa) in packed_a.chunks_exact(MR * k).enumerate() {
            let mut acc = [[0.0f32; NR]; MR];
            for (av, bv) in pa.chunks_exact(MR).zip(panel.chunks_exact(NR)) {
                for r in 0..MR {
                    for j in 0..NR {
                        acc[r][j] = if FMA {
                            av[r].mul_add(bv[j], acc[r][j])
                        } else {
                            acc[r][j] + av[r] * bv[j]
                        };
                    }
                }
            }
            for (r, acc_row) in acc.iter().enumerate() {
                let row = (block * MR + r) * np + c0;
                c[row..row + NR].copy_from_slice(acc_row);
            }
        }
    }
}

/// The GG-CNN network with its weights loaded.
pub struct GgCnn {
    layers: Vec<Layer>,
    heads: Layer,
    source: PathBuf,
}

impl std::fmt::Debug for GgCnn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GgCnn")
            .field("source", &self.source)
            .finish_non_exhaustive()
    }
}

/// One tensor of a safetensors file: shape and f32 values.
type Tensor = (Vec<usize>, Vec<f32>);

/// Parses a safetensors file of little-endian f32 tensors ([`crate::io::safetensors::read`]).
fn parse_safetensors(path: &Path, bytes: &[u8]) -> Result<BTreeMap<String, Tensor>, VisionError> {
    let tensors = safetensors::read(bytes).map_err(|e| VisionError::model(path, e.to_string()))?;
    Ok(tensors
        .into_iter()
        .map(|t| (t.name, (t.shape, t.values)))
        .collect())
}

impl GgCnn {
    /// Loads the network from a safetensors file with the 20 tensors named as the PyTorch
    /// module (`conv1.weight`, …, `width_output.bias`).
    pub fn load(path: &Path) -> Result<Self, VisionError> {
        let bytes = std::fs::read(path)
            .map_err(|e| VisionError::model(path, format!("cannot read GG-CNN weights: {e}")))?;
        Self::from_safetensors(path, &bytes)
    }

    /// Builds the network from the bytes of a safetensors file; `path` is only used in errors.
    pub fn from_safetensors(path: &Path, bytes: &[u8]) -> Result<Self, VisionError> {
        let mut tensors = parse_safetensors(path, bytes)?;
        let mut take = |name: String, shape: &[usize]| -> Result<Vec<f32>, VisionError> {
            let (found, values) = tensors
                .remove(&name)
                .ok_or_else(|| VisionError::model(path, format!("tensor `{name}` is missing")))?;
            if found != shape {
                return Err(VisionError::model(
                    path,
                    format!("tensor `{name}` has shape {found:?}, expected {shape:?}"),
                ));
            }
            Ok(values)
        };
        let mut layers = Vec::new();
        for spec in &LAYERS {
            let (i, o, k) = (spec.in_channels, spec.out_channels, spec.kernel);
            let shape = match spec.kind {
                Kind::Conv => [o, i, k, k],
                Kind::Transposed { .. } => [i, o, k, k],
            };
            let weight = take(format!("{}.weight", spec.name), &shape)?;
            let bias = take(format!("{}.bias", spec.name), &[o])?;
            layers.push(Layer::new(spec, &weight, bias));
        }
        let mut weight = Vec::new();
        let mut bias = Vec::new();
        for head in HEADS {
            weight.extend(take(format!("{head}.weight"), &[1, 32, 2, 2])?);
            bias.extend(take(format!("{head}.bias"), &[1])?);
        }
        let heads = Layer::new(
            &LayerSpec {
                name: "heads",
                kind: Kind::Conv,
                in_channels: 32,
                out_channels: HEADS.len(),
                kernel: 2,
                stride: 1,
                padding: 0,
                relu: false,
            },
            &weight,
            bias,
        );
        if let Some(extra) = tensors.keys().next() {
            return Err(VisionError::model(
                path,
                format!("unexpected tensor `{extra}`: not the GG-CNN network"),
            ));
        }
        Ok(Self {
            layers,
            heads,
            source: path.to_owned(),
        })
    }

    /// The file the weights came from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// Runs the network on one normalized 300×300 window (row-major `(v, u)`; depth in metres
    /// minus the window mean, clipped to ±1). Fails if `input` does not hold 300·300 values.
    pub fn forward(&self, input: &[f32]) -> Result<RawOutput, VisionError> {
        if input.len() != WINDOW * WINDOW {
            return Err(VisionError::size(
                "GG-CNN input",
                (WINDOW, WINDOW),
                (input.len(), 1),
            ));
        }
        self.forward_image(input, WINDOW, WINDOW)
    }

    /// Runs the network fully convolutionally on a normalized `width × height` image
    /// (row-major `(v, u)`), giving maps of the same size: the network has no dense layer, so
    /// any size whose sides are positive multiples of [`SIDE_MULTIPLE`] pixels maps pixel for
    /// pixel (the strides 3, 2, 2 divide it, and the transposed layers give it back). A
    /// 300×300 input is [`GgCnn::forward`]. Fails on another size.
    pub fn forward_image(
        &self,
        input: &[f32],
        width: usize,
        height: usize,
    ) -> Result<RawOutput, VisionError> {
        let side_ok = |n: usize| n > 0 && n.is_multiple_of(SIDE_MULTIPLE);
        if !side_ok(width) || !side_ok(height) {
            let want = |n: usize| n.div_ceil(SIDE_MULTIPLE).max(1) * SIDE_MULTIPLE;
            return Err(VisionError::size(
                "GG-CNN input (sides multiples of 12 px)",
                (want(width), want(height)),
                (width, height),
            ));
        }
        if input.len() != width * height {
            return Err(VisionError::size(
                "GG-CNN input",
                (width, height),
                (input.len(), 1),
            ));
        }
        let mut x = Features {
            height,
            channels: 1,
            width,
            data: input.to_vec(),
        };
        for layer in &self.layers {
            x = layer.forward(&x);
        }
        let y = self.heads.forward(&x);
        debug_assert_eq!((y.height, y.width), (height, width));
        let plane = |c: usize| -> Vec<f32> {
            (0..height)
                .flat_map(|v| (0..width).map(move |u| (v, u)))
                .map(|(v, u)| y.at(v, c, u))
                .collect()
        };
        Ok(RawOutput {
            pos: plane(0),
            cos: plane(1),
            sin: plane(2),
            width: plane(3),
        })
    }
}

/// The weights file of `dir_or_file`: [`WEIGHTS_FILE`] inside it when it is a directory, else
/// the path itself. Nothing is searched; the file may not exist.
pub fn weights_in(dir_or_file: &Path) -> PathBuf {
    if dir_or_file.is_dir() {
        dir_or_file.join(WEIGHTS_FILE)
    } else {
        dir_or_file.to_owned()
    }
}

/// The per-user models directory, where `fusebot models fetch` puts the weights and where the
/// command and the Python package look after a place named explicitly and `$FUSEBOT_MODELS`:
/// `fusebot/models` in the platform's per-user data directory (`$XDG_DATA_HOME`, else
/// `~/.local/share`, on Linux; `~/Library/Application Support` on macOS; `%APPDATA%` on
/// Windows). `None` when the platform has none (no home directory).
pub fn user_models_dir() -> Option<PathBuf> {
    dirs::data_dir().map(|d| d.join("fusebot").join("models"))
}

/// The weights file of the first of `places` (models directories or weights files, in the
/// caller's order of preference) that holds one ([`weights_in`]); `None` if none does.
pub fn first_weights(places: impl IntoIterator<Item = PathBuf>) -> Option<PathBuf> {
    places
        .into_iter()
        .map(|p| weights_in(&p))
        .find(|f| f.is_file())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A direct (textbook) transposed convolution, the definition the phase split must match.
    fn naive_transposed(layer: &Layer, weight: &[f32], input: &Features) -> Vec<f32> {
        let (cin, cout, k, s, p) = (
            layer.in_channels,
            layer.out_channels,
            layer.kernel,
            layer.stride,
            layer.padding,
        );
        let (oh, ow) = (
            layer.output_size(input.height),
            layer.output_size(input.width),
        );
        let mut out = vec![0.0f32; oh * cout * ow];
        for iy in 0..input.height {
            for ix in 0..input.width {
                for i in 0..cin {
                    for o in 0..cout {
                        for ky in 0..k {
                            for kx in 0..k {
                                let (y, x) = (
                                    (iy * s + ky) as isize - p as isize,
                                    (ix * s + kx) as isize - p as isize,
                                );
                                if y < 0 || x < 0 || y >= oh as isize || x >= ow as isize {
                                    continue;
                                }
                                out[(y as usize * cout + o) * ow + x as usize] += input
                                    .at(iy, i, ix)
                                    * weight[((i * cout + o) * k + ky) * k + kx];
                            }
                        }
                    }
                }
            }
        }
        for y in 0..oh {
            for o in 0..cout {
                for x in 0..ow {
                    let v = &mut out[(y * cout + o) * ow + x];
                    *v = (*v + layer.bias[o]).max(0.0);
                }
            }
        }
        out
    }

    fn pseudo_random(n: usize, seed: u32) -> Vec<f32> {
        let mut state = seed;
        (0..n)
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (state >> 8) as f32 / (1u32 << 24) as f32 - 0.5
            })
            .collect()
    }

    #[test]
    fn packed_gemm_matches_the_definition() {
        let (m, k, np) = (8, 37, 32);
        let a = pseudo_random(m * k, 1);
        let b = pseudo_random(k * np, 2);
        let mut c = vec![0.0; m * np];
        let mut panel = vec![1.0; 3];
        gemm(&pack_rows(&a, m, k), m, k, &b, np, &mut c, &mut panel);
        for r in 0..m {
            for j in 0..np {
                let want: f32 = (0..k).map(|kk| a[r * k + kk] * b[kk * np + j]).sum();
                assert!(
                    (c[r * np + j] - want).abs() < 1e-5,
                    "({r}, {j}): {} vs {want}",
                    c[r * np + j]
                );
            }
        }
    }

    #[test]
    fn phase_split_transposed_conv_matches_the_definition() {
        for spec in &LAYERS[3..] {
            let (i, o, k) = (spec.in_channels, spec.out_channels, spec.kernel);
            let weight = pseudo_random(i * o * k * k, 7);
            let layer = Layer::new(spec, &weight, pseudo_random(o, 9));
            let input = Features {
                height: 7,
                channels: i,
                width: 11,
                data: pseudo_random(7 * i * 11, 3),
            };
            let fast = layer.forward(&input).data;
            let slow = naive_transposed(&layer, &weight, &input);
            assert_eq!(fast.len(), slow.len());
            for (a, b) in fast.iter().zip(&slow) {
                assert!((a - b).abs() < 1e-4, "{}: {a} vs {b}", spec.name);
            }
        }
    }

    #[test]
    fn layer_sizes_follow_the_readme() {
        let sizes: Vec<usize> = LAYERS
            .iter()
            .scan(WINDOW, |n, spec| {
                let layer = Layer::new(
                    spec,
                    &vec![0.0; spec.in_channels * spec.out_channels * spec.kernel * spec.kernel],
                    vec![0.0; spec.out_channels],
                );
                *n = layer.output_size(*n);
                Some(*n)
            })
            .collect();
        assert_eq!(sizes, vec![100, 50, 25, 50, 100, 301]);
    }

    #[test]
    fn safetensors_with_a_wrong_shape_is_refused_by_name() {
        let header = br#"{"conv1.weight":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}}"#;
        let mut bytes = (header.len() as u64).to_le_bytes().to_vec();
        bytes.extend_from_slice(header);
        bytes.extend_from_slice(&[0; 8]);
        let err = GgCnn::from_safetensors(Path::new("w.safetensors"), &bytes)
            .unwrap_err()
            .to_string();
        assert!(err.contains("conv1.weight") && err.contains("[2]"), "{err}");
    }

    /// The weights of the tests: `$FUSEBOT_MODELS`, else `shared/models` beside any ancestor
    /// of this crate's source directory (the `shared/` folder next to the repository).
    pub(crate) fn test_weights() -> Option<PathBuf> {
        let env = std::env::var_os("FUSEBOT_MODELS").map(PathBuf::from);
        let beside = Path::new(env!("CARGO_MANIFEST_DIR")).ancestors();
        first_weights(
            env.into_iter()
                .chain(beside.map(|a| a.join("shared/models"))),
        )
    }

    /// The weights and reference vector of `shared/models`, or a loud skip when the folder is
    /// truly absent (it exists on the project machine and in CI).
    pub(crate) fn reference_model() -> Option<(GgCnn, PathBuf)> {
        match test_weights() {
            Some(w) => {
                let reference = w.with_file_name("ggcnn_reference.npz");
                Some((GgCnn::load(&w).expect("weights load"), reference))
            }
            None => {
                eprintln!(
                    "SKIPPED: GG-CNN weights not found (set FUSEBOT_MODELS or place shared/models beside the repository)"
                );
                None
            }
        }
    }

    #[test]
    fn reproduces_the_reference_vector() {
        let Some((net, reference)) = reference_model() else {
            return;
        };
        let arrays = crate::vision::npz::read_npz(&reference).unwrap();
        let get = |name: &str| {
            let (_, a) = arrays.iter().find(|(n, _)| n == name).unwrap();
            assert_eq!(a.shape.iter().product::<usize>(), WINDOW * WINDOW, "{name}");
            a.to_f32().unwrap()
        };
        let out = net.forward(&get("input")).unwrap();
        for (name, ours) in [
            ("pos", &out.pos),
            ("cos", &out.cos),
            ("sin", &out.sin),
            ("width", &out.width),
        ] {
            let want = get(name);
            let worst = ours
                .iter()
                .zip(&want)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            eprintln!("{name}: max abs error {worst:e}");
            assert!(worst <= 1e-4, "{name}: max abs error {worst}");
            // The outputs are not trivially flat: the comparison means something.
            let spread = want.iter().cloned().fold(f32::MIN, f32::max)
                - want.iter().cloned().fold(f32::MAX, f32::min);
            assert!(spread > 1e-2, "{name}: reference spread {spread}");
        }
    }

    #[test]
    fn forward_refuses_a_wrong_input_size() {
        let Some((net, _)) = reference_model() else {
            return;
        };
        let err = net.forward(&[0.0; 100]).unwrap_err().to_string();
        assert!(err.contains("300×300"), "{err}");
        let err = net
            .forward_image(&[0.0; 100], 10, 10)
            .unwrap_err()
            .to_string();
        assert!(err.contains("12×12") && err.contains("10×10"), "{err}");
        let err = net
            .forward_image(&[0.0; 100], 12, 12)
            .unwrap_err()
            .to_string();
        assert!(err.contains("12×12") && err.contains("100×1"), "{err}");
    }

    #[test]
    fn the_network_maps_any_12_px_multiple_pixel_for_pixel() {
        let Some((net, _)) = reference_model() else {
            return;
        };
        let (w, h) = (36, 24);
        let input: Vec<f32> = pseudo_random(w * h, 7).iter().map(|x| 0.2 * x).collect();
        let out = net.forward_image(&input, w, h).unwrap();
        assert!(
            [&out.pos, &out.cos, &out.sin, &out.width]
                .iter()
                .all(|m| m.len() == w * h)
        );
        // A 300×300 image is `forward`.
        let x = pseudo_random(WINDOW * WINDOW, 3);
        assert_eq!(
            net.forward(&x).unwrap(),
            net.forward_image(&x, WINDOW, WINDOW).unwrap()
        );
    }
}
