//! Triangle meshes from the bytes of an STL, OBJ or COLLADA (DAE) file, through the `mesh-loader`
//! crate: every mesh of the file merged into one [`Shape::Mesh`], scaled per axis (URDF's
//! `scale`). Reading the file is the caller's (this crate does no I/O); the size is bounded before
//! anything is allocated, and a file that is empty, truncated or not a mesh is an error that says
//! which.

use nalgebra::{Point3, Vector3};

use crate::robot::Shape;

/// The most triangles one mesh may have: a detailed robot link has 10⁴–10⁵; a declared count far
/// beyond is a broken or hostile file, refused before it is read.
pub const MAX_TRIANGLES: usize = 2_000_000;
/// The largest mesh file read (bytes): 2 M binary STL triangles are 100 MB.
pub const MAX_MESH_BYTES: u64 = 256 * 1024 * 1024;

/// The mesh formats read, by file extension (lower case).
pub const MESH_EXTENSIONS: [&str; 3] = ["stl", "obj", "dae"];

/// The shape of mesh file `name` (for its extension and the messages) from its `bytes`, scaled by
/// `scale` per axis.
pub fn parse_mesh(name: &str, bytes: &[u8], scale: Vector3<f64>) -> Result<Shape, String> {
    let ext = std::path::Path::new(name)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if !MESH_EXTENSIONS.contains(&ext.as_str()) {
        return Err(format!(
            "`{name}` is not a mesh this reads (STL, OBJ or COLLADA .dae)"
        ));
    }
    if bytes.is_empty() {
        return Err(format!("mesh `{name}` is empty"));
    }
    if !scale.iter().all(|s| s.is_finite() && *s != 0.0) {
        return Err(format!(
            "mesh `{name}`: scale {scale:?} must be finite and non-zero"
        ));
    }
    if ext == "stl" {
        check_binary_stl(name, bytes)?;
    }
    let scene = mesh_loader::Loader::default()
        .load_from_slice(bytes, name)
        .map_err(|e| format!("mesh `{name}` does not parse: {e}"))?;
    let mut vertices_m: Vec<Point3<f64>> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    for m in &scene.meshes {
        let offset = vertices_m.len() as u64;
        if triangles.len() + m.faces.len() > MAX_TRIANGLES {
            return Err(format!(
                "mesh `{name}` has more than {MAX_TRIANGLES} triangles"
            ));
        }
        for f in &m.faces {
            if f.iter().any(|&i| i as usize >= m.vertices.len()) {
                return Err(format!("mesh `{name}`: a face names a vertex it lacks"));
            }
            let t = f.map(|i| (offset + u64::from(i)) as u32);
            triangles.push(t);
        }
        vertices_m.extend(m.vertices.iter().map(|v| {
            Point3::new(
                f64::from(v[0]) * scale.x,
                f64::from(v[1]) * scale.y,
                f64::from(v[2]) * scale.z,
            )
        }));
    }
    if triangles.is_empty() {
        return Err(format!("mesh `{name}` has no triangles"));
    }
    if vertices_m
        .iter()
        .any(|p| !p.coords.iter().all(|c| c.is_finite()))
    {
        return Err(format!(
            "mesh `{name}` has a vertex that is not a finite number"
        ));
    }
    // a negative scale turns the surface inside out: keep the normals outward
    if scale.x * scale.y * scale.z < 0.0 {
        for t in &mut triangles {
            t.swap(1, 2);
        }
    }
    Ok(Shape::Mesh {
        vertices_m,
        triangles,
    })
}

/// A binary STL (80-byte header, a triangle count, 50 bytes per triangle) declares its size:
/// refuse a count beyond [`MAX_TRIANGLES`] and a file shorter than it says, before parsing. An
/// ASCII STL (`solid …`, not of the binary length) is left to the parser.
fn check_binary_stl(name: &str, bytes: &[u8]) -> Result<(), String> {
    if bytes.len() < 84 {
        return if bytes.starts_with(b"solid") {
            Ok(())
        } else {
            Err(format!(
                "mesh `{name}` is truncated ({} bytes)",
                bytes.len()
            ))
        };
    }
    let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    let binary_len = 84 + 50 * count;
    if binary_len == bytes.len() as u64 {
        if count as usize > MAX_TRIANGLES {
            return Err(format!(
                "mesh `{name}` declares {count} triangles, more than {MAX_TRIANGLES}"
            ));
        }
        return Ok(());
    }
    if bytes.starts_with(b"solid") && std::str::from_utf8(&bytes[..bytes.len().min(512)]).is_ok() {
        return Ok(());
    }
    if count as usize > MAX_TRIANGLES {
        return Err(format!(
            "mesh `{name}` declares {count} triangles, more than {MAX_TRIANGLES}"
        ));
    }
    Err(format!(
        "mesh `{name}` is truncated: {count} triangles need {binary_len} bytes, the file has {}",
        bytes.len()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A binary STL of `tris` triangles (normal, three vertices, attribute).
    pub(crate) fn binary_stl(tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b.extend((tris.len() as u32).to_le_bytes());
        for t in tris {
            b.extend([0u8; 12]);
            for v in t {
                for c in v {
                    b.extend(c.to_le_bytes());
                }
            }
            b.extend([0u8; 2]);
        }
        b
    }

    const TETRA: [[[f32; 3]; 3]; 4] = [
        [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    ];

    fn tri_count(s: &Shape) -> usize {
        match s {
            Shape::Mesh { triangles, .. } => triangles.len(),
            _ => 0,
        }
    }

    #[test]
    fn binary_and_ascii_stl_and_obj_parse_and_scale() {
        let s = parse_mesh("t.stl", &binary_stl(&TETRA), Vector3::repeat(0.001)).unwrap();
        assert_eq!(tri_count(&s), 4);
        let Shape::Mesh { vertices_m, .. } = &s else {
            unreachable!()
        };
        let max = vertices_m
            .iter()
            .map(|p| p.coords.amax())
            .fold(0.0, f64::max);
        assert!((max - 0.001).abs() < 1e-9, "scaled to mm: {max}");
        let ascii = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n\
                     vertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
        assert_eq!(
            tri_count(&parse_mesh("a.STL", ascii.as_bytes(), Vector3::repeat(1.0)).unwrap()),
            1
        );
        let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n";
        assert_eq!(
            tri_count(&parse_mesh("o.obj", obj.as_bytes(), Vector3::repeat(1.0)).unwrap()),
            2
        );
    }

    proptest::proptest! {
        /// Bytes of any kind under any mesh extension: a shape or an error, never a panic.
        #[test]
        fn random_bytes_answer_without_a_panic(
            bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..600),
            ext in 0..3usize,
            ascii in proptest::prelude::any::<bool>(),
        ) {
            let mut bytes = bytes;
            if ascii {
                // mostly printable, to get past the first checks of the text formats
                let alphabet = b" \nvf0123456789.-/solidfacetvertex<>";
                bytes.iter_mut().for_each(|b| *b = alphabet[*b as usize % alphabet.len()]);
            }
            let _ = parse_mesh(["a.stl", "a.obj", "a.dae"][ext], &bytes, Vector3::repeat(1.0));
        }
    }

    #[test]
    fn truncated_huge_empty_and_foreign_files_are_errors() {
        let mut cut = binary_stl(&TETRA);
        cut.truncate(cut.len() - 20);
        let e = parse_mesh("t.stl", &cut, Vector3::repeat(1.0)).unwrap_err();
        assert!(e.contains("truncated"), "{e}");
        let mut huge = binary_stl(&[]);
        huge[80..84].copy_from_slice(&1_000_000_000u32.to_le_bytes());
        let e = parse_mesh("big.stl", &huge, Vector3::repeat(1.0)).unwrap_err();
        assert!(e.contains("1000000000 triangles"), "{e}");
        assert!(
            parse_mesh("e.stl", b"", Vector3::repeat(1.0))
                .unwrap_err()
                .contains("empty")
        );
        let e = parse_mesh("x.png", b"\x89PNG", Vector3::repeat(1.0)).unwrap_err();
        assert!(e.contains("not a mesh"), "{e}");
        let e = parse_mesh("n.dae", b"not xml at all", Vector3::repeat(1.0)).unwrap_err();
        assert!(e.contains("does not parse"), "{e}");
        let e = parse_mesh("t.stl", &binary_stl(&TETRA), Vector3::new(1.0, 0.0, 1.0)).unwrap_err();
        assert!(e.contains("scale"), "{e}");
    }
}
