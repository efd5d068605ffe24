//! What the robot side publishes about itself ([`RobotOutput`]): controller states, estimated
//! contacts, recognized symbols, button events. They go to the run's recording and bus beside
//! the world's observations ([`crate::RobotLink::publish`]).

use serde::{Deserialize, Serialize};

pub use crate::input::StateChange;

/// One estimated contact: on which link, where (world frame, m), the force on the robot (N).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactEstimate {
    pub link: String,
    pub point_m: [f64; 3],
    pub force_n: [f64; 3],
}

/// The contacts one localization method sees at one instant (issue 6): `intrinsic`
/// (joint torque and force-torque sensing, 000 eq. 10–11) or `skin` (cell readings). An empty
/// list means "no contact".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactEstimates {
    pub t_ns: u64,
    pub method: String,
    pub contacts: Vec<ContactEstimate>,
}

/// A class label with its confidence (softmax probability).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabelScore {
    pub label: String,
    pub confidence: f64,
}

/// A symbol read from a touch trajectory written on the robot (issue 7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecognizedSymbol {
    pub t_ns: u64,
    pub label: String,
    pub confidence: f64,
    /// The three best labels, best first.
    pub top3: Vec<LabelScore>,
    /// The set the answer was restricted to: `digits`, `letters` or `all`.
    pub charset: String,
}

/// A virtual button or slider on the skin changed (issue 5, 000 "virtual buttons").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ButtonEvent {
    pub t_ns: u64,
    pub name: String,
    /// `function` (Boolean), `continuous` (force magnitude), `slider` (position) or `arrow`.
    pub kind: String,
    pub active: bool,
    /// Function: 1/0; continuous: force (N); slider: normalized position in [0, 1] (or the
    /// parameter it maps to); arrow: 1/0.
    pub value: f64,
}

/// One thing the robot side publishes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RobotOutput {
    State(StateChange),
    Contacts(ContactEstimates),
    Symbol(RecognizedSymbol),
    Button(ButtonEvent),
}

impl From<StateChange> for RobotOutput {
    fn from(s: StateChange) -> Self {
        RobotOutput::State(s)
    }
}
