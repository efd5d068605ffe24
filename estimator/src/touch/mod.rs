//! Touch trajectories as ink (000 "Touch trajectory" and "Unfolding"): the touch trajectory file,
//! stroke and symbol segmentation, equidistant resampling, jitter filtering, piecewise cubic Bézier
//! fitting (000 eq. 12), unfolding of the curved surface to the plane (Isomap, with a plain plane
//! projection for comparison) and EMNIST-like rasterizing to a 28 × 28 grey image.

pub mod bezier;
pub mod error;
pub mod file;
pub mod raster;
pub mod surface;
pub mod trajectory;
pub mod unfold;

pub use bezier::{CubicBezier, fit_piecewise};
pub use error::TouchError;
pub use file::{SurfaceMesh, TouchFile, TouchSample};
pub use raster::{GreyImage, IMAGE_SIDE, RasterParams, rasterize};
pub use surface::{LinkSurfaces, NoBuiltinLinks, SurfaceSource};
pub use trajectory::{InkPoint, Stroke, Symbol, TrajectoryParams, split_symbols};
pub use unfold::{Distortion, Flat2d, UnfoldMethod, UnfoldParams, distortion, unfold};
