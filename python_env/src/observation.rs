//! The observation builder without a `Sim`: stored camera images (with their
//! intrinsics and extrinsics) + attention maps + voxel bounds -> the env's voxel
//! grid, through the same back-projection, attention lookup and voxeliser the
//! env uses (`env_core::camera::back_project`, `env_core::observation::CloudVoxelizer`).
//! Training rebuilds observations from a dataset with it; the pure `voxelize`
//! function is the voxeliser alone (points + features + bounds -> grid).

use env_core::camera::{back_project_into, Intrinsics, PointCloud};
use env_core::observation::CloudVoxelizer;
use env_core::voxel::{self, VoxelGridSpec, BASE_CHANNELS};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use numpy::{
    PyArray4, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3, PyReadonlyArray4,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use rayon::prelude::*;

fn err(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// `(2, 3)` float32 bounds (min row, max row) and a side -> the grid spec.
fn grid_spec(bounds: &PyReadonlyArray2<'_, f32>, size: usize) -> PyResult<VoxelGridSpec> {
    if bounds.shape() != [2, 3] {
        return Err(err(format!(
            "bounds must have shape (2, 3) (min, max), got {:?}",
            bounds.shape()
        )));
    }
    let b = bounds.as_array();
    let min = [b[[0, 0]], b[[0, 1]], b[[0, 2]]];
    let max = [b[[1, 0]], b[[1, 1]], b[[1, 2]]];
    VoxelGridSpec::new(size, min, max).map_err(|e| err(format!("bad voxel grid: {e}")))
}

/// A 4 x 4 rigid transform (rotation orthonormal to 1e-6, last row 0 0 0 1).
fn rigid(m: &[[f64; 4]; 4], what: &str) -> PyResult<(Matrix3<f64>, Vector3<f64>)> {
    if let Some((i, v)) = m.iter().flatten().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(err(format!(
            "{what}: element {i} is {v}: values must be finite"
        )));
    }
    let r = Matrix3::from_fn(|i, j| m[i][j]);
    let t = Vector3::new(m[0][3], m[1][3], m[2][3]);
    let orthonormal = (r.transpose() * r - Matrix3::identity()).abs().max() < 1e-6
        && (r.determinant() - 1.0).abs() < 1e-6;
    let last_row = m[3] == [0.0, 0.0, 0.0, 1.0];
    if !orthonormal || !last_row {
        return Err(err(format!(
            "{what} must be a rigid transform (orthonormal rotation, last row 0 0 0 1), got {m:?}"
        )));
    }
    Ok((r, t))
}

fn matrix4(a: &[f64]) -> [[f64; 4]; 4] {
    std::array::from_fn(|r| std::array::from_fn(|c| a[4 * r + c]))
}

/// Rebuilds voxel observations from stored camera data; keeps its scratch and
/// output buffers between calls (one per worker).
#[pyclass(name = "ObservationBuilder", module = "bimanual._native")]
#[derive(Default)]
pub struct PyObservationBuilder {
    inner: CloudVoxelizer,
    /// The last call's point clouds: their buffers are reused.
    clouds: Vec<PointCloud>,
}

#[pymethods]
impl PyObservationBuilder {
    #[new]
    fn new() -> Self {
        Self::default()
    }

    /// The env's voxel grid from `n` cameras' images: rgb (n, H, W, 3) uint8, depth
    /// (n, H, W) float32 metres (0 = no hit), intrinsics (n, 3, 3), extrinsics (n, 4, 4)
    /// world-from-camera (as `Sim.render_cameras` gives them), bounds (2, 3) float32,
    /// `size` voxels per side, attention (n, k, H, W) float32 or None, and an optional
    /// rigid `transform` (4, 4) applied to every world point before voxelising (SE(3)
    /// augmentation). Returns (10 + k, size, size, size) float32.
    #[pyo3(signature = (rgb, depth, intrinsics, extrinsics, bounds, size, attention = None, transform = None))]
    #[allow(clippy::too_many_arguments)]
    fn build<'py>(
        &mut self,
        py: Python<'py>,
        rgb: PyReadonlyArray4<'py, u8>,
        depth: PyReadonlyArray3<'py, f32>,
        intrinsics: PyReadonlyArray3<'py, f64>,
        extrinsics: PyReadonlyArray3<'py, f64>,
        bounds: PyReadonlyArray2<'py, f32>,
        size: usize,
        attention: Option<PyReadonlyArray4<'py, f32>>,
        transform: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray4<f32>>> {
        let [n, h, w] = <[usize; 3]>::try_from(depth.shape()).expect("3-d");
        if n == 0 {
            return Err(err("no cameras: depth has shape (0, H, W)"));
        }
        if rgb.shape() != [n, h, w, 3] {
            return Err(err(format!(
                "rgb must have shape ({n}, {h}, {w}, 3) like depth, got {:?}",
                rgb.shape()
            )));
        }
        if intrinsics.shape() != [n, 3, 3] || extrinsics.shape() != [n, 4, 4] {
            return Err(err(format!(
                "intrinsics must be ({n}, 3, 3) and extrinsics ({n}, 4, 4), got {:?} and {:?}",
                intrinsics.shape(),
                extrinsics.shape()
            )));
        }
        let contiguous = |what: &str| err(format!("{what} must be C-contiguous"));
        let rgb_s = rgb.as_slice().map_err(|_| contiguous("rgb"))?;
        let depth_s = depth.as_slice().map_err(|_| contiguous("depth"))?;
        let k_s = intrinsics
            .as_slice()
            .map_err(|_| contiguous("intrinsics"))?;
        let e_s = extrinsics
            .as_slice()
            .map_err(|_| contiguous("extrinsics"))?;
        let (maps, k): (&[f32], usize) = match &attention {
            Some(a) => {
                let s = a.shape();
                if s[0] != n || s[2] != h || s[3] != w {
                    return Err(err(format!(
                        "attention must have shape ({n}, k, {h}, {w}), got {s:?}"
                    )));
                }
                (a.as_slice().map_err(|_| contiguous("attention"))?, s[1])
            }
            None => (&[], 0),
        };
        let spec = grid_spec(&bounds, size)?;
        let transform = match &transform {
            Some(t) => {
                if t.shape() != [4, 4] {
                    return Err(err(format!(
                        "transform must have shape (4, 4), got {:?}",
                        t.shape()
                    )));
                }
                let (r, v) = rigid(
                    &matrix4(t.as_slice().map_err(|_| contiguous("transform"))?),
                    "transform",
                )?;
                let rot =
                    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
                Some(Isometry3::from_parts(Translation3::from(v), rot))
            }
            None => None,
        };
        let mut cams = Vec::with_capacity(n);
        for c in 0..n {
            let km = &k_s[9 * c..9 * c + 9];
            let intr = Intrinsics {
                width: w,
                height: h,
                fx: km[0],
                fy: km[4],
                cx: km[2],
                cy: km[5],
            };
            let skewless =
                km[1] == 0.0 && km[3] == 0.0 && km[6] == 0.0 && km[7] == 0.0 && km[8] == 1.0;
            if !skewless {
                return Err(err(format!(
                    "intrinsics[{c}] must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], got {km:?}"
                )));
            }
            intr.validate()
                .map_err(|e| err(format!("intrinsics[{c}]: {e}")))?;
            let (r, t) = rigid(
                &matrix4(&e_s[16 * c..16 * c + 16]),
                &format!("extrinsics[{c}]"),
            )?;
            cams.push((intr, r, t));
        }
        let channels = BASE_CHANNELS + k;
        // SAFETY: the voxeliser overwrites every element of its output (empty voxels
        // with zeros), and on error the array is dropped without reaching Python, so no
        // uninitialised value is ever read (as `Sim.voxelize`).
        let out = unsafe { PyArray4::<f32>::new(py, [channels, size, size, size], false) };
        {
            let mut view = out.readwrite();
            let slice = view
                .as_slice_mut()
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            let (inner, clouds) = (&mut self.inner, &mut self.clouds);
            let pixels = h * w;
            py.detach(|| {
                clouds.resize_with(n, PointCloud::default);
                clouds.par_iter_mut().zip(&cams).enumerate().for_each(
                    |(c, (cloud, (intr, r, t)))| {
                        let px = c * pixels;
                        back_project_into(
                            intr,
                            r,
                            t,
                            &rgb_s[3 * px..3 * (px + pixels)],
                            &depth_s[px..px + pixels],
                            &[],
                            cloud,
                        )
                    },
                );
                inner.voxelize(clouds, pixels, maps, k, &spec, transform.as_ref(), slice)
            })
            .map_err(|e| err(e.to_string()))?;
        }
        Ok(out)
    }
}

/// The voxeliser alone: points (N, 3) float32 world coordinates, rgb (N, 3) float32
/// in [0, 1], attention (N, k) float32 or None, bounds (2, 3) float32, `size` -> the
/// (10 + k, size, size, size) float32 grid (scatter-mean; channel layout as the env's).
#[pyfunction]
#[pyo3(signature = (points, rgb, bounds, size, attention = None))]
pub fn voxelize<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f32>,
    rgb: PyReadonlyArray2<'py, f32>,
    bounds: PyReadonlyArray2<'py, f32>,
    size: usize,
    attention: Option<PyReadonlyArray2<'py, f32>>,
) -> PyResult<Bound<'py, PyArray4<f32>>> {
    let n = points.shape()[0];
    if points.shape()[1] != 3 || rgb.shape() != [n, 3] {
        return Err(err(format!(
            "points and rgb must both have shape (N, 3), got {:?} and {:?}",
            points.shape(),
            rgb.shape()
        )));
    }
    let spec = grid_spec(&bounds, size)?;
    let contiguous = |what: &str| err(format!("{what} must be C-contiguous"));
    let pts: Vec<[f32; 3]> = points
        .as_slice()
        .map_err(|_| contiguous("points"))?
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let col: Vec<[f32; 3]> = rgb
        .as_slice()
        .map_err(|_| contiguous("rgb"))?
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let (att, k): (&[f32], usize) = match &attention {
        Some(a) => {
            if a.shape()[0] != n {
                return Err(err(format!(
                    "attention must have shape ({n}, k), got {:?}",
                    a.shape()
                )));
            }
            (
                a.as_slice().map_err(|_| contiguous("attention"))?,
                a.shape()[1],
            )
        }
        None => (&[], 0),
    };
    let grid = py
        .detach(|| voxel::voxelize(&spec, &pts, &col, att, k))
        .map_err(|e| err(e.to_string()))?;
    numpy::PyArray1::from_vec(py, grid.data).reshape([BASE_CHANNELS + k, size, size, size])
}
