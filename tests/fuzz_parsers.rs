//! Fuzzing of every parser and file entry point (`brume::stress::fuzz`): a fixed case budget
//! from a fixed seed, so the run is the same every time; every case must end in success or a
//! clear error. The allocation bound is the memory budget, lowered here to 256 MiB so a
//! forged size that slipped past a check would fail loudly instead of swapping.
//!
//! Raw-byte strategies (proptest) complement the harness' structured mutations: arbitrary
//! bytes after each format's magic, so the header parsers see every byte value.

use brume::stress::fuzz::{self, Target};
use proptest::prelude::*;

fn lower_budget() {
    // read once per process, before the first check; every test of this binary sets the same
    std::env::set_var("BRUME_MEMORY_LIMIT", "256M");
}

#[test]
fn fuzz_every_parser_without_a_crash() {
    lower_budget();
    let cases: u64 = std::env::var("BRUME_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(6000);
    let r = fuzz::run(cases, 0x0b5e_55ed).unwrap();
    println!("{r}");
    assert!(r.failures.is_empty(), "{r}");
    assert_eq!(r.cases(), cases);
    // every target is reached and its mutations are refused at least once (the cases reach the
    // parsers' checks, not only the happy path); at least one mutation somewhere is accepted
    for (t, ok, refused) in &r.per_target {
        assert!(refused + ok > 0, "{t} never ran");
        assert!(*refused > 0, "{t}: no mutation was refused");
    }
    assert!(r.ok > 0);
}

/// A long campaign: `BRUME_FUZZ_CASES=1000000 cargo test --release --test fuzz_parsers --
/// --ignored`.
#[test]
#[ignore]
fn fuzz_long_campaign() {
    lower_budget();
    let cases = std::env::var("BRUME_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200_000);
    let seed = std::env::var("BRUME_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let r = fuzz::run(cases, seed).unwrap();
    println!("{r}");
    assert!(r.failures.is_empty(), "{r}");
}

/// Runs `input` on `target` and requires success or a clear error (a panic fails the test).
fn no_crash(target: Target, input: &[u8]) -> Result<(), TestCaseError> {
    match fuzz::replay(target, input) {
        Ok(()) => Ok(()),
        Err(e) => {
            prop_assert!(!e.to_string().trim().is_empty());
            Ok(())
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn npy_headers_of_any_bytes(tail in proptest::collection::vec(any::<u8>(), 0..200)) {
        lower_budget();
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend_from_slice(&tail);
        no_crash(Target::Npy, &b)?;
    }

    #[test]
    fn npy_dict_headers_of_any_text(dict in "\\{'descr': '[<>|]?[a-zA-Z0-9]{1,3}', 'fortran_order': (True|False|1|0), 'shape': \\(([0-9]{1,20}, ?){0,9}\\), \\}", pad in 0usize..8, body in proptest::collection::vec(any::<u8>(), 0..64)) {
        lower_budget();
        let mut h = dict;
        h.push_str(&" ".repeat(pad));
        h.push('\n');
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend_from_slice(&(h.len() as u16).to_le_bytes());
        b.extend_from_slice(h.as_bytes());
        b.extend_from_slice(&body);
        no_crash(Target::Npy, &b)?;
    }

    #[test]
    fn png_of_any_bytes(tail in proptest::collection::vec(any::<u8>(), 0..200)) {
        lower_budget();
        let mut b = b"\x89PNG\r\n\x1a\n".to_vec();
        b.extend_from_slice(&tail);
        no_crash(Target::Png, &b)?;
    }

    #[test]
    fn exr_of_any_bytes(tail in proptest::collection::vec(any::<u8>(), 0..300)) {
        lower_budget();
        let mut b = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
        b.extend_from_slice(&tail);
        no_crash(Target::Exr, &b)?;
    }

    #[test]
    fn scene_toml_of_any_text(text in "[\\[\\]a-z_=0-9., \"\\-\\n]{0,300}") {
        lower_budget();
        no_crash(Target::FogScene, text.as_bytes())?;
        no_crash(Target::SmokeScene, text.as_bytes())?;
    }

    #[test]
    fn obj_of_any_text(text in "([vf] [0-9\\-/. e]{0,30}\\n){0,12}") {
        lower_budget();
        no_crash(Target::Obj, text.as_bytes())?;
    }
}
