//! Tests that need root (network namespaces, tmpfs mounts): whether this
//! machine lets them run, decided by the syscall's own error, and what a
//! test does when it cannot.
//!
//! A probe child (`true`) makes, before it execs, what the test needs: a
//! network namespace (`unshare(CLONE_NEWNET)`), or a private mount
//! namespace with a tmpfs mounted in it (`unshare(CLONE_NEWNS)`,
//! `mount("tmpfs")`); the child's namespaces go with it. Only EPERM,
//! EACCES or ENOSYS from those calls (no privilege, or a kernel without
//! them), or a missing tool (`ip`, `mount`, `unshare`), make a test
//! skip; any other error, and any failure after a probe that succeeded,
//! is the test's failure.
//!
//! A skip says `skipped: <test>: <reason>` on stdout (the terminal's, not
//! the test harness's capture, so `cargo test` shows it). Under
//! [`REQUIRE_ENV`] (`.ci/run` sets it, as root) a skip is a failure with
//! the same reason. Each privileged test that runs appends its name to
//! the file named by [`LOG_ENV`], if set, so `.ci/run` can say how many
//! ran.

use std::io::Write;
use std::os::unix::process::CommandExt;

/// Set to 1: a privileged test that cannot run fails instead of skipping.
pub const REQUIRE_ENV: &str = "FUZZY_IRL_REQUIRE_PRIVILEGED";
/// A file each privileged test that ran appends `ran <test>` to, and each
/// skipped one `skipped <test>: <reason>`.
pub const LOG_ENV: &str = "FUZZY_IRL_PRIVILEGED_LOG";

/// What a test needs of the kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    /// Network namespaces and `ip netns` (the across-hosts tests).
    NetworkNamespaces,
    /// A tmpfs mounted in a mount namespace (a full disk, a full
    /// `/dev/shm`), and the `mount`/`unshare` tools.
    Mounts,
}

/// Whether the test calling it (named by its thread, as the harness names
/// it) can run: true if so (and logged as run); false after saying why it
/// is skipped; a failure under [`REQUIRE_ENV`].
pub fn can_run(need: Need) -> bool {
    let test = std::thread::current()
        .name()
        .unwrap_or("a privileged test")
        .to_string();
    match probe(need) {
        Ok(()) => {
            log(&format!("ran {test}"));
            true
        }
        Err(why) => {
            if std::env::var(REQUIRE_ENV).is_ok_and(|v| v == "1") {
                panic!("{test} cannot run here and {REQUIRE_ENV}=1: {why}");
            }
            // Past the harness's capture: the terminal shows it.
            let _ = writeln!(std::io::stdout(), "skipped: {test}: {why}");
            log(&format!("skipped {test}: {why}"));
            false
        }
    }
}

/// Appends `line` to the [`LOG_ENV`] file, if one is named.
fn log(line: &str) {
    let Some(path) = std::env::var_os(LOG_ENV) else {
        return;
    };
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .unwrap_or_else(|e| panic!("{LOG_ENV} {}: {e}", path.to_string_lossy()));
    // One write per line: lines of tests running at once never mix.
    f.write_all(format!("{line}\n").as_bytes())
        .unwrap_or_else(|e| panic!("{LOG_ENV} {}: {e}", path.to_string_lossy()));
}

/// `Ok` if what `need` asks can be made here; otherwise the reason to
/// skip. Panics on an error that is not a lack of privilege or support.
fn probe(need: Need) -> Result<(), String> {
    let tools: &[&str] = match need {
        Need::NetworkNamespaces => &["ip"],
        Need::Mounts => &["mount", "umount", "unshare"],
    };
    for tool in tools {
        if !on_path(tool) {
            return Err(format!("no `{tool}` on PATH"));
        }
    }
    let (calls, root, shm, tmpfs, size) = (
        match need {
            Need::NetworkNamespaces => "unshare(CLONE_NEWNET)",
            Need::Mounts => "unshare(CLONE_NEWNS) and mount(tmpfs)",
        },
        c"/",
        c"/dev/shm",
        c"tmpfs",
        c"size=64k",
    );
    let mut probe = std::process::Command::new("true");
    // SAFETY: between fork and exec the closure makes only syscalls
    // (unshare, mount) on data prepared before the fork, and allocates
    // nothing; std hands the errno of an `Err` to the parent.
    unsafe {
        probe.pre_exec(move || {
            let done = match need {
                Need::NetworkNamespaces => libc::unshare(libc::CLONE_NEWNET) == 0,
                Need::Mounts => {
                    let none = std::ptr::null();
                    libc::unshare(libc::CLONE_NEWNS) == 0
                        && libc::mount(
                            none,
                            root.as_ptr(),
                            none,
                            libc::MS_REC | libc::MS_PRIVATE,
                            std::ptr::null(),
                        ) == 0
                        && libc::mount(
                            tmpfs.as_ptr(),
                            shm.as_ptr(),
                            tmpfs.as_ptr(),
                            0,
                            size.as_ptr().cast(),
                        ) == 0
                }
            };
            if done {
                Ok(())
            } else {
                Err(std::io::Error::last_os_error())
            }
        });
    }
    match probe.status() {
        Ok(s) if s.success() => Ok(()),
        Ok(s) => panic!("the privilege probe `true` exited with {s}"),
        Err(e) => match e.raw_os_error() {
            Some(code) if [libc::EPERM, libc::EACCES, libc::ENOSYS].contains(&code) => {
                Err(format!("{calls}: {e}"))
            }
            _ => panic!("the privilege probe ({calls}) failed for another reason: {e}"),
        },
    }
}

/// Whether `tool` is an executable file in a folder of `PATH`.
fn on_path(tool: &str) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::env::var_os("PATH").is_some_and(|path| {
        std::env::split_paths(&path).any(|dir| {
            std::fs::metadata(dir.join(tool))
                .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        })
    })
}
