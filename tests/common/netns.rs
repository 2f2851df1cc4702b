//! Two "hosts" on one machine, for the across-hosts tests and the
//! scaling bench: network namespaces joined by veth pairs, each process
//! tree run in a private mount namespace with its own `/dev/shm` and
//! `/tmp/iceoryx2`. Needs root and `ip netns`; everything made is deleted
//! on drop.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Stdio};

/// Two "hosts": namespaces `a` (the coordinator's, address `a_ip`) and `b`
/// (the workers'), with veth ends `dev_a` and `dev_b`. Deleted on drop.
pub struct Hosts {
    /// The coordinator's namespace.
    pub a: String,
    /// The workers' namespace.
    pub b: String,
    /// b's end of the a–b link.
    pub dev_b: String,
    /// a's address on the a–b link.
    pub a_ip: String,
    /// A third host linked to a only (see [`Hosts::add_third`]): its
    /// namespace and a's end of that link.
    pub third: Option<(String, String)>,
}

/// Runs `ip args`; its stderr as the error.
pub fn ip(args: &[&str]) -> Result<(), String> {
    let o = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip: {e}"))?;
    if o.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&o.stderr).trim()
        ))
    }
}

impl Hosts {
    /// Makes the two namespaces and their link, or says why not.
    pub fn make(tag: &str) -> Result<Self, String> {
        // Names unique per test and process (veth names: 15 bytes at most).
        let n = std::process::id() % 10_000;
        let hosts = Self {
            a: format!("fz{tag}a{n}"),
            b: format!("fz{tag}b{n}"),
            dev_b: format!("fz{tag}vb{n}"),
            a_ip: format!("10.213.{}.1", n % 250),
            third: None,
        };
        let dev_a = format!("fz{tag}va{n}");
        let b_ip = format!("10.213.{}.2", n % 250);
        ip(&["netns", "add", &hosts.a])?;
        // From here on, drop removes what was made.
        ip(&["netns", "add", &hosts.b])?;
        ip(&[
            "link",
            "add",
            &dev_a,
            "type",
            "veth",
            "peer",
            "name",
            &hosts.dev_b,
        ])?;
        ip(&["link", "set", &dev_a, "netns", &hosts.a])?;
        ip(&["link", "set", &hosts.dev_b, "netns", &hosts.b])?;
        ip(&[
            "-n",
            &hosts.a,
            "addr",
            "add",
            &format!("{}/24", hosts.a_ip),
            "dev",
            &dev_a,
        ])?;
        ip(&[
            "-n",
            &hosts.b,
            "addr",
            "add",
            &format!("{b_ip}/24"),
            "dev",
            &hosts.dev_b,
        ])?;
        for (ns, dev) in [(&hosts.a, &dev_a), (&hosts.b, &hosts.dev_b)] {
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
            ip(&["-n", ns, "link", "set", dev, "up"])?;
        }
        Ok(hosts)
    }

    /// Adds host c, linked to host a alone by a veth pair of its own
    /// (another subnet, c's default route through a), so that c reaches
    /// the coordinator's address on a but never b directly.
    pub fn add_third(&mut self, tag: &str) -> Result<String, String> {
        let n = std::process::id() % 10_000;
        let c = format!("fz{tag}c{n}");
        let dev_ac = format!("fz{tag}vac{n}");
        let dev_c = format!("fz{tag}vc{n}");
        let (ac_ip, c_ip) = (
            format!("10.214.{}.1", n % 250),
            format!("10.214.{}.2", n % 250),
        );
        ip(&["netns", "add", &c])?;
        // From here on, drop removes it.
        self.third = Some((c.clone(), dev_ac.clone()));
        ip(&[
            "link", "add", &dev_ac, "type", "veth", "peer", "name", &dev_c,
        ])?;
        ip(&["link", "set", &dev_ac, "netns", &self.a])?;
        ip(&["link", "set", &dev_c, "netns", &c])?;
        ip(&[
            "-n",
            &self.a,
            "addr",
            "add",
            &format!("{ac_ip}/24"),
            "dev",
            &dev_ac,
        ])?;
        ip(&[
            "-n",
            &c,
            "addr",
            "add",
            &format!("{c_ip}/24"),
            "dev",
            &dev_c,
        ])?;
        ip(&["-n", &self.a, "link", "set", &dev_ac, "up"])?;
        ip(&["-n", &c, "link", "set", "lo", "up"])?;
        ip(&["-n", &c, "link", "set", &dev_c, "up"])?;
        ip(&["-n", &c, "route", "add", "default", "via", &ac_ip])?;
        Ok(c)
    }

    /// `program args` inside namespace `ns`, in a private mount namespace
    /// with its own tmpfs on `/dev/shm` and `/tmp/iceoryx2`; the process
    /// keeps the child's pid (every step execs).
    pub fn command(ns: &str, program: &Path, args: &[String]) -> Command {
        Self::command_in(ns, program, args, false)
    }

    /// [`Hosts::command`], and also in a pid namespace of its own, as in a
    /// container: `program` is pid 1 there. The returned command's process
    /// (`unshare`) is its parent; when it dies, `program` is killed too
    /// (`--kill-child`), so a guard that kills it by pid ends both.
    pub fn command_own_pids(ns: &str, program: &Path, args: &[String]) -> Command {
        Self::command_in(ns, program, args, true)
    }

    fn command_in(ns: &str, program: &Path, args: &[String], own_pids: bool) -> Command {
        let mut c = Command::new("ip");
        c.args([
            "netns",
            "exec",
            ns,
            "unshare",
            "--mount",
            "--propagation",
            "private",
        ]);
        if own_pids {
            c.args(["--pid", "--kill-child"]);
        }
        c.args([
            "sh",
            "-c",
            "mount -t tmpfs tmpfs /dev/shm && mkdir -p /tmp/iceoryx2 && \
                 mount -t tmpfs tmpfs /tmp/iceoryx2 && exec \"$@\"",
            "sh",
        ])
        .arg(program)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
        c
    }

    /// Bytes received on host b's end of the link.
    pub fn rx_bytes_b(&self) -> u64 {
        rx_bytes(&self.b, &self.dev_b)
    }
}

/// Bytes received on interface `dev` of namespace `ns`.
pub fn rx_bytes(ns: &str, dev: &str) -> u64 {
    let o = Command::new("ip")
        .args(["-n", ns, "-s", "link", "show", dev])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    // "    RX:  bytes packets ..." then the numbers on the next line.
    let mut lines = text.lines();
    while let Some(l) = lines.next() {
        if l.trim_start().starts_with("RX:") {
            return lines
                .next()
                .and_then(|n| n.split_whitespace().next())
                .and_then(|n| n.parse().ok())
                .unwrap_or(0);
        }
    }
    0
}

impl Drop for Hosts {
    fn drop(&mut self) {
        // Deleting a namespace deletes the veth end inside it, and so the pair.
        let _ = ip(&["netns", "del", &self.a]);
        let _ = ip(&["netns", "del", &self.b]);
        if let Some((c, _)) = &self.third {
            let _ = ip(&["netns", "del", c]);
        }
    }
}

/// The flags of a one-thread `fuzzy-irl-worker` started by hand that
/// joins run `run_id` over Zenoh at `endpoint` with the key in `key`,
/// quietly (the benches' workers on the other "host").
pub fn zenoh_worker_args(run_id: &str, endpoint: &str, key: &Path) -> Vec<String> {
    let key = key.display().to_string();
    [
        "--run-id",
        run_id,
        "--transport",
        "zenoh",
        "--connect",
        endpoint,
        "--key-file",
        &key,
        "--threads",
        "1",
        "--quiet",
    ]
    .map(String::from)
    .to_vec()
}
