//! NSGA-II's ranking for the refine stage (Deb, Pratap, Agarwal and
//! Meyarivan 2002): failed runs as the constraint of Deb's constrained
//! dominance (fewer failed runs dominate), five objectives among rule
//! bases that fail as many (collisions, RD error, velocity, velocity
//! change, rules), the fast non-dominated sort, the crowding distance,
//! and the order that environmental selection, tournaments and migration
//! read.
//!
//! Failed runs are the constraint rather than a sixth objective because
//! that was measured better: as an objective, the front keeps rule bases
//! that fail runs for being fast, and the pick completed 77 of 120
//! validation runs against 82 (`docs/experiments/pareto-refine.md`).
//!
//! Every function here is a pure function of its arguments, ties broken
//! by index, so the order is the same on every host.

use super::objectives::{CostScales, Individual, Objectives};

/// How many objectives a rule base has in the Pareto search (failed runs,
/// the constraint, aside).
pub const OBJECTIVES: usize = 5;

/// What an objective counts when a rule base completes no run (its
/// behaviour objectives, measured over completed runs, are then unknown).
const UNKNOWN: f64 = 1e9;

/// The minimised objectives of a rule base: collisions, the RD error
/// above its goal, the velocity below its goal, the velocity
/// change above its goal (cm, cm/s), rules. A behaviour that meets its
/// goal counts as the goal ([`CostScales`]), so driving slower to change
/// velocity less below the goal is no trade-off the front keeps.
pub fn vector(o: &Objectives, s: &CostScales) -> [f64; OBJECTIVES] {
    let (rd, slow, change) = if o.completed == 0 {
        (UNKNOWN, UNKNOWN, UNKNOWN)
    } else {
        (
            (o.rd_error_cm - s.rd_error_goal_cm).max(0.0),
            (s.velocity_goal_cm_s - o.velocity_cm_s).max(0.0),
            (o.velocity_change_cm_s - s.velocity_change_goal_cm_s).max(0.0),
        )
    };
    [
        f64::from(o.collisions),
        rd,
        slow,
        change,
        f64::from(o.rules),
    ]
}

/// Deb's constraint violation of a rule base: its failed runs, plus the
/// mean share of the route they left undone (so fewer failed runs come
/// first, and among as many, the ones that got farther); 0 when every
/// run completed.
pub fn violation(o: &Objectives) -> f64 {
    let failed = o.runs.saturating_sub(o.completed);
    if failed == 0 {
        0.0
    } else {
        f64::from(failed) + (1.0 - o.progress_of_failed).clamp(0.0, 1.0)
    }
}

/// Pareto dominance of minimised vectors: no worse anywhere, better once.
pub fn dominates(a: &[f64; OBJECTIVES], b: &[f64; OBJECTIVES]) -> bool {
    a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
}

/// A rule base as the ranking sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Its objectives ([`vector`]).
    pub objectives: [f64; OBJECTIVES],
    /// Its [`violation`] (0: every run completed).
    pub violation: f64,
}

impl Point {
    /// The point of `o`.
    pub fn of(o: &Objectives, scales: &CostScales) -> Self {
        Self {
            objectives: vector(o, scales),
            violation: violation(o),
        }
    }

    /// Deb's constrained dominance: the smaller violation dominates; at
    /// the same violation, Pareto dominance.
    pub fn dominates(&self, other: &Self) -> bool {
        match self.violation.total_cmp(&other.violation) {
            std::cmp::Ordering::Less => true,
            std::cmp::Ordering::Greater => false,
            std::cmp::Ordering::Equal => dominates(&self.objectives, &other.objectives),
        }
    }
}

/// Each point's front, from 0 (nobody dominates it): the fast
/// non-dominated sort.
pub fn fronts(points: &[Point]) -> Vec<usize> {
    let n = points.len();
    let mut dominated_by = vec![0usize; n];
    let mut dominates: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in 0..n {
            if i != j && points[i].dominates(&points[j]) {
                dominates[i].push(j);
                dominated_by[j] += 1;
            }
        }
    }
    let mut rank = vec![0usize; n];
    let mut current: Vec<usize> = (0..n).filter(|&i| dominated_by[i] == 0).collect();
    let mut r = 0;
    while !current.is_empty() {
        let mut next = Vec::new();
        for &i in &current {
            rank[i] = r;
            for &j in &dominates[i] {
                dominated_by[j] -= 1;
                if dominated_by[j] == 0 {
                    next.push(j);
                }
            }
        }
        next.sort_unstable();
        current = next;
        r += 1;
    }
    rank
}

/// The crowding distance of each point within its front (the ends of
/// every objective whose values differ there: infinite).
pub fn crowding(points: &[Point], rank: &[usize]) -> Vec<f64> {
    let n = points.len();
    let mut distance = vec![0.0f64; n];
    let top = rank.iter().copied().max().map_or(0, |r| r + 1);
    for r in 0..top {
        let members: Vec<usize> = (0..n).filter(|&i| rank[i] == r).collect();
        for m in 0..OBJECTIVES {
            let mut by: Vec<usize> = members.clone();
            by.sort_by(|&a, &b| {
                points[a].objectives[m]
                    .total_cmp(&points[b].objectives[m])
                    .then(a.cmp(&b))
            });
            let (Some(&first), Some(&last)) = (by.first(), by.last()) else {
                continue;
            };
            let span = points[last].objectives[m] - points[first].objectives[m];
            if span <= 0.0 {
                // Nobody is at an end of an objective all share.
                continue;
            }
            distance[first] = f64::INFINITY;
            distance[last] = f64::INFINITY;
            for w in by.windows(3) {
                let gap = points[w[2]].objectives[m] - points[w[0]].objectives[m];
                distance[w[1]] += gap / span;
            }
        }
    }
    distance
}

/// The individuals of `pop`, best first: by front, then the larger
/// crowding distance, then index; a genome that is a copy of one before
/// it goes after every distinct one (copies would fill the population
/// with one point).
pub fn order(pop: &[Individual], scales: &CostScales) -> Vec<usize> {
    let points: Vec<Point> = pop
        .iter()
        .map(|i| Point::of(&i.objectives, scales))
        .collect();
    let rank = fronts(&points);
    let distance = crowding(&points, &rank);
    let mut by: Vec<usize> = (0..pop.len()).collect();
    by.sort_by(|&a, &b| {
        rank[a]
            .cmp(&rank[b])
            .then(distance[b].total_cmp(&distance[a]))
            .then(a.cmp(&b))
    });
    let mut seen: Vec<&[u8]> = Vec::with_capacity(by.len());
    let (mut distinct, mut copies) = (Vec::with_capacity(by.len()), Vec::new());
    for i in by {
        let g = pop[i].genome.as_slice();
        if seen.contains(&g) {
            copies.push(i);
        } else {
            seen.push(g);
            distinct.push(i);
        }
    }
    distinct.extend(copies);
    distinct
}

/// The front a pick is made from: the individuals that complete at least
/// `floor` runs and that no other dominates when the violation counts
/// failed runs alone (how far they got does not split rule bases that
/// fail as many, as it does in the search), distinct genomes, in
/// [`order`].
pub fn feasible_front(pop: &[Individual], scales: &CostScales, floor: u32) -> Vec<usize> {
    let points: Vec<Point> = pop
        .iter()
        .map(|i| Point {
            violation: f64::from(i.objectives.runs.saturating_sub(i.objectives.completed)),
            ..Point::of(&i.objectives, scales)
        })
        .collect();
    let rank = fronts(&points);
    let mut seen: Vec<&[u8]> = Vec::new();
    order(pop, scales)
        .into_iter()
        .filter(|&i| rank[i] == 0 && pop[i].objectives.completed >= floor)
        .filter(|&i| {
            let g = pop[i].genome.as_slice();
            let new = !seen.contains(&g);
            seen.push(g);
            new
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(completed: u32, collisions: u32, rd: f64, v: f64, rules: u32) -> Objectives {
        Objectives {
            completed,
            runs: 10,
            runs_driven: 10,
            collisions,
            rd_error_cm: rd,
            velocity_cm_s: v,
            velocity_change_cm_s: 1.0,
            progress_of_failed: 0.0,
            no_rule_steps: 0,
            rules,
            cost: 0.0,
        }
    }

    fn ind(g: u8, o: Objectives) -> Individual {
        Individual {
            genome: vec![g],
            objectives: o,
        }
    }

    #[test]
    fn fewer_failed_runs_dominate_whatever_the_objectives() {
        let s = CostScales::default();
        let more = Point::of(&obj(8, 3, 30.0, 20.0, 90), &s);
        let fewer = Point::of(&obj(7, 0, 0.0, 60.0, 5), &s);
        assert!(more.dominates(&fewer));
        assert!(!fewer.dominates(&more));
        // Failed runs plus the mean share undone (none of the route done).
        assert_eq!((more.violation, fewer.violation), (3.0, 4.0));
        // At the same failed runs, Pareto dominance decides.
        let same = Point::of(&obj(7, 0, 0.0, 60.0, 6), &s);
        assert!(fewer.dominates(&same) && !same.dominates(&fewer));
    }

    #[test]
    fn a_behaviour_within_its_goal_is_no_trade_off() {
        let s = CostScales::default();
        // Both within every goal: the one with fewer rules dominates.
        let a = Point::of(&obj(10, 0, 3.0, 55.0, 40), &s);
        let b = Point::of(&obj(10, 0, 1.0, 58.0, 41), &s);
        assert!(a.dominates(&b));
        // Nothing completed: its behaviour is unknown, not perfect.
        let none = Point {
            violation: 0.0,
            ..Point::of(&obj(0, 0, 0.0, 0.0, 1), &s)
        };
        assert!(!none.dominates(&a) && !a.dominates(&none));
        assert_eq!(none.objectives[1], UNKNOWN);
    }

    #[test]
    fn the_first_front_is_exactly_the_non_dominated_points() {
        let s = CostScales::default();
        let pop: Vec<Individual> = [
            obj(10, 0, 12.0, 40.0, 80),
            obj(10, 0, 8.0, 35.0, 60),
            obj(10, 1, 8.0, 35.0, 60),
            obj(9, 0, 6.0, 50.0, 30),
            obj(10, 0, 12.0, 40.0, 90),
            obj(10, 0, 8.0, 35.0, 60),
        ]
        .into_iter()
        .enumerate()
        .map(|(g, o)| ind(g as u8, o))
        .collect();
        let points: Vec<Point> = pop.iter().map(|i| Point::of(&i.objectives, &s)).collect();
        let rank = fronts(&points);
        for i in 0..pop.len() {
            let dominated = (0..pop.len()).any(|j| points[j].dominates(&points[i]));
            assert_eq!(rank[i] == 0, !dominated, "point {i}: rank {}", rank[i]);
        }
        // Every point of a later front is dominated by one of the front before.
        for i in 0..pop.len() {
            if rank[i] > 0 {
                assert!(
                    (0..pop.len())
                        .any(|j| rank[j] == rank[i] - 1 && points[j].dominates(&points[i]))
                );
            }
        }
        // The one that fails a run is dominated by every one that fails
        // none, those of the second front too.
        assert_eq!(rank, [0, 0, 1, 2, 1, 0]);
        // The front a pick is made from: the first, distinct genomes, at
        // least the floor.
        assert_eq!(feasible_front(&pop, &s, 10), [0, 1, 5]);
        assert!(feasible_front(&pop, &s, 11).is_empty());
    }

    #[test]
    fn crowding_keeps_the_ends_and_copies_go_last() {
        let s = CostScales::default();
        // One front along rules against RD error.
        let pop: Vec<Individual> = [(10, 30.0), (20, 20.0), (21, 19.5), (40, 10.0)]
            .into_iter()
            .enumerate()
            .map(|(g, (r, rd))| ind(g as u8, obj(10, 0, rd, 55.0, r)))
            .chain(std::iter::once(ind(0, obj(10, 0, 30.0, 55.0, 10))))
            .collect();
        let o = order(&pop, &s);
        assert_eq!(&o[..2], &[0, 3], "the two ends first");
        assert_eq!(*o.last().unwrap_or(&99), 4, "the copy of genome 0 last");
    }
}
