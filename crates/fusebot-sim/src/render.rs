//! A z-buffer rasterizer of the items' surface triangles, plus the table plane.
//!
//! Depth is the z coordinate in the camera frame (OpenCV: x right, y down, z forward), in
//! metres, as a RealSense reports it; pixel (u, v) samples the ray through its centre at integer
//! coordinates, `((u − ppx)/fx, (v − ppy)/fy, 1)` (see [`fusebot_core::Intrinsics`]). Since `1/z`
//! is affine over a planar triangle in image space, it is interpolated with the edge functions
//! and compared per pixel. Rows are split into bands rendered in parallel (rayon).
//!
//! Triangles with a vertex closer than [`NEAR_PLANE_M`] to the camera are skipped (no clipping):
//! the wrist camera never comes that close to an item.

use crate::shapes::LocalMesh;
use fusebot_core::{CameraPose, Intrinsics};
use rapier3d::glamx::{Pose3, Vec3};
use rayon::prelude::*;

/// Triangles with a vertex nearer than this to the camera (camera z, metres) are not drawn.
pub const NEAR_PLANE_M: f32 = 0.02;

/// The world-frame light direction (towards the light) used for shading.
const LIGHT: [f32; 3] = [0.3, -0.25, 1.0];
/// Ambient share of the shading.
const AMBIENT: f32 = 0.35;
/// Rows per parallel band.
const BAND_ROWS: usize = 24;

/// One item to draw.
#[derive(Debug, Clone, Copy)]
pub struct RenderItem<'a> {
    /// Instance id written to the id image (1-based object id; 0 means table/background).
    pub id: u16,
    /// The item's surface in its body's local frame.
    pub mesh: &'a LocalMesh,
    /// `T_world_body` (body → world), metres.
    pub pose_world: Pose3,
}

/// The table top: the plane z = 0 of the world, within `|x|, |y| ≤ half_extent_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TablePlane {
    /// Half extents along world x and y, metres.
    pub half_extent_m: [f32; 2],
}

/// A noise-free render: per pixel, row-major `(v, u)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Camera-frame z of the nearest surface, metres; 0 where the ray hits nothing.
    pub depth: Vec<f32>,
    /// Instance id of the nearest surface (0 = table or background).
    pub id: Vec<u16>,
    /// Lambertian shading in `[0, 1]` of the nearest surface.
    pub shade: Vec<f32>,
}

#[derive(Debug, Clone, Copy)]
struct ScreenTri {
    u: [f32; 3],
    v: [f32; 3],
    w: [f32; 3],
    vmin: f32,
    vmax: f32,
    id: u16,
    shade: f32,
}

/// Renders depth, instance ids and shading of `items` above `table` seen from `pose`
/// (`T_world_camera`) with intrinsics `k`.
pub fn rasterize(
    items: &[RenderItem<'_>],
    table: Option<&TablePlane>,
    k: &Intrinsics,
    pose: &CameraPose,
) -> Raster {
    let r = rasterize_window(items, table, k, pose, Window::whole(k));
    Raster {
        width: k.width,
        height: k.height,
        depth: r
            .inv_z
            .iter()
            .map(|&w| if w > 0.0 { 1.0 / w } else { 0.0 })
            .collect(),
        id: r.id,
        shade: r.shade,
    }
}

/// How many pixels of `window` show item `id` in the render of [`rasterize`]: the same count
/// as the full image has there, from a render of the window alone.
pub fn id_pixels_in_window(
    items: &[RenderItem<'_>],
    table: Option<&TablePlane>,
    k: &Intrinsics,
    pose: &CameraPose,
    window: Window,
    id: u16,
) -> usize {
    rasterize_window(items, table, k, pose, window)
        .id
        .iter()
        .filter(|&&i| i == id)
        .count()
}

/// A pixel window: columns `u0..=u1`, rows `v0..=v1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// First column.
    pub u0: usize,
    /// Last column (inclusive).
    pub u1: usize,
    /// First row.
    pub v0: usize,
    /// Last row (inclusive).
    pub v1: usize,
}

impl Window {
    /// The whole image of `k`.
    pub fn whole(k: &Intrinsics) -> Self {
        Self {
            u0: 0,
            u1: k.width - 1,
            v0: 0,
            v1: k.height - 1,
        }
    }

    fn width(&self) -> usize {
        self.u1 + 1 - self.u0
    }

    fn height(&self) -> usize {
        self.v1 + 1 - self.v0
    }
}

/// The render of a window: per pixel of the window, row-major, `window.width()` wide.
struct WindowRaster {
    /// `1 / z` of the nearest surface (camera z, metres); 0 where the ray hits nothing.
    inv_z: Vec<f32>,
    id: Vec<u16>,
    shade: Vec<f32>,
}

/// Renders the pixels of `win` (inside the image of `k`) only, into buffers of the window's
/// size. Every pixel gets bit for bit the values the full image has there: a pixel's value
/// depends on the triangles and the table alone, never on where the window or a band starts.
fn rasterize_window(
    items: &[RenderItem<'_>],
    table: Option<&TablePlane>,
    k: &Intrinsics,
    pose: &CameraPose,
    win: Window,
) -> WindowRaster {
    let t_world_camera = crate::convert::to_pose3(pose);
    let t_camera_world = t_world_camera.inverse();
    let (fx, fy, ppx, ppy) = (k.fx as f32, k.fy as f32, k.ppx as f32, k.ppy as f32);
    let light = Vec3::from_array(LIGHT).normalize();
    let cam_centre = t_world_camera.translation;

    let mut tris = Vec::new();
    for item in items {
        let t_camera_body = t_camera_world * item.pose_world;
        let world = item.mesh.vertices_in(&item.pose_world);
        let cam = item.mesh.vertices_in(&t_camera_body);
        for t in &item.mesh.triangles {
            let [a, b, c] = t.map(|i| cam[i as usize]);
            if a.z < NEAR_PLANE_M || b.z < NEAR_PLANE_M || c.z < NEAR_PLANE_M {
                continue;
            }
            let [wa, wb, wc] = t.map(|i| world[i as usize]);
            let mut n = (wb - wa).cross(wc - wa);
            let len = n.length();
            if len <= 0.0 {
                continue;
            }
            n /= len;
            if n.dot(cam_centre - wa) < 0.0 {
                n = -n;
            }
            let shade = AMBIENT + (1.0 - AMBIENT) * n.dot(light).max(0.0);
            let proj = |p: Vec3| (fx * p.x / p.z + ppx, fy * p.y / p.z + ppy, 1.0 / p.z);
            let (pa, pb, pc) = (proj(a), proj(b), proj(c));
            let u = [pa.0, pb.0, pc.0];
            let v = [pa.1, pb.1, pc.1];
            let vmin = v[0].min(v[1]).min(v[2]);
            let vmax = v[0].max(v[1]).max(v[2]);
            let umin = u[0].min(u[1]).min(u[2]);
            let umax = u[0].max(u[1]).max(u[2]);
            if vmax < win.v0 as f32
                || umax < win.u0 as f32
                || vmin > win.v1 as f32
                || umin > win.u1 as f32
            {
                continue;
            }
            tris.push(ScreenTri {
                u,
                v,
                w: [pa.2, pb.2, pc.2],
                vmin,
                vmax,
                id: item.id,
                shade,
            });
        }
    }

    let (ww, wh) = (win.width(), win.height());
    let mut inv_z = vec![0.0f32; ww * wh];
    let mut id = vec![0u16; ww * wh];
    let mut shade = vec![0.0f32; ww * wh];
    let rot = t_world_camera.rotation;
    let table_shade = AMBIENT + (1.0 - AMBIENT) * light.z.max(0.0);

    inv_z
        .par_chunks_mut(BAND_ROWS * ww)
        .zip(id.par_chunks_mut(BAND_ROWS * ww))
        .zip(shade.par_chunks_mut(BAND_ROWS * ww))
        .enumerate()
        .for_each(|(band, ((zb, ib), sb))| {
            // The band's first image row, and its image rows.
            let v0 = win.v0 + band * BAND_ROWS;
            let rows = zb.len() / ww;
            let buf = Band {
                v0,
                u0: win.u0,
                stride: ww,
            };
            // The table plane first: the ray c + t·d (d with camera z = 1) meets z = 0 at t,
            // which is the camera-frame depth itself.
            if let Some(tp) = table {
                // The world ray direction is affine in u along a row.
                let du = rot * Vec3::new(1.0 / fx, 0.0, 0.0);
                for r in 0..rows {
                    let v = (v0 + r) as f32;
                    let row0 = rot * Vec3::new(-ppx / fx, (v - ppy) / fy, 1.0);
                    for u in win.u0..=win.u1 {
                        let d = row0 + du * u as f32;
                        if d.z >= -1e-6 {
                            continue;
                        }
                        let t = -cam_centre.z / d.z;
                        if t <= 0.0 {
                            continue;
                        }
                        let x = cam_centre.x + t * d.x;
                        let y = cam_centre.y + t * d.y;
                        if x.abs() <= tp.half_extent_m[0] && y.abs() <= tp.half_extent_m[1] {
                            let i = buf.index(r, u);
                            zb[i] = 1.0 / t;
                            sb[i] = table_shade;
                        }
                    }
                }
            }
            let (lo, hi) = (v0, v0 + rows - 1);
            for tri in &tris {
                if tri.vmax < lo as f32 || tri.vmin > hi as f32 {
                    continue;
                }
                draw_triangle(tri, zb, ib, sb, &buf, (lo, hi), (win.u0, win.u1));
            }
        });
    WindowRaster { inv_z, id, shade }
}

/// Where a band's buffers sit in the image: its first row `v0`, first column `u0`, and the
/// buffers' row length.
struct Band {
    v0: usize,
    u0: usize,
    stride: usize,
}

impl Band {
    /// The buffer index of image column `u` in the band's row `r`.
    fn index(&self, r: usize, u: usize) -> usize {
        r * self.stride + (u - self.u0)
    }
}

/// Draws `t` into a band's buffers (`band`), within image rows `rows.0..=rows.1` and
/// columns `cols.0..=cols.1`.
fn draw_triangle(
    t: &ScreenTri,
    zb: &mut [f32],
    ib: &mut [u16],
    sb: &mut [f32],
    band: &Band,
    rows: (usize, usize),
    cols: (usize, usize),
) {
    let v0 = band.v0;
    let (u, v) = (t.u, t.v);
    let area = (u[1] - u[0]) * (v[2] - v[0]) - (v[1] - v[0]) * (u[2] - u[0]);
    if area.abs() < 1e-9 {
        return;
    }
    let inv_area = 1.0 / area;
    // The edge functions are stepped from the triangle's first column in the full image, so a
    // window renders bit for bit what the full image has there; columns left of the window are
    // stepped over without writing.
    let umin = u[0].min(u[1]).min(u[2]).ceil().max(0.0) as usize;
    let umax = u[0].max(u[1]).max(u[2]).floor().min(cols.1 as f32);
    if umax < 0.0 {
        return;
    }
    let umax = umax as usize;
    let rmin = (t.vmin.ceil().max(rows.0 as f32) as usize).saturating_sub(v0);
    let rmax = (t.vmax.floor().min(rows.1 as f32)) as isize - v0 as isize;
    if rmax < rmin as isize || umin > umax || umax < cols.0 {
        return;
    }
    // Edge function of the edge (a → b) at point p, scaled so the three sum to 1.
    let edge = |ai: usize, bi: usize, px: f32, py: f32| {
        ((u[bi] - u[ai]) * (py - v[ai]) - (v[bi] - v[ai]) * (px - u[ai])) * inv_area
    };
    // Weight of vertex 0 is the edge 1→2, of vertex 1 the edge 2→0, of vertex 2 the edge 0→1.
    let du = [
        -(v[2] - v[1]) * inv_area,
        -(v[0] - v[2]) * inv_area,
        -(v[1] - v[0]) * inv_area,
    ];
    const EPS: f32 = -1e-6;
    for r in rmin..=(rmax as usize) {
        let py = (v0 + r) as f32;
        let px = umin as f32;
        let mut b0 = edge(1, 2, px, py);
        let mut b1 = edge(2, 0, px, py);
        let mut b2 = edge(0, 1, px, py);
        // Each weight moves one way along the row (a rounded sum of a constant step is
        // monotone), so the pixels inside form one run: the row ends where the run ends, or
        // where a weight below the threshold can only fall further.
        let mut entered = false;
        for x in umin..=umax {
            if b0 >= EPS && b1 >= EPS && b2 >= EPS {
                entered = true;
                if x >= cols.0 {
                    let w = b0 * t.w[0] + b1 * t.w[1] + b2 * t.w[2];
                    let i = band.index(r, x);
                    if w > zb[i] {
                        zb[i] = w;
                        ib[i] = t.id;
                        sb[i] = t.shade;
                    }
                }
            } else if entered
                || (b0 < EPS && du[0] <= 0.0)
                || (b1 < EPS && du[1] <= 0.0)
                || (b2 < EPS && du[2] <= 0.0)
            {
                break;
            }
            b0 += du[0];
            b1 += du[1];
            b2 += du[2];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::ItemShape;
    use nalgebra::Vector3;

    #[test]
    fn box_top_face_has_analytic_depth_and_footprint() {
        // A 10 × 6 × 4 cm box resting on the table at (0.05, −0.02), camera 0.6 m above.
        let shape = ItemShape::Box {
            half_m: [0.05, 0.03, 0.02],
        };
        let mesh = shape.local_mesh();
        let item = RenderItem {
            id: 7,
            mesh: &mesh,
            pose_world: Pose3::from_translation(Vec3::new(0.05, -0.02, 0.02)),
        };
        let k = Intrinsics::d415_default();
        let pose = CameraPose::looking_down(Vector3::new(0.0, 0.0, 0.6));
        let table = TablePlane {
            half_extent_m: [1.0, 1.0],
        };
        let r = rasterize(&[item], Some(&table), &k, &pose);
        // Top face at z = 0.04: depth 0.56. Its centre projects to u = ppx + fx·0.05/0.56,
        // v = ppy + fy·0.02/0.56 (image y is world −y).
        let at = |u: usize, v: usize| (r.depth[v * r.width + u], r.id[v * r.width + u]);
        let uc = (319.5 + 615.0 * 0.05 / 0.56) as usize;
        let vc = (239.5 + 615.0 * 0.02 / 0.56) as usize;
        let (d, i) = at(uc, vc);
        assert!((d - 0.56).abs() < 1e-5 && i == 7, "{d} {i}");
        // The face's edges: x in [0, 0.10] → u in [319.5, 319.5 + 615·0.1/0.56 = 429.3].
        assert_eq!(at(321, vc).1, 7);
        assert_eq!(at(428, vc).1, 7);
        assert_eq!(at(318, vc).1, 0);
        assert_eq!(at(431, vc).1, 0);
        // The table elsewhere at depth 0.6.
        let (d, i) = at(100, 400);
        assert!((d - 0.6).abs() < 1e-5 && i == 0);
    }
}
