//! Teaching motions by touching (002, 003, 004): a user edits a keyframed motion by touching the
//! box faces of a humanoid; a k-NN interpreter with the subset rule and the α·β weighting (004
//! eq. 4–7, 003 §2.2) guesses the intended joint modification from the touch and its context, and
//! learns from the user's corrections. Ridge regression (003 eq. 4) is the baseline; simulated
//! teachers at the three abstraction levels of 003 §4.2 drive whole teaching sessions.

pub mod error;
pub mod examples;
pub mod interpreter;
pub mod mds;
pub mod motion;
pub mod ridge;
pub mod session;
pub mod simulate;
pub mod targets;
pub mod teacher;
pub mod touch;

pub use error::TeachError;
pub use examples::ExampleSet;
pub use interpreter::{
    Inference, InterpreterConfig, Normalization, Spread, TouchInterpreter, Weighting,
};
pub use motion::{Keyframe, Motion};
pub use ridge::Ridge;
pub use session::{Guess, Session};
pub use simulate::{SimulationConfig, SimulationReport, simulate};
pub use teacher::{Level, Teacher};
pub use touch::{Context, Example, TouchVector};
