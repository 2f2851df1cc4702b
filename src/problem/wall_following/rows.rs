//! SF of one action over a whole row of motions (every orientation and
//! LV of a situation), written with selects over field-by-field arrays so
//! that it vectorises (AVX2 where the processor has it, chosen at run
//! time), and SF from grid indices through the caches.

use super::*;

/// One action's motions over every (orientation, LV), row-major, field by
/// field (the layout [`sf_row`]'s loop vectorises over).
pub(super) struct MotionRows {
    pub(super) lateral_end_m: Vec<f64>,
    lateral_max_m: Vec<f64>,
    lateral_min_m: Vec<f64>,
    velocity_end_m_s: Vec<f64>,
    orientation_terms: Vec<f64>,
    /// Empty unless FD is an input.
    forward_m: Vec<f64>,
}

impl MotionRows {
    /// The motions of action (`ia`, `iw`) from `cache`, whose grid steps
    /// are `steps` (orientation, LV, acceleration, angular velocity).
    pub(super) fn of_action(
        cache: &MotionCache,
        steps: [usize; 4],
        ia: usize,
        iw: usize,
        front: bool,
    ) -> Self {
        let [n_or, n_lv, n_acc, n_om] = steps;
        let index = |k: usize| (k * n_acc + ia) * n_om + iw;
        let field = |f: fn(&Motion) -> f64| -> Vec<f64> {
            (0..n_or * n_lv)
                .map(|k| f(&cache.motions[index(k)]))
                .collect()
        };
        Self {
            lateral_end_m: field(|m| m.lateral_end_m),
            lateral_max_m: field(|m| m.lateral_max_m),
            lateral_min_m: field(|m| m.lateral_min_m),
            velocity_end_m_s: field(|m| m.velocity_end_m_s),
            orientation_terms: (0..n_or * n_lv)
                .map(|k| cache.orientation_terms[index(k)])
                .collect(),
            forward_m: if front {
                field(|m| m.forward_m)
            } else {
                Vec::new()
            },
        }
    }
}

/// The constants of eqs. (9)–(12) that [`sf_row`] reads.
pub(super) struct RowConstants {
    pub(super) distance_weight: f64,
    pub(super) velocity_weight: f64,
    pub(super) precision_rd: f64,
    pub(super) precision_lv: f64,
    pub(super) zero_on_collision: bool,
}

/// SF of `situation` against each of `rows`' motions into `out`: the
/// operations of [`WallFollowing::predict_in`] and
/// [`WallFollowing::score_with`] in the same order (so the same bits),
/// with selects for their branches so that the loop vectorises. Where the
/// processor has AVX2 the same loop runs four lanes wide instead of two:
/// IEEE arithmetic rounds each operation the same at any width (and Rust
/// never fuses a multiply and an add), so the bits do not depend on it.
pub(super) fn sf_row(situation: &Situation, rows: &MotionRows, k: &RowConstants, out: &mut [f64]) {
    let ahead = !rows.forward_m.is_empty();
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2, checked just above.
        unsafe {
            if ahead {
                sf_row_avx2::<true>(situation, rows, k, out)
            } else {
                sf_row_avx2::<false>(situation, rows, k, out)
            }
        };
        return;
    }
    if ahead {
        sf_row_portable::<true>(situation, rows, k, out)
    } else {
        sf_row_portable::<false>(situation, rows, k, out)
    }
}

/// [`sf_row`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) fn sf_row_avx2<const AHEAD: bool>(
    situation: &Situation,
    rows: &MotionRows,
    k: &RowConstants,
    out: &mut [f64],
) {
    sf_row_portable::<AHEAD>(situation, rows, k, out);
}

/// The body of [`sf_row`], inlined into each compiled form; with `AHEAD`
/// a path also collides with the wall ahead.
#[inline(always)]
pub(super) fn sf_row_portable<const AHEAD: bool>(
    situation: &Situation,
    rows: &MotionRows,
    k: &RowConstants,
    out: &mut [f64],
) {
    let n = out.len();
    let s = *situation;
    let (end, max, min) = (
        &rows.lateral_end_m[..n],
        &rows.lateral_max_m[..n],
        &rows.lateral_min_m[..n],
    );
    let (v_end, a3) = (&rows.velocity_end_m_s[..n], &rows.orientation_terms[..n]);
    let forward = if AHEAD { &rows.forward_m[..n] } else { &[][..] };
    for j in 0..n {
        // Every load unconditional, every branch a select.
        let (straight, v_free) = (s.rd_m - end[j], v_end[j]);
        let hits_right = s.rd_m - max[j] < 0.0;
        let hits_left = s.left_wall & (s.ld_m + min[j] < 0.0);
        let hits_ahead = AHEAD && (s.front_wall & (s.fd_m - forward[j] < 0.0));
        let collided = hits_right | hits_left | hits_ahead;
        let rd = select(hits_right, 0.0, select(hits_left, s.width_m, straight));
        let v = select(collided, 0.0, v_free);
        let a1 = k.distance_weight * (rd - s.reference_m).abs() / k.precision_rd;
        let a2 = k.velocity_weight * (s.target_velocity_m_s - v).abs() / k.precision_lv;
        let sf = 1.0 / (a1 + a2 + a3[j] + 1.0);
        out[j] = select(collided & k.zero_on_collision, 0.0, sf);
    }
}

/// `if c { a } else { b }` for two computed values.
#[inline(always)]
fn select(c: bool, a: f64, b: f64) -> f64 {
    if c { a } else { b }
}

impl WallFollowing {
    /// The constants [`sf_row`] reads.
    pub(super) fn row_constants(&self) -> RowConstants {
        let (precision_rd, precision_lv) = self.precisions_rd_lv();
        RowConstants {
            distance_weight: self.sf.distance_weight,
            velocity_weight: self.sf.velocity_weight,
            precision_rd,
            precision_lv,
            zero_on_collision: self.model.collision_scores_zero,
        }
    }

    /// SF from grid indices, from the cached situation and motion (the
    /// same value as from scratch: both caches hold what the prediction
    /// computes from the same grid values).
    pub(super) fn score_indices(&self, example: &[u16], action: &[u16]) -> f64 {
        let [n_or, n_lv, n_acc, n_om] = self.motion_steps;
        let [n_rd, n_left, n_fd] = self.situation_steps;
        let axes = self.axes;
        let at = |p: Option<usize>| p.map_or(0, |j| usize::from(example[j]));
        let (ir, iq, jf) = (at(Some(axes.rd)), at(axes.dq.or(axes.ld)), at(axes.fd));
        let (io, il) = (at(axes.orientation), at(axes.lv));
        let [ia, iw] = self.output_pos.map(|p| usize::from(action[p]));
        let on_grid = ir < n_rd && iq < n_left && jf < n_fd;
        if on_grid && io < n_or && il < n_lv && ia < n_acc && iw < n_om {
            let situation = &self.situations[(ir * n_left + iq) * n_fd + jf];
            let m = ((io * n_lv + il) * n_acc + ia) * n_om + iw;
            let cache = self.motions();
            self.score_with(
                &self.predict_in(situation, &cache.motions[m]),
                cache.orientation_terms[m],
            )
        } else {
            let values: Vec<f64> = example
                .iter()
                .zip(&self.inputs)
                .map(|(&i, v)| v.value(i))
                .collect();
            let outputs: Vec<f64> = action
                .iter()
                .zip(&self.outputs)
                .map(|(&i, v)| v.value(i))
                .collect();
            self.score(&values, &outputs)
        }
    }
}
