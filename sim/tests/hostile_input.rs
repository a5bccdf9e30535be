//! Hostile input for the flight-log reader of `am estimate` and the
//! scenario reader of `am sim` (the JSON-lines reader of `am terms` is
//! tested with the command). Random bytes, truncations, huge and
//! non-finite numbers, CRLF line ends, a byte-order mark, a duplicated
//! column. The readers must answer every input with a value or an error
//! message and never panic (a panic fails the property); the harmless
//! variants (CRLF, BOM) must read exactly like the original.
//!
//! Fails on: an index past the end of a short record, an unwrap on a parse,
//! a float-to-integer cast of a huge value, a slice at a non-character
//! boundary, a reader that drops the first column's name after a BOM.
//!
//! Case counts are bounded (256 per property, under a second in all) so that the suite stays
//! within CI's time; proptest's shrinking names the smallest failing input.

use std::sync::OnceLock;

use estimator::planar4::Planar4;
use estimator::spatial4::Spatial4;
use estimator::GeneratedModel;
use estimator::{EstimatorSettings, Method};
use proptest::prelude::*;
use sim::scenario::{self, Source};

/// A short real log of `scenario` (0.05 s), as the simulator writes it.
fn log_of<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    name: &str,
) -> String {
    let mut source = Source::load(name).unwrap();
    source.text = source.text.replace("duration = 10.0", "duration = 0.05");
    let sc = scenario::check::<G, NQ, NV, NU, NF>(&source, source.parse().unwrap(), &Default::default()).unwrap();
    let run = sim::simulate::simulate_all(&sc).unwrap();
    let mut buf = Vec::new();
    sim::log::write_csv::<G, NQ, NV, NU, NF>(&run, &mut buf).unwrap();
    String::from_utf8(buf).unwrap()
}

fn planar_log() -> &'static str {
    static LOG: OnceLock<String> = OnceLock::new();
    LOG.get_or_init(|| log_of::<Planar4, 7, 7, 4, 2>("wall"))
}

fn spatial_log() -> &'static str {
    static LOG: OnceLock<String> = OnceLock::new();
    LOG.get_or_init(|| log_of::<Spatial4, 15, 14, 8, 3>("wall3d"))
}

type Replay<const NF: usize> = Result<flightlog::replay::Replayed<NF>, Vec<String>>;

fn replay_planar(bytes: &[u8], method: Method) -> Replay<2> {
    flightlog::replay::replay(estimator::Model::<Planar4, 7, 7, 4, 2>::with_defaults(), method, &settings(), bytes)
}

fn replay_spatial(bytes: &[u8], method: Method) -> Replay<3> {
    flightlog::replay::replay(estimator::Model::<Spatial4, 15, 14, 8, 3>::with_defaults(), method, &settings(), bytes)
}

fn settings<const NV: usize>() -> EstimatorSettings<NV> {
    EstimatorSettings::default()
}

/// The forces of a replay, for comparing two readings bit for bit (NaN
/// warm-up rows compare equal through `to_bits`).
fn forces<const NF: usize>(r: &Replay<NF>) -> Vec<[u64; NF]> {
    r.as_ref().unwrap().rows.iter().map(|row| std::array::from_fn(|i| row.force[i].to_bits())).collect()
}

/// Replaces field `field` of data line `line` (1-based past the header) by `value`.
fn with_field(log: &str, line: usize, field: usize, value: &str) -> String {
    let mut lines: Vec<String> = log.lines().map(str::to_string).collect();
    let line = 1 + line % (lines.len() - 1);
    let mut fields: Vec<&str> = lines[line].split(',').collect();
    let field = field % fields.len();
    fields[field] = value;
    lines[line] = fields.join(",");
    lines.join("\n") + "\n"
}

/// 400 nines: a number no f64 holds exactly, far beyond any state.
const LONG: &str = concat!(
    "9999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999",
    "9999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999",
    "9999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999",
    "9999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999",
);
const NASTY_NUMBERS: &[&str] =
    &["1e308", "1e309", "-1e309", "nan", "NaN", "inf", "-inf", "", " ", "0x10", "1,5", "1e-400", "\"1\"", LONG];

fn method() -> impl Strategy<Value = Method> {
    prop::sample::select(Method::ALL.to_vec())
}

proptest! {
    // A fixed seed, so that CI runs the same cases every time (eight runs
    // with random seeds passed before it was fixed); no regression files in
    // the source tree: a failure prints its minimal input.
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed),
        ..ProptestConfig::default()
    })]

    #[test]
    fn the_log_reader_survives_random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..2048), m in method()) {
        let _ = replay_planar(&bytes, m);
        let _ = replay_spatial(&bytes, m);
    }

    #[test]
    fn the_log_reader_survives_random_text_under_a_valid_header(
        body in "[-0-9.,eEnaNif \\r\\n]{0,600}",
        m in method(),
    ) {
        for log in [planar_log(), spatial_log()] {
            let header = log.lines().next().unwrap();
            let text = format!("{header}\n{body}");
            let _ = replay_planar(text.as_bytes(), m);
            let _ = replay_spatial(text.as_bytes(), m);
        }
    }

    #[test]
    fn a_truncated_log_is_read_or_rejected(cut in 0usize..100_000, m in method()) {
        for log in [planar_log(), spatial_log()] {
            let cut = cut % (log.len() + 1);
            let r2 = replay_planar(&log.as_bytes()[..cut], m);
            let r3 = replay_spatial(&log.as_bytes()[..cut], m);
            // A log cut inside a row loses that row, never adds one.
            let rows = log[..cut].lines().count();
            if let Ok(r) = &r2 { prop_assert!(r.rows.len() < rows.max(1)); }
            if let Ok(r) = &r3 { prop_assert!(r.rows.len() < rows.max(1)); }
        }
    }

    #[test]
    fn a_huge_or_malformed_number_is_an_error_naming_its_line(
        line in 0usize..1000,
        field in 0usize..1000,
        value in prop::sample::select(NASTY_NUMBERS.to_vec()),
        m in method(),
    ) {
        let text = with_field(planar_log(), line, field, value);
        match replay_planar(text.as_bytes(), m) {
            // Some columns are read only by some methods, and a huge but
            // finite value may be a valid (if absurd) state.
            Ok(_) => {}
            Err(problems) => {
                prop_assert!(!problems.is_empty());
                let located = |p: &String| {
                    p.contains("line") || p.contains("column") || p.contains("header") || p.starts_with("stopped after")
                };
                prop_assert!(problems.iter().all(located), "{problems:?}");
            }
        }
        let text = with_field(spatial_log(), line, field, value);
        let _ = replay_spatial(text.as_bytes(), m);
    }

    #[test]
    fn crlf_line_ends_and_a_byte_order_mark_read_like_the_original(m in method()) {
        for (log, spatial) in [(planar_log(), false), (spatial_log(), true)] {
            let crlf = log.replace('\n', "\r\n");
            let bom = format!("\u{feff}{log}");
            if spatial {
                let original = forces(&replay_spatial(log.as_bytes(), m));
                prop_assert_eq!(&forces(&replay_spatial(crlf.as_bytes(), m)), &original);
                prop_assert_eq!(&forces(&replay_spatial(bom.as_bytes(), m)), &original);
            } else {
                let original = forces(&replay_planar(log.as_bytes(), m));
                prop_assert_eq!(&forces(&replay_planar(crlf.as_bytes(), m)), &original);
                prop_assert_eq!(&forces(&replay_planar(bom.as_bytes(), m)), &original);
            }
        }
    }

    #[test]
    fn a_duplicated_column_is_rejected_by_name(column in 0usize..1000, m in method()) {
        let log = planar_log();
        let header: Vec<&str> = log.lines().next().unwrap().split(',').collect();
        let name = header[column % header.len()];
        let text = log.replacen('\n', &format!(",{name}\n"), 1);
        let text: String = text.lines().enumerate().map(|(i, l)| if i == 0 { l.to_string() } else { format!("{l},0") })
            .collect::<Vec<_>>().join("\n");
        match replay_planar(text.as_bytes(), m) {
            Ok(_) => prop_assert!(false, "duplicate column {name} accepted"),
            Err(problems) => prop_assert!(problems.iter().any(|p| p.contains(name) && p.contains("appears twice")), "{problems:?}"),
        }
    }

    #[test]
    fn the_scenario_reader_survives_truncation_and_bad_numbers(
        cut in 0usize..10_000,
        target in 0usize..1000,
        value in prop::sample::select(NASTY_NUMBERS.to_vec()),
    ) {
        for name in ["wall", "wall3d"] {
            let text = Source::load(name).unwrap().text;
            let mut cut = cut % (text.len() + 1);
            while !text.is_char_boundary(cut) { cut -= 1; }
            // Replace the target-th number of the file.
            let numbers: Vec<(usize, usize)> = number_spans(&text);
            let (a, b) = numbers[target % numbers.len()];
            let mutated = format!("{}{}{}", &text[..a], value, &text[b..]);
            for candidate in [&text[..cut], mutated.as_str()] {
                let source = Source { name: "fuzz".into(), origin: "fuzz.toml".into(), text: candidate.to_string() };
                let parsed = source.parse();
                if let Ok(file) = parsed {
                    let checked = if name == "wall" {
                        scenario::check::<Planar4, 7, 7, 4, 2>(&source, file, &Default::default()).map(|_| ())
                    } else {
                        scenario::check::<Spatial4, 15, 14, 8, 3>(&source, file, &Default::default()).map(|_| ())
                    };
                    if let Err(e) = checked { prop_assert!(e.starts_with("fuzz.toml"), "{e}"); }
                } else if let Err(e) = parsed {
                    prop_assert!(e.starts_with("fuzz.toml"), "{e}");
                }
            }
        }
    }
}

/// Byte spans of the numbers in a TOML text (digits, sign, point, exponent).
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() && (i == 0 || !bytes[i - 1].is_ascii_alphabetic()) {
            let start = if i > 0 && bytes[i - 1] == b'-' { i - 1 } else { i };
            let mut end = i;
            while end < bytes.len() && (bytes[end].is_ascii_digit() || b".eE+-".contains(&bytes[end])) {
                end += 1;
            }
            spans.push((start, end));
            i = end;
        } else {
            i += 1;
        }
    }
    spans
}
