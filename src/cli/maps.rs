//! `fuzzy-irl maps`: generate procedural environments, and show maps
//! (a sketch in the terminal, or SVG files) with their solvability check.

use std::path::{Path, PathBuf};

use anyhow::Context;

use fuzzy_irl::files::write_atomic;
use fuzzy_irl::maps::{self, GeneratorSettings, MapStyle, Suites, check_solvable};
use fuzzy_irl::sim::Environment;
use fuzzy_irl::sim::geometry::Vec2;
use fuzzy_irl::sim::svg::map_svg;

use super::{Failure, usage, usage_msg};

/// The subcommands of `maps`.
#[derive(Debug, clap::Subcommand)]
pub enum MapsCommand {
    /// Write N procedural maps (TOML, the environment format) into DIR;
    /// each is checked solvable first, and the same seed gives the same bytes.
    Generate(GenerateArgs),
    /// Check maps and draw them: a sketch on stdout, or DIR/<name>.svg with --svg.
    Show(ShowArgs),
}

/// The flags of `maps generate`.
#[derive(Debug, clap::Args)]
#[command(
    override_usage = "fuzzy-irl maps generate --count <N> --seed <S> --out <DIR> [OPTIONS]\n       fuzzy-irl maps generate --suite <NAME> --out <DIR> [OPTIONS]"
)]
pub struct GenerateArgs {
    /// Number of maps (required unless --suite).
    #[arg(long, value_name = "N", required_unless_present = "suite")]
    count: Option<u32>,
    /// Seed of the maps (map i draws from (seed, i) alone; required unless --suite).
    #[arg(long, value_name = "S", required_unless_present = "suite")]
    seed: Option<u64>,
    /// Output folder (created).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// rooms, corridors, or mixed (map i: rooms, corridors, rooms linked by a corridor as i mod 3).
    #[arg(long, value_name = "rooms|corridors|mixed", default_value = "mixed")]
    style: MapStyle,
    /// Map names (and files) are PREFIX-00, PREFIX-01, ...
    #[arg(long, value_name = "PREFIX", default_value = "map")]
    prefix: String,
    /// Write a suite of configs/suites.toml (training, evaluation or validation): its seed, count, style and prefix; NAME:N writes the first N maps of its seed.
    #[arg(long, value_name = "NAME", conflicts_with_all = ["count", "seed"])]
    suite: Option<String>,
    /// Also write DIR/<name>.svg for every map.
    #[arg(long)]
    svg: bool,
    /// Print only warnings and errors: no progress bar, summary, table or listing.
    #[arg(long)]
    quiet: bool,
}

/// The flags of `maps show`.
#[derive(Debug, clap::Args)]
pub struct ShowArgs {
    /// A map file, a folder of maps, or a suite name (training, evaluation, validation; NAME:N for the first N maps of its seed).
    #[arg(value_name = "DIR")]
    path: String,
    /// Write <name>.svg for every map (into --out) instead of sketching on stdout.
    #[arg(long)]
    svg: bool,
    /// Folder for the SVG files [default: DIR if it is a folder, else out/maps].
    #[arg(long, value_name = "OUT")]
    out: Option<PathBuf>,
    /// Print only warnings and errors: no progress bar, summary, table or listing.
    #[arg(long)]
    quiet: bool,
}

/// Runs `fuzzy-irl maps ...`.
pub fn run(command: MapsCommand) -> Result<(), Failure> {
    match command {
        MapsCommand::Generate(args) => generate(args),
        MapsCommand::Show(args) => show(args),
    }
}

fn generate(args: GenerateArgs) -> Result<(), Failure> {
    super::check_out_dir("--out", &args.out)?;
    let settings = GeneratorSettings::default();
    let (seed, count, style, prefix) = match &args.suite {
        Some(name) => {
            let suites = Suites::embedded().map_err(usage)?;
            let spec = suites
                .resolve(name)
                .map_err(|e| usage_msg(format!("--suite {e}")))?
                .ok_or_else(|| {
                    usage_msg(format!(
                        "--suite: expected training, evaluation or validation (or NAME:N, its first N maps), got `{name}`"
                    ))
                })?;
            (spec.seed, spec.count, spec.style, spec.prefix.clone())
        }
        None => (
            args.seed.unwrap_or(0),
            args.count.unwrap_or(0),
            args.style,
            args.prefix.clone(),
        ),
    };
    if count == 0 {
        return Err(usage_msg("--count: expected at least 1 map, got 0".into()));
    }
    if prefix.is_empty()
        || !prefix
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_".contains(c))
    {
        return Err(usage_msg(format!(
            "--prefix: expected letters, digits, '-' or '_' (it names files), got {prefix:?}"
        )));
    }
    // Every map is generated and checked before anything is written.
    let generated = maps::generate_maps(seed, count, style, &prefix, &settings)
        .context("cannot generate the maps")?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    for m in &generated {
        let file = args.out.join(format!("{}.toml", m.env.name));
        write_atomic(&file, maps::to_toml(m).as_bytes())
            .with_context(|| format!("cannot write {}", file.display()))?;
        if args.svg {
            write_svg(
                &args.out,
                &m.env,
                &m.check.followed_path,
                settings.sim.body_radius_m(),
            )?;
        }
        if !args.quiet {
            println!(
                "{:<10} {:>6.1} m path  {:>5.0} s limit  corners {:>3.0}-{:>3.0} deg  {}",
                m.env.name,
                m.check.path_length_m,
                m.env.max_time_s,
                m.check.min_corner_deg,
                m.check.max_corner_deg,
                m.env.description.as_deref().unwrap_or("")
            );
        }
    }
    if !args.quiet {
        println!("wrote {} maps to {}", generated.len(), args.out.display());
    }
    Ok(())
}

fn write_svg(
    dir: &Path,
    env: &Environment,
    path: &[[f64; 2]],
    radius_m: f64,
) -> Result<(), Failure> {
    let guide: Vec<Vec2> = path.iter().map(|p| Vec2::new(p[0], p[1])).collect();
    let title = format!("{}: {}", env.name, env.description.as_deref().unwrap_or(""));
    let file = dir.join(format!("{}.svg", env.name));
    write_atomic(&file, map_svg(env, &guide, radius_m, &title).as_bytes())
        .with_context(|| format!("cannot write {}", file.display()))?;
    Ok(())
}

/// [`maps::narrowest_passage_m`] as `maps show` prints it.
fn passage(env: &Environment) -> String {
    match maps::narrowest_passage_m(env) {
        Some(w) if w.is_finite() => format!("{w:.2} m"),
        Some(_) => "none (open space)".into(),
        None => "none passable".into(),
    }
}

fn show(args: ShowArgs) -> Result<(), Failure> {
    let settings = GeneratorSettings::default();
    let envs = maps::load_suite(&args.path, settings.sim.body_radius_m()).map_err(usage)?;
    let out = args.out.clone().unwrap_or_else(|| {
        let p = PathBuf::from(&args.path);
        if p.is_dir() {
            p
        } else {
            PathBuf::from("out/maps")
        }
    });
    if args.svg {
        super::check_out_dir("--out", &out)?;
        std::fs::create_dir_all(&out)
            .with_context(|| format!("cannot create {}", out.display()))?;
    }
    let mut unsolvable = 0;
    for env in &envs {
        let check = check_solvable(env, &settings.sim, settings.margin_m);
        match &check {
            Ok(_) if args.quiet => {}
            Ok(c) => println!(
                "{}: solvable; path round the followed wall {:.1} m, time limit {:.0} s, corners {:.0}-{:.0} deg, {}, narrowest passage {}",
                env.name,
                c.path_length_m,
                env.max_time_s,
                c.min_corner_deg,
                c.max_corner_deg,
                super::count(c.rings as u64, "wall ring"),
                passage(env)
            ),
            Err(e) => {
                unsolvable += 1;
                println!("{}: NOT solvable: {e}", env.name);
            }
        }
        let guide: &[[f64; 2]] = check
            .as_ref()
            .map(|c| c.followed_path.as_slice())
            .unwrap_or(&[]);
        if args.svg {
            write_svg(&out, env, guide, settings.sim.body_radius_m())?;
        } else if !args.quiet {
            print!("{}", sketch(env, guide, 72));
            println!("{SKETCH_LEGEND}");
        }
    }
    if args.svg && !args.quiet {
        println!("wrote {} SVG files to {}", envs.len(), out.display());
    }
    if unsolvable > 0 {
        return Err(Failure {
            code: 1,
            error: anyhow::anyhow!("{unsolvable} of {} maps are not solvable", envs.len()),
            said: false,
        });
    }
    Ok(())
}

/// What the characters of a sketch stand for, printed under each.
const SKETCH_LEGEND: &str = "(# wall, . the path the solvability check follows round the wall, > ^ < v the start and its heading; +y up)";

/// A character sketch of a map `cols` wide: `#` walls, `.` the path of
/// the solvability check, `>` `^` `<` `v` the start and its heading.
fn sketch(env: &Environment, guide: &[[f64; 2]], cols: usize) -> String {
    let segs = env.segments();
    let (mut lo, mut hi) = (
        Vec2::new(f64::INFINITY, f64::INFINITY),
        Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for p in segs.iter().flat_map(|s| [s.a, s.b]) {
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    let cell_m = ((hi.x - lo.x) / (cols - 1) as f64).max(0.05);
    // A character is about twice as tall as it is wide.
    let rows = ((hi.y - lo.y) / (2.0 * cell_m)).ceil() as usize + 1;
    let mut grid = vec![vec![' '; cols]; rows];
    let put = |p: Vec2, ch: char, grid: &mut Vec<Vec<char>>| {
        let c = ((p.x - lo.x) / cell_m).round() as isize;
        let r = ((hi.y - p.y) / (2.0 * cell_m)).round() as isize;
        if (0..cols as isize).contains(&c) && (0..rows as isize).contains(&r) {
            grid[r as usize][c as usize] = ch;
        }
    };
    for w in guide.windows(2) {
        let (a, b) = (Vec2::new(w[0][0], w[0][1]), Vec2::new(w[1][0], w[1][1]));
        let n = ((b - a).norm() / (cell_m / 2.0)).ceil().max(1.0) as usize;
        for k in 0..=n {
            put(a + (b - a) * (k as f64 / n as f64), '.', &mut grid);
        }
    }
    for s in &segs {
        let n = (s.length() / (cell_m / 2.0)).ceil().max(1.0) as usize;
        for k in 0..=n {
            put(s.a + (s.b - s.a) * (k as f64 / n as f64), '#', &mut grid);
        }
    }
    let h = env.start.heading_deg.rem_euclid(360.0);
    let arrow = match ((h + 45.0) / 90.0) as usize % 4 {
        0 => '>',
        1 => '^',
        2 => '<',
        _ => 'v',
    };
    put(env.start_position(), arrow, &mut grid);
    let mut s = String::new();
    for row in grid {
        s.push_str(row.iter().collect::<String>().trim_end());
        s.push('\n');
    }
    s
}
