//! The touch interpreter (004 §II-A, 003 §2.2): the worked example of 004 Fig. 2, the subset rule,
//! spread scaling, the ridge baseline, and the example set as a file.

use control::teach::{
    Context, Example, ExampleSet, InterpreterConfig, Normalization, Ridge, TeachError,
    TouchInterpreter, TouchVector, Weighting, ridge::RIDGE_ALPHA,
};
use proptest::prelude::*;

const SENSORS: usize = 6;
const JOINTS: usize = 3;

fn touch(pairs: &[(usize, f64)]) -> TouchVector {
    let mut t = TouchVector::zeros(SENSORS);
    for &(s, ms) in pairs {
        t.set(s, ms).unwrap();
    }
    t
}

fn example(pairs: &[(usize, f64)], joints: [f64; JOINTS], m: [f64; JOINTS]) -> Example {
    Example {
        touch: touch(pairs),
        context: Context::posture(joints.to_vec()),
        modification_rad: m.to_vec(),
        label: String::new(),
    }
}

/// 004 Fig. 2: one example, sensor pushed 300 ms → joint turns 40°.
fn fig2(config: InterpreterConfig) -> TouchInterpreter {
    let ex = example(&[(0, 300.0)], [0.0; JOINTS], [40f64.to_radians(), 0.0, 0.0]);
    TouchInterpreter::with_examples(SENSORS, JOINTS, config, vec![ex]).unwrap()
}

fn answer_deg(i: &TouchInterpreter, ms: f64) -> f64 {
    i.infer(&touch(&[(0, ms)]), &Context::posture(vec![0.0; JOINTS]))
        .unwrap()
        .modification_rad[0]
        .to_degrees()
}

#[test]
fn worked_example_alpha_beta_is_monotone_in_push_time() {
    for normalization in [Normalization::None, Normalization::SumBeta] {
        let i = fig2(InterpreterConfig {
            normalization,
            ..InterpreterConfig::default()
        });
        let answers: Vec<f64> = [100.0, 200.0, 300.0, 400.0, 500.0]
            .iter()
            .map(|&ms| answer_deg(&i, ms))
            .collect();
        assert!(answers.windows(2).all(|w| w[1] > w[0]), "{answers:?}");
        // 004 Fig. 2 "intuitively expected": 100 → ~10°, 200 → ~27°, 300 → 40°, 400 → ~53°.
        for (got, want) in answers.iter().zip([13.33, 26.67, 40.0, 53.33, 66.67]) {
            assert!((got - want).abs() < 0.01, "{answers:?}");
        }
    }
}

#[test]
fn worked_example_plain_distance_weighting_is_symmetric() {
    let i = fig2(InterpreterConfig {
        weighting: Weighting::Distance,
        normalization: Normalization::None,
        subset_rule: true,
    });
    let (a200, a300, a400) = (
        answer_deg(&i, 200.0),
        answer_deg(&i, 300.0),
        answer_deg(&i, 400.0),
    );
    assert!(
        (a200 - a400).abs() < 1e-9,
        "200 ms → {a200}°, 400 ms → {a400}°"
    );
    assert!(a400 < a300, "a longer push gives less: {a400} < {a300}");
}

#[test]
fn no_examples_means_no_change_and_unrelated_sensors_do_not_move_the_robot() {
    let empty = TouchInterpreter::new(SENSORS, JOINTS, InterpreterConfig::default());
    let ctx = Context::posture(vec![0.0; JOINTS]);
    assert_eq!(
        empty
            .infer(&touch(&[(1, 200.0)]), &ctx)
            .unwrap()
            .modification_rad,
        vec![0.0; JOINTS]
    );
    // 003 §2.2: examples about a leg must not move the leg when the arm is pushed.
    let leg = fig2(InterpreterConfig::default());
    let arm = leg.infer(&touch(&[(3, 200.0)]), &ctx).unwrap();
    assert_eq!(arm.modification_rad, vec![0.0; JOINTS]);
    assert_eq!(arm.evaluated, 0);
}

#[test]
fn context_decides_between_examples_with_the_same_touch() {
    // Standing vs squatting (003 Fig. 3): same touch, different meaning by posture.
    let standing = example(&[(2, 300.0)], [0.0, 0.0, 0.0], [0.5, 0.0, 0.0]);
    let squatting = example(&[(2, 300.0)], [0.0, 1.5, 0.0], [0.0, 0.5, 0.0]);
    let i = TouchInterpreter::with_examples(
        SENSORS,
        JOINTS,
        InterpreterConfig::default(),
        vec![standing, squatting],
    )
    .unwrap();
    let near_stand = i
        .infer(
            &touch(&[(2, 300.0)]),
            &Context::posture(vec![0.0, 0.1, 0.0]),
        )
        .unwrap();
    let near_squat = i
        .infer(
            &touch(&[(2, 300.0)]),
            &Context::posture(vec![0.0, 1.4, 0.0]),
        )
        .unwrap();
    assert!(near_stand.modification_rad[0] > near_stand.modification_rad[1]);
    assert!(near_squat.modification_rad[1] > near_squat.modification_rad[0]);
}

#[test]
fn spread_scales_components_by_their_standard_deviation() {
    let a = example(&[(0, 100.0)], [0.0, 0.0, 0.0], [0.0; JOINTS]);
    let b = example(&[(0, 300.0)], [0.0, 2.0, 0.0], [0.0; JOINTS]);
    let i =
        TouchInterpreter::with_examples(SENSORS, JOINTS, InterpreterConfig::default(), vec![a, b])
            .unwrap();
    let sp = i.spread();
    assert!((sp.touch_ms[0] - 100.0).abs() < 1e-9, "{:?}", sp.touch_ms);
    assert!((sp.joints_rad[1] - 1.0).abs() < 1e-9);
    // A component that never varies falls back to its unit spread.
    assert_eq!(
        sp.joints_rad[0],
        control::teach::interpreter::FALLBACK_SPREAD_RAD
    );
}

fn arb_example() -> impl Strategy<Value = Example> {
    (
        prop::collection::vec(prop_oneof![Just(0.0), 10.0..800.0f64], SENSORS),
        prop::collection::vec(-1.5..1.5f64, JOINTS),
        prop::collection::vec(-1.0..1.0f64, JOINTS),
        0usize..SENSORS,
    )
        .prop_map(|(mut t, q, m, forced)| {
            if t.iter().all(|v| *v == 0.0) {
                t[forced] = 200.0;
            }
            Example {
                touch: TouchVector::new(t).unwrap(),
                context: Context::posture(q),
                modification_rad: m,
                label: String::new(),
            }
        })
}

proptest! {
    /// Subset rule (003 eq. 2): an example that pushed a sensor not pushed now never contributes —
    /// adding any number of such examples leaves the answer unchanged, and without the rule the
    /// α·β answer is the same too (α = 0 for them); the rule only saves work.
    #[test]
    fn examples_with_a_sensor_not_pushed_now_never_contribute(
        base in prop::collection::vec(arb_example(), 1..8),
        extra in prop::collection::vec(arb_example(), 1..8),
        query in arb_example(),
    ) {
        let now = query.touch.pushed();
        let inside: Vec<Example> = base.into_iter().filter(|e| e.touch.pushed().iter().all(|s| now.contains(s))).collect();
        let outside: Vec<Example> = extra.into_iter().filter(|e| e.touch.pushed().iter().any(|s| !now.contains(s))).collect();
        prop_assume!(!outside.is_empty());
        // Spread is a property of the whole set; compare with the same spread by scaling inputs only
        // through the examples that count: use unit spreads by giving every set the same spread source.
        let all: Vec<Example> = inside.iter().chain(&outside).cloned().collect();
        let cfg = InterpreterConfig::default();
        let with_rule = TouchInterpreter::with_examples(SENSORS, JOINTS, cfg, all.clone()).unwrap();
        let without = with_rule.with_config(InterpreterConfig { subset_rule: false, ..cfg });
        let a = with_rule.infer(&query.touch, &query.context).unwrap();
        let b = without.infer(&query.touch, &query.context).unwrap();
        prop_assert!(a.considered <= inside.len());
        prop_assert_eq!(a.evaluated, inside.len());
        prop_assert_eq!(b.evaluated, all.len());
        for (x, y) in a.modification_rad.iter().zip(&b.modification_rad) {
            prop_assert!((x - y).abs() < 1e-9);
        }
        // Changing what the outside examples mean changes nothing.
        let flipped: Vec<Example> = inside.iter().cloned().chain(outside.iter().map(|e| Example {
            modification_rad: e.modification_rad.iter().map(|m| m * -7.0 + 3.0).collect(), ..e.clone()
        })).collect();
        let c = TouchInterpreter::with_examples(SENSORS, JOINTS, cfg, flipped).unwrap()
            .infer(&query.touch, &query.context).unwrap();
        for (x, y) in a.modification_rad.iter().zip(&c.modification_rad) {
            prop_assert!((x - y).abs() < 1e-9);
        }
    }

    /// α grows linearly with push time on a pushed sensor (004 eq. 5): a longer push never gives a
    /// smaller answer along an example's own direction when only that sensor is pushed.
    #[test]
    fn longer_push_never_gives_less(ms in 10.0..800.0f64, more in 1.0..400.0f64) {
        let i = fig2(InterpreterConfig::default());
        prop_assert!(answer_deg(&i, ms + more) > answer_deg(&i, ms));
    }
}

#[test]
fn ridge_fits_a_linear_mapping_and_predicts_it() {
    // M = 0.001 rad/ms × T[0] on joint 0: ridge with α = 0.1 recovers it closely.
    let examples: Vec<Example> = (1..=8)
        .map(|k| {
            example(
                &[(0, 50.0 * k as f64)],
                [0.1 * k as f64, 0.0, 0.0],
                [0.05 * k as f64, 0.0, 0.0],
            )
        })
        .collect();
    let r = Ridge::fit(&examples, RIDGE_ALPHA).unwrap();
    let p = r
        .predict(
            &touch(&[(0, 250.0)]),
            &Context::posture(vec![0.5, 0.0, 0.0]),
        )
        .unwrap();
    assert!((p[0] - 0.25).abs() < 0.02, "{p:?}");
    assert!(Ridge::fit(&[], RIDGE_ALPHA).is_err());
    assert!(Ridge::fit(&examples, 0.0).is_err());
}

fn names(prefix: &str, n: usize) -> Vec<String> {
    (0..n).map(|i| format!("{prefix}{i}")).collect()
}

#[test]
fn example_set_round_trips_and_corrupt_files_are_clear_errors() {
    let mut set = ExampleSet::empty("toy", names("s", SENSORS), names("j", JOINTS));
    set.examples
        .push(example(&[(1, 120.0)], [0.1, 0.2, 0.3], [0.0, 0.1, 0.0]));
    let text = set.to_json();
    assert_eq!(ExampleSet::from_json(&text).unwrap(), set);

    let cut = &text[..text.len() / 2];
    let e = ExampleSet::from_json(cut).unwrap_err();
    assert!(matches!(e, TeachError::Corrupt(_)), "{e}");
    assert!(e.to_string().contains("line"), "{e}");

    let mut wrong = set.clone();
    wrong.examples[0].modification_rad.pop();
    let e = ExampleSet::from_json(&wrong.to_json()).unwrap_err();
    assert!(
        e.to_string().contains("example 0") && e.to_string().contains("joint modification"),
        "{e}"
    );

    let negative = text.replacen("120.0", "-120.0", 1);
    let e = ExampleSet::from_json(&negative).unwrap_err();
    assert!(e.to_string().contains("push duration"), "{e}");

    let e =
        ExampleSet::from_json(&text.replacen("\"version\": 1", "\"version\": 9", 1)).unwrap_err();
    assert!(e.to_string().contains("version 9"), "{e}");
    assert!(!e.to_string().contains('\n'));
}

#[test]
fn unknown_sensor_and_bad_dimensions_are_errors() {
    let e = TouchVector::from_named(&names("s", 3), &[("nose".into(), 100.0)]).unwrap_err();
    assert_eq!(e.to_string(), "touch on sensor `nose` that does not exist");
    let i = TouchInterpreter::new(SENSORS, JOINTS, InterpreterConfig::default());
    assert!(
        i.infer(&TouchVector::zeros(2), &Context::posture(vec![0.0; JOINTS]))
            .is_err()
    );
    assert!(
        i.infer(&touch(&[(0, 1.0)]), &Context::posture(vec![0.0; 2]))
            .is_err()
    );
    assert!(TouchVector::new(vec![f64::NAN]).is_err());
}
