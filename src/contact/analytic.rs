//! Closed-form answers of the contact law for a head-on collision, used by
//! tests and the accuracy table.
//!
//! With overlap delta(t) = (v0 / w) exp(-l t) sin(w t), l = beta / (2 m_eff),
//! w = sqrt(k / m_eff - l^2), the force k delta + beta delta' reaches zero
//! while the bodies still overlap, at tan(w t_e) = -2 l w / (w0^2 - 2 l^2)
//! (Schwager and Poeschel 2007). The no-attraction rule ends the contact
//! there, so the restitution is -delta'(t_e) / v0, above exp(-l pi / w).

use crate::math::Real;

/// A head-on collision of the clamped linear spring-dashpot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collision {
    /// Restitution with the no-attraction rule (contact ends at zero force).
    pub restitution: Real,
    /// Restitution if the dashpot could pull (contact ends at zero overlap).
    pub restitution_unclamped: Real,
    /// Time from first touch to zero force, s.
    pub contact_time: Real,
    /// Largest overlap, m.
    pub max_overlap: Real,
}

/// Collision of effective mass `m_eff` at approach speed `v0`.
pub fn head_on(k: Real, beta: Real, m_eff: Real, v0: Real) -> Collision {
    let w0sq = k / m_eff;
    let l = beta / (2.0 * m_eff);
    let w = (w0sq - l * l).sqrt();
    let pi = std::f64::consts::PI;
    let phase_e = pi - (2.0 * l * w).atan2(w0sq - 2.0 * l * l);
    let t_e = phase_e / w;
    let restitution = (-l * t_e).exp() * (l * phase_e.sin() - w * phase_e.cos()) / w;
    let t_m = w.atan2(l) / w;
    let max_overlap = v0 / w * (-l * t_m).exp() * (w * t_m).sin();
    Collision {
        restitution,
        restitution_unclamped: (-l * pi / w).exp(),
        contact_time: t_e,
        max_overlap,
    }
}
