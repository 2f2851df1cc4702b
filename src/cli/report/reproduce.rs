//! The page of a `reproduce` folder: Table 2 beside the paper, the
//! evaluation suite per map and controller, and every trajectory as a
//! grid of (map, controller).

use std::fmt::Write;
use std::path::Path;

use fuzzy_irl::irl::report::LearnReport;
use fuzzy_irl::sim::batch::EnvSummary;

use super::plot::{RunPath, Walls, map};
use super::{Cell, Page, esc, table};

use crate::cli::PAPER_TABLE2;
use crate::cli::refine::RefineReport;
use crate::cli::reproduce::{Driven, Manifest, variant_folder};
use crate::cli::simulate::{MetricsFile, PathsFile};
use fuzzy_irl::sim::perception::PerceptionVariant;

/// One simulation folder: its `metrics.json` and `paths.json`.
struct Sim {
    folder: String,
    metrics: Option<MetricsFile>,
    paths: Option<PathsFile>,
}

impl Sim {
    fn load(dir: &Path, folder: &str, page: &mut Page) -> Self {
        let metrics: Option<MetricsFile> = page.read(
            &dir.join(folder).join("metrics.json"),
            &format!("{folder} figures"),
        );
        let paths = metrics.as_ref().and_then(|_| {
            page.read(
                &dir.join(folder).join("paths.json"),
                &format!("{folder} trajectories"),
            )
        });
        Self {
            folder: folder.to_string(),
            metrics,
            paths,
        }
    }

    /// The `environments` entry of `env`.
    fn env(&self, env: &str) -> Option<&EnvSummary> {
        self.metrics
            .as_ref()?
            .environments
            .iter()
            .find(|e| e.env == env)
    }

    /// Environment names, in order.
    fn envs(&self) -> Vec<String> {
        self.metrics.as_ref().map_or_else(Vec::new, |m| {
            m.environments.iter().map(|e| e.env.clone()).collect()
        })
    }

    fn rules(&self) -> Option<usize> {
        Some(self.metrics.as_ref()?.rule_count)
    }

    fn runs_per_env(&self) -> Option<u64> {
        Some(self.metrics.as_ref()?.runs_per_env as u64)
    }

    /// The figure cells of `env`: RD, |RD − ref|, velocity, Δv, time, laps,
    /// collisions.
    fn cells(&self, env: &str, with_time: bool) -> Vec<Cell> {
        let e = self.env(env);
        let key = |f: &str| format!("{}/{env}/{f}", self.folder);
        let stat = |f: &str, of: fn(&EnvSummary) -> f64, d: usize| Cell::num(e.map(of), d, key(f));
        let mut cells = vec![
            stat("avg_rd_cm", |e| e.avg_rd_cm.mean, 1),
            stat("rd_error_cm", |e| e.rd_error_cm.mean, 1),
            stat("avg_velocity_cm_s", |e| e.avg_velocity_cm_s.mean, 1),
            stat(
                "avg_velocity_change_cm_s",
                |e| e.avg_velocity_change_cm_s.mean,
                2,
            ),
        ];
        if with_time {
            cells.push(stat("time_s", |e| e.time_s.mean, 1));
        }
        let (done, runs) = (e.map(|e| e.completed_runs as f64), e.map(|e| e.runs as f64));
        let laps = Cell::num(done, 0, key("completed_runs"));
        cells.push(laps.mark(done.zip(runs).map(|(d, r)| d >= r)));
        let hits = e.map(|e| f64::from(e.collisions));
        cells.push(Cell::num(hits, 0, key("collisions")).mark(hits.map(|h| h == 0.0)));
        cells
    }

    /// The runs' paths in `env`, and the walls.
    fn paths(&self, env: &str) -> Option<(Walls, Vec<RunPath>)> {
        let e = self.paths.as_ref()?.envs.iter().find(|e| e.env == env)?;
        let walls = e
            .walls
            .iter()
            .map(|w| {
                let points = w.points_m.iter().map(|p| (p[0], p[1])).collect();
                (points, w.closed)
            })
            .collect();
        let cm = |v: i32| f64::from(v) * 0.01;
        let runs = e
            .runs
            .iter()
            .map(|r| RunPath {
                points_m: r.points_cm.iter().map(|p| (cm(p[0]), cm(p[1]))).collect(),
                completed: r.completed,
                collided: r.collided,
            })
            .collect();
        Some((walls, runs))
    }
}

/// What a heading says of the runs behind `sims`, from their files: `N
/// runs per environment`, or each controller's count where they differ.
fn runs_of(controllers: &[Driven], sims: &[Sim]) -> String {
    let each: Vec<(&str, u64)> = controllers
        .iter()
        .zip(sims)
        .filter_map(|(c, s)| Some((c.label.as_str(), s.runs_per_env()?)))
        .collect();
    match each.first() {
        None => "no runs yet".into(),
        Some((_, n)) if each.iter().all(|(_, m)| m == n) => {
            format!("{} per environment", crate::cli::count(*n, "run"))
        }
        Some(_) => {
            let list: Vec<String> = each.iter().map(|(l, n)| format!("{l} {n}")).collect();
            format!("runs per environment: {}", list.join(", "))
        }
    }
}

/// Builds the page of the `reproduce` folder `dir`: the controllers
/// `reproduce.json` lists (the four of a folder written before it).
pub(super) fn page(dir: &Path, page: &mut Page) {
    page.title = "fuzzy-irl reproduce: Table 2 and the evaluation suite".into();
    let manifest = if dir.join("reproduce.json").is_file() {
        page.read::<Manifest>(&dir.join("reproduce.json"), "what was to run")
            .unwrap_or_else(Manifest::legacy)
    } else {
        Manifest::legacy()
    };
    let controllers = &manifest.controllers;
    let learn: Option<LearnReport> = page.read(&dir.join("learn/learn.json"), "learning figures");
    let table2: Vec<Sim> = controllers
        .iter()
        .map(|c| Sim::load(dir, &c.table2, page))
        .collect();
    let eval: Vec<Sim> = controllers
        .iter()
        .map(|c| Sim::load(dir, &c.evaluation, page))
        .collect();
    intro(dir, page, learn.as_ref(), controllers, &table2);
    table2_section(page, controllers, &table2);
    let maps = evaluation_section(page, controllers, &eval);
    variants_section(dir, page, &manifest);
    trajectories(page, controllers, &table2, &eval, &maps);
    refinement_and_files(dir, page, controllers);
}

/// The page's first paragraph: what was learned and refined, from the
/// files.
fn intro(
    dir: &Path,
    page: &mut Page,
    learn: Option<&LearnReport>,
    controllers: &[Driven],
    table2: &[Sim],
) {
    let mut intro = String::from("<p>");
    if let Some(l) = learn {
        let _ = write!(
            intro,
            "Learned: {} rules at δ = {}, seed {}, {} island(s). ",
            l.rules, l.delta, l.seed, l.islands
        );
    }
    let of = |label: &str| controllers.iter().position(|c| c.label == label);
    if let Some(r) = of("IRL meas.").and_then(|i| table2[i].rules()) {
        let _ = write!(
            intro,
            "Learned from a score table measured in the training maps: {r} rules. "
        );
    }
    if let Some(r) = of("refined").and_then(|i| table2[i].rules()) {
        let _ = write!(intro, "Refined: {r} rules");
        // Read again for the section below, which notes a bad file.
        let refined = std::fs::read(dir.join("refine/refine.json"))
            .ok()
            .and_then(|b| serde_json::from_slice::<RefineReport>(&b).ok());
        if let Some(f) = &refined {
            let _ = write!(
                intro,
                ", judged on {} ({}, {} of {} generations)",
                esc(&f.suite),
                crate::cli::count(f.maps.len() as u64, "map"),
                crate::cli::count(f.passes.len() as u64, "pass"),
                f.settings.generations,
            );
        }
        intro.push_str(". ");
    }
    // Each configuration and its inputs.
    let mut configs: Vec<(&str, &[String], Vec<&str>)> = Vec::new();
    for c in controllers.iter().filter(|c| !c.baseline) {
        match configs.iter_mut().find(|(name, _, _)| *name == c.config) {
            Some((_, _, labels)) => labels.push(&c.label),
            None => configs.push((&c.config, &c.inputs, vec![&c.label])),
        }
    }
    for (name, inputs, labels) in &configs {
        let _ = write!(
            intro,
            "{}: {} ({}). ",
            labels.join(", "),
            esc(name),
            esc(&inputs.join(", "))
        );
    }
    intro.push_str(
        "A run is completed when the robot has gone round the wall it follows and is back at its start, without touching a wall. The evaluation suite and (a), (b), (c) never chose anything.</p>",
    );
    page.body.push_str(&intro);
}

/// Table 2 beside the paper's.
fn table2_section(page: &mut Page, controllers: &[Driven], table2: &[Sim]) {
    let mut rows = Vec::new();
    for (env, paper) in PAPER_TABLE2 {
        let mut cells = vec![Cell::text(format!("({env})")), Cell::text("paper")];
        for (i, v) in paper.iter().enumerate() {
            cells.push(Cell::text(format!("{v:.*}", if i == 2 { 2 } else { 0 })));
            if i == 0 {
                // The paper gives no per-step error.
                cells.push(Cell::text("-"));
            }
        }
        cells.extend([Cell::text("-"), Cell::text("-")]);
        rows.push((true, cells));
        for (c, sim) in controllers.iter().zip(table2) {
            let mut cells = vec![Cell::text(""), Cell::text(c.label.clone())];
            cells.extend(sim.cells(env, true));
            rows.push((false, cells));
        }
    }
    page.section(
        &format!(
            "Table 2 beside the paper ({})",
            runs_of(controllers, table2)
        ),
        &table(
            &[
                "env",
                "controller",
                "RD cm",
                "|RD − ref| cm",
                "velocity cm/s",
                "velocity change cm/s",
                "time s",
                "laps",
                "collisions",
            ],
            &rows,
        ),
    );
}

/// The evaluation suite, per map and controller; the maps, in order.
fn evaluation_section(page: &mut Page, controllers: &[Driven], eval: &[Sim]) -> Vec<String> {
    let maps = eval
        .iter()
        .map(Sim::envs)
        .max_by_key(Vec::len)
        .unwrap_or_default();
    if !maps.is_empty() {
        let mut head = vec!["map".to_string()];
        for c in controllers {
            for f in ["laps", "coll.", "RD cm", "|RD−ref| cm", "v cm/s", "Δv cm/s"] {
                head.push(format!("{} {f}", c.label));
            }
        }
        let rows: Vec<(bool, Vec<Cell>)> = maps
            .iter()
            .map(|m| {
                let mut cells = vec![Cell::text(m.clone())];
                for sim in eval {
                    let mut c = sim.cells(m, false);
                    // laps and collisions first, as the header says.
                    c.rotate_right(2);
                    cells.extend(c);
                }
                (false, cells)
            })
            .collect();
        let head: Vec<&str> = head.iter().map(String::as_str).collect();
        page.section(
            &format!(
                "The evaluation suite ({}), per map and controller ({})",
                crate::cli::count(maps.len() as u64, "map"),
                runs_of(controllers, eval)
            ),
            &table(&head, &rows),
        );
    }

    maps
}

/// Each controller's evaluation laps and collisions under each reading
/// of the perception `reproduce` drove it with.
fn variants_section(dir: &Path, page: &mut Page, manifest: &Manifest) {
    let variants: Vec<PerceptionVariant> = manifest
        .perception_variants
        .iter()
        .filter_map(|n| PerceptionVariant::named(n))
        .collect();
    if variants.len() < 2 {
        return;
    }
    let mut head = vec!["controller".to_string()];
    for v in &variants {
        head.push(format!("{} laps", v.name()));
        head.push(format!("{} coll.", v.name()));
    }
    let rows: Vec<(bool, Vec<Cell>)> = manifest
        .controllers
        .iter()
        .map(|c| {
            let mut cells = vec![Cell::text(c.label.clone())];
            for &v in &variants {
                let folder = variant_folder(&c.evaluation, v);
                let sim = Sim::load(dir, &folder, page);
                let envs = sim.metrics.as_ref().map(|m| &m.environments);
                let done = envs.map(|e| e.iter().map(|e| e.completed_runs as f64).sum::<f64>());
                let runs = envs.map(|e| e.iter().map(|e| e.runs as f64).sum::<f64>());
                let hits = envs.map(|e| e.iter().map(|e| f64::from(e.collisions)).sum::<f64>());
                cells.push(
                    Cell::num(done, 0, format!("{folder}/completed_runs"))
                        .mark(done.zip(runs).map(|(d, r)| d >= r)),
                );
                cells.push(
                    Cell::num(hits, 0, format!("{folder}/collisions")).mark(hits.map(|h| h == 0.0)),
                );
            }
            (false, cells)
        })
        .collect();
    let head: Vec<&str> = head.iter().map(String::as_str).collect();
    page.section(
        "The evaluation suite under each reading of the perception (simulate --perception)",
        &table(&head, &rows),
    );
}

/// Every trajectory, as a grid of (map, controller).
fn trajectories(
    page: &mut Page,
    controllers: &[Driven],
    table2: &[Sim],
    eval: &[Sim],
    maps: &[String],
) {
    let all_maps: Vec<(String, &[Sim])> = ["a", "b", "c"]
        .iter()
        .map(|m| (m.to_string(), table2))
        .chain(maps.iter().map(|m| (m.clone(), eval)))
        .collect();
    let mut grid = String::from(
        "<p class=\"legend\"><span>blue: the runs (run 0 dark)</span><span style=\"color:#d62728\">✕ collision</span><span style=\"color:#ff7f0e\">■ ended without completing</span><span style=\"color:#2ca02c\">● start</span></p>",
    );
    // A column per controller, within a 1280 px window.
    let map_px = (1120.0 / controllers.len().max(1) as f64).min(300.0);
    let _ = write!(
        grid,
        "<div class=\"grid\" style=\"grid-template-columns:70px repeat({},1fr)\"><div></div>",
        controllers.len()
    );
    for c in controllers {
        let _ = write!(grid, "<div class=\"h\">{}</div>", esc(&c.label));
    }
    for (m, sims) in &all_maps {
        let _ = write!(grid, "<div class=\"h\">{}</div>", esc(m));
        for (c, sim) in controllers.iter().zip(sims.iter()) {
            let label = &c.label;
            grid.push_str("<div class=\"cell\">");
            match sim.paths(m) {
                Some((walls, runs)) => {
                    let done = runs.iter().filter(|r| r.completed).count();
                    let hits = runs.iter().filter(|r| r.collided).count();
                    grid.push_str(&map(&format!("{m}, {label}"), &walls, &runs, map_px));
                    let _ = write!(
                        grid,
                        "<p>{done}/{} laps, {hits} collision(s)</p>",
                        runs.len()
                    );
                }
                None => grid.push_str("<p>no trajectories</p>"),
            }
            grid.push_str("</div>");
        }
    }
    grid.push_str("</div>");
    page.section("Every trajectory", &grid);
}

/// The refinements' own pages, and the files.
fn refinement_and_files(dir: &Path, page: &mut Page, controllers: &[Driven]) {
    // One refinement per configuration: `refine/`, `refine-front/`, ...
    let mut refines: Vec<(&str, &str)> = Vec::new();
    for c in controllers
        .iter()
        .filter(|c| c.label.starts_with("refined"))
    {
        if let Some(folder) = c.rules.strip_suffix("/rules.json") {
            refines.push((folder, &c.config));
        }
    }
    if refines.is_empty() {
        refines.push(("refine", ""));
    }
    let several = refines.len() > 1;
    for (folder, config) in &refines {
        if page
            .read::<RefineReport>(&dir.join(folder).join("refine.json"), "refinement")
            .is_some()
        {
            let mut sub = Page::default();
            super::refine::page(&dir.join(folder), &mut sub);
            page.notes.extend(sub.notes);
            let heading = if several {
                format!("The refinement of {}", esc(config))
            } else {
                "The refinement".to_string()
            };
            page.section(&heading, &sub.body);
        }
    }
    let mut files: Vec<String> = vec!["reproduce.json".into()];
    for c in controllers.iter().filter(|c| !c.baseline) {
        let folder = c.rules.strip_suffix("/rules.json").unwrap_or(&c.rules);
        for f in ["rules.json", "learn.json", "refine.json"] {
            let f = format!("{folder}/{f}");
            if !files.contains(&f) {
                files.push(f);
            }
        }
    }
    if !controllers
        .iter()
        .any(|c| !c.baseline && !c.rules.is_empty())
    {
        for f in [
            "learn/rules.json",
            "learn/learn.json",
            "refine/rules.json",
            "refine/refine.json",
        ] {
            files.push(f.into());
        }
    }
    let files = files
        .iter()
        .filter(|f| dir.join(f).is_file())
        .map(|f| format!("<li><a href=\"{f}\">{f}</a></li>"))
        .collect::<String>();
    page.section("Files", &format!("<ul>{files}</ul>"));
}
