//! `selforg` — body self-knowledge from cell data (001 §4).
//!
//! Activity matrix, kinematic tree, exploration patterns and the sensory-motor map. Sees only what a
//! real host sees: joint commands and positions, and cell data by cell ID — never the simulated world.
//! Everything is sans-IO: drivers take the time and the samples as arguments and hand back commands.
//!
//! - [`StructuralExplorer`]: ±Δφ moves, settle, averaging → [`ActivityMatrix`] (eq. 4).
//! - [`extract_tree`]: merge, sort, connect → [`KinematicTree`] (§4.2.2–4.2.4);
//!   [`extract_tree_observable`] learns it over the DoFs the skin observed and lists the others.
//! - [`SmmExplorer`]: sine velocity patterns per pose → [`SensoryMotorMap`] (eq. 5–12).
//! - [`SensoryMotorMap::decoupled`]: AM ∘ W, suppression, normalization (eq. 13); JSON save/load.
//!
//! A host drives an explorer like this (here a one-DoF pitch joint and one cell behind it):
//!
//! ```
//! use nalgebra::Vector3;
//! use selforg::{ExplorerConfig, StructuralExplorer};
//!
//! let mut explorer = StructuralExplorer::new(ExplorerConfig::default(), 1)?;
//! let (mut t, dt, mut q) = (0.0, 0.005, [0.0]);
//! while let Some(cmd) = explorer.poll_command(t, &q)? {
//!     // The cell's accelerometer at rest reads gravity, rotated by the joint.
//!     let reading = Vector3::new(-q[0].sin(), 0.0, q[0].cos()) * 9.81;
//!     explorer.handle_sample(t, 7, reading)?;
//!     q[0] += cmd.velocities_rad_s[0] * dt;
//!     t += dt;
//! }
//! let result = explorer.finish()?;
//! assert_eq!(result.matrix.get(7, 0), Some(true));
//! # Ok::<(), selforg::ExploreError>(())
//! ```

pub mod activity;
pub mod evaluate;
pub mod explore;
pub mod motion;
pub mod progress;
pub mod smm;
pub mod smm_explore;
pub mod structure;

pub use activity::{ActivityError, ActivityMatrix};
pub use evaluate::{
    PatternResponse, PatternTiming, SignMethod, edge_jump, evaluate_pattern, evaluate_series,
    low_pass,
};
pub use explore::{
    ExplorationResult, ExploreError, ExplorerConfig, RelativeThreshold, RunDirection,
    STANDARD_GRAVITY_MPS2, StructuralExplorer, UnmeasuredEntry,
};
pub use motion::JointVelocityCommand;
pub use progress::{Phase, Progress};
pub use smm::{MapStage, SMM_FORMAT_VERSION, SensoryMotorMap, SmmError, SmmScores, Tile};
pub use smm_explore::{NamedPose, PatternConfig, SmmExplorer, SmmResult};
pub use structure::{
    BodyPart, CanonicalJoint, Joint, KinematicTree, Limb, StructureError, TreeRow, extract_tree,
    extract_tree_observable, is_strictly_lower_triangular,
};
