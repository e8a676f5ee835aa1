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

/// 2 (2/5) B(2/5, 1/2) = 2 int_0^1 (1 - x^(5/2))^(-1/2) dx: an undamped
/// Hertzian collision lasts this many times delta_max / v0.
pub const HERTZ_CONTACT_FACTOR: Real = 2.943_275_184_324_704_7;

/// An undamped head-on collision of the Hertzian law (`contact_law:
/// hertzian`), F = k_n sqrt(delta / d) delta: energy 1/2 m_eff v0^2 =
/// 2/5 k_n delta_max^(5/2) / sqrt(d) at the turn, and a duration of
/// `HERTZ_CONTACT_FACTOR` delta_max / v0 (Johnson, Contact Mechanics,
/// sec. 11.4), shorter the faster the impact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HertzCollision {
    /// Approach speed, m/s.
    pub speed: Real,
    /// Largest overlap, m.
    pub max_overlap: Real,
    /// Time from first touch to separation, s.
    pub contact_time: Real,
}

/// The undamped Hertzian collision of effective mass `m_eff` at approach
/// speed `v0`, between particles of diameter `d`.
pub fn hertz_head_on(kn: Real, d: Real, m_eff: Real, v0: Real) -> HertzCollision {
    let k = kn / d.sqrt();
    let max_overlap = (1.25 * m_eff * v0 * v0 / k).powf(0.4);
    HertzCollision {
        speed: v0,
        max_overlap,
        contact_time: HERTZ_CONTACT_FACTOR * max_overlap / v0,
    }
}

/// The undamped Hertzian collision whose largest overlap is
/// `max_overlap`: the approach speed sqrt(4/5 k delta^(5/2) / m_eff).
pub fn hertz_at_overlap(kn: Real, d: Real, m_eff: Real, max_overlap: Real) -> HertzCollision {
    let k = kn / d.sqrt();
    let speed = (0.8 * k * max_overlap.powf(2.5) / m_eff).sqrt();
    HertzCollision {
        speed,
        max_overlap,
        contact_time: HERTZ_CONTACT_FACTOR * max_overlap / speed,
    }
}
