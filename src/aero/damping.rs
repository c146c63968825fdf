//! Pitch and roll damping (docs/models/aerodynamics.md, section 4, Eqs. 34-35).

use super::normal_force::{SLOPE_PARTS, SlopeParts};
use super::{AeroModel, FlowCondition};
use crate::scalar::Scalar;

/// Damping derivatives about the centre of gravity.
#[derive(Debug, Clone)]
pub struct Damping<D> {
    /// Pitch-damping derivative `C_mq` per `q d / (2V)`, -.
    pub cmq: D,
    /// Its named contributions (nose, afterbody, transitions, fins), -.
    pub cmq_parts: Vec<(&'static str, D)>,
    /// Roll-damping derivative `C_lp` per `p d / (2V)`, -.
    pub clp: D,
}

impl<D: Scalar> AeroModel<D> {
    /// Damping at a flow condition with the centre of gravity at `x_cg` (m from the nose tip).
    ///
    /// Eq. 34: `C_mq = -2 sum_i CN_alpha,i ((x_i - x_cg)/d)^2` over the normal-force
    /// contributions at their own CPs (each component sees the
    /// local incidence `q (x_i - x_cg)/V`). Eq. 35: strip-theory roll damping of the fins,
    /// `C_lp = -(2 N' CN_alpha,f / (A_f d^2)) * int c(y) (r + y)^2 dy`, with the fin panel's
    /// lift slope per planform area from the normal-force model.
    pub fn damping(&self, flow: &FlowCondition<D>, x_cg: D) -> Damping<D> {
        let p = self.slope_parts(flow.mach, flow.reynolds_per_metre());
        let (cmq, terms, clp) = self.damping_of(&p, x_cg);
        Damping {
            cmq,
            cmq_parts: SLOPE_PARTS.into_iter().zip(terms).collect(),
            clp,
        }
    }

    /// [`AeroModel::damping`] from the slope contributions at the flow condition:
    /// `(C_mq, its contributions, C_lp)`. Each transition and each fin set counts at its own
    /// CP; the contributions are summed per part of [`SLOPE_PARTS`].
    pub(crate) fn damping_of(&self, p: &SlopeParts<D>, x_cg: D) -> (D, [D; 4], D) {
        let d = self.diameter;
        let term = |cna: D, x: D| {
            let a = (x - x_cg) / d;
            cna * (a * a) * -2.0
        };
        let mut terms = [
            term(p.cna[0], p.x[0]),
            term(p.cna[1], p.x[1]),
            D::zero(),
            D::zero(),
        ];
        for &(cna, x) in &self.transitions {
            terms[2] += term(cna, x);
        }
        let mut clp = D::zero();
        for (f, &[cna, x, single, bl]) in self.fins.iter().zip(&p.fins[..p.fin_sets]) {
            terms[3] += term(cna, x);
            // roll: slope per planform area of one isolated panel
            let cla = single * self.ref_area / f.area * bl;
            clp += cla * f.roll_integral * (f.count as f64) * -2.0 / self.roll_reference;
        }
        let cmq = terms[0] + terms[1] + terms[2] + terms[3];
        (cmq, terms, clp)
    }
}
