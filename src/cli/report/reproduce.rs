//! The page of a `reproduce` folder: Table 2 beside the paper, the
//! evaluation suite per map and controller, and every trajectory as a
//! grid of (map, controller).

use std::fmt::Write;
use std::path::Path;

use fuzzy_irl::irl::report::LearnReport;
use fuzzy_irl::sim::batch::EnvSummary;

use super::plot::{RunPath, Walls, map};
use super::{Cell, Page, esc, table};

use crate::cli::refine::RefineReport;
use crate::cli::simulate::{MetricsFile, PathsFile};
use crate::cli::{PAPER_TABLE2, REPRODUCE_SIMULATIONS as CONTROLLERS};

/// One simulation folder: its `metrics.json` and `paths.json`.
struct Sim {
    folder: &'static str,
    metrics: Option<MetricsFile>,
    paths: Option<PathsFile>,
}

impl Sim {
    fn load(dir: &Path, folder: &'static str, page: &mut Page) -> Self {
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
            folder,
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
fn runs_of(sims: &[Sim]) -> String {
    let each: Vec<(&str, u64)> = CONTROLLERS
        .iter()
        .zip(sims)
        .filter_map(|((label, _, _), s)| Some((*label, s.runs_per_env()?)))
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

/// Builds the page of the `reproduce` folder `dir`.
pub(super) fn page(dir: &Path, page: &mut Page) {
    page.title = "fuzzy-irl reproduce: Table 2 and the evaluation suite".into();
    let learn: Option<LearnReport> = page.read(&dir.join("learn/learn.json"), "learning figures");
    let table2: Vec<Sim> = CONTROLLERS
        .iter()
        .map(|(_, f, _)| Sim::load(dir, f, page))
        .collect();
    let eval: Vec<Sim> = CONTROLLERS
        .iter()
        .map(|(_, _, f)| Sim::load(dir, f, page))
        .collect();
    intro(dir, page, learn.as_ref(), &table2);
    table2_section(page, &table2);
    let maps = evaluation_section(page, &eval);
    trajectories(page, &table2, &eval, &maps);
    refinement_and_files(dir, page);
}

/// The page's first paragraph: what was learned and refined, from the
/// files.
fn intro(dir: &Path, page: &mut Page, learn: Option<&LearnReport>, table2: &[Sim]) {
    let mut intro = String::from("<p>");
    if let Some(l) = learn {
        let _ = write!(
            intro,
            "Learned: {} rules at δ = {}, seed {}, {} island(s). ",
            l.rules, l.delta, l.seed, l.islands
        );
    }
    let of = |label: &str| CONTROLLERS.iter().position(|c| c.0 == label);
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
    intro.push_str(
        "A run is completed when the robot has gone round the wall it follows and is back at its start, without touching a wall. The evaluation suite and (a), (b), (c) never chose anything.</p>",
    );
    page.body.push_str(&intro);
}

/// Table 2 beside the paper's.
fn table2_section(page: &mut Page, table2: &[Sim]) {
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
        for ((label, _, _), sim) in CONTROLLERS.iter().zip(table2) {
            let mut cells = vec![Cell::text(""), Cell::text(*label)];
            cells.extend(sim.cells(env, true));
            rows.push((false, cells));
        }
    }
    page.section(
        &format!("Table 2 beside the paper ({})", runs_of(table2)),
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
fn evaluation_section(page: &mut Page, eval: &[Sim]) -> Vec<String> {
    let maps = eval
        .iter()
        .map(Sim::envs)
        .max_by_key(Vec::len)
        .unwrap_or_default();
    if !maps.is_empty() {
        let mut head = vec!["map".to_string()];
        for (label, _, _) in CONTROLLERS {
            for f in ["laps", "coll.", "RD cm", "|RD−ref| cm", "v cm/s", "Δv cm/s"] {
                head.push(format!("{label} {f}"));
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
                runs_of(eval)
            ),
            &table(&head, &rows),
        );
    }

    maps
}

/// Every trajectory, as a grid of (map, controller).
fn trajectories(page: &mut Page, table2: &[Sim], eval: &[Sim], maps: &[String]) {
    let all_maps: Vec<(String, &[Sim])> = ["a", "b", "c"]
        .iter()
        .map(|m| (m.to_string(), table2))
        .chain(maps.iter().map(|m| (m.clone(), eval)))
        .collect();
    let mut grid = String::from(
        "<p class=\"legend\"><span>blue: the runs (run 0 dark)</span><span style=\"color:#d62728\">✕ collision</span><span style=\"color:#ff7f0e\">■ ended without completing</span><span style=\"color:#2ca02c\">● start</span></p>",
    );
    // A column per controller, within a 1280 px window.
    let map_px = (1120.0 / CONTROLLERS.len() as f64).min(300.0);
    let _ = write!(
        grid,
        "<div class=\"grid\" style=\"grid-template-columns:70px repeat({},1fr)\"><div></div>",
        CONTROLLERS.len()
    );
    for (label, _, _) in CONTROLLERS {
        let _ = write!(grid, "<div class=\"h\">{label}</div>");
    }
    for (m, sims) in &all_maps {
        let _ = write!(grid, "<div class=\"h\">{}</div>", esc(m));
        for ((label, _, _), sim) in CONTROLLERS.iter().zip(sims.iter()) {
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

/// The refinement's own page, and the files.
fn refinement_and_files(dir: &Path, page: &mut Page) {
    if page
        .read::<RefineReport>(&dir.join("refine/refine.json"), "refinement")
        .is_some()
    {
        let mut sub = Page::default();
        super::refine::page(&dir.join("refine"), &mut sub);
        page.notes.extend(sub.notes);
        page.section("The refinement", &sub.body);
    }
    let files = [
        "learn/rules.json",
        "learn/learn.json",
        "refine/rules.json",
        "refine/refine.json",
    ]
    .iter()
    .filter(|f| dir.join(f).is_file())
    .map(|f| format!("<li><a href=\"{f}\">{f}</a></li>"))
    .collect::<String>();
    page.section("Files", &format!("<ul>{files}</ul>"));
}
