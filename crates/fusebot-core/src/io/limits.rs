//! The limits every reader enforces before it allocates: how large an input file, an image or
//! a table may be. Each limit is checked against what the file declares (its size on disk, a
//! PNG's header, an `.npy` header, `intrinsics.json`) before the bulk of it is read, so a
//! hostile or corrupt file fails in milliseconds with a [`super::ScanError`] naming the file,
//! the field and the value. `docs/formats.md` ("Limits") lists them with their errors.

/// The largest text input (`scan.toml`, `intrinsics.json`, a pose, `catalog.toml`,
/// `tags.json`, a grid sidecar), bytes: 16 MiB.
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

/// The largest `rfid.csv`, bytes: 256 MiB.
pub const MAX_RFID_CSV_BYTES: u64 = 256 << 20;

/// The most data rows an `rfid.csv` may hold (blank and `#` lines not counted).
pub const MAX_RFID_ROWS: usize = 2_000_000;

/// The largest binary input (a PNG, an `.npz`), bytes: 1 GiB.
pub const MAX_BINARY_BYTES: u64 = 1 << 30;

/// The largest `.npy` array body, bytes: 2 GiB (a grid within
/// [`crate::grid::MAX_GRID_BYTES`] at up to 8 bytes per voxel fits).
pub const MAX_NPY_DATA_BYTES: u64 = 2 << 30;

/// The longest `.npy` header, bytes (numpy writes 64 to a few hundred).
pub const MAX_NPY_HEADER_BYTES: usize = 64 << 10;

/// The widest or tallest image (depth, colour, masks) and the largest `width`/`height` in
/// `intrinsics.json`, pixels.
pub const MAX_IMAGE_SIDE: usize = 16_384;

/// The most pixels in one image (`width · height`): 8192², 64 Mi pixels.
pub const MAX_IMAGE_PIXELS: usize = 1 << 26;

/// The longest box side in `[target] dims_m` and `catalog.toml`'s `dims_m`, metres. The
/// gripper opens 85 mm; the bound only keeps absurd sizes (`1e6`, `1e308`) from sizing
/// kernels.
pub const MAX_BOX_SIDE_M: f64 = 5.0;
