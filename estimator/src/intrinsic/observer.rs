//! Extended momentum observer with sensing redundancy (000 eq. 1–9).
//!
//! The two F/T sensors are modelled as kinematically locked 6D virtual joints (000 eq. 2): one
//! between the base sensor link and its parent side (the mounting), one between the wrist sensor
//! link and its parent. The extended coordinates are q̄ = [q; q_b; q_ee] (n + 12). Their generalized
//! forces τ̄ are the joint torque sensors and the constraint wrenches the F/T sensors measure. With
//! q̇_b = q̇_ee = 0 the extended momentum is p̄ = M̄ q̇̄, and the observer (eq. 9)
//!
//!   r(t) = K_o ( p̄(t) − p̄(0) − ∫₀ᵗ (τ̄ + C̄ᵀ q̇̄ − ḡ + r) dt )
//!
//! is a first-order filter of the external generalized forces, r ≈ τ̄_ext (eq. 4: joint torques,
//! the total external wrench at the base sensor, the external wrench beyond the wrist sensor).
//! Needed per step: p̄, ḡ and C̄ᵀq̇̄ = ∂T/∂q̄ (the paper's n̄ = ḡ + C̄q̇̄ − Ṁ̄q̇̄ = ḡ − C̄ᵀq̇̄), all
//! computed in O(n) from link momenta: for a coordinate with unit twist s whose parent side moves
//! with twist v_λ and whose subtree has momentum h and gravity wrench G, p = s·h,
//! ∂T/∂q = (v_λ × s)·h and g = −s·G. No joint accelerations and no inverse of M.

use body::Robot;
use body::dynamics::{cross_motion, joint_twist, revolute_twist};
use nalgebra::{DVector, Isometry3, Matrix3, Point3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use super::IntrinsicError;
use super::sensors::{Measurement, SensorLayout, Wrench};

/// Diagonal observer gain K_o (1/s) per group of coordinates; the residual follows the external
/// forces with time constant 1/K_o.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObserverGain {
    pub joints_per_s: f64,
    pub base_per_s: f64,
    pub wrist_per_s: f64,
}

impl Default for ObserverGain {
    fn default() -> Self {
        Self {
            joints_per_s: 60.0,
            base_per_s: 60.0,
            wrist_per_s: 60.0,
        }
    }
}

/// Observer output: estimated external generalized forces (000 eq. 4).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Residual {
    /// External joint torques τ_ext.
    pub joints_nm: Vec<f64>,
    /// Total external wrench on the robot, at and in the base sensor frame (τ_b^ext).
    pub base: Wrench,
    /// External wrench beyond the wrist sensor, at and in the wrist sensor frame (τ_ee^ext).
    pub wrist: Wrench,
}

/// Per-link mass data in the link frame.
#[derive(Debug, Clone)]
struct MassData {
    mass_kg: f64,
    com_m: Point3<f64>,
    inertia_kgm2: Matrix3<f64>,
}

/// The extended momentum observer of one robot.
#[derive(Debug, Clone)]
pub struct MomentumObserver {
    robot: Robot,
    base_link: usize,
    wrist_link: usize,
    /// Per DoF: a torque sensor measures it (else its residual stays 0: nothing to compare).
    joint_sensed: Vec<bool>,
    gain: DVector<f64>,
    dt_s: f64,
    mass: Vec<MassData>,
    // Workspace (no allocation per step).
    poses: Vec<Isometry3<f64>>,
    twists: Vec<Vector6<f64>>,
    velocities: Vec<Vector6<f64>>,
    momentum: Vec<Vector6<f64>>,
    gravity: Vec<Vector6<f64>>,
    p0: DVector<f64>,
    integral: DVector<f64>,
    r: DVector<f64>,
    started: bool,
    bias: DVector<f64>,
    calibration: Option<(DVector<f64>, usize)>,
    ws_p: DVector<f64>,
    ws_rate: DVector<f64>,
}

impl MomentumObserver {
    /// An observer for the robot of `layout`, sampled every `dt_s`.
    pub fn new(
        layout: &SensorLayout,
        gain: ObserverGain,
        dt_s: f64,
    ) -> Result<Self, IntrinsicError> {
        let robot = layout.robot.clone();
        let n = robot.dof();
        for (what, k) in [
            ("joints", gain.joints_per_s),
            ("base", gain.base_per_s),
            ("wrist", gain.wrist_per_s),
        ] {
            if !(k.is_finite() && k > 0.0 && k * dt_s < 1.0) {
                return Err(IntrinsicError::BadParameter(format!(
                    "observer gain K_o for the {what} must be positive and below the sample rate ({k} 1/s at {} Hz)",
                    1.0 / dt_s
                )));
            }
        }
        let mut g = DVector::zeros(n + 12);
        for i in 0..n + 12 {
            g[i] = if i < n {
                gain.joints_per_s
            } else if i < n + 6 {
                gain.base_per_s
            } else {
                gain.wrist_per_s
            };
        }
        let mass = robot
            .links
            .iter()
            .map(|l| MassData {
                mass_kg: l.inertial.mass_kg,
                com_m: Point3::from(l.inertial.com_m),
                inertia_kgm2: l.inertial.inertia_kgm2,
            })
            .collect();
        let (nl, nj) = (robot.links.len(), robot.joints.len());
        Ok(Self {
            base_link: layout.base_link,
            wrist_link: layout.wrist_link,
            joint_sensed: (0..layout.joint_sensed.len())
                .map(|d| layout.observed(d))
                .collect(),
            gain: g,
            dt_s,
            mass,
            poses: vec![Isometry3::identity(); nl],
            twists: vec![Vector6::zeros(); nj],
            velocities: vec![Vector6::zeros(); nl],
            momentum: vec![Vector6::zeros(); nl],
            gravity: vec![Vector6::zeros(); nl],
            p0: DVector::zeros(n + 12),
            integral: DVector::zeros(n + 12),
            r: DVector::zeros(n + 12),
            started: false,
            bias: DVector::zeros(n + 12),
            calibration: None,
            ws_p: DVector::zeros(n + 12),
            ws_rate: DVector::zeros(n + 12),
            robot,
        })
    }

    /// World poses of the links at the last step.
    pub fn poses(&self) -> &[Isometry3<f64>] {
        &self.poses
    }

    /// World unit twist of every joint at the last step (zero for fixed joints).
    pub fn joint_twists(&self) -> &[Vector6<f64>] {
        &self.twists
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// Start averaging the residual as the sensors' offsets (tare while the robot is untouched).
    pub fn begin_tare(&mut self) {
        self.calibration = Some((DVector::zeros(self.r.len()), 0));
    }

    /// Stop averaging and subtract the average from every later residual.
    pub fn end_tare(&mut self) {
        if let Some((sum, k)) = self.calibration.take()
            && k > 0
        {
            self.bias = sum / k as f64;
        }
    }

    /// Follow slow drift while the robot is untouched: move the subtracted offsets towards the
    /// present residual by `share` (dt / time constant). Call only when nothing touches the
    /// robot; what the offsets absorb is then drift, not contact.
    ///
    /// Each offset moves at most `max_step` per call (joints; base force, torque; wrist force,
    /// torque: the slew limit that keeps a light touch nobody detected from being taken for
    /// drift).
    pub fn track_offsets(&mut self, share: f64, max_step: [f64; 5]) {
        if self.calibration.is_some() || !self.started {
            return;
        }
        let share = share.clamp(0.0, 1.0);
        let n = self.robot.dof();
        for i in 0..self.r.len() {
            let limit = match i {
                i if i < n => max_step[0],
                i if i < n + 3 => max_step[1],
                i if i < n + 6 => max_step[2],
                i if i < n + 9 => max_step[3],
                _ => max_step[4],
            };
            let step = ((self.r[i] - self.bias[i]) * share).clamp(-limit, limit);
            self.bias[i] += step;
        }
    }

    /// Kinematics, link momenta and gravity wrenches, then p̄ (into `p`) and τ̄ + ∂T/∂q̄ − ḡ
    /// (into `rate`).
    fn dynamics_terms(&mut self, m: &Measurement, p: &mut DVector<f64>, rate: &mut DVector<f64>) {
        let robot = &self.robot;
        let n = robot.dof();
        let gvec = robot.gravity_mps2;
        self.poses[0] = robot.base_pose;
        self.velocities[0] = Vector6::zeros();
        for (ji, j) in robot.joints.iter().enumerate() {
            let pose = self.poses[j.parent] * robot.joint_transform(ji, &m.q_rad);
            self.poses[j.child] = pose;
            let mut v = self.velocities[j.parent];
            if let (Some(s), Some(d)) = (joint_twist(robot, ji, &pose), j.dof) {
                self.twists[ji] = s;
                v += s * m.qd_rad_s[d];
            }
            self.velocities[j.child] = v;
        }
        for (li, md) in self.mass.iter().enumerate() {
            if md.mass_kg <= 0.0 {
                self.momentum[li] = Vector6::zeros();
                self.gravity[li] = Vector6::zeros();
                continue;
            }
            let pose = &self.poses[li];
            let c = (pose * md.com_m).coords;
            let rot = pose.rotation.to_rotation_matrix();
            let ic = rot.matrix() * md.inertia_kgm2 * rot.matrix().transpose();
            let v = self.velocities[li];
            let w = Vector3::new(v[0], v[1], v[2]);
            let vo = Vector3::new(v[3], v[4], v[5]);
            let lin = md.mass_kg * (vo + w.cross(&c));
            let ang = ic * w + c.cross(&lin);
            self.momentum[li] = Vector6::new(ang.x, ang.y, ang.z, lin.x, lin.y, lin.z);
            let fg = md.mass_kg * gvec;
            let ng = c.cross(&fg);
            self.gravity[li] = Vector6::new(ng.x, ng.y, ng.z, fg.x, fg.y, fg.z);
        }
        for j in robot.joints.iter().rev() {
            let (h, g) = (self.momentum[j.child], self.gravity[j.child]);
            self.momentum[j.parent] += h;
            self.gravity[j.parent] += g;
        }
        for (ji, j) in robot.joints.iter().enumerate() {
            if let Some(d) = j.dof.filter(|&d| self.joint_sensed[d]) {
                let s = self.twists[ji];
                let h = self.momentum[j.child];
                p[d] = s.dot(&h);
                let dtdq = cross_motion(&self.velocities[j.parent], &s).dot(&h);
                rate[d] = m.tau_nm[d] + dtdq + s.dot(&self.gravity[j.child]);
            }
        }
        // The 6D virtual joints: translations along and rotations about the sensor axes.
        for (block, link, reading) in [
            (n, self.base_link, &m.base),
            (n + 6, self.wrist_link, &m.wrist),
        ] {
            let frame = self.poses[link];
            let parent_v = match robot.parent_joint(link) {
                Some(pj) => self.velocities[robot.joints[pj].parent],
                None => Vector6::zeros(),
            };
            let (h, g) = (self.momentum[link], self.gravity[link]);
            // The constraint wrench the parent side applies = minus the sensor reading.
            let tau_virtual = -reading.to_vector();
            for k in 0..6 {
                let axis = frame.rotation * Vector3::ith(k % 3, 1.0);
                let s = if k < 3 {
                    Vector6::new(0.0, 0.0, 0.0, axis.x, axis.y, axis.z)
                } else {
                    revolute_twist(&axis, &frame.translation.vector)
                };
                p[block + k] = s.dot(&h);
                rate[block + k] = tau_virtual[k] + cross_motion(&parent_v, &s).dot(&h) + s.dot(&g);
            }
        }
    }

    /// One observer step (000 eq. 9, rectangle rule); returns the residual.
    pub fn step(&mut self, m: &Measurement) -> Residual {
        // the workspace vectors, taken out for the call (no allocation per step)
        let (mut p, mut rate) = (
            std::mem::take(&mut self.ws_p),
            std::mem::take(&mut self.ws_rate),
        );
        p.fill(0.0);
        rate.fill(0.0);
        self.dynamics_terms(m, &mut p, &mut rate);
        if !self.started {
            self.p0.copy_from(&p);
            self.integral.fill(0.0);
            self.r.fill(0.0);
            self.started = true;
        } else {
            let dt = self.dt_s;
            for i in 0..self.r.len() {
                self.integral[i] += (rate[i] + self.r[i]) * dt;
                self.r[i] = self.gain[i] * (p[i] - self.p0[i] - self.integral[i]);
            }
        }
        (self.ws_p, self.ws_rate) = (p, rate);
        if let Some((sum, k)) = &mut self.calibration {
            *sum += &self.r;
            *k += 1;
        }
        let n = self.robot.dof();
        let out = |i: usize| self.r[i] - self.bias[i];
        Residual {
            joints_nm: (0..n).map(out).collect(),
            base: Wrench::from_vector(&Vector6::from_fn(|k, _| out(n + k))),
            wrist: Wrench::from_vector(&Vector6::from_fn(|k, _| out(n + 6 + k))),
        }
    }

    /// The base and wrist sensor frames at the last step.
    pub fn sensor_frames(&self) -> (Isometry3<f64>, Isometry3<f64>) {
        (self.poses[self.base_link], self.poses[self.wrist_link])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::intrinsic::sensors::{IntrinsicSensors, SensorConfig};
    use body::builtin::sara::{FtSensorFrames, sara};
    use body::dynamics::PointForce;
    use nalgebra::Point3;

    /// Moving robot (joint sines), noiseless sensors, a constant push on link 5 from t = 0.3 s:
    /// the residual converges to Jᵀf, the total wrench and zero beyond the wrist; before the push
    /// it stays near zero although the robot accelerates.
    #[test]
    fn residual_tracks_the_external_forces_of_a_moving_robot() {
        let robot = sara().unwrap();
        let layout = SensorLayout::new(&robot, &FtSensorFrames::sara()).unwrap();
        let cfg = SensorConfig::noiseless();
        let dt = cfg.dt_s();
        let mut sensors = IntrinsicSensors::new(layout.clone(), cfg, 3).unwrap();
        let mut obs = MomentumObserver::new(&layout, ObserverGain::default(), dt).unwrap();
        let link = robot.link_index("sara/link5").unwrap();
        let local = Point3::new(0.055, 0.0, 0.1);
        let f_world = Vector3::new(-4.0, 1.0, -2.0);
        let mut max_before: f64 = 0.0;
        let mut last = None;
        // The true external joint torques through the same first-order filter (gain K_o).
        let k_o = ObserverGain::default().joints_per_s;
        let mut filtered = DVector::<f64>::zeros(7);
        for k in 0..4800 {
            let t = k as f64 * dt;
            let w = 2.0 * std::f64::consts::PI * 0.5;
            let q: Vec<f64> = (0..7)
                .map(|i| 0.3 + 0.3 * (w * t + i as f64).sin())
                .collect();
            let qd: Vec<f64> = (0..7).map(|i| 0.3 * w * (w * t + i as f64).cos()).collect();
            let qdd: Vec<f64> = (0..7)
                .map(|i| -0.3 * w * w * (w * t + i as f64).sin())
                .collect();
            let point = robot.link_poses(&q)[link] * local;
            let contacts = if t >= 0.3 {
                vec![PointForce {
                    link,
                    point_m: point.coords,
                    force_n: f_world,
                }]
            } else {
                vec![]
            };
            let m = sensors.sample(t, &q, &qd, &qdd, &contacts).unwrap();
            let r = obs.step(&m);
            let truth = if t >= 0.3 {
                robot.point_jacobian(&q, link, &point).transpose() * f_world
            } else {
                DVector::zeros(7)
            };
            filtered += (truth - &filtered) * (k_o * dt);
            if t < 0.3 {
                max_before = max_before.max(r.base.force_n.norm());
            }
            last = Some(r);
        }
        let r = last.unwrap();
        assert!(max_before < 0.05, "residual without contact: {max_before}");
        for d in 0..7 {
            assert!(
                (r.joints_nm[d] - filtered[d]).abs() < 0.005,
                "joint {d}: {} vs {}",
                r.joints_nm[d],
                filtered[d]
            );
        }
        assert!(filtered.amax() > 0.5, "the push must be felt");
        let (base_frame, _) = obs.sensor_frames();
        let f_base = base_frame.rotation.inverse() * f_world;
        assert!((r.base.force_n - f_base).norm() < 0.02, "{:?}", r.base);
        assert!(r.wrist.force_n.norm() < 0.02);
    }

    #[test]
    fn too_large_gain_is_an_error() {
        let robot = sara().unwrap();
        let layout = SensorLayout::new(&robot, &FtSensorFrames::sara()).unwrap();
        let gain = ObserverGain {
            joints_per_s: 9000.0,
            ..ObserverGain::default()
        };
        let err = MomentumObserver::new(&layout, gain, 1.0 / 8000.0).unwrap_err();
        assert!(
            err.to_string().contains("observer gain K_o for the joints"),
            "{err}"
        );
    }
}
