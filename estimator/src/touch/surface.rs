//! Where the surface around a touch comes from: the mesh in the file, or a named link of a
//! built-in robot. Built-in link meshes live in `body`; they plug in through [`LinkSurfaces`].

use std::borrow::Cow;

use super::{SurfaceMesh, TouchError, TouchFile};

/// A source of link surface meshes by name (e.g. `sara/link4`), in the frame of the trajectory.
pub trait LinkSurfaces {
    /// The mesh of the named link, or `None` when the link is unknown.
    fn link_surface(&self, link: &str) -> Option<SurfaceMesh>;
}

/// No built-in link meshes (yet): only meshes given in the file are used.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoBuiltinLinks;

impl LinkSurfaces for NoBuiltinLinks {
    fn link_surface(&self, _link: &str) -> Option<SurfaceMesh> {
        None
    }
}

/// The surface used for unfolding a trajectory.
#[derive(Debug, Clone, PartialEq)]
pub enum SurfaceSource<'a> {
    /// A mesh given with the trajectory.
    Mesh(Cow<'a, SurfaceMesh>),
    /// No mesh: unfold from the trajectory points alone.
    TrajectoryOnly,
}

impl<'a> SurfaceSource<'a> {
    /// The file's own mesh first; else the named link from `links`; else an error naming the link.
    pub fn resolve(file: &'a TouchFile, links: &dyn LinkSurfaces) -> Result<Self, TouchError> {
        if let Some(m) = &file.surface {
            m.validate()?;
            return Ok(SurfaceSource::Mesh(Cow::Borrowed(m)));
        }
        match &file.link {
            Some(name) => match links.link_surface(name) {
                Some(m) => {
                    m.validate()?;
                    Ok(SurfaceSource::Mesh(Cow::Owned(m)))
                }
                None => Err(TouchError::NoSurface(format!(
                    "link `{name}` has no built-in surface mesh"
                ))),
            },
            None => Err(TouchError::NoSurface(
                "no `link` names a built-in link".into(),
            )),
        }
    }

    pub fn mesh(&self) -> Option<&SurfaceMesh> {
        match self {
            SurfaceSource::Mesh(m) => Some(m),
            SurfaceSource::TrajectoryOnly => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct OneLink(SurfaceMesh);
    impl LinkSurfaces for OneLink {
        fn link_surface(&self, link: &str) -> Option<SurfaceMesh> {
            (link == "sara/link4").then(|| self.0.clone())
        }
    }

    #[test]
    fn file_mesh_wins_then_link_then_error() {
        let mesh = SurfaceMesh {
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            triangles: vec![[0, 1, 2]],
        };
        let mut file = TouchFile {
            frame: "base".into(),
            samples: vec![],
            surface: None,
            link: Some("sara/link4".into()),
        };
        let s = SurfaceSource::resolve(&file, &OneLink(mesh.clone())).unwrap();
        assert_eq!(s.mesh(), Some(&mesh));
        let e = SurfaceSource::resolve(&file, &NoBuiltinLinks).unwrap_err();
        assert!(e.to_string().contains("sara/link4"), "{e}");
        file.surface = Some(mesh.clone());
        assert!(SurfaceSource::resolve(&file, &NoBuiltinLinks).is_ok());
    }
}
