//! `fuzzy-irl-worker`: a worker process of the island model. Until the
//! iceoryx2 transport lands it only reports its version.

fn main() {
    let arg = std::env::args().nth(1);
    match arg.as_deref() {
        None | Some("--version") | Some("-V") => {
            println!("fuzzy-irl-worker {}", env!("CARGO_PKG_VERSION"));
        }
        Some(other) => {
            eprintln!("error: unexpected argument `{other}`; this build only supports --version");
            std::process::exit(2);
        }
    }
}
