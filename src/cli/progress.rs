//! How a long run shows it is working: a progress bar on a terminal, and
//! a line on stderr at most every [`LINE_EVERY`] when stderr is a pipe or
//! a file (a log), so that a run piped to a log is not silent for
//! minutes; nothing under `--quiet`.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::Failure;

/// The least time between two progress lines on a stderr that is not a
/// terminal.
pub const LINE_EVERY: Duration = Duration::from_secs(2);

/// A run's progress over `len` steps of `what` ("examples covered",
/// "generations", "points").
#[derive(Debug)]
pub struct Progress {
    bar: ProgressBar,
    /// Lines instead of a bar (stderr is no terminal, and not quiet).
    lines: Option<Mutex<Lines>>,
}

/// What the lines have shown.
#[derive(Debug)]
struct Lines {
    what: String,
    len: u64,
    pos: u64,
    message: String,
    began: Instant,
    /// When the last line was said (`None`: none yet).
    said_at: Option<Instant>,
}

impl Lines {
    /// Whether a line is due at `now`: the first at once, then one at
    /// most every [`LINE_EVERY`].
    fn due(&self, now: Instant) -> bool {
        self.said_at
            .is_none_or(|t| now.saturating_duration_since(t) >= LINE_EVERY)
    }

    /// The line at `now`.
    fn line(&self, now: Instant) -> String {
        let mut s = format!(
            "[{:.0} s] {}/{} {}",
            now.saturating_duration_since(self.began).as_secs_f64(),
            self.pos,
            self.len,
            self.what
        );
        if !self.message.is_empty() {
            s.push_str(" · ");
            s.push_str(&self.message);
        }
        s
    }
}

impl Progress {
    /// A bar on a terminal, lines on any other stderr, nothing when `quiet`.
    pub fn new(quiet: bool, len: u64, what: &str) -> Result<Self, Failure> {
        let terminal = std::io::stderr().is_terminal();
        let bar = if quiet || !terminal {
            ProgressBar::hidden()
        } else {
            ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr())
        };
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{{elapsed_precise}} [{{bar:30}}] {{pos}}/{{len}} {what}, ~{{eta}} left · {{msg}}"
            ))
            .map_err(|e| anyhow::anyhow!("progress template: {e}"))?
            .progress_chars("=> "),
        );
        let lines = (!quiet && !terminal).then(|| {
            Mutex::new(Lines {
                what: what.to_string(),
                len,
                pos: 0,
                message: String::new(),
                began: Instant::now(),
                said_at: None,
            })
        });
        Ok(Self { bar, lines })
    }

    /// Updates the lines' state with `change`, and says a line if one is due.
    fn update(&self, change: impl FnOnce(&mut Lines)) {
        let Some(lines) = &self.lines else { return };
        let Ok(mut l) = lines.lock() else { return };
        change(&mut l);
        let now = Instant::now();
        if l.due(now) {
            l.said_at = Some(now);
            fuzzy_irl::say!("{}", l.line(now));
        }
    }

    /// Sets the steps done.
    pub fn set_position(&self, pos: u64) {
        self.bar.set_position(pos);
        self.update(|l| l.pos = pos);
    }

    /// One more step done.
    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
        self.update(|l| l.pos += n);
    }

    /// Sets the message after the count (a line shows it with the next
    /// step: set it first).
    pub fn set_message(&self, message: String) {
        if let Some(Ok(mut l)) = self.lines.as_ref().map(Mutex::lock) {
            l.message.clone_from(&message);
        }
        self.bar.set_message(message);
    }

    /// Restarts the bar's estimate of the time left (steps done before
    /// it, by an earlier run, took no time now).
    pub fn reset_eta(&self) {
        self.bar.reset_eta();
    }

    /// Removes the bar: the run is done.
    pub fn finish_and_clear(&self) {
        self.bar.finish_and_clear();
    }

    /// Leaves the bar as it is: the run failed.
    pub fn abandon(&self) {
        self.bar.abandon();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_is_due_at_once_then_at_most_every_two_seconds() {
        let t0 = Instant::now();
        let mut l = Lines {
            what: "generations".into(),
            len: 10,
            pos: 3,
            message: "best 2/3 runs".into(),
            began: t0,
            said_at: None,
        };
        assert!(l.due(t0), "the first line comes at once");
        l.said_at = Some(t0);
        for ms in [0, 1, 500, 1999] {
            assert!(!l.due(t0 + Duration::from_millis(ms)), "{ms} ms");
        }
        assert!(l.due(t0 + LINE_EVERY));
        assert_eq!(
            l.line(t0 + Duration::from_secs(5)),
            "[5 s] 3/10 generations · best 2/3 runs"
        );
    }
}
