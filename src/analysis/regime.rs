//! The flow-regime rule of the paper's conclusion (section "Further discussion
//! of kinetic regime and kinematic flow regimes", and the Summary):
//!
//! - kinematic (fast dense flow): `<dF/dt>` and `<V>` significantly correlated,
//!   |rho(dF/dt, V)| > 0.5 (the paper's "0.5 < |rho| < 0.8 is significant"),
//!   and an evident fundamental of `<V>`;
//! - kinetic (slow, intermittent flow): an evident fundamental of `<F>` and a low
//!   correlation, |rho(dF/dt, V)| <= 0.5;
//! - anything else (both, or neither, signature) is reported as indeterminate,
//!   with the reason, rather than forced into one of the two.

use serde::Serialize;

/// |rho(dF/dt, V)| above which the paper calls the correlation significant.
pub const RHO_SIGNIFICANT: f64 = 0.5;

/// The paper's two regimes, plus the honest third answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Regime {
    /// Fast dense flow, dominated by kinematic variables (velocity).
    Kinematic,
    /// Slow intermittent flow, dominated by kinetic variables (contact force).
    Kinetic,
    /// The signatures disagree or are both absent.
    Indeterminate,
}

impl Regime {
    /// Short name with the paper's wording.
    pub fn describe(self) -> &'static str {
        match self {
            Regime::Kinematic => "kinematic (fast dense flow)",
            Regime::Kinetic => "kinetic (slow intermittent flow)",
            Regime::Indeterminate => "indeterminate",
        }
    }
}

/// The classification and the numbers behind it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Classification {
    /// The regime.
    pub regime: Regime,
    /// rho(dF/dt, V) used.
    pub rho_df_v: f64,
    /// Threshold on |rho| used.
    pub rho_significant: f64,
    /// Whether |rho| > threshold.
    pub correlated: bool,
    /// Whether `<F>` has an evident fundamental.
    pub force_fundamental: bool,
    /// Whether `<V>` has an evident fundamental.
    pub speed_fundamental: bool,
    /// One sentence giving the reason.
    pub reason: String,
}

/// Applies the rule; `ff` and `vf` say whether `<F>` and `<V>` have an
/// evident fundamental (the smoothed spectrum's test, `multitaper::detect`).
pub fn classify(rho_df_v: f64, ff: bool, vf: bool, rho_significant: f64) -> Classification {
    let correlated = rho_df_v.abs() > rho_significant;
    let rho_txt = format!(
        "|rho(dF/dt,V)| = {:.3} {} {rho_significant}",
        rho_df_v.abs(),
        if correlated { ">" } else { "<=" }
    );
    let yes_no = |b: bool| if b { "an evident" } else { "no evident" };
    let (regime, reason) = match (correlated, ff, vf) {
        (true, _, true) => (
            Regime::Kinematic,
            format!("{rho_txt} and <V> has an evident fundamental"),
        ),
        (false, true, _) => (
            Regime::Kinetic,
            format!("{rho_txt} and <F> has an evident fundamental"),
        ),
        _ => (
            Regime::Indeterminate,
            format!(
                "{rho_txt}, <F> has {} fundamental, <V> has {} fundamental",
                yes_no(ff),
                yes_no(vf)
            ),
        ),
    };
    Classification {
        regime,
        rho_df_v,
        rho_significant,
        correlated,
        force_fundamental: ff,
        speed_fundamental: vf,
        reason,
    }
}
