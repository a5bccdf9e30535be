//! Hostile input for the JSON-lines reader of `am terms`: garbage lines,
//! huge and non-finite states. Every non-blank line gets exactly one
//! answer (a result or an error), nothing panics, and a state the model
//! cannot evaluate is counted as failed.
//!
//! Fails on: an unwrap on a parse, a line skipped or answered twice, a
//! non-finite state evaluated as if it were valid.

use am_cli::commands::terms;
use estimator::spatial4::Spatial4;
use proptest::prelude::*;

proptest! {
    // Fixed seed, no regression files in the source tree: a failure
    // prints its minimal input.
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed),
        ..ProptestConfig::default()
    })]

    #[test]
    fn am_terms_answers_every_line_of_garbage(lines in prop::collection::vec("[ -~]{0,80}", 0..20)) {
        let input = lines.join("\n");
        let (mut out, mut err) = (Vec::new(), Vec::new());
        let failed = terms::run::<Spatial4, 15, 14, 8, 3>(input.as_bytes(), &mut out, &mut err).unwrap();
        let answered = String::from_utf8(out).unwrap().lines().count();
        let non_blank = input.lines().filter(|l| !l.trim().is_empty()).count();
        prop_assert_eq!(answered, non_blank);
        prop_assert!(failed <= non_blank);
    }

    #[test]
    fn am_terms_rejects_huge_and_non_finite_states(value in prop::sample::select(vec!["1e309", "-1e309", "1e308", "NaN", "null", "\"1\""]), at in 0usize..15) {
        let mut q = vec!["0".to_string(); 15];
        q[3] = "1".into();
        q[at] = value.to_string();
        let line = format!("{{\"q\": [{}], \"v\": [{}]}}", q.join(","), vec!["0"; 14].join(","));
        let (mut out, mut err) = (Vec::new(), Vec::new());
        let failed = terms::run::<Spatial4, 15, 14, 8, 3>(line.as_bytes(), &mut out, &mut err).unwrap();
        let out = String::from_utf8(out).unwrap();
        prop_assert_eq!(out.lines().count(), 1);
        if value != "1e308" || at == 3 {
            // Not a number, not finite, or a quaternion far from unit.
            prop_assert_eq!(failed, 1, "{}", out);
        }
    }
}
