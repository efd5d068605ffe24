//! Tactile events (001 §5.2, Table 3): coarse levels of normalized force and proximity, emitted only
//! when the level changes, with a small hysteresis so that a reading near a threshold does not
//! trigger again and again.

use serde::{Deserialize, Serialize};

/// Force levels: no < 0.04 ≤ low < 0.10 ≤ medium < 0.30 ≤ high < 0.45 ≤ pain (001 Table 3).
pub const FORCE_THRESHOLDS: [f64; 4] = [0.04, 0.10, 0.30, 0.45];
/// Proximity levels: none < 0.01 ≤ far < 0.02 ≤ medium < 0.10 ≤ near < 0.80 ≤ close contact.
pub const PROXIMITY_THRESHOLDS: [f64; 4] = [0.01, 0.02, 0.10, 0.80];
/// Relative hysteresis around each threshold.
pub const HYSTERESIS: f64 = 0.05;

/// Which modality an event is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Modality {
    Force = 0,
    Proximity = 1,
}

/// Level names, index = level.
pub const FORCE_LEVELS: [&str; 5] = ["no", "low", "medium", "high", "pain"];
pub const PROXIMITY_LEVELS: [&str; 5] = ["none", "far", "medium", "near", "close"];

/// A level tracker with hysteresis for one modality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LevelTracker {
    thresholds: [f64; 4],
    level: u8,
}

impl LevelTracker {
    pub fn new(thresholds: [f64; 4]) -> Self {
        Self {
            thresholds,
            level: 0,
        }
    }

    pub fn level(&self) -> u8 {
        self.level
    }

    /// Feed a normalized reading; returns the new level if it changed.
    ///
    /// The level rises past threshold k only when ρ ≥ t_k·(1 + h) and falls below it only when
    /// ρ < t_k·(1 − h).
    pub fn update(&mut self, rho: f64) -> Option<u8> {
        let mut level = self.level as usize;
        while level < 4 && rho >= self.thresholds[level] * (1.0 + HYSTERESIS) {
            level += 1;
        }
        while level > 0 && rho < self.thresholds[level - 1] * (1.0 - HYSTERESIS) {
            level -= 1;
        }
        if level as u8 != self.level {
            self.level = level as u8;
            Some(self.level)
        } else {
            None
        }
    }
}

/// The level a reading has without hysteresis (for reference and tests).
pub fn level_of(rho: f64, thresholds: &[f64; 4]) -> u8 {
    thresholds.iter().filter(|&&t| rho >= t).count() as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_follow_table_3() {
        assert_eq!(level_of(0.03, &FORCE_THRESHOLDS), 0);
        assert_eq!(level_of(0.05, &FORCE_THRESHOLDS), 1);
        assert_eq!(level_of(0.14, &FORCE_THRESHOLDS), 2);
        assert_eq!(level_of(0.35, &FORCE_THRESHOLDS), 3);
        assert_eq!(level_of(0.5, &FORCE_THRESHOLDS), 4);
        assert_eq!(level_of(0.85, &PROXIMITY_THRESHOLDS), 4);
    }

    #[test]
    fn hysteresis_suppresses_chatter() {
        let mut t = LevelTracker::new(FORCE_THRESHOLDS);
        assert_eq!(t.update(0.2), Some(2));
        // jitter around 0.10 does not toggle between medium and low
        let mut changes = 0;
        for i in 0..100 {
            let rho = 0.10 + if i % 2 == 0 { 0.003 } else { -0.003 };
            changes += t.update(rho).is_some() as u32;
        }
        assert_eq!(changes, 0);
        assert_eq!(t.update(0.01), Some(0));
        assert_eq!(t.update(0.6), Some(4));
    }
}
