use super::*;
use crate::Problem;
use crate::fuzzy::FuzzyRule;
use crate::problem::Role;
use rand::{RngExt, SeedableRng};

fn var(name: &str, role: Role, lower: f64, upper: f64, precision: f64, unit: &str) -> Variable {
    Variable::new(name, role, lower, upper, precision, unit)
}

/// A small hand-made rule base: two inputs, two outputs, three rules; the
/// third ignores `LV`, two rules share an output value.
pub(crate) fn sample() -> RuleBase {
    let rd = var("RD", Role::Input, 0.0, 3.0, 0.2, "m");
    let lv = var("LV", Role::Input, 0.0, 1.0, 0.125, "m/s");
    let t = |v: &Variable, b, c| Trapezoid::from_grid(v, b, c);
    RuleBase {
        rules: vec![
            FuzzyRule {
                antecedent: vec![t(&rd, 0, 2), t(&lv, 3, 4)],
                consequent: vec![0.25, -0.1],
            },
            FuzzyRule {
                antecedent: vec![t(&rd, 3, 5), t(&lv, 0, 1)],
                consequent: vec![0.25, 0.3],
            },
            FuzzyRule {
                antecedent: vec![t(&rd, 0, 2), t(&lv, 0, 8)],
                consequent: vec![-1.0, 0.0],
            },
        ],
        inputs: vec![rd, lv],
        outputs: vec![
            var(
                "linear_acceleration",
                Role::Output,
                -1.0,
                1.0,
                0.125,
                "m/s^2",
            ),
            var("angular_velocity", Role::Output, -1.0, 1.0, 0.05, "rad/s"),
        ],
        conjunction: Conjunction::Product,
    }
}

fn header() -> Header {
    Header {
        name: "wall_following".into(),
        description: "sample rule base".into(),
        perception: vec!["first line".into(), "a second, with *) in it".into()],
    }
}

#[test]
fn database_labels_distinct_terms_and_counts_ignored_variables() {
    let db = Database::new(&sample());
    assert_eq!(db.inputs[0].terms.len(), 2, "RD: two distinct terms");
    assert_eq!(db.inputs[1].terms.len(), 2, "LV: two, the third spans");
    assert_eq!(db.inputs[1].ignored_by, 1);
    assert_eq!(db.inputs[0].ignored_by, 0);
    assert_eq!(db.outputs[0].values, vec![-1.0, 0.25]);
    assert_eq!(db.rules[2].antecedent, vec![Some(0), None]);
    assert_eq!(db.rules[0].consequent[0], db.rules[1].consequent[0]);
    // Labels follow the order of the terms.
    assert!(db.inputs[0].terms[0].b < db.inputs[0].terms[1].b);
}

/// A minimal reader of the FLL this crate writes: terms per variable and
/// the rules, back into a rule base (ignored inputs get the whole universe).
fn read_fll(text: &str, like: &RuleBase) -> RuleBase {
    use std::collections::HashMap;
    let mut inputs: HashMap<String, HashMap<String, Trapezoid>> = HashMap::new();
    let mut outputs: HashMap<String, HashMap<String, f64>> = HashMap::new();
    let mut current = String::new();
    let mut is_input = true;
    let mut conjunction = None;
    let mut rules = Vec::new();
    for line in text.lines() {
        let line = line.trim();
        if let Some(n) = line.strip_prefix("InputVariable: ") {
            current = n.into();
            is_input = true;
        } else if let Some(n) = line.strip_prefix("OutputVariable: ") {
            current = n.into();
            is_input = false;
        } else if let Some(t) = line.strip_prefix("term: ") {
            let f: Vec<&str> = t.split_whitespace().collect();
            let nums: Vec<f64> = f[2..].iter().map(|x| x.parse().unwrap()).collect();
            if is_input {
                assert_eq!(f[1], "Trapezoid");
                inputs.entry(current.clone()).or_default().insert(
                    f[0].into(),
                    Trapezoid {
                        a: nums[0],
                        b: nums[1],
                        c: nums[2],
                        d: nums[3],
                    },
                );
            } else {
                assert_eq!(f[1], "Constant");
                outputs
                    .entry(current.clone())
                    .or_default()
                    .insert(f[0].into(), nums[0]);
            }
        } else if let Some(c) = line.strip_prefix("conjunction: ") {
            conjunction = Some(match c {
                "AlgebraicProduct" => Conjunction::Product,
                "Minimum" => Conjunction::Min,
                other => panic!("conjunction {other}"),
            });
        } else if let Some(r) = line.strip_prefix("rule: if ") {
            let (ante, cons) = r.split_once(" then ").unwrap();
            let mut antecedent: Vec<Trapezoid> = like
                .inputs
                .iter()
                .map(|v| Trapezoid {
                    a: v.lower,
                    b: v.lower,
                    c: v.upper,
                    d: v.upper,
                })
                .collect();
            for prop in ante.split(" and ") {
                let (v, t) = prop.split_once(" is ").unwrap();
                let j = like.inputs.iter().position(|x| x.name == v).unwrap();
                antecedent[j] = inputs[v][t];
            }
            let mut consequent = vec![f64::NAN; like.outputs.len()];
            for prop in cons.split(" and ") {
                let (v, t) = prop.split_once(" is ").unwrap();
                let k = like.outputs.iter().position(|x| x.name == v).unwrap();
                consequent[k] = outputs[v][t];
            }
            rules.push(FuzzyRule {
                antecedent,
                consequent,
            });
        }
    }
    RuleBase {
        inputs: like.inputs.clone(),
        outputs: like.outputs.clone(),
        rules,
        conjunction: conjunction.unwrap(),
    }
}

/// Ignored inputs read back as the whole universe, whatever their points.
fn canonical(rb: &RuleBase) -> RuleBase {
    let mut rb = rb.clone();
    for r in &mut rb.rules {
        for (t, v) in r.antecedent.iter_mut().zip(&rb.inputs) {
            if t.spans(v) {
                *t = Trapezoid {
                    a: v.lower,
                    b: v.lower,
                    c: v.upper,
                    d: v.upper,
                };
            }
        }
    }
    rb
}

#[test]
fn fll_reads_back_to_the_same_terms_and_outputs() {
    for conjunction in [Conjunction::Product, Conjunction::Min] {
        let mut rb = sample();
        rb.conjunction = conjunction;
        let back = read_fll(&export(&rb, &header(), Format::Fll), &rb);
        assert_eq!(back, canonical(&rb));
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let (mut a, mut b) = (vec![0.0; 2], vec![0.0; 2]);
        for _ in 0..2000 {
            let x = [rng.random_range(-0.5..3.5), rng.random_range(-0.2..1.2)];
            assert_eq!(rb.infer(&x, &mut a), back.infer(&x, &mut b));
            assert_eq!(a, b);
        }
    }
}

#[test]
fn fll_of_a_learned_rule_base_reads_back() {
    let config = crate::fitness::tests::small_config();
    let problem = config.problem();
    let eval =
        crate::Evaluator::build(problem.clone(), config.delta, crate::EvaluatorKind::Grid).unwrap();
    let mut learner = crate::Learner::new(&eval, crate::InProcess::new(&eval, &config));
    learner.run(|_| Ok(())).unwrap();
    let (inputs, outputs) = (problem.inputs(), problem.outputs());
    let file = crate::rules_file::RulesFile::new(
        "wall_following",
        &config,
        &eval,
        inputs,
        outputs,
        &learner.state().rules,
        learner.state().covered.covered(),
    );
    let rb = file.rule_base(Conjunction::Product);
    assert!(rb.rules.len() > 3);
    let back = read_fll(&export(&rb, &header(), Format::Fll), &rb);
    assert_eq!(back, canonical(&rb));
}

#[test]
fn a_rule_that_ignores_every_input_gets_the_any_term() {
    let mut rb = sample();
    let (rd, lv) = (rb.inputs[0].clone(), rb.inputs[1].clone());
    rb.rules[2].antecedent = vec![
        Trapezoid::from_grid(&rd, 0, 15),
        Trapezoid::from_grid(&lv, 0, 8),
    ];
    let fll = export(&rb, &header(), Format::Fll);
    assert!(fll.contains("term: any Trapezoid 0 0 3 3"), "{fll}");
    assert!(fll.contains("rule: if RD is any then"), "{fll}");
    assert_eq!(read_fll(&fll, &rb), canonical(&rb));
    let fcl = export(&rb, &header(), Format::Fcl);
    assert!(fcl.contains("TERM any := (0, 1) (3, 1);"), "{fcl}");
}

#[test]
fn fcl_writes_point_lists_singletons_and_cogs() {
    let fcl = export(&sample(), &header(), Format::Fcl);
    // RD L1: b at the lower end (vertical left side), c = 0.4, d = 0.6.
    assert!(
        fcl.contains("TERM L1 := (0, 1) (0.4, 1) (0.6, 0);"),
        "{fcl}"
    );
    // RD L2: 0.4, 0.6, 1, 1.2.
    assert!(
        fcl.contains("TERM L2 := (0.4, 0) (0.6, 1) (1, 1) (1.2, 0);"),
        "{fcl}"
    );
    assert!(fcl.contains("METHOD : COGS;") && fcl.contains("ACCU : NSUM;"));
    assert!(fcl.contains("DEFAULT := 0;") && fcl.contains("AND : PROD;"));
    assert!(
        fcl.contains(
            "RULE 3 : IF RD IS L1 THEN linear_acceleration IS V1, angular_velocity IS V2;"
        )
    );
    assert_eq!(fcl.matches("FUNCTION_BLOCK").count(), 2, "{fcl}");
}

#[test]
fn text_export_matches_its_snapshot() {
    let text = export(&sample(), &header(), Format::Text);
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sample_rules.txt");
    let want = std::fs::read_to_string(path).unwrap_or_default();
    if want != text && std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(path, &text).unwrap();
        return;
    }
    assert_eq!(
        text, want,
        "text export changed; if on purpose, rerun with UPDATE_SNAPSHOTS=1 and review {path}"
    );
}

#[test]
fn identifiers_are_made_safe() {
    assert_eq!(identifier("linear acceleration"), "linear_acceleration");
    assert_eq!(identifier("2x"), "_2x");
    assert_eq!(identifier(""), "_");
}

/// The header's perception lines open the FLL file as `#` comments and
/// the FCL file as one comment block, which a `*)` in a line cannot close.
#[test]
fn the_perception_summary_heads_both_files_as_comments() {
    let rb = sample();
    let fll = export(&rb, &header(), Format::Fll);
    let mut lines = fll.lines();
    assert_eq!(lines.next(), Some("# first line"));
    assert_eq!(lines.next(), Some("# a second, with *) in it"));
    assert!(lines.next().is_some_and(|l| l.starts_with("Engine: ")));
    let fcl = export(&rb, &header(), Format::Fcl);
    let block = &fcl[fcl.find("(*\n").expect("a comment block")..];
    let end = block.find("\n*)\n").expect("closed");
    assert!(block[..end].contains("first line"));
    assert!(!block[3..end].contains("*)"), "{block}");
    let summary =
        crate::sim::perception::summary(&crate::sim::SimulatorConfig::default(), 0.25, 0.61);
    let all = summary.join("\n");
    for needle in [
        "TENTHS OF A DEGREE",
        "14, 13, 12, 11, 10",
        "0, 15, 14, 13, 12, 11, 10, 9",
        "a tie: the first in that order",
        "0.265 m",
    ] {
        assert!(all.contains(needle), "the summary lacks {needle:?}: {all}");
    }
}
