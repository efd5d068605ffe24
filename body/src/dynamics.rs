//! Rigid-body dynamics of any tree [`Robot`]: inverse dynamics (recursive Newton–Euler), the mass
//! matrix (composite rigid body algorithm), the Coriolis matrix and the gravity vector of
//! M(q) q̈ + C(q, q̇) q̇ + g(q) = τ + τ_ext (000 eq. 1 without the virtual sensor joints).
//!
//! Spatial vectors are in world coordinates at the world origin (Featherstone's notation):
//! a twist is `[ω; v]` (v = velocity of the body point at the world origin), a wrench is
//! `[n; f]` (n = moment about the world origin). The root link is static (the robot's mounting).

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Matrix6, Point3, Vector3, Vector6};

use crate::robot::Inertial;
use crate::{BodyError, Robot};

/// Skew-symmetric matrix S(a) with S(a) b = a × b.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

fn top(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

fn bottom(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[3], v[4], v[5])
}

fn stack(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// Motion cross product v × m of two twists.
pub fn cross_motion(v: &Vector6<f64>, m: &Vector6<f64>) -> Vector6<f64> {
    let (w, vo) = (top(v), bottom(v));
    let (mw, mv) = (top(m), bottom(m));
    stack(&w.cross(&mw), &(w.cross(&mv) + vo.cross(&mw)))
}

/// Force cross product v ×* f of a twist and a wrench.
pub fn cross_force(v: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let (w, vo) = (top(v), bottom(v));
    let (n, fl) = (top(f), bottom(f));
    stack(&(w.cross(&n) + vo.cross(&fl)), &w.cross(&fl))
}

/// The 6 × 6 matrix of `v ×*` (so that `cross_force_matrix(v) * f == cross_force(v, f)`).
pub fn cross_force_matrix(v: &Vector6<f64>) -> Matrix6<f64> {
    let (sw, sv) = (skew(&top(v)), skew(&bottom(v)));
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&sw);
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&sv);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&sw);
    m
}

/// Twist of a unit rotation about the world axis `axis` through `point`.
pub fn revolute_twist(axis: &Vector3<f64>, point: &Vector3<f64>) -> Vector6<f64> {
    stack(axis, &point.cross(axis))
}

/// The unit twist of joint `joint` (world coordinates, at the world origin) when its child frame
/// is at `frame`: the rotation about the joint's axis through the frame's origin, or the
/// translation along it for a prismatic joint; None for a fixed joint.
pub fn joint_twist(robot: &Robot, joint: usize, frame: &Isometry3<f64>) -> Option<Vector6<f64>> {
    let j = &robot.joints[joint];
    let (axis, _) = j.kind.moving()?;
    let z = frame.rotation * axis.into_inner();
    Some(if j.kind.is_prismatic() {
        stack(&Vector3::zeros(), &z)
    } else {
        revolute_twist(&z, &frame.translation.vector)
    })
}

/// Wrench at the world origin of a force `force_n` applied at `point_m`.
pub fn point_wrench(point_m: &Vector3<f64>, force_n: &Vector3<f64>) -> Vector6<f64> {
    stack(&point_m.cross(force_n), force_n)
}

/// Spatial inertia of a link at `pose`, in world coordinates at the world origin.
pub fn spatial_inertia(inertial: &Inertial, pose: &Isometry3<f64>) -> Matrix6<f64> {
    let m = inertial.mass_kg;
    let r = pose.rotation.to_rotation_matrix();
    let ic = r.matrix() * inertial.inertia_kgm2 * r.matrix().transpose();
    let c = pose * Point3::from(inertial.com_m);
    let sc = skew(&c.coords);
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(ic - m * sc * sc));
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(m * sc));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-m * sc));
    out.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(m * Matrix3::identity()));
    out
}

/// An external force on a link: `force_n` applied at `point_m`, both in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PointForce {
    pub link: usize,
    pub point_m: Vector3<f64>,
    pub force_n: Vector3<f64>,
}

/// Kinematic state of every link for (q, q̇): poses, DoF twists and link velocities.
#[derive(Debug, Clone)]
pub struct Kinematics {
    /// World pose of every link.
    pub poses: Vec<Isometry3<f64>>,
    /// For every joint: its unit twist in world coordinates (zero for fixed joints).
    pub joint_twists: Vec<Vector6<f64>>,
    /// Twist of every link.
    pub velocities: Vec<Vector6<f64>>,
}

impl Kinematics {
    /// Forward kinematics and velocities; `q` and `qd` have `robot.dof()` entries.
    pub fn new(robot: &Robot, q: &[f64], qd: &[f64]) -> Self {
        let poses = robot.link_poses(q);
        let mut joint_twists = vec![Vector6::zeros(); robot.joints.len()];
        let mut velocities = vec![Vector6::zeros(); robot.links.len()];
        for (ji, j) in robot.joints.iter().enumerate() {
            let mut v = velocities[j.parent];
            if let (Some(s), Some(d)) = (joint_twist(robot, ji, &poses[j.child]), j.dof) {
                joint_twists[ji] = s;
                v += s * qd[d];
            }
            velocities[j.child] = v;
        }
        Self {
            poses,
            joint_twists,
            velocities,
        }
    }
}

fn check_len(robot: &Robot, what: &str, v: &[f64]) -> Result<(), BodyError> {
    if v.len() != robot.dof() {
        return Err(BodyError::Invalid(format!(
            "{what} has {} entries, robot `{}` has {} DoF",
            v.len(),
            robot.name,
            robot.dof()
        )));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(BodyError::Invalid(format!(
            "{what} of robot `{}` is not finite",
            robot.name
        )));
    }
    Ok(())
}

/// Result of inverse dynamics.
#[derive(Debug, Clone)]
pub struct InverseDynamics {
    /// Joint torques τ (one per DoF) that produce q̈ against gravity and the external forces.
    pub tau_nm: DVector<f64>,
    /// For every link: the wrench its parent joint (the world, for the root) transmits to the
    /// subtree rooted at it, world coordinates at the world origin.
    pub transmitted: Vec<Vector6<f64>>,
    /// The kinematics the torques were computed at.
    pub kinematics: Kinematics,
}

/// Recursive Newton–Euler inverse dynamics with gravity and external point forces:
/// τ = M q̈ + C q̇ + g − Σ Jᵢᵀ fᵢ.
pub fn inverse_dynamics(
    robot: &Robot,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    external: &[PointForce],
) -> Result<InverseDynamics, BodyError> {
    check_len(robot, "q", q)?;
    check_len(robot, "qd", qd)?;
    check_len(robot, "qdd", qdd)?;
    if let Some(e) = external.iter().find(|e| e.link >= robot.links.len()) {
        return Err(BodyError::Invalid(format!(
            "external force on link #{} of robot `{}`, which has {} links",
            e.link,
            robot.name,
            robot.links.len()
        )));
    }
    let kin = Kinematics::new(robot, q, qd);
    let n = robot.links.len();
    // Gravity as an upward acceleration of the static root (Featherstone's trick).
    let mut acc = vec![Vector6::zeros(); n];
    acc[0] = stack(&Vector3::zeros(), &(-robot.gravity_mps2));
    let mut f = vec![Vector6::zeros(); n];
    for (ji, j) in robot.joints.iter().enumerate() {
        let mut a = acc[j.parent];
        if let Some(d) = j.dof {
            let s = kin.joint_twists[ji];
            a += s * qdd[d] + cross_motion(&kin.velocities[j.child], &(s * qd[d]));
        }
        acc[j.child] = a;
    }
    for (li, link) in robot.links.iter().enumerate() {
        if link.inertial.mass_kg > 0.0 {
            let i = spatial_inertia(&link.inertial, &kin.poses[li]);
            let v = kin.velocities[li];
            f[li] = i * acc[li] + cross_force(&v, &(i * v));
        }
    }
    for e in external {
        f[e.link] -= point_wrench(&e.point_m, &e.force_n);
    }
    let mut tau = DVector::zeros(robot.dof());
    for (ji, j) in robot.joints.iter().enumerate().rev() {
        if let Some(d) = j.dof {
            tau[d] = kin.joint_twists[ji].dot(&f[j.child]);
        }
        let fc = f[j.child];
        f[j.parent] += fc;
    }
    Ok(InverseDynamics {
        tau_nm: tau,
        transmitted: f,
        kinematics: kin,
    })
}

/// For every DoF, the list of links it moves (its child subtree) is implied by the tree order;
/// this returns, for every joint, the DoF of the nearest revolute ancestor joint (itself included).
fn dof_ancestors(robot: &Robot) -> Vec<Vec<usize>> {
    // For every link: the DoFs on its path from the root.
    let mut paths: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for j in &robot.joints {
        let mut p = paths[j.parent].clone();
        if let Some(d) = j.dof {
            p.push(d);
        }
        paths[j.child] = p;
    }
    paths
}

/// Mass matrix M(q) by the composite rigid body algorithm (symmetric positive definite).
pub fn mass_matrix(robot: &Robot, q: &[f64]) -> Result<DMatrix<f64>, BodyError> {
    check_len(robot, "q", q)?;
    let zeros = vec![0.0; robot.dof()];
    let kin = Kinematics::new(robot, q, &zeros);
    let n = robot.links.len();
    let mut composite: Vec<Matrix6<f64>> = robot
        .links
        .iter()
        .zip(&kin.poses)
        .map(|(l, p)| {
            if l.inertial.mass_kg > 0.0 {
                spatial_inertia(&l.inertial, p)
            } else {
                Matrix6::zeros()
            }
        })
        .collect();
    for j in robot.joints.iter().rev() {
        let c = composite[j.child];
        composite[j.parent] += c;
    }
    let _ = n;
    let mut dof_twist = vec![Vector6::zeros(); robot.dof()];
    let mut dof_child = vec![0; robot.dof()];
    for (ji, j) in robot.joints.iter().enumerate() {
        if let Some(d) = j.dof {
            dof_twist[d] = kin.joint_twists[ji];
            dof_child[d] = j.child;
        }
    }
    let paths = dof_ancestors(robot);
    let mut m = DMatrix::zeros(robot.dof(), robot.dof());
    for jd in 0..robot.dof() {
        let force = composite[dof_child[jd]] * dof_twist[jd];
        for &id in &paths[dof_child[jd]] {
            let value = dof_twist[id].dot(&force);
            m[(id, jd)] = value;
            m[(jd, id)] = value;
        }
    }
    Ok(m)
}

/// Coriolis and centrifugal matrix C(q, q̇), the factorization with Ṁ = C + Cᵀ (so Ṁ − 2C is
/// skew-symmetric): C = Σ_k J_kᵀ (I_k J̇_k + (v_k ×*) I_k J_k) over the links k.
pub fn coriolis_matrix(robot: &Robot, q: &[f64], qd: &[f64]) -> Result<DMatrix<f64>, BodyError> {
    check_len(robot, "q", q)?;
    check_len(robot, "qd", qd)?;
    let kin = Kinematics::new(robot, q, qd);
    let nd = robot.dof();
    let mut dof_twist = vec![Vector6::zeros(); nd];
    let mut dof_twist_rate = vec![Vector6::zeros(); nd];
    for (ji, j) in robot.joints.iter().enumerate() {
        if let Some(d) = j.dof {
            dof_twist[d] = kin.joint_twists[ji];
            dof_twist_rate[d] = cross_motion(&kin.velocities[j.child], &kin.joint_twists[ji]);
        }
    }
    let paths = dof_ancestors(robot);
    let mut c = DMatrix::zeros(nd, nd);
    for (li, link) in robot.links.iter().enumerate() {
        if link.inertial.mass_kg <= 0.0 || paths[li].is_empty() {
            continue;
        }
        let inertia = spatial_inertia(&link.inertial, &kin.poses[li]);
        let vx_i = cross_force_matrix(&kin.velocities[li]) * inertia;
        for &a in &paths[li] {
            for &b in &paths[li] {
                let rhs = inertia * dof_twist_rate[b] + vx_i * dof_twist[b];
                c[(a, b)] += dof_twist[a].dot(&rhs);
            }
        }
    }
    Ok(c)
}

/// Generalized gravity forces g(q) (the torques that hold the robot still).
pub fn gravity(robot: &Robot, q: &[f64]) -> Result<DVector<f64>, BodyError> {
    let zeros = vec![0.0; robot.dof()];
    Ok(inverse_dynamics(robot, q, &zeros, &zeros, &[])?.tau_nm)
}

/// Kinetic energy ½ q̇ᵀ M q̇ computed body by body.
pub fn kinetic_energy(robot: &Robot, q: &[f64], qd: &[f64]) -> Result<f64, BodyError> {
    check_len(robot, "q", q)?;
    check_len(robot, "qd", qd)?;
    let kin = Kinematics::new(robot, q, qd);
    Ok(robot
        .links
        .iter()
        .enumerate()
        .filter(|(_, l)| l.inertial.mass_kg > 0.0)
        .map(|(li, l)| {
            let v = kin.velocities[li];
            0.5 * v.dot(&(spatial_inertia(&l.inertial, &kin.poses[li]) * v))
        })
        .sum())
}

/// Potential energy of gravity, zero at the world origin.
pub fn potential_energy(robot: &Robot, q: &[f64]) -> Result<f64, BodyError> {
    check_len(robot, "q", q)?;
    let poses = robot.link_poses(q);
    Ok(robot
        .links
        .iter()
        .zip(&poses)
        .map(|(l, p)| {
            -l.inertial.mass_kg
                * robot
                    .gravity_mps2
                    .dot(&(p * Point3::from(l.inertial.com_m)).coords)
        })
        .sum())
}

/// Forward dynamics q̈ = M⁻¹ (τ − C q̇ − g) (for simulation and tests; the observer never needs it).
pub fn forward_dynamics(
    robot: &Robot,
    q: &[f64],
    qd: &[f64],
    tau_nm: &[f64],
) -> Result<DVector<f64>, BodyError> {
    check_len(robot, "tau", tau_nm)?;
    let zeros = vec![0.0; robot.dof()];
    let bias = inverse_dynamics(robot, q, qd, &zeros, &[])?.tau_nm;
    let m = mass_matrix(robot, q)?;
    let rhs = DVector::from_column_slice(tau_nm) - bias;
    m.cholesky().map(|c| c.solve(&rhs)).ok_or_else(|| {
        BodyError::Invalid(format!(
            "mass matrix of robot `{}` is not positive definite",
            robot.name
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Joint;
    use crate::builtin::sara::sara;
    use crate::robot::{Geometry, JointKind, JointLimits, Link, Shape};
    use nalgebra::{Translation3, UnitQuaternion};

    /// A branching tree: a torso with two 2-DoF arms (exercises the tree, not only a chain).
    fn tree() -> Robot {
        let lim = JointLimits {
            lower_rad: -3.0,
            upper_rad: 3.0,
            max_velocity_rad_s: 2.0,
            max_effort_nm: 50.0,
        };
        let link = |name: &str, m: f64| Link {
            name: name.into(),
            inertial: Inertial::solid_box(
                m,
                Vector3::new(0.03, 0.04, 0.12),
                Vector3::new(0.01, 0.0, 0.1),
            ),
            collision: vec![Geometry {
                origin: Isometry3::identity(),
                shape: Shape::Sphere { radius_m: 0.05 },
            }],
        };
        let links = vec![
            link("torso", 10.0),
            link("l1", 2.0),
            link("l2", 1.5),
            link("r1", 2.0),
            link("r2", 1.0),
        ];
        let rev = |name: &str, p, c, xyz: [f64; 3], axis: Vector3<f64>| Joint {
            name: name.into(),
            parent: p,
            child: c,
            origin: Isometry3::from_parts(
                Translation3::new(xyz[0], xyz[1], xyz[2]),
                UnitQuaternion::from_euler_angles(0.2, -0.1, 0.3),
            ),
            kind: JointKind::Revolute {
                axis: nalgebra::Unit::new_normalize(axis),
                limits: lim,
            },
            dof: None,
        };
        let joints = vec![
            rev("jl1", 0, 1, [0.0, 0.2, 0.3], Vector3::new(0.0, 1.0, 0.0)),
            rev("jl2", 1, 2, [0.0, 0.0, 0.25], Vector3::new(1.0, 0.0, 0.2)),
            rev("jr1", 0, 3, [0.0, -0.2, 0.3], Vector3::new(0.0, 1.0, 0.0)),
            rev("jr2", 3, 4, [0.0, 0.0, 0.25], Vector3::new(0.3, 0.0, 1.0)),
        ];
        Robot::new("tree", links, joints).unwrap()
    }

    fn state(n: usize, k: f64) -> (Vec<f64>, Vec<f64>) {
        let q = (0..n).map(|i| 0.3 * ((i as f64 + 1.0) * k).sin()).collect();
        let qd = (0..n).map(|i| 0.8 * ((i as f64 + 2.0) * k).cos()).collect();
        (q, qd)
    }

    #[test]
    fn mass_matrix_is_symmetric_positive_definite() {
        for robot in [sara().unwrap(), tree()] {
            for k in [0.3, 1.1, 2.7] {
                let (q, _) = state(robot.dof(), k);
                let m = mass_matrix(&robot, &q).unwrap();
                assert!((&m - m.transpose()).amax() < 1e-12);
                let eig = m.clone().symmetric_eigen();
                assert!(
                    eig.eigenvalues.min() > 1e-6,
                    "{}: min eigenvalue {}",
                    robot.name,
                    eig.eigenvalues.min()
                );
            }
        }
    }

    #[test]
    fn mass_matrix_equals_inverse_dynamics_columns() {
        let robot = sara().unwrap();
        let (q, _) = state(7, 0.9);
        let m = mass_matrix(&robot, &q).unwrap();
        let zeros = vec![0.0; 7];
        let g = gravity(&robot, &q).unwrap();
        for c in 0..7 {
            let mut e = zeros.clone();
            e[c] = 1.0;
            let tau = inverse_dynamics(&robot, &q, &zeros, &e, &[])
                .unwrap()
                .tau_nm
                - &g;
            assert!((tau - m.column(c)).amax() < 1e-10);
        }
    }

    #[test]
    fn coriolis_times_qd_matches_inverse_dynamics() {
        for robot in [sara().unwrap(), tree()] {
            let (q, qd) = state(robot.dof(), 1.7);
            let zeros = vec![0.0; robot.dof()];
            let c = coriolis_matrix(&robot, &q, &qd).unwrap();
            let g = gravity(&robot, &q).unwrap();
            let rnea = inverse_dynamics(&robot, &q, &qd, &zeros, &[])
                .unwrap()
                .tau_nm
                - g;
            let cq = &c * DVector::from_column_slice(&qd);
            assert!((rnea - cq).amax() < 1e-10);
        }
    }

    #[test]
    fn mdot_minus_two_c_is_skew_symmetric() {
        for robot in [sara().unwrap(), tree()] {
            let (q, qd) = state(robot.dof(), 0.4);
            let h = 1e-6;
            let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
            let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
            let mdot =
                (mass_matrix(&robot, &qp).unwrap() - mass_matrix(&robot, &qm).unwrap()) / (2.0 * h);
            let c = coriolis_matrix(&robot, &q, &qd).unwrap();
            let n = &mdot - 2.0 * &c;
            assert!(
                (&n + n.transpose()).amax() < 1e-6,
                "{}: {}",
                robot.name,
                (&n + n.transpose()).amax()
            );
            assert!(c.amax() > 1e-3, "C must not be trivially zero");
        }
    }

    #[test]
    fn gravity_is_the_gradient_of_potential_energy() {
        for robot in [sara().unwrap(), tree()] {
            let (q, _) = state(robot.dof(), 2.1);
            let g = gravity(&robot, &q).unwrap();
            let h = 1e-6;
            for d in 0..robot.dof() {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[d] += h;
                qm[d] -= h;
                let fd = (potential_energy(&robot, &qp).unwrap()
                    - potential_energy(&robot, &qm).unwrap())
                    / (2.0 * h);
                assert!((fd - g[d]).abs() < 1e-6, "dof {d}: {fd} vs {}", g[d]);
            }
            assert!(g.amax() > 0.1);
        }
    }

    #[test]
    fn kinetic_energy_matches_mass_matrix() {
        let robot = tree();
        let (q, qd) = state(4, 0.8);
        let m = mass_matrix(&robot, &q).unwrap();
        let v = DVector::from_column_slice(&qd);
        let t = 0.5 * v.dot(&(&m * &v));
        assert!((t - kinetic_energy(&robot, &q, &qd).unwrap()).abs() < 1e-12);
    }

    #[test]
    fn external_force_maps_through_the_point_jacobian() {
        let robot = sara().unwrap();
        let (q, qd) = state(7, 0.5);
        let zeros = vec![0.0; 7];
        let link = robot.link_index("sara/link4").unwrap();
        let p = robot.link_poses(&q)[link] * Point3::new(0.07, 0.0, 0.1);
        let f = Vector3::new(1.0, -3.0, 2.0);
        let with = inverse_dynamics(
            &robot,
            &q,
            &qd,
            &zeros,
            &[PointForce {
                link,
                point_m: p.coords,
                force_n: f,
            }],
        )
        .unwrap()
        .tau_nm;
        let without = inverse_dynamics(&robot, &q, &qd, &zeros, &[])
            .unwrap()
            .tau_nm;
        let jt_f = robot.point_jacobian(&q, link, &p).transpose() * f;
        assert!(((without - with) - jt_f).amax() < 1e-10);
    }

    #[test]
    fn base_wrench_at_rest_carries_the_weight() {
        let robot = sara().unwrap();
        let zeros = vec![0.0; 7];
        let id = inverse_dynamics(
            &robot,
            &[0.1, 0.5, 0.0, -1.0, 0.0, 0.7, 0.0],
            &zeros,
            &zeros,
            &[],
        )
        .unwrap();
        let mass: f64 = robot.links.iter().map(|l| l.inertial.mass_kg).sum();
        let support = id.transmitted[0];
        assert!((support[5] - mass * 9.81).abs() < 1e-9);
    }

    /// Free swing (τ = 0): integrate the forward dynamics with RK4; total energy is conserved.
    #[test]
    fn energy_is_conserved_over_a_free_swing() {
        for robot in [sara().unwrap(), tree()] {
            let n = robot.dof();
            let (mut q, mut qd) = state(n, 1.3);
            let zeros = vec![0.0; n];
            let energy = |q: &[f64], qd: &[f64]| {
                kinetic_energy(&robot, q, qd).unwrap() + potential_energy(&robot, q).unwrap()
            };
            let e0 = energy(&q, &qd);
            let dt = 5e-4;
            let acc = |q: &[f64], qd: &[f64]| forward_dynamics(&robot, q, qd, &zeros).unwrap();
            let mut travelled = 0.0;
            for _ in 0..1000 {
                let add = |a: &[f64], b: &DVector<f64>, h: f64| -> Vec<f64> {
                    a.iter().zip(b.iter()).map(|(x, y)| x + h * y).collect()
                };
                let v = |x: &[f64]| DVector::from_column_slice(x);
                let k1q = v(&qd);
                let k1v = acc(&q, &qd);
                let (q2, v2) = (add(&q, &k1q, dt / 2.0), add(&qd, &k1v, dt / 2.0));
                let k2q = v(&v2);
                let k2v = acc(&q2, &v2);
                let (q3, v3) = (add(&q, &k2q, dt / 2.0), add(&qd, &k2v, dt / 2.0));
                let k3q = v(&v3);
                let k3v = acc(&q3, &v3);
                let (q4, v4) = (add(&q, &k3q, dt), add(&qd, &k3v, dt));
                let k4q = v(&v4);
                let k4v = acc(&q4, &v4);
                let dq = (k1q + 2.0 * k2q + 2.0 * k3q + k4q) / 6.0;
                let dv = (k1v + 2.0 * k2v + 2.0 * k3v + k4v) / 6.0;
                travelled += dq.norm() * dt;
                q = add(&q, &dq, dt);
                qd = add(&qd, &dv, dt);
            }
            let e1 = energy(&q, &qd);
            assert!(
                travelled > 0.2,
                "the robot must actually swing ({travelled} rad)"
            );
            assert!(
                (e1 - e0).abs() < 1e-6 * (1.0 + e0.abs()),
                "{}: {e0} -> {e1}",
                robot.name
            );
        }
    }

    #[test]
    fn wrong_lengths_are_errors() {
        let robot = sara().unwrap();
        let err = mass_matrix(&robot, &[0.0; 3]).unwrap_err();
        assert!(err.to_string().contains("q has 3 entries"), "{err}");
        let zeros = vec![0.0; 7];
        let bad = PointForce {
            link: 99,
            point_m: Vector3::zeros(),
            force_n: Vector3::zeros(),
        };
        assert!(inverse_dynamics(&robot, &zeros, &zeros, &zeros, &[bad]).is_err());
    }
}
