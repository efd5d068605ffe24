//! The touch trajectory file (the input of recognition; format in docs/ARCHITECTURE.md, "Files a
//! user writes") and its validation.
//!
//! `t` in seconds, `p` in metres, `f` in newtons (the force applied to the robot), all in the frame
//! named by `frame`. `surface` is a triangle mesh of the touched region; it may be left out when
//! `link` names a link of a built-in robot (see [`crate::touch::surface`]).

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::TouchError;

/// One sample of a touch trajectory: time, contact point and contact force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TouchSample {
    /// Time in seconds.
    pub t: f64,
    /// Contact point in metres.
    pub p: [f64; 3],
    /// Force applied to the robot in newtons.
    pub f: [f64; 3],
}

impl TouchSample {
    pub fn point_m(&self) -> Point3<f64> {
        Point3::from(self.p)
    }
    pub fn force_n(&self) -> Vector3<f64> {
        Vector3::from(self.f)
    }
}

/// A triangle mesh of the touched surface region (vertices in metres).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceMesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[usize; 3]>,
}

impl SurfaceMesh {
    /// Every coordinate finite, every index in range, no triangle repeating a vertex.
    pub fn validate(&self) -> Result<(), TouchError> {
        if self.triangles.is_empty() {
            return Err(TouchError::EmptySurface);
        }
        for (i, v) in self.vertices.iter().enumerate() {
            for (k, c) in v.iter().enumerate() {
                if !c.is_finite() {
                    return Err(TouchError::NonFinite {
                        field: format!("surface.vertices[{i}][{k}]"),
                    });
                }
            }
        }
        let n = self.vertices.len();
        for (ti, tri) in self.triangles.iter().enumerate() {
            for &v in tri {
                if v >= n {
                    return Err(TouchError::BadTriangleIndex {
                        triangle: ti,
                        vertex: v,
                        vertices: n,
                    });
                }
            }
            if tri[0] == tri[1] || tri[0] == tri[2] {
                return Err(TouchError::DegenerateTriangle {
                    triangle: ti,
                    vertex: tri[0],
                });
            }
            if tri[1] == tri[2] {
                return Err(TouchError::DegenerateTriangle {
                    triangle: ti,
                    vertex: tri[1],
                });
            }
        }
        Ok(())
    }

    pub fn vertex_m(&self, i: usize) -> Point3<f64> {
        Point3::from(self.vertices[i])
    }
}

fn default_frame() -> String {
    "base".to_string()
}

/// A touch trajectory file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TouchFile {
    #[serde(default = "default_frame")]
    pub frame: String,
    pub samples: Vec<TouchSample>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface: Option<SurfaceMesh>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<String>,
}

impl TouchFile {
    /// Check what serde cannot: a non-empty trajectory, finite numbers, time never going back, and
    /// a well-formed mesh when one is given.
    pub fn validate(&self) -> Result<(), TouchError> {
        if self.samples.is_empty() {
            return Err(TouchError::EmptyTrajectory);
        }
        let mut previous = f64::NEG_INFINITY;
        for (i, s) in self.samples.iter().enumerate() {
            if !s.t.is_finite() {
                return Err(TouchError::NonFinite {
                    field: format!("samples[{i}].t"),
                });
            }
            for k in 0..3 {
                if !s.p[k].is_finite() {
                    return Err(TouchError::NonFinite {
                        field: format!("samples[{i}].p[{k}]"),
                    });
                }
                if !s.f[k].is_finite() {
                    return Err(TouchError::NonFinite {
                        field: format!("samples[{i}].f[{k}]"),
                    });
                }
            }
            if s.t < previous {
                return Err(TouchError::TimeGoesBack {
                    index: i,
                    t: s.t,
                    previous,
                });
            }
            previous = s.t;
        }
        if let Some(m) = &self.surface {
            m.validate()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri_mesh() -> SurfaceMesh {
        SurfaceMesh {
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            triangles: vec![[0, 1, 2]],
        }
    }

    #[test]
    fn parses_the_spec_example() {
        let text = r#"{ "frame": "base",
          "samples": [ { "t": 0.000, "p": [0.41, 0.02, 0.63], "f": [0.0, -3.9, 0.4] } ],
          "surface": { "vertices": [[0,0,0],[1,0,0],[0,1,0]], "triangles": [[0, 1, 2]] },
          "link": "sara/link4" }"#;
        let f: TouchFile = serde_json::from_str(text).unwrap();
        assert_eq!(f.samples.len(), 1);
        assert_eq!(f.link.as_deref(), Some("sara/link4"));
        f.validate().unwrap();
    }

    #[test]
    fn empty_trajectory_is_an_error() {
        let f = TouchFile {
            frame: "base".into(),
            samples: vec![],
            surface: None,
            link: None,
        };
        assert_eq!(f.validate(), Err(TouchError::EmptyTrajectory));
    }

    #[test]
    fn nan_coordinate_is_named() {
        let mut s = vec![
            TouchSample {
                t: 0.0,
                p: [0.0; 3],
                f: [0.0; 3]
            };
            3
        ];
        s[2].p[1] = f64::NAN;
        let f = TouchFile {
            frame: "base".into(),
            samples: s,
            surface: None,
            link: None,
        };
        let e = f.validate().unwrap_err();
        assert_eq!(e.to_string(), "samples[2].p[1] is not a finite number");
    }

    #[test]
    fn bad_triangle_index_is_named() {
        let mut m = tri_mesh();
        m.triangles.push([0, 2, 7]);
        let e = m.validate().unwrap_err();
        assert_eq!(
            e,
            TouchError::BadTriangleIndex {
                triangle: 1,
                vertex: 7,
                vertices: 3
            }
        );
        assert!(
            e.to_string()
                .contains("surface.triangles[1] refers to vertex 7")
        );
    }

    #[test]
    fn degenerate_triangle_and_time_going_back() {
        let mut m = tri_mesh();
        m.triangles[0] = [1, 1, 2];
        assert!(matches!(
            m.validate(),
            Err(TouchError::DegenerateTriangle {
                triangle: 0,
                vertex: 1
            })
        ));
        let s = vec![
            TouchSample {
                t: 0.2,
                p: [0.0; 3],
                f: [0.0; 3],
            },
            TouchSample {
                t: 0.1,
                p: [0.0; 3],
                f: [0.0; 3],
            },
        ];
        let f = TouchFile {
            frame: "base".into(),
            samples: s,
            surface: None,
            link: None,
        };
        assert!(matches!(
            f.validate(),
            Err(TouchError::TimeGoesBack { index: 1, .. })
        ));
    }

    #[test]
    fn unknown_field_is_rejected() {
        let text = r#"{ "samples": [], "colour": 3 }"#;
        let e = serde_json::from_str::<TouchFile>(text).unwrap_err();
        assert!(e.to_string().contains("colour"));
    }
}
