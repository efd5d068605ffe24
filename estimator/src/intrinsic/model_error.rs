//! An imperfect robot and an imperfect model of it (issue: "the figures are a best case no real
//! robot reaches"). A named profile sets how far the estimator's model and the sensors stray
//! from the simulated robot; the errors themselves are drawn from the seed, once per run:
//!
//! - **The model** the observer and the localizer use: every link's mass scaled by 1 + N(0, σ_m),
//!   its centre of mass moved by N(0, σ_c) per axis, every joint origin moved by N(0, σ_k) per
//!   axis (link lengths and offsets as a CAD model has them, not as the arm was built).
//! - **The encoders**: a constant zero offset per joint, N(0, σ_z), and quantization to
//!   `encoder_bits` per turn.
//! - **The sensors**: a scale error per channel, 1 + N(0, σ_s); white noise (profile values, not
//!   `SensorConfig`'s); and a drift per channel that the start-up tare cannot remove: a warm-up
//!   to N(0, σ_T) with a 5-minute time constant (the electronics and the gears warming) plus a
//!   random-walk slope of N(0, σ_d) per minute.
//!
//! - **Joint elasticity** between motor and link ([`Elastic`]): the motors follow the motion;
//!   what a contact loads a joint with deflects its link by τ / K (`joint_stiffness_nm_per_rad`),
//!   so the arm is not where the motion puts it, and the link-side encoders (SARA has both,
//!   000 "Hardware overview") read where it is.
//!
//! - **Motor-side friction** (Coulomb, viscous, a stiction at rest): it acts between the motor and
//!   the gear, before the link-side torque sensors, which do not see it. It enters the torque read
//!   from a motor's current, which `--motor-currents` uses for the joints without a torque sensor.
//!
//! (The gravity and inertia share of the deflection is left out: the arm then follows a slightly
//! different smooth path, which the link-side encoders read as they read any other.)

use body::Robot;
use nalgebra::{Translation3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::IntrinsicError;
use super::sensors::ChannelNoise;

/// The profiles, by name.
pub const PROFILES: [&str; 3] = ["none", "typical", "poor"];

/// How far model and sensors stray (σ of each drawn error; see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelError {
    pub name: String,
    pub mass_rel: f64,
    pub com_m: f64,
    pub joint_origin_m: f64,
    pub encoder_zero_rad: f64,
    /// Encoder resolution, bits per turn (0: exact).
    pub encoder_bits: u32,
    pub scale_rel: f64,
    /// White noise per sample; `None` keeps the sensor config's.
    pub noise: Option<ChannelNoise>,
    /// Warm-up drift reached after a few time constants.
    pub warmup: ChannelNoise,
    /// Random-walk slope, per minute.
    pub drift_per_min: ChannelNoise,
    /// Stiffness between motor and link (N·m/rad; `None`: rigid). The motors follow the motion;
    /// a contact's joint torques deflect the links by τ / K, which the link-side encoders see.
    pub joint_stiffness_nm_per_rad: Option<f64>,
    /// Friction in each motor and gear, which the link-side torque sensors do not see: Coulomb
    /// (N·m; at rest a stiction somewhere within ±this, drawn per joint), viscous (N·m·s/rad),
    /// and the noise of a torque read from the motor current (N·m). It enters only the
    /// motor-current readings (`--motor-currents`).
    pub motor_coulomb_nm: f64,
    pub motor_viscous_nms: f64,
    pub motor_current_noise_nm: f64,
}

const WARMUP_TAU_S: f64 = 300.0;

/// Motor-to-link stiffness of a `typical` joint: a lightweight arm's harmonic drive and torque
/// sensor in series, our estimate (the DLR LWR class is quoted around 10⁴ N·m/rad; 000 gives no
/// figure); `poor` is three times softer.
const TYPICAL_STIFFNESS_NM_PER_RAD: f64 = 15_000.0;

fn channels(joint: f64, base_f: f64, base_t: f64, wrist_f: f64, wrist_t: f64) -> ChannelNoise {
    ChannelNoise {
        joint_torque_nm: joint,
        base_force_n: base_f,
        base_torque_nm: base_t,
        wrist_force_n: wrist_f,
        wrist_torque_nm: wrist_t,
    }
}

impl ModelError {
    /// The profile `name`: `none` (the exact model, the sensor config's noise), `typical` (a
    /// calibrated arm, our estimate — 000 gives only the 0.1 N resolution: ±5 % masses, 5 mm
    /// centres of mass, 0.5 mm joint origins, 0.5 mrad encoder zeros, 20-bit encoders, 0.5 %
    /// scale, σ 0.1 N per force channel, a warm-up drift of 0.3 N / 0.1 Nm at the base) or
    /// `poor` (three times `typical`, 16-bit encoders).
    pub fn profile(name: &str) -> Result<Self, IntrinsicError> {
        let zero = channels(0.0, 0.0, 0.0, 0.0, 0.0);
        let typical = Self {
            name: "typical".into(),
            mass_rel: 0.05,
            com_m: 0.005,
            joint_origin_m: 0.0005,
            encoder_zero_rad: 0.0005,
            encoder_bits: 20,
            scale_rel: 0.005,
            // σ = 000's 0.1 N resolution on the force channels, as a moment over 0.3 m at the
            // base and 0.1 m at the wrist, and over 1 m in the joints (3–16 LSB at 16 bit)
            noise: Some(channels(0.1, 0.1, 0.03, 0.1, 0.01)),
            warmup: channels(0.05, 0.3, 0.1, 0.05, 0.01),
            drift_per_min: channels(0.005, 0.03, 0.01, 0.005, 0.001),
            joint_stiffness_nm_per_rad: Some(TYPICAL_STIFFNESS_NM_PER_RAD),
            motor_coulomb_nm: 1.0,
            motor_viscous_nms: 0.5,
            motor_current_noise_nm: 0.3,
        };
        match name {
            "none" => Ok(Self {
                name: "none".into(),
                mass_rel: 0.0,
                com_m: 0.0,
                joint_origin_m: 0.0,
                encoder_zero_rad: 0.0,
                encoder_bits: 0,
                scale_rel: 0.0,
                noise: None,
                warmup: zero,
                drift_per_min: zero,
                joint_stiffness_nm_per_rad: None,
                motor_coulomb_nm: 0.0,
                motor_viscous_nms: 0.0,
                motor_current_noise_nm: 0.0,
            }),
            "typical" => Ok(typical),
            "poor" => {
                let x3 = |c: ChannelNoise| {
                    channels(
                        3.0 * c.joint_torque_nm,
                        3.0 * c.base_force_n,
                        3.0 * c.base_torque_nm,
                        3.0 * c.wrist_force_n,
                        3.0 * c.wrist_torque_nm,
                    )
                };
                Ok(Self {
                    name: "poor".into(),
                    mass_rel: 3.0 * typical.mass_rel,
                    com_m: 3.0 * typical.com_m,
                    joint_origin_m: 3.0 * typical.joint_origin_m,
                    encoder_zero_rad: 3.0 * typical.encoder_zero_rad,
                    encoder_bits: 16,
                    scale_rel: 3.0 * typical.scale_rel,
                    noise: typical.noise.map(x3),
                    warmup: x3(typical.warmup),
                    drift_per_min: x3(typical.drift_per_min),
                    joint_stiffness_nm_per_rad: Some(TYPICAL_STIFFNESS_NM_PER_RAD / 3.0),
                    motor_coulomb_nm: 3.0 * typical.motor_coulomb_nm,
                    motor_viscous_nms: 3.0 * typical.motor_viscous_nms,
                    motor_current_noise_nm: 3.0 * typical.motor_current_noise_nm,
                })
            }
            other => Err(IntrinsicError::BadParameter(format!(
                "model error profile `{other}` does not exist (profiles: {})",
                PROFILES.join(", ")
            ))),
        }
    }

    pub fn is_none(&self) -> bool {
        self.name == "none"
    }

    /// Draw the errors of one run from `seed`.
    pub fn draw(&self, robot: &Robot, seed: u64) -> Drawn {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x30de_e440);
        let mut z = || -> f64 { StandardNormal.sample(&mut rng) };
        let mut model = robot.clone();
        for l in &mut model.links {
            l.inertial.mass_kg *= (1.0 + self.mass_rel * z()).max(0.1);
            l.inertial.com_m += Vector3::new(z(), z(), z()) * self.com_m;
        }
        for j in &mut model.joints {
            let d = Vector3::new(z(), z(), z()) * self.joint_origin_m;
            j.origin = Translation3::from(d) * j.origin;
        }
        let dof = robot.dof();
        let encoder_zero_rad = (0..dof).map(|_| self.encoder_zero_rad * z()).collect();
        let mut per_channel = |c: &ChannelNoise| -> Channels {
            Channels {
                joints: (0..dof).map(|_| c.joint_torque_nm * z()).collect(),
                base: [0; 6].map(|_| z()),
                wrist: [0; 6].map(|_| z()),
            }
            .scaled(c)
        };
        let warmup = per_channel(&self.warmup);
        let drift = per_channel(&self.drift_per_min);
        let unit = ChannelNoise {
            joint_torque_nm: self.scale_rel,
            base_force_n: self.scale_rel,
            base_torque_nm: self.scale_rel,
            wrist_force_n: self.scale_rel,
            wrist_torque_nm: self.scale_rel,
        };
        let scale = per_channel(&unit);
        let stiction_nm = (0..dof)
            .map(|_| (0.5 * z()).clamp(-1.0, 1.0) * self.motor_coulomb_nm)
            .collect();
        Drawn {
            model,
            stiction_nm,
            motor_coulomb_nm: self.motor_coulomb_nm,
            motor_viscous_nms: self.motor_viscous_nms,
            motor_current_noise_nm: self.motor_current_noise_nm,
            encoder_zero_rad,
            encoder_bits: self.encoder_bits,
            scale,
            warmup,
            drift_per_min: drift,
        }
    }
}

/// One value per sensor channel: joints, base `[f; τ]`, wrist `[f; τ]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Channels {
    pub joints: Vec<f64>,
    pub base: [f64; 6],
    pub wrist: [f64; 6],
}

impl Channels {
    /// Standard normal draws (joints already scaled) times the σ of their channel group.
    fn scaled(mut self, c: &ChannelNoise) -> Self {
        for k in 0..3 {
            self.base[k] *= c.base_force_n;
            self.base[k + 3] *= c.base_torque_nm;
            self.wrist[k] *= c.wrist_force_n;
            self.wrist[k + 3] *= c.wrist_torque_nm;
        }
        self
    }
}

/// The errors of one run.
#[derive(Debug, Clone)]
pub struct Drawn {
    /// The estimator's model of the robot.
    pub model: Robot,
    /// Per joint, the motor's friction at rest (within ±Coulomb).
    pub stiction_nm: Vec<f64>,
    pub motor_coulomb_nm: f64,
    pub motor_viscous_nms: f64,
    pub motor_current_noise_nm: f64,
    pub encoder_zero_rad: Vec<f64>,
    pub encoder_bits: u32,
    /// Relative scale error per channel (the reading is × (1 + this)).
    pub scale: Channels,
    pub warmup: Channels,
    pub drift_per_min: Channels,
}

impl Drawn {
    /// The drift of every channel at `t_s` after power-on.
    pub fn drift_at(&self, t_s: f64) -> Channels {
        let w = 1.0 - (-t_s / WARMUP_TAU_S).exp();
        let m = t_s / 60.0;
        let f = |a: f64, b: f64| a * w + b * m;
        Channels {
            joints: self
                .warmup
                .joints
                .iter()
                .zip(&self.drift_per_min.joints)
                .map(|(&a, &b)| f(a, b))
                .collect(),
            base: std::array::from_fn(|k| f(self.warmup.base[k], self.drift_per_min.base[k])),
            wrist: std::array::from_fn(|k| f(self.warmup.wrist[k], self.drift_per_min.wrist[k])),
        }
    }

    /// The friction torque in joint `d`'s motor at joint speed `qd` (stiction at rest).
    pub fn motor_friction_nm(&self, d: usize, qd_rad_s: f64) -> f64 {
        if qd_rad_s.abs() < 1e-3 {
            self.stiction_nm[d]
        } else {
            self.motor_coulomb_nm * qd_rad_s.signum() + self.motor_viscous_nms * qd_rad_s
        }
    }

    /// What the encoders read for the true joint positions `q`.
    pub fn encoders(&self, q: &[f64]) -> Vec<f64> {
        let step = if self.encoder_bits == 0 {
            0.0
        } else {
            std::f64::consts::TAU / 2f64.powi(self.encoder_bits as i32)
        };
        q.iter()
            .zip(&self.encoder_zero_rad)
            .map(|(&v, &z)| {
                let read = v + z;
                if step > 0.0 {
                    (read / step).round() * step
                } else {
                    read
                }
            })
            .collect()
    }
}

/// The links' deflection by the contacts' joint torques through the joint stiffness, with its
/// rate and acceleration by finite differences over the sensor period.
#[derive(Debug, Clone)]
pub struct Elastic {
    stiffness_nm_per_rad: f64,
    dt_s: f64,
    delta_rad: Vec<f64>,
    delta_rate: Vec<f64>,
}

impl Elastic {
    pub fn new(stiffness_nm_per_rad: f64, dof: usize, dt_s: f64) -> Self {
        Self {
            stiffness_nm_per_rad,
            dt_s,
            delta_rad: vec![0.0; dof],
            delta_rate: vec![0.0; dof],
        }
    }

    /// The deflection of the last step (rad), to place this step's contacts with.
    pub fn deflection(&self) -> &[f64] {
        &self.delta_rad
    }

    /// The arm's state for the commanded (q, q̇, q̈) under `contacts` (placed at the last
    /// deflection): q + δ, q̇ + δ̇, q̈ + δ̈ with δ = Jᵀf / K.
    pub fn apply(
        &mut self,
        robot: &Robot,
        (q, qd, qdd): (&[f64], &[f64], &[f64]),
        contacts: &[body::dynamics::PointForce],
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let at: Vec<f64> = q.iter().zip(&self.delta_rad).map(|(a, b)| a + b).collect();
        let mut tau = nalgebra::DVector::<f64>::zeros(q.len());
        for c in contacts {
            let p = nalgebra::Point3::from(c.point_m);
            tau += robot.point_jacobian(&at, c.link, &p).transpose() * c.force_n;
        }
        let mut out = (q.to_vec(), qd.to_vec(), qdd.to_vec());
        for d in 0..q.len() {
            let delta = tau[d] / self.stiffness_nm_per_rad;
            let rate = (delta - self.delta_rad[d]) / self.dt_s;
            out.0[d] += delta;
            out.1[d] += rate;
            out.2[d] += (rate - self.delta_rate[d]) / self.dt_s;
            self.delta_rad[d] = delta;
            self.delta_rate[d] = rate;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use body::builtin::sara::sara;

    #[test]
    fn profiles_draw_by_seed_and_none_changes_nothing() {
        let robot = sara().unwrap();
        let none = ModelError::profile("none").unwrap().draw(&robot, 3);
        assert_eq!(none.model, robot);
        assert_eq!(none.encoders(&[0.1; 7]), vec![0.1; 7]);
        assert!(none.drift_at(600.0).base.iter().all(|&v| v == 0.0));
        let typical = ModelError::profile("typical").unwrap();
        let (a, b) = (typical.draw(&robot, 3), typical.draw(&robot, 3));
        assert_eq!(a.model, b.model);
        assert_ne!(a.model, robot);
        assert_ne!(typical.draw(&robot, 4).model, a.model);
        let q = a.encoders(&[0.1; 7]);
        assert!(q.iter().all(|v| (v - 0.1).abs() < 0.005), "{q:?}");
        // the warm-up and the slope grow over ten minutes
        let (d1, d10) = (a.drift_at(60.0), a.drift_at(600.0));
        assert!(d10.base[0].abs() > d1.base[0].abs());
        // a 10 N push on the last link deflects the arm by about Jᵀf / K
        let mut el = Elastic::new(15_000.0, 7, 1.0 / 8000.0);
        let q = [0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0];
        let link = robot.link_index("sara/link7").unwrap();
        let p = robot.link_poses(&q)[link] * nalgebra::Point3::new(0.0, 0.045, 0.02);
        let push = body::dynamics::PointForce {
            link,
            point_m: p.coords,
            force_n: nalgebra::Vector3::new(0.0, -10.0, 0.0),
        };
        let (q1, _, _) = el.apply(&robot, (&q, &[0.0; 7], &[0.0; 7]), &[push]);
        let moved = q1
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(moved > 1e-5 && moved < 1e-3, "{moved} rad");
        // motor friction: a stiction within ±Coulomb at rest, Coulomb and viscous when moving
        for d in 0..7 {
            assert!(a.motor_friction_nm(d, 0.0).abs() <= typical.motor_coulomb_nm);
            let moving = a.motor_friction_nm(d, 0.2);
            assert!(
                (moving - (typical.motor_coulomb_nm + 0.2 * typical.motor_viscous_nms)).abs()
                    < 1e-12
            );
            assert!((a.motor_friction_nm(d, -0.2) + moving).abs() < 1e-12);
        }
        assert_eq!(none.motor_friction_nm(0, 0.5), 0.0);
        let e = ModelError::profile("awful").unwrap_err().to_string();
        assert!(e.contains("typical, poor") && e.contains("awful"), "{e}");
    }
}
