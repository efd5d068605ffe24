//! Hexagonal lattice geometry in axial coordinates, and which ports face which neighbour.
//!
//! In a patch's 2D frame, cell (q, r) sits at x = pitch·(q + r/2), y = pitch·(√3/2)·r. Edge k of a
//! cell (k = 0..5) faces 60°·k; its neighbour across edge k is at `(q, r) + DIRS[k]`. Ports sit on
//! edges 0, 1, 3, 4 (see `cells::port_edge`), so two neighbours are wired when the shared edge carries
//! a port on both sides — which is always the case for edges 0/3 and 1/4, never for 2/5.

use cells::{edge_port, opposite_port, port_edge};

/// Axial coordinates of a cell in a patch.
pub type Axial = (i32, i32);

/// Neighbour offsets per edge k (facing 60°·k).
pub const DIRS: [Axial; 6] = [(1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1)];

/// The neighbour of `a` behind port `p`.
pub fn port_neighbor(a: Axial, p: u8) -> Axial {
    let d = DIRS[port_edge(p) as usize];
    (a.0 + d.0, a.1 + d.1)
}

/// Which port of `a` faces `b`, if they are wired neighbours.
pub fn port_towards(a: Axial, b: Axial) -> Option<u8> {
    let d = (b.0 - a.0, b.1 - a.1);
    let e = DIRS.iter().position(|&x| x == d)? as u8;
    edge_port(e)
}

/// Hex distance between two cells.
pub fn distance(a: Axial, b: Axial) -> i32 {
    let (dq, dr) = (a.0 - b.0, a.1 - b.1);
    (dq.abs() + dr.abs() + (dq + dr).abs()) / 2
}

/// Axial coordinates of row `row`, column `col` of a rectangular patch (odd rows shifted right).
pub fn offset_to_axial(row: i32, col: i32) -> Axial {
    (col - (row - (row & 1)) / 2, row)
}

/// Inverse of [`offset_to_axial`].
pub fn axial_to_offset(a: Axial) -> (i32, i32) {
    let row = a.1;
    (row, a.0 + (row - (row & 1)) / 2)
}

/// The cells of a `rows × cols` rectangle, row by row.
pub fn rectangle(rows: u32, cols: u32) -> Vec<Axial> {
    let mut v = Vec::with_capacity((rows * cols) as usize);
    for r in 0..rows as i32 {
        for c in 0..cols as i32 {
            v.push(offset_to_axial(r, c));
        }
    }
    v
}

/// `n` cells grown compactly around (0, 0): ring after ring, each ring walked in order.
pub fn compact(n: u32) -> Vec<Axial> {
    let mut v = Vec::with_capacity(n as usize);
    if n == 0 {
        return v;
    }
    v.push((0, 0));
    let mut radius = 1;
    while v.len() < n as usize {
        // start at DIRS[4] * radius and walk the six sides
        let mut cur = (DIRS[4].0 * radius, DIRS[4].1 * radius);
        for d in DIRS {
            for _ in 0..radius {
                if v.len() < n as usize {
                    v.push(cur);
                }
                cur = (cur.0 + d.0, cur.1 + d.1);
            }
        }
        radius += 1;
    }
    v
}

/// A straight chain of `n` cells along edge 0 (port 0 → port 2).
pub fn chain(n: u32) -> Vec<Axial> {
    (0..n as i32).map(|q| (q, 0)).collect()
}

/// Check `opposite_port` against the geometry: the port facing back is the opposite one.
pub fn opposite_is_consistent() -> bool {
    (0..4u8).all(|p| port_towards(port_neighbor((0, 0), p), (0, 0)) == Some(opposite_port(p)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ports_face_back() {
        assert!(opposite_is_consistent());
    }

    #[test]
    fn compact_is_compact() {
        let v = compact(19);
        assert_eq!(v.len(), 19);
        assert!(v.iter().all(|&a| distance(a, (0, 0)) <= 2));
        let mut s = v.clone();
        s.sort();
        s.dedup();
        assert_eq!(s.len(), 19);
    }

    #[test]
    fn offset_roundtrip() {
        for r in -5..5 {
            for c in -5..5 {
                assert_eq!(axial_to_offset(offset_to_axial(r, c)), (r, c));
            }
        }
    }

    #[test]
    fn rectangle_neighbours_are_adjacent() {
        let v = rectangle(3, 4);
        for &a in &v {
            for p in 0..4 {
                assert_eq!(distance(a, port_neighbor(a, p)), 1);
            }
        }
    }
}
