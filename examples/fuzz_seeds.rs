//! Writes seed inputs for the fuzz targets that read transport messages
//! (`message`, `sealed_message`) into `fuzz/corpus/<target>/`: one of each
//! kind of message, as the transports carry them. `scripts/fuzz.sh` runs
//! it (`cargo run --release --example fuzz_seeds`) before a campaign; it
//! lives here, not in `fuzz/`, so it builds with the project's stable
//! toolchain and target directory.

use std::path::Path;

use fuzzy_irl::config::Config;
use fuzzy_irl::coverage::CoverageMask;
use fuzzy_irl::fitness::EvaluatorKind;
use fuzzy_irl::irl::remote::learn_workload;
use fuzzy_irl::irl::rounds::RoundStart;
use fuzzy_irl::transport::messages::{CoordMsg, Migration, Payload, StartMsg, WorkerMsg, encode};

fn write(dir: &Path, name: &str, bytes: &[u8]) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join(name), bytes)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    let config = Config::embedded_default()?;
    let workload = learn_workload(&config, EvaluatorKind::Grid, None)?;
    let start = RoundStart {
        round: 3,
        covered: CoverageMask::new(64),
    };
    let coord = [
        CoordMsg::Prepare {
            workload: workload.clone(),
            secret: 7,
            tables_file: Some("/dev/shm/fuzzy-irl-run.tables".into()),
            // The head of a tables file (its magic), as a remote worker
            // receives the whole of one.
            tables: Some(b"FZIRLTB1".to_vec()),
        },
        CoordMsg::Start(Box::new(StartMsg {
            round: 3,
            workload: workload.digest(),
            start: Payload(encode(&start)?),
            workers: vec![0, 1],
            secret: 7,
        })),
        CoordMsg::Stop,
        CoordMsg::Welcome {
            nonce: 11,
            index: 1,
            workers: 2,
            secret: 7,
        },
    ];
    let worker = [
        WorkerMsg::Ready {
            worker: 1,
            threads: 2,
        },
        WorkerMsg::Hello {
            pid: 4242,
            nonce: 11,
            protocol: fuzzy_irl::transport::messages::PROTOCOL,
        },
    ];
    let migration = Migration {
        round: 3,
        generation: 10,
        from: 0,
        to: 1,
        tag: 99,
        genomes: vec![vec![1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]; 2],
    };
    let mut messages = Vec::new();
    for m in &coord {
        messages.push([vec![0u8], encode(m)?].concat());
    }
    for m in &worker {
        messages.push([vec![1u8], encode(m)?].concat());
    }
    messages.push([vec![2u8], encode(&migration)?].concat());
    for (i, m) in messages.iter().enumerate() {
        write(&root.join("message"), &format!("seed-{i}"), m)?;
        // For `sealed_message`: odd first bytes seal the rest.
        let mut sealed = m.clone();
        sealed[0] = 1 + 2 * i as u8;
        write(&root.join("sealed_message"), &format!("seed-{i}"), &sealed)?;
    }
    Ok(())
}
