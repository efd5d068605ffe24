//! Multi-modal cellular reaction primitives (001 §5.1, eq. 14).
//!
//! Every cell u runs a proportional reaction per modality m: above its threshold t_m the reading
//! ρ_m drives (ρ_m − t_m)·P_m. The sum over the modalities is mapped to joint velocities by the
//! cell's reaction vector w_u,p from the sensory-motor map (never the ground truth), and the
//! vectors of all cells are superimposed (001 eq. 14):
//!
//! ω_tactile = Σ_u w_u,p · Σ_m [ρ_m > t_m]·(ρ_m − t_m)·P_m
//!
//! Sign: the selforg map's weights are positive where a positive DoF velocity moves the cell
//! against its outward normal (selforg `evaluate_series`), so a positive gain evades the
//! stimulus (force guidance, proximity guidance), a negative gain seeks it, zero inhibits.

use std::collections::BTreeMap;

use nalgebra::DVector;
use selforg::{SensoryMotorMap, SmmError};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors of the reaction controllers.
#[derive(Debug, Error, PartialEq)]
pub enum ReactionError {
    #[error("sensory-motor map: {0}")]
    Map(#[from] SmmError),
    #[error("reading of cell {cell_id}: {what} is {value}, expected a finite value")]
    BadReading {
        cell_id: u16,
        what: &'static str,
        value: f64,
    },
    #[error("{what} is {value}, expected a finite value")]
    BadGain { what: String, value: f64 },
}

/// One modality's reaction parameters: threshold t_m and gain P_m (001 eq. 14, Table 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModalityGain {
    /// Activation threshold t_m on the normalized reading.
    pub threshold: f64,
    /// Gain P_m (rad/s per unit of normalized reading above the threshold); negative inverts,
    /// zero inhibits.
    pub gain: f64,
}

impl ModalityGain {
    /// The inhibited primitive (Table 4 "–" / 0.0).
    pub const INHIBITED: Self = Self {
        threshold: 0.0,
        gain: 0.0,
    };

    pub const fn new(threshold: f64, gain: f64) -> Self {
        Self { threshold, gain }
    }

    /// [ρ > t]·(ρ − t)·P — one term of the inner sum of 001 eq. 14.
    pub fn response(&self, rho: f64) -> f64 {
        if self.gain != 0.0 && rho > self.threshold {
            (rho - self.threshold) * self.gain
        } else {
            0.0
        }
    }

    fn validate(&self, what: &str) -> Result<(), ReactionError> {
        for (name, v) in [("threshold", self.threshold), ("gain", self.gain)] {
            if !v.is_finite() {
                return Err(ReactionError::BadGain {
                    what: format!("{what} {name}"),
                    value: v,
                });
            }
        }
        Ok(())
    }
}

/// Reaction parameters of one cell: force and proximity (the modalities of 001 Table 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellGains {
    pub force: ModalityGain,
    pub proximity: ModalityGain,
}

impl CellGains {
    /// Everything inhibited.
    pub const INHIBITED: Self = Self {
        force: ModalityGain::INHIBITED,
        proximity: ModalityGain::INHIBITED,
    };

    /// Force guidance, 001 §5.3 and Table 4 "F-guide": t_F = 0.05, P_F = 1.0, proximity off.
    pub const FORCE_GUIDANCE: Self = Self {
        force: ModalityGain::new(0.05, 1.0),
        proximity: ModalityGain::INHIBITED,
    };

    /// Proximity guidance, 001 Table 4 "Open": force off, t_P = 0.01, P_P = 0.4.
    pub const PROXIMITY_GUIDANCE: Self = Self {
        force: ModalityGain::INHIBITED,
        proximity: ModalityGain::new(0.01, 0.4),
    };

    pub const fn new(force: ModalityGain, proximity: ModalityGain) -> Self {
        Self { force, proximity }
    }

    /// Σ_m [ρ_m > t_m]·(ρ_m − t_m)·P_m for one cell (001 eq. 14, inner sum).
    pub fn drive(&self, reading: &CellReading) -> f64 {
        self.force.response(reading.force_rho) + self.proximity.response(reading.proximity_rho)
    }

    /// Finite thresholds and gains.
    pub fn validate(&self, what: &str) -> Result<(), ReactionError> {
        self.force.validate(&format!("{what} force"))?;
        self.proximity.validate(&format!("{what} proximity"))
    }
}

/// A cell's normalized readings as the host sees them (by cell ID).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellReading {
    pub cell_id: u16,
    /// Normalized force ρ_F (0.05 ≈ 0.6 N, 0.14 ≈ 1.0 N, 001 §5.3); the cell's largest sensor.
    pub force_rho: f64,
    /// Normalized proximity ρ_P (0 far … 1 touching).
    pub proximity_rho: f64,
}

/// The per-cell reaction controllers (one per cell, 001 §5.1) and their superposition.
#[derive(Debug, Clone, PartialEq)]
pub struct ReactionController {
    default: CellGains,
    per_cell: BTreeMap<u16, CellGains>,
}

impl Default for ReactionController {
    fn default() -> Self {
        Self::new(CellGains::INHIBITED)
    }
}

impl ReactionController {
    /// Controllers with `default` gains on every cell.
    pub fn new(default: CellGains) -> Self {
        Self {
            default,
            per_cell: BTreeMap::new(),
        }
    }

    /// Set the gains of every cell (forgets per-cell settings).
    pub fn set_all(&mut self, gains: CellGains) {
        self.default = gains;
        self.per_cell.clear();
    }

    /// Set one cell's gains.
    pub fn set_cell(&mut self, cell_id: u16, gains: CellGains) {
        self.per_cell.insert(cell_id, gains);
    }

    /// Set the gains of a set of cells.
    pub fn set_cells(&mut self, cells: impl IntoIterator<Item = u16>, gains: CellGains) {
        for c in cells {
            self.per_cell.insert(c, gains);
        }
    }

    /// The gains in force on a cell.
    pub fn gains(&self, cell_id: u16) -> CellGains {
        self.per_cell.get(&cell_id).copied().unwrap_or(self.default)
    }

    /// ω_tactile (rad/s, one entry per DoF of the map) for the readings in `pose_rad`
    /// (001 eq. 14). The reaction vectors come from the map's tile nearest to the pose; a cell
    /// the map does not know contributes nothing.
    pub fn omega_tactile(
        &self,
        map: &SensoryMotorMap,
        pose_rad: &[f64],
        readings: &[CellReading],
    ) -> Result<DVector<f64>, ReactionError> {
        let tile = map.nearest_tile(pose_rad)?;
        let mut omega = DVector::zeros(map.dof_count);
        for r in readings {
            for (what, v) in [("force", r.force_rho), ("proximity", r.proximity_rho)] {
                if !v.is_finite() {
                    return Err(ReactionError::BadReading {
                        cell_id: r.cell_id,
                        what,
                        value: v,
                    });
                }
            }
            let drive = self.gains(r.cell_id).drive(r);
            if drive == 0.0 {
                continue;
            }
            if let Some(row) = map.row_of(r.cell_id) {
                for (o, w) in omega.iter_mut().zip(&tile.weights[row]) {
                    *o += w * drive;
                }
            }
        }
        Ok(omega)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use selforg::Tile;

    fn map() -> SensoryMotorMap {
        // Two DoFs, cell 52 moved only by DoF 0 (001 §5.3: actuator ID1, cell ID52).
        SensoryMotorMap::new(
            2,
            vec![7, 52],
            vec![Tile {
                name: "home".into(),
                pose_rad: vec![0.0, 0.0],
                weights: vec![vec![0.0, 1.0], vec![1.0, 0.0]],
            }],
        )
        .unwrap()
    }

    #[test]
    fn force_guidance_reproduces_001_section_5_3() {
        let c = ReactionController::new(CellGains::FORCE_GUIDANCE);
        let r = CellReading {
            cell_id: 52,
            force_rho: 0.14,
            proximity_rho: 0.0,
        };
        let w = c.omega_tactile(&map(), &[0.0, 0.0], &[r]).unwrap();
        assert!((w[0] - 0.09).abs() < 1e-12, "{w}");
        assert_eq!(w[1], 0.0);
    }

    #[test]
    fn below_threshold_is_silent_and_zero_gain_inhibits_negative_inverts() {
        let mut c = ReactionController::new(CellGains::FORCE_GUIDANCE);
        let r = |f| CellReading {
            cell_id: 52,
            force_rho: f,
            proximity_rho: 0.0,
        };
        let m = map();
        assert_eq!(c.omega_tactile(&m, &[0.0; 2], &[r(0.05)]).unwrap()[0], 0.0);
        c.set_cell(
            52,
            CellGains::new(ModalityGain::new(0.05, 0.0), ModalityGain::INHIBITED),
        );
        assert_eq!(c.omega_tactile(&m, &[0.0; 2], &[r(0.3)]).unwrap()[0], 0.0);
        c.set_cell(
            52,
            CellGains::new(ModalityGain::new(0.05, -1.0), ModalityGain::INHIBITED),
        );
        let w = c.omega_tactile(&m, &[0.0; 2], &[r(0.14)]).unwrap();
        assert!((w[0] + 0.09).abs() < 1e-12);
    }

    #[test]
    fn cells_superimpose_and_modalities_add() {
        let c = ReactionController::new(CellGains::new(
            ModalityGain::new(0.05, 1.0),
            ModalityGain::new(0.01, 0.4),
        ));
        let rs = [
            CellReading {
                cell_id: 52,
                force_rho: 0.15,
                proximity_rho: 0.51,
            },
            CellReading {
                cell_id: 7,
                force_rho: 0.0,
                proximity_rho: 0.11,
            },
            CellReading {
                cell_id: 99,
                force_rho: 1.0,
                proximity_rho: 1.0,
            },
        ];
        let w = c.omega_tactile(&map(), &[0.0; 2], &rs).unwrap();
        assert!((w[0] - (0.10 + 0.20)).abs() < 1e-12, "{w}");
        assert!((w[1] - 0.04).abs() < 1e-12, "{w}");
    }

    #[test]
    fn bad_reading_and_pose_are_errors() {
        let c = ReactionController::new(CellGains::FORCE_GUIDANCE);
        let r = CellReading {
            cell_id: 52,
            force_rho: f64::NAN,
            proximity_rho: 0.0,
        };
        let e = c.omega_tactile(&map(), &[0.0; 2], &[r]).unwrap_err();
        assert!(e.to_string().contains("cell 52"), "{e}");
        assert!(c.omega_tactile(&map(), &[0.0], &[]).is_err());
    }
}
