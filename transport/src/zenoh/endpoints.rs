//! Endpoints and configuration files: checked for the command line before
//! anything is written (`check_endpoint`, `check_listen_endpoint`,
//! `check_config_file`, Zenoh's complaints tidied by `tidy_config_error`),
//! where a coordinator listens (`listen_endpoints`, `file_listen_endpoint`)
//! and each session's configuration (`session_config`).

use super::*;

/// Where a process's session connects.
#[derive(Debug, Clone, Default)]
pub struct ZenohEndpoint {
    /// The coordinator's listen endpoint, or the worker's connect endpoint
    /// (Zenoh's locator syntax, `tcp/HOST:PORT`).
    pub endpoint: Option<String>,
    /// A Zenoh configuration file to start from.
    pub config_file: Option<std::path::PathBuf>,
}

/// Checks an endpoint's syntax (`tcp/HOST:PORT`), for the CLI's flags.
///
/// Only `tcp/…` is accepted: this build carries Zenoh's TCP transport
/// alone (Zenoh 1.10.2's TLS link drops links under two-way traffic,
/// zenoh issue #2557; `docs/distributed.md` gives a tunnel for confidentiality).
pub fn check_endpoint(endpoint: &str) -> Result<(), String> {
    let parsed = endpoint
        .parse::<zenoh::config::EndPoint>()
        .map_err(|e| format!("expected an endpoint such as tcp/10.0.0.1:7447: {e}"))?;
    match parsed.protocol().as_str() {
        "tcp" => Ok(()),
        other => Err(format!(
            "expected a tcp/HOST:PORT endpoint: this build has Zenoh's TCP transport only, \
             not {other:?} (for confidentiality, carry the TCP in an SSH tunnel or WireGuard: \
             docs/distributed.md, \"Across hosts with Zenoh\")"
        )),
    }
}

/// Checks, before anything is written, that a coordinator can listen on
/// `endpoint`: a `tcp/HOST:PORT` whose host resolves and whose address
/// this host can bind now (the listener is closed at once).
pub fn check_listen_endpoint(endpoint: &str) -> Result<(), String> {
    check_endpoint(endpoint)?;
    let (listen, _) = listen_endpoints(Some(endpoint)).map_err(|e| match e {
        RemoteError::Setup(why) => why,
        other => other.to_string(),
    })?;
    let Some(addr) = listen.strip_prefix("tcp/") else {
        return Ok(());
    };
    // `HOST:PORT`, an IPv6 host in brackets, as the socket API reads it.
    use std::net::ToSocketAddrs;
    let addrs: Vec<_> = addr
        .to_socket_addrs()
        .map_err(|e| format!("cannot resolve the host of {endpoint}: {e}"))?
        .collect();
    let first = addrs
        .first()
        .ok_or_else(|| format!("the host of {endpoint} has no address"))?;
    std::net::TcpListener::bind(first)
        .map(drop)
        .map_err(|e| format!("cannot listen on {first}: {e}"))
}

/// Checks that Zenoh accepts a configuration file, for the CLI's flags;
/// the error is Zenoh's message, with the file's line and column where it
/// gives them ([`tidy_config_error`]).
pub fn check_config_file(path: &Path) -> Result<(), String> {
    load_config_file(path).map(|_| ())
}

/// Zenoh's configuration file `path`, or Zenoh's reason, tidied.
fn load_config_file(path: &Path) -> Result<Config, String> {
    Config::from_file(path).map_err(|e| tidy_config_error(&e.to_string()))
}

/// A Zenoh error's text without the place in Zenoh's sources it names
/// (`… at /root/.cargo/registry/…/orchestrator.rs:447.`): a path of the
/// machine the binary was built on, which tells a user nothing.
pub fn without_location(raw: &str) -> String {
    let mut text = raw.trim_end().trim_end_matches('.').to_string();
    if let Some(at) = text.rfind(" at ")
        && text[at + 4..].contains(".rs:")
        && !text[at + 4..].contains(' ')
    {
        text.truncate(at);
    }
    text.trim_end().to_string()
}

/// Zenoh's error about a configuration file, without the source location
/// in Zenoh's crate that it appends (` at /…/zenoh-config-…/src/lib.rs:N.`)
/// and with a JSON5 error's `Message { msg: "…", location: Some(Location
/// { line: L, column: C }) }` written as `line L, column C: …`.
pub fn tidy_config_error(raw: &str) -> String {
    let text = without_location(raw);
    let Some(start) = text.find("Message { msg: \"") else {
        return text.trim().to_string();
    };
    let rest = &text[start + "Message { msg: \"".len()..];
    let (msg, tail) = rest.split_once("\", location: ").unwrap_or((rest, ""));
    let number = |key: &str| {
        tail.split_once(key).and_then(|(_, t)| {
            t.trim_start()
                .split(|c: char| !c.is_ascii_digit())
                .next()
                .filter(|n| !n.is_empty())
                .map(str::to_string)
        })
    };
    let prefix = text[..start].trim();
    let place = match (number("line:"), number("column:")) {
        (Some(l), Some(c)) => format!("line {l}, column {c}: "),
        (Some(l), None) => format!("line {l}: "),
        _ => String::new(),
    };
    let msg = msg.replace("\\\"", "\"");
    if prefix.is_empty() {
        format!("{place}{msg}")
    } else {
        format!("{prefix} {place}{msg}")
    }
}

/// The first `tcp/…` endpoint a Zenoh configuration file tells a router
/// to listen on (`listen.endpoints`, a list or per mode), if any: a
/// coordinator given a file but no `--listen` listens there, and the
/// workers it starts connect there.
pub fn file_listen_endpoint(path: &Path) -> Result<Option<String>, String> {
    let c = load_config_file(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let Ok(text) = c.get_json("listen/endpoints") else {
        return Ok(None);
    };
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let list = match &value {
        serde_json::Value::Object(per_mode) => per_mode.get("router").cloned(),
        v => Some(v.clone()),
    };
    Ok(list
        .and_then(|l| l.as_array().cloned())
        .unwrap_or_default()
        .iter()
        .filter_map(serde_json::Value::as_str)
        .find(|e| e.starts_with("tcp/"))
        .map(str::to_string))
}

/// The session configuration of a coordinator (`router`, listening) or a
/// worker (`client`, connecting; it listens nowhere, whatever a shared
/// file says, so it cannot take its coordinator's port).
///
/// Zenoh's own log goes to stderr when `RUST_LOG` says so (for instance
/// `RUST_LOG=zenoh=debug`); without it Zenoh logs nothing.
pub(super) fn session_config(coordinator: bool, at: &ZenohEndpoint) -> Result<Config, RemoteError> {
    static LOG: std::sync::Once = std::sync::Once::new();
    LOG.call_once(zenoh::try_init_log_from_env);
    let mut c = match &at.config_file {
        Some(path) => load_config_file(path)
            .map_err(|e| RemoteError::Setup(format!("{}: {e}", path.display())))?,
        None => {
            let mut c = Config::default();
            c.insert_json5("scouting/multicast/enabled", "false")
                .map_err(zerr)?;
            c
        }
    };
    let mode = if coordinator { "router" } else { "client" };
    c.insert_json5("mode", &format!("\"{mode}\""))
        .map_err(zerr)?;
    if !coordinator {
        c.insert_json5("listen/endpoints", "[]").map_err(zerr)?;
    }
    // A router's open sleeps `scouting/delay` (500 ms by default) whatever
    // it scouts; with multicast scouting off it waits for nothing, and it
    // was a third of a short run's overhead. A file that sets it keeps it.
    let multicast = c.get_json("scouting/multicast/enabled").ok();
    let delay_unset = c.get_json("scouting/delay").map_or(true, |v| v == "null");
    if coordinator && multicast.as_deref() == Some("false") && delay_unset {
        c.insert_json5("scouting/delay", "0").map_err(zerr)?;
    }
    if let Some(e) = &at.endpoint {
        check_endpoint(e).map_err(RemoteError::Setup)?;
        let key = if coordinator {
            "listen/endpoints"
        } else {
            "connect/endpoints"
        };
        c.insert_json5(key, &format!("[\"{e}\"]")).map_err(zerr)?;
    }
    Ok(c)
}

/// Where a coordinator listens and where local workers connect to it:
/// `listen` (`tcp/HOST:PORT`, default [`LOOPBACK`]) with a port of 0
/// replaced by a free one (the system picks it now: Zenoh does not report
/// the port it was given), and for the workers the same address, with a
/// wildcard host (`0.0.0.0`, `[::]`) replaced by loopback.
pub fn listen_endpoints(listen: Option<&str>) -> Result<(String, String), RemoteError> {
    let listen = listen.unwrap_or(LOOPBACK);
    check_endpoint(listen).map_err(RemoteError::Setup)?;
    let Some(addr) = listen.strip_prefix("tcp/") else {
        // Another protocol: used as given, workers connect to the same.
        return Ok((listen.to_string(), listen.to_string()));
    };
    let (host, port) = addr
        .rsplit_once(':')
        .ok_or_else(|| RemoteError::Setup(format!("{listen}: expected tcp/HOST:PORT")))?;
    let port: u16 = if port == "0" {
        let bound = std::net::TcpListener::bind(format!(
            "{}:0",
            host.trim_start_matches('[').trim_end_matches(']')
        ))
        .map_err(|e| RemoteError::Setup(format!("{listen}: cannot find a free port: {e}")))?;
        bound
            .local_addr()
            .map_err(|e| RemoteError::Setup(format!("{listen}: {e}")))?
            .port()
    } else {
        port.parse()
            .map_err(|_| RemoteError::Setup(format!("{listen}: expected a port number")))?
    };
    let local = match host {
        "0.0.0.0" => "127.0.0.1",
        "[::]" => "[::1]",
        h => h,
    };
    Ok((format!("tcp/{host}:{port}"), format!("tcp/{local}:{port}")))
}
