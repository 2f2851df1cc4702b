//! The worker's side of the iceoryx2 transport: join the run, build the
//! score tables, run the islands of each round, exchange migrants with the
//! other workers, and exit when told or when the coordinator is gone.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use super::IpcError;
use super::channel::{Services, node, peers};
use super::cleanup::worker_node_name;
use crate::config::Config;
use crate::fitness::{Evaluator, EvaluatorKind};
use crate::ga::archipelago::{Emigrants, IslandResult, RoundSpec, run_islands};
use crate::transport::messages::{CoordMsg, Migration, ResultMsg, StartMsg, WorkerMsg};

/// Watches whether the run's coordinator process is alive, through
/// iceoryx2's node monitoring (a killed process's node reads as dead).
#[derive(Debug)]
struct CoordinatorWatch {
    name: String,
    last_alive: Instant,
    last_check: Instant,
    orphan_timeout: Duration,
}

impl CoordinatorWatch {
    fn new(run_id: &str, orphan_timeout: Duration) -> Self {
        Self {
            name: format!("fuzzy-irl-coordinator-{run_id}"),
            last_alive: Instant::now(),
            last_check: Instant::now(),
            orphan_timeout,
        }
    }

    /// True once no live coordinator node has been seen for the timeout;
    /// looks at the node list at most every 200 ms.
    fn gone(&mut self) -> bool {
        if self.last_check.elapsed() >= Duration::from_millis(200) {
            self.last_check = Instant::now();
            let mut alive = false;
            let _ =
                Node::<ipc::Service>::list(iceoryx2::config::Config::global_config(), |state| {
                    if let NodeState::Alive(view) = &state
                        && view
                            .details()
                            .as_ref()
                            .is_some_and(|d| d.name().as_str() == self.name)
                    {
                        alive = true;
                        return CallbackProgression::Stop;
                    }
                    CallbackProgression::Continue
                });
            if alive {
                self.last_alive = Instant::now();
            }
        }
        self.last_alive.elapsed() > self.orphan_timeout
    }
}

/// How a worker ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WorkerExit {
    /// The coordinator said stop.
    Stopped,
    /// The coordinator went away.
    CoordinatorGone,
}

/// Joins run `run_id` as a worker started by hand: says hello (again every
/// second) until the coordinator admits it, then works as [`run_worker`]
/// with the index, worker count and secret it was given. Waits up to
/// `join_timeout` for a coordinator.
pub fn join_and_run_worker(
    run_id: &str,
    join_timeout: Duration,
    orphan_timeout: Duration,
) -> Result<WorkerExit, IpcError> {
    let pid = std::process::id();
    let node = node(&worker_node_name(run_id, pid))?;
    let services = Services::open(&node, run_id, peers(), false)?;
    let nonce = u64::from(pid).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
    let began = Instant::now();
    let mut last_hello: Option<Instant> = None;
    loop {
        if last_hello.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
            services.result.send(&WorkerMsg::Hello { pid, nonce })?;
            last_hello = Some(Instant::now());
        }
        let mut batch: std::collections::VecDeque<CoordMsg> =
            services.coord.drain::<CoordMsg>("joining worker")?.into();
        while let Some(m) = batch.pop_front() {
            if let CoordMsg::Welcome {
                nonce: n,
                index,
                workers,
                secret,
            } = m
                && n == nonce
            {
                eprintln!("fuzzy-irl-worker: admitted as worker {index} of {workers}");
                // What came after the welcome (e.g. the prepare) is for us too.
                return serve(&services, run_id, index, secret, orphan_timeout, batch);
            }
        }
        if began.elapsed() > join_timeout {
            return Err(IpcError::Timeout {
                what: format!("a coordinator of run {run_id} to admit this worker"),
                seconds: join_timeout.as_secs_f64(),
            });
        }
        services.coord.wait(Duration::from_millis(100))?;
    }
}

/// Runs worker `index` of run `run_id` (whose starts carry `secret`) until
/// the coordinator stops it or disappears (no coordinator publisher for
/// `orphan_timeout`).
pub fn run_worker(
    run_id: &str,
    index: u32,
    secret: u64,
    orphan_timeout: Duration,
) -> Result<WorkerExit, IpcError> {
    let node = node(&worker_node_name(run_id, std::process::id()))?;
    let services = Services::open(&node, run_id, peers(), false)?;
    serve(
        &services,
        run_id,
        index,
        secret,
        orphan_timeout,
        Default::default(),
    )
}

/// The worker's loop over the coordinator's messages.
fn serve(
    services: &Services,
    run_id: &str,
    index: u32,
    secret: u64,
    orphan_timeout: Duration,
    mut inbox: std::collections::VecDeque<CoordMsg>,
) -> Result<WorkerExit, IpcError> {
    let who = format!("worker {index}");
    let mut cache: Option<(Config, EvaluatorKind, Evaluator)> = None;
    let mut pending: HashMap<(u32, u32, u32), Vec<Vec<u16>>> = HashMap::new();
    let mut watch = CoordinatorWatch::new(run_id, orphan_timeout);
    loop {
        inbox.extend(services.coord.drain::<CoordMsg>(&who)?);
        while let Some(m) = inbox.pop_front() {
            let start = match m {
                CoordMsg::Stop => return Ok(WorkerExit::Stopped),
                CoordMsg::Prepare { secret: s, .. } if s != secret => {
                    eprintln!("{who}: dropped a prepare without the run's secret");
                    continue;
                }
                CoordMsg::Prepare {
                    config, evaluator, ..
                } => {
                    match prepare(&mut cache, &config, evaluator) {
                        Ok(()) => services.result.send(&WorkerMsg::Ready { worker: index })?,
                        Err(e) => eprintln!("{who}: dropped an unusable prepare: {e}"),
                    }
                    continue;
                }
                CoordMsg::Start(start) if start.secret != secret => {
                    eprintln!(
                        "{who}: dropped a start of round {} without the run's secret",
                        start.round
                    );
                    continue;
                }
                CoordMsg::Start(start) => start,
                CoordMsg::Welcome { .. } => continue,
            };
            let began = Instant::now();
            let round = run_worker_round(
                services,
                &who,
                index,
                &start,
                &mut cache,
                &mut pending,
                &mut watch,
                &mut inbox,
            );
            let results = match round {
                Ok(r) => r,
                Err(IpcError::Setup(e)) => {
                    eprintln!(
                        "{who}: dropped an unusable start of round {}: {e}",
                        start.round
                    );
                    continue;
                }
                Err(IpcError::CoordinatorGone) => return Ok(WorkerExit::CoordinatorGone),
                Err(IpcError::Superseded) => continue,
                Err(e) => return Err(e),
            };
            // A worker given no island this round has nothing to say (a
            // late empty answer would only reach the next round, dropped).
            if !results.is_empty() {
                services.result.send(&WorkerMsg::Result(ResultMsg {
                    worker: index,
                    round: start.round,
                    digest: start.digest(),
                    compute_s: began.elapsed().as_secs_f64(),
                    results,
                }))?;
            }
        }
        if watch.gone() {
            return Ok(WorkerExit::CoordinatorGone);
        }
        services.coord.wait(Duration::from_millis(100))?;
    }
}

/// Builds (or keeps) the score tables for `config` and `evaluator`.
fn prepare(
    cache: &mut Option<(Config, EvaluatorKind, Evaluator)>,
    config: &Config,
    evaluator: EvaluatorKind,
) -> Result<(), IpcError> {
    let fresh = !matches!(cache, Some((c, k, _)) if c == config && *k == evaluator);
    if fresh {
        config
            .validate("<coordinator>")
            .map_err(|e| IpcError::Setup(e.to_string()))?;
        let problem = config.problem();
        let eval = Evaluator::build(&problem, config.delta, evaluator)
            .map_err(|e| IpcError::Setup(e.to_string()))?;
        *cache = Some((config.clone(), evaluator, eval));
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn run_worker_round(
    services: &Services,
    who: &str,
    index: u32,
    start: &StartMsg,
    cache: &mut Option<(Config, EvaluatorKind, Evaluator)>,
    pending: &mut HashMap<(u32, u32, u32), Vec<Vec<u16>>>,
    watch: &mut CoordinatorWatch,
    inbox: &mut std::collections::VecDeque<CoordMsg>,
) -> Result<Vec<IslandResult>, IpcError> {
    prepare(cache, &start.config, start.evaluator)?;
    let Some((config, _, eval)) = cache.as_ref() else {
        return Err(IpcError::Setup("no evaluator".into()));
    };
    if start.covered.len() != eval.examples().len() {
        return Err(IpcError::Setup(format!(
            "mask of {} examples for a problem of {}",
            start.covered.len(),
            eval.examples().len()
        )));
    }
    let k = config.islands.count as u32;
    if start.workers.len() != k as usize {
        return Err(IpcError::Setup(
            "island assignment does not match the island count".into(),
        ));
    }
    let mine: Vec<u32> = (0..k)
        .filter(|&i| start.workers[i as usize] == index)
        .collect();
    pending.retain(|&(round, _, _), _| round >= start.round);
    let view = eval.view(&start.covered);
    let spec = RoundSpec {
        seed: config.seed,
        round: start.round,
        view: &view,
        ga: &config.ga,
        islands: &config.islands,
    };
    let layout = eval.layout().clone();
    let round = start.round;
    let tag = start.digest();
    let exchange = |generation: u32, out: Vec<Emigrants>| -> Result<Vec<Emigrants>, IpcError> {
        let mut incoming = Vec::new();
        for (from, genomes) in out {
            let to = (from + 1) % k;
            if mine.contains(&to) {
                incoming.push((to, genomes));
            } else {
                services.migrate.send(&Migration {
                    round,
                    generation,
                    from,
                    to,
                    tag,
                    genomes,
                })?;
            }
        }
        // Wait for the migrants of local islands whose neighbour is remote.
        let needed: Vec<u32> = mine
            .iter()
            .copied()
            .filter(|to| !mine.contains(&((to + k - 1) % k)))
            .collect();
        let began = Instant::now();
        loop {
            for m in services.migrate.drain::<Migration>(who)? {
                let plausible = m.round >= round
                    && m.to < k
                    && (m.round > round || m.tag == tag)
                    && m.from == (m.to + k - 1) % k
                    && m.genomes.len() <= config.ga.population
                    && m.genomes.iter().all(|g| layout.is_valid(g));
                if plausible {
                    pending.insert((m.round, m.generation, m.to), m.genomes);
                } else {
                    eprintln!(
                        "{who}: dropped an implausible migration (round {}, island {} -> {})",
                        m.round, m.from, m.to
                    );
                }
            }
            if needed
                .iter()
                .all(|to| pending.contains_key(&(round, generation, *to)))
            {
                break;
            }
            if watch.gone() {
                return Err(IpcError::CoordinatorGone);
            }
            // A new start (a worker died and islands moved) or a stop ends this round.
            inbox.extend(services.coord.drain::<CoordMsg>(who)?);
            if inbox.iter().any(|m| {
                matches!(m, CoordMsg::Stop)
                    || matches!(m, CoordMsg::Start(s) if s.secret == start.secret)
            }) {
                return Err(IpcError::Superseded);
            }
            if began.elapsed() > Duration::from_secs(600) {
                return Err(IpcError::Timeout {
                    what: format!("migrants of round {round}, generation {generation}"),
                    seconds: 600.0,
                });
            }
            services.migrate.wait(Duration::from_millis(100))?;
        }
        for to in needed {
            if let Some(g) = pending.remove(&(round, generation, to)) {
                incoming.push((to, g));
            }
        }
        Ok(incoming)
    };
    run_islands(eval, spec, &mine, exchange)
}
