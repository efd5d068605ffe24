//! A tiny analytic tree robot for the tests: revolute DoFs, skin cells with accelerometers, a
//! velocity servo with a first-order lag, noise, 10-bit quantization, random latency and losses.
//! The explorers under test never see this model; they get joint positions and cell samples only.

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use selforg::JointVelocityCommand;

pub const G_MPS2: f64 = 9.80665;

/// One revolute DoF: its frame in the parent link at q = 0, and its axis in that frame.
#[derive(Debug, Clone)]
pub struct Dof {
    pub parent_link: usize,
    pub origin: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
}

/// A skin cell: its frame in its link (z = outward surface normal).
#[derive(Debug, Clone)]
pub struct Cell {
    pub id: u16,
    pub link: usize,
    pub pose: Isometry3<f64>,
}

/// The robot: link 0 is the static base, link d + 1 is moved by DoF d.
#[derive(Debug, Clone)]
pub struct Robot {
    pub dofs: Vec<Dof>,
    pub cells: Vec<Cell>,
    /// Orientation of the static base in the world (standing = identity, lying = rotated).
    pub base: UnitQuaternion<f64>,
}

impl Robot {
    pub fn link_poses(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut poses = vec![Isometry3::from_parts(Translation3::identity(), self.base)];
        for (d, dof) in self.dofs.iter().enumerate() {
            let rot = UnitQuaternion::from_axis_angle(&dof.axis, q[d]);
            let pose = poses[dof.parent_link]
                * dof.origin
                * Isometry3::from_parts(Translation3::identity(), rot);
            poses.push(pose);
        }
        poses
    }

    pub fn cell_poses(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let links = self.link_poses(q);
        self.cells.iter().map(|c| links[c.link] * c.pose).collect()
    }

    /// Link that DoF d moves.
    pub fn child_link(&self, d: usize) -> usize {
        d + 1
    }

    /// True when DoF d moves link l (l is d's child link or a descendant of it).
    pub fn moves(&self, d: usize, mut l: usize) -> bool {
        while l != 0 {
            if l == self.child_link(d) {
                return true;
            }
            l = self.dofs[l - 1].parent_link;
        }
        false
    }

    /// Accelerometer readings (cell frame, m/s²): R^T (a + g_up), 001 eq. 3, with the cell's
    /// acceleration taken as the second derivative along q(t ± h) = q ± q̇h + q̈h²/2.
    pub fn accelerations(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<Vector3<f64>> {
        let h = 1e-3;
        let shifted = |s: f64| -> Vec<f64> {
            (0..q.len())
                .map(|i| q[i] + s * qd[i] * h + 0.5 * qdd[i] * h * h)
                .collect()
        };
        let now = self.cell_poses(q);
        let fwd = self.cell_poses(&shifted(1.0));
        let back = self.cell_poses(&shifted(-1.0));
        let g_up = Vector3::new(0.0, 0.0, G_MPS2);
        (0..self.cells.len())
            .map(|i| {
                let a = (fwd[i].translation.vector - 2.0 * now[i].translation.vector
                    + back[i].translation.vector)
                    / (h * h);
                now[i].rotation.inverse() * (a + g_up)
            })
            .collect()
    }

    /// Ground truth of the sensory-motor map: −J_z / (|J_x| + |J_y| + |J_z|) with J the
    /// derivative of the cell position by q_d in the cell frame (the sign convention of eq. 11).
    pub fn true_weights(&self, q: &[f64]) -> Vec<Vec<f64>> {
        let h = 1e-6;
        let now = self.cell_poses(q);
        let mut out = vec![vec![0.0; self.dofs.len()]; self.cells.len()];
        for d in 0..self.dofs.len() {
            let mut qp = q.to_vec();
            qp[d] += h;
            let moved = self.cell_poses(&qp);
            for i in 0..self.cells.len() {
                let j = now[i].rotation.inverse()
                    * ((moved[i].translation.vector - now[i].translation.vector) / h);
                let sum = j.x.abs() + j.y.abs() + j.z.abs();
                out[i][d] = if sum > 1e-9 { -j.z / sum } else { 0.0 };
            }
        }
        out
    }
}

/// Place `n` cells on a cylinder of `radius_m` around the segment from the link origin along
/// `dir` of `length_m`, normals pointing outwards, random spin about the normal.
pub fn cells_on_segment(
    rng: &mut ChaCha8Rng,
    first_id: u16,
    n: usize,
    link: usize,
    dir: Vector3<f64>,
    length_m: f64,
    radius_m: f64,
) -> Vec<Cell> {
    let dir = dir.normalize();
    let helper = if dir.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = dir.cross(&helper).normalize();
    let e2 = dir.cross(&e1);
    (0..n)
        .map(|k| {
            let s = rng.random_range(0.2..1.0) * length_m;
            let theta = rng.random_range(0.0..std::f64::consts::TAU);
            let normal = e1 * theta.cos() + e2 * theta.sin();
            let position = dir * s + normal * radius_m;
            let z = Unit::new_normalize(normal);
            let spin = rng.random_range(0.0..std::f64::consts::TAU);
            let x0 = dir;
            let x = UnitQuaternion::from_axis_angle(&z, spin) * x0;
            let frame = nalgebra::Rotation3::from_basis_unchecked(&[x, z.cross(&x), *z]);
            Cell {
                id: first_id + k as u16,
                link,
                pose: Isometry3::from_parts(
                    Translation3::from(position),
                    UnitQuaternion::from_rotation_matrix(&frame),
                ),
            }
        })
        .collect()
}

/// A torso with a head and two arms, 8 DoF, all axes horizontal at q = 0:
/// base --0(y)--> torso --1(x)--> head; torso --2(y),3(x)--> upper arm --4(y)--> forearm, per side
/// (left side DoFs 5, 6, 7). The link between DoFs 2 and 3 (and 5 and 6) has no cell.
pub fn torso_head_arms(seed: u64) -> Robot {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let iso = |x: f64, y: f64, z: f64| Isometry3::translation(x, y, z);
    let dofs = vec![
        Dof {
            parent_link: 0,
            origin: iso(0.0, 0.0, 0.3),
            axis: Vector3::y_axis(),
        },
        Dof {
            parent_link: 1,
            origin: iso(0.0, 0.0, 0.5),
            axis: Vector3::x_axis(),
        },
        Dof {
            parent_link: 1,
            origin: iso(0.0, -0.25, 0.4),
            axis: Vector3::y_axis(),
        },
        Dof {
            parent_link: 3,
            origin: iso(0.0, 0.0, 0.0),
            axis: Vector3::x_axis(),
        },
        Dof {
            parent_link: 4,
            origin: iso(0.0, 0.0, -0.3),
            axis: Vector3::y_axis(),
        },
        Dof {
            parent_link: 1,
            origin: iso(0.0, 0.25, 0.4),
            axis: Vector3::y_axis(),
        },
        Dof {
            parent_link: 6,
            origin: iso(0.0, 0.0, 0.0),
            axis: Vector3::x_axis(),
        },
        Dof {
            parent_link: 7,
            origin: iso(0.0, 0.0, -0.3),
            axis: Vector3::y_axis(),
        },
    ];
    let mut cells = Vec::new();
    let mut add = |cells: &mut Vec<Cell>, n, link, dir: Vector3<f64>, len, r| {
        let first = cells.len() as u16 * 3 + 5; // sparse, non-contiguous IDs
        let mut new = cells_on_segment(&mut rng, first, n, link, dir, len, r);
        for (k, c) in new.iter_mut().enumerate() {
            c.id = first + 3 * k as u16;
        }
        cells.extend(new);
    };
    add(&mut cells, 3, 0, Vector3::z(), 0.3, 0.12); // base
    add(&mut cells, 4, 1, Vector3::z(), 0.4, 0.15); // torso
    add(&mut cells, 3, 2, Vector3::z(), 0.2, 0.1); // head
    add(&mut cells, 3, 4, -Vector3::z(), 0.3, 0.05); // right upper arm
    add(&mut cells, 3, 5, -Vector3::z(), 0.3, 0.04); // right forearm
    add(&mut cells, 3, 7, -Vector3::z(), 0.3, 0.05); // left upper arm
    add(&mut cells, 3, 8, -Vector3::z(), 0.3, 0.04); // left forearm
    Robot {
        dofs,
        cells,
        base: UnitQuaternion::identity(),
    }
}

/// A 3-DoF arm whose first axis is vertical when standing: base --0(z)--> l1 --1(y)--> l2 --2(y)--> l3.
pub fn vertical_first_axis_arm(seed: u64) -> Robot {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dofs = vec![
        Dof {
            parent_link: 0,
            origin: Isometry3::translation(0.0, 0.0, 0.2),
            axis: Vector3::z_axis(),
        },
        Dof {
            parent_link: 1,
            origin: Isometry3::translation(0.0, 0.0, 0.2),
            axis: Vector3::y_axis(),
        },
        Dof {
            parent_link: 2,
            origin: Isometry3::translation(0.3, 0.0, 0.0),
            axis: Vector3::y_axis(),
        },
    ];
    let mut cells = cells_on_segment(&mut rng, 100, 2, 0, Vector3::z(), 0.2, 0.08);
    cells.extend(cells_on_segment(
        &mut rng,
        200,
        3,
        1,
        Vector3::z(),
        0.2,
        0.06,
    ));
    cells.extend(cells_on_segment(
        &mut rng,
        300,
        3,
        2,
        Vector3::x(),
        0.3,
        0.05,
    ));
    cells.extend(cells_on_segment(
        &mut rng,
        400,
        3,
        3,
        Vector3::x(),
        0.3,
        0.04,
    ));
    Robot {
        dofs,
        cells,
        base: UnitQuaternion::identity(),
    }
}

/// Simulation settings: what a real host would suffer.
#[derive(Debug, Clone)]
pub struct SimSettings {
    pub seed: u64,
    pub world_dt_s: f64,
    pub control_period_s: f64,
    pub sample_period_s: f64,
    pub servo_lag_s: f64,
    pub noise_mps2: f64,
    pub lsb_mps2: f64,
    pub latency_s: (f64, f64),
    pub loss: f64,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            seed: 1,
            world_dt_s: 0.001,
            control_period_s: 0.005,
            sample_period_s: 0.01,
            servo_lag_s: 0.02,
            noise_mps2: 0.04,
            lsb_mps2: 4.0 * G_MPS2 / 1024.0,
            latency_s: (0.0005, 0.004),
            loss: 0.02,
        }
    }
}

/// Something the simulated host drives.
pub trait Host {
    fn poll(&mut self, now_s: f64, q: &[f64]) -> Option<JointVelocityCommand>;
    fn sample(&mut self, time_s: f64, cell_id: u16, accel: Vector3<f64>);
}

impl Host for selforg::StructuralExplorer {
    fn poll(&mut self, now_s: f64, q: &[f64]) -> Option<JointVelocityCommand> {
        self.poll_command(now_s, q).expect("valid positions")
    }
    fn sample(&mut self, time_s: f64, cell_id: u16, accel: Vector3<f64>) {
        self.handle_sample(time_s, cell_id, accel)
            .expect("finite sample");
    }
}

impl Host for selforg::SmmExplorer {
    fn poll(&mut self, now_s: f64, q: &[f64]) -> Option<JointVelocityCommand> {
        self.poll_command(now_s, q).expect("valid positions")
    }
    fn sample(&mut self, time_s: f64, cell_id: u16, accel: Vector3<f64>) {
        self.handle_sample(time_s, cell_id, accel)
            .expect("finite sample");
    }
}

/// Run the host against the robot until it stops commanding; returns the final time and
/// joint positions.
pub fn run(robot: &Robot, q0: &[f64], host: &mut dyn Host, s: &SimSettings) -> (f64, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let noise = Normal::new(0.0, s.noise_mps2).expect("finite sigma");
    let n = robot.dofs.len();
    let mut q = q0.to_vec();
    let mut qd = vec![0.0; n];
    let mut cmd = vec![0.0; n];
    let mut in_flight: Vec<(f64, f64, u16, Vector3<f64>)> = Vec::new();
    let steps_per_control = (s.control_period_s / s.world_dt_s).round() as u64;
    let steps_per_sample = (s.sample_period_s / s.world_dt_s).round() as u64;
    let mut step: u64 = 0;
    loop {
        let t = step as f64 * s.world_dt_s;
        if step.is_multiple_of(steps_per_control) {
            match host.poll(t, &q) {
                Some(c) => cmd = c.velocities_rad_s,
                None => break,
            }
        }
        let qdd: Vec<f64> = (0..n).map(|i| (cmd[i] - qd[i]) / s.servo_lag_s).collect();
        if step.is_multiple_of(steps_per_sample) {
            let acc = robot.accelerations(&q, &qd, &qdd);
            for (cell, a) in robot.cells.iter().zip(acc) {
                if rng.random::<f64>() < s.loss {
                    continue;
                }
                let noisy =
                    a.map(|v| ((v + noise.sample(&mut rng)) / s.lsb_mps2).round() * s.lsb_mps2);
                let arrival = t + rng.random_range(s.latency_s.0..s.latency_s.1);
                in_flight.push((arrival, t, cell.id, noisy));
            }
        }
        // Deliver what has arrived, in arrival order (not sampling order).
        in_flight.sort_by(|a, b| a.0.total_cmp(&b.0));
        let ready = in_flight.partition_point(|m| m.0 <= t);
        for (_, ts, id, a) in in_flight.drain(..ready) {
            host.sample(ts, id, a);
        }
        for i in 0..n {
            qd[i] += qdd[i] * s.world_dt_s;
            q[i] += qd[i] * s.world_dt_s;
        }
        step += 1;
        assert!(step < 10_000_000, "host never finished");
    }
    (step as f64 * s.world_dt_s, q)
}

/// An HRP-2-like upper body in the proportions of the `hrp2-upper` description (001 §4.2.5:
/// U = 74, D = 14): a static torso with 14 chest cells and two 7-DoF arms (shoulder pitch y,
/// roll x, yaw z; elbow y; wrist yaw z, pitch y, roll x), 10 cells each on the upper arm, forearm
/// and hand. At q = 0 the arms hang 0.35 rad forward and 0.25 rad outward with the elbows bent by
/// 0.6 rad. Right arm DoFs 0..7, left arm 7..14.
pub fn hrp2_like_arms(seed: u64) -> Robot {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rot = |roll: f64, pitch: f64| UnitQuaternion::from_euler_angles(roll, pitch, 0.0);
    let at = |x: f64, y: f64, z: f64, r: UnitQuaternion<f64>| {
        Isometry3::from_parts(Translation3::new(x, y, z), r)
    };
    let mut dofs = Vec::new();
    let mut cells = Vec::new();
    // Chest: 2 × 7 cells on the torso front (x = +0.12), normals along +x.
    let front = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2);
    for k in 0..14u16 {
        let (row, col) = (f64::from(k / 7), f64::from(k % 7));
        cells.push(Cell {
            id: 1 + k,
            link: 0,
            pose: at(0.12, -0.15 + 0.05 * col, 0.05 - 0.1 * row, front),
        });
    }
    let mut next_id = 15u16;
    for (side, y) in [(-1.0, -0.25), (1.0, 0.25)] {
        let base_link = 0;
        let first = dofs.len();
        let mut push = |parent: usize, origin: Isometry3<f64>, axis: Unit<Vector3<f64>>| {
            dofs.push(Dof {
                parent_link: parent,
                origin,
                axis,
            });
            dofs.len() // the new link's index
        };
        let l_sp = push(
            base_link,
            at(0.0, y, 0.2, rot(side * 0.25, -0.35)),
            Vector3::y_axis(),
        );
        let l_sr = push(l_sp, Isometry3::identity(), Vector3::x_axis());
        let upper = push(l_sr, Isometry3::identity(), Vector3::z_axis());
        let fore = push(
            upper,
            at(0.0, 0.0, -0.25, rot(0.0, -0.6)),
            Vector3::y_axis(),
        );
        let l_wy = push(
            fore,
            at(0.0, 0.0, -0.25, UnitQuaternion::identity()),
            Vector3::z_axis(),
        );
        let l_wp = push(l_wy, Isometry3::identity(), Vector3::y_axis());
        let hand = push(l_wp, Isometry3::identity(), Vector3::x_axis());
        debug_assert_eq!(dofs.len() - first, 7);
        for (link, length, radius) in [
            (upper, 0.25, 0.055),
            (fore, 0.25, 0.045),
            (hand, 0.15, 0.03),
        ] {
            let mut new =
                cells_on_segment(&mut rng, next_id, 10, link, -Vector3::z(), length, radius);
            cells.append(&mut new);
            next_id += 10;
        }
    }
    Robot {
        dofs,
        cells,
        base: UnitQuaternion::identity(),
    }
}

/// A 7-DoF arm in the layout of `sara` (axes z, y, z, y, z, y, z; all joint frames along the
/// link's z axis), standing straight up at q = 0: DoF 0 is vertical, and so are DoFs 2, 4 and 6
/// until the pitch DoFs below them tilt the arm. 3 cells on every moving link, 2 on the base.
pub fn sara_like_arm(seed: u64) -> Robot {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let lengths = [0.2, 0.16, 0.26, 0.16, 0.24, 0.126, 0.08];
    let mut dofs = Vec::new();
    let mut cells = cells_on_segment(&mut rng, 1, 2, 0, Vector3::z(), 0.15, 0.08);
    let mut offset = 0.15;
    for (d, &len) in lengths.iter().enumerate() {
        let axis = if d % 2 == 0 {
            Vector3::z_axis()
        } else {
            Vector3::y_axis()
        };
        dofs.push(Dof {
            parent_link: d,
            origin: Isometry3::translation(0.0, 0.0, offset),
            axis,
        });
        cells.extend(cells_on_segment(
            &mut rng,
            10 * (d as u16 + 1),
            3,
            d + 1,
            Vector3::z(),
            len,
            0.06,
        ));
        offset = len;
    }
    Robot {
        dofs,
        cells,
        base: UnitQuaternion::identity(),
    }
}
