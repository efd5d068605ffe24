//! Typed errors of the touch pipeline: one line, naming the field or stage that failed.

use thiserror::Error;

/// What can be wrong with a touch trajectory or its surface.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TouchError {
    #[error("touch trajectory is empty: `samples` has no entries")]
    EmptyTrajectory,
    #[error("{field} is not a finite number")]
    NonFinite { field: String },
    #[error("samples[{index}].t = {t} s goes back in time (previous sample at {previous} s)")]
    TimeGoesBack { index: usize, t: f64, previous: f64 },
    #[error(
        "surface.triangles[{triangle}] refers to vertex {vertex}, but the mesh has {vertices} vertices"
    )]
    BadTriangleIndex {
        triangle: usize,
        vertex: usize,
        vertices: usize,
    },
    #[error("surface.triangles[{triangle}] repeats vertex {vertex} (a degenerate triangle)")]
    DegenerateTriangle { triangle: usize, vertex: usize },
    #[error("surface has no triangles")]
    EmptySurface,
    #[error("no surface: the file has no `surface` and {0}")]
    NoSurface(String),
    #[error("no contact: no sample has a force of at least {threshold_n} N (the stroke threshold)")]
    NoContact { threshold_n: f64 },
    #[error("unfolding failed: {0}")]
    Unfold(String),
    #[error("bad parameter {name}: {why}")]
    BadParameter { name: &'static str, why: String },
}
