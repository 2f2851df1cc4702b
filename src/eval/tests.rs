use super::*;
use crate::problem::toy::Toy;

#[test]
fn placeholder_builds() {
    let t = Toy::new();
    let e = Evaluator::build(&t, 0.5, EvaluatorKind::Grid).unwrap();
    assert_eq!(e.examples().len(), 55);
}
