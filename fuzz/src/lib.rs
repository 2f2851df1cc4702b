//! The property each fuzz target checks, one function per decoder of
//! outside data. A function returns normally for any input, whether the
//! decoder accepts it or refuses it with an error; it panics (and the
//! fuzzer reports a crash) when a decoder panics or a property fails.
//!
//! The same file is compiled twice: as this crate's library, for the
//! libFuzzer targets in `fuzz_targets/` (nightly, `scripts/fuzz.sh`), and
//! as a module of `tests/fuzz_corpus.rs`, which replays every committed
//! corpus and regression input on stable in the ordinary test run.

use fuzzy_irl::config::Config;
use fuzzy_irl::export::rows::read_rows;
use fuzzy_irl::irl::checkpoint::Checkpoint;
use fuzzy_irl::refine::RefineCheckpoint;
use fuzzy_irl::rules_file::RulesFile;
use fuzzy_irl::sim::Environment;
use fuzzy_irl::sim::episode::run_episode;
use fuzzy_irl::study::{StudyFile, StudySpec};
use fuzzy_irl::transport::messages::{CoordMsg, Migration, WorkerMsg, decode, encode};

/// A property check over one input.
pub type Check = fn(&[u8]);

/// Every target: its name (the folder of its corpus) and its check.
pub fn targets() -> Vec<(&'static str, Check)> {
    #[cfg_attr(not(feature = "zenoh"), allow(unused_mut))]
    let mut all: Vec<(&'static str, Check)> = vec![
        ("config_toml", config_toml),
        ("study_toml", study_toml),
        ("environment_toml", environment_toml),
        ("rules_json", rules_json),
        ("checkpoint_bin", checkpoint_bin),
        ("refine_checkpoint_bin", refine_checkpoint_bin),
        ("study_json", study_json),
        ("eval_rows", eval_rows),
        ("message", message),
    ];
    #[cfg(feature = "zenoh")]
    all.push(("sealed_message", sealed_message));
    all
}

/// The body radius the shipped configuration gives the robot, m.
const BODY_RADIUS_M: f64 = 0.265;

fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// A learner configuration that parses is valid, and it writes back to
/// TOML that parses to the same configuration.
pub fn config_toml(data: &[u8]) {
    toml_round_trip(data, Config::from_toml_str);
}

/// A study file that parses is valid, and reads back through TOML.
pub fn study_toml(data: &[u8]) {
    toml_round_trip(data, StudySpec::from_toml_str);
}

/// A map that parses is valid, reads back through TOML, has a route or a
/// reason why not (never a panic), and the robot can be driven in it (the
/// baseline, for at most 5 simulated seconds, judged against the route).
pub fn environment_toml(data: &[u8]) {
    let Some(mut env) =
        toml_round_trip(data, |t, f| Environment::from_toml_str(t, f, BODY_RADIUS_M))
    else {
        return;
    };
    let config = Config::embedded_default().expect("the embedded config is valid");
    env.max_time_s = env.max_time_s.min(5.0);
    let mut baseline = config.baseline();
    let route = fuzzy_irl::maps::route_of(&env, &config.simulator).ok();
    let setup = config.batch_setup().run_setup(&env, route.as_ref());
    let ep = run_episode(setup, &mut baseline, 0, 1);
    assert!(
        ep.metrics.time_s <= 5.0 + 1.0,
        "a run outlived its time limit"
    );
}

/// If `parse` accepts `data`, what it gives writes as TOML that parses to
/// the same value; that value.
fn toml_round_trip<T, E>(data: &[u8], parse: fn(&str, &str) -> Result<T, E>) -> Option<T>
where
    T: serde::Serialize + PartialEq + std::fmt::Debug,
{
    let v = parse(text(data)?, "fuzz.toml").ok()?;
    let again = toml::to_string(&v).expect("a parsed file writes as TOML");
    let Ok(back) = parse(&again, "again.toml") else {
        panic!("its TOML does not read back: {again}");
    };
    assert_eq!(back, v, "a file changed through TOML");
    Some(v)
}

/// A rules file that parses is valid, and reads back through JSON.
pub fn rules_json(data: &[u8]) {
    json_round_trip(data, RulesFile::from_json_str);
}

/// A study.json that parses reads back through JSON.
pub fn study_json(data: &[u8]) {
    json_round_trip(data, StudyFile::from_json_str);
}

/// If `parse` accepts `data`, what it gives writes as JSON that parses
/// and writes again to the same text.
fn json_round_trip<T: serde::Serialize, E>(data: &[u8], parse: fn(&str, &str) -> Result<T, E>) {
    let Some(t) = text(data) else { return };
    if let Ok(v) = parse(t, "fuzz.json") {
        let again = serde_json::to_string(&v).expect("a parsed file writes as JSON");
        let Ok(back) = parse(&again, "again.json") else {
            panic!("its JSON does not read back: {again}");
        };
        assert_eq!(
            serde_json::to_string(&back).expect("writes"),
            again,
            "a file changed through JSON"
        );
    }
}

/// A learning checkpoint that decodes re-encodes to bytes that decode to
/// the same checkpoint (bincode reads some numbers in more than one form,
/// so the first bytes need not come back).
pub fn checkpoint_bin(data: &[u8]) {
    bincode_round_trip(data, Checkpoint::from_bytes);
}

/// The same for a refinement checkpoint.
pub fn refine_checkpoint_bin(data: &[u8]) {
    bincode_round_trip(data, RefineCheckpoint::from_bytes);
}

/// If `decode` accepts `data`, what it gives encodes to bytes that decode
/// and encode again to the same bytes.
fn bincode_round_trip<T: serde::Serialize, E>(
    data: &[u8],
    decode: fn(&[u8], &str) -> Result<T, E>,
) {
    if let Ok(v) = decode(data, "fuzz.bin") {
        let encode = |v: &T| {
            bincode::serde::encode_to_vec(v, bincode::config::standard()).expect("it encodes")
        };
        let bytes = encode(&v);
        let Ok(back) = decode(&bytes, "again.bin") else {
            panic!("its bytes do not decode");
        };
        assert_eq!(encode(&back), bytes, "a checkpoint changed through bincode");
    }
}

/// `eval`'s CSV rows: every row read has one value per input.
pub fn eval_rows(data: &[u8]) {
    let Some(t) = text(data) else { return };
    let config = Config::embedded_default().expect("the embedded config is valid");
    let inputs = config.inputs();
    if let Ok(rows) = read_rows(t, &inputs, "fuzz.csv") {
        assert!(rows.iter().all(|r| r.len() == inputs.len()));
    }
}

/// The messages of every channel (both transports carry these bytes): a
/// message that decodes re-encodes to exactly its bytes. The first byte
/// picks the type: coordinator, worker or migration.
pub fn message(data: &[u8]) {
    let Some((&kind, bytes)) = data.split_first() else {
        return;
    };
    match kind % 3 {
        0 => round_trip::<CoordMsg>(bytes),
        1 => round_trip::<WorkerMsg>(bytes),
        _ => round_trip::<Migration>(bytes),
    }
}

fn round_trip<T>(bytes: &[u8])
where
    T: serde::Serialize + for<'de> serde::Deserialize<'de>,
{
    if let Ok(m) = decode::<T>(bytes) {
        assert_eq!(encode(&m).expect("a message encodes"), bytes);
    }
}

#[cfg(feature = "zenoh")]
/// Zenoh's sealed messages. Bytes no one sealed never open; a message
/// sealed under the run's key opens once, and with any one byte changed
/// not at all. The first byte picks the case.
pub fn sealed_message(data: &[u8]) {
    use fuzzy_irl::transport::auth::{RunKey, Seal};
    let Some((&kind, rest)) = data.split_first() else {
        return;
    };
    let key = || RunKey::from_hex(&"5a".repeat(32)).expect("a 32-byte hex key");
    let receiver = Seal::new(key(), "fuzz").expect("a seal");
    if kind % 2 == 0 {
        assert!(
            receiver.open("coord", rest).is_err(),
            "bytes no one sealed opened"
        );
        return;
    }
    let sender = Seal::new(key(), "fuzz").expect("a seal");
    let sealed = sender.seal("coord", rest);
    let mut forged = sealed.clone();
    let at = usize::from(kind) * 7 % forged.len();
    forged[at] ^= 1 + kind / 2 % 255;
    assert!(
        receiver.open("coord", &forged).is_err(),
        "a changed seal opened"
    );
    assert_eq!(receiver.open("coord", &sealed).ok(), Some(rest));
    assert!(receiver.open("coord", &sealed).is_err(), "a replay opened");
    assert!(
        receiver.open("result", &sealed).is_err(),
        "a seal opened on another channel"
    );
}
