//! The table's malformed learner configurations.

use super::Content::{Bytes, None, Text};
use super::{Case, config_with, small_config};

/// Every case of a bad `--config`.
pub(super) fn cases() -> Vec<Case> {
    let c = |what, file, args, needles| Case {
        what,
        file,
        args,
        needles,
    };
    vec![
        // Learner configurations.
        c(
            "empty config",
            ("c.toml", Text(String::new())),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "missing field"],
        ),
        c(
            "config not TOML",
            ("c.toml", Text("[[[".into())),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml"],
        ),
        c(
            "config not UTF-8",
            ("c.toml", Bytes(vec![0xff, 0xfe, 0x00])),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "UTF-8"],
        ),
        c(
            "delta a string",
            ("c.toml", config_with("delta = 0.5", "delta = \"high\"")),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "delta"],
        ),
        c(
            "delta NaN",
            ("c.toml", config_with("delta = 0.5", "delta = nan")),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "delta", "NaN"],
        ),
        c(
            "delta infinite",
            ("c.toml", config_with("delta = 0.5", "delta = inf")),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "delta", "inf"],
        ),
        c(
            "delta negative",
            ("c.toml", config_with("delta = 0.5", "delta = -0.1")),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "delta"],
        ),
        c(
            "population huge",
            (
                "c.toml",
                config_with("population = 300", "population = 1000000000"),
            ),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["ga.population", "1000000"],
        ),
        c(
            "generations huge",
            (
                "c.toml",
                config_with("generations = 50", "generations = 4000000000"),
            ),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["ga.generations", "100000"],
        ),
        c(
            "mutation probability 1.5",
            (
                "c.toml",
                config_with("mutation_probability = 0.4", "mutation_probability = 1.5"),
            ),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["ga.mutation_probability"],
        ),
        c(
            "precision zero",
            ("c.toml", config_with("precision = 0.6", "precision = 0.0")),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["variables[0].precision"],
        ),
        c(
            "precision tiny (a huge grid)",
            (
                "c.toml",
                config_with("precision = 0.6", "precision = 0.000001"),
            ),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["variables[0].precision", "65535"],
        ),
        c(
            "upper below lower",
            ("c.toml", config_with("upper = 3.0", "upper = -3.0")),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["variables[0]"],
        ),
        c(
            "an input no perception computes",
            ("c.toml", config_with("name = \"DQ\"", "name = \"speed\"")),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "variables[1].name", "`speed`", "FD, LD"],
        ),
        c(
            "both DQ and LD (DQ is LD / RD)",
            (
                "c.toml",
                config_with("name = \"orientation\"", "name = \"LD\""),
            ),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "variables[2].name", "not both"],
        ),
        c(
            "a duplicated input",
            ("c.toml", config_with("name = \"DQ\"", "name = \"RD\"")),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "variables[1].name", "twice"],
        ),
        c(
            "islands huge",
            ("c.toml", config_with("\ncount = 1", "\ncount = 1000000")),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["islands.count", "4096"],
        ),
        c(
            "unknown topology",
            (
                "c.toml",
                config_with("topology = \"ring\"", "topology = \"star\""),
            ),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "star"],
        ),
        c(
            "config over 1 MiB",
            (
                "c.toml",
                Text(format!("{}\n#{}\n", small_config(), "x".repeat(2 << 20))),
            ),
            &["learn", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "1 MiB limit"],
        ),
        c(
            "config missing",
            ("unused", None),
            &["learn", "--config", "{D}/absent.toml", "--out", "{O}"],
            &["absent.toml"],
        ),
        c(
            "reproduce with a config of a duplicated input",
            ("c.toml", config_with("name = \"DQ\"", "name = \"RD\"")),
            &["reproduce", "--config", "{F}", "--out", "{O}"],
            &["c.toml", "variables[1].name", "twice"],
        ),
    ]
}
