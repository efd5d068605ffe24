//! `selforg` — body self-knowledge from cell data (001 §4).
//!
//! Activity matrix, kinematic tree, exploration patterns and the sensory-motor map. Sees only what a
//! real host sees: joint commands and positions, and cell data by cell ID — never the simulated world.
