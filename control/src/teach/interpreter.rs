//! The touch interpreter: k-NN with k = ∞ over the collected examples (003 §2.2, 004 §II-A).
//!
//! M* = Σ ω_i M_i (004 eq. 1) with ω_i = α_i β_i (004 eq. 4):
//! - subset rule (003 eq. 2, 004 eq. 3): example i counts only if every sensor it pushed is pushed now;
//! - α_i = Π_{s: T_i[s]>0} T*[s] / T_i[s] (004 eq. 5), linear in the push time;
//! - β_i = 1 / (1 + d_i) (004 eq. 6), d_i² = Σ_{s: T_i[s]=0} T*[s]² + ‖P−P_i‖² + ‖O−O_i‖² + ‖V−V_i‖²
//!   (004 eq. 7), every component divided by its standard deviation in the example set (004 §II-A).
//!
//! [`Weighting::Distance`] is the plain weighting g = 1/(1 + ‖x* − x_i‖) of 004 eq. 2 that the α·β
//! weighting replaces (004 Fig. 2). [`Normalization::SumBeta`] divides by Σ β_i over the examples
//! that count; see its doc for why it is the default.
//!
//! Because α_i = 0 whenever example i pushed a sensor that is not pushed now, the subset rule does
//! not change the α·β answer: it only lets the interpreter skip those examples before computing
//! their distances, which is the speed-up 003 §2.2 reports ([`Inference::evaluated`] counts the work).
//! The examples are indexed by their set of pushed sensors, so the rule is checked once per
//! distinct set and the examples of a non-matching set are never visited.

use serde::{Deserialize, Serialize};

use crate::teach::{Context, Example, TeachError, TouchVector};

/// Spread used for a component that does not vary in the example set: push duration (ms).
pub const FALLBACK_SPREAD_MS: f64 = 100.0;
/// Spread used for a component that does not vary in the example set: angles (rad).
pub const FALLBACK_SPREAD_RAD: f64 = 0.1;
/// Spread used for a component that does not vary in the example set: CoG velocity (m/s).
pub const FALLBACK_SPREAD_M_S: f64 = 0.1;

/// How an example's weight is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Weighting {
    /// ω_i = α_i β_i (004 eq. 4–7): monotone in push time.
    AlphaBeta,
    /// ω_i = 1 / (1 + ‖x* − x_i‖) on the spread-scaled input (004 eq. 2): symmetric in push time.
    Distance,
}

/// Whether the weighted sum is divided by anything.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Normalization {
    /// M* = Σ ω_i M_i exactly as 004 eq. 1.
    None,
    /// M* = Σ ω_i M_i / Σ β_i over the examples that count (β_i = 1 for [`Weighting::Distance`]
    /// is replaced by its weight). A single example gives the same answer as eq. 1 at zero context
    /// distance (so 004 Fig. 2 is unchanged), but repeated examples near the same input no longer
    /// add up: with eq. 1 the answer grows with the number of examples (the density effect 003
    /// §2.2 notes), which makes online correction overshoot.
    SumBeta,
}

/// Interpreter options.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct InterpreterConfig {
    pub weighting: Weighting,
    pub normalization: Normalization,
    /// Skip examples whose pushed sensors are not a subset of the pushed sensors (003 eq. 2).
    pub subset_rule: bool,
}

impl Default for InterpreterConfig {
    fn default() -> Self {
        Self {
            weighting: Weighting::AlphaBeta,
            normalization: Normalization::SumBeta,
            subset_rule: true,
        }
    }
}

/// Standard deviation of every input component over the example set (004 §II-A), with a
/// fallback for components that do not vary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    pub touch_ms: Vec<f64>,
    pub joints_rad: Vec<f64>,
    pub orientation_rad: [f64; 3],
    pub cog_velocity_m_s: [f64; 3],
}

fn std_or(values: impl Iterator<Item = f64> + Clone, fallback: f64) -> f64 {
    let n = values.clone().count() as f64;
    if n < 2.0 {
        return fallback;
    }
    let mean = values.clone().sum::<f64>() / n;
    let var = values.map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    let sd = var.sqrt();
    if sd > 1e-12 { sd } else { fallback }
}

impl Spread {
    /// Spread of the examples; all fallbacks when there are fewer than two.
    pub fn of(examples: &[Example], n_sensors: usize, n_joints: usize) -> Self {
        let touch_ms = (0..n_sensors)
            .map(|s| std_or(examples.iter().map(|e| e.touch.get(s)), FALLBACK_SPREAD_MS))
            .collect();
        let joints_rad = (0..n_joints)
            .map(|j| {
                std_or(
                    examples.iter().map(|e| e.context.joints_rad[j]),
                    FALLBACK_SPREAD_RAD,
                )
            })
            .collect();
        let o = |k: usize| {
            std_or(
                examples.iter().map(|e| e.context.orientation_rad[k]),
                FALLBACK_SPREAD_RAD,
            )
        };
        let v = |k: usize| {
            std_or(
                examples.iter().map(|e| e.context.cog_velocity_m_s[k]),
                FALLBACK_SPREAD_M_S,
            )
        };
        Self {
            touch_ms,
            joints_rad,
            orientation_rad: [o(0), o(1), o(2)],
            cog_velocity_m_s: [v(0), v(1), v(2)],
        }
    }
}

/// The interpreter's answer and how much work it took.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Inference {
    /// M*, the guessed joint modification.
    pub modification_rad: Vec<f64>,
    /// Examples with a non-zero weight.
    pub considered: usize,
    /// Examples whose distance was computed (all of them without the subset rule).
    pub evaluated: usize,
}

/// The examples that pushed exactly one set of sensors (a bit mask, 64 sensors per word).
#[derive(Debug, Clone, PartialEq)]
struct PushedGroup {
    mask: Vec<u64>,
    examples: Vec<usize>,
}

fn index_example(groups: &mut Vec<PushedGroup>, pushed: &[usize], i: usize) {
    let words = pushed.iter().max().map_or(1, |&m| m / 64 + 1);
    let mut mask = vec![0u64; words];
    for &s in pushed {
        mask[s / 64] |= 1 << (s % 64);
    }
    // Trailing zero words do not matter: compare the shorter prefix and the rest must be zero.
    let same = |g: &PushedGroup| {
        let n = g.mask.len().max(mask.len());
        (0..n).all(|w| g.mask.get(w).copied().unwrap_or(0) == mask.get(w).copied().unwrap_or(0))
    };
    match groups.iter_mut().find(|g| same(g)) {
        Some(g) => g.examples.push(i),
        None => groups.push(PushedGroup {
            mask,
            examples: vec![i],
        }),
    }
}

/// The k-NN touch interpreter with its example set.
#[derive(Debug, Clone, PartialEq)]
pub struct TouchInterpreter {
    n_sensors: usize,
    n_joints: usize,
    config: InterpreterConfig,
    examples: Vec<Example>,
    pushed: Vec<Vec<usize>>,
    /// The subset rule's index: example indices (ascending) by their set of pushed sensors.
    by_pushed: Vec<PushedGroup>,
    spread: Spread,
}

impl TouchInterpreter {
    /// An interpreter with no examples (it guesses "no change" for every touch).
    pub fn new(n_sensors: usize, n_joints: usize, config: InterpreterConfig) -> Self {
        Self {
            n_sensors,
            n_joints,
            config,
            examples: Vec::new(),
            pushed: Vec::new(),
            by_pushed: Vec::new(),
            spread: Spread::of(&[], n_sensors, n_joints),
        }
    }

    /// An interpreter holding `examples` (each checked).
    pub fn with_examples(
        n_sensors: usize,
        n_joints: usize,
        config: InterpreterConfig,
        examples: Vec<Example>,
    ) -> Result<Self, TeachError> {
        for (i, e) in examples.iter().enumerate() {
            e.check(n_sensors, n_joints)
                .map_err(|err| TeachError::Corrupt(format!("example {i}: {err}")))?;
        }
        let mut me = Self::new(n_sensors, n_joints, config);
        me.pushed = examples.iter().map(|e| e.touch.pushed()).collect();
        for (i, p) in me.pushed.iter().enumerate() {
            index_example(&mut me.by_pushed, p, i);
        }
        me.examples = examples;
        me.spread = Spread::of(&me.examples, n_sensors, n_joints);
        Ok(me)
    }

    /// Add one example online (003 §2.1: when the user corrects a guess) and update the spread.
    pub fn add_example(&mut self, example: Example) -> Result<(), TeachError> {
        example.check(self.n_sensors, self.n_joints)?;
        let pushed = example.touch.pushed();
        index_example(&mut self.by_pushed, &pushed, self.examples.len());
        self.pushed.push(pushed);
        self.examples.push(example);
        self.spread = Spread::of(&self.examples, self.n_sensors, self.n_joints);
        Ok(())
    }

    pub fn examples(&self) -> &[Example] {
        &self.examples
    }

    pub fn config(&self) -> InterpreterConfig {
        self.config
    }

    /// The same examples under other options.
    pub fn with_config(&self, config: InterpreterConfig) -> Self {
        Self {
            config,
            ..self.clone()
        }
    }

    pub fn spread(&self) -> &Spread {
        &self.spread
    }

    pub fn n_sensors(&self) -> usize {
        self.n_sensors
    }

    pub fn n_joints(&self) -> usize {
        self.n_joints
    }

    /// Squared, spread-scaled distance between the contexts.
    fn context_d2(&self, a: &Context, b: &Context) -> f64 {
        let sp = &self.spread;
        let mut d2 = 0.0;
        for j in 0..self.n_joints {
            let x = (a.joints_rad[j] - b.joints_rad[j]) / sp.joints_rad[j];
            d2 += x * x;
        }
        for k in 0..3 {
            let o = (a.orientation_rad[k] - b.orientation_rad[k]) / sp.orientation_rad[k];
            let v = (a.cog_velocity_m_s[k] - b.cog_velocity_m_s[k]) / sp.cog_velocity_m_s[k];
            d2 += o * o + v * v;
        }
        d2
    }

    /// Guess the joint modification meant by `touch` in `context`.
    pub fn infer(&self, touch: &TouchVector, context: &Context) -> Result<Inference, TeachError> {
        if touch.len() != self.n_sensors {
            return Err(TeachError::Dimension {
                what: "touch vector".into(),
                expected: self.n_sensors,
                got: touch.len(),
            });
        }
        context.check(self.n_joints)?;
        let now = touch.pushed();
        let mut now_mask = vec![0u64; self.n_sensors.div_ceil(64)];
        for &s in &now {
            now_mask[s / 64] |= 1 << (s % 64);
        }
        let sp = &self.spread;
        // Σ over the pushed sensors of (T*[s]/σ_s)²; the part of d_i from sensors example i did
        // not push is this minus its own pushed sensors' terms.
        let touch_now_d2: f64 = now
            .iter()
            .map(|&s| (touch.get(s) / sp.touch_ms[s]).powi(2))
            .sum();
        let mut sum = vec![0.0; self.n_joints];
        let (mut norm, mut considered, mut evaluated) = (0.0, 0usize, 0usize);
        let mut visit = |i: usize| {
            let (ex, pushed) = (&self.examples[i], &self.pushed[i]);
            evaluated += 1;
            let ctx_d2 = self.context_d2(context, &ex.context);
            let (weight, beta) = match self.config.weighting {
                Weighting::AlphaBeta => {
                    let alpha: f64 = pushed
                        .iter()
                        .map(|&s| touch.get(s) / ex.touch.get(s))
                        .product();
                    let own: f64 = pushed
                        .iter()
                        .map(|&s| (touch.get(s) / sp.touch_ms[s]).powi(2))
                        .sum();
                    let d = ((touch_now_d2 - own).max(0.0) + ctx_d2).sqrt();
                    let beta = 1.0 / (1.0 + d);
                    (alpha * beta, beta)
                }
                Weighting::Distance => {
                    let mut t2 = 0.0;
                    for s in 0..self.n_sensors {
                        let x = (touch.get(s) - ex.touch.get(s)) / sp.touch_ms[s];
                        t2 += x * x;
                    }
                    let g = 1.0 / (1.0 + (t2 + ctx_d2).sqrt());
                    (g, g)
                }
            };
            if weight == 0.0 {
                return;
            }
            considered += 1;
            norm += beta;
            for (m, mi) in sum.iter_mut().zip(&ex.modification_rad) {
                *m += weight * mi;
            }
        };
        if self.config.subset_rule {
            // 003 eq. 2 once per distinct pushed set; the matching examples in their original
            // order, so that the sum is the same as without the rule.
            let mut matching: Vec<usize> = self
                .by_pushed
                .iter()
                .filter(|g| g.mask.iter().zip(&now_mask).all(|(m, n)| m & !n == 0))
                .flat_map(|g| g.examples.iter().copied())
                .collect();
            matching.sort_unstable();
            matching.into_iter().for_each(&mut visit);
        } else {
            (0..self.examples.len()).for_each(&mut visit);
        }
        if self.config.normalization == Normalization::SumBeta && norm > 0.0 {
            for m in &mut sum {
                *m /= norm;
            }
        }
        Ok(Inference {
            modification_rad: sum,
            considered,
            evaluated,
        })
    }
}
