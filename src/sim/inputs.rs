//! The quantities the perception computes at every control step, which a
//! configuration's input variables name ([`Quantity`]), and how a
//! controller's input vector is read from a [`Perception`] by those names
//! ([`InputReader`]): one reading for the learned controller and for the
//! survey's cells, so a rule base sees in the world what it was learned
//! on.

use crate::sim::Perception;

/// A perceived quantity an input variable may name (its `name` in
/// `[[variables]]`). The paper's four are RD, DQ, orientation and LV;
/// FD and LD go beyond it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// `RD`: the right-hand distance, from the body's edge to the
    /// followed wall, m (a line fit of the right sonars, else their
    /// nearest echo).
    Rd,
    /// `DQ`: the left-hand distance over RD (eq. 8), a ratio.
    Dq,
    /// `orientation`: the angle of the right wall to the heading, tenths
    /// of a degree, positive when approaching it.
    Orientation,
    /// `LV`: the linear velocity (odometry), m/s.
    Lv,
    /// `FD`: the front distance, from the body's edge to the nearest wall
    /// ahead, m: the nearest echo of the sonars whose axes are within
    /// [`FRONT_HALF_ANGLE_DEG`] of the heading (sensors 15, 0 and 1 of
    /// the 16-sonar ring: −22.5°, 0°, +22.5°; with their 25° beams, a
    /// cone of ±35°).
    Fd,
    /// `LD`: the left-hand distance, from the body's edge to the nearest
    /// wall on the left, m (the nearest echo of the left sonars).
    Ld,
}

/// The sonars that measure FD: those whose axes are at most this far
/// from the heading, degrees.
pub const FRONT_HALF_ANGLE_DEG: f64 = 22.5;

/// The half-angle of the cone FD sees with `sonar`'s beams: the front
/// sonars' axes and half a beam beyond, rad (35° on the default ring).
pub fn front_cone_half_rad(sonar: &crate::sim::sonar::SonarConfig) -> f64 {
    (FRONT_HALF_ANGLE_DEG + sonar.beam_width_deg / 2.0).to_radians()
}

impl Quantity {
    /// Every quantity, in the order of the documentation.
    pub const ALL: [Quantity; 6] = [
        Quantity::Rd,
        Quantity::Dq,
        Quantity::Orientation,
        Quantity::Lv,
        Quantity::Fd,
        Quantity::Ld,
    ];

    /// Its name, as an input variable carries it.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Rd => "RD",
            Quantity::Dq => "DQ",
            Quantity::Orientation => "orientation",
            Quantity::Lv => "LV",
            Quantity::Fd => "FD",
            Quantity::Ld => "LD",
        }
    }

    /// The quantity an input variable named `name` reads, if any.
    pub fn named(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|q| q.name() == name)
    }

    /// The names of all of them, for messages: `RD, DQ, orientation, LV,
    /// FD, LD`.
    pub fn names() -> String {
        Self::ALL.map(Quantity::name).join(", ")
    }

    /// Its value in `p`, for an input whose universe ends at `upper`. A
    /// distance is capped at `upper` (a wall not seen, `INFINITY`, reads
    /// as the far end), DQ is clamped to `[0, upper]`; the orientation and
    /// the velocity are read as they are.
    pub fn read(self, p: &Perception, upper: f64) -> f64 {
        match self {
            Quantity::Rd => p.rd_m.min(upper),
            Quantity::Dq => p.dq(upper),
            Quantity::Orientation => p.orientation_tenths_deg,
            Quantity::Lv => p.lv_m_s,
            Quantity::Fd => p.fd_m.min(upper),
            Quantity::Ld => p.ld_m.min(upper),
        }
    }
}

/// How a list of input variables reads a [`Perception`]: each input's
/// quantity and the upper end of its universe.
#[derive(Debug, Clone, PartialEq)]
pub struct InputReader {
    inputs: Vec<(Quantity, f64)>,
}

impl InputReader {
    /// The reader of `inputs`, each its name and the upper end of its
    /// universe, in their order; `Err` names the first input that is no
    /// perceived quantity.
    pub fn new<'a>(inputs: impl IntoIterator<Item = (&'a str, f64)>) -> Result<Self, String> {
        inputs
            .into_iter()
            .map(|(name, upper)| {
                Quantity::named(name).map(|q| (q, upper)).ok_or_else(|| {
                    format!(
                        "an input named after a perceived quantity ({}), got `{name}`",
                        Quantity::names(),
                    )
                })
            })
            .collect::<Result<_, _>>()
            .map(|inputs| Self { inputs })
    }

    /// The number of inputs.
    pub fn len(&self) -> usize {
        self.inputs.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.inputs.is_empty()
    }

    /// The input vector of `p` into `x` (one value per input).
    pub fn read(&self, p: &Perception, x: &mut [f64]) {
        for (x, &(q, upper)) in x.iter_mut().zip(&self.inputs) {
            *x = q.read(p, upper);
        }
    }

    /// The quantity of each input, in order.
    pub fn quantities(&self) -> impl Iterator<Item = Quantity> + '_ {
        self.inputs.iter().map(|&(q, _)| q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seen() -> Perception {
        Perception {
            rd_m: 0.5,
            ld_m: 4.0,
            fd_m: f64::INFINITY,
            orientation_tenths_deg: -120.0,
            lv_m_s: 0.3,
            right_fitted: true,
        }
    }

    #[test]
    fn every_name_reads_its_quantity_and_distances_cap_at_the_universe() {
        for q in Quantity::ALL {
            assert_eq!(Quantity::named(q.name()), Some(q));
        }
        assert_eq!(Quantity::named("speed"), None);
        let names = ["FD", "RD", "LD", "DQ", "orientation", "LV"];
        let reader = InputReader::new(names.map(|n| (n, 3.0))).unwrap();
        let mut x = vec![0.0; reader.len()];
        reader.read(&seen(), &mut x);
        // FD unseen and LD beyond the universe read as its far end; DQ is
        // 4.0 / 0.5 = 8, clamped to 3.
        assert_eq!(x, vec![3.0, 0.5, 3.0, 3.0, -120.0, 0.3]);
    }

    #[test]
    fn an_input_that_is_no_perceived_quantity_is_refused_by_name() {
        let e = InputReader::new([("RD", 3.0), ("speed", 1.0)]).unwrap_err();
        assert!(e.contains("`speed`") && e.contains("FD, LD"), "{e}");
    }
}
