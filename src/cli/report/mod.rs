//! `report.html`: one self-contained page of what a `reproduce`, `study`
//! or `refine` folder holds, plots first and tables beside them (inline
//! SVG and CSS; no script, no network). `reproduce`, `study` and `refine`
//! write it when they end, also when they fail or are stopped (the page
//! then says so and shows what exists); `fuzzy-irl report DIR` writes it
//! again from the files.
//!
//! Every number a table shows comes from a file of the folder, and each
//! such cell names where in a `data-key` attribute (`FOLDER/ENV/FIELD` for
//! a `metrics.json`, `study/DELTA/SEED/FIELD`, `refine/…`), so a test can
//! check the page against the files.

mod plot;
mod refine;
mod reproduce;
mod study;

use std::fmt::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;

use super::{Failure, usage_msg};
use fuzzy_irl::files::write_atomic;

/// File name of the page inside its folder.
pub const REPORT_FILE: &str = "report.html";

/// The flags of `report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// A folder written by `reproduce`, `study` or `refine` (whole or in
    /// part: a run that failed or was stopped).
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// Print only warnings and errors: no progress bar, summary, table or listing.
    #[arg(long)]
    quiet: bool,
}

/// What made the folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `fuzzy-irl reproduce`.
    Reproduce,
    /// `fuzzy-irl study`.
    Study,
    /// `fuzzy-irl refine`.
    Refine,
}

impl Kind {
    /// The kind of folder `dir` is, from the files in it.
    fn of(dir: &Path) -> Option<Self> {
        if dir.join("study.json").is_file() || dir.join("points").is_dir() {
            Some(Self::Study)
        } else if dir.join("refine.json").is_file() || dir.join("pass-1").is_dir() {
            Some(Self::Refine)
        } else if ["learn", "refine", "simulate", "evaluation"]
            .iter()
            .any(|d| dir.join(d).is_dir())
        {
            Some(Self::Reproduce)
        } else {
            None
        }
    }
}

/// How the run that made the folder ended.
#[derive(Debug, Clone)]
pub enum Ending {
    /// It finished.
    Done,
    /// It failed or was stopped, for this reason; the page shows what exists.
    Failed(String),
    /// Unknown: the page is written again from the files.
    FromFiles,
}

impl Ending {
    /// The ending of a command that returned `result`.
    pub fn of<T>(result: &Result<T, Failure>) -> Self {
        match result {
            Ok(_) => Self::Done,
            Err(f) if fuzzy_irl::interrupt::requested() => {
                Self::Failed(format!("stopped by a signal: {:#}", f.error))
            }
            Err(f) => Self::Failed(format!("{:#}", f.error)),
        }
    }
}

/// Runs `fuzzy-irl report DIR`.
pub fn run(args: ReportArgs) -> Result<(), Failure> {
    if !args.dir.exists() {
        return Err(usage_msg(format!("{}: no such folder", args.dir.display())));
    }
    if !args.dir.is_dir() {
        return Err(usage_msg(format!(
            "{}: is a file, expected a folder written by reproduce, study or refine",
            args.dir.display()
        )));
    }
    let kind = Kind::of(&args.dir).ok_or_else(|| {
        usage_msg(format!(
            "{}: expected a folder written by reproduce, study or refine (with learn/, study.json or refine.json in it)",
            args.dir.display()
        ))
    })?;
    let path = write(&args.dir, kind, &Ending::FromFiles)?;
    if !args.quiet {
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Writes `dir/report.html` for a folder of `kind`, and returns its path.
pub fn write(dir: &Path, kind: Kind, ending: &Ending) -> Result<PathBuf, Failure> {
    let mut page = Page::default();
    if let Ending::Failed(why) = ending {
        page.notes.push(format!(
            "This run did not finish ({why}); the page shows what it had written."
        ));
    }
    match kind {
        Kind::Reproduce => reproduce::page(dir, &mut page),
        Kind::Study => study::page(dir, &mut page),
        Kind::Refine => refine::page(dir, &mut page),
    }
    let path = dir.join(REPORT_FILE);
    write_atomic(&path, page.html().as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}

/// The reports a stop signal writes before the process ends at once (a
/// run in this process holds nothing to clean up, so the signal handler
/// ends it without unwinding): one per command under way, innermost last.
static ON_SIGNAL: std::sync::Mutex<Vec<(PathBuf, Kind)>> = std::sync::Mutex::new(Vec::new());

/// Writes the report of every command under way, saying it was stopped;
/// called by the signal handler just before the process ends. Never
/// blocks: if the list is being changed at that instant, nothing is
/// written (`fuzzy-irl report DIR` writes it later).
pub fn on_signal() {
    let Ok(under_way) = ON_SIGNAL.try_lock() else {
        return;
    };
    for (dir, kind) in under_way.iter().rev() {
        if dir.is_dir() {
            let _ = write(dir, *kind, &Ending::Failed("stopped by a signal".into()));
        }
    }
}

/// Runs `command`, then writes its report (also when it failed, or is
/// stopped by a signal while it runs: [`on_signal`]), saying on stderr
/// (never failing the command) when it cannot; returns the command's
/// result. A usage error (exit 2) writes nothing, as it promises.
pub fn after<T>(
    dir: &Path,
    kind: Kind,
    quiet: bool,
    command: impl FnOnce() -> Result<T, Failure>,
) -> Result<T, Failure> {
    if let Ok(mut v) = ON_SIGNAL.lock() {
        v.push((dir.to_path_buf(), kind));
    }
    let made_dir = !dir.exists();
    let result = command();
    if let Ok(mut v) = ON_SIGNAL.lock() {
        v.pop();
    }
    if result.is_err() {
        // A run that failed before writing anything leaves no folder.
        crate::cli::undo_unstarted(dir, made_dir, &[]);
    }
    let usage_error = matches!(&result, Err(f) if f.code == 2);
    if !usage_error && dir.is_dir() {
        match write(dir, kind, &Ending::of(&result)) {
            Ok(path) if !quiet => println!("wrote {}", path.display()),
            Ok(_) => {}
            Err(e) => fuzzy_irl::say!("warning: no {REPORT_FILE}: {:#}", e.error),
        }
    }
    result
}

/// A page being built: its title, notes (missing files, a failed run),
/// and body.
#[derive(Debug, Default)]
pub(super) struct Page {
    pub(super) title: String,
    pub(super) notes: Vec<String>,
    pub(super) body: String,
}

impl Page {
    /// A JSON file of the folder as the report struct `T` it holds, or
    /// `None` (noted as missing, or not such a file, with `what` it
    /// would have shown).
    pub(super) fn read<T: serde::de::DeserializeOwned>(
        &mut self,
        path: &Path,
        what: &str,
    ) -> Option<T> {
        let Ok(bytes) = std::fs::read(path) else {
            self.notes
                .push(format!("{} is missing: no {what}.", path.display()));
            return None;
        };
        match serde_json::from_slice(&bytes) {
            Ok(v) => Some(v),
            Err(e) => {
                self.notes.push(format!(
                    "{} cannot be read ({e}): no {what}.",
                    path.display()
                ));
                None
            }
        }
    }

    /// Appends a section with a heading.
    pub(super) fn section(&mut self, heading: &str, html: &str) {
        let _ = write!(
            self.body,
            "<section><h2>{}</h2>{html}</section>",
            esc(heading)
        );
    }

    /// The whole page.
    fn html(&self) -> String {
        let notes: String = self
            .notes
            .iter()
            .map(|n| format!("<p class=\"note\">{}</p>", esc(n)))
            .collect();
        format!(
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width\"><title>{t}</title><style>{CSS}</style></head><body><header><h1>{t}</h1><p class=\"by\">fuzzy-irl {v}</p></header>{notes}{b}</body></html>\n",
            t = esc(&self.title),
            v = env!("CARGO_PKG_VERSION"),
            b = self.body
        )
    }
}

/// The page's style.
const CSS: &str = "body{font:14px/1.4 system-ui,sans-serif;margin:1.5em auto;max-width:1400px;padding:0 1em;color:#222}\
h1{font-size:1.5em;margin:0}h2{font-size:1.15em;border-bottom:1px solid #ccc;margin-top:1.6em}.by{color:#777;margin:0}\
.note{background:#fff4d6;border-left:4px solid #e0a800;padding:.4em .8em}\
.wide{overflow-x:auto;max-width:100%}table{border-collapse:collapse;margin:.5em 0;font-variant-numeric:tabular-nums}th,td{border:1px solid #ddd;padding:2px 7px;text-align:right}\
th{background:#f3f3f3}td.l,th.l{text-align:left}tr.paper td{color:#666;font-style:italic}td.bad{background:#fde2e2}td.good{background:#e3f5e1}\
.plots{display:flex;flex-wrap:wrap;gap:12px}figure{margin:0;max-width:430px}figcaption{font-size:12px;color:#444}.grid{display:grid;gap:6px;align-items:start}.grid .h{font-weight:600;text-align:center}\
.cell{border:1px solid #e4e4e4;padding:2px}.cell p{margin:0;font-size:12px;color:#444}\
svg text{font:11px system-ui,sans-serif;fill:#333}.pt{text-anchor:middle;font-weight:600}.tx{text-anchor:middle}.ty{text-anchor:end}.ax{text-anchor:middle}.lg{font-size:10px}.empty{text-anchor:middle;fill:#999}\
.frame{fill:none;stroke:#999}.grid line,line.grid{stroke:#eee}\
.wall{fill:none;stroke:#222;stroke-width:1.5}.run{fill:none;stroke:#1f77b4;stroke-opacity:.25;stroke-width:1}.run0{fill:none;stroke:#1f77b4;stroke-width:1.3}\
.hit{stroke:#d62728;stroke-width:2}.unfinished{fill:#ff7f0e}.start{fill:#2ca02c}.legend span{margin-right:1.2em}";

/// `s` with HTML's special characters escaped.
pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A table cell: its text, and (for a number from a file) where it came
/// from.
#[derive(Debug, Clone)]
pub(super) struct Cell {
    pub(super) text: String,
    pub(super) key: Option<String>,
    pub(super) class: &'static str,
}

impl Cell {
    /// A text cell, left-aligned.
    pub(super) fn text(s: impl Into<String>) -> Self {
        Self {
            text: s.into(),
            key: None,
            class: "l",
        }
    }

    /// A number with `decimals`, from `key` ("-" when missing).
    pub(super) fn num(v: Option<f64>, decimals: usize, key: String) -> Self {
        match v {
            Some(v) if v.is_finite() => Self {
                text: format!("{v:.decimals$}"),
                key: Some(key),
                class: "",
            },
            _ => Self {
                text: "-".into(),
                key: None,
                class: "",
            },
        }
    }

    /// The same cell marked good or bad.
    pub(super) fn mark(mut self, good: Option<bool>) -> Self {
        self.class = match good {
            Some(true) => "good",
            Some(false) => "bad",
            None => self.class,
        };
        self
    }
}

/// A table with a header row; `paper_rows` are drawn as the paper's. A
/// table wider than the page scrolls sideways in its own box.
pub(super) fn table(head: &[&str], rows: &[(bool, Vec<Cell>)]) -> String {
    let mut t = String::from("<div class=\"wide\"><table><thead><tr>");
    for (i, h) in head.iter().enumerate() {
        let _ = write!(
            t,
            "<th{}>{}</th>",
            if i == 0 { " class=\"l\"" } else { "" },
            esc(h)
        );
    }
    t.push_str("</tr></thead><tbody>");
    for (paper, cells) in rows {
        t.push_str(if *paper {
            "<tr class=\"paper\">"
        } else {
            "<tr>"
        });
        for c in cells {
            let key = c
                .key
                .as_ref()
                .map(|k| format!(" data-key=\"{}\"", esc(k)))
                .unwrap_or_default();
            let class = if c.class.is_empty() {
                String::new()
            } else {
                format!(" class=\"{}\"", c.class)
            };
            let _ = write!(t, "<td{class}{key}>{}</td>", esc(&c.text));
        }
        t.push_str("</tr>");
    }
    t.push_str("</tbody></table></div>");
    t
}
