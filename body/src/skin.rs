//! Skin mounting: tiling link surfaces with hexagonal cells and wiring neighbouring cells.
//!
//! A patch is a piece of a hexagonal lattice in axial coordinates `(q, r)`. In the patch's flat
//! frame a cell centre sits at `x = pitch·(q + r/2)`, `y = pitch·(√3/2)·r`; neighbour direction
//! `k` (0..5) points at 60°·k from +x: (+1,0), (0,+1), (−1,+1), (−1,0), (0,−1), (+1,−1).
//! A cell has four ports on the edges k0, k1, k3, k4 (port 0..3); the port opposite port p is
//! (p + 2) mod 4; edges k2 and k5 carry none (001 Figure 6: four ports per cell). Two cells of a
//! patch are wired iff they are lattice neighbours across a port edge.
//!
//! Cell frame: z = outward surface normal, x = the lattice +q direction laid on the surface,
//! y = z × x. Its origin is on the outer skin surface: the link's collision surface plus
//! [`MOUNT_HEIGHT_M`] (foam layer and cell). Cell size from 001 Table 1: 665 mm² hexagon
//! (side 16.0 mm, 27.7 mm across flats); pitch = across flats + the 4.0 mm elastic gap = 31.7 mm.
//! The three force sensors sit 120° apart, 8 mm from the centre (see [`force_sensor_points`]).

use std::collections::HashMap;

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::BodyError;
use crate::robot::{Geometry, Robot, Shape};

mod mesh_chart;

/// Hexagon width across flats (001 Table 1: 665 mm² cell surface).
pub const CELL_ACROSS_FLATS_M: f64 = 0.0277;
/// Hexagon side length (= across flats / √3).
pub const CELL_SIDE_M: f64 = CELL_ACROSS_FLATS_M / 1.732_050_807_568_877_2;
/// Elastic gap between neighbouring cells (001 Table 1).
pub const ELASTIC_GAP_M: f64 = 0.004;
/// Lattice pitch: centre-to-centre distance of neighbouring cells.
pub const CELL_PITCH_M: f64 = CELL_ACROSS_FLATS_M + ELASTIC_GAP_M;
/// Thickness of one cell (001 Table 1).
pub const CELL_THICKNESS_M: f64 = 0.0033;
/// Thickness of the compliant foam layer under the cells (001 §6.4 mentions the foam; our value).
pub const FOAM_THICKNESS_M: f64 = 0.005;
/// Height of the cell surface above the link's collision surface: foam plus cell.
pub const MOUNT_HEIGHT_M: f64 = FOAM_THICKNESS_M + CELL_THICKNESS_M;
/// Distance of each force sensor from the cell centre.
pub const FORCE_SENSOR_RADIUS_M: f64 = 0.008;

/// The six lattice neighbour directions, k = 0..5, at 60°·k from +x.
pub const NEIGHBOR_DIRS: [(i32, i32); 6] = [(1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1)];
/// Lattice direction of each of the four ports (port 0 = k0, 1 = k1, 2 = k3, 3 = k4).
pub const PORT_DIRS: [usize; 4] = [0, 1, 3, 4];
/// Number of ports per cell.
pub const PORTS: usize = 4;

/// Longest cable between two lattice neighbours: farther apart than 1.5 pitches (where a curved
/// or tilted surface stretches the lattice, as on a mesh chart's flanks) they do not touch, and
/// are not wired.
pub const MAX_WIRE_M: f64 = 1.5 * CELL_PITCH_M;

/// The port facing port `p` of the neighbour.
pub fn opposite_port(p: u8) -> u8 {
    (p + 2) % 4
}

/// Centre of cell `(q, r)` in the flat patch frame.
pub fn axial_to_plane(q: i32, r: i32, pitch_m: f64) -> (f64, f64) {
    let (q, r) = (q as f64, r as f64);
    (pitch_m * (q + r / 2.0), pitch_m * (3f64.sqrt() / 2.0) * r)
}

/// The three force-sensor points in the cell frame: 120° apart at 90°, 210°, 330°, 8 mm out.
pub fn force_sensor_points() -> [Point3<f64>; 3] {
    let p = |deg: f64| {
        let a = deg.to_radians();
        Point3::new(
            FORCE_SENSOR_RADIUS_M * a.cos(),
            FORCE_SENSOR_RADIUS_M * a.sin(),
            0.0,
        )
    };
    [p(90.0), p(210.0), p(330.0)]
}

/// Is a point `(x, y)` of the cell plane inside the cell's hexagon (flats facing ±x, ±60°)?
pub fn inside_hexagon(x: f64, y: f64) -> bool {
    let apothem = CELL_ACROSS_FLATS_M / 2.0;
    (0..3).all(|k| {
        let a = std::f64::consts::FRAC_PI_3 * k as f64;
        (x * a.cos() + y * a.sin()).abs() <= apothem
    })
}

/// Split a normal force applied at `(x, y)` in the cell plane onto the three force sensors
/// (lever rule: barycentric weights of the point in the sensor triangle; sensors cannot pull, so
/// negative weights are clipped and the rest renormalized). The three parts sum to `force_n`.
pub fn split_on_sensors(x: f64, y: f64, force_n: f64) -> [f64; 3] {
    let s = force_sensor_points();
    let (x1, y1, x2, y2, x3, y3) = (s[0].x, s[0].y, s[1].x, s[1].y, s[2].x, s[2].y);
    let det = (y2 - y3) * (x1 - x3) + (x3 - x2) * (y1 - y3);
    let l1 = ((y2 - y3) * (x - x3) + (x3 - x2) * (y - y3)) / det;
    let l2 = ((y3 - y1) * (x - x3) + (x1 - x3) * (y - y3)) / det;
    let w = [l1.max(0.0), l2.max(0.0), (1.0 - l1 - l2).max(0.0)];
    let sum: f64 = w.iter().sum();
    [
        force_n * w[0] / sum,
        force_n * w[1] / sum,
        force_n * w[2] / sum,
    ]
}

/// One cell glued onto a link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MountedCell {
    /// Index of the patch in [`SkinLayout::patches`].
    pub patch: usize,
    /// Axial lattice coordinates within the patch.
    pub axial: (i32, i32),
    /// Index of the link carrying the cell.
    pub link: usize,
    /// Cell frame in the link frame (z = outward normal, x = lattice +q).
    pub pose_in_link: Isometry3<f64>,
    /// The three force-sensor points, in the cell frame.
    pub force_points_m: [Point3<f64>; 3],
}

/// A connected piece of skin on one link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkinPatch {
    pub name: String,
    pub link: usize,
    /// Index of the link's collision geometry the patch lies on.
    pub geometry: usize,
    /// Number of lattice columns that close around a cylinder (q is taken modulo this within a
    /// row), or None for a flat, unwrapped piece.
    pub wrap_columns: Option<i32>,
    pub cells: Vec<MountedCell>,
}

/// A port of a cell that connects to the host (an interface converting packets to UDP).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct InterfacePort {
    /// Global cell index.
    pub cell: usize,
    pub port: u8,
}

/// A cable between two ports of two cells (global indices), `a < b`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Wire {
    pub a: usize,
    pub port_a: u8,
    pub b: usize,
    pub port_b: u8,
}

/// The whole skin of a robot: patches of cells and where it plugs into the host.
///
/// A cell's global index is its position in the flat list over patches (patch 0's cells first).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SkinLayout {
    pub patches: Vec<SkinPatch>,
    pub interfaces: Vec<InterfacePort>,
}

/// A link of the robot that the skin leaves without a cell, and why.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Uncovered {
    pub link: String,
    pub reason: &'static str,
}

impl SkinLayout {
    /// The links with no cell, each with the reason: no collision geometry (nothing to mount on;
    /// an unread mesh counts as none), or geometry on which no cell was placed. The DoFs that
    /// move only such links cannot be felt by the skin.
    pub fn uncovered(&self, robot: &Robot) -> Vec<Uncovered> {
        robot
            .links
            .iter()
            .enumerate()
            .filter(|(li, _)| {
                !self
                    .patches
                    .iter()
                    .any(|p| p.link == *li && !p.cells.is_empty())
            })
            .map(|(_, l)| Uncovered {
                link: l.name.clone(),
                reason: if l.collision.is_empty() {
                    "no collision geometry"
                } else {
                    "no cell fits on its geometry (too small or too thin)"
                },
            })
            .collect()
    }
}

/// Canonical column of `q` in row `r` of a wrapped patch (rows start at q = −⌊r/2⌋).
fn wrap_q(q: i32, r: i32, cols: i32) -> i32 {
    let start = -r.div_euclid(2);
    start + (q - start).rem_euclid(cols)
}

impl SkinLayout {
    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.patches.iter().map(|p| p.cells.len()).sum()
    }

    /// All cells in global order.
    pub fn cells(&self) -> impl Iterator<Item = &MountedCell> {
        self.patches.iter().flat_map(|p| p.cells.iter())
    }

    /// Global index of the first cell of each patch.
    pub fn patch_offsets(&self) -> Vec<usize> {
        let mut acc = 0;
        self.patches
            .iter()
            .map(|p| {
                let o = acc;
                acc += p.cells.len();
                o
            })
            .collect()
    }

    /// Global index of a cell given its patch and axial coordinates.
    pub fn find(&self, patch: usize, axial: (i32, i32)) -> Option<usize> {
        let off = *self.patch_offsets().get(patch)?;
        self.patches[patch]
            .cells
            .iter()
            .position(|c| c.axial == axial)
            .map(|i| off + i)
    }

    /// Neighbour (global index) behind each of the four ports of every cell.
    pub fn neighbors(&self) -> Vec<[Option<usize>; PORTS]> {
        let mut out = vec![[None; PORTS]; self.cell_count()];
        for w in self.wires() {
            out[w.a][w.port_a as usize] = Some(w.b);
            out[w.b][w.port_b as usize] = Some(w.a);
        }
        out
    }

    /// Every cable of the skin, derived from the lattice: lattice neighbours across a port edge
    /// (across the seam too on wrapped patches) no farther apart than [`MAX_WIRE_M`].
    pub fn wires(&self) -> Vec<Wire> {
        let mut wires = Vec::new();
        for (patch, off) in self.patches.iter().zip(self.patch_offsets()) {
            let index: HashMap<(i32, i32), usize> = patch
                .cells
                .iter()
                .enumerate()
                .map(|(i, c)| (c.axial, off + i))
                .collect();
            for (i, c) in patch.cells.iter().enumerate() {
                let a = off + i;
                for (p, &k) in PORT_DIRS.iter().enumerate() {
                    let (dq, dr) = NEIGHBOR_DIRS[k];
                    let (mut q, r) = (c.axial.0 + dq, c.axial.1 + dr);
                    if let Some(cols) = patch.wrap_columns {
                        q = wrap_q(q, r, cols);
                    }
                    if let Some(&b) = index.get(&(q, r))
                        && a < b
                        && close_enough(c, &patch.cells[b - off])
                    {
                        wires.push(Wire {
                            a,
                            port_a: p as u8,
                            b,
                            port_b: opposite_port(p as u8),
                        });
                    }
                }
            }
        }
        wires
    }

    /// For every cell, the interface (its index in `interfaces`) fewest hops away over wires, the
    /// first placed of equals, or `None` where no interface reaches: the trees self-organization
    /// grows are of this kind, so this is what each port will serve.
    pub fn nearest_interfaces(&self) -> Vec<Option<usize>> {
        nearest_interface(&self.neighbors(), 0, self.cell_count(), &self.interfaces).1
    }

    /// Which link carries each cell, in global order.
    pub fn cell_links(&self) -> Vec<usize> {
        self.cells().map(|c| c.link).collect()
    }
}

fn close_enough(a: &MountedCell, b: &MountedCell) -> bool {
    (a.pose_in_link.translation.vector - b.pose_in_link.translation.vector).norm() <= MAX_WIRE_M
}

/// Box faces (and pole directions of caps): `"+x"`, `"-x"`, `"+y"`, `"-y"`, `"+z"`, `"-z"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Face {
    #[serde(rename = "+x")]
    PosX,
    #[serde(rename = "-x")]
    NegX,
    #[serde(rename = "+y")]
    PosY,
    #[serde(rename = "-y")]
    NegY,
    #[serde(rename = "+z")]
    PosZ,
    #[serde(rename = "-z")]
    NegZ,
}

impl Face {
    pub const ALL: [Face; 6] = [
        Face::PosX,
        Face::NegX,
        Face::PosY,
        Face::NegY,
        Face::PosZ,
        Face::NegZ,
    ];

    /// Outward normal and the in-plane direction laid along lattice +q.
    fn axes(self) -> (Vector3<f64>, Vector3<f64>) {
        let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
        match self {
            Face::PosX => (x, y),
            Face::NegX => (-x, y),
            Face::PosY => (y, z),
            Face::NegY => (-y, z),
            Face::PosZ => (z, x),
            Face::NegZ => (-z, x),
        }
    }

    fn label(self) -> &'static str {
        match self {
            Face::PosX => "+x",
            Face::NegX => "-x",
            Face::PosY => "+y",
            Face::NegY => "-y",
            Face::PosZ => "+z",
            Face::NegZ => "-z",
        }
    }
}

fn default_pos_z() -> Face {
    Face::PosZ
}

/// Where on a link's geometry a patch goes (config; `kind` selects the variant).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Region {
    /// Rows of cells around a cylinder or the straight part of a capsule, stacked along its axis.
    /// `cols = None` wraps the rows around the whole circumference (columns chosen so it closes);
    /// otherwise `cols` columns centred at `angle_center_rad` (0 = shape +x, towards +y).
    Band {
        rows: u32,
        #[serde(default)]
        cols: Option<u32>,
        /// Centre of the band along the shape axis.
        #[serde(default)]
        center_m: f64,
        #[serde(default)]
        angle_center_rad: f64,
    },
    /// A rows × cols piece of lattice on one face of a box, centred at `center_m` (face coordinates
    /// along the lattice +q direction and the direction across it).
    Face {
        face: Face,
        rows: u32,
        cols: u32,
        #[serde(default)]
        center_m: [f64; 2],
    },
    /// A hexagonal cap on a sphere or a capsule end: a centre cell and `rings` rings around it.
    Cap {
        #[serde(default)]
        rings: u32,
        #[serde(default = "default_pos_z")]
        pole: Face,
    },
    /// Cells on a triangle mesh as seen from `face` (a direction of the geometry frame): the
    /// lattice lies in the plane across it, its origin at `center_m` (along the face's lattice +q
    /// axis and across it), and each lattice point lands on the outermost surface below it that
    /// faces that way more than any other of the six directions, if a cell fits there (see
    /// `mesh_chart`). `cells` lists the lattice points kept, as `[q, r]`; none = every one that
    /// lands.
    Mesh {
        face: Face,
        #[serde(default)]
        center_m: [f64; 2],
        #[serde(default, skip_serializing_if = "Option::is_none")]
        cells: Option<Vec<[i32; 2]>>,
    },
}

/// One interface of a patch: a cell of the patch (its index in the patch) and a free port.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InterfaceConfig {
    pub cell: usize,
    pub port: u8,
}

/// A skin patch described by config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatchConfig {
    pub name: String,
    pub link: String,
    /// Which of the link's collision geometries (index) the patch lies on.
    #[serde(default)]
    pub geometry: usize,
    pub region: Region,
    /// Keep only the first `max_cells` cells (row by row).
    #[serde(default)]
    pub max_cells: Option<usize>,
    /// Interfaces to the host; none given = one on the first free port of the first cell.
    #[serde(default)]
    pub interfaces: Vec<InterfaceConfig>,
}

/// The skin section of a scenario: patches, or (empty) the default skin.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkinConfig {
    #[serde(default)]
    pub patches: Vec<PatchConfig>,
}

/// Build the skin for a robot: the configured patches, or the default skin when there are none.
pub fn mount_skin(robot: &Robot, config: &SkinConfig) -> Result<SkinLayout, BodyError> {
    if config.patches.is_empty() {
        default_skin(robot)
    } else {
        mount_patches(robot, &config.patches)
    }
}

/// Cells of a flat rows × cols lattice piece: axial coordinates and centred plane positions.
/// Whether a `rows` × `cols` lattice, centred as [`face`] centres it, keeps every cell centre
/// on a face of `su` × `sv` (m).
fn face_lattice_fits(rows: u32, cols: u32, su: f64, sv: f64) -> bool {
    rect_lattice(rows, cols, CELL_PITCH_M)
        .iter()
        .all(|(_, (x, y))| x.abs() <= su / 2.0 + 1e-9 && y.abs() <= sv / 2.0 + 1e-9)
}

fn rect_lattice(rows: u32, cols: u32, pitch_m: f64) -> Vec<((i32, i32), (f64, f64))> {
    let mut cells = Vec::new();
    for r in 0..rows as i32 {
        for i in 0..cols as i32 {
            let q = i - r.div_euclid(2);
            cells.push(((q, r), axial_to_plane(q, r, pitch_m)));
        }
    }
    let n = cells.len().max(1) as f64;
    let cx = cells.iter().map(|c| c.1.0).sum::<f64>() / n;
    let cy = cells.iter().map(|c| c.1.1).sum::<f64>() / n;
    for c in &mut cells {
        c.1 = (c.1.0 - cx, c.1.1 - cy);
    }
    cells
}

/// A frame from an outward normal `n` and a direction `x` (made tangent).
fn frame(origin: Vector3<f64>, n: Vector3<f64>, x: Vector3<f64>) -> Isometry3<f64> {
    let z = n.normalize();
    let x = (x - z * x.dot(&z)).normalize();
    let y = z.cross(&x);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(
        Translation3::from(origin),
        UnitQuaternion::from_rotation_matrix(&rot),
    )
}

struct PatchCells {
    wrap_columns: Option<i32>,
    cells: Vec<((i32, i32), Isometry3<f64>)>,
}

fn band(
    what: &str,
    radius_m: f64,
    length_m: f64,
    rows: u32,
    cols: Option<u32>,
    center_m: f64,
    angle_center_rad: f64,
) -> Result<PatchCells, BodyError> {
    let rs = radius_m + MOUNT_HEIGHT_M;
    let circumference = 2.0 * std::f64::consts::PI * rs;
    let (ncols, wrap) = match cols {
        Some(c) => (c, None),
        None => {
            let n = (circumference / CELL_PITCH_M).floor() as i32;
            if n < 3 {
                return Err(BodyError::Invalid(format!(
                    "{what}: a radius of {radius_m} m is too thin to wrap cells around; give `cols`"
                )));
            }
            (n as u32, Some(n))
        }
    };
    if rows == 0 || ncols == 0 {
        return Err(BodyError::Invalid(format!(
            "{what}: a band needs at least one row and one column"
        )));
    }
    let lattice = rect_lattice(rows, ncols, CELL_PITCH_M);
    let mut cells = Vec::new();
    for ((q, r), (x, y)) in lattice {
        let z = center_m + y;
        if z.abs() > length_m / 2.0 + 1e-9 {
            return Err(BodyError::Invalid(format!(
                "{what}: {rows} rows at {center_m} m do not fit on the straight part ({length_m} m long)"
            )));
        }
        let theta = match wrap {
            // Columns close the circle: spread them evenly (x runs over one circumference).
            Some(n) => {
                angle_center_rad + 2.0 * std::f64::consts::PI * x / (n as f64 * CELL_PITCH_M)
            }
            None => angle_center_rad + x / rs,
        };
        let n = Vector3::new(theta.cos(), theta.sin(), 0.0);
        let tangent = Vector3::new(-theta.sin(), theta.cos(), 0.0);
        cells.push(((q, r), frame(n * rs + Vector3::z() * z, n, tangent)));
    }
    Ok(PatchCells {
        wrap_columns: wrap,
        cells,
    })
}

fn face(
    what: &str,
    half: &Vector3<f64>,
    f: Face,
    rows: u32,
    cols: u32,
    center: [f64; 2],
) -> Result<PatchCells, BodyError> {
    let (n, u) = f.axes();
    let v = n.cross(&u);
    let half_u = u.abs().dot(half);
    let half_v = v.abs().dot(half);
    let half_n = n.abs().dot(half);
    if rows == 0 || cols == 0 {
        return Err(BodyError::Invalid(format!(
            "{what}: a face patch needs at least one row and one column"
        )));
    }
    let mut cells = Vec::new();
    for ((q, r), (x, y)) in rect_lattice(rows, cols, CELL_PITCH_M) {
        let (a, b) = (center[0] + x, center[1] + y);
        if a.abs() > half_u + 1e-9 || b.abs() > half_v + 1e-9 {
            return Err(BodyError::Invalid(format!(
                "{what}: {rows}×{cols} cells do not fit on face {} ({:.3} m × {:.3} m)",
                f.label(),
                2.0 * half_u,
                2.0 * half_v
            )));
        }
        let origin = n * (half_n + MOUNT_HEIGHT_M) + u * a + v * b;
        cells.push(((q, r), frame(origin, n, u)));
    }
    Ok(PatchCells {
        wrap_columns: None,
        cells,
    })
}

fn cap(
    what: &str,
    radius_m: f64,
    centre: Vector3<f64>,
    pole: Face,
    rings: u32,
) -> Result<PatchCells, BodyError> {
    let rs = radius_m + MOUNT_HEIGHT_M;
    let (n0, u0) = pole.axes();
    let v0 = n0.cross(&u0);
    let rings = rings as i32;
    let mut cells = Vec::new();
    for r in -rings..=rings {
        for q in -rings..=rings {
            if (q + r).abs() > rings {
                continue;
            }
            let (x, y) = axial_to_plane(q, r, CELL_PITCH_M);
            let rho = (x * x + y * y).sqrt();
            let phi = rho / rs;
            if phi > 0.6 * std::f64::consts::PI {
                return Err(BodyError::Invalid(format!(
                    "{what}: {rings} rings wrap too far around a sphere of radius {radius_m} m"
                )));
            }
            let psi = y.atan2(x);
            let dir = n0 * phi.cos() + (u0 * psi.cos() + v0 * psi.sin()) * phi.sin();
            // Lattice +q laid on the sphere: the tangent of the azimuthal map along plane +x.
            let tangent = if rho < 1e-12 {
                u0
            } else {
                u0 - dir * u0.dot(&dir)
            };
            cells.push(((q, r), frame(centre + dir * rs, dir, tangent)));
        }
    }
    Ok(PatchCells {
        wrap_columns: None,
        cells,
    })
}

/// Cells of a mesh region: the lattice points of `cells` (each must land), or every point over
/// the mesh's shadow that lands, row by row.
fn mesh_patch(
    what: &str,
    vertices: &[Point3<f64>],
    triangles: &[[u32; 3]],
    face: Face,
    center: [f64; 2],
    cells: Option<&[[i32; 2]]>,
) -> Result<PatchCells, BodyError> {
    let chart = mesh_chart::Chart::new(vertices, triangles, face);
    chart_cells(what, &chart, face, center, cells)
}

/// [`mesh_patch`] on a chart already built (the default skin tries several offsets on one).
fn chart_cells(
    what: &str,
    chart: &mesh_chart::Chart,
    face: Face,
    center: [f64; 2],
    cells: Option<&[[i32; 2]]>,
) -> Result<PatchCells, BodyError> {
    let (_, u, _) = chart.axes();
    let place = |q: i32, r: i32| {
        let (x, y) = axial_to_plane(q, r, CELL_PITCH_M);
        chart.land(center[0] + x, center[1] + y).map(|l| {
            let origin = l.surface + l.normal * MOUNT_HEIGHT_M;
            ((q, r), frame(origin, l.normal, u))
        })
    };
    let mut out = Vec::new();
    if let Some(list) = cells {
        let mut seen = std::collections::HashSet::new();
        for &[q, r] in list {
            if !seen.insert((q, r)) {
                return Err(BodyError::Invalid(format!(
                    "{what}: cell [{q}, {r}] is listed twice"
                )));
            }
            out.push(place(q, r).ok_or_else(|| {
                BodyError::Invalid(format!(
                    "{what}: cell [{q}, {r}] does not land on the mesh's {} side (off the \
                     surface, over an edge or a step, or where the surface faces another way)",
                    face.label()
                ))
            })?);
        }
    } else {
        let (min, max) = chart.bounds();
        let row_h = CELL_PITCH_M * 3f64.sqrt() / 2.0;
        let rows = ((max[1] - min[1]) / row_h).ceil() + 2.0;
        let cols = ((max[0] - min[0]) / CELL_PITCH_M).ceil() + 2.0;
        if !(rows * cols).is_finite() || rows * cols > 4.0 * MAX_SKIN_CELLS {
            return Err(BodyError::Invalid(format!(
                "{what}: the mesh spans about {:.0} lattice points; a skin holds at most \
                 {MAX_SKIN_CELLS:.0} cells",
                rows * cols
            )));
        }
        let r0 = ((min[1] - center[1]) / row_h).floor() as i32;
        let r1 = ((max[1] - center[1]) / row_h).ceil() as i32;
        for r in r0..=r1 {
            let shift = f64::from(r) / 2.0;
            let q0 = ((min[0] - center[0]) / CELL_PITCH_M - shift).floor() as i32;
            let q1 = ((max[0] - center[0]) / CELL_PITCH_M - shift).ceil() as i32;
            out.extend((q0..=q1).filter_map(|q| place(q, r)));
        }
    }
    Ok(PatchCells {
        wrap_columns: None,
        cells: out,
    })
}

/// The most cells one skin may hold (the network's bound too): checked from a region's
/// parameters before its cells are laid out, so an absurd geometry or patch is refused, not
/// allocated.
pub const MAX_SKIN_CELLS: f64 = 100_000.0;

fn check_region_size(region: &Region, shape: &Shape, what: &str) -> Result<(), BodyError> {
    let n = match (region, shape) {
        (Region::Band { rows, cols, .. }, Shape::Cylinder { radius_m, .. })
        | (Region::Band { rows, cols, .. }, Shape::Capsule { radius_m, .. }) => {
            let around = 2.0 * std::f64::consts::PI * (radius_m + MOUNT_HEIGHT_M) / CELL_PITCH_M;
            f64::from(*rows) * cols.map_or(around, f64::from)
        }
        (Region::Band { rows, cols, .. }, _) => f64::from(*rows) * f64::from(cols.unwrap_or(1)),
        (Region::Face { rows, cols, .. }, _) => f64::from(*rows) * f64::from(*cols),
        (Region::Cap { rings, .. }, _) => {
            let r = f64::from(*rings);
            3.0 * r * (r + 1.0) + 1.0
        }
        (Region::Mesh { cells: Some(c), .. }, _) => c.len() as f64,
        // every lattice point over the mesh's shadow is tried: bounded in `mesh_patch`
        (Region::Mesh { cells: None, .. }, _) => 0.0,
    };
    if n.is_finite() && n <= MAX_SKIN_CELLS {
        Ok(())
    } else {
        Err(BodyError::Invalid(format!(
            "{what}: a patch of about {n:.0} cells; a skin holds at most {MAX_SKIN_CELLS:.0}"
        )))
    }
}

fn patch_cells(
    robot: &Robot,
    link: usize,
    geometry: usize,
    region: &Region,
    what: &str,
) -> Result<PatchCells, BodyError> {
    let l = &robot.links[link];
    let geom = l.collision.get(geometry).ok_or_else(|| {
        BodyError::Invalid(format!(
            "{what}: link `{}` has no collision geometry {geometry} (it has {})",
            l.name,
            l.collision.len()
        ))
    })?;
    check_region_size(region, &geom.shape, what)?;
    let mismatch = |region: &str| {
        BodyError::Invalid(format!(
            "{what}: region `{region}` does not fit the {} of link `{}`",
            shape_name(&geom.shape),
            l.name
        ))
    };
    let mut pc = match (region, &geom.shape) {
        (
            Region::Band {
                rows,
                cols,
                center_m,
                angle_center_rad,
            },
            Shape::Cylinder { radius_m, length_m },
        )
        | (
            Region::Band {
                rows,
                cols,
                center_m,
                angle_center_rad,
            },
            Shape::Capsule { radius_m, length_m },
        ) => band(
            what,
            *radius_m,
            *length_m,
            *rows,
            *cols,
            *center_m,
            *angle_center_rad,
        )?,
        (
            Region::Face {
                face: f,
                rows,
                cols,
                center_m,
            },
            Shape::Box { half_extents_m },
        ) => face(what, half_extents_m, *f, *rows, *cols, *center_m)?,
        (Region::Cap { rings, pole }, Shape::Sphere { radius_m }) => {
            cap(what, *radius_m, Vector3::zeros(), *pole, *rings)?
        }
        (Region::Cap { rings, pole }, Shape::Capsule { radius_m, length_m }) => {
            let centre = match pole {
                Face::PosZ => Vector3::z() * (length_m / 2.0),
                Face::NegZ => -Vector3::z() * (length_m / 2.0),
                _ => return Err(mismatch("cap (a capsule cap needs pole +z or -z)")),
            };
            cap(what, *radius_m, centre, *pole, *rings)?
        }
        (
            Region::Mesh {
                face,
                center_m,
                cells,
            },
            Shape::Mesh {
                vertices_m,
                triangles,
            },
        ) => mesh_patch(
            what,
            vertices_m,
            triangles,
            *face,
            *center_m,
            cells.as_deref(),
        )?,
        (Region::Band { .. }, _) => return Err(mismatch("band")),
        (Region::Face { .. }, _) => return Err(mismatch("face")),
        (Region::Cap { .. }, _) => return Err(mismatch("cap")),
        (Region::Mesh { .. }, _) => return Err(mismatch("mesh")),
    };
    for c in &mut pc.cells {
        c.1 = geom.origin * c.1;
    }
    Ok(pc)
}

fn shape_name(s: &Shape) -> &'static str {
    match s {
        Shape::Box { .. } => "box",
        Shape::Cylinder { .. } => "cylinder",
        Shape::Capsule { .. } => "capsule",
        Shape::Sphere { .. } => "sphere",
        Shape::Mesh { .. } => "mesh",
    }
}

/// A default interface serves at most this many cells: one port at 250 Hz carries about 80
/// (`scenarios/configs/port_80.toml` fits, `port_90.toml` overloads), so 64 leaves a margin.
pub const CELLS_PER_DEFAULT_INTERFACE: usize = 64;

/// Cells one default interface serves when every cell streams at `rate_hz`: a port's load grows
/// with the rate, so above 250 Hz [`CELLS_PER_DEFAULT_INTERFACE`] scales by 250 / rate (at least
/// 1); at 250 Hz and below it stays 64, so slower skins keep the layout they had.
pub fn cells_per_interface(rate_hz: f64) -> usize {
    if rate_hz.is_nan() || rate_hz <= 250.0 {
        return CELLS_PER_DEFAULT_INTERFACE;
    }
    ((CELLS_PER_DEFAULT_INTERFACE as f64 * 250.0 / rate_hz).floor() as usize).max(1)
}

/// Interfaces for a patch that names none (cells `offset..offset + n` of the layout):
/// ⌈n / `per_interface`⌉ of them ([`CELLS_PER_DEFAULT_INTERFACE`] at 250 Hz), the first on the first cell with a free port,
/// each next one on the cell with a free port farthest (in hops within the patch) from those
/// placed, so that trees stay shallow; then more, while the cells nearest one interface (the
/// tree it would grow) number more than `per_interface`: the next on the cell of that region
/// farthest from it, so that no port serves too many cells. A patch whose cells fall
/// apart into pieces that no wire joins (a region cut by its surface's edges) gets more, until
/// every piece has one: a cell no interface can reach never gets an ID. A patch whose cells are
/// all fully wired (impossible on a finite lattice) gets none.
fn default_interfaces(
    neighbors: &[[Option<usize>; PORTS]],
    offset: usize,
    n: usize,
    per_interface: usize,
) -> Vec<InterfacePort> {
    let per_interface = per_interface.max(1);
    let free = |c: usize| (0..PORTS).find(|&p| neighbors[c][p].is_none());
    let want = n.div_ceil(per_interface).max(1);
    let mut placed: Vec<InterfacePort> = Vec::new();
    let Some(first) = (offset..offset + n).find(|&c| free(c).is_some()) else {
        return placed;
    };
    placed.push(InterfacePort {
        cell: first,
        port: free(first).expect("found") as u8,
    });
    let candidates = |placed: &[InterfacePort]| {
        (offset..offset + n)
            .filter(|&c| free(c).is_some() && !placed.iter().any(|i| i.cell == c))
            .collect::<Vec<_>>()
    };
    loop {
        let (hops, owner) = nearest_interface(neighbors, offset, n, &placed);
        // the next: the farthest from every interface; once there are enough and every piece has
        // one, the farthest in the region of the interface that serves the most, while one
        // serves more than `per_interface`
        let mut load = vec![0usize; placed.len()];
        for o in owner.iter().flatten() {
            load[*o] += 1;
        }
        let cut_off = owner.iter().any(Option::is_none);
        let busiest = (0..placed.len()).max_by_key(|&k| (load[k], std::cmp::Reverse(k)));
        let region: Option<usize> = if placed.len() < want || cut_off {
            None
        } else {
            match busiest {
                Some(k) if load[k] > per_interface => Some(k),
                _ => break,
            }
        };
        let next = candidates(&placed)
            .into_iter()
            .filter(|&c| region.is_none_or(|k| owner[c - offset] == Some(k)))
            .max_by_key(|&c| (hops[c - offset], std::cmp::Reverse(c)));
        match next {
            Some(c) if hops[c - offset] > 0 => placed.push(InterfacePort {
                cell: c,
                port: free(c).expect("filtered") as u8,
            }),
            _ => break,
        }
    }
    placed
}

/// Hops from the nearest of `placed` for cells `offset..offset + n`, within them, and which
/// interface that is (the first placed of equals); `usize::MAX` and `None` where none reaches.
fn nearest_interface(
    neighbors: &[[Option<usize>; PORTS]],
    offset: usize,
    n: usize,
    placed: &[InterfacePort],
) -> (Vec<usize>, Vec<Option<usize>>) {
    let mut hops = vec![usize::MAX; n];
    let mut owner = vec![None; n];
    let mut queue = std::collections::VecDeque::new();
    for (k, i) in placed.iter().enumerate() {
        if owner[i.cell - offset].is_none() {
            hops[i.cell - offset] = 0;
            owner[i.cell - offset] = Some(k);
            queue.push_back(i.cell);
        }
    }
    while let Some(c) = queue.pop_front() {
        for &m in neighbors[c].iter().flatten() {
            if (offset..offset + n).contains(&m) && hops[m - offset] == usize::MAX {
                hops[m - offset] = hops[c - offset] + 1;
                owner[m - offset] = owner[c - offset];
                queue.push_back(m);
            }
        }
    }
    (hops, owner)
}

/// Append a patch and its interfaces (given ones are checked; none = first free port of cell 0).
fn push_patch(
    layout: &mut SkinLayout,
    name: String,
    link: usize,
    geometry: usize,
    pc: PatchCells,
    interfaces: &[InterfaceConfig],
    per_interface: usize,
) -> Result<(), BodyError> {
    let patch = layout.patches.len();
    let offset = layout.cell_count();
    if (offset + pc.cells.len()) as f64 > MAX_SKIN_CELLS {
        return Err(BodyError::Invalid(format!(
            "patch `{name}`: the skin would have {} cells; a skin holds at most {MAX_SKIN_CELLS:.0}",
            offset + pc.cells.len()
        )));
    }
    let cells: Vec<MountedCell> = pc
        .cells
        .into_iter()
        .map(|(axial, pose_in_link)| MountedCell {
            patch,
            axial,
            link,
            pose_in_link,
            force_points_m: force_sensor_points(),
        })
        .collect();
    let n = cells.len();
    layout.patches.push(SkinPatch {
        name: name.clone(),
        link,
        geometry,
        wrap_columns: pc.wrap_columns,
        cells,
    });
    let neighbors = layout.neighbors();
    if interfaces.is_empty() {
        let placed = default_interfaces(&neighbors, offset, n, per_interface);
        layout.interfaces.extend(placed);
    }
    for i in interfaces {
        if i.cell >= n || i.port as usize >= PORTS {
            return Err(BodyError::Invalid(format!(
                "patch `{name}`: interface at cell {} port {} does not exist ({n} cells, ports 0..3)",
                i.cell, i.port
            )));
        }
        if neighbors[offset + i.cell][i.port as usize].is_some() {
            return Err(BodyError::Invalid(format!(
                "patch `{name}`: interface at cell {} port {} is wired to a neighbour, not free",
                i.cell, i.port
            )));
        }
        layout.interfaces.push(InterfacePort {
            cell: offset + i.cell,
            port: i.port,
        });
    }
    Ok(())
}

/// Mount patches described by config on a robot (a patch naming no interfaces gets them by the
/// default rule at 250 Hz).
pub fn mount_patches(robot: &Robot, patches: &[PatchConfig]) -> Result<SkinLayout, BodyError> {
    mount_patches_at(robot, patches, CELLS_PER_DEFAULT_INTERFACE)
}

/// [`mount_patches`], a patch naming no interfaces getting one per `per_interface` cells (see
/// [`cells_per_interface`]).
pub fn mount_patches_at(
    robot: &Robot,
    patches: &[PatchConfig],
    per_interface: usize,
) -> Result<SkinLayout, BodyError> {
    let mut layout = SkinLayout::default();
    for pcfg in patches {
        let what = format!("skin patch `{}`", pcfg.name);
        if layout.patches.iter().any(|p| p.name == pcfg.name) {
            return Err(BodyError::Invalid(format!("{what} is defined twice")));
        }
        let link = robot.link_index(&pcfg.link).ok_or_else(|| {
            BodyError::Invalid(format!(
                "{what}: link `{}` does not exist on robot `{}`",
                pcfg.link, robot.name
            ))
        })?;
        let mut pc = patch_cells(robot, link, pcfg.geometry, &pcfg.region, &what)?;
        if let Some(m) = pcfg.max_cells {
            if m == 0 {
                return Err(BodyError::Invalid(format!(
                    "{what}: max_cells must be at least 1"
                )));
            }
            pc.cells.truncate(m);
        }
        push_patch(
            &mut layout,
            pcfg.name.clone(),
            link,
            pcfg.geometry,
            pc,
            &pcfg.interfaces,
            per_interface,
        )?;
    }
    Ok(layout)
}

/// The default skin: every link's collision geometry tiled with as many cells as fit (cylinders
/// and capsules wrapped, boxes per face, spheres a cap, meshes per chart), and one cell on a box
/// too small for a whole cell on any face. Mounted from [`default_skin_config`], so the layout
/// and the config `hexskin skin --out` writes are the same skin.
pub fn default_skin(robot: &Robot) -> Result<SkinLayout, BodyError> {
    mount_patches(robot, &default_skin_config(robot)?.patches)
}

/// [`default_skin`] with interfaces for cells streaming at `rate_hz` ([`cells_per_interface`]).
pub fn default_skin_at(robot: &Robot, rate_hz: f64) -> Result<SkinLayout, BodyError> {
    let per = cells_per_interface(rate_hz);
    mount_patches_at(robot, &default_skin_config(robot)?.patches, per)
}

/// A skin's config with every patch's interfaces written out as `layout` placed them, so that
/// the file mounts the very layout (and its interfaces can be edited).
pub fn config_with_interfaces(config: &SkinConfig, layout: &SkinLayout) -> SkinConfig {
    let offsets = layout.patch_offsets();
    let mut out = config.clone();
    for p in &mut out.patches {
        let Some(li) = layout.patches.iter().position(|lp| lp.name == p.name) else {
            continue;
        };
        let (lo, n) = (offsets[li], layout.patches[li].cells.len());
        p.interfaces = layout
            .interfaces
            .iter()
            .filter(|i| (lo..lo + n).contains(&i.cell))
            .map(|i| InterfaceConfig {
                cell: i.cell - lo,
                port: i.port,
            })
            .collect();
    }
    out
}

/// The patches of [`default_skin`], as config. A mesh gets one patch per chart (`Region::Mesh`,
/// six directions) that lands any cell, its cells listed; a cell closer than a cell's width
/// ([`CELL_ACROSS_FLATS_M`]) to one placed before on the same link (where two charts meet) is
/// left out. Deterministic: links, geometries, faces and lattice rows in order.
pub fn default_skin_config(robot: &Robot) -> Result<SkinConfig, BodyError> {
    let mut patches = Vec::new();
    for (li, link) in robot.links.iter().enumerate() {
        let first = patches.len();
        let mut placed: Vec<Vector3<f64>> = Vec::new();
        for (gi, g) in link.collision.iter().enumerate() {
            let what = format!("default skin on link `{}`", link.name);
            for (suffix, region) in default_regions(&g.shape) {
                let (region, mut pc) = best_offset(robot, li, gi, region, &what)?;
                let region = match region {
                    Region::Mesh { face, center_m, .. } => {
                        pc.cells.retain(|(_, pose)| {
                            let p = pose.translation.vector;
                            let free = placed.iter().all(|o| (o - p).norm() >= CELL_ACROSS_FLATS_M);
                            if free {
                                placed.push(p);
                            }
                            free
                        });
                        let cells = pc.cells.iter().map(|(a, _)| [a.0, a.1]).collect();
                        Region::Mesh {
                            face,
                            center_m,
                            cells: Some(cells),
                        }
                    }
                    other => {
                        placed.extend(pc.cells.iter().map(|(_, pose)| pose.translation.vector));
                        other
                    }
                };
                if pc.cells.is_empty() {
                    continue;
                }
                patches.push(default_patch(link, gi, suffix, region));
            }
        }
        // Boxes too small for a whole cell on any face still get one cell on their largest face.
        if patches.len() == first
            && let Some((gi, g)) = link
                .collision
                .iter()
                .enumerate()
                .find(|(_, g)| matches!(g.shape, Shape::Box { .. }))
            && let Shape::Box { half_extents_m } = &g.shape
        {
            let f = largest_face(half_extents_m);
            let region = Region::Face {
                face: f,
                rows: 1,
                cols: 1,
                center_m: [0.0, 0.0],
            };
            patches.push(default_patch(link, gi, Some(f.label()), region));
        }
    }
    Ok(SkinConfig { patches })
}

/// Lattice offsets a mesh chart tries, as fractions of the pitch along +q and of the row height
/// across: a 3 × 3 grid over one lattice cell.
const MESH_OFFSETS: [f64; 3] = [0.0, 1.0 / 3.0, 2.0 / 3.0];

/// A mesh region at the lattice offset (of [`MESH_OFFSETS`]) that lands the most cells, the first
/// of equals; any other region as it is.
fn best_offset(
    robot: &Robot,
    link: usize,
    geometry: usize,
    region: Region,
    what: &str,
) -> Result<(Region, PatchCells), BodyError> {
    let geom = robot.links[link].collision.get(geometry);
    let (
        Region::Mesh { face, .. },
        Some(Geometry {
            origin,
            shape:
                Shape::Mesh {
                    vertices_m,
                    triangles,
                },
        }),
    ) = (&region, geom)
    else {
        let pc = patch_cells(robot, link, geometry, &region, what)?;
        return Ok((region, pc));
    };
    let chart = mesh_chart::Chart::new(vertices_m, triangles, *face);
    let row_h = CELL_PITCH_M * 3f64.sqrt() / 2.0;
    let mut best: Option<(Region, PatchCells)> = None;
    for fy in MESH_OFFSETS {
        for fx in MESH_OFFSETS {
            let center_m = [fx * CELL_PITCH_M, fy * row_h];
            let pc = chart_cells(what, &chart, *face, center_m, None)?;
            if best
                .as_ref()
                .is_none_or(|(_, b)| pc.cells.len() > b.cells.len())
            {
                let r = Region::Mesh {
                    face: *face,
                    center_m,
                    cells: None,
                };
                best = Some((r, pc));
            }
        }
    }
    let (r, mut pc) = best.expect("nine offsets");
    for c in &mut pc.cells {
        c.1 = origin * c.1;
    }
    Ok((r, pc))
}

fn default_patch(
    link: &crate::robot::Link,
    geometry: usize,
    suffix: Option<&str>,
    region: Region,
) -> PatchConfig {
    PatchConfig {
        name: match suffix {
            Some(s) => format!("{}/{geometry}/{s}", link.name),
            None => format!("{}/{geometry}", link.name),
        },
        link: link.name.clone(),
        geometry,
        region,
        max_cells: None,
        interfaces: Vec::new(),
    }
}

/// The regions the default skin tries on a shape, each with its patch name's suffix.
fn default_regions(shape: &Shape) -> Vec<(Option<&'static str>, Region)> {
    let row_h = CELL_PITCH_M * 3f64.sqrt() / 2.0;
    match shape {
        Shape::Cylinder { radius_m, length_m } | Shape::Capsule { radius_m, length_m } => {
            let rows = ((length_m / row_h).floor() as u32 + 1).max(1);
            let rows = if (rows - 1) as f64 * row_h > *length_m {
                1
            } else {
                rows
            };
            let circ = 2.0 * std::f64::consts::PI * (radius_m + MOUNT_HEIGHT_M);
            let cols = if circ / CELL_PITCH_M >= 3.0 {
                None
            } else {
                Some(1)
            };
            vec![(
                None,
                Region::Band {
                    rows,
                    cols,
                    center_m: 0.0,
                    angle_center_rad: 0.0,
                },
            )]
        }
        Shape::Box { half_extents_m } => Face::ALL
            .iter()
            .filter_map(|&f| box_face_region(half_extents_m, f).map(|r| (Some(f.label()), r)))
            .collect(),
        Shape::Sphere { radius_m } => {
            let rings = ((std::f64::consts::FRAC_PI_2 * radius_m) / CELL_PITCH_M).floor() as u32;
            vec![(
                None,
                Region::Cap {
                    rings,
                    pole: Face::PosZ,
                },
            )]
        }
        Shape::Mesh { .. } => Face::ALL
            .iter()
            .map(|&f| {
                (
                    Some(f.label()),
                    Region::Mesh {
                        face: f,
                        center_m: [0.0, 0.0],
                        cells: None,
                    },
                )
            })
            .collect(),
    }
}

/// The largest lattice piece that fits on face `f` of a box, if a whole cell fits at all.
fn box_face_region(half_extents_m: &Vector3<f64>, f: Face) -> Option<Region> {
    let row_h = CELL_PITCH_M * 3f64.sqrt() / 2.0;
    let (n, u) = f.axes();
    let v = n.cross(&u);
    let (su, sv) = (
        2.0 * u.abs().dot(half_extents_m),
        2.0 * v.abs().dot(half_extents_m),
    );
    let rows = (sv / row_h).floor() as u32 + 1;
    let rows = if sv < row_h {
        1
    } else {
        rows.min((sv / row_h).floor() as u32 + 1)
    };
    // Odd rows are shifted by half a pitch: keep the widest row inside.
    let extra = if rows > 1 { 0.5 } else { 0.0 };
    let mut cols = ((su / CELL_PITCH_M - extra).floor() as i64 + 1).max(0) as u32;
    // the face patch centres the lattice on its cells' mean, so with an odd number of rows the
    // shifted rows reach a little further on one side: check as the face patch will, one column
    // fewer until it fits
    while cols > 0 && !face_lattice_fits(rows, cols, su, sv) {
        cols -= 1;
    }
    if cols == 0 || su < CELL_ACROSS_FLATS_M || sv < CELL_ACROSS_FLATS_M {
        return None;
    }
    Some(Region::Face {
        face: f,
        rows,
        cols,
        center_m: [0.0, 0.0],
    })
}

fn largest_face(half: &Vector3<f64>) -> Face {
    let areas = [half.y * half.z, half.x * half.z, half.x * half.y];
    let k = (0..3)
        .max_by(|&a, &b| areas[a].total_cmp(&areas[b]))
        .unwrap_or(0);
    [Face::PosX, Face::PosY, Face::PosZ][k]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two pieces of one patch that no wire joins: each gets an interface, though four cells
    /// need only one by count; a connected patch keeps its one.
    #[test]
    fn every_piece_of_a_patch_gets_an_interface() {
        fn wire(n: &mut [[Option<usize>; PORTS]], a: usize, pa: usize, b: usize, pb: usize) {
            n[a][pa] = Some(b);
            n[b][pb] = Some(a);
        }
        let mut neighbors = vec![[None; PORTS]; 4];
        wire(&mut neighbors, 0, 0, 1, 2);
        wire(&mut neighbors, 2, 0, 3, 2);
        let placed = default_interfaces(&neighbors, 0, 4, CELLS_PER_DEFAULT_INTERFACE);
        assert_eq!(placed.len(), 2, "{placed:?}");
        assert!(placed.iter().any(|i| i.cell < 2) && placed.iter().any(|i| i.cell >= 2));
        wire(&mut neighbors, 1, 1, 2, 3);
        assert_eq!(
            default_interfaces(&neighbors, 0, 4, CELLS_PER_DEFAULT_INTERFACE).len(),
            1
        );
        // at a rate where a port serves two cells, the connected four get two
        assert_eq!(default_interfaces(&neighbors, 0, 4, 2).len(), 2);
    }
}
