//! Unfolding a touch trajectory from the curved surface to the plane (000, "Unfolding").
//!
//! Isomap (Tenenbaum et al., ref. 43 of 000): a k-nearest-neighbour graph over the trajectory and
//! surface points sampled around it, geodesic distances by Dijkstra, classical MDS to 2D. A plain
//! plane projection (PCA plane of the trajectory) is given beside it for comparison. Both embeddings
//! are turned so that the symbol reads as seen from outside the surface (no mirror image).

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use nalgebra::{DMatrix, Matrix2, Matrix3, Point3, SymmetricEigen, Unit, Vector2, Vector3};

use super::{SurfaceSource, Symbol, TouchError};

/// Which unfolding to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnfoldMethod {
    Isomap,
    PlaneProjection,
}

/// Knobs of the unfolding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnfoldParams {
    /// Neighbours per point in the Isomap graph.
    pub neighbours: usize,
    /// Surface points are taken within this distance of the trajectory.
    pub surface_radius_m: f64,
    /// Spacing of the surface points (000: about five per direction around a point).
    pub surface_spacing_m: f64,
    /// At most this many trajectory points enter the graph (the rest are interpolated).
    pub max_trajectory_points: usize,
    /// At most this many surface points enter the graph.
    pub max_surface_points: usize,
}

impl Default for UnfoldParams {
    fn default() -> Self {
        Self {
            neighbours: 16,
            surface_radius_m: 0.006,
            surface_spacing_m: 0.002,
            max_trajectory_points: 120,
            max_surface_points: 900,
        }
    }
}

/// A symbol in the plane: strokes of (position in metres, force in newtons).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Flat2d {
    pub strokes: Vec<Vec<(Vector2<f64>, f64)>>,
}

impl Flat2d {
    pub fn points(&self) -> impl Iterator<Item = &Vector2<f64>> {
        self.strokes.iter().flat_map(|s| s.iter().map(|(p, _)| p))
    }
}

/// Unfold a symbol to the plane.
pub fn unfold(
    symbol: &Symbol,
    surface: &SurfaceSource<'_>,
    method: UnfoldMethod,
    params: &UnfoldParams,
) -> Result<Flat2d, TouchError> {
    let pts: Vec<Point3<f64>> = symbol.points().map(|p| p.p_m).collect();
    let lengths: Vec<usize> = symbol.strokes.iter().map(|s| s.points.len()).collect();
    let flat = unfold_points(
        &pts,
        &lengths,
        symbol.outward_normal,
        surface,
        method,
        params,
    )?;
    let mut it = flat.into_iter();
    let strokes = symbol
        .strokes
        .iter()
        .map(|s| {
            s.points
                .iter()
                .map(|p| (it.next().unwrap_or_default(), p.force_n))
                .collect()
        })
        .collect();
    Ok(Flat2d { strokes })
}

/// Unfold a list of points given as consecutive strokes of `stroke_lengths` points. Returns one
/// 2D point per input point.
pub fn unfold_points(
    pts: &[Point3<f64>],
    stroke_lengths: &[usize],
    outward_normal: Unit<Vector3<f64>>,
    surface: &SurfaceSource<'_>,
    method: UnfoldMethod,
    params: &UnfoldParams,
) -> Result<Vec<Vector2<f64>>, TouchError> {
    if pts.len() < 3 {
        return Err(TouchError::Unfold(format!(
            "{} points are too few to unfold (need 3)",
            pts.len()
        )));
    }
    let anchors = pick_anchors(pts, stroke_lengths, params.max_trajectory_points);
    let anchor_pts: Vec<Point3<f64>> = anchors.iter().map(|&i| pts[i]).collect();
    let anchor_2d = match method {
        UnfoldMethod::PlaneProjection => plane_projection(&anchor_pts, outward_normal),
        UnfoldMethod::Isomap => {
            let mut graph_pts = anchor_pts.clone();
            if let Some(mesh) = surface.mesh() {
                graph_pts.extend(surface_points(mesh, &anchor_pts, params));
            }
            let y = isomap(&graph_pts, anchor_pts.len(), params.neighbours)?;
            orient(&anchor_pts, y, outward_normal)
        }
    };
    Ok(interpolate(pts, stroke_lengths, &anchors, &anchor_2d))
}

/// Indices of the points that enter the embedding: per stroke, points at least `gap` apart along
/// the path, always the first and last of each stroke.
fn pick_anchors(pts: &[Point3<f64>], stroke_lengths: &[usize], max_points: usize) -> Vec<usize> {
    let total: f64 = strokes_of(stroke_lengths, pts.len())
        .map(|(a, b)| {
            pts[a..b]
                .windows(2)
                .map(|w| (w[1] - w[0]).norm())
                .sum::<f64>()
        })
        .sum();
    let gap = total / max_points.max(4) as f64;
    let mut out = Vec::new();
    for (a, b) in strokes_of(stroke_lengths, pts.len()) {
        out.push(a);
        let mut acc = 0.0;
        for i in a + 1..b {
            acc += (pts[i] - pts[i - 1]).norm();
            if acc >= gap || i == b - 1 {
                out.push(i);
                acc = 0.0;
            }
        }
    }
    out
}

fn strokes_of(stroke_lengths: &[usize], n: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
    let mut start = 0;
    stroke_lengths.iter().filter_map(move |&len| {
        let a = start;
        let b = (start + len).min(n);
        start = b;
        (b > a).then_some((a, b))
    })
}

/// 2D positions for all points, interpolated by arc length between the anchors of their stroke.
fn interpolate(
    pts: &[Point3<f64>],
    stroke_lengths: &[usize],
    anchors: &[usize],
    a2d: &[Vector2<f64>],
) -> Vec<Vector2<f64>> {
    let mut out = vec![Vector2::zeros(); pts.len()];
    let pos: HashMap<usize, usize> = anchors.iter().enumerate().map(|(k, &i)| (i, k)).collect();
    for (a, b) in strokes_of(stroke_lengths, pts.len()) {
        let mut prev = a;
        for i in a + 1..b {
            if let Some(&k) = pos.get(&i) {
                let (ka, kb) = (pos[&prev], k);
                let seg: f64 = (prev + 1..=i).map(|j| (pts[j] - pts[j - 1]).norm()).sum();
                let mut acc = 0.0;
                for j in prev + 1..i {
                    acc += (pts[j] - pts[j - 1]).norm();
                    let u = if seg > 0.0 { acc / seg } else { 0.0 };
                    out[j] = a2d[ka] * (1.0 - u) + a2d[kb] * u;
                }
                out[i] = a2d[kb];
                prev = i;
            }
        }
        out[a] = a2d[pos[&a]];
    }
    out
}

/// Surface points over the region of the symbol: within `surface_radius_m` of the ball that holds
/// the trajectory (so that geodesics can cut across between strokes), from the mesh vertices and
/// from points spread over its triangles, thinned to one per `surface_spacing_m` cube.
fn surface_points(
    mesh: &super::SurfaceMesh,
    traj: &[Point3<f64>],
    params: &UnfoldParams,
) -> Vec<Point3<f64>> {
    let centre =
        Point3::from(traj.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / traj.len() as f64);
    let reach =
        traj.iter().map(|p| (p - centre).norm()).fold(0.0, f64::max) + params.surface_radius_m;
    let key = |p: &Point3<f64>, c: f64| {
        (
            (p.x / c).floor() as i64,
            (p.y / c).floor() as i64,
            (p.z / c).floor() as i64,
        )
    };
    let mut candidates = Vec::new();
    for tri in &mesh.triangles {
        let v = [
            mesh.vertex_m(tri[0]),
            mesh.vertex_m(tri[1]),
            mesh.vertex_m(tri[2]),
        ];
        let edge = (v[1] - v[0])
            .norm()
            .max((v[2] - v[1]).norm())
            .max((v[0] - v[2]).norm());
        if v.iter().all(|q| (q - centre).norm() > reach + edge) {
            continue;
        }
        let n = ((edge / params.surface_spacing_m).ceil() as usize).clamp(1, 64);
        for i in 0..=n {
            for j in 0..=n - i {
                let (a, b) = (i as f64 / n as f64, j as f64 / n as f64);
                let q =
                    Point3::from(v[0].coords * (1.0 - a - b) + v[1].coords * a + v[2].coords * b);
                if (q - centre).norm() <= reach {
                    candidates.push(q);
                }
            }
        }
    }
    let mut spacing = params.surface_spacing_m;
    loop {
        let mut seen = std::collections::HashSet::new();
        let kept: Vec<Point3<f64>> = candidates
            .iter()
            .filter(|q| seen.insert(key(q, spacing)))
            .copied()
            .collect();
        if kept.len() <= params.max_surface_points || spacing > 1.0 {
            return kept;
        }
        spacing *= 1.2;
    }
}

#[derive(Clone, Copy, PartialEq)]
struct Visit(f64, usize);
impl Eq for Visit {}
impl PartialOrd for Visit {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Visit {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

/// Isomap to 2D of the first `n_embed` points: a k-NN graph over all points (grown until
/// connected; the other points only relay geodesics), geodesic distances between the embedded
/// points by Dijkstra, classical MDS.
pub fn isomap(
    pts: &[Point3<f64>],
    n_embed: usize,
    k: usize,
) -> Result<Vec<Vector2<f64>>, TouchError> {
    let n = pts.len();
    let mut k = k.clamp(2, n.saturating_sub(1).max(1));
    let adj = loop {
        let adj = knn_graph(pts, k);
        if connected(&adj) {
            break adj;
        }
        if k >= n - 1 {
            return Err(TouchError::Unfold(
                "the neighbourhood graph is not connected".into(),
            ));
        }
        k = (k * 2).min(n - 1);
    };
    // geodesic distances, squared, into a dense matrix
    let m = n_embed.min(n);
    let mut d2 = DMatrix::<f64>::zeros(m, m);
    let mut dist = vec![f64::INFINITY; n];
    let mut heap = BinaryHeap::new();
    for s in 0..m {
        dist.iter_mut().for_each(|d| *d = f64::INFINITY);
        dist[s] = 0.0;
        heap.push(Visit(0.0, s));
        while let Some(Visit(d, u)) = heap.pop() {
            if d > dist[u] {
                continue;
            }
            for &(v, w) in &adj[u] {
                let nd = d + w;
                if nd < dist[v] {
                    dist[v] = nd;
                    heap.push(Visit(nd, v));
                }
            }
        }
        for t in 0..m {
            d2[(s, t)] = dist[t] * dist[t];
        }
    }
    // symmetrize (Dijkstra is exact, but rounding differs by direction)
    let d2 = (&d2 + d2.transpose()) * 0.5;
    classical_mds(&d2, &pts[..m])
}

fn knn_graph(pts: &[Point3<f64>], k: usize) -> Vec<Vec<(usize, f64)>> {
    let n = pts.len();
    let mut adj: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    let mut row: Vec<(f64, usize)> = Vec::with_capacity(n);
    for i in 0..n {
        row.clear();
        row.extend(
            (0..n)
                .filter(|&j| j != i)
                .map(|j| ((pts[i] - pts[j]).norm(), j)),
        );
        let kk = k.min(row.len());
        if kk == 0 {
            continue;
        }
        row.select_nth_unstable_by(kk - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(d, j) in &row[..kk] {
            adj[i].push((j, d));
            adj[j].push((i, d));
        }
    }
    for a in &mut adj {
        a.sort_by_key(|x| x.0);
        a.dedup_by(|x, y| x.0 == y.0);
    }
    adj
}

fn connected(adj: &[Vec<(usize, f64)>]) -> bool {
    let mut seen = vec![false; adj.len()];
    let mut stack = vec![0];
    seen[0] = true;
    let mut count = 1;
    while let Some(u) = stack.pop() {
        for &(v, _) in &adj[u] {
            if !seen[v] {
                seen[v] = true;
                count += 1;
                stack.push(v);
            }
        }
    }
    count == adj.len()
}

/// Classical MDS of squared distances to 2D: top two eigenvectors of the double-centred matrix by
/// subspace iteration started from the centred 3D coordinates (deterministic, fast to converge on a
/// surface patch, where the third eigenvalue is small).
fn classical_mds(d2: &DMatrix<f64>, pts: &[Point3<f64>]) -> Result<Vec<Vector2<f64>>, TouchError> {
    let n = d2.nrows();
    let row_mean: Vec<f64> = (0..n).map(|i| d2.row(i).mean()).collect();
    let all_mean = row_mean.iter().sum::<f64>() / n as f64;
    let mut b = DMatrix::<f64>::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            b[(i, j)] = -0.5 * (d2[(i, j)] - row_mean[i] - row_mean[j] + all_mean);
        }
    }
    let centroid = pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n as f64;
    let mut v = DMatrix::<f64>::from_fn(n, 3, |i, k| pts[i].coords[k] - centroid[k]);
    orthonormalize(&mut v)?;
    for _ in 0..60 {
        let prev = v.clone();
        v = &b * &v;
        orthonormalize(&mut v)?;
        let change = (&v * v.transpose() * &prev - &prev).norm();
        if change < 1e-9 {
            break;
        }
    }
    // Rayleigh–Ritz in the 3D subspace
    let small = v.transpose() * &b * &v;
    let small = Matrix3::from_fn(|i, j| 0.5 * (small[(i, j)] + small[(j, i)]));
    let eig = SymmetricEigen::new(small);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let mut out = vec![Vector2::zeros(); n];
    for (axis, &e) in order.iter().take(2).enumerate() {
        let lambda = eig.eigenvalues[e];
        if lambda.is_nan() || lambda <= 0.0 {
            return Err(TouchError::Unfold(
                "the points span less than two dimensions".into(),
            ));
        }
        let dir = &v * eig.eigenvectors.column(e);
        let s = lambda.sqrt();
        for i in 0..n {
            out[i][axis] = dir[i] * s;
        }
    }
    Ok(out)
}

fn orthonormalize(v: &mut DMatrix<f64>) -> Result<(), TouchError> {
    for c in 0..v.ncols() {
        for p in 0..c {
            let d = v.column(c).dot(&v.column(p));
            let pc = v.column(p).clone_owned();
            let mut col = v.column_mut(c);
            col -= pc * d;
        }
        let norm = v.column(c).norm();
        if norm.is_nan() || norm <= 1e-300 {
            // a degenerate start (e.g. a planar, axis-aligned patch): fill deterministically
            let n = v.nrows();
            for i in 0..n {
                v[(i, c)] = ((i * (c + 3)) % 7) as f64 - 3.0;
            }
            for p in 0..c {
                let d = v.column(c).dot(&v.column(p));
                let pc = v.column(p).clone_owned();
                let mut col = v.column_mut(c);
                col -= pc * d;
            }
            let norm = v.column(c).norm();
            if norm.is_nan() || norm <= 1e-300 {
                return Err(TouchError::Unfold("degenerate point set".into()));
            }
            v.column_mut(c).scale_mut(1.0 / norm);
        } else {
            v.column_mut(c).scale_mut(1.0 / norm);
        }
    }
    Ok(())
}

/// Centre the embedding and flip it if needed so that (x, y, outward normal) is right-handed,
/// judged by the least-squares linear map from the 2D coordinates to the 3D points.
fn orient(
    pts: &[Point3<f64>],
    mut y: Vec<Vector2<f64>>,
    normal: Unit<Vector3<f64>>,
) -> Vec<Vector2<f64>> {
    let n = pts.len() as f64;
    let c3 = pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let c2 = y.iter().fold(Vector2::zeros(), |a, p| a + p) / n;
    let mut yty = Matrix2::zeros();
    let mut xty = nalgebra::Matrix3x2::zeros();
    for (p, q) in pts.iter().zip(&y) {
        let dq = q - c2;
        yty += dq * dq.transpose();
        xty += (p.coords - c3) * dq.transpose();
    }
    let j = yty.try_inverse().map(|inv| xty * inv).unwrap_or(xty);
    let handed = j.column(0).cross(&j.column(1)).dot(&normal);
    for q in &mut y {
        *q -= c2;
        if handed < 0.0 {
            q.y = -q.y;
        }
    }
    y
}

/// Orthogonal projection on the best-fit plane of the points, seen from outside.
pub fn plane_projection(pts: &[Point3<f64>], normal: Unit<Vector3<f64>>) -> Vec<Vector2<f64>> {
    let n = pts.len() as f64;
    let c = pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mut cov = Matrix3::zeros();
    for p in pts {
        let d = p.coords - c;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let e1: Vector3<f64> = eig.eigenvectors.column(order[0]).into();
    let mut e2: Vector3<f64> = eig.eigenvectors.column(order[1]).into();
    if e1.cross(&e2).dot(&normal) < 0.0 {
        e2 = -e2;
    }
    pts.iter()
        .map(|p| Vector2::new((p.coords - c).dot(&e1), (p.coords - c).dot(&e2)))
        .collect()
}

/// How far an unfolded symbol is from the intended flat one.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Distortion {
    /// Mean over strokes of |length in the plane / intended length − 1|, after the one global
    /// scale that best matches the total length (the rasterizer normalizes scale anyway).
    pub stroke_length_error: f64,
    /// That global scale: total length in the plane / intended total length.
    pub scale: f64,
    /// Mean absolute error of angles between chords of the symbol, in degrees.
    pub angle_error_deg: f64,
}

/// Compare an unfolded point list with the intended flat one (same points, same strokes): stroke
/// lengths, and the angle at the middle point of triples of points spread over the symbol.
pub fn distortion(
    intended: &[Vector2<f64>],
    unfolded: &[Vector2<f64>],
    stroke_lengths: &[usize],
) -> Distortion {
    let n = intended.len().min(unfolded.len());
    let lens: Vec<(f64, f64)> = strokes_of(stroke_lengths, n)
        .map(|(a, b)| {
            let l0: f64 = intended[a..b]
                .windows(2)
                .map(|w| (w[1] - w[0]).norm())
                .sum();
            let l1: f64 = unfolded[a..b]
                .windows(2)
                .map(|w| (w[1] - w[0]).norm())
                .sum();
            (l0, l1)
        })
        .filter(|(l0, _)| *l0 > 0.0)
        .collect();
    let total0: f64 = lens.iter().map(|l| l.0).sum();
    let total1: f64 = lens.iter().map(|l| l.1).sum();
    let scale = if total0 > 0.0 { total1 / total0 } else { 1.0 };
    let strokes = lens.len();
    let len_err: f64 = lens
        .iter()
        .map(|(l0, l1)| (l1 / (l0 * scale) - 1.0).abs())
        .sum();
    let picks: Vec<usize> = (0..12).map(|k| k * (n - 1) / 11).collect();
    let mut ang_err = 0.0;
    let mut count = 0;
    for &i in &picks {
        for &j in &picks {
            for &k in &picks {
                if i < k && j != i && j != k {
                    let a0 = angle(intended[i] - intended[j], intended[k] - intended[j]);
                    let a1 = angle(unfolded[i] - unfolded[j], unfolded[k] - unfolded[j]);
                    if let (Some(a0), Some(a1)) = (a0, a1) {
                        let d = (a0 - a1 + std::f64::consts::PI)
                            .rem_euclid(2.0 * std::f64::consts::PI)
                            - std::f64::consts::PI;
                        ang_err += d.abs().to_degrees();
                        count += 1;
                    }
                }
            }
        }
    }
    Distortion {
        stroke_length_error: if strokes > 0 {
            len_err / strokes as f64
        } else {
            0.0
        },
        angle_error_deg: if count > 0 {
            ang_err / count as f64
        } else {
            0.0
        },
        scale,
    }
}

fn angle(u: Vector2<f64>, v: Vector2<f64>) -> Option<f64> {
    (u.norm() > 1e-9 && v.norm() > 1e-9).then(|| (u.x * v.y - u.y * v.x).atan2(u.dot(&v)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::touch::SurfaceMesh;
    use std::borrow::Cow;

    /// A cylinder patch (axis z, radius r) as a mesh, and points of an intended flat curve wrapped
    /// onto it isometrically.
    fn cylinder(r: f64) -> SurfaceMesh {
        let mut vertices = Vec::new();
        let (na, nz) = (60, 30);
        for i in 0..na {
            let a = -1.2 + 2.4 * i as f64 / (na - 1) as f64;
            for j in 0..nz {
                let z = -0.04 + 0.08 * j as f64 / (nz - 1) as f64;
                vertices.push([r * a.cos(), r * a.sin(), z]);
            }
        }
        let mut triangles = Vec::new();
        for i in 0..na - 1 {
            for j in 0..nz - 1 {
                let v = i * nz + j;
                triangles.push([v, v + nz, v + 1]);
                triangles.push([v + 1, v + nz, v + nz + 1]);
            }
        }
        SurfaceMesh {
            vertices,
            triangles,
        }
    }

    fn wrap(flat: &[Vector2<f64>], r: f64) -> Vec<Point3<f64>> {
        flat.iter()
            .map(|q| Point3::new(r * (q.x / r).cos(), r * (q.x / r).sin(), q.y))
            .collect()
    }

    fn letter_l() -> Vec<Vector2<f64>> {
        let mut v: Vec<_> = (0..=40)
            .map(|i| Vector2::new(-0.02, 0.025 - 0.00125 * i as f64))
            .collect();
        v.extend((1..=40).map(|i| Vector2::new(-0.02 + 0.001 * i as f64, -0.025)));
        v
    }

    #[test]
    fn isomap_unrolls_a_cylinder_better_than_projection() {
        let r = 0.03;
        let mesh = cylinder(r);
        let flat = letter_l();
        let pts = wrap(&flat, r);
        let normal = Unit::new_normalize(Vector3::x());
        let src = SurfaceSource::Mesh(Cow::Owned(mesh));
        let p = UnfoldParams::default();
        let lens = [41, flat.len() - 41];
        let iso = unfold_points(&pts, &lens, normal, &src, UnfoldMethod::Isomap, &p).unwrap();
        let pro =
            unfold_points(&pts, &lens, normal, &src, UnfoldMethod::PlaneProjection, &p).unwrap();
        let di = distortion(&flat, &iso, &lens);
        let dp = distortion(&flat, &pro, &lens);
        assert!(di.stroke_length_error < 0.02, "{di:?}");
        assert!(
            di.stroke_length_error < 0.5 * dp.stroke_length_error,
            "{di:?} vs {dp:?}"
        );
        assert!(di.angle_error_deg < 3.0, "{di:?}");
    }

    #[test]
    fn unfolding_is_not_mirrored() {
        // an "L" read from outside: the foot points to +x of the flat frame; the signed area
        // of (stem, foot) must keep its sign after unfolding
        let r = 0.05;
        let flat = letter_l();
        let pts = wrap(&flat, r);
        let normal = Unit::new_normalize(Vector3::x());
        let src = SurfaceSource::Mesh(Cow::Owned(cylinder(r)));
        for m in [UnfoldMethod::Isomap, UnfoldMethod::PlaneProjection] {
            let y = unfold_points(
                &pts,
                &[flat.len()],
                normal,
                &src,
                m,
                &UnfoldParams::default(),
            )
            .unwrap();
            let stem = y[40] - y[0];
            let foot = y[80] - y[40];
            let s0 = (flat[40] - flat[0]).perp(&(flat[80] - flat[40]));
            assert!(stem.perp(&foot) * s0 > 0.0, "{m:?} mirrored the symbol");
        }
    }

    #[test]
    fn too_few_points_is_an_error() {
        let e = unfold_points(
            &[Point3::origin(), Point3::new(0.01, 0.0, 0.0)],
            &[2],
            Vector3::z_axis(),
            &SurfaceSource::TrajectoryOnly,
            UnfoldMethod::Isomap,
            &UnfoldParams::default(),
        )
        .unwrap_err();
        assert!(matches!(e, TouchError::Unfold(_)));
    }
}
