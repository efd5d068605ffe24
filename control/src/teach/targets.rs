//! The two motions the simulated teachers teach, a walk and a kick (003 §3.2: six subjects each
//! developed "a walking and a kicking motion"), for the `vision4g` humanoid. Each keyframe is the
//! straight posture plus a few whole-body synergies ([`synergies`]), so every teaching level can
//! in principle express it.

use crate::teach::{Motion, TeachError};

/// A named joint-space direction: "crouch", "lift the right leg", "sway", …
#[derive(Debug, Clone, PartialEq)]
pub struct Synergy {
    pub name: String,
    /// Joint change per unit amount (rad).
    pub joints_rad: Vec<f64>,
}

fn vector(dof_names: &[&str], pairs: &[(String, f64)]) -> Result<Vec<f64>, TeachError> {
    let mut v = vec![0.0; dof_names.len()];
    for (name, x) in pairs {
        let d = dof_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| TeachError::UnknownJoint(name.clone()))?;
        v[d] += x;
    }
    Ok(v)
}

/// The synergies of a `vision4g`-named robot: crouch, sway, and per side lift, swing (leg
/// forward), arm swing (forward), arm raise (outward), elbow flexion; head nod.
pub fn synergies(dof_names: &[&str]) -> Result<Vec<Synergy>, TeachError> {
    let p = |n: &str, x: f64| (n.to_string(), x);
    let mut out = Vec::new();
    let mut add = |name: &str, pairs: Vec<(String, f64)>| -> Result<(), TeachError> {
        out.push(Synergy {
            name: name.into(),
            joints_rad: vector(dof_names, &pairs)?,
        });
        Ok(())
    };
    add(
        "crouch",
        vec![
            p("l_hip_pitch", -1.0),
            p("l_knee", 2.0),
            p("l_ankle_pitch", -1.0),
            p("r_hip_pitch", -1.0),
            p("r_knee", 2.0),
            p("r_ankle_pitch", -1.0),
        ],
    )?;
    add(
        "sway",
        vec![
            p("l_hip_roll", 1.0),
            p("r_hip_roll", 1.0),
            p("l_ankle_roll", -1.0),
            p("r_ankle_roll", -1.0),
        ],
    )?;
    add("head_nod", vec![p("head_pitch", 1.0)])?;
    for (s, out_sign) in [("l", 1.0), ("r", -1.0)] {
        let j = |n: &str| format!("{s}_{n}");
        add(
            &j("lift"),
            vec![
                (j("hip_pitch"), -1.0),
                (j("knee"), 2.0),
                (j("ankle_pitch"), -1.0),
            ],
        )?;
        add(
            &j("swing"),
            vec![(j("hip_pitch"), -1.0), (j("ankle_pitch"), 1.0)],
        )?;
        add(&j("arm_swing"), vec![(j("shoulder_pitch"), -1.0)])?;
        add(&j("arm_raise"), vec![(j("shoulder_roll"), out_sign)])?;
        add(&j("elbow"), vec![(j("elbow"), -1.0)])?;
    }
    Ok(out)
}

fn combine(syn: &[Synergy], dof: usize, amounts: &[(&str, f64)]) -> Result<Vec<f64>, TeachError> {
    let mut q = vec![0.0; dof];
    for (name, a) in amounts {
        let s = syn
            .iter()
            .find(|s| s.name == *name)
            .ok_or_else(|| TeachError::Value(format!("no synergy `{name}`")))?;
        for (x, d) in q.iter_mut().zip(&s.joints_rad) {
            *x += a * d;
        }
    }
    Ok(q)
}

fn motion(dof_names: &[&str], frames: &[(f64, Vec<(&str, f64)>)]) -> Result<Motion, TeachError> {
    let syn = synergies(dof_names)?;
    let keyframes = frames
        .iter()
        .map(|(t, a)| {
            Ok(crate::teach::Keyframe {
                time_s: *t,
                joints_rad: combine(&syn, dof_names.len(), a)?,
            })
        })
        .collect::<Result<Vec<_>, TeachError>>()?;
    Motion::new(dof_names.len(), keyframes)
}

/// One walking cycle: crouched stance, sway and step right, double support, sway and step left.
pub fn walk(dof_names: &[&str]) -> Result<Motion, TeachError> {
    let base = [
        ("crouch", 0.3),
        ("l_arm_raise", 0.15),
        ("r_arm_raise", 0.15),
        ("l_elbow", 0.3),
        ("r_elbow", 0.3),
    ];
    let with = |extra: &[(&'static str, f64)]| -> Vec<(&'static str, f64)> {
        base.iter().copied().chain(extra.iter().copied()).collect()
    };
    motion(
        dof_names,
        &[
            (0.0, with(&[])),
            (
                0.4,
                with(&[
                    ("sway", 0.12),
                    ("r_lift", 0.25),
                    ("r_swing", 0.2),
                    ("l_arm_swing", 0.3),
                    ("r_arm_swing", -0.3),
                ]),
            ),
            (0.8, with(&[("r_swing", 0.15), ("l_swing", -0.15)])),
            (
                1.2,
                with(&[
                    ("sway", -0.12),
                    ("l_lift", 0.25),
                    ("l_swing", 0.2),
                    ("l_arm_swing", -0.3),
                    ("r_arm_swing", 0.3),
                ]),
            ),
            (1.6, with(&[("l_swing", 0.15), ("r_swing", -0.15)])),
        ],
    )
}

/// A right-leg kick: shift the weight left, draw the leg back, kick forward, return.
pub fn kick(dof_names: &[&str]) -> Result<Motion, TeachError> {
    let arms = [
        ("crouch", 0.3),
        ("l_arm_raise", 0.4),
        ("r_arm_raise", 0.4),
        ("sway", 0.2),
    ];
    let with = |extra: &[(&'static str, f64)]| -> Vec<(&'static str, f64)> {
        arms.iter().copied().chain(extra.iter().copied()).collect()
    };
    motion(
        dof_names,
        &[
            (0.0, vec![("crouch", 0.3)]),
            (0.5, with(&[])),
            (
                1.0,
                with(&[("r_lift", 0.35), ("r_swing", -0.3), ("head_nod", 0.2)]),
            ),
            (
                1.4,
                with(&[("r_lift", 0.1), ("r_swing", 0.6), ("head_nod", 0.2)]),
            ),
            (2.0, vec![("crouch", 0.3)]),
        ],
    )
}
