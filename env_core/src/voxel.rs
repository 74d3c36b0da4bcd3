//! Voxeliser: world-frame points with per-point features -> a dense, channel-first
//! voxel grid, scatter-**mean** (the observation of PerAct / VoxAct-B style policies).
//!
//! # Channels
//! In this order (the seed paper's layout), `10 + k` channels in total:
//!
//! | channels        | content                                             |
//! |-----------------|-----------------------------------------------------|
//! | `0..3`          | mean RGB, as given (expected in `[0, 1]`)            |
//! | `3..3+k`        | mean attention (`k >= 0` heads)                      |
//! | `3+k..6+k`      | mean world xyz of the voxel's points (metres)        |
//! | `6+k..9+k`      | normalised grid position `index / size` (`0..(size-1)/size`) |
//! | `9+k`           | occupancy: `1.0` if any point fell in the voxel      |
//!
//! [`Channels`] gives these offsets by name.
//!
//! # Layout
//! One contiguous `Vec<f32>`, row-major `[c][ix][iy][iz]`: `ix` runs along world x,
//! `iy` along y, `iz` along z, so element `(c, ix, iy, iz)` is at
//! `c * size³ + (ix * size + iy) * size + iz`. This is what a `(C, D, H, W)` tensor
//! wants, with no transpose on the Python side.
//!
//! # Empty voxels
//! A voxel no point fell into is `0.0` in **every** channel, grid position included
//! (occupancy `0`). PerAct keeps the index channels in empty voxels; the seed paper
//! zeroes them ("all channels except occupancy", which is 0 there anyway). Zeroing
//! everything gives "empty" a single representation that does not depend on the
//! channel.
//!
//! # Which voxel a point falls into
//! A point is *inside* iff `min <= p < max` on every axis (half-open box, so a point
//! exactly on the upper face is dropped, just like a point beyond it; this keeps every
//! voxel the same half-open cell `[min + i*res, min + (i+1)*res)`). Points outside,
//! or with any non-finite coordinate, are dropped and counted in `points_dropped`.
//! The index is, per axis, computed in `f64` from the `f32` inputs:
//! `i = floor((p - min) * (size / (max - min)))`, clamped to `size - 1` (the clamp
//! only matters when rounding pushes a point just below `max` onto `size`). A
//! reference that divides instead, `floor((p - min) / (max - min) * size)`, can
//! disagree only for points within ~1e-16 relative of a voxel face.
//! [`VoxelGridSpec::voxel_index`] applies exactly this rule to one point.
//!
//! # Accuracy
//! Sums are accumulated in `f64` per voxel, scaled by `1 / count`, then rounded to
//! `f32`, so means are accurate to `f32` rounding (~6e-8 relative) however many
//! points share a voxel. Features are not validated: a NaN colour or attention value
//! of an inside point propagates into its voxel's mean (positions are validated,
//! since they decide which voxel is written).
//!
//! # Speed
//! A counting sort by voxel followed by one ordered sweep (see [`Voxelizer`]): the
//! output is written block by block in order within each channel plane, and no step
//! does random *loads* into large arrays. [`Voxelizer`] keeps the output and the
//! scratch between calls (no allocation per call); [`voxelize`] is the one-shot
//! convenience (it pays ~6 MB of allocation per call). 49,152 uniform points into 50³
//! with k = 1 take ~0.8-1.1 ms per reused call on a 2-core machine (~1.4 ms on one
//! thread; `cargo bench -p env_bench --bench voxel`).

use rayon::prelude::*;
use thiserror::Error;

/// Largest accepted grid side. 512³ voxels is already 134 M voxels (5.9 GB at 11
/// channels); anything larger is almost certainly a unit mistake.
pub const MAX_GRID_SIZE: usize = 512;

/// Grid side used by PerAct and VoxAct-B.
pub const DEFAULT_GRID_SIZE: usize = 50;

/// Channels that do not depend on the number of attention heads:
/// RGB (3) + mean xyz (3) + grid position (3) + occupancy (1).
pub const BASE_CHANNELS: usize = 10;

/// Everything that can go wrong; each variant carries the offending numbers so the
/// message is actionable from Python.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum VoxelError {
    /// Grid side outside `1..=MAX_GRID_SIZE`.
    #[error("voxel grid size must be in 1..={max}, got {size}")]
    BadSize { size: usize, max: usize },
    /// Bounds not finite, or `max <= min` on some axis.
    #[error(
        "voxel bounds must be finite with max > min on every axis, got min {min:?}, max {max:?}"
    )]
    BadBounds { min: [f32; 3], max: [f32; 3] },
    /// Cube constructor given a non-finite or non-positive half-width, or a non-finite centre.
    #[error("voxel cube needs a finite centre and a finite half-width > 0, got centre {centre:?}, half-width {half_width}")]
    BadCube { centre: [f32; 3], half_width: f32 },
    /// `rgb.len() != points.len()`.
    #[error(
        "rgb has {rgb} entries but there are {points} points (one RGB triple per point expected)"
    )]
    RgbLength { points: usize, rgb: usize },
    /// `attention.len() != points.len() * k`.
    #[error("attention has {got} values but {points} points x k = {k} heads needs {expected} (row-major n x k)")]
    AttentionLength {
        points: usize,
        k: usize,
        got: usize,
        expected: usize,
    },
    /// The grid would not fit in the address space (`size³ * (10 + k)` overflows).
    #[error("voxel grid of {size}^3 voxels x {channels} channels is too large")]
    TooLarge { size: usize, channels: usize },
    /// More points than the `u32` indices of the scratch can address.
    #[error("{points} points is more than the {max} a single voxelisation supports")]
    TooManyPoints { points: usize, max: usize },
    /// Caller-provided output buffer has the wrong length.
    #[error("output buffer has {got} floats, expected {expected} ({channels} channels x {size}^3 voxels)")]
    OutputLength {
        got: usize,
        expected: usize,
        channels: usize,
        size: usize,
    },
}

/// The box being voxelised and the grid's side. Plain data; construct with
/// [`VoxelGridSpec::new`] or [`VoxelGridSpec::cube`] so it is validated (a spec built
/// by hand is re-validated by [`Voxelizer::new`] / [`voxelize`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoxelGridSpec {
    /// Voxels per axis (the grid is `size³`).
    pub size: usize,
    /// Lower corner of the box (world frame, metres); inclusive.
    pub min: [f32; 3],
    /// Upper corner of the box (world frame, metres); exclusive.
    pub max: [f32; 3],
}

impl VoxelGridSpec {
    /// Validated spec: `1 <= size <= MAX_GRID_SIZE`, bounds finite, `max > min` per axis.
    pub fn new(size: usize, min: [f32; 3], max: [f32; 3]) -> Result<Self, VoxelError> {
        let spec = Self { size, min, max };
        spec.validate()?;
        Ok(spec)
    }

    /// Cube of side `2 * half_width` centred on `centre`: VoxAct-B's crop around the
    /// task-relevant object (the half-width is the task's, `TaskKind::crop_half_width`).
    pub fn cube(centre: [f32; 3], half_width: f32, size: usize) -> Result<Self, VoxelError> {
        if !(half_width.is_finite() && half_width > 0.0) || centre.iter().any(|c| !c.is_finite()) {
            return Err(VoxelError::BadCube { centre, half_width });
        }
        let min = [
            centre[0] - half_width,
            centre[1] - half_width,
            centre[2] - half_width,
        ];
        let max = [
            centre[0] + half_width,
            centre[1] + half_width,
            centre[2] + half_width,
        ];
        Self::new(size, min, max)
    }

    /// Check the invariants [`VoxelGridSpec::new`] promises (the fields are public).
    pub fn validate(&self) -> Result<(), VoxelError> {
        if self.size == 0 || self.size > MAX_GRID_SIZE {
            return Err(VoxelError::BadSize {
                size: self.size,
                max: MAX_GRID_SIZE,
            });
        }
        let ok = (0..3).all(|a| {
            self.min[a].is_finite() && self.max[a].is_finite() && self.max[a] > self.min[a]
        });
        if !ok {
            return Err(VoxelError::BadBounds {
                min: self.min,
                max: self.max,
            });
        }
        Ok(())
    }

    /// Voxel edge length per axis, `(max - min) / size` (metres).
    pub fn resolution(&self) -> [f32; 3] {
        let s = self.size as f64;
        [0, 1, 2].map(|a| ((self.max[a] as f64 - self.min[a] as f64) / s) as f32)
    }

    /// World position of a voxel's centre, `min + res * idx + res / 2` (how an argmax
    /// voxel becomes an action translation). Computed in `f64`. Indices are not
    /// range-checked: an index `>= size` extrapolates past `max`.
    pub fn voxel_centre(&self, idx: [usize; 3]) -> [f32; 3] {
        let s = self.size as f64;
        [0, 1, 2].map(|a| {
            let lo = self.min[a] as f64;
            let res = (self.max[a] as f64 - lo) / s;
            (lo + res * (idx[a] as f64 + 0.5)) as f32
        })
    }

    /// Voxel containing `p`, or `None` if `p` is outside the half-open box or not
    /// finite (or the spec is invalid). This is exactly the rule [`voxelize`] applies.
    pub fn voxel_index(&self, p: [f32; 3]) -> Option<[usize; 3]> {
        self.validate().ok()?;
        let ax = AxisMap::new(self);
        ax.index(p).map(|(i, j, k)| [i, j, k])
    }

    /// Number of voxels, `size³` (saturating, for a hand-built invalid spec).
    pub fn voxel_count(&self) -> usize {
        self.size
            .saturating_mul(self.size)
            .saturating_mul(self.size)
    }

    /// Flat voxel index `(ix * size + iy) * size + iz` (offset within one channel), or
    /// `None` if an index is `>= size`.
    pub fn flat_index(&self, idx: [usize; 3]) -> Option<usize> {
        let s = self.size;
        (idx.iter().all(|&i| i < s)).then(|| (idx[0] * s + idx[1]) * s + idx[2])
    }
}

/// Start channel of each block for `k` attention heads (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channels {
    /// First of the 3 RGB channels (always 0).
    pub rgb: usize,
    /// First of the `k` attention channels (always 3).
    pub attention: usize,
    /// First of the 3 mean-xyz channels.
    pub xyz: usize,
    /// First of the 3 normalised grid-position channels.
    pub grid_pos: usize,
    /// The occupancy channel.
    pub occupancy: usize,
    /// Total channel count, `10 + k`.
    pub total: usize,
}

impl Channels {
    /// Channel offsets for `k` attention heads.
    pub const fn for_k(k: usize) -> Self {
        Self {
            rgb: 0,
            attention: 3,
            xyz: 3 + k,
            grid_pos: 6 + k,
            occupancy: 9 + k,
            total: BASE_CHANNELS + k,
        }
    }
}

/// A dense voxel grid: plain data, ready to hand to NumPy as a `(channels, size,
/// size, size)` array.
#[derive(Debug, Clone, PartialEq)]
pub struct VoxelGrid {
    /// The box and side this grid was built for.
    pub spec: VoxelGridSpec,
    /// `10 + n_features`.
    pub channels: usize,
    /// Attention heads `k`.
    pub n_features: usize,
    /// `channels * size³` floats, `[c][ix][iy][iz]` row-major.
    pub data: Vec<f32>,
    /// Points that fell inside the box.
    pub points_used: usize,
    /// Points outside the box or with a non-finite coordinate.
    pub points_dropped: usize,
    /// Voxels with at least one point.
    pub voxels_occupied: usize,
}

impl VoxelGrid {
    /// Channel offsets of this grid.
    pub fn layout(&self) -> Channels {
        Channels::for_k(self.n_features)
    }

    /// One channel as a `size³` slice (`[ix][iy][iz]`), or `None` if out of range.
    pub fn channel(&self, c: usize) -> Option<&[f32]> {
        let v = self.spec.voxel_count();
        if c >= self.channels {
            return None;
        }
        self.data.get(c.checked_mul(v)?..(c + 1).checked_mul(v)?)
    }

    /// Value of channel `c` at voxel `idx`, or `None` if either is out of range.
    pub fn get(&self, c: usize, idx: [usize; 3]) -> Option<f32> {
        self.channel(c)?.get(self.spec.flat_index(idx)?).copied()
    }

    /// All `channels` values of voxel `idx` (strided gather; for tests and debugging).
    pub fn voxel(&self, idx: [usize; 3]) -> Option<Vec<f32>> {
        (0..self.channels).map(|c| self.get(c, idx)).collect()
    }
}

/// Counts from one voxelisation (returned by [`Voxelizer::voxelize_to_slice`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VoxelStats {
    /// Points that fell inside the box.
    pub points_used: usize,
    /// Points outside the box or with a non-finite coordinate.
    pub points_dropped: usize,
    /// Voxels with at least one point.
    pub voxels_occupied: usize,
}

/// Precomputed per-axis constants for the point -> voxel rule.
#[derive(Clone, Copy)]
struct AxisMap {
    min: [f32; 3],
    max: [f32; 3],
    min64: [f64; 3],
    /// `size / (max - min)` per axis, in `f64`.
    scale: [f64; 3],
    last: i32,
}

impl AxisMap {
    fn new(spec: &VoxelGridSpec) -> Self {
        Self {
            min: spec.min,
            max: spec.max,
            min64: spec.min.map(f64::from),
            scale: [0, 1, 2].map(|a| spec.size as f64 / (spec.max[a] as f64 - spec.min[a] as f64)),
            last: spec.size as i32 - 1,
        }
    }

    #[inline(always)]
    fn axis(&self, a: usize, p: f32) -> usize {
        let t = (p as f64 - self.min64[a]) * self.scale[a];
        // `t >= 0` since p >= min, and t <= size <= 512, so truncation == floor and
        // the (cheaper than u64) i32 conversion cannot saturate.
        (t as i32).min(self.last) as usize
    }

    #[inline(always)]
    fn index(&self, p: [f32; 3]) -> Option<(usize, usize, usize)> {
        // Written so NaN fails every comparison (=> dropped).
        let inside = p[0] >= self.min[0]
            && p[0] < self.max[0]
            && p[1] >= self.min[1]
            && p[1] < self.max[1]
            && p[2] >= self.min[2]
            && p[2] < self.max[2];
        inside.then(|| (self.axis(0, p[0]), self.axis(1, p[1]), self.axis(2, p[2])))
    }
}

/// Call `$f::<NF>($args...)` with `NF` a compile-time feature width for common `k`
/// (0..=6 heads: the seed paper uses 1..6), so the per-point/per-voxel loops are fully
/// unrolled with register accumulators; `NF = 0` is the run-time-width fallback.
macro_rules! with_nf {
    ($nf:expr, $f:ident($($arg:expr),* $(,)?)) => {
        match $nf {
            6 => $f::<6>($($arg),*),
            7 => $f::<7>($($arg),*),
            8 => $f::<8>($($arg),*),
            9 => $f::<9>($($arg),*),
            10 => $f::<10>($($arg),*),
            11 => $f::<11>($($arg),*),
            12 => $f::<12>($($arg),*),
            _ => $f::<0>($($arg),*),
        }
    };
}

/// Reusable voxeliser for one spec and one `k`: owns the output grid and the scratch,
/// so repeated calls (every environment step) allocate nothing.
///
/// Algorithm: a counting sort by voxel, then one ordered sweep. The grid is cut into
/// `T` contiguous slabs of whole `(ix, iy)` rows (`T` = rayon threads for large grids,
/// else 1) and the points into `T` chunks:
/// 1. per point chunk (in parallel): flat voxel index of each inside point, appended
///    as a `(voxel, point)` pair to the bucket of the slab it falls in;
/// 2. per slab (in parallel): histogram of its pairs, exclusive prefix sum (also
///    listing the occupied voxels in order), then scatter each point's
///    `[rgb, attention, xyz]` record into voxel order;
/// 3. same task: sweep the slab in memory order in blocks of rows: zero the block in
///    every channel plane, then average each occupied voxel's (now contiguous)
///    records in `f64` and write its channels while the block is in cache.
///
/// Why: a first design scattered sums straight into the grid; its random loads and
/// stores across 11 planes of 500 KB cost ~5 ms. Here the output is written block by
/// block, sequentially per plane (no separate whole-grid zeroing pass), the only random
/// accesses are the histogram's and the scatter's (into per-slab arrays of a few
/// hundred KB), and the sweep is driven by the occupied-voxel list rather than a
/// hard-to-predict "is this voxel empty?" branch per voxel. Slabs share nothing, so
/// the tasks need no synchronisation beyond the one join between steps 1 and 2.
///
/// Deterministic: each voxel's points are summed in increasing point order whatever
/// the number of threads, so the output is bit-identical across thread counts.
#[derive(Debug, Clone)]
pub struct Voxelizer {
    grid: VoxelGrid,
    /// Step-1 output, one per point chunk.
    chunks: Vec<ChunkScratch>,
    /// Histogram -> voxel start offsets -> (after the scatter) voxel end offsets;
    /// `size³`, each slab using its own range.
    off: Vec<u32>,
    /// Occupied voxels (slab-local index), in order, at the start of each slab's range.
    occ: Vec<u32>,
    /// Per slab: features `[rgb(3), attention(k), xyz(3)]` sorted by voxel.
    sorted: Vec<Vec<f32>>,
}

/// Step-1 output of one point chunk: `(flat voxel, point index)` pairs per slab.
#[derive(Debug, Clone, Default)]
struct ChunkScratch {
    /// One buffer per slab, at least as long as the chunk (only grows, so the
    /// branch-free append below never reallocates); the first `len[t]` are valid.
    pairs: Vec<Vec<[u32; 2]>>,
    len: Vec<usize>,
}

/// Below this many voxels, or points, everything runs on the calling thread (a rayon
/// fork/join costs tens of microseconds, more than a small grid's whole job).
const PARALLEL_MIN_VOXELS: usize = 32 * 32 * 32;
const PARALLEL_MIN_POINTS: usize = 4096;
/// Most slabs (parallel tasks). The step-1 buckets take `slabs x points x 8` bytes, so
/// this bounds the scratch on many-core machines; past a few threads the job is
/// memory-bound anyway.
const MAX_SLABS: usize = 8;

impl Voxelizer {
    /// Validate `spec`, allocate the (zeroed) grid and scratch for `k` attention heads.
    pub fn new(spec: VoxelGridSpec, k: usize) -> Result<Self, VoxelError> {
        spec.validate()?;
        let channels = k.checked_add(BASE_CHANNELS).ok_or(VoxelError::TooLarge {
            size: spec.size,
            channels: usize::MAX,
        })?;
        let voxels = spec.voxel_count(); // <= 512³, no overflow
        let len = voxels
            .checked_mul(channels)
            .filter(|&l| l <= isize::MAX as usize / std::mem::size_of::<f32>())
            .ok_or(VoxelError::TooLarge {
                size: spec.size,
                channels,
            })?;
        Ok(Self {
            grid: VoxelGrid {
                spec,
                channels,
                n_features: k,
                data: vec![0.0; len],
                points_used: 0,
                points_dropped: 0,
                voxels_occupied: 0,
            },
            chunks: Vec::new(),
            off: Vec::new(),
            occ: Vec::new(),
            sorted: Vec::new(),
        })
    }

    /// The spec this voxeliser was built for.
    pub fn spec(&self) -> &VoxelGridSpec {
        &self.grid.spec
    }

    /// Attention heads per point.
    pub fn k(&self) -> usize {
        self.grid.n_features
    }

    /// Output length, `(10 + k) * size³`.
    pub fn output_len(&self) -> usize {
        self.grid.data.len()
    }

    /// The grid written by the last [`Voxelizer::voxelize`] (all zeros before the first).
    pub fn grid(&self) -> &VoxelGrid {
        &self.grid
    }

    /// Take the grid out (the scratch is dropped).
    pub fn into_grid(self) -> VoxelGrid {
        self.grid
    }

    /// Voxelise into the owned grid and return it. `points`, `rgb` are one entry per
    /// point; `attention` is `n x k` row-major. On error nothing changes (the previous
    /// grid is kept).
    pub fn voxelize(
        &mut self,
        points: &[[f32; 3]],
        rgb: &[[f32; 3]],
        attention: &[f32],
    ) -> Result<&VoxelGrid, VoxelError> {
        check_inputs(points, rgb, attention, self.grid.n_features)?;
        let mut data = std::mem::take(&mut self.grid.data);
        let stats = self.run(points, rgb, attention, &mut data);
        self.grid.data = data;
        self.grid.points_used = stats.points_used;
        self.grid.points_dropped = stats.points_dropped;
        self.grid.voxels_occupied = stats.voxels_occupied;
        Ok(&self.grid)
    }

    /// Voxelise into a caller-provided buffer of [`Voxelizer::output_len`] floats
    /// (e.g. a NumPy/torch array, to avoid a copy). Every element is overwritten, so
    /// the buffer's prior contents do not matter. The owned grid is left as it was.
    pub fn voxelize_to_slice(
        &mut self,
        points: &[[f32; 3]],
        rgb: &[[f32; 3]],
        attention: &[f32],
        out: &mut [f32],
    ) -> Result<VoxelStats, VoxelError> {
        check_inputs(points, rgb, attention, self.grid.n_features)?;
        if out.len() != self.grid.data.len() {
            return Err(VoxelError::OutputLength {
                got: out.len(),
                expected: self.grid.data.len(),
                channels: self.grid.channels,
                size: self.grid.spec.size,
            });
        }
        Ok(self.run(points, rgb, attention, out))
    }

    /// Steps 1-3 (inputs already validated, `out.len()` correct).
    fn run(
        &mut self,
        points: &[[f32; 3]],
        rgb: &[[f32; 3]],
        attention: &[f32],
        out: &mut [f32],
    ) -> VoxelStats {
        let spec = self.grid.spec;
        let s = spec.size;
        let voxels = spec.voxel_count();
        let k = self.grid.n_features;
        let n = points.len();
        let threads = rayon::current_num_threads().min(MAX_SLABS);
        let par = threads > 1 && voxels >= PARALLEL_MIN_VOXELS && n >= PARALLEL_MIN_POINTS;
        let rows = s * s;
        let rows_per_slab = rows.div_ceil(if par { threads } else { 1 });
        let slab_voxels = rows_per_slab * s;
        let n_slabs = rows.div_ceil(rows_per_slab);
        let chunk_len = n.div_ceil(n_slabs).max(1);
        let n_chunks = n.div_ceil(chunk_len);

        // Scratch sizing: everything only grows, so steady state allocates nothing.
        if self.chunks.len() < n_chunks {
            self.chunks.resize_with(n_chunks, ChunkScratch::default);
        }
        for ch in &mut self.chunks[..n_chunks] {
            if ch.pairs.len() < n_slabs {
                ch.pairs.resize_with(n_slabs, Vec::new);
            }
            for b in &mut ch.pairs[..n_slabs] {
                if b.len() < chunk_len {
                    b.resize(chunk_len, [0, 0]);
                }
            }
            ch.len.clear();
            ch.len.resize(n_slabs, 0);
        }
        if self.sorted.len() < n_slabs {
            self.sorted.resize_with(n_slabs, Vec::new);
        }
        self.off.resize(voxels, 0);
        self.occ.resize(voxels, 0);

        // 1. bucket the inside points by slab.
        let ax = AxisMap::new(&spec);
        let step1 = |(c, ch): (usize, &mut ChunkScratch)| {
            let pts = &points[c * chunk_len..((c + 1) * chunk_len).min(n)];
            bucket_points(&ax, s, slab_voxels, n_slabs, pts, c * chunk_len, ch);
        };
        let chunks = &mut self.chunks[..n_chunks];
        if par {
            chunks.par_iter_mut().enumerate().for_each(step1);
        } else {
            chunks.iter_mut().enumerate().for_each(step1);
        }

        // 2-3. per slab: histogram, prefix sum, scatter, sweep.
        let chunks = &self.chunks[..n_chunks];
        let mut slabs: Vec<Slab<'_>> = self
            .off
            .chunks_mut(slab_voxels)
            .zip(self.occ.chunks_mut(slab_voxels))
            .zip(self.sorted.iter_mut())
            .enumerate()
            .map(|(t, ((off, occ), sorted))| Slab {
                t,
                row0: t * rows_per_slab,
                off,
                occ,
                sorted,
                planes: Vec::with_capacity(self.grid.channels),
            })
            .collect();
        for plane in out.chunks_exact_mut(voxels) {
            for (slab, part) in slabs.iter_mut().zip(plane.chunks_mut(slab_voxels)) {
                slab.planes.push(part);
            }
        }
        let inputs = Inputs {
            points,
            rgb,
            attention,
            k,
        };
        let step23 = |slab: Slab<'_>| with_nf!(6 + k, process_slab(s, inputs, chunks, slab));
        let (used, occupied) = if par {
            slabs
                .into_par_iter()
                .map(step23)
                .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
        } else {
            slabs
                .into_iter()
                .map(step23)
                .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
        };
        VoxelStats {
            points_used: used,
            points_dropped: n - used,
            voxels_occupied: occupied,
        }
    }
}

/// The inputs of one call, for the per-slab step.
#[derive(Clone, Copy)]
struct Inputs<'a> {
    points: &'a [[f32; 3]],
    rgb: &'a [[f32; 3]],
    attention: &'a [f32],
    k: usize,
}

/// One slab's share of the scratch and of the output (every channel plane's part).
struct Slab<'a> {
    t: usize,
    row0: usize,
    off: &'a mut [u32],
    occ: &'a mut [u32],
    sorted: &'a mut Vec<f32>,
    planes: Vec<&'a mut [f32]>,
}

/// Step 1 for one chunk of points (`base` = index of `pts[0]`): append
/// `(flat voxel, point)` to the bucket of the slab the voxel is in. Branch-free append
/// (the buckets are pre-sized to the chunk length).
fn bucket_points(
    ax: &AxisMap,
    s: usize,
    slab_voxels: usize,
    n_slabs: usize,
    pts: &[[f32; 3]],
    base: usize,
    ch: &mut ChunkScratch,
) {
    let ChunkScratch { pairs, len } = ch;
    let slab_voxels = slab_voxels as u32;
    for (j, p) in pts.iter().enumerate() {
        if let Some((ix, iy, iz)) = ax.index(*p) {
            let v = ((ix * s + iy) * s + iz) as u32;
            let t = if n_slabs == 1 {
                0
            } else {
                (v / slab_voxels) as usize
            };
            let l = &mut len[t];
            pairs[t][*l] = [v, (base + j) as u32];
            *l += 1;
        }
    }
}

/// Steps 2-3 for one slab. Returns (points used, voxels occupied). `NF` is `6 + k`,
/// or 0 for "use `k` at run time" (see `with_nf!`).
#[inline(never)]
fn process_slab<const NF: usize>(
    s: usize,
    inp: Inputs<'_>,
    chunks: &[ChunkScratch],
    slab: Slab<'_>,
) -> (usize, usize) {
    let nf = if NF == 0 { 6 + inp.k } else { NF };
    let k = nf - 6;
    let Slab {
        t,
        row0,
        off,
        occ,
        sorted,
        planes,
    } = slab;
    let v0 = (row0 * s) as u32; // flat index of this slab's first voxel
    let buckets = || chunks.iter().map(|ch| &ch.pairs[t][..ch.len[t]]);

    // Histogram.
    off.fill(0);
    let mut used = 0usize;
    for b in buckets() {
        used += b.len();
        for &[v, _] in b {
            off[(v - v0) as usize] += 1;
        }
    }
    // Exclusive prefix sum, listing the occupied voxels branch-free (always write at
    // `n_occ`, advance only if occupied).
    let mut run = 0u32;
    let mut n_occ = 0usize;
    for (lv, o) in off.iter_mut().enumerate() {
        let c = *o;
        occ[n_occ] = lv as u32;
        n_occ += (c != 0) as usize;
        *o = run;
        run += c;
    }
    // Scatter the records into voxel order; afterwards off[lv] = end of voxel lv's
    // records. Copying the features (not just point ids) lets the sweep read them
    // sequentially: random loads there would stall, random stores here do not.
    // No clear(): every record below `used` is written, so only growth is zeroed.
    sorted.resize(used * nf, 0.0);
    for b in buckets() {
        for &[v, i] in b {
            let o = &mut off[(v - v0) as usize];
            let slot = *o as usize;
            *o += 1;
            let i = i as usize;
            let rec = &mut sorted[slot * nf..(slot + 1) * nf];
            let (c, p) = (inp.rgb[i], inp.points[i]);
            rec[0] = c[0];
            rec[1] = c[1];
            rec[2] = c[2];
            // Constant length for specialised NF, so this is inlined, not a memcpy.
            rec[3..3 + k].copy_from_slice(&inp.attention[i * k..(i + 1) * k]);
            rec[3 + k] = p[0];
            rec[4 + k] = p[1];
            rec[5 + k] = p[2];
        }
    }
    sweep::<NF>(s, k, &occ[..n_occ], off, sorted, row0, planes);
    (used, n_occ)
}

/// Step 3 for one slab: rows `row0..` (one row = the `size` voxels of one `(ix, iy)`),
/// written into `planes` (one part per channel, a whole number of rows). `occ` are
/// the occupied voxels (slab-local, in order), `off[lv]` one past voxel lv's last
/// record in `sorted`. Driving the loop by the occupied list (not by testing every
/// voxel) avoids a badly predicted branch per voxel.
fn sweep<const NF: usize>(
    s: usize,
    k: usize,
    occ: &[u32],
    off: &[u32],
    sorted: &[f32],
    row0: usize,
    mut planes: Vec<&mut [f32]>,
) {
    let nf = if NF == 0 { 6 + k } else { NF }; // averaged features: rgb, attention, xyz
    let ch = Channels::for_k(nf - 6);
    let n_rows = planes.first().map_or(0, |p| p.len() / s);
    let sf = s as f32;
    let mut sums_dyn = vec![0.0f64; if NF == 0 { nf } else { 0 }];
    // Blocks of whole rows, ~BLOCK voxels: zero the block in every plane (a streaming
    // memset; this is what makes empty voxels 0 in every channel), then write its
    // occupied voxels while those lines are still in cache.
    const BLOCK: usize = 512; // 11 channels x 512 x 4 B = 22 KB: stays in L1
    let rows_per_block = (BLOCK / s).max(1);
    let mut j = 0usize;
    let mut start = 0u32;
    let mut r = 0usize;
    while r < n_rows {
        let rb = (r + rows_per_block).min(n_rows);
        for plane in planes.iter_mut() {
            plane[r * s..rb * s].fill(0.0);
        }
        for rr in r..rb {
            let row = row0 + rr;
            let (ix, iy) = (row / s, row % s);
            let (gx, gy) = (ix as f32 / sf, iy as f32 / sf);
            let lv_end = (rr + 1) * s;
            while j < occ.len() && (occ[j] as usize) < lv_end {
                let lv = occ[j] as usize;
                let iz = lv + s - lv_end;
                let end = off[lv];
                let recs = &sorted[start as usize * nf..end as usize * nf];
                start = end;
                j += 1;
                if NF != 0 && recs.len() == NF {
                    // One point (the common case): its mean is itself, bit for bit
                    // what the f64 path below would give, without the conversions.
                    for q in 0..NF {
                        planes[q][lv] = recs[q];
                    }
                } else {
                    let inv = 1.0 / (recs.len() / nf) as f64;
                    if NF != 0 {
                        let mut sums = [0.0f64; NF];
                        for rec in recs.chunks_exact(NF) {
                            for q in 0..NF {
                                sums[q] += rec[q] as f64;
                            }
                        }
                        for q in 0..NF {
                            planes[q][lv] = (sums[q] * inv) as f32;
                        }
                    } else {
                        sums_dyn.fill(0.0);
                        for rec in recs.chunks_exact(nf) {
                            for (dst, &x) in sums_dyn.iter_mut().zip(rec) {
                                *dst += x as f64;
                            }
                        }
                        for (q, &x) in sums_dyn.iter().enumerate() {
                            planes[q][lv] = (x * inv) as f32;
                        }
                    }
                }
                planes[ch.grid_pos][lv] = gx;
                planes[ch.grid_pos + 1][lv] = gy;
                planes[ch.grid_pos + 2][lv] = iz as f32 / sf;
                planes[ch.occupancy][lv] = 1.0;
            }
        }
        r = rb;
    }
}

/// Most points per call: point ids and per-voxel counts are `u32`.
const MAX_POINTS: usize = u32::MAX as usize - 1;

fn check_inputs(
    points: &[[f32; 3]],
    rgb: &[[f32; 3]],
    attention: &[f32],
    k: usize,
) -> Result<(), VoxelError> {
    let n = points.len();
    if n > MAX_POINTS {
        return Err(VoxelError::TooManyPoints {
            points: n,
            max: MAX_POINTS,
        });
    }
    if rgb.len() != n {
        return Err(VoxelError::RgbLength {
            points: n,
            rgb: rgb.len(),
        });
    }
    // n * k cannot overflow meaningfully for real inputs, but do not panic on it.
    let expected = n.checked_mul(k);
    if expected != Some(attention.len()) {
        return Err(VoxelError::AttentionLength {
            points: n,
            k,
            got: attention.len(),
            expected: expected.unwrap_or(usize::MAX),
        });
    }
    Ok(())
}

/// One-shot voxelisation: `points` and `rgb` one entry per point (`rgb` in `[0, 1]`),
/// `attention` `n x k` row-major. Returns a fresh grid; for repeated calls prefer a
/// [`Voxelizer`], which reuses its buffers (this allocates ~6 MB of output and scratch
/// per call at 50³, and the page faults on first touch cost ~0.3-0.5 ms).
pub fn voxelize(
    spec: &VoxelGridSpec,
    points: &[[f32; 3]],
    rgb: &[[f32; 3]],
    attention: &[f32],
    k: usize,
) -> Result<VoxelGrid, VoxelError> {
    spec.validate()?;
    // Check inputs before allocating the grid.
    check_inputs(points, rgb, attention, k)?;
    let mut vx = Voxelizer::new(*spec, k)?;
    vx.voxelize(points, rgb, attention)?;
    Ok(vx.into_grid())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn unit_spec(size: usize) -> VoxelGridSpec {
        VoxelGridSpec::new(size, [0.0; 3], [1.0; 3]).unwrap()
    }

    fn close(a: f32, b: f64) -> bool {
        (a as f64 - b).abs() <= 1e-6 * b.abs().max(1e-3)
    }

    /// Straightforward dense reference: f64 sums over every voxel, divide, build output.
    fn reference(
        spec: &VoxelGridSpec,
        pts: &[[f32; 3]],
        rgb: &[[f32; 3]],
        att: &[f32],
        k: usize,
    ) -> (Vec<f64>, usize, usize) {
        let s = spec.size;
        let v = s * s * s;
        let nf = 6 + k;
        let mut sums = vec![0.0f64; v * nf];
        let mut cnt = vec![0usize; v];
        let mut dropped = 0;
        for (i, p) in pts.iter().enumerate() {
            let inside = (0..3).all(|a| p[a] >= spec.min[a] && p[a] < spec.max[a]);
            if !inside {
                dropped += 1;
                continue;
            }
            let idx: Vec<usize> = (0..3)
                .map(|a| {
                    let t = (p[a] as f64 - spec.min[a] as f64)
                        / (spec.max[a] as f64 - spec.min[a] as f64);
                    ((t * s as f64).floor() as usize).min(s - 1)
                })
                .collect();
            let f = (idx[0] * s + idx[1]) * s + idx[2];
            cnt[f] += 1;
            let mut feat: Vec<f64> = rgb[i].iter().map(|&x| x as f64).collect();
            feat.extend(att[i * k..(i + 1) * k].iter().map(|&x| x as f64));
            feat.extend(p.iter().map(|&x| x as f64));
            for (c, x) in feat.into_iter().enumerate() {
                sums[f * nf + c] += x;
            }
        }
        let ch = 10 + k;
        let mut out = vec![0.0f64; ch * v];
        for ix in 0..s {
            for iy in 0..s {
                for iz in 0..s {
                    let f = (ix * s + iy) * s + iz;
                    if cnt[f] == 0 {
                        continue;
                    }
                    for c in 0..nf {
                        out[c * v + f] = sums[f * nf + c] / cnt[f] as f64;
                    }
                    out[(6 + k) * v + f] = ix as f64 / s as f64;
                    out[(7 + k) * v + f] = iy as f64 / s as f64;
                    out[(8 + k) * v + f] = iz as f64 / s as f64;
                    out[(9 + k) * v + f] = 1.0;
                }
            }
        }
        (out, pts.len() - dropped, dropped)
    }

    fn assert_matches(grid: &VoxelGrid, expected: &[f64]) {
        assert_eq!(grid.data.len(), expected.len());
        for (i, (&a, &b)) in grid.data.iter().zip(expected).enumerate() {
            if b == 0.0 {
                assert_eq!(a, 0.0, "element {i}: expected exact zero");
            } else {
                assert!(close(a, b), "element {i}: got {a}, expected {b}");
            }
        }
    }

    fn random_cloud(
        rng: &mut ChaCha8Rng,
        n: usize,
        k: usize,
        lo: f32,
        hi: f32,
    ) -> (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<f32>) {
        let pts: Vec<[f32; 3]> = (0..n)
            .map(|_| {
                [
                    rng.random_range(lo..hi),
                    rng.random_range(lo..hi),
                    rng.random_range(lo..hi),
                ]
            })
            .collect();
        let rgb: Vec<[f32; 3]> = (0..n)
            .map(|_| [rng.random(), rng.random(), rng.random()])
            .collect();
        let att: Vec<f32> = (0..n * k).map(|_| rng.random()).collect();
        (pts, rgb, att)
    }

    #[test]
    fn voxel_hand_made_means_and_empty_zeros() {
        // 4³ grid over the unit cube: voxel edge 0.25.
        let spec = unit_spec(4);
        let pts = [[0.1, 0.1, 0.1], [0.2, 0.05, 0.15], [0.6, 0.3, 0.9]];
        let rgb = [[1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [0.2, 0.4, 0.6]];
        let att = [0.2, 0.6, 1.0];
        let g = voxelize(&spec, &pts, &rgb, &att, 1).unwrap();
        assert_eq!(g.channels, 11);
        assert_eq!(g.n_features, 1);
        assert_eq!(g.data.len(), 11 * 64);
        assert_eq!(
            (g.points_used, g.points_dropped, g.voxels_occupied),
            (3, 0, 2)
        );

        // Voxel (0,0,0): the mean of the first two points.
        let v0 = g.voxel([0, 0, 0]).unwrap();
        let want0 = [0.5, 0.5, 0.5, 0.4, 0.15, 0.075, 0.125, 0.0, 0.0, 0.0, 1.0];
        for (c, (&a, &b)) in v0.iter().zip(&want0).enumerate() {
            assert!((a - b).abs() < 1e-7, "channel {c}: {a} vs {b}");
        }
        // Voxel (2,1,3): the single third point; grid position = index / size.
        let v1 = g.voxel([2, 1, 3]).unwrap();
        let want1 = [0.2, 0.4, 0.6, 1.0, 0.6, 0.3, 0.9, 0.5, 0.25, 0.75, 1.0];
        for (c, (&a, &b)) in v1.iter().zip(&want1).enumerate() {
            assert!((a - b).abs() < 1e-7, "channel {c}: {a} vs {b}");
        }
        // Every other voxel is zero in every channel (grid position and occupancy too).
        for ix in 0..4 {
            for iy in 0..4 {
                for iz in 0..4 {
                    if [ix, iy, iz] == [0, 0, 0] || [ix, iy, iz] == [2, 1, 3] {
                        continue;
                    }
                    assert!(
                        g.voxel([ix, iy, iz]).unwrap().iter().all(|&x| x == 0.0),
                        "voxel {ix},{iy},{iz}"
                    );
                }
            }
        }
        // Occupancy sums to the occupied count.
        let occ: f32 = g.channel(g.layout().occupancy).unwrap().iter().sum();
        assert_eq!(occ, 2.0);
    }

    #[test]
    fn voxel_layout_is_channel_first_row_major() {
        let spec = unit_spec(5);
        // Single point in voxel (1, 2, 3): flat = (1*5 + 2)*5 + 3 = 38.
        let g = voxelize(&spec, &[[0.3, 0.5, 0.7]], &[[0.1, 0.2, 0.3]], &[], 0).unwrap();
        let vox = 125;
        let f = 38;
        assert_eq!(spec.flat_index([1, 2, 3]), Some(f));
        assert_eq!(spec.flat_index([1, 5, 3]), None);
        assert_eq!(g.data[f], 0.1); // R
        assert_eq!(g.data[2 * vox + f], 0.3); // B
        assert_eq!(g.data[3 * vox + f], 0.3); // x (k = 0: xyz starts at 3)
        assert_eq!(g.data[5 * vox + f], 0.7); // z
        assert_eq!(g.data[6 * vox + f], 1.0 / 5.0);
        assert_eq!(g.data[7 * vox + f], 2.0 / 5.0);
        assert_eq!(g.data[8 * vox + f], 3.0 / 5.0);
        assert_eq!(g.data[9 * vox + f], 1.0);
        assert_eq!(g.data.iter().filter(|&&x| x != 0.0).count(), 10);
    }

    #[test]
    fn voxel_grid_position_channels() {
        let s = 7;
        let spec = VoxelGridSpec::new(s, [-1.0, 2.0, 0.5], [1.0, 3.0, 0.9]).unwrap();
        let mut pts = Vec::new();
        let mut idxs = Vec::new();
        for i in 0..s {
            let idx = [i, (i * 3) % s, s - 1 - i];
            idxs.push(idx);
            pts.push(spec.voxel_centre(idx));
        }
        let rgb = vec![[0.5; 3]; pts.len()];
        let g = voxelize(&spec, &pts, &rgb, &[], 0).unwrap();
        assert_eq!(g.voxels_occupied, s);
        let ch = g.layout();
        for idx in idxs {
            assert_eq!(spec.voxel_index(spec.voxel_centre(idx)), Some(idx));
            for a in 0..3 {
                assert_eq!(
                    g.get(ch.grid_pos + a, idx).unwrap(),
                    idx[a] as f32 / s as f32
                );
            }
        }
        // Max value is (size - 1) / size.
        let gp = g.channel(ch.grid_pos).unwrap();
        let max = gp.iter().cloned().fold(0.0f32, f32::max);
        assert_eq!(max, (s - 1) as f32 / s as f32);
    }

    #[test]
    fn voxel_boundary_outside_and_nonfinite_dropped() {
        let spec = unit_spec(10);
        let below_max = 1.0f32.next_down_compat();
        let pts = [
            [0.0, 0.0, 0.0],                   // on min face: kept, voxel 0
            [below_max, below_max, below_max], // just inside max: last voxel
            [1.0, 0.5, 0.5],                   // on max face: dropped (half-open)
            [0.5, 1.0, 0.5],
            [0.5, 0.5, 1.0],
            [-1e-7, 0.5, 0.5], // just below min
            [0.5, 2.0, 0.5],   // outside
            [f32::NAN, 0.5, 0.5],
            [0.5, f32::INFINITY, 0.5],
            [0.5, 0.5, f32::NEG_INFINITY],
            [0.55, 0.55, 0.55], // inside
        ];
        let rgb = vec![[1.0; 3]; pts.len()];
        let att: Vec<f32> = (0..pts.len()).map(|i| i as f32).collect();
        let g = voxelize(&spec, &pts, &rgb, &att, 1).unwrap();
        assert_eq!(g.points_used, 3);
        assert_eq!(g.points_dropped, 8);
        assert_eq!(g.voxels_occupied, 3);
        let occ = g.layout().occupancy;
        assert_eq!(g.get(occ, [0, 0, 0]), Some(1.0));
        assert_eq!(g.get(occ, [9, 9, 9]), Some(1.0));
        assert_eq!(g.get(occ, [5, 5, 5]), Some(1.0));
        assert_eq!(g.get(3, [5, 5, 5]), Some(10.0)); // attention of the last point
        assert!(g.data.iter().all(|x| x.is_finite()));
        assert_eq!(spec.voxel_index([1.0, 0.5, 0.5]), None);
        assert_eq!(spec.voxel_index([f32::NAN, 0.5, 0.5]), None);
        assert_eq!(spec.voxel_index([0.0, 0.0, below_max]), Some([0, 0, 9]));
    }

    /// `f32::next_down` is newer than our MSRV.
    trait NextDown {
        fn next_down_compat(self) -> Self;
    }
    impl NextDown for f32 {
        fn next_down_compat(self) -> Self {
            f32::from_bits(self.to_bits() - 1)
        }
    }

    #[test]
    fn voxel_k0_and_k3_channels() {
        let spec = unit_spec(2);
        let pts = [[0.1, 0.1, 0.1], [0.2, 0.2, 0.2], [0.9, 0.9, 0.9]];
        let rgb = [[0.0; 3], [1.0; 3], [0.5; 3]];
        let g0 = voxelize(&spec, &pts, &rgb, &[], 0).unwrap();
        assert_eq!(g0.channels, 10);
        assert_eq!(g0.data.len(), 10 * 8);
        assert_eq!(
            g0.layout(),
            Channels {
                rgb: 0,
                attention: 3,
                xyz: 3,
                grid_pos: 6,
                occupancy: 9,
                total: 10
            }
        );
        assert_eq!(
            g0.voxel([0, 0, 0]).unwrap(),
            vec![0.5, 0.5, 0.5, 0.15, 0.15, 0.15, 0.0, 0.0, 0.0, 1.0]
        );

        let att = [1.0, 2.0, 3.0, 3.0, 4.0, 5.0, 0.25, 0.5, 0.75];
        let g3 = voxelize(&spec, &pts, &rgb, &att, 3).unwrap();
        assert_eq!(g3.channels, 13);
        assert_eq!(g3.layout().occupancy, 12);
        let v = g3.voxel([0, 0, 0]).unwrap();
        assert_eq!(&v[3..6], &[2.0, 3.0, 4.0]);
        assert_eq!(&v[9..13], &[0.0, 0.0, 0.0, 1.0]);
        let v = g3.voxel([1, 1, 1]).unwrap();
        assert_eq!(
            v,
            vec![0.5, 0.5, 0.5, 0.25, 0.5, 0.75, 0.9, 0.9, 0.9, 0.5, 0.5, 0.5, 1.0]
        );
        // Same RGB / xyz / position / occupancy blocks as k = 0.
        for c in 0..3 {
            assert_eq!(g0.channel(c), g3.channel(c));
        }
        for c in 3..10 {
            assert_eq!(g0.channel(c), g3.channel(c + 3));
        }
    }

    #[test]
    fn voxel_random_matches_reference() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let cases = [
            // (size, min, max, n, k, sample range) -- ranges overshoot so some points drop.
            (50, [-0.4f32; 3], [0.4f32; 3], 20_000, 1, (-0.5f32, 0.5f32)),
            (8, [0.0, -1.0, 2.0], [1.0, 0.5, 2.3], 5_000, 3, (-1.2, 2.4)), // dense: many points per voxel
            (13, [-0.3; 3], [0.3; 3], 3_000, 0, (-0.35, 0.35)),
            (1, [0.0; 3], [1.0; 3], 500, 2, (-0.2, 1.2)),
            // k = 7: run-time feature width; 33³ >= the parallel threshold, 33² rows is
            // odd so the sweep's split is uneven.
            (
                33,
                [-0.5, 0.0, 0.2],
                [0.5, 0.6, 1.0],
                30_000,
                7,
                (-0.6, 1.1),
            ),
            (40, [0.0; 3], [0.1; 3], 60_000, 1, (-0.01, 0.06)), // clustered in one corner
        ];
        for (size, min, max, n, k, (lo, hi)) in cases {
            let spec = VoxelGridSpec::new(size, min, max).unwrap();
            let (mut pts, rgb, att) = random_cloud(&mut rng, n, k, lo, hi);
            pts[3][1] = f32::NAN;
            let (want, used, dropped) = reference(&spec, &pts, &rgb, &att, k);
            let g = voxelize(&spec, &pts, &rgb, &att, k).unwrap();
            assert_eq!(
                (g.points_used, g.points_dropped),
                (used, dropped),
                "size {size}"
            );
            assert!(dropped > 0);
            assert_matches(&g, &want);
        }
    }

    #[test]
    fn voxel_reuse_matches_fresh() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let spec = VoxelGridSpec::cube([0.1, -0.2, 0.9], 0.4, 20).unwrap();
        let k = 2;
        let mut vx = Voxelizer::new(spec, k).unwrap();
        assert!(vx.grid().data.iter().all(|&x| x == 0.0));
        let mut out = vec![f32::NAN; vx.output_len()]; // dirty on purpose
        let mut last = None;
        for round in 0..5 {
            // Shrinking and moving clouds, so stale voxels would show up if not cleared.
            let n = 4000 / (round + 1);
            let (mut pts, rgb, att) = random_cloud(&mut rng, n, k, -0.3, 0.5 + 0.2 * round as f32);
            for p in &mut pts {
                p[2] += 0.9;
            }
            let (want, used, dropped) = reference(&spec, &pts, &rgb, &att, k);
            let g = vx.voxelize(&pts, &rgb, &att).unwrap();
            assert_eq!((g.points_used, g.points_dropped), (used, dropped));
            assert_matches(g, &want);
            assert_eq!(*g, voxelize(&spec, &pts, &rgb, &att, k).unwrap());
            let stats = vx.voxelize_to_slice(&pts, &rgb, &att, &mut out).unwrap();
            assert_eq!(out, vx.grid().data);
            assert_eq!(stats.points_used, used);
            assert_eq!(stats.voxels_occupied, vx.grid().voxels_occupied);
            last = Some(vx.grid().clone());
        }
        // An error leaves the previous grid in place.
        let err = vx.voxelize(&[[0.0; 3]], &[], &[]).unwrap_err();
        assert_eq!(err, VoxelError::RgbLength { points: 1, rgb: 0 });
        assert_eq!(Some(vx.grid().clone()), last);
        // Empty input: all zeros.
        let g = vx.voxelize(&[], &[], &[]).unwrap();
        assert_eq!(
            (g.points_used, g.points_dropped, g.voxels_occupied),
            (0, 0, 0)
        );
        assert!(g.data.iter().all(|&x| x == 0.0));
        // Growing again after shrinking (scratch buffers are resized, not cleared).
        let (pts, rgb, att) = random_cloud(&mut rng, 6000, k, -0.3, 0.5);
        let fresh = voxelize(&spec, &pts, &rgb, &att, k).unwrap();
        assert_eq!(*vx.voxelize(&pts, &rgb, &att).unwrap(), fresh);
    }

    #[test]
    fn voxel_thread_count_does_not_change_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let spec = VoxelGridSpec::cube([0.0, 0.0, 0.5], 0.4, 50).unwrap();
        // Clustered cloud, so many voxels hold several points (summation order matters).
        let (pts, rgb, att) = random_cloud(&mut rng, 49_152, 1, -0.1, 0.1);
        let pts: Vec<[f32; 3]> = pts.iter().map(|p| [p[0], p[1], p[2] + 0.5]).collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| voxelize(&spec, &pts, &rgb, &att, 1).unwrap())
        };
        let one = run(1);
        let (want, _, _) = reference(&spec, &pts, &rgb, &att, 1);
        assert_matches(&one, &want);
        for threads in [2, 3, 5] {
            assert_eq!(run(threads), one, "{threads} threads");
        }
    }

    /// One voxeliser reused at 50³ (the parallel path) while the thread count, and with it
    /// the slabs, changes between calls, on clouds that move: each call's grid is a fresh
    /// voxeliser's (no scratch of one partition leaks into the next).
    #[test]
    fn voxel_reuse_across_thread_counts_matches_fresh() {
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let spec = VoxelGridSpec::cube([0.0, 0.0, 0.5], 0.4, 50).unwrap();
        let mut vx = Voxelizer::new(spec, 1).unwrap();
        for (round, threads) in [2, 1, 3, 2, 5, 1].into_iter().enumerate() {
            let (pts, rgb, att) = random_cloud(
                &mut rng,
                30_000 + 4_000 * round,
                1,
                -0.3,
                0.1 + 0.05 * round as f32,
            );
            let pts: Vec<[f32; 3]> = pts.iter().map(|p| [p[0], p[1], p[2] + 0.5]).collect();
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let reused = pool.install(|| vx.voxelize(&pts, &rgb, &att).unwrap().clone());
            assert_eq!(
                reused,
                voxelize(&spec, &pts, &rgb, &att, 1).unwrap(),
                "round {round}"
            );
        }
    }

    #[test]
    fn voxel_spec_helpers() {
        let spec = VoxelGridSpec::cube([0.5, 0.0, 1.0], 0.3, DEFAULT_GRID_SIZE).unwrap();
        assert_eq!(spec.min, [0.5f32 - 0.3, 0.0 - 0.3, 1.0 - 0.3]);
        assert_eq!(spec.max, [0.5f32 + 0.3, 0.0 + 0.3, 1.0 + 0.3]);
        assert_eq!(spec.size, 50);
        let res = spec.resolution();
        for r in res {
            assert!((r - 0.012).abs() < 1e-6);
        }
        let c = spec.voxel_centre([0, 25, 49]);
        assert!((c[0] - 0.206).abs() < 1e-6);
        assert!((c[1] - 0.006).abs() < 1e-6);
        assert!((c[2] - 1.294).abs() < 1e-6);
        assert_eq!(spec.voxel_count(), 125_000);
        let vx = Voxelizer::new(spec, 1).unwrap();
        assert_eq!(vx.output_len(), 11 * 125_000);
        assert_eq!((vx.k(), vx.spec()), (1, &spec));
        let g = vx.grid();
        assert_eq!(g.channel(11), None);
        assert_eq!(g.get(0, [50, 0, 0]), None);
    }

    #[test]
    fn voxel_bad_inputs() {
        let b = |min, max| VoxelGridSpec::new(4, min, max).unwrap_err();
        assert_eq!(
            VoxelGridSpec::new(0, [0.0; 3], [1.0; 3]),
            Err(VoxelError::BadSize { size: 0, max: 512 })
        );
        assert_eq!(
            VoxelGridSpec::new(513, [0.0; 3], [1.0; 3]),
            Err(VoxelError::BadSize {
                size: 513,
                max: 512
            })
        );
        assert!(VoxelGridSpec::new(512, [0.0; 3], [1.0; 3]).is_ok());
        assert!(matches!(
            b([0.0; 3], [1.0, 0.0, 1.0]),
            VoxelError::BadBounds { .. }
        ));
        assert!(matches!(
            b([0.0; 3], [1.0, -1.0, 1.0]),
            VoxelError::BadBounds { .. }
        ));
        assert!(matches!(
            b([f32::NAN, 0.0, 0.0], [1.0; 3]),
            VoxelError::BadBounds { .. }
        ));
        assert!(matches!(
            b([0.0; 3], [1.0, 1.0, f32::INFINITY]),
            VoxelError::BadBounds { .. }
        ));
        for hw in [0.0, -0.1, f32::NAN, f32::INFINITY] {
            assert!(matches!(
                VoxelGridSpec::cube([0.0; 3], hw, 50),
                Err(VoxelError::BadCube { .. })
            ));
        }
        assert!(matches!(
            VoxelGridSpec::cube([f32::NAN, 0.0, 0.0], 0.4, 50),
            Err(VoxelError::BadCube { .. })
        ));
        assert!(matches!(
            VoxelGridSpec::cube([0.0; 3], 0.4, 0),
            Err(VoxelError::BadSize { .. })
        ));
        // Tiny half-width at a large coordinate collapses the box: caught by new().
        assert!(matches!(
            VoxelGridSpec::cube([1e8, 0.0, 0.0], 1e-3, 50),
            Err(VoxelError::BadBounds { .. })
        ));

        // Hand-built invalid spec is re-validated.
        let bad = VoxelGridSpec {
            size: 0,
            min: [0.0; 3],
            max: [1.0; 3],
        };
        assert!(matches!(
            voxelize(&bad, &[], &[], &[], 1),
            Err(VoxelError::BadSize { .. })
        ));
        assert!(matches!(
            Voxelizer::new(bad, 1),
            Err(VoxelError::BadSize { .. })
        ));

        let spec = unit_spec(4);
        let pts = [[0.5; 3]; 3];
        let rgb = [[0.5; 3]; 3];
        let e = voxelize(&spec, &pts, &rgb[..2], &[0.0; 3], 1).unwrap_err();
        assert_eq!(e, VoxelError::RgbLength { points: 3, rgb: 2 });
        assert!(
            e.to_string()
                .contains("rgb has 2 entries but there are 3 points"),
            "{e}"
        );
        let e = voxelize(&spec, &pts, &rgb, &[0.0; 5], 2).unwrap_err();
        assert_eq!(
            e,
            VoxelError::AttentionLength {
                points: 3,
                k: 2,
                got: 5,
                expected: 6
            }
        );
        assert!(
            e.to_string().contains("5 values") && e.to_string().contains("needs 6"),
            "{e}"
        );
        assert!(matches!(
            voxelize(&spec, &pts, &rgb, &[0.0; 3], 0),
            Err(VoxelError::AttentionLength { .. })
        ));
        let mut vx = Voxelizer::new(spec, 1).unwrap();
        let mut out = vec![0.0; 10];
        let e = vx
            .voxelize_to_slice(&pts, &rgb, &[0.0; 3], &mut out)
            .unwrap_err();
        assert_eq!(
            e,
            VoxelError::OutputLength {
                got: 10,
                expected: 11 * 64,
                channels: 11,
                size: 4
            }
        );
        assert!(matches!(
            Voxelizer::new(spec, usize::MAX),
            Err(VoxelError::TooLarge { .. })
        ));
        assert!(matches!(
            Voxelizer::new(spec, usize::MAX / 8),
            Err(VoxelError::TooLarge { .. })
        ));
    }
}
