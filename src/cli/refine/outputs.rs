//! What a finished pass writes: the pick (the best on the training
//! suite, or under `--selection pareto` the front's best on the
//! validation suite), `rules.json`, `refine.json` and the summary.

use std::path::Path;

use anyhow::Context;
use rayon::prelude::*;

use fuzzy_irl::refine::objectives::Objectives;
use fuzzy_irl::refine::{
    GenerationRecord, PassProgress, PassSummary, RefineSettings, RefineState, Selection,
};

use super::{PassDone, Run};
use crate::cli::{Failure, write_json};

/// A point of the front in `refine.json`: its objectives on the suite it
/// was refined on, and on the validation suite where the pick was made.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub(crate) struct FrontPoint {
    /// On the refining suite.
    #[serde(flatten)]
    pub training: Objectives,
    /// On the suite the pick is made on (`pareto` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub validation: Option<Objectives>,
    /// Whether rules.json is this point.
    pub picked: bool,
}

/// Which rule base a pass writes.
struct Pick {
    /// Its genome; `None`: the input, unchanged.
    genome: Option<Vec<u8>>,
    /// On the refining suite.
    objectives: Objectives,
    /// On the pick's suite.
    on_pick_suite: Option<Objectives>,
    front: Vec<FrontPoint>,
}

/// The content of `refine.json`.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub(crate) struct RefineReport {
    /// `fuzzy-irl/refine/3` (3: passes; 2: completed runs go round their
    /// route; 1 counted any return to the start).
    pub format: String,
    /// The suite that judged the rule bases.
    pub suite: String,
    /// Its maps.
    pub maps: Vec<String>,
    /// The seed.
    pub seed: u64,
    /// The seed of the sonar-noise streams every rule base was driven on:
    /// `simulate --suite SUITE --runs R --seed NOISE_SEED` drives the
    /// search's runs again (a run the search stops as stalled, after
    /// `settings.stall_s`, `simulate` drives to its end).
    pub noise_seed: u64,
    /// The settings.
    pub settings: RefineSettings,
    /// The input rule base on the suite (every rule, as the file holds
    /// it; with passes, the first pass's input).
    pub input: Objectives,
    /// The rule base written to rules.json, on the suite.
    pub chosen: Objectives,
    /// True when rules.json is the input, unchanged, in every pass (no
    /// refined rule base completed as many runs as its pass's input, or
    /// the best was that input itself).
    pub kept_input: bool,
    /// Indices (into the input's rules) of the rules kept.
    pub kept: Vec<usize>,
    /// Passes run (a pass that keeps its input ends the passes: the next
    /// would repeat it).
    pub passes: Vec<PassSummary>,
    /// Per generation of the last pass: the best individual and the means.
    pub generations: Vec<GenerationRecord>,
    /// The last pass's last generation's trade-off front. Under
    /// `--selection ranked`: the points no other dominates in completed
    /// runs, collisions, cost and rules, fewest rules first, `chosen` its
    /// best-ranked one (unless `kept_input`). Under `pareto`: the
    /// individuals that complete at least the input's training runs and
    /// that no other dominates in the six objectives, each also driven on
    /// the validation suite (`validation`), `chosen` the one `picked`.
    pub front: Vec<FrontPoint>,
    /// The suite the pick was made on (`validation` under `--selection
    /// pareto`; none under `ranked`, which takes the best on `suite`).
    pub picked_on: Option<String>,
    /// The chosen rule base on `picked_on`.
    pub chosen_picked_on: Option<Objectives>,
    /// Rule bases driven (all passes), fully or, stopped by racing, in
    /// part.
    pub evaluations: u64,
    /// Runs driven (all passes): what `--evaluations` counts, in rule
    /// bases of `input.runs` runs.
    pub runs_driven: u64,
    /// Wall time, s (all invocations).
    pub wall_s: f64,
    /// Threads of this invocation (of each worker, with workers).
    pub threads: usize,
    /// Threads of this process's own pool: `threads` without workers;
    /// with workers every core, for driving the rule bases itself once
    /// every worker is gone.
    pub coordinator_threads: usize,
    /// Worker processes of this invocation (0: none).
    pub workers: u32,
}

impl Run<'_> {
    /// The rule base a pass writes. Under `ranked`: the best on the
    /// suite, or the input if that completes fewer runs. Under `pareto`:
    /// of the feasible front (every member completes at least the
    /// input's runs), the best on the validation suite by the same order
    /// (completed runs, collisions, cost, rules; ties: the front's
    /// order), or the input if the front is empty.
    fn pick(&self, state: &RefineState, input: &Objectives) -> Result<Pick, Failure> {
        let refiner = self.refiner;
        let (Selection::Pareto, Some(maps)) = (self.job.settings.selection, self.pick_maps) else {
            let best = refiner
                .best(state)
                .ok_or_else(|| anyhow::anyhow!("no individual left"))?;
            let keep = best.objectives.completed < input.completed;
            let front = refiner
                .front(state)
                .into_iter()
                .map(|o| FrontPoint {
                    picked: !keep && o == best.objectives,
                    training: o,
                    validation: None,
                })
                .collect();
            return Ok(Pick {
                genome: (!keep).then(|| best.genome.clone()),
                objectives: best.objectives,
                on_pick_suite: None,
                front,
            });
        };
        let members = refiner.pareto_front(state);
        let on_validation: Vec<Objectives> = members
            .par_iter()
            .map(|i| refiner.evaluate_on(maps, &i.genome))
            .collect();
        let picked = (0..members.len()).reduce(|a, b| {
            if on_validation[b].beats(&on_validation[a]) {
                b
            } else {
                a
            }
        });
        let front = members
            .iter()
            .zip(&on_validation)
            .enumerate()
            .map(|(k, (i, v))| FrontPoint {
                training: i.objectives,
                validation: Some(*v),
                picked: picked == Some(k),
            })
            .collect();
        Ok(Pick {
            genome: picked.map(|k| members[k].genome.clone()),
            objectives: picked.map_or(*input, |k| members[k].objectives),
            on_pick_suite: picked.map(|k| on_validation[k]),
            front,
        })
    }

    /// rules.json (the pick, or the input if nothing beats it),
    /// refine.json and the summary: in the output folder for the last pass
    /// (its report then speaks for every pass, `kept` into the first
    /// pass's input), in `pass-K/` for an earlier one.
    pub(super) fn write_outputs(&self, state: &RefineState) -> Result<PassDone, Failure> {
        let (refiner, input, p) = (self.refiner, &self.job.rules, self.progress);
        let input_objectives = refiner.input_objectives();
        let pick = self.pick(state, &input_objectives)?;
        let (rules_out, chosen, kept) = match &pick.genome {
            None => (
                input.clone(),
                input_objectives,
                (0..input.rules.len()).collect::<Vec<usize>>(),
            ),
            Some(genome) => (
                refiner.rules_file(input, genome),
                pick.objectives,
                refiner.base().decode(genome).kept,
            ),
        };
        // The best may be the input itself (every rule kept, nothing
        // widened or shifted): the pass wrote its input unchanged, and a
        // next pass would repeat it.
        let unchanged = if pick.genome.is_none() {
            Some(Unchanged::NoneAsGood)
        } else if rules_out == *input {
            Some(Unchanged::BestIsInput)
        } else {
            None
        };
        let kept_input = unchanged.is_some();
        let wall_s = self.wall_s();
        let summary = PassSummary {
            input: input_objectives,
            chosen,
            kept_input,
            kept: kept.clone(),
            evaluations: state.evaluations,
            runs_driven: state.runs_driven,
            restarts: refiner.restart_bests(state),
            wall_s: wall_s - p.began_wall_s,
        };
        // The budget spent, no pass follows (`Job::next`).
        let earlier: u64 = p.done.iter().map(|s| s.runs_driven).sum();
        let spent = self
            .job
            .settings
            .budget_spent(earlier + state.runs_driven, refiner.runs_per_base());
        let last = p.pass >= p.passes || kept_input || spent;
        let dir = if last {
            self.out.to_path_buf()
        } else {
            self.out.join(format!("pass-{}", p.pass))
        };
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        write_json(&dir.join("rules.json"), &rules_out)?;
        let mut passes = p.done.clone();
        passes.push(summary.clone());
        let report = if last {
            RefineReport {
                input: passes[0].input,
                kept_input: passes.iter().all(|s| s.kept_input),
                kept: kept.iter().map(|&i| p.lineage[i]).collect(),
                evaluations: passes.iter().map(|s| s.evaluations).sum(),
                runs_driven: passes.iter().map(|s| s.runs_driven).sum(),
                wall_s,
                passes,
                ..self.report(state, chosen, pick)
            }
        } else {
            RefineReport {
                input: input_objectives,
                kept_input,
                kept,
                evaluations: state.evaluations,
                runs_driven: state.runs_driven,
                wall_s: summary.wall_s,
                passes: vec![summary.clone()],
                ..self.report(state, chosen, pick)
            }
        };
        write_json(&dir.join("refine.json"), &report)?;
        if !self.args.run.quiet {
            let ended_early = (last && p.pass < p.passes).then_some(if kept_input {
                "it kept its input, so another pass would repeat it"
            } else {
                "the --evaluations budget is spent"
            });
            print_summary(&report, &summary, p, (unchanged, ended_early), &dir);
        }
        Ok(PassDone {
            rules: rules_out,
            summary,
            dir,
            wall_s,
        })
    }

    /// The report of this pass, whose input-side fields the caller sets.
    fn report(&self, state: &RefineState, chosen: Objectives, pick: Pick) -> RefineReport {
        RefineReport {
            format: "fuzzy-irl/refine/3".into(),
            suite: self.suite.into(),
            maps: self.map_names.to_vec(),
            seed: self.job.seed,
            noise_seed: self.refiner.noise_seed(),
            settings: self.job.settings,
            input: chosen,
            chosen,
            kept_input: false,
            kept: Vec::new(),
            passes: Vec::new(),
            generations: state.history.clone(),
            front: pick.front,
            picked_on: self.pick_maps.map(|_| "validation".to_string()),
            chosen_picked_on: pick.on_pick_suite,
            evaluations: state.evaluations,
            runs_driven: state.runs_driven,
            wall_s: self.wall_s(),
            threads: self.threads,
            coordinator_threads: self.coordinator_threads,
            workers: self.args.procs.workers,
        }
    }
}

/// One rule base's objectives on a line, named `name`.
fn line(name: &str, o: &Objectives) {
    // Distance and speed are means over the completed runs: none
    // completed, there is nothing to show.
    let (rd, v, dv) = if o.completed == 0 {
        ("-".to_string(), "-".to_string(), "-".to_string())
    } else {
        (
            format!("{:.1}", o.rd_error_cm),
            format!("{:.1}", o.velocity_cm_s),
            format!("{:.2}", o.velocity_change_cm_s),
        )
    };
    println!(
        "{name:<10} {:>4} rules  {:>3}/{} runs completed  {:>2} collisions  |RD - ref| {rd:>5} cm  velocity {v:>5} cm/s  change {dv:>4} cm/s  cost {:.3}",
        o.rules, o.completed, o.runs, o.collisions, o.cost
    );
}

/// The front's points, `·`-separated, the picked one starred.
fn front_points(front: &[FrontPoint]) -> String {
    let points: Vec<String> = front
        .iter()
        .map(|p| {
            let o = &p.training;
            let mut s = format!(
                "{} rules {}/{} cost {:.2}",
                o.rules, o.completed, o.runs, o.cost
            );
            if let Some(v) = &p.validation {
                s += &format!(" (validation {}/{})", v.completed, v.runs);
            }
            if p.picked {
                s += " *";
            }
            s
        })
        .collect();
    points.join(" · ")
}

/// Why a pass wrote its input unchanged.
#[derive(Debug, Clone, Copy)]
enum Unchanged {
    /// No refined rule base completed as many runs.
    NoneAsGood,
    /// The best was the input itself (every rule kept, none changed).
    BestIsInput,
}

/// The terminal's account of a pass: its input and result on the suite,
/// the front, the rule bases it drove, and (`ended_early`) why no pass
/// follows it although more were asked for.
fn print_summary(
    r: &RefineReport,
    pass: &PassSummary,
    p: &PassProgress,
    (unchanged, ended_early): (Option<Unchanged>, Option<&str>),
    out: &Path,
) {
    let what = if p.pass == 1 {
        "the input".to_string()
    } else {
        format!("pass {}'s rule base", p.pass - 1)
    };
    let maps = crate::cli::count(r.maps.len() as u64, "map");
    let runs = crate::cli::count(r.settings.runs_per_map as u64, "run");
    if p.passes > 1 {
        print!("pass {} of {}: ", p.pass, p.passes);
    }
    println!(
        "refined {what} on suite `{}` ({maps}, {runs} each):",
        r.suite
    );
    line("input", &pass.input);
    line("refined", &pass.chosen);
    if let Some(u) = unchanged {
        let why = match u {
            Unchanged::NoneAsGood => {
                format!("no refined rule base completed as many runs as {what}")
            }
            Unchanged::BestIsInput => format!("the best refined rule base is {what} itself"),
        };
        println!(
            "{why}: {} is {what}, unchanged",
            out.join("rules.json").display()
        );
    }
    if let (Some(suite), Some(o)) = (&r.picked_on, &r.chosen_picked_on) {
        line(suite, o);
    }
    if pass.restarts.len() > 1 {
        for (i, o) in pass.restarts.iter().enumerate() {
            line(&format!("restart {i}"), o);
        }
    }
    println!("front of the last generation: {}", front_points(&r.front));
    let in_full = pass.evaluations * u64::from(pass.input.runs);
    let racing = if pass.runs_driven < in_full {
        format!(
            " (of the {in_full} they would take in full: racing stops a rule base once it cannot catch up)"
        )
    } else {
        String::new()
    };
    println!(
        "{} driven in {}{racing}, {:.1} s; wrote {} and {}",
        crate::cli::count(pass.evaluations, "rule base"),
        crate::cli::count(pass.runs_driven, "run"),
        pass.wall_s,
        out.join("rules.json").display(),
        out.join("refine.json").display()
    );
    if let Some(why) = ended_early {
        println!(
            "the passes end after pass {} of {}: {why}",
            p.pass, p.passes
        );
    }
}
