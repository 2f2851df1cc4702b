//! Log lines on stderr, each written whole.
//!
//! std's `eprintln!` writes every formatted piece with its own `write`
//! (`"fault: pid "`, then the number, then the rest), so when processes
//! share one stderr pipe (a coordinator and the workers it starts) their
//! lines can splice into one another and a reader loses, say, the pid
//! after "fault: pid ". [`say!`](crate::say) formats the line first and
//! writes it with one `write`, which a pipe keeps whole below `PIPE_BUF`
//! (4096 bytes on Linux).

use std::io::Write;

/// Writes `line` and a newline to stderr in one `write` (errors ignored,
/// as `eprintln!` would panic on them instead).
pub fn line(mut line: String) {
    line.push('\n');
    let _ = std::io::stderr().lock().write_all(line.as_bytes());
}

/// `eprintln!` whose line reaches stderr in one piece (see [`crate::say`]
/// the module).
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::say::line(::std::format!($($arg)*))
    };
}
